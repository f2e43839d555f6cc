//! The simulated robot of the kinematic-calibration tests, studies and benches: a "true"
//! PDTPM near the nominal one, and poses in its central workspace.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use spotcal_geometry::PlanarPose;
use spotcal_kinematics::{Geometry, nominal};

/// The nominal (`spotcal_kinematics::nominal`) with every fixed edge and rail line moved
/// by up to 1 mm and turned by up to 0.3 deg, every scale off by up to 0.5 % and every
/// offset by up to 0.5 mm, uniformly.
pub fn perturbed_truth(rng: &mut ChaCha8Rng) -> Geometry {
    let mut p = nominal().params();
    for leg in 0..3 {
        let k = leg * 8;
        for c in [0, 1, 3, 4] {
            p[k + c] += rng.random_range(-1.0..1.0);
        }
        p[k + 2] += rng.random_range(-0.3f64..0.3).to_radians();
        p[k + 5] += rng.random_range(-0.3f64..0.3).to_radians();
        p[k + 6] *= 1.0 + rng.random_range(-0.005..0.005);
        p[k + 7] += rng.random_range(-0.5..0.5);
    }
    // Small perturbations of a valid geometry stay valid.
    Geometry::from_params(&p).expect("a perturbed nominal is a valid geometry")
}

/// Poses in the central workspace: a in [-60, 60] mm, b in [640, 760] mm, phi in
/// [-0.35, 0.35] rad, uniformly, drawn in that order per pose.
pub fn central_poses(rng: &mut ChaCha8Rng, n: usize) -> Vec<PlanarPose> {
    (0..n)
        .map(|_| {
            let a = rng.random_range(-60.0..60.0);
            let b = rng.random_range(640.0..760.0);
            let phi = rng.random_range(-0.35..0.35);
            PlanarPose::new(a, b, phi).expect("finite pose")
        })
        .collect()
}
