//! Image -> plane homography from point pairs (Harker-O'Leary + ML refinement), with the
//! reprojection RMS and the uncertainty of a mapped point.
//!
//! `cargo run --release -p spotcal --example homography`

use spotcal::prelude::*;

fn main() -> Result<(), GeometryError> {
    // A plane seen by a camera: points on a 100 mm grid and where a tilted camera sees them.
    let truth = Homography::from_image_from_plane(spotcal::geometry::nalgebra::Matrix3::new(
        4.0, 0.3, 320.0, -0.2, 3.8, 240.0, 0.0004, 0.0006, 1.0,
    ))?;
    let plane: Vec<Point2<f64>> = (0..12)
        .map(|k| Point2::new((k % 4) as f64 * 33.0, (k / 4) as f64 * 40.0))
        .collect();
    let image: Vec<Point2<f64>> = plane
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let q = truth.to_image(p).unwrap_or(*p);
            // A little deterministic "noise".
            Point2::new(
                q.x + 0.3 * (k as f64).sin(),
                q.y + 0.3 * (k as f64 * 1.7).cos(),
            )
        })
        .collect();
    let est = estimate(&image, &plane)?;
    println!("plane_from_image:\n{}", est.homography.plane_from_image());
    println!("reprojection RMS {:.3} px", est.rms_px);
    Ok(())
}
