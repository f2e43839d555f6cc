//! `spotcal camera calibrate` against the contract, on the ViSP circle-grid photos
//! (`../shared/realdata/visp-circles/`, read in place; skipped when absent).

// Tests may panic on a broken invariant: that is a failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

mod common;
use common::{assert_bad_input, json, spotcal};
use spotcal_testkit::realdata;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("spotcal-camera-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The ViSP grid's target file, one of its own per call (the tests run at once).
fn target() -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static CALLS: AtomicUsize = AtomicUsize::new(0);
    let p = dir().join(format!(
        "target-{}.json",
        CALLS.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::write(
        &p,
        r#"{"kind": "circle-grid", "rows": 6, "cols": 6, "pitch": 34.0, "radius": 11.4}"#,
    )
    .unwrap();
    p
}

fn photos() -> Option<Vec<String>> {
    (1..=5)
        .map(|k| {
            realdata(&format!("visp-circles/circles-0{k}.jpg")).map(|p| p.display().to_string())
        })
        .collect()
}

#[test]
fn calibrates_the_visp_photos_in_every_format() {
    let Some(photos) = photos() else {
        return;
    };
    let t = target();
    let out = dir().join("camera.json");
    let args = calibrate_args(&t, &photos, &["-o".into(), out.display().to_string()]);
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let v = json(&spotcal(&argv));
    for field in [
        "image_size",
        "camera_matrix",
        "dist_coeffs",
        "model",
        "rms_px",
        "std",
        "views",
        "cross_validation",
    ] {
        assert!(!v[field].is_null(), "missing {field}");
    }
    assert_eq!(v["model"], "k1");
    assert_eq!(v["image_size"], serde_json::json!([320, 240]));
    assert!(v["rms_px"].as_f64().unwrap() <= 0.305);
    let views = v["views"].as_array().unwrap();
    assert_eq!(views.len(), 5);
    for view in views {
        assert_eq!(view["used"], true);
        assert_eq!(view["points"], 36);
        // The 6 x 6 grid looks the same turned by a quarter: each pose holds up to that.
        assert_eq!(view["ambiguous"], true);
        assert_eq!(view["outlier_view"], false);
        assert!(view["camera_from_target"]["rotation"].is_array());
        assert!(view["std"]["translation"][2].as_f64().unwrap() > 0.0);
    }
    assert!(v["cross_validation"]["heldout_rms_px"].as_f64().unwrap() > 0.0);
    // The output is an intrinsics file; so are the YAML forms.
    let cam = spotcal::io::read_intrinsics(&out).unwrap();
    assert!((cam.intrinsics.fu - v["camera_matrix"][0][0].as_f64().unwrap()).abs() < 1e-9);
    for format in ["opencv", "ros"] {
        let path = dir().join(format!("camera-{format}.yaml"));
        let mut a = args.clone();
        let n = a.len();
        a[n - 1] = path.display().to_string();
        a.extend(["--format".into(), format.into()]);
        let argv: Vec<&str> = a.iter().map(String::as_str).collect();
        json(&spotcal(&argv));
        let back = spotcal::io::read_intrinsics(&path).unwrap();
        // The YAML reader's float parsing may differ in the last bit.
        let (a, b) = (back.intrinsics.matrix(), cam.intrinsics.matrix());
        assert!((a - b).amax() < 1e-9, "{format}: {a} {b}");
        let (da, db) = (back.distortion.to_opencv(), cam.distortion.to_opencv());
        assert!(
            da.iter().zip(&db).all(|(x, y)| (x - y).abs() < 1e-12),
            "{format}"
        );
        assert_eq!(back.image_size, cam.image_size);
    }
}

#[test]
fn bad_targets_and_images_exit_2_with_one_line() {
    let d = dir();
    let bad = d.join("bad-target.json");
    std::fs::write(
        &bad,
        r#"{"kind": "checkerboard", "rows": 6, "cols": 6, "pitch": 34.0, "radius": 11.4}"#,
    )
    .unwrap();
    let img = d.join("tiny.png");
    image::GrayImage::new(8, 8).save(&img).unwrap();
    assert_bad_input(
        &spotcal(&[
            "camera",
            "calibrate",
            "--target",
            bad.to_str().unwrap(),
            img.to_str().unwrap(),
        ]),
        "kind",
    );
    let t = target();
    let other = d.join("other.png");
    image::GrayImage::new(9, 8).save(&other).unwrap();
    assert_bad_input(
        &spotcal(&[
            "camera",
            "calibrate",
            "--target",
            t.to_str().unwrap(),
            img.to_str().unwrap(),
            other.to_str().unwrap(),
        ]),
        "other.png",
    );
    // Blank images: no view has the target.
    assert_bad_input(
        &spotcal(&[
            "camera",
            "calibrate",
            "--target",
            t.to_str().unwrap(),
            img.to_str().unwrap(),
        ]),
        "not enough views",
    );
    assert_bad_input(
        &spotcal(&[
            "camera",
            "calibrate",
            "--target",
            t.to_str().unwrap(),
            img.to_str().unwrap(),
            "--model",
            "fisheye",
        ]),
        "--model",
    );
}

/// The attribute `name` of an SVG tag's text (`circle cx="1" r="2" ...`).
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let at = tag.find(&format!(" {name}=\""))? + name.len() + 3;
    tag[at..].split('"').next()
}

/// The SVG's tags of one kind (the text after `<`, e.g. `circle cx=...`).
fn tags<'a>(svg: &'a str, kind: &str) -> Vec<&'a str> {
    svg.split('<')
        .filter(|t| t.starts_with(kind) && t[kind.len()..].starts_with(' '))
        .collect()
}

