//! Grouping samples into orientations and checking that a design can be calibrated
//! (Hu & Chang 2012, sec. "Calibration procedure": per orientation, at least six pure
//! translations that are not coplanar).

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, Vector3};

use crate::model::Sample;
use crate::{LaserError, Result};

/// Samples whose hand rotations agree to this (max abs difference of matrix entries)
/// form one orientation group; the CLI contract's "equal to 1e-9".
pub const ROTATION_TOLERANCE: f64 = 1e-9;

/// Minimum number of orientation groups of the closed form.
pub const MIN_ORIENTATIONS: usize = 3;

/// Minimum number of samples per orientation of the closed form (the 3x4 DLT of
/// step 2 has 11 degrees of freedom, two equations per sample).
pub const MIN_TRANSLATIONS: usize = 6;

/// Translations whose scatter's smallest singular value is below this fraction of the
/// largest are called coplanar: the closed form's DLT cannot see out-of-plane depth.
pub const COPLANARITY_RATIO: f64 = 1e-3;

/// One orientation: a hand rotation and the samples taken at it.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Orientation {
    /// The shared hand rotation (`base_from_ee`'s rotation; the first sample's).
    pub rotation: Rotation3<f64>,
    /// Indices into the sample list, in input order.
    pub samples: Vec<usize>,
}

/// A validated design: the orientation groups, in order of first appearance.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Design {
    /// The orientation groups.
    pub orientations: Vec<Orientation>,
}

/// Group samples by equal hand rotation (to [`ROTATION_TOLERANCE`]), in order of first
/// appearance. Does not validate.
pub fn group_orientations(samples: &[Sample]) -> Vec<Orientation> {
    let mut groups: Vec<Orientation> = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        let r = s.base_from_ee.rotation.to_rotation_matrix();
        let same =
            |g: &Orientation| (g.rotation.matrix() - r.matrix()).amax() <= ROTATION_TOLERANCE;
        match groups.iter_mut().find(|g| same(g)) {
            Some(g) => g.samples.push(i),
            None => groups.push(Orientation {
                rotation: r,
                samples: vec![i],
            }),
        }
    }
    groups
}

/// Check every input value is finite.
pub(crate) fn check_finite(samples: &[Sample]) -> Result<()> {
    for (i, s) in samples.iter().enumerate() {
        let ok = s.pixel.coords.iter().all(|v| v.is_finite())
            && s.base_from_ee
                .translation
                .vector
                .iter()
                .all(|v| v.is_finite())
            && s.base_from_ee.rotation.coords.iter().all(|v| v.is_finite());
        if !ok {
            return Err(LaserError::NonFinite {
                what: "sample",
                index: i,
            });
        }
    }
    Ok(())
}

/// Group and validate a design for the closed-form initialisation: finite values, at
/// least [`MIN_ORIENTATIONS`] orientations, each with at least [`MIN_TRANSLATIONS`]
/// samples whose translations are not coplanar and that move the spot across the image
/// in two directions.
///
/// # Errors
/// [`LaserError::NonFinite`], [`LaserError::NotEnoughOrientations`],
/// [`LaserError::NotEnoughTranslations`], and [`LaserError::Degenerate`] naming the
/// orientation and what to add.
pub fn validate_design(samples: &[Sample]) -> Result<Design> {
    check_finite(samples)?;
    let orientations = group_orientations(samples);
    if orientations.len() < MIN_ORIENTATIONS {
        return Err(LaserError::NotEnoughOrientations {
            needed: MIN_ORIENTATIONS,
            got: orientations.len(),
        });
    }
    for (m, g) in orientations.iter().enumerate() {
        if let Some(e) = weakness(samples, m, g) {
            return Err(e);
        }
    }
    Ok(Design { orientations })
}

/// What is weak about one orientation for the closed form, if anything, as the error
/// [`validate_design`] refuses it with: fewer than [`MIN_TRANSLATIONS`] samples,
/// translations all equal or (nearly) coplanar, or a spot that does not move in two
/// directions across the image.
fn weakness(samples: &[Sample], m: usize, g: &Orientation) -> Option<LaserError> {
    let degenerate = |reason: String| Some(LaserError::Degenerate { reason });
    if g.samples.len() < MIN_TRANSLATIONS {
        return Some(LaserError::NotEnoughTranslations {
            orientation: m,
            needed: MIN_TRANSLATIONS,
            got: g.samples.len(),
        });
    }
    let t: Vec<Vector3<f64>> = g
        .samples
        .iter()
        .map(|&i| samples[i].base_from_ee.translation.vector)
        .collect();
    let ev = scatter_eigenvalues(&t);
    if !(ev[0] > 0.0) {
        return degenerate(format!(
            "orientation {m}: all translations are equal; move the hand between samples"
        ));
    }
    let ratio = (ev[2].max(0.0) / ev[0]).sqrt();
    if ratio < COPLANARITY_RATIO {
        return degenerate(format!(
            "orientation {m}: the translations are (nearly) coplanar (out-of-plane spread \
             {ratio:.3e} of the in-plane spread); add a translation out of their plane"
        ));
    }
    let px: Vec<Vector3<f64>> = g
        .samples
        .iter()
        .map(|&i| Vector3::new(samples[i].pixel.x, samples[i].pixel.y, 0.0))
        .collect();
    // Spread in pixels (RMS about the mean) along the spot's second direction.
    let minor = scatter_eigenvalues(&px)[1].max(0.0).sqrt();
    if !(minor > 1e-3) {
        return degenerate(format!(
            "orientation {m}: the spot does not move in two directions across the image \
             (minor spread {minor:.2e} px); translate the hand across the beam, not only along it"
        ));
    }
    None
}

