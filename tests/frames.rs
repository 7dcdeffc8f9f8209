//! Frames from the NYUv2 samples and the folder format, and bad input.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use image::{ImageBuffer, Luma};
use support_graph::frame::classes::ClassList;
use support_graph::frame::folder::{read_frame, write_frame};
use support_graph::frame::{
    CropOffset, DepthMap, Frame, FrameSource, Intrinsics, LabelMap, open_dataset,
};

#[test]
fn sample_frame_433_has_rgb_depth_and_derived_instances() {
    let Some(shared) = common::shared_dir("sample_frame_433_has_rgb_depth_and_derived_instances")
    else {
        return;
    };
    let ds = open_dataset(&shared.join("nyuv2")).expect("open samples");
    assert_eq!(ds.len(), 8);
    let names: Vec<&str> = ds.frames().iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "nyu-0433", "nyu-0464", "nyu-0834", "nyu-0972", "nyu-1096", "nyu-1299", "nyu-1391",
            "nyu-0551"
        ]
    );
    let f = ds.load(0).expect("load 433");
    assert_eq!((f.width(), f.height()), (640, 480));
    let (lo, hi) = f.depth.range().expect("valid depth");
    assert!(lo >= 0.5 && hi <= 10.0, "depth range {lo}..{hi}");
    let missing = f.depth.missing_share();
    assert!((0.25..0.45).contains(&missing), "missing share {missing}");
    let inst = f.instances.as_ref().expect("instances");
    assert!(inst.derived);
    let n = inst.map.values.iter().copied().max().unwrap_or(0);
    assert!(n >= 5, "{n} instances");
    let classes = ClassList::builtin();
    let labels = f.labels.as_ref().expect("labels");
    let floor = classes.working_id("floor").expect("floor");
    assert!(labels.values.iter().filter(|&&v| v == floor).count() > 10_000);
    assert_eq!(
        classes.scene_types[f.scene_type.expect("scene")],
        "other",
        "playroom"
    );
    assert_eq!(f.intrinsics, Intrinsics::NYUV2);

    let crop = ds.load(2).expect("load 834");
    assert_eq!((crop.width(), crop.height()), (625, 468));
    assert_eq!(crop.crop, CropOffset { x: 7, y: 6 });
    assert!((crop.intrinsics.cx - (Intrinsics::NYUV2.cx - 7.0)).abs() < 1e-9);
    assert_eq!(crop.depth.missing_share(), 1.0, "RGB-only frame");
    assert_eq!(
        classes.scene_types[crop.scene_type.expect("scene")],
        "kitchen"
    );

    // NYU 551: a JPEG with raw depth in millimetres (a quarter of it missing) and labels.
    let f = ds.load(7).expect("load 551");
    assert_eq!((f.width(), f.height()), (640, 480));
    let (lo, hi) = f.depth.range().expect("valid depth");
    assert!(lo >= 0.3 && hi <= 4.5, "depth range {lo}..{hi}");
    let missing = f.depth.missing_share();
    assert!((0.2..0.3).contains(&missing), "missing share {missing}");
    assert!(f.instances.as_ref().expect("instances").derived);
    assert_eq!(
        classes.scene_types[f.scene_type.expect("scene")],
        "dining_room"
    );
}

fn small_frame(w: u32, h: u32) -> Frame {
    let rgb = image::RgbImage::from_fn(w, h, |x, y| image::Rgb([x as u8, y as u8, 7]));
    let metres = (0..w * h)
        .map(|i| {
            if i % 7 == 0 {
                f32::NAN
            } else {
                1.0 + i as f32 * 0.001
            }
        })
        .collect();
    let labels = LabelMap {
        width: w,
        height: h,
        values: (0..w * h).map(|i| (i % 35) as u16).collect(),
    };
    Frame {
        rgb,
        depth: DepthMap {
            width: w,
            height: h,
            metres,
        },
        instances: Some(support_graph::frame::instances::derive_instances(&labels)),
        labels: Some(labels),
        intrinsics: Intrinsics::NYUV2,
        crop: CropOffset::default(),
        scene_type: Some(3),
        source: FrameSource {
            dataset: "test".into(),
            index: 0,
            name: "f0".into(),
        },
    }
}

