//! Real eye-in-hand data from `../shared/realdata/visp-handeye-2018/` (read in place;
//! skipped with a printed reason when absent): 8 Franka Panda poses `fMe_i` and 8
//! chessboard poses `cMo_i`, with ViSP's published `eMc`.
//!
//! Eye-in-hand, `fMe_i eMc cMo_i = fMo`, is fed to the eye-to-hand form
//! `camera_from_target_i = camera_from_base * base_from_ee_i * ee_from_target` as
//! `oMf fMe_i eMc = cMo_i^-1`: `base_from_ee = fMe_i`, `camera_from_target = cMo_i^-1`,
//! so `ee_from_target = eMc` and `camera_from_base = fMo^-1` (the model's "camera" is
//! the chessboard and its "target" the real camera).

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use spotcal_handeye::{HandEyeConfig, HandEyePose, ResidualFrame, calibrate, pose_residuals, rms};
use spotcal_testkit::visp;

fn rotation_vector(t: &Isometry3<f64>) -> Vector3<f64> {
    t.rotation.scaled_axis()
}

#[test]
fn visp_eye_in_hand() {
    let Some(set) = visp::handeye_set() else {
        return;
    };
    let mut poses = Vec::new();
    let mut f_m_e = Vec::new();
    let mut c_m_o = Vec::new();
    for &(fme, cmo) in &set {
        poses.push(HandEyePose::new(fme, cmo.inverse()));
        f_m_e.push(fme);
        c_m_o.push(cmo);
    }
    // The measured quantity is cMo (the chessboard origin in the camera); fed inverted,
    // its origin is the model's camera origin, so the residuals go in the camera frame.
    let config = HandEyeConfig::default().residual_frame(ResidualFrame::Camera);
    let cal = calibrate(&poses, &config).unwrap();
    let target_frame = calibrate(&poses, &HandEyeConfig::default()).unwrap();
    assert!(cal.converged);
    let e_m_c = cal.ee_from_target;
    let f_m_o = cal.camera_from_base.inverse();
    let closed_emc = cal.closed_form.ee_from_target;
    let closed_fmo = cal.closed_form.camera_from_base.inverse();

    let published = visp::published_emc();
    let park_fmo = Isometry3::from_parts(
        Translation3::new(367.0, -123.8, 91.1),
        UnitQuaternion::from_scaled_axis(Vector3::new(-2.2024, -2.2340, 0.0059)),
    );
    let diff = |a: &Isometry3<f64>, b: &Isometry3<f64>| {
        (
            (a.translation.vector - b.translation.vector).norm(),
            a.rotation.angle_to(&b.rotation),
        )
    };
    let v = |x: Vector3<f64>| format!("({:.4}, {:.4}, {:.4})", x.x, x.y, x.z);
    println!(
        "rotation weight {:.1} mm/rad, {} iterations",
        cal.rotation_weight, cal.iterations
    );
    println!(
        "eMc refined     t {} mm, theta-u {} rad",
        v(e_m_c.translation.vector),
        v(rotation_vector(&e_m_c))
    );
    println!(
        "eMc closed form t {} mm, theta-u {} rad",
        v(closed_emc.translation.vector),
        v(rotation_vector(&closed_emc))
    );
    println!(
        "eMc published   t {} mm, theta-u {} rad",
        v(published.translation.vector),
        v(rotation_vector(&published))
    );
    println!(
        "fMo refined     t {} mm, theta-u {} rad",
        v(f_m_o.translation.vector),
        v(rotation_vector(&f_m_o))
    );
    println!(
        "fMo closed form t {} mm, theta-u {} rad",
        v(closed_fmo.translation.vector),
        v(rotation_vector(&closed_fmo))
    );
    let (dt, dr) = diff(&e_m_c, &published);
    let (dtc, drc) = diff(&closed_emc, &published);
    let (dtf, drf) = diff(&f_m_o, &park_fmo);
    println!(
        "eMc vs published: refined {dt:.3} mm {dr:.5} rad; closed form {dtc:.3} mm {drc:.5} rad"
    );
    println!("fMo vs Park: {dtf:.3} mm {drf:.5} rad");
    let (dtt, drt) = diff(&target_frame.ee_from_target, &published);
    println!(
        "target-frame residuals instead (weight {:.1} mm/rad): eMc t {} mm, {dtt:.3} mm {drt:.5} rad from published",
        target_frame.rotation_weight,
        v(target_frame.ee_from_target.translation.vector)
    );
    let s = cal.std;
    println!(
        "std eMc: rot {} rad, t {} mm; fMo^-1: rot {} rad, t {} mm",
        v(s.ee_from_target.rotation_rad),
        v(s.ee_from_target.translation),
        v(s.camera_from_base.rotation_rad),
        v(s.camera_from_base.translation)
    );
    for (i, r) in cal.residuals.iter().enumerate() {
        println!(
            "pose {}: residual {:.3} mm, {:.3} deg",
            i + 1,
            r.translation.norm(),
            r.rotation_rad.norm().to_degrees()
        );
    }
    println!(
        "RMS residual (camera frame): {:.3} mm, {:.3} deg; closed form {:.3} mm, {:.3} deg",
        cal.rms.translation,
        cal.rms.rotation_rad.to_degrees(),
        rms(&pose_residuals(
            &poses,
            &cal.closed_form,
            ResidualFrame::Camera
        ))
        .translation,
        rms(&pose_residuals(
            &poses,
            &cal.closed_form,
            ResidualFrame::Camera
        ))
        .rotation_rad
        .to_degrees()
    );
    // The cross-check table's metric: spread of fMe_i eMc cMo_i about fMo.
    let (mut st, mut sr) = (0.0, 0.0);
    for (fme, cmo) in f_m_e.iter().zip(&c_m_o) {
        let fmo_i = fme * e_m_c * cmo;
        st += (fmo_i.translation.vector - f_m_o.translation.vector).norm_squared();
        sr += fmo_i.rotation.angle_to(&f_m_o.rotation).powi(2);
    }
    let (st, sr) = ((st / 8.0).sqrt(), (sr / 8.0).sqrt());
    println!(
        "spread of fMe eMc cMo about fMo: {st:.3} mm, {:.3} deg RMS",
        sr.to_degrees()
    );

    assert!(dt < 1.5 && dr < 0.01, "eMc: {dt} mm, {dr} rad");
    assert!(dtf < 5.0 && drf < 0.01, "fMo: {dtf} mm, {drf} rad");
    // The default target-frame residuals weigh the (inverted) data less appropriately;
    // they land about 2.3 mm away, within two standard deviations.
    assert!(
        dtt < 3.0 && drt < 0.01,
        "eMc, target frame: {dtt} mm, {drt} rad"
    );
    assert!(cal.rms.translation < 5.0 && cal.rms.rotation_rad.to_degrees() < 1.0);
    assert!(st < 5.0 && sr.to_degrees() < 1.0);
    for r in &cal.residuals {
        assert!(r.translation.norm() < 10.0 && r.rotation_rad.norm().to_degrees() < 2.0);
    }
}