/// A design as [`crate::calibrate`] uses it: every orientation; the strong ones, which
/// start the calibration (the closed form and the plane-first initialisation); and a
/// warning per weak orientation (left out of the starts, kept in the refinement).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Assessment {
    /// Every orientation.
    pub design: Design,
    /// The orientations without a weakness.
    pub strong: Design,
    /// Per weak orientation, what is weak and what to add.
    pub warnings: Vec<String>,
}

/// Group a design and sort its orientations into strong and weak. Unlike
/// [`validate_design`], a weak orientation is no error: the whole design decides (the
/// refinement's rank check). It is an error only when fewer than [`MIN_ORIENTATIONS`]
/// orientations are strong: nothing can start the calibration.
///
/// # Errors
/// [`LaserError::NonFinite`], [`LaserError::NotEnoughOrientations`], and
/// [`LaserError::Degenerate`] naming the weak orientations and what to add.
pub fn assess_design(samples: &[Sample]) -> Result<Assessment> {
    check_finite(samples)?;
    let orientations = group_orientations(samples);
    if orientations.len() < MIN_ORIENTATIONS {
        return Err(LaserError::NotEnoughOrientations {
            needed: MIN_ORIENTATIONS,
            got: orientations.len(),
        });
    }
    let mut strong = Vec::with_capacity(orientations.len());
    let mut warnings = Vec::new();
    for (m, g) in orientations.iter().enumerate() {
        match weakness(samples, m, g) {
            None => strong.push(g.clone()),
            // The reason alone: a warning, not a refusal.
            Some(LaserError::Degenerate { reason }) => warnings.push(reason),
            Some(e) => warnings.push(e.to_string()),
        }
    }
    if strong.len() < MIN_ORIENTATIONS {
        return Err(LaserError::Degenerate {
            reason: format!(
                "{} of {} orientations can start the calibration, {MIN_ORIENTATIONS} are needed: {}",
                strong.len(),
                orientations.len(),
                warnings.join("; ")
            ),
        });
    }
    let warnings = warnings
        .into_iter()
        .map(|w| format!("{w} (left out of the closed form, kept in the refinement)"))
        .collect();
    Ok(Assessment {
        design: Design { orientations },
        strong: Design {
            orientations: strong,
        },
        warnings,
    })
}

/// Eigenvalues (descending) of the scatter matrix (mean square deviation) of vectors.
pub(crate) fn scatter_eigenvalues(v: &[Vector3<f64>]) -> [f64; 3] {
    let n = v.len().max(1) as f64;
    let mean = v.iter().fold(Vector3::zeros(), |a, b| a + b) / n;
    let mut s = Matrix3::zeros();
    for x in v {
        let d = x - mean;
        s += d * d.transpose();
    }
    s /= n;
    let mut e: Vec<f64> = SymmetricEigen::new(s).eigenvalues.iter().copied().collect();
    e.sort_by(|a, b| b.total_cmp(a));
    [e[0], e[1], e[2]]
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use nalgebra::{Isometry3, Point2, Translation3};

    fn sample(rot: Vector3<f64>, t: [f64; 3], px: [f64; 2]) -> Sample {
        Sample::new(
            Isometry3::from_parts(
                Translation3::new(t[0], t[1], t[2]),
                Rotation3::new(rot).into(),
            ),
            Point2::new(px[0], px[1]),
        )
    }

    fn group(rot: Vector3<f64>, coplanar: bool) -> Vec<Sample> {
        (0..7)
            .map(|k| {
                let k = k as f64;
                let z = if coplanar {
                    0.0
                } else {
                    (k * 1.3).sin() * 10.0
                };
                sample(
                    rot,
                    [k * 5.0, (k * 0.7).cos() * 8.0, z],
                    [k * 3.0, (k * 0.9).sin() * 9.0],
                )
            })
            .collect()
    }

    #[test]
    fn groups_and_checks() {
        let rots = [
            Vector3::zeros(),
            Vector3::new(0.2, 0.0, 0.0),
            Vector3::new(0.0, 0.3, 0.1),
        ];
        let mut s: Vec<Sample> = rots.iter().flat_map(|r| group(*r, false)).collect();
        let d = validate_design(&s).unwrap();
        assert_eq!(d.orientations.len(), 3);
        assert!(d.orientations.iter().all(|g| g.samples.len() == 7));

        // Two orientations only.
        assert!(matches!(
            validate_design(&s[..14]),
            Err(LaserError::NotEnoughOrientations { needed: 3, got: 2 })
        ));
        // Too few translations in one.
        let short: Vec<Sample> = s[..19].to_vec();
        assert!(matches!(
            validate_design(&short),
            Err(LaserError::NotEnoughTranslations {
                orientation: 2,
                needed: 6,
                got: 5
            })
        ));
        // Coplanar translations.
        let mut cop: Vec<Sample> = s[..14].to_vec();
        cop.extend(group(rots[2], true));
        match validate_design(&cop) {
            Err(LaserError::Degenerate { reason }) => assert!(reason.contains("orientation 2")),
            other => panic!("{other:?}"),
        }
        // Non-finite.
        s[3].pixel.x = f64::NAN;
        assert!(matches!(
            validate_design(&s),
            Err(LaserError::NonFinite { index: 3, .. })
        ));
    }
}
