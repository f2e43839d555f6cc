//! The LED layout file (contract, "LED layout file (`--layout FILE`)"):
//! `{"radius": r, "leds": [{"id", "x", "y"}, ...]}`, LED centres in the EE frame, mm.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;
use spotcal_geometry::nalgebra::Point2;
use spotcal_planar::{Led, LedLayout};

use super::{IoError, MAX_MM, bounded, field_err, to_value};

/// The layout file, also embedded in the calibration file.
#[derive(Serialize, Deserialize)]
pub(super) struct LayoutFile {
    radius: f64,
    leds: Vec<LedEntry>,
}

#[derive(Serialize, Deserialize)]
struct LedEntry {
    id: String,
    x: f64,
    y: f64,
}

impl LayoutFile {
    /// The file form of a layout.
    pub(super) fn from_layout(l: &LedLayout) -> Self {
        Self {
            radius: l.radius(),
            leds: l
                .leds()
                .iter()
                .map(|x| LedEntry {
                    id: x.id.clone(),
                    x: x.position.x,
                    y: x.position.y,
                })
                .collect(),
        }
    }

    /// The layout, validated by [`LedLayout::new`]; its errors name `field`.
    pub(super) fn into_layout(self, path: &Path, field: &str) -> Result<LedLayout, IoError> {
        // `field` is the layout's place in the file: "" at the top level.
        let name = |f: String| {
            if field.is_empty() {
                f
            } else {
                format!("{field}.{f}")
            }
        };
        bounded(path, &name("radius".into()), self.radius, MAX_MM)?;
        for (i, l) in self.leds.iter().enumerate() {
            bounded(path, &name(format!("leds[{i}].x")), l.x, MAX_MM)?;
            bounded(path, &name(format!("leds[{i}].y")), l.y, MAX_MM)?;
        }
        let leds = self
            .leds
            .into_iter()
            .map(|l| Led {
                id: l.id,
                position: Point2::new(l.x, l.y),
            })
            .collect();
        let whole = if field.is_empty() { "leds" } else { field };
        LedLayout::new(self.radius, leds).map_err(|e| field_err(path, whole, e))
    }
}

/// Read an LED layout file `{"radius": r, "leds": [{"id", "x", "y"}, ...]}`.
pub fn read_layout(path: &Path) -> Result<LedLayout, IoError> {
    parse_layout(&super::read_text(path)?, path)
}

/// [`read_layout`] on the file's text, already read (`path` names it in errors).
pub fn parse_layout(text: &str, path: &Path) -> Result<LedLayout, IoError> {
    let f: LayoutFile = super::parse_json(text, path)?;
    f.into_layout(path, "")
}

/// A layout as JSON.
pub fn layout_json(l: &LedLayout) -> Value {
    to_value(&LayoutFile::from_layout(l))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::test_util::scratch;

    #[test]
    fn layout_round_trips() {
        let leds = vec![
            Led {
                id: "V1".into(),
                position: Point2::new(0.0, 0.0),
            },
            Led {
                id: "V2".into(),
                position: Point2::new(40.0, -3.25),
            },
            Led {
                id: "V3".into(),
                position: Point2::new(7.5, 31.0),
            },
            Led {
                id: "V4".into(),
                position: Point2::new(-12.125, 20.0),
            },
        ];
        let layout = LedLayout::new(2.5, leds).unwrap();
        let path = scratch("layout.json", &layout_json(&layout));
        assert_eq!(read_layout(&path).unwrap(), layout);
    }
}
