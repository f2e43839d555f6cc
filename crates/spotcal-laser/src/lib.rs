#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`model`]: the parameters and the forward model (spot pixel of a hand pose) with
//!   its exact Jacobian.
//! - [`design`]: grouping samples by orientation and the checks a design must pass.
//! - [`closed_form`]: the paper's 8-step closed form (eqs. 15-34).
//! - [`calibrate()`]: starting points (closed form and a plane-first initialisation),
//!   robust Levenberg-Marquardt over the 13 parameters (eq. 35), outlier rejection,
//!   covariance.
//! - [`plan`]: hand poses following the paper's procedure, for a planned data collection.
//! - [`precision`]: standard deviations, and the Cramér-Rao bound of a planned design.
//!
//! The paper's baseline, Dornaika & Horaud's robot-world-hand-eye calibration `AX = YB`,
//! is a general tool and lives in its own crate, `spotcal-handeye`.
//!
//! # Conventions
//!
//! - **Frames**: `base` (robot), `ee` (end effector, the hand), `camera` (x right, y down,
//!   z forward). `base_from_camera` maps camera coordinates to base coordinates,
//!   `p_base = R p_camera + T`; robot poses are `base_from_ee`.
//! - **Units**: mm and radians in every API; ZYX Euler `R = Rz(theta) Ry(phi) Rx(psi)` and
//!   degrees only in human-facing text.
//! - **Beam**: unit direction `u_E` from the pointer towards the plane; origin `o_E` where
//!   the beam crosses one EE coordinate plane ([`model::OriginAxis`]); the paper's angles
//!   `u_E = (cos theta sin phi, sin theta sin phi, cos phi)`.
//! - **Plane**: `n . X = d` in the camera frame, `n` pointing away from the camera, `d > 0`.
//! - **Pixels**: centre of the top-left pixel is (0, 0); residuals are
//!   `measured - predicted`; pixel noise is per coordinate.

mod calibrate;
pub mod closed_form;
pub mod design;
mod error;
pub mod model;
pub mod plan;
mod plane_first;
pub mod precision;
mod refine;

pub use calibrate::{CalibrationConfig, LaserCalibration, OutlierRule, Start, calibrate, refine};
pub use error::{LaserError, Result};
pub use model::{Beam, LaserParams, OriginAxis, RelativeErrors, Sample, WorkPlane};
pub use plan::{PosePlan, plan_poses};
pub use precision::{ParameterStd, PlannedPrecision, plan_precision};
