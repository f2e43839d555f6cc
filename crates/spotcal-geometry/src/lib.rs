#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`homography`]: image <-> metric-plane homographies: the Harker-O'Leary closed form
//!   (Neumayr et al. 2011, eqs. 1-16), the normalised DLT (Hartley & Zisserman, alg. 4.2),
//!   maximum-likelihood refinement with covariances, and a seeded MSAC robust estimator.
//! - [`camera`]: pinhole intrinsics with skew and Brown-Conrady distortion in OpenCV's
//!   order and formulas; project / unproject and Jacobians.
//! - [`rotation`]: ZYX Euler angles, matrices, unit quaternions, rotation vectors.
//! - [`rigid`]: weighted rigid fits in 2-D and 3-D (Horn's quaternion method, Kabsch/Umeyama).
//! - [`planar_pose`]: the planar rigid pose `(a, b, phi)` and angle wrapping.
//! - [`lines`]: ray-plane intersection and least-squares triangulation of two skew lines.
//! - [`pnp`]: camera pose from 3-D / 2-D correspondences (OpenCV `cv::solvePnP`,
//!   `SOLVEPNP_ITERATIVE`): DLT or homography initialisation, then maximum-likelihood
//!   Levenberg-Marquardt on the reprojection error with the pose covariance.
//! - [`linalg`]: the SVD of dynamically sized matrices (by faer; nalgebra's is not
//!   always accurate, see the module docs).
//! - [`lsq`]: Levenberg-Marquardt with analytic Jacobians, robust losses, a termination
//!   report and parameter covariance; a finite-difference Jacobian checker.
//!
//! # Conventions
//!
//! - **Units**: whatever length unit the caller uses, consistently (spotcal uses mm);
//!   angles in radians.
//! - **Pixels**: x right, y down; the centre of the top-left pixel is (0, 0) (OpenCV's
//!   convention). Pixel coordinates are `f64`.
//! - **Frames**: `a_from_b` maps coordinates in frame b to frame a: `p_a = R p_b + t`.
//!   They chain like matrix products: `a_from_c = a_from_b * b_from_c`.
//! - **Homographies** are named by direction: [`homography::Homography::plane_from_image`]
//!   maps homogeneous pixels to homogeneous plane coordinates; both directions are stored
//!   and scaled so that their `[2][2]` entry is 1.
//! - **Rotations**: the papers' ZYX Euler convention `R = Rz(theta) Ry(phi) Rx(psi)`
//!   (see [`rotation::EulerZyx`]); rotation vectors are axis times angle, angle in [0, pi].
//! - **Camera frame**: x right, y down, z forward (optical axis); a point is in front of
//!   the camera when z > 0.
//! - **Noise model**: image points are noisy, metric plane points are exact (they are
//!   machined), so "maximum likelihood" means minimising the image reprojection error.

pub mod camera;
mod error;
pub mod homography;
pub mod linalg;
pub mod lines;
pub mod lsq;
pub mod normalize;
pub mod planar_pose;
pub mod pnp;
pub mod rigid;
pub mod rotation;

pub use error::{GeometryError, Result};
pub use planar_pose::PlanarPose;

/// `nalgebra`, re-exported so users name the same types spotcal uses.
pub use nalgebra;
