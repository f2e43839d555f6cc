//! The paper-scale planar scene shared by the end-to-end tests, the benchmark and the
//! studies: 7 LEDs in an asymmetric layout, a 1024 x 768 camera with f = 2048 px, 800 mm from the plate
//! (2.56 px/mm: a ~400 mm field), tilted about x and rolled 0.3 rad, looking at
//! FF (30, 720) mm.

use nalgebra::{Isometry3, Matrix3, Point2, Translation3, UnitQuaternion, Vector3};
use spotcal_geometry::camera::Intrinsics;
use spotcal_planar::{Led, LedLayout};

/// Image width, px.
pub const W: u32 = 1024;
/// Image height, px.
pub const H: u32 = 768;

/// The layout, with LED radius `radius` mm.
pub fn layout(radius: f64) -> LedLayout {
    let p = [
        (0.0, 0.0),
        (60.0, 0.0),
        (0.0, 45.0),
        (35.0, 70.0),
        (75.0, 40.0),
        (20.0, 22.0),
        (-25.0, 55.0),
    ];
    LedLayout::new(
        radius,
        p.iter()
            .enumerate()
            .map(|(i, &(x, y))| Led {
                id: format!("V{}", i + 1),
                position: Point2::new(x, y),
            })
            .collect(),
    )
    .unwrap()
}

/// `image_from_ff` of the camera tilted by `tilt_deg`.
pub fn image_from_ff(tilt_deg: f64) -> Matrix3<f64> {
    let k = Intrinsics::new(2048.0, 2048.0, 0.0, 511.5, 383.5).unwrap();
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), tilt_deg.to_radians())
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3);
    let look = rot * Vector3::new(30.0, 720.0, 0.0);
    let cam = Isometry3::from_parts(
        Translation3::from(Vector3::new(0.0, 0.0, 800.0) - look),
        rot,
    );
    let r = cam.rotation.to_rotation_matrix();
    k.matrix()
        * Matrix3::from_columns(&[
            r.matrix().column(0).into_owned(),
            r.matrix().column(1).into_owned(),
            cam.translation.vector,
        ])
}

/// The real ukatc dot grid's layout (`../shared/realdata/ukatc-dotgrid/`): 45 x 28 dots at
/// 0.5 mm pitch, radius 0.1 mm, ids `d{row}_{column}`.
pub fn ukatc_layout() -> LedLayout {
    let leds = (0..45 * 28)
        .map(|i| Led {
            id: format!("d{}_{}", i / 45, i % 45),
            position: Point2::new(0.5 * (i % 45) as f64, 0.5 * (i / 45) as f64),
        })
        .collect();
    LedLayout::new(0.1, leds).unwrap()
}

/// A layout of discs of `radius` mm at `points` (EE frame, mm), ids `L0`, `L1`, ...
pub fn numbered_layout(radius: f64, points: &[(f64, f64)]) -> LedLayout {
    let leds = points
        .iter()
        .enumerate()
        .map(|(i, &(x, y))| Led {
            id: format!("L{i}"),
            position: Point2::new(x, y),
        })
        .collect();
    LedLayout::new(radius, leds).unwrap()
}

/// Issue 14's scene for renders by [`crate::exact_render`]: 7 LEDs of 2.5 mm radius in
/// another asymmetric layout than [`layout`], seen by a 1280 x 1024 camera with
/// f = 1350 px from 760 mm (4.4 px LED radius).
pub mod small_leds {
    use nalgebra::{Matrix3, Vector3};
    use spotcal_planar::LedLayout;

    use super::numbered_layout;

    /// Image width, px.
    pub const W: usize = 1280;
    /// Image height, px.
    pub const H: usize = 1024;
    /// LED radius, mm.
    pub const RADIUS: f64 = 2.5;

    /// The layout (ids `L0`..`L6`).
    pub fn layout() -> LedLayout {
        numbered_layout(
            RADIUS,
            &[
                (0.0, 0.0),
                (42.0, 3.0),
                (-5.0, 38.0),
                (30.0, 47.0),
                (55.0, 30.0),
                (18.0, 20.0),
                (-30.0, 22.0),
            ],
        )
    }

    /// `image_from_ff`: principal point at the centre, the plate 760 mm away, rolled by
    /// `roll` rad and tilted `tilt_deg` degrees about x.
    pub fn image_from_ff(tilt_deg: f64, roll: f64) -> Matrix3<f64> {
        let k = Matrix3::new(1350.0, 0.0, 639.5, 0.0, 1350.0, 511.5, 0.0, 0.0, 1.0);
        let t = tilt_deg.to_radians();
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, t.cos(), -t.sin(), 0.0, t.sin(), t.cos());
        let rz = Matrix3::new(
            roll.cos(),
            -roll.sin(),
            0.0,
            roll.sin(),
            roll.cos(),
            0.0,
            0.0,
            0.0,
            1.0,
        );
        let r = rx * rz;
        k * Matrix3::from_columns(&[
            r.column(0).into(),
            r.column(1).into(),
            Vector3::new(0.0, 0.0, 760.0),
        ])
    }
}
