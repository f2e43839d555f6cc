//! # spotcal-tools
//!
//! Synthetic data for spotcal's tests, noise studies and demo. Every generator uses the
//! domain crates' own forward models (e.g. [`spotcal::geometry::camera::Camera::project`]),
//! never a second copy, and draws its randomness from an injected seeded ChaCha8 RNG.
//!
//! # Conventions
//!
//! As the facade: mm, radians, pixels with the top-left pixel centre at (0, 0), frames
//! `a_from_b`.

pub mod demo;
pub mod laser_scene;
pub mod laser_study;
pub mod led_scene;
pub mod pdtpm_sim;
pub mod planar_study;
pub mod plane_scene;
pub mod plot;
