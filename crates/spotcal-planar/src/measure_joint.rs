//! Several images of the plate measured together (beyond the paper): every image's LED
//! centres constrain the map `ff_from_image` as well as its own pose, so the map is
//! refined with all the poses at once (`joint::refine_views`), the calibration's
//! covariance as its prior (the calibration pose fixes the frame). Each image is first
//! identified and measured on its own ([`measure`](crate::measure) without its map
//! refinement: that start is refined with the others); those that fail keep their error
//! and take no part.

use spotcal_geometry::homography::Homography;
use spotcal_spots::Spot;

use crate::calibrate::{Calibration, CalibrationMethod};
use crate::joint::{self, View};
use crate::measure::{PoseMeasurement, measure_detail};
use crate::{PlanarError, Result};

/// The poses of several images and the calibration refined with them.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct JointMeasurement {
    /// Per image, in the order given: the pose, or why it was not measured.
    pub poses: Vec<Result<PoseMeasurement>>,
    /// The calibration with `ff_from_image` and its covariance refined by every measured
    /// image.
    pub calibration: Calibration,
}

/// Measure the spots of several images together with the map. Needs a calibration by
/// centre ML (or the closed form) with a covariance; at least one image must be measured.
///
/// # Example
///
/// `tests/joint_bound.rs` measures ten images of a plate against the Cramér-Rao bound.
pub fn measure_joint(
    images: &[&[Spot]],
    cal: &Calibration,
    fallback_std_px: f64,
) -> Result<JointMeasurement> {
    let Some(cov_g) = cal.covariance.as_ref() else {
        return Err(PlanarError::Invalid {
            name: "calibration",
            reason: "a joint measurement needs the calibration's covariance".into(),
        });
    };
    if cal.method == CalibrationMethod::Contours {
        return Err(PlanarError::Invalid {
            name: "calibration",
            reason: "a joint measurement models blob centres: calibrate with centre_ml".into(),
        });
    }
    let each: Vec<_> = images
        .iter()
        // Each image alone only starts the joint refinement: no per-image map refinement.
        .map(|spots| measure_detail(spots, cal, fallback_std_px, false))
        .collect();
    let used: Vec<usize> = each
        .iter()
        .enumerate()
        .filter(|(_, r)| matches!(r, Ok((_, Some(_)))))
        .map(|(i, _)| i)
        .collect();
    let views: Vec<View<'_>> = used
        .iter()
        .filter_map(|&i| match &each[i] {
            Ok((m, Some(d))) => Some(View {
                ee: &d.ee,
                centres: &d.centres,
                centre_cov: &d.centre_cov,
                start: m.pose,
            }),
            _ => None,
        })
        .collect();
    if views.is_empty() {
        return Err(PlanarError::Degenerate {
            reason: "no image could be measured".into(),
        });
    }
    let g = cal.ff_from_image.plane_from_image() / cal.ff_from_image.plane_from_image()[(2, 2)];
    let joint = joint::refine_views(&g, cov_g, &views, cal.layout.radius()).ok_or_else(|| {
        PlanarError::Degenerate {
            reason: "the joint refinement did not converge".into(),
        }
    })?;
    let mut calibration = cal.clone();
    calibration.ff_from_image =
        Homography::from_plane_from_image(joint.map).map_err(|e| PlanarError::Degenerate {
            reason: format!("the refined map: {e}"),
        })?;
    calibration.covariance = Some(joint.map_covariance);
    let mut refined = joint.poses.into_iter();
    let poses = each
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            let (mut m, _) = r?;
            if used.contains(&i)
                && let Some(j) = refined.next()
            {
                m.pose = j.pose;
                m.covariance = j.covariance;
            }
            Ok(m)
        })
        .collect();
    Ok(JointMeasurement { poses, calibration })
}
