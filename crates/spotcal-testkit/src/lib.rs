#![doc = include_str!("../README.md")]
//!
//! # Conventions
//!
//! mm and radians; pixels x right, y down, the centre of the top-left pixel at (0, 0);
//! frames `a_from_b`. Functions panic on broken fixtures (a missing or malformed file
//! that should be there): they serve tests, where a panic is the failure report.

// Fixtures for tests: a panic on a broken fixture is the failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

pub mod exact_render;
pub mod pdtpm;
pub mod planar;
pub mod realdata;
pub mod visp;

pub use realdata::realdata;

/// The seeded generator every spotcal test and tool uses (ChaCha8: same seed, same
/// bytes on every platform).
pub fn rng(seed: u64) -> rand_chacha::ChaCha8Rng {
    rand::SeedableRng::seed_from_u64(seed)
}
