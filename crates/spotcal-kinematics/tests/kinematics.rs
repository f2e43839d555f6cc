#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]
//! Round trips, both assembly modes, singularities, workspace (property tests on random
//! valid geometries).

use nalgebra::{Point2, Vector2};
use proptest::prelude::*;
use spotcal_kinematics::singular::{leg_sines, measures};
use spotcal_kinematics::workspace::{LegLimits, constant_orientation};
use spotcal_kinematics::{
    Geometry, KinematicsError, Leg, Line2, PlanarPose, direct, inverse, nominal,
};

/// A random valid geometry by construction: fixed edges tangent to a circle of radius
/// 400-700 mm at angles 120 deg apart (+- 15 deg), rails tangent to a circle of radius
/// 120-300 mm at 40-80 deg from their edges, scale 0.02-0.03, offsets +-5 mm.
fn geometry() -> impl Strategy<Value = Geometry> {
    (
        prop::array::uniform3((
            400.0f64..700.0,
            -15.0f64..15.0,
            120.0f64..300.0,
            40.0f64..80.0,
            0.02f64..0.03,
            -5.0f64..5.0,
        )),
        -180.0f64..180.0,
    )
        .prop_map(|(legs, rot0)| {
            let centre = Vector2::new(0.0, 700.0);
            let mk = |i: usize| {
                let (rf, dth, rr, off, k, o) = legs[i];
                let th = (rot0 + 120.0 * i as f64 + dth).to_radians();
                let u = Vector2::new(th.cos(), th.sin());
                let a = Point2::from(centre - Vector2::new(-u.y, u.x) * rf);
                let ps = th + off.to_radians();
                let v = Vector2::new(ps.cos(), ps.sin());
                let b = Point2::from(-Vector2::new(-v.y, v.x) * rr);
                Leg::new(Line2::new(a, u).unwrap(), Line2::new(b, v).unwrap(), k, o)
            };
            Geometry::new([mk(0), mk(1), mk(2)]).unwrap()
        })
}

fn pose() -> impl Strategy<Value = PlanarPose> {
    (-80.0f64..80.0, 620.0f64..780.0, -0.4f64..0.4)
        .prop_map(|(a, b, p)| PlanarPose::new(a, b, p).unwrap())
}

fn close(p: &PlanarPose, q: &PlanarPose) -> f64 {
    (p.a - q.a)
        .hypot(p.b - q.b)
        .max(spotcal_geometry::planar_pose::wrap(p.phi - q.phi).abs() * 1000.0)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// DK(IK(pose)) contains the pose; the other assembly mode also satisfies the IK.
    #[test]
    fn dk_of_ik((g, p) in (geometry(), pose())) {
        let j = inverse(&g, &p).unwrap();
        let sols = direct(&g, &j.readings).unwrap();
        prop_assert!(!sols.is_empty());
        let best = sols.iter().map(|s| close(&s.pose, &p)).fold(f64::INFINITY, f64::min);
        prop_assert!(best < 1e-9, "DK(IK) error {best:e} mm");
        for s in &sols {
            if let Ok(j2) = inverse(&g, &s.pose) {
                for i in 0..3 {
                    // q in mm: 1e-9 mm.
                    prop_assert!((j2.q[i] - j.q[i]).abs() < 1e-9, "mode {:?}: q {} vs {}", s.mode, j2.q[i], j.q[i]);
                }
            }
        }
    }

    /// IK(DK(readings)) gives the readings back for every solution.
    #[test]
    fn ik_of_dk((g, p) in (geometry(), pose()), dm in prop::array::uniform3(-400.0f64..400.0)) {
        let base = inverse(&g, &p).unwrap().readings;
        let m = [base[0] + dm[0], base[1] + dm[1], base[2] + dm[2]];
        for s in direct(&g, &m).unwrap() {
            if let Ok(j) = inverse(&g, &s.pose) {
                for i in 0..3 {
                    prop_assert!((j.q[i] - (g.legs[i].scale * m[i] + g.legs[i].offset)).abs() < 1e-9);
                }
            }
        }
    }

    /// The IK Jacobian matches central differences.
    #[test]
    fn ik_jacobian((g, p) in (geometry(), pose())) {
        let j = spotcal_kinematics::ik::jacobian(&g, &p).unwrap();
        let h = [1e-4, 1e-4, 1e-7];
        for c in 0..3 {
            let mut a = [p.a, p.b, p.phi];
            let mut b = a;
            a[c] += h[c];
            b[c] -= h[c];
            let pa = inverse(&g, &PlanarPose::new(a[0], a[1], a[2]).unwrap()).unwrap().readings;
            let pb = inverse(&g, &PlanarPose::new(b[0], b[1], b[2]).unwrap()).unwrap().readings;
            for r in 0..3 {
                let fd = (pa[r] - pb[r]) / (2.0 * h[c]);
                prop_assert!((fd - j[(r, c)]).abs() < 1e-5 * (1.0 + fd.abs()), "({r},{c}) fd {fd} an {}", j[(r, c)]);
            }
        }
    }

    /// The direct-kinematic measure is the sine of half the angle between the modes.
    #[test]
    fn direct_measure_matches_the_modes((g, p) in (geometry(), pose())) {
        let j = inverse(&g, &p).unwrap();
        let sols = direct(&g, &j.readings).unwrap();
        let m = measures(&g, &p).unwrap().direct.unwrap();
        if sols.len() == 2 {
            let half = spotcal_geometry::planar_pose::wrap(sols[0].pose.phi - sols[1].pose.phi).abs() / 2.0;
            prop_assert!((half.sin() - m).abs() < 1e-9);
        }
    }
}

