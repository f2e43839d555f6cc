//! Issue 13, "every front door hardened", for `spotcal-tools`: counts and sweeps are
//! range-checked before anything is allocated, negative numbers reach our own checks,
//! and every clap error is one line naming the option. Each case must fail fast: a
//! regression would allocate terabytes or run for hours, so every run has a deadline.

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Run `spotcal-tools`, killed after 20 s (a hardened rejection takes milliseconds).
fn tools(args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_spotcal-tools"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("{args:?} still running after 20 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn out_dir(name: &str) -> String {
    let d: PathBuf = std::env::temp_dir().join(format!(
        "spotcal-tools-hardening-{name}-{}",
        std::process::id()
    ));
    d.to_str().unwrap().to_owned()
}

/// Exit 2, exactly one line on stderr, starting `spotcal-tools: NAME:` (the option),
/// no panic.
fn assert_rejected(args: &[&str], name: &str) {
    let out = tools(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: one line: {err}"
    );
    let prefix = format!("spotcal-tools: {name}: ");
    assert!(
        err.starts_with(&prefix),
        "{args:?}: {prefix:?} not first in {err:?}"
    );
}

fn layout() -> String {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fixtures/planar/layout.json")
        .to_str()
        .unwrap()
        .to_owned()
}

#[test]
fn noise_sweeps_with_too_many_levels_are_refused_before_allocation() {
    let out = out_dir("sweep");
    // Used to panic with "capacity overflow" (1e300 levels).
    for noise in [
        "0:1:1e-300",
        "0:1e300:1",
        "0:1000:0.5",
        "0:inf:1",
        "0:1:0",
        "nan:1:1",
    ] {
        assert_rejected(
            &["noise-study", "laser", "--noise", noise, "--out", &out],
            "--noise",
        );
    }
}

#[test]
fn negative_numbers_reach_the_range_checks_in_both_forms() {
    let out = out_dir("negative");
    // Used to be clap's multi-line "unexpected argument '-1' found".
    for args in [
        ["noise-study", "laser", "--noise", "-1"],
        ["noise-study", "laser", "--noise=-1", "--no-samples"],
        ["noise-study", "laser", "--noise", "-1:1:0.1"],
    ] {
        let mut a = args.to_vec();
        a.extend(["--out", &out]);
        assert_rejected(&a, "--noise");
    }
    assert_rejected(
        &["laser-samples", "--noise", "-1", "--out", &out],
        "--noise",
    );
    assert_rejected(&["laser-samples", "--noise=-1", "--out", &out], "--noise");
    assert_rejected(&["demo", "--poses", "-1", "--out", &out], "--poses");
    assert_rejected(&["laser-samples", "--seed", "-1", "--out", &out], "--seed");
    // A legal negative value works as a separate argument.
    let pairs = tools(&["homography-pairs", "--tilt-deg", "-10", "--n", "5"]);
    assert!(
        pairs.status.success(),
        "{}",
        String::from_utf8_lossy(&pairs.stderr)
    );
}

#[test]
fn huge_counts_are_refused_before_allocation() {
    let out = out_dir("huge");
    let l = layout();
    let png = format!("{out}.png");
    // Each of these used to abort (a TB allocation) or take 12-17 GB.
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["homography-pairs", "--n", "100000000000"], "--n"),
        (vec!["homography-pairs", "--n", "1e11"], "--n"),
        (
            vec!["noise-study", "laser", "--trials", "1e11", "--out", &out],
            "--trials",
        ),
        (vec!["demo", "--poses", "1e11", "--out", &out], "--poses"),
        (
            vec!["demo", "--held-out", "1e11", "--out", &out],
            "--held-out",
        ),
        (
            vec!["study-pdtpm", "--poses", "1e11", "--out", &out],
            "--poses",
        ),
        (
            vec!["study-pdtpm", "--trials", "1e11", "--out", &out],
            "--trials",
        ),
        (
            vec!["study-planar", "--trials", "1e11", "--out", &out],
            "--trials",
        ),
        (
            vec!["laser-samples", "--orientations", "1e11", "--out", &out],
            "--orientations",
        ),
        (
            vec!["pdtpm-measurements", "--poses", "1e11", "--out", &out],
            "--poses",
        ),
        (
            vec![
                "render-leds",
                "--layout",
                &l,
                "--pose",
                "0,700,0",
                "--strays",
                "1e11",
                "-o",
                &png,
            ],
            "--strays",
        ),
        (
            vec!["camera-renders", "--views", "1e11", "--out", &out],
            "--views",
        ),
        (
            vec!["study-camera", "--trials", "1e11", "--out", &out],
            "--trials",
        ),
        // Beyond u64 too.
        (
            vec!["homography-pairs", "--n", "1000000000000000000000000000000"],
            "--n",
        ),
    ];
    for (args, name) in &cases {
        assert_rejected(args, name);
    }
}

