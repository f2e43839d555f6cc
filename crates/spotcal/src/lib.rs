#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! [`geometry`], [`spots`], [`render`], [`planar`], [`laser`], [`handeye`] and
//! [`kinematics`] are the domain crates; [`prelude`] names what most programs need.
//! [`overlay`] draws results on images for a person to check. [`handeye_images`] is the
//! pipeline from images of a target to hand-eye calibration (it joins the camera and
//! hand-eye crates).
//! [`commands`] are the contract's JSON commands as library functions (the CLI and the
//! Python bindings call them). [`io`] holds the file formats of the command-line contract (`cli-contract.md`); the
//! domain crates never see paths or JSON.
//!
//! # Conventions
//!
//! Millimetres and radians; pixels x right, y down, the centre of the top-left pixel at
//! (0, 0); frames named `a_from_b` (`p_a = R p_b + t`). See each crate's own
//! `# Conventions` and `docs/conventions.md`.

pub mod commands;
pub mod handeye_images;
pub mod io;
pub mod overlay;

pub use spotcal_camera as camera;
pub use spotcal_geometry as geometry;
pub use spotcal_handeye as handeye;
pub use spotcal_kinematics as kinematics;
pub use spotcal_laser as laser;
pub use spotcal_planar as planar;
pub use spotcal_render as render;
pub use spotcal_spots as spots;

/// The names most programs need.
pub mod prelude {
    pub use spotcal_geometry::GeometryError;
    pub use spotcal_geometry::camera::{Camera, Distortion, Intrinsics};
    pub use spotcal_geometry::homography::{
        Homography, MlConfig, MlEstimate, MsacConfig, dlt, estimate, harker, msac, refine_ml,
    };
    pub use spotcal_geometry::nalgebra::{Point2, Point3, Vector2, Vector3};
    pub use spotcal_spots::{Detector, DetectorConfig, Frame, Spot};
}