#[test]
fn singularities_are_detected() {
    let g = nominal();
    // Turn the EE so that rail 1 is parallel to fixed edge 1.
    let phi = g.legs[0].fixed.angle() - g.legs[0].rail.angle();
    let p = PlanarPose::new(0.0, 700.0, phi).unwrap();
    assert!(matches!(
        inverse(&g, &p),
        Err(KinematicsError::Singular { leg: 0, .. })
    ));
    assert!(leg_sines(&g, &p)[0].abs() < 1e-12);
    assert!(spotcal_kinematics::singular::is_singular(&g, &p, 1e-6).unwrap());
    // (alpha, beta) is affine in q and gamma constant: the q where (alpha, beta) = 0 is
    // unreachable; bisect from it to a reachable q to the boundary, where the two
    // assembly modes merge (the direct-kinematic singularity), the measure goes to 0 and
    // the IK Jacobian becomes singular.
    let q0 = inverse(&g, &PlanarPose::new(0.0, 700.0, 0.0).unwrap())
        .unwrap()
        .q;
    let eq = |q: &[f64; 3]| spotcal_kinematics::dk::orientation_equation(&g, q).unwrap();
    let e0 = eq(&q0);
    let mut m = nalgebra::Matrix2x3::zeros();
    for c in 0..3 {
        let mut q = q0;
        q[c] += 1.0;
        let e = eq(&q);
        m[(0, c)] = e[0] - e0[0];
        m[(1, c)] = e[1] - e0[1];
    }
    let dq = m.pseudo_inverse(1e-12).unwrap() * nalgebra::Vector2::new(-e0[0], -e0[1]);
    let qstar = [q0[0] + dq[0], q0[1] + dq[1], q0[2] + dq[2]];
    let to_m = |q: &[f64; 3]| -> [f64; 3] {
        std::array::from_fn(|i| (q[i] - g.legs[i].offset) / g.legs[i].scale)
    };
    assert!(
        direct(&g, &to_m(&qstar)).unwrap().is_empty(),
        "q* should be unreachable"
    );
    let at = |t: f64| -> [f64; 3] { std::array::from_fn(|i| q0[i] + t * (qstar[i] - q0[i])) };
    let reachable = |t: f64| !direct(&g, &to_m(&at(t))).unwrap().is_empty();
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if reachable(mid) { lo = mid } else { hi = mid }
    }
    let mb = to_m(&at(lo));
    let sols = direct(&g, &mb).unwrap();
    let gap = if sols.len() == 2 {
        spotcal_geometry::planar_pose::wrap(sols[0].pose.phi - sols[1].pose.phi).abs()
    } else {
        0.0
    };
    assert!(gap < 1e-5, "modes {gap:e} rad apart at the boundary");
    let p = sols[0].pose;
    let d = measures(&g, &p).unwrap().direct.unwrap();
    assert!(d < 1e-5, "measure {d:e}");
    let j = spotcal_kinematics::ik::jacobian(&g, &p).unwrap();
    let scale = j.column(0).norm() * j.column(1).norm() * j.column(2).norm();
    assert!(
        j.determinant().abs() / scale < 1e-4,
        "det {:e}",
        j.determinant().abs() / scale
    );
    assert!(spotcal_kinematics::singular::is_singular(&g, &p, 1e-4).unwrap());
}