/// The SVG's texts, trimmed.
fn texts(svg: &str) -> Vec<&str> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..];
            Some(body[..body.find("</text>")?].trim())
        })
        .collect()
}

/// The views of the plot test, written to the scratch directory: photo 1 with one
/// circle (at (143, 66), radius 12) moved 1 px right, an outlier centre; photos 2-5;
/// photo 2 stretched 1.15 x horizontally about its centre (a different camera), an
/// outlier view; a blank image, a view not identified.
fn plot_views(photos: &[String]) -> Vec<String> {
    let d = dir();
    let mut moved = image::open(&photos[0]).unwrap().to_luma8();
    let orig = moved.clone();
    for y in 50..82 {
        for x in 131..163 {
            moved.put_pixel(x, y, *orig.get_pixel(x - 1, y));
        }
    }
    let moved_path = d.join("moved-circle.png");
    moved.save(&moved_path).unwrap();
    let two = image::open(&photos[1]).unwrap().to_luma8();
    let wide = image::imageops::resize(&two, 368, 240, image::imageops::FilterType::Triangle);
    let stretched = image::imageops::crop_imm(&wide, 24, 0, 320, 240).to_image();
    let stretched_path = d.join("stretched.png");
    stretched.save(&stretched_path).unwrap();
    let blank_path = d.join("blank.png");
    image::GrayImage::from_pixel(320, 240, image::Luma([200]))
        .save(&blank_path)
        .unwrap();
    let mut views = vec![moved_path.display().to_string()];
    views.extend(photos[1..].iter().cloned());
    views.push(stretched_path.display().to_string());
    views.push(blank_path.display().to_string());
    views
}

