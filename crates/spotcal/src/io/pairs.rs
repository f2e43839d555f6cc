//! The homography pairs file (contract, `spotcal homography`):
//! `{"pairs": [{"image": [u, v], "plane": [x, y]}, ...]}`.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;
use spotcal_geometry::nalgebra::Point2;

use super::{IoError, MAX_MM, MAX_PX, bounded, read_json, to_value};

/// Point correspondences of a homography pairs file.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Pairs {
    /// Image points, px.
    pub image: Vec<Point2<f64>>,
    /// Plane points, mm.
    pub plane: Vec<Point2<f64>>,
}

impl Pairs {
    /// Pairs from two equally long point lists (`None` if their lengths differ).
    pub fn new(image: Vec<Point2<f64>>, plane: Vec<Point2<f64>>) -> Option<Self> {
        (image.len() == plane.len()).then_some(Self { image, plane })
    }
}

/// The pairs file.
#[derive(Serialize, Deserialize)]
struct PairsFile {
    pairs: Vec<PairEntry>,
}

#[derive(Serialize, Deserialize)]
struct PairEntry {
    image: [f64; 2],
    plane: [f64; 2],
}

impl PairsFile {
    fn from_pairs(pairs: &Pairs) -> Self {
        Self {
            pairs: pairs
                .image
                .iter()
                .zip(&pairs.plane)
                .map(|(i, p)| PairEntry {
                    image: [i.x, i.y],
                    plane: [p.x, p.y],
                })
                .collect(),
        }
    }

    fn into_pairs(self, path: &Path) -> Result<Pairs, IoError> {
        let mut image = Vec::with_capacity(self.pairs.len());
        let mut plane = Vec::with_capacity(self.pairs.len());
        for (i, p) in self.pairs.iter().enumerate() {
            for (name, v, max) in [("image", p.image, MAX_PX), ("plane", p.plane, MAX_MM)] {
                for (k, c) in v.iter().enumerate() {
                    bounded(path, &format!("pairs[{i}].{name}[{k}]"), *c, max)?;
                }
            }
            image.push(Point2::new(p.image[0], p.image[1]));
            plane.push(Point2::new(p.plane[0], p.plane[1]));
        }
        Ok(Pairs { image, plane })
    }
}

/// Read `{"pairs": [{"image": [u, v], "plane": [x, y]}, ...]}`.
pub fn read_pairs(path: &Path) -> Result<Pairs, IoError> {
    let file: PairsFile = read_json(path)?;
    file.into_pairs(path)
}

/// The pairs file as JSON (for generators).
pub fn pairs_json(pairs: &Pairs) -> Value {
    to_value(&PairsFile::from_pairs(pairs))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::test_util::scratch;

    #[test]
    fn pairs_round_trip() {
        let image = vec![Point2::new(10.5, 20.25), Point2::new(-3.0, 400.125)];
        let plane = vec![Point2::new(0.0, 0.0), Point2::new(40.0, -12.5)];
        let pairs = Pairs::new(image, plane).unwrap();
        let path = scratch("pairs.json", &pairs_json(&pairs));
        assert_eq!(read_pairs(&path).unwrap(), pairs);
    }
}