#[test]
fn unreachable_readings_have_no_solution() {
    let g = nominal();
    // Where (alpha, beta) = (0, 0) nothing is reachable (see the singularity test).
    let q0 = inverse(&g, &PlanarPose::new(0.0, 700.0, 0.0).unwrap())
        .unwrap()
        .q;
    let e = spotcal_kinematics::dk::orientation_equation(&g, &q0).unwrap();
    assert!(e[0].hypot(e[1]) > e[2].abs());

    assert!(matches!(
        direct(&g, &[f64::NAN, 0.0, 0.0]),
        Err(KinematicsError::NonFinite { index: 0, .. })
    ));
}

#[test]
fn workspace_polygon_contains_the_centre_and_respects_limits() {
    let g = nominal();
    let j0 = inverse(&g, &PlanarPose::new(0.0, 700.0, 0.0).unwrap()).unwrap();
    let lim: [LegLimits; 3] = std::array::from_fn(|i| {
        LegLimits::new(
            [j0.q[i] - 100.0, j0.q[i] + 100.0],
            [j0.s[i] - 80.0, j0.s[i] + 80.0],
        )
    });
    let poly = constant_orientation(&g, &lim, 0.0).unwrap();
    assert!(poly.len() >= 3);
    // Every vertex is reachable within the limits (to rounding), and the centre is inside.
    for v in &poly {
        let j = inverse(&g, &PlanarPose::new(v.x, v.y, 0.0).unwrap()).unwrap();
        for i in 0..3 {
            assert!(j.q[i] >= lim[i].stroke[0] - 1e-6 && j.q[i] <= lim[i].stroke[1] + 1e-6);
            assert!(j.s[i] >= lim[i].rail[0] - 1e-6 && j.s[i] <= lim[i].rail[1] + 1e-6);
        }
    }
    let inside = |x: f64, y: f64| {
        (0..poly.len()).all(|k| {
            let a = poly[k];
            let b = poly[(k + 1) % poly.len()];
            (b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x) >= -1e-9
        })
    };
    assert!(inside(0.0, 700.0));
    assert!(!inside(0.0, 1200.0));
    let none =
        constant_orientation(&g, &[LegLimits::new([1e5, 1e5 + 1.0], [0.0, 1.0]); 3], 0.0).unwrap();
    assert!(none.is_empty());
}

#[test]
fn nominal_is_valid() {
    let g = nominal();
    assert!(Geometry::new(g.legs).is_ok());
    let j = inverse(&g, &PlanarPose::new(0.0, 700.0, 0.0).unwrap()).unwrap();
    assert_eq!(direct(&g, &j.readings).unwrap().len(), 2);
}

#[test]
fn dk_jacobian_is_the_inverse_and_matches_differences() {
    let g = nominal();
    let p = PlanarPose::new(10.0, 710.0, 0.12).unwrap();
    let jd = spotcal_kinematics::dk::jacobian(&g, &p).unwrap();
    let m = inverse(&g, &p).unwrap().readings;
    for c in 0..3 {
        let h = 1e-3;
        let (mut a, mut b) = (m, m);
        a[c] += h;
        b[c] -= h;
        let pa = spotcal_kinematics::direct_nearest(&g, &a, &p)
            .unwrap()
            .unwrap();
        let pb = spotcal_kinematics::direct_nearest(&g, &b, &p)
            .unwrap()
            .unwrap();
        let fd = [
            (pa.a - pb.a) / (2.0 * h),
            (pa.b - pb.b) / (2.0 * h),
            (pa.phi - pb.phi) / (2.0 * h),
        ];
        for r in 0..3 {
            assert!(
                (fd[r] - jd[(r, c)]).abs() < 1e-6 * (1.0 + fd[r].abs()),
                "({r},{c}) {} vs {}",
                fd[r],
                jd[(r, c)]
            );
        }
    }
}