fn calibrate_args(t: &std::path::Path, views: &[String], extra: &[String]) -> Vec<String> {
    let mut args: Vec<String> = ["camera", "calibrate", "--model", "k1", "--target"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.push(t.display().to_string());
    args.extend(views.iter().cloned());
    args.extend(extra.iter().cloned());
    args
}

#[test]
fn the_plot_shows_every_centre_outlier_and_view() {
    let Some(photos) = photos() else {
        return;
    };
    let t = target();
    let views = plot_views(&photos);
    let plot = dir().join("plot.svg");
    let args = calibrate_args(&t, &views, &["--plot".into(), plot.display().to_string()]);
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let v = json(&spotcal(&argv));
    let report = v["views"].as_array().unwrap();
    assert_eq!(report.len(), 7);
    // The scene is what it says: an outlier centre in view 0, view 5 an outlier view,
    // view 6 not identified.
    assert_eq!(report[0]["used"], true);
    assert!(
        !report[0]["outliers"].as_array().unwrap().is_empty(),
        "{}",
        report[0]
    );
    assert_eq!(report[5]["used"], false);
    assert_eq!(report[5]["outlier_view"], true);
    assert!(
        report
            .iter()
            .all(|r| r["used"] != r["outlier_view"] || r["points"] == 0)
    );
    assert!(
        report[5]["error"]
            .as_str()
            .unwrap()
            .starts_with("outlier view"),
        "{}",
        report[5]
    );
    assert_eq!(report[6]["used"], false);
    assert_eq!(report[6]["points"], 0);
    let points = |used: bool| -> u64 {
        report
            .iter()
            .filter(|r| r["used"] == used)
            .map(|r| r["points"].as_u64().unwrap())
            .sum()
    };
    let outliers: usize = report
        .iter()
        .map(|r| r["outliers"].as_array().unwrap().len())
        .sum();

    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(80)]);
    assert!(svg.trim_end().ends_with("</svg>"));
    // Detected centres are filled circles of radius 2 (the legend's are of radius 3):
    // in a view's colour when the view was used, grey (#A0A0A0) when not.
    let dots = tags(&svg, "circle");
    let used_dots = dots
        .iter()
        .filter(|c| {
            attr(c, "r") == Some("2") && !matches!(attr(c, "fill"), Some("none" | "#A0A0A0"))
        })
        .count();
    let grey_dots = dots
        .iter()
        .filter(|c| attr(c, "r") == Some("2") && attr(c, "fill") == Some("#A0A0A0"))
        .count();
    assert_eq!(used_dots as u64, points(true), "centres of used views");
    assert_eq!(used_dots, 180);
    assert_eq!(grey_dots as u64, points(false), "centres of views not used");
    assert_eq!(grey_dots, 36);
    // Outlier centres are red crosses (two lines each), one more in the legend.
    let red = tags(&svg, "line")
        .iter()
        .filter(|l| attr(l, "stroke") == Some("#FF0000"))
        .count();
    assert_eq!(red, 2 * (outliers + 1), "red crosses");
    // The residual scale is stated, and it keeps the longest residual within 3 % of the
    // image width: a view without outliers has a residual at least its RMS.
    let caption = "detected centres and residuals x ";
    let at = svg.find(caption).expect("the scale is in the caption") + caption.len();
    let scale: f64 = svg[at..]
        .split(|c: char| c != '.' && !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(scale > 0.0);
    // Residuals are two-point lines from a centre's dot: one per centre of a used view
    // that is not an outlier, the longest 1.2-3 % of the image's width on the page
    // (a 1, 2, 5 step below 3 %; the ends are rounded to whole pixels).
    let starts: std::collections::HashSet<(i64, i64)> = dots
        .iter()
        .filter(|c| attr(c, "r") == Some("2"))
        .map(|c| {
            let at = |n| attr(c, n).unwrap().parse::<i64>().unwrap();
            (at("cx"), at("cy"))
        })
        .collect();
    let lines: Vec<f64> = tags(&svg, "polyline")
        .iter()
        .filter_map(|l| {
            let p: Vec<(i64, i64)> = attr(l, "points")?
                .split_whitespace()
                .map(|xy| {
                    let (x, y) = xy.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect();
            (p.len() == 2 && starts.contains(&p[0]))
                .then(|| ((p[1].0 - p[0].0) as f64).hypot((p[1].1 - p[0].1) as f64))
        })
        .collect();
    assert_eq!(
        lines.len() as u64,
        points(true) - outliers as u64,
        "residual lines"
    );
    let image_rect = tags(&svg, "rect")
        .into_iter()
        .find(|r| attr(r, "fill") == Some("none") && attr(r, "stroke") == Some("#000000"))
        .unwrap();
    let page_w: f64 = attr(image_rect, "width").unwrap().parse().unwrap();
    let longest = lines.iter().copied().fold(0.0, f64::max);
    assert!(
        longest <= 0.03 * page_w + 1.5 && longest >= 0.012 * page_w - 1.5,
        "longest residual {longest} px on the page, image {page_w} px wide"
    );
    let worst = report
        .iter()
        .filter(|r| r["used"] == true && r["outliers"].as_array().unwrap().is_empty())
        .map(|r| r["rms_px"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(worst > 0.0);
    assert!(scale * worst <= 0.03 * 320.0, "scale {scale}, RMS {worst}");
    assert!(svg.contains(&format!(
        "residual (detected - model) x {}",
        &svg[at..].split(' ').next().unwrap()
    )));
    // Every view is labelled with its image; the outlier view and the view not used
    // are marked in their rows.
    for name in [
        "moved-circle.png",
        "circles-03.jpg",
        "stretched.png",
        "blank.png",
    ] {
        assert!(svg.contains(name), "{name}");
    }
    let texts = texts(&svg);
    let count = |t: &str| texts.iter().filter(|x| **x == t).count();
    assert_eq!(count("outlier view: left out of the fit"), 1);
    assert_eq!(count("not used"), 1);
    // Same input, same bytes.
    let again = dir().join("plot-again.svg");
    let args = calibrate_args(&t, &views, &["--plot".into(), again.display().to_string()]);
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    json(&spotcal(&argv));
    assert_eq!(std::fs::read(&again).unwrap(), svg.as_bytes());
}

#[test]
fn an_unwritable_plot_path_exits_2_and_writes_nothing() {
    let Some(photos) = photos() else {
        return;
    };
    let t = target();
    let out = dir().join("unwritten.json");
    let _ = std::fs::remove_file(&out);
    let plot = dir().join("no-such-dir").join("plot.svg");
    let args = calibrate_args(
        &t,
        &photos,
        &[
            "--plot".into(),
            plot.display().to_string(),
            "-o".into(),
            out.display().to_string(),
        ],
    );
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let run = spotcal(&argv);
    assert_bad_input(&run, &plot.display().to_string());
    assert!(run.stdout.is_empty(), "no report on stdout");
    assert!(!out.exists(), "no calibration file");
}

#[test]
fn a_failed_calibration_writes_no_plot() {
    let d = dir();
    let blank = d.join("blank-for-plot.png");
    image::GrayImage::new(8, 8).save(&blank).unwrap();
    let plot = d.join("never.svg");
    let _ = std::fs::remove_file(&plot);
    let t = target();
    assert_bad_input(
        &spotcal(&[
            "camera",
            "calibrate",
            "--target",
            t.to_str().unwrap(),
            blank.to_str().unwrap(),
            "--plot",
            plot.to_str().unwrap(),
        ]),
        "not enough views",
    );
    assert!(!plot.exists());
}

/// `--skew`: the report says the skew was fitted, gives its sigma, and puts it in the
/// camera matrix; without it the skew is 0 and has no sigma.
#[test]
fn skew_is_fitted_on_request() {
    let Some(photos) = photos() else {
        return;
    };
    let t = target();
    let run = |extra: &[&str]| {
        let extra: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        let args = calibrate_args(&t, &photos, &extra);
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        json(&spotcal(&argv))
    };
    let with = run(&["--skew"]);
    let without = run(&[]);
    assert_eq!(with["skew_fitted"], true);
    assert_eq!(without["skew_fitted"], false);
    let s = with["std"]["skew"].as_f64().unwrap();
    assert!(s > 0.0 && s.is_finite());
    assert!(without["std"].get("skew").is_none());
    assert_eq!(without["camera_matrix"][0][1].as_f64().unwrap(), 0.0);
    let skew = with["camera_matrix"][0][1].as_f64().unwrap();
    assert!(
        skew != 0.0 && skew.abs() < 10.0 * s,
        "skew {skew} sigma {s}"
    );
    // One parameter more fits at least as well.
    assert!(with["rms_px"].as_f64().unwrap() <= without["rms_px"].as_f64().unwrap() + 1e-12);
}
