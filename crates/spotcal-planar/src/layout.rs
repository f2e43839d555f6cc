//! The LED layout on the end effector.

use nalgebra::{Point2, Rotation2, Vector2};

use crate::{PlanarError, Result};

/// One LED: its id and its centre in the end-effector (EE) frame, mm.
#[derive(Debug, Clone, PartialEq)]
pub struct Led {
    /// Identifier (e.g. "V1").
    pub id: String,
    /// Centre in the EE frame, mm.
    pub position: Point2<f64>,
}

/// A validated LED layout: at least 4 LEDs with unique ids, finite positions not all on
/// one line, and a positive disc radius.
#[derive(Debug, Clone, PartialEq)]
pub struct LedLayout {
    radius: f64,
    leds: Vec<Led>,
}

/// A symmetry of a layout: a rigid motion or reflection, other than the identity, that
/// maps the LED centres onto themselves (to `1e-6` of the layout's size), so that
/// identification from positions alone is ambiguous.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Symmetry {
    /// Rotation angle of the symmetry, rad.
    pub angle: f64,
    /// Whether it is a reflection.
    pub reflection: bool,
    /// `permutation[i]` is the LED that LED i maps to.
    pub permutation: Vec<usize>,
}

impl LedLayout {
    /// Validate and build.
    pub fn new(radius: f64, leds: Vec<Led>) -> Result<Self> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(PlanarError::Invalid {
                name: "radius",
                reason: format!("must be finite and positive, got {radius}"),
            });
        }
        if leds.len() < 4 {
            return Err(PlanarError::NotEnoughLeds {
                needed: 4,
                got: leds.len(),
            });
        }
        for (i, l) in leds.iter().enumerate() {
            if !(l.position.x.is_finite() && l.position.y.is_finite()) {
                return Err(PlanarError::Invalid {
                    name: "LED position",
                    reason: format!("{:?} is not finite", l.id),
                });
            }
            if leds[..i].iter().any(|o| o.id == l.id) {
                return Err(PlanarError::DuplicateId { id: l.id.clone() });
            }
            if let Some(o) = leds[..i]
                .iter()
                .find(|o| (o.position - l.position).norm() < 2.0 * radius)
            {
                return Err(PlanarError::Invalid {
                    name: "LED position",
                    reason: format!("{:?} and {:?} overlap", o.id, l.id),
                });
            }
        }
        let pts: Vec<Point2<f64>> = leds.iter().map(|l| l.position).collect();
        let c = centroid(&pts);
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for p in &pts {
            let d = p - c;
            sxx += d.x * d.x;
            sxy += d.x * d.y;
            syy += d.y * d.y;
        }
        if sxx * syy - sxy * sxy <= 1e-12 * (sxx + syy).powi(2) {
            return Err(PlanarError::Degenerate {
                reason: "the LED centres are collinear".into(),
            });
        }
        Ok(Self { radius, leds })
    }

    /// Disc radius, mm.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The LEDs, in file order.
    pub fn leds(&self) -> &[Led] {
        &self.leds
    }

    /// Number of LEDs.
    pub fn len(&self) -> usize {
        self.leds.len()
    }

    /// Always false (a layout has at least 4 LEDs); for clippy's `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        self.leds.is_empty()
    }

    /// Index of an id.
    pub fn index_of(&self, id: &str) -> Option<usize> {
        self.leds.iter().position(|l| l.id == id)
    }

    /// EE-frame centres.
    pub fn positions(&self) -> Vec<Point2<f64>> {
        self.leds.iter().map(|l| l.position).collect()
    }

    /// Smallest distance between two LED centres, mm.
    pub fn min_spacing(&self) -> f64 {
        let mut d = f64::INFINITY;
        for (i, a) in self.leds.iter().enumerate() {
            for b in &self.leds[i + 1..] {
                d = d.min((a.position - b.position).norm());
            }
        }
        d
    }

    /// The symmetries of the layout (rotations and reflections that map it onto itself).
    /// Empty for a layout that identification can resolve in every orientation.
    pub fn symmetries(&self) -> Vec<Symmetry> {
        let pts = self.positions();
        let c = centroid(&pts);
        let size = pts.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
        let tol = 1e-6 * size.max(1e-12);
        let mut out = Vec::new();
        // Any symmetry fixes the centroid and maps the LED farthest... any LED a to some
        // LED b at the same distance from the centroid: try every (a = 0, b) and both
        // handednesses.
        let a = (0..pts.len())
            .max_by(|&i, &j| (pts[i] - c).norm().total_cmp(&(pts[j] - c).norm()))
            .unwrap_or(0);
        let va = pts[a] - c;
        for pb in &pts {
            let vb = pb - c;
            if ((vb.norm() - va.norm()).abs()) > tol || va.norm() < tol {
                continue;
            }
            for reflection in [false, true] {
                let src = if reflection {
                    Vector2::new(va.x, -va.y)
                } else {
                    va
                };
                let angle = src.y.atan2(src.x);
                let angle = vb.y.atan2(vb.x) - angle;
                let rot = Rotation2::new(angle);
                let map = |p: &Point2<f64>| {
                    let v = p - c;
                    let v = if reflection {
                        Vector2::new(v.x, -v.y)
                    } else {
                        v
                    };
                    c + rot * v
                };
                let mut perm = Vec::with_capacity(pts.len());
                for p in &pts {
                    let q = map(p);
                    match pts.iter().position(|r| (r - q).norm() < tol) {
                        Some(j) => perm.push(j),
                        None => break,
                    }
                }
                let identity = !reflection && perm.iter().enumerate().all(|(i, &j)| i == j);
                if perm.len() == pts.len() && !identity {
                    out.push(Symmetry {
                        angle: Rotation2::new(angle).angle(),
                        reflection,
                        permutation: perm,
                    });
                }
            }
        }
        out
    }
}

