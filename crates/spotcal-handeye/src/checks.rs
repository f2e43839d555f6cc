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

/// Poses below which a calibration warns (its `warnings`): the covariance then rests on
/// few degrees of freedom (12 unknowns, 6 equations per pose).
pub const FEW_POSES: usize = 6;

/// RMS rotation about an axis of the robot's relative motions below which a calibration
/// warns (its `warnings`), rad (10 degrees): what rotations about it determine is then
/// weak, though not refused (the refusal is at [`HandEyeConfig::min_rotation_spread`]).
pub const WEAK_ROTATION_SPREAD: f64 = 0.1745;

/// What is weak about the robot's motions, with what to add: few poses, little rotation,
/// rotations (nearly) about one axis. Empty for a good design. The RMS rotation about
/// each principal axis of the relative rotation vectors `w_j = log(R_ee0^T R_eej)`.
pub fn motion_warnings(poses: &[HandEyePose]) -> Vec<String> {
    let mut warnings = Vec::new();
    if poses.len() < FEW_POSES {
        warnings.push(format!(
            "only {} poses: 8-15 poses rotating 15-60 deg about different axes make the \
             result and its std reliable",
            poses.len()
        ));
    }
    let Some(first) = poses.first() else {
        return warnings;
    };
    let mut scatter = Matrix3::zeros();
    for p in &poses[1..] {
        let rel =
            (first.base_from_ee.rotation.inverse() * p.base_from_ee.rotation).to_rotation_matrix();
        let w = rotation_vector_from_rotation(&rel);
        scatter += w * w.transpose();
    }
    scatter /= (poses.len() - 1).max(1) as f64;
    let Some(eig) = SymmetricEigen::try_new(scatter, 5.0 * f64::EPSILON, 1000) else {
        return warnings;
    };
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let s = |k: usize| eig.eigenvalues[order[k]].max(0.0).sqrt();
    if s(0) < WEAK_ROTATION_SPREAD {
        warnings.push(format!(
            "the hand rotates little between poses (RMS {:.1} deg): rotate it by 15-60 deg \
             between poses",
            s(0).to_degrees()
        ));
    } else if s(1) < WEAK_ROTATION_SPREAD {
        let axis = eig.eigenvectors.column(order[0]);
        warnings.push(format!(
            "the rotations are nearly about one axis ({:.2}, {:.2}, {:.2} in the end-effector \
             frame; RMS {:.1} deg about it, {:.1} deg about the next): the rotation and \
             translation along it are weakly determined; add poses rotated about a second axis",
            axis[0],
            axis[1],
            axis[2],
            s(0).to_degrees(),
            s(1).to_degrees()
        ));
    }
    warnings
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Vector3};

    use super::*;

    fn poses(rotations: &[Vector3<f64>]) -> Vec<HandEyePose> {
        rotations
            .iter()
            .map(|w| HandEyePose::new(Isometry3::new(Vector3::zeros(), *w), Isometry3::identity()))
            .collect()
    }

    #[test]
    fn weak_motions_are_named() {
        let d = |deg: f64| deg.to_radians();
        // Eight poses turning 30-40 deg about x and y: nothing to say.
        let good: Vec<Vector3<f64>> = (0..8)
            .map(|k| {
                let k = f64::from(k);
                Vector3::new(d(30.0) * (k * 0.9).cos(), d(40.0) * (k * 0.9).sin(), 0.1)
            })
            .collect();
        assert!(motion_warnings(&poses(&good)).is_empty());
        // Nearly about one axis (3 deg about the other): a warning naming it.
        let flat: Vec<Vector3<f64>> = (0..8)
            .map(|k| {
                let k = f64::from(k);
                Vector3::new(d(40.0) * (k * 0.9).cos(), d(3.0) * (k * 1.3).sin(), 0.0)
            })
            .collect();
        let w = motion_warnings(&poses(&flat));
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].starts_with("the rotations are nearly about one axis ("),
            "{w:?}"
        );
        // Few poses, hardly rotating: two warnings.
        let small: Vec<Vector3<f64>> = (0..4)
            .map(|k| Vector3::new(d(2.0) * f64::from(k), d(3.0), 0.0))
            .collect();
        let w = motion_warnings(&poses(&small));
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].starts_with("only 4 poses"));
        assert!(w[1].starts_with("the hand rotates little"));
    }
}
