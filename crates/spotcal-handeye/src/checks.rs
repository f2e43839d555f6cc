//! Input checks shared by the solvers: finite poses, enough of them, and robot rotations
//! about at least two non-parallel axes.

use nalgebra::{Isometry3, Matrix3, SymmetricEigen};
use spotcal_geometry::rotation::rotation_vector_from_rotation;

use crate::HandEyeError;
use crate::axyb::{HandEyeConfig, HandEyePose};

pub(crate) fn validate(poses: &[HandEyePose]) -> Result<(), HandEyeError> {
    if poses.len() < 3 {
        return Err(HandEyeError::NotEnoughPoints {
            needed: 3,
            got: poses.len(),
        });
    }
    for (index, p) in poses.iter().enumerate() {
        if !finite(&p.base_from_ee) {
            return Err(HandEyeError::NonFinite {
                what: "base_from_ee",
                index,
            });
        }
        if !finite(&p.camera_from_target) {
            return Err(HandEyeError::NonFinite {
                what: "camera_from_target",
                index,
            });
        }
    }
    Ok(())
}

pub(crate) fn finite(t: &Isometry3<f64>) -> bool {
    t.translation
        .vector
        .iter()
        .chain(t.rotation.coords.iter())
        .all(|v| v.is_finite())
}

/// The hand must rotate about two non-parallel axes between poses.
pub(crate) fn check_rotation_spread<'a>(
    base_from_ee: impl Iterator<Item = &'a Isometry3<f64>>,
    config: &HandEyeConfig,
) -> Result<(), HandEyeError> {
    let min = config.min_rotation_spread;
    if !(min.is_finite() && min >= 0.0) {
        return Err(HandEyeError::InvalidParameter {
            name: "min_rotation_spread",
            reason: format!("must be finite and >= 0, got {min}"),
        });
    }
    let mut it = base_from_ee;
    let Some(first) = it.next() else {
        return Err(HandEyeError::NotEnoughPoints { needed: 3, got: 0 });
    };
    let mut scatter = Matrix3::zeros();
    for p in it {
        let rel = (first.rotation.inverse() * p.rotation).to_rotation_matrix();
        let w = rotation_vector_from_rotation(&rel);
        scatter += w * w.transpose();
    }
    let eig = SymmetricEigen::try_new(scatter, 5.0 * f64::EPSILON, 1000).ok_or_else(|| {
        HandEyeError::Degenerate {
            reason: "eigen-decomposition of the robot rotation spread did not converge".into(),
        }
    })?;
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let s = |k: usize| eig.eigenvalues[order[k]].max(0.0).sqrt();
    if !(s(0) >= min) {
        return Err(HandEyeError::Degenerate {
            reason: format!(
                "the hand hardly rotates between poses (rotation spread {:.3} deg): add poses \
                 that rotate the end effector by 15-60 deg about at least two different axes",
                s(0).to_degrees()
            ),
        });
    }
    if !(s(1) >= min) {
        let axis = eig.eigenvectors.column(order[0]);
        return Err(HandEyeError::Degenerate {
            reason: format!(
                "all relative rotations of the hand are about one axis ({:.3}, {:.3}, {:.3} in \
                 the end-effector frame; spread about other axes {:.3} deg): the rotation and \
                 translation along that axis are undetermined; add poses rotated about a \
                 second, non-parallel axis",
                axis[0],
                axis[1],
                axis[2],
                s(1).to_degrees()
            ),
        });
    }
    Ok(())
}