#[test]
fn products_of_counts_are_bounded() {
    let out = out_dir("product");
    // Each count in range, the work not: trials x poses and levels x trials.
    assert_rejected(
        &[
            "study-pdtpm",
            "--trials",
            "1000",
            "--poses",
            "1000",
            "--out",
            &out,
        ],
        "--trials",
    );
    assert_rejected(
        &[
            "noise-study",
            "laser",
            "--trials",
            "10000",
            "--noise",
            "0:1:0.002",
            "--out",
            &out,
        ],
        "--trials",
    );
}

#[test]
fn zero_counts_are_refused_not_tabulated() {
    let out = out_dir("zero");
    // `homography-pairs --n 0` used to exit 0 with an empty pairs file.
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["homography-pairs", "--n", "0"], "--n"),
        (vec!["homography-pairs", "--n", "3"], "--n"),
        (
            vec!["noise-study", "laser", "--trials", "0", "--out", &out],
            "--trials",
        ),
        (vec!["demo", "--poses", "0", "--out", &out], "--poses"),
        (vec!["demo", "--poses", "6", "--out", &out], "--poses"),
        (vec!["demo", "--held-out", "0", "--out", &out], "--held-out"),
        (
            vec!["study-pdtpm", "--poses", "0", "--out", &out],
            "--poses",
        ),
        (
            vec!["study-pdtpm", "--trials", "0", "--out", &out],
            "--trials",
        ),
        (
            vec!["study-planar", "--trials", "0", "--out", &out],
            "--trials",
        ),
        (
            vec!["laser-samples", "--orientations", "0", "--out", &out],
            "--orientations",
        ),
        (
            vec!["pdtpm-measurements", "--poses", "0", "--out", &out],
            "--poses",
        ),
        (
            vec!["camera-renders", "--views", "0", "--out", &out],
            "--views",
        ),
        (
            vec!["study-camera", "--trials", "0", "--out", &out],
            "--trials",
        ),
        (vec!["homography-pairs", "--n", "2.5"], "--n"),
        (vec!["homography-pairs", "--n", "many"], "--n"),
    ];
    for (args, name) in &cases {
        assert_rejected(args, name);
    }
}

#[test]
fn clap_errors_are_one_line_naming_the_argument() {
    assert_rejected(&["homography-pairs", "--bogus"], "--bogus");
    assert_rejected(&["homography-pairs", "--n"], "--n");
    assert_rejected(&["homography-pairs", "--sigma", "abc"], "--sigma");
    assert_rejected(&["laser-samples"], "--out");
    // Floating-point options of homography-pairs (NaN used to write `null` pixels).
    assert_rejected(&["homography-pairs", "--sigma", "nan"], "--sigma");
    assert_rejected(&["homography-pairs", "--sigma", "-1"], "--sigma");
    assert_rejected(&["homography-pairs", "--field=-1"], "--field");
    assert_rejected(&["homography-pairs", "--tilt-deg", "1e300"], "--tilt-deg");
    // No subcommand: one line too.
    for args in [&[][..], &["noise-study"][..]] {
        let out = tools(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.starts_with("spotcal-tools: "), "{err}");
    }
}