#[test]
fn folder_frames_round_trip() {
    let dir = tempfile::tempdir().expect("tempdir");
    let f = small_frame(20, 10);
    write_frame(&f, &dir.path().join("f0")).expect("write");
    let g = read_frame(&dir.path().join("f0")).expect("read");
    assert_eq!(g.rgb, f.rgb);
    assert_eq!(g.labels, f.labels);
    assert_eq!(g.instances, f.instances);
    assert_eq!(g.scene_type, f.scene_type);
    for (a, b) in f.depth.metres.iter().zip(&g.depth.metres) {
        if a.is_nan() {
            assert!(b.is_nan());
        } else {
            assert!((a - b).abs() <= 0.0005, "millimetre rounding: {a} vs {b}");
        }
    }
    let ds = open_dataset(dir.path()).expect("folder dataset");
    assert_eq!(ds.len(), 1);
    assert_eq!(ds.frames()[0].name, "f0");
    // A frame is named by its frame.json, not its folder (`generate` writes synth-1-0000 into
    // 0000): the name its graphs and annotations are saved under.
    let other = tempfile::tempdir().expect("tempdir");
    write_frame(&f, &other.path().join("0007")).expect("write");
    let ds = open_dataset(other.path()).expect("folder dataset");
    assert_eq!(ds.frames()[0].name, "f0");
}

fn write_u16(path: &std::path::Path, w: u32, h: u32, v: u16) {
    ImageBuffer::<Luma<u16>, Vec<u16>>::from_pixel(w, h, Luma([v]))
        .save(path)
        .expect("save");
}

#[test]
fn bad_folder_frames_give_errors_that_name_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let root = dir.path().join("f0");
    write_frame(&small_frame(20, 10), &root).expect("write");

    // Depth of another size than the RGB.
    write_u16(&root.join("depth.png"), 21, 10, 1000);
    let err = read_frame(&root).expect_err("size mismatch").to_string();
    assert!(err.contains("depth.png") && err.contains("21x10"), "{err}");
    write_u16(&root.join("depth.png"), 20, 10, 1000);

    // A label outside the class list.
    write_u16(&root.join("labels.png"), 20, 10, 99);
    let err = read_frame(&root)
        .expect_err("label out of range")
        .to_string();
    assert!(err.contains("labels.png") && err.contains("99"), "{err}");
    write_u16(&root.join("labels.png"), 20, 10, 2);

    // A corrupt and a truncated PNG.
    let rgb = std::fs::read(root.join("rgb.png")).expect("read");
    std::fs::write(root.join("rgb.png"), &rgb[..rgb.len() / 2]).expect("write");
    let err = read_frame(&root).expect_err("truncated png").to_string();
    assert!(err.contains("rgb.png"), "{err}");
    std::fs::write(root.join("rgb.png"), b"not a png at all").expect("write");
    let err = read_frame(&root).expect_err("corrupt png").to_string();
    assert!(err.contains("rgb.png"), "{err}");
    std::fs::write(root.join("rgb.png"), &rgb).expect("restore");

    // Broken and future frame.json.
    let meta = std::fs::read_to_string(root.join("frame.json")).expect("meta");
    std::fs::write(root.join("frame.json"), "{ \"format\": ").expect("write");
    let err = read_frame(&root).expect_err("bad json").to_string();
    assert!(err.contains("frame.json"), "{err}");
    std::fs::write(
        root.join("frame.json"),
        meta.replace("\"version\": 1", "\"version\": 9"),
    )
    .expect("write");
    let err = read_frame(&root).expect_err("newer version").to_string();
    assert!(err.contains("frame.json") && err.contains("newer"), "{err}");
    std::fs::write(root.join("frame.json"), &meta).expect("restore");

    // Missing files and indices out of range.
    std::fs::remove_file(root.join("rgb.png")).expect("rm");
    let err = read_frame(&root).expect_err("missing rgb").to_string();
    assert!(err.contains("rgb.png"), "{err}");
    std::fs::write(root.join("rgb.png"), &rgb).expect("restore");
    let ds = open_dataset(dir.path()).expect("open");
    let err = ds.load(5).expect_err("out of range").to_string();
    assert!(err.contains("out of range"), "{err}");
    let err = open_dataset(&dir.path().join("nothing-here"))
        .err()
        .expect("missing dataset")
        .to_string();
    assert!(err.contains("nothing-here"), "{err}");
}

#[test]
fn shipped_class_list_parses_and_matches_the_code_tables() {
    let text = include_str!("../assets/classes.json");
    let parsed: ClassList = serde_json::from_str(text).expect("assets/classes.json parses");
    assert_eq!(parsed.working.len(), 35);
    assert_eq!(parsed.nyu40.len(), 40);
    assert_eq!(parsed.nyu894.len(), 894);
    assert_eq!(parsed.scene_types.len(), 10);
    let tables = ClassList::from_tables(parsed.nyu894.clone(), parsed.nyu_scene_types.clone());
    assert_eq!(
        parsed, tables,
        "classes.json is stale: rerun `support-graph assets classes`"
    );
    // Every 40-class maps to a working class, and the three generalised classes exist.
    assert!(parsed.nyu40.iter().all(|c| c.working >= 1));
    for g in ["other structure", "other furniture", "other prop"] {
        assert!(parsed.working_id(g).is_some(), "{g}");
    }
    assert_eq!(parsed.nyu894[10].name, "floor");
    assert_eq!(parsed.working_of_nyu894(11), parsed.working_id("floor"));
}
