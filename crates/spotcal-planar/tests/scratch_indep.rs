#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
use nalgebra::{Matrix3, Point2, Vector3};
use spotcal_planar::{
    CalibrationConfig, CalibrationMethod, Led, LedLayout, PlanarPose, calibrate, measure,
};
use spotcal_spots::{Detector, DetectorConfig, Frame, Spot};

const W: usize = 1280;
const H: usize = 1024;
const R: f64 = 2.5;

fn layout() -> LedLayout {
    let p = [
        (0.0, 0.0),
        (42.0, 3.0),
        (-5.0, 38.0),
        (30.0, 47.0),
        (55.0, 30.0),
        (18.0, 20.0),
        (-30.0, 22.0),
    ];
    LedLayout::new(
        R,
        p.iter()
            .enumerate()
            .map(|(i, &(x, y))| Led {
                id: format!("L{i}"),
                position: Point2::new(x, y),
            })
            .collect(),
    )
    .unwrap()
}

fn image_from_ff(tilt_deg: f64, roll: f64) -> Matrix3<f64> {
    let (f, cx, cy) = (1350.0, 639.5, 511.5);
    let k = Matrix3::new(f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0);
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
    let m = Matrix3::from_columns(&[
        r.column(0).into(),
        r.column(1).into(),
        Vector3::new(0.0, 0.0, 760.0),
    ]);
    k * m
}

/// Gauss-Hermite nodes/weights (6 points, physicists'), for E[f(sigma z)], z ~ N(0,1).
fn gh() -> Vec<(f64, f64)> {
    let x = [
        -2.350604973674492,
        -1.335849074013697,
        -0.4360774119276165,
        0.4360774119276165,
        1.335849074013697,
        2.350604973674492,
    ];
    let w = [
        0.004530009905508846,
        0.1570673203228566,
        0.7246295952243925,
        0.7246295952243925,
        0.1570673203228566,
        0.004530009905508846,
    ];
    let s = std::f64::consts::PI.sqrt();
    x.iter()
        .zip(w.iter())
        .map(|(&x, &w)| (x * std::f64::consts::SQRT_2, w / s))
        .collect()
}

fn render_indep(h: &Matrix3<f64>, centres: &[Point2<f64>], sigma: f64) -> Vec<f64> {
    let d: Vec<_> = centres
        .iter()
        .map(|c| spotcal_testkit::exact_render::PlaneDisc {
            centre: *c,
            radius: R,
            amplitude: 200.0,
        })
        .collect();
    spotcal_testkit::exact_render::render(W, H, h, &d, 10.0, sigma)
}

fn own(h: &Matrix3<f64>, centres: &[Point2<f64>], sigma: f64) -> Vec<f64> {
    use spotcal_render::{PlaneDisc, SpotScene, render};
    let mut s = SpotScene::new(W as u32, H as u32)
        .image_from_plane(*h)
        .background(10.0)
        .blur_sigma(sigma)
        .noise_sigma(0.0)
        .max_value(1e9);
    for c in centres {
        s = s.plane_disc(PlaneDisc {
            centre: *c,
            radius: R,
            amplitude: 200.0,
        });
    }
    {
        use rand::SeedableRng;
        render(&s, &mut rand_chacha::ChaCha8Rng::seed_from_u64(1)).unwrap()
    }
}

fn spots(img: &[f64]) -> Vec<Spot> {
    let data: Vec<u16> = img
        .iter()
        .map(|v| (v * 257.0).round().clamp(0.0, 65535.0) as u16)
        .collect();
    let f = Frame::gray16(W, H, data).unwrap();
    let mut d = DetectorConfig::default();
    d = d.min_area(3);
    Detector::new(d).unwrap().detect(&f).unwrap()
}

#[test]
fn scratch() {
    let l = layout();
    let poses: Vec<PlanarPose> = (0..16)
        .map(|k| {
            let a = -60.0 + 8.0 * k as f64;
            let b = 55.0 - 7.0 * k as f64;
            let phi = -3.0 + 0.37 * k as f64;
            PlanarPose::new(a, b, phi).unwrap()
        })
        .collect();
    for (which, rend) in [(
        "own",
        own as fn(&Matrix3<f64>, &[Point2<f64>], f64) -> Vec<f64>,
    )] {
        for tilt in [10.0, 20.0, 30.0] {
            let h = image_from_ff(tilt, 0.4);
            let cal_pose = PlanarPose::new(0.0, 0.0, 0.0).unwrap();
            let cs: Vec<_> = l.positions().iter().map(|p| cal_pose.apply(p)).collect();
            let cal_spots = spots(&rend(&h, &cs, 0.9));
            {
                // centre errors against the exact disc-image centres
                let hi = h.try_inverse().unwrap();
                let mut line = format!("{which} tilt {tilt} centre errors:");
                for c in &cs {
                    let q = nalgebra::Matrix3::new(
                        1.0,
                        0.0,
                        -c.x,
                        0.0,
                        1.0,
                        -c.y,
                        -c.x,
                        -c.y,
                        c.x * c.x + c.y * c.y - R * R,
                    );
                    let cc = hi.transpose() * q * hi;
                    let a = nalgebra::Matrix2::new(cc[(0, 0)], cc[(0, 1)], cc[(1, 0)], cc[(1, 1)]);
                    let e = -(a.try_inverse().unwrap()
                        * nalgebra::Vector2::new(cc[(0, 2)], cc[(1, 2)]));
                    let s = cal_spots
                        .iter()
                        .min_by(|p, q| {
                            (p.centre.coords - e)
                                .norm()
                                .total_cmp(&(q.centre.coords - e).norm())
                        })
                        .unwrap();
                    let d = s.centre.coords - e;
                    line += &format!(" ({:+.4},{:+.4} {:?})", d.x, d.y, s.method);
                }
                eprintln!("{line}");
            }
            for method in [CalibrationMethod::Contours, CalibrationMethod::CentreMl] {
                let cal = calibrate(
                    &cal_spots,
                    &l,
                    cal_pose,
                    &CalibrationConfig::default().method(method),
                )
                .unwrap();
                let (mut ea, mut eb, mut ep) = (0.0, 0.0, 0.0);
                for p in &poses {
                    let cs: Vec<_> = l.positions().iter().map(|q| p.apply(q)).collect();
                    let m = measure(&spots(&rend(&h, &cs, 0.9)), &cal, 0.01).unwrap();
                    ea += (m.pose.a - p.a).powi(2);
                    eb += (m.pose.b - p.b).powi(2);
                    ep += spotcal_planar::wrap(m.pose.phi - p.phi).powi(2);
                }
                let n = poses.len() as f64;
                eprintln!(
                    "{which} tilt {tilt}: {method:?}: a {:.2} um b {:.2} um phi {:.1} urad (cal rms {:.4} px)",
                    1e3 * (ea / n).sqrt(),
                    1e3 * (eb / n).sqrt(),
                    1e6 * (ep / n).sqrt(),
                    cal.rms_px
                );
            }
        }
    }
}