/// The same set in its natural eye-in-hand form, `AX = XB`: robot poses `fMe_i` and
/// camera measurements `cMo_i` as ViSP gives them, default options.
#[test]
fn visp_eye_in_hand_axxb() {
    let Some(set) = visp::handeye_set() else {
        return;
    };
    let poses: Vec<HandEyePose> = set
        .iter()
        .map(|&(fme, cmo)| HandEyePose::new(fme, cmo))
        .collect();
    let cal = spotcal_handeye::axxb::calibrate(&poses, &HandEyeConfig::default()).unwrap();
    assert!(cal.converged);
    let published = visp::published_emc();
    let e = cal.ee_from_camera;
    let dt = (e.translation.vector - published.translation.vector).norm();
    let dr = e.rotation.angle_to(&published.rotation);
    let c = cal.closed_form.ee_from_camera;
    let dtc = (c.translation.vector - published.translation.vector).norm();
    let drc = c.rotation.angle_to(&published.rotation);
    let s = cal.std.ee_from_camera;
    println!(
        "AX=XB eMc vs published: refined {dt:.3} mm {:.4} deg; Park-Martin {dtc:.3} mm {:.4} deg",
        dr.to_degrees(),
        drc.to_degrees()
    );
    println!(
        "std eMc: t ({:.3}, {:.3}, {:.3}) mm, rot ({:.4}, {:.4}, {:.4}) deg; RMS residual {:.3} mm {:.3} deg",
        s.translation.x,
        s.translation.y,
        s.translation.z,
        s.rotation_rad.x.to_degrees(),
        s.rotation_rad.y.to_degrees(),
        s.rotation_rad.z.to_degrees(),
        cal.rms.translation,
        cal.rms.rotation_rad.to_degrees()
    );
    assert!(dt < 1.5 && dr.to_degrees() < 0.3, "eMc: {dt} mm, {dr} rad");
}
