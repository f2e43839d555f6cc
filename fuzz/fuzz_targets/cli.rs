//! The `spotcal` argument parser (clap, with the binary's own definitions) on arbitrary
//! argument vectors: `\0`-separated arguments. Parsing only: an error or a command.
#![no_main]
#![allow(dead_code)]

#[path = "../../crates/spotcal/src/bin/spotcal/main.rs"]
mod spotcal_cli;

use clap::Parser;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let args = std::iter::once("spotcal").chain(text.split('\0'));
    let _ = spotcal_cli::Cli::try_parse_from(args);
});
