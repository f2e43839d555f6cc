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

/// Why a subcommand failed, for its exit status (contract: 2 bad input, 1 a computation
/// that failed for another reason).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Failure {
    /// Bad input, or an output that cannot be written: exit 2.
    Input(String),
    /// A computation that failed (an estimator on the generated data): exit 1.
    Compute(String),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Input(m) | Failure::Compute(m) => f.write_str(m),
        }
    }
}

/// The generators' and estimators' own messages: computations on data the tools made.
impl From<String> for Failure {
    fn from(m: String) -> Self {
        Failure::Compute(m)
    }
}

impl From<&str> for Failure {
    fn from(m: &str) -> Self {
        Failure::Compute(m.to_owned())
    }
}

pub mod camera_scene;
pub mod camera_study;
pub mod demo;
pub mod handeye_scene;
pub mod laser_scene;
pub mod laser_study;
pub mod led_scene;
pub mod pdtpm_sim;
pub mod planar_study;
pub mod plane_scene;
pub mod plot;
