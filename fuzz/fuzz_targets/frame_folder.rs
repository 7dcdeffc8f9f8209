//! The frame folder reader never panics: the input is split into frame.json, depth.png and
//! labels.png beside a valid rgb.png.
#![no_main]

use libfuzzer_sys::fuzz_target;

const RGB_W: u32 = 8;
const RGB_H: u32 = 6;

fuzz_target!(|data: &[u8]| {
    let Ok(dir) = tempfile::tempdir() else {
        return;
    };
    let parts: Vec<&[u8]> = data.splitn(3, |&b| b == 0xff).collect();
    let rgb = image::RgbImage::new(RGB_W, RGB_H);
    if rgb.save(dir.path().join("rgb.png")).is_err() {
        return;
    }
    let names = ["frame.json", "depth.png", "labels.png"];
    for (name, part) in names.iter().zip(&parts) {
        if std::fs::write(dir.path().join(name), part).is_err() {
            return;
        }
    }
    let _ = support_graph::frame::folder::read_frame(dir.path());
});