#[test]
fn help_and_version_still_print_and_document_the_ranges() {
    let v = tools(&["--version"]);
    assert_eq!(v.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&v.stdout).starts_with("spotcal-tools "));
    for (cmd, needles) in [
        (&["homography-pairs"][..], &["4 to 100000"][..]),
        (&["demo"][..], &["7 to 1000", "1 to 100000"][..]),
        (
            &["noise-study", "laser"][..],
            &["1 to 10000", "at most 1000 levels"][..],
        ),
        (
            &["study-pdtpm"][..],
            &["1 to 1000", "7 to 1000", "at most 10000"][..],
        ),
        (&["study-planar"][..], &["1 to 1000"][..]),
        (&["laser-samples"][..], &["1 to 1000"][..]),
        (&["pdtpm-measurements"][..], &["1 to 100000"][..]),
        (&["render-leds"][..], &["0 to 100000"][..]),
        (
            &["camera-renders"][..],
            &["1 to 200", "0 to 80", "0 to 100"][..],
        ),
        (&["study-camera"][..], &["1 to 25"][..]),
    ] {
        let mut args = cmd.to_vec();
        args.push("--help");
        let h = tools(&args);
        assert_eq!(h.status.code(), Some(0), "{args:?}");
        // clap wraps long help lines: compare with the whitespace folded.
        let text = String::from_utf8_lossy(&h.stdout)
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        for n in needles {
            assert!(text.contains(n), "{args:?}: {n:?} not in the help");
        }
    }
}

#[test]
fn counts_at_their_limits_still_work() {
    // The smallest legal values run (and quickly).
    let p = tools(&["homography-pairs", "--n", "4", "--seed", "2"]);
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    let v: serde_json::Value = serde_json::from_slice(&p.stdout).unwrap();
    assert_eq!(v["pairs"].as_array().unwrap().len(), 4);
    // Exponent form of a whole number is a count.
    let p = tools(&["homography-pairs", "--n", "1e1"]);
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    let m = out_dir("measurements");
    let p = tools(&["pdtpm-measurements", "--poses", "1", "--out", &m]);
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
}

#[test]
fn scene_options_beyond_range_are_refused() {
    for args in [
        &[
            "render-leds",
            "--layout",
            "l.json",
            "--pose",
            "0,690,0",
            "--blur",
            "1e300",
        ][..],
        &[
            "render-leds",
            "--layout",
            "l.json",
            "--pose",
            "0,690,0",
            "--focal",
            "1e300",
        ][..],
        &[
            "render-leds",
            "--layout",
            "l.json",
            "--pose",
            "0,690,0",
            "--noise",
            "nan",
        ][..],
        &["laser-samples", "--noise", "1e300", "--out", "x"][..],
        &["homography-pairs", "--distance", "1e-300"][..],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_spotcal-tools"))
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        let opt = args.iter().rev().nth(1).unwrap();
        let opt = if args[0] == "laser-samples" {
            "--noise"
        } else {
            opt
        };
        assert!(
            err.starts_with(&format!("spotcal-tools: {opt}: ")),
            "{args:?}: {err}"
        );
    }
}

/// Exit status by cause (contract: 2 bad input, 1 a computation that failed): a study
/// whose output folder cannot be made is bad input, whatever it was computing.
#[test]
fn an_unwritable_output_is_bad_input() {
    let file = std::env::temp_dir().join(format!("spotcal-tools-not-a-dir-{}", std::process::id()));
    std::fs::write(&file, b"x").unwrap();
    let under = file.join("out");
    for args in [
        vec!["study-planar", "--trials", "1", "--out"],
        vec!["study-camera", "--trials", "1", "--out"],
        vec!["camera-renders", "--views", "1", "--out"],
        vec![
            "demo",
            "--poses",
            "7",
            "--held-out",
            "1",
            "--no-images",
            "--out",
        ],
    ] {
        let mut args: Vec<&str> = args;
        args.push(under.to_str().unwrap());
        let out = tools(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        // Found before any work: the one line is all there is.
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains("spotcal-tools-not-a-dir"), "{err}");
    }
    let _ = std::fs::remove_file(&file);
}
