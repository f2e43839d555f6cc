//! Every file reader of the contract (`spotcal::io`) on arbitrary bytes: an error or a
//! validated value, never a panic. The first byte picks the reader, the rest is the file.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use spotcal::io;

fn scratch() -> &'static PathBuf {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| std::env::temp_dir().join(format!("spotcal-fuzz-{}.txt", std::process::id())))
}

fuzz_target!(|data: &[u8]| {
    let Some((&pick, body)) = data.split_first() else {
        return;
    };
    let path = scratch();
    if std::fs::write(path, body).is_err() {
        return;
    }
    match pick % 12 {
        0 => drop(io::read_layout(path)),
        1 => drop(io::read_calibration(path)),
        2 => drop(io::read_intrinsics(path)),
        3 => drop(io::read_pairs(path)),
        4 => drop(io::read_laser_samples(path)),
        5 => drop(io::read_handeye_poses(path)),
        6 => drop(io::read_geometry(path)),
        7 => drop(io::read_measurements(path)),
        8 => drop(io::read_calibration_images(path)),
        9 => drop(io::read_robot_poses(path)),
        10 => drop(io::read_plan(path, spotcal::handeye_images::Setup::EyeInHand)),
        _ => drop(io::read_target(path)),
    }
});
