//! Helpers shared by the CLI tests: run the `spotcal` binary, read its JSON, check the
//! contract's bad-input behaviour (exit 2, one line on stderr).

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::process::{Command, Output};

use serde_json::Value;

/// Run `spotcal` with `args`.
pub fn spotcal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_spotcal"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// The JSON on stdout of a successful run.
pub fn json(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

/// Exit 2 with exactly one line on stderr that contains `needle`.
pub fn assert_bad_input(out: &Output, needle: &str) {
    assert_eq!(
        out.status.code(),
        Some(2),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "{needle:?} not in {err:?}");
}
