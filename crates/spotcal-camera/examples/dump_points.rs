//! Writes the `camera/calibrate_15x70` bench's points as JSON for the OpenCV baseline:
//! `{"image_size": [w, h], "views": [{"object": [[x, y, 0], ..], "image": [[u, v], ..]}]}`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "../benches/support/data.rs"]
mod data;

fn main() {
    let (points, _, views) = data::data();
    let mut out = String::from("{\"image_size\": [1280, 960], \"views\": [");
    for (k, (idx, px)) in views.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        let obj: Vec<String> = idx
            .iter()
            .map(|&i| format!("[{}, {}, 0]", points[i].x, points[i].y))
            .collect();
        let img: Vec<String> = px
            .iter()
            .map(|p| format!("[{:?}, {:?}]", p.x, p.y))
            .collect();
        out.push_str(&format!(
            "{{\"object\": [{}], \"image\": [{}]}}",
            obj.join(","),
            img.join(",")
        ));
    }
    out.push_str("]}\n");
    print!("{out}");
}