fn centroid(pts: &[Point2<f64>]) -> Point2<f64> {
    let s = pts.iter().fold(Vector2::zeros(), |a, p| a + p.coords);
    Point2::from(s / pts.len().max(1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn led(id: &str, x: f64, y: f64) -> Led {
        Led {
            id: id.into(),
            position: Point2::new(x, y),
        }
    }

    #[test]
    fn validation() {
        let ok = vec![
            led("a", 0.0, 0.0),
            led("b", 40.0, 0.0),
            led("c", 0.0, 25.0),
            led("d", 30.0, 35.0),
        ];
        assert!(LedLayout::new(2.5, ok.clone()).is_ok());
        assert!(matches!(
            LedLayout::new(2.5, ok[..3].to_vec()),
            Err(PlanarError::NotEnoughLeds { needed: 4, got: 3 })
        ));
        let mut dup = ok.clone();
        dup[3].id = "a".into();
        assert!(matches!(
            LedLayout::new(2.5, dup),
            Err(PlanarError::DuplicateId { .. })
        ));
        assert!(LedLayout::new(0.0, ok.clone()).is_err());
        let line = vec![
            led("a", 0.0, 0.0),
            led("b", 10.0, 0.0),
            led("c", 20.0, 0.0),
            led("d", 30.0, 0.0),
        ];
        assert!(matches!(
            LedLayout::new(1.0, line),
            Err(PlanarError::Degenerate { .. })
        ));
        let mut overlap = ok;
        overlap[1].position = Point2::new(1.0, 1.0);
        assert!(LedLayout::new(2.5, overlap).is_err());
    }

    #[test]
    fn symmetric_layouts_are_reported() {
        let square = LedLayout::new(
            1.0,
            vec![
                led("a", 0.0, 0.0),
                led("b", 10.0, 0.0),
                led("c", 10.0, 10.0),
                led("d", 0.0, 10.0),
            ],
        )
        .unwrap();
        // The square has 3 rotations and 4 reflections besides the identity.
        assert_eq!(square.symmetries().len(), 7);
        let asym = LedLayout::new(
            1.0,
            vec![
                led("a", 0.0, 0.0),
                led("b", 40.0, 0.0),
                led("c", 0.0, 25.0),
                led("d", 31.0, 37.0),
            ],
        )
        .unwrap();
        assert!(asym.symmetries().is_empty());
        // smocap's m0 marker: (0,0), (0,45), (0,-45), (40,0) is mirror-symmetric.
        let m0 = LedLayout::new(
            2.0,
            vec![
                led("a", 0.0, 0.0),
                led("b", 0.0, 45.0),
                led("c", 0.0, -45.0),
                led("d", 40.0, 0.0),
            ],
        )
        .unwrap();
        let s = m0.symmetries();
        assert_eq!(s.len(), 1);
        assert!(s[0].reflection);
    }
}
