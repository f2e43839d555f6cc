//! `cargo bench -p spotcal-planar --bench identify`
//!
//! `identify/ukatc_1260`: identification of the real ukatc dot grid (1260 dots, 45 x 28,
//! `../shared/realdata/ukatc-dotgrid/`) from its detected spots, through the lattice; the
//! bench is skipped with a note when the data are absent.

// Benchmarks may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use spotcal_planar::identify::{self, Handedness, IdentifyConfig, Observation};
use spotcal_spots::{Detector, DetectorConfig, Frame, Polarity};

fn bench(c: &mut Criterion) {
    let Some(dir) = spotcal_testkit::realdata("ukatc-dotgrid") else {
        eprintln!("identify/ukatc_1260 skipped: no real data");
        return;
    };
    let path = dir.join("distcor_01-edited-cropped.bmp");
    let frame = Frame::decode(&std::fs::read(&path).unwrap()).unwrap();
    let spots = Detector::new(DetectorConfig::default().polarity(Polarity::Dark))
        .unwrap()
        .detect(&frame)
        .unwrap();
    let obs: Vec<Observation> = spots
        .iter()
        .map(|s| Observation::from_spot(s, s.centre, 0.05))
        .collect();
    let layout = spotcal_testkit::planar::ukatc_layout();
    let cfg = IdentifyConfig::default().handedness(Handedness::Any);
    c.bench_function("identify/ukatc_1260", |b| {
        b.iter(|| identify::in_image(black_box(&obs), &layout, &cfg).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
