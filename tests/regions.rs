//! Regions from labels and from detections; detection files and bad detections.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use support_graph::frame::classes::ClassList;
use support_graph::geometry::{AlignConfig, PointCloud, align_frame, normals};
use support_graph::regions::detections::{
    CleanDetection, DetectionConfig, DetectionFile, FrameDetections, clean,
    regions_from_detections, segment, suppress,
};
use support_graph::regions::simulate::SimulatedDetector;
use support_graph::regions::slic::{SlicConfig, Superpixels, slic};
use support_graph::regions::{Box2, FrameGeometry, RegionConfig, from_labels};
use support_graph::synth::{self, SynthConfig};

#[test]
fn label_regions_match_the_generated_objects() {
    let f = synth::generate(9, 4, &SynthConfig::default());
    let cfg = AlignConfig::default();
    let cloud = PointCloud::from_depth(&f.frame.depth, &f.frame.intrinsics);
    let normals = normals::estimate(&cloud, cfg.normal_radius, cfg.edge_threshold);
    let alignment = align_frame(&f.frame, &cfg).unwrap();
    let geo = FrameGeometry {
        cloud: &cloud,
        normals: &normals,
        alignment: &alignment,
    };
    let regions = from_labels(&f.frame, &geo, &RegionConfig::default());
    assert_eq!(regions.len(), f.truth.objects.len());
    let classes = ClassList::builtin();
    for r in &regions {
        let o = f
            .truth
            .objects
            .iter()
            .find(|o| usize::from(o.instance) == r.origin)
            .unwrap();
        assert_eq!(classes.working_name(r.class), o.class);
        assert_eq!(r.class_probs.iter().sum::<f32>(), 1.0);
        assert_eq!(r.pixel_count, o.pixels);
        if o.class == "floor" {
            assert!(
                r.bottom.abs() < 0.05 && r.top.abs() < 0.05,
                "floor at {}..{}",
                r.bottom,
                r.top
            );
            assert!(r.horizontal_pixels > r.vertical_pixels);
        }
        // Heights above the floor agree with the object's box where the object is seen whole.
        if !r.points.is_empty() && !r.touches_border && o.class != "wall" && o.class != "ceiling" {
            assert!(
                r.bottom >= o.box_min[1] - 0.1 && r.top <= o.box_max[1] + 0.1,
                "{}: {}..{} vs {:?}..{:?}",
                o.class,
                r.bottom,
                r.top,
                o.box_min,
                o.box_max
            );
        }
    }
    // Supported objects touch their supporters in the image (most do).
    let mut adjacent = 0;
    let mut pairs = 0;
    for o in &f.truth.objects {
        if o.supporter == 0 {
            continue;
        }
        let a = regions
            .iter()
            .find(|r| r.origin == usize::from(o.instance))
            .unwrap();
        let b = regions
            .iter()
            .find(|r| r.origin == usize::from(o.supporter))
            .unwrap();
        pairs += 1;
        if a.neighbours.contains(&b.id) {
            adjacent += 1;
        }
    }
    assert!(
        adjacent * 10 >= pairs * 7,
        "{adjacent} of {pairs} supported objects touch their supporter"
    );
}

fn dets(json: &str) -> FrameDetections {
    serde_json::from_str(json).unwrap()
}

#[test]
fn bad_detections_are_warned_about_by_name_and_dropped() {
    let d = dets(
        r#"{"frame": "f", "width": 100, "height": 80, "detections": [
        {"box": [10, 10, 50, 40], "sb": 0.9, "sc": {"chair": 0.8}},
        {"box": [-20, 10, 150, 40], "sb": 0.9, "sc": {"table": 0.8}},
        {"box": [30, 30, 30, 60], "sb": 0.9, "sc": {"table": 0.8}},
        {"box": [10, 10, 50, 40], "sb": 0.9, "sc": {"spaceship": 0.8}},
        {"box": [10, 10, 50, 40], "sb": 0.9, "sc": {"sofa": 0.8, "lamp": 0.3}},
        {"box": [200, 200, 300, 300], "sb": 0.9, "sc": {"sofa": 0.8}}
        ]}"#,
    );
    let (ok, warnings) = clean(&d, 100, 80);
    assert_eq!(ok.len(), 3, "{warnings:?}");
    assert_eq!(
        ok[1].bbox,
        Box2 {
            x0: 0.0,
            y0: 10.0,
            x1: 100.0,
            y1: 40.0
        }
    );
    for (k, what) in [
        (1, "clipped"),
        (2, "empty"),
        (3, "unknown class 'spaceship'"),
        (5, "empty"),
    ] {
        assert!(
            warnings
                .iter()
                .any(|w| w.contains(&format!("detection {k} ")) && w.contains(what)),
            "no warning {what} for detection {k}: {warnings:?}"
        );
    }
    // NaN scores: JSON has no NaN, so test the value path directly.
    let mut d = d.clone();
    d.detections[0].sb = f64::NAN;
    let (ok, warnings) = clean(&d, 100, 80);
    assert_eq!(ok.len(), 2);
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("detection 0 ") && w.contains("NaN"))
    );
}

fn det(index: usize, b: [f64; 4], sb: f64, class: u16, score: f64) -> CleanDetection {
    let mut scores = vec![0.0; 35];
    scores[usize::from(class) - 1] = score;
    CleanDetection {
        index,
        bbox: Box2 {
            x0: b[0],
            y0: b[1],
            x1: b[2],
            y1: b[3],
        },
        sb,
        scores,
        class,
        class_score: score,
    }
}

#[test]
fn suppression_ranks_by_weighted_score_within_a_class() {
    let a = det(0, [0.0, 0.0, 10.0, 10.0], 0.9, 5, 0.3);
    let b = det(1, [1.0, 1.0, 11.0, 11.0], 0.5, 5, 0.9);
    let c = det(2, [1.0, 1.0, 11.0, 11.0], 0.5, 7, 0.9);
    // sw = sb + w sc: with w = 1, b (1.4) beats a (1.2); with w = 0.1, a wins.
    let kept = suppress(
        vec![a.clone(), b.clone(), c.clone()],
        &DetectionConfig::default(),
    );
    let ids: Vec<usize> = kept.iter().map(|d| d.index).collect();
    assert_eq!(ids, [1, 2], "b beats a; c is another class and stays");
    let kept = suppress(
        vec![a, b, c],
        &DetectionConfig {
            score_weight: 0.1,
            ..DetectionConfig::default()
        },
    );
    let ids: Vec<usize> = kept.iter().map(|d| d.index).collect();
    assert_eq!(ids, [0, 2]);
}

#[test]
fn superpixels_go_to_the_smallest_box_holding_80_percent() {
    // Four 10x10 superpixels in a 20x20 image.
    let labels: Vec<u32> = (0..400)
        .map(|p| ((p % 20) / 10 + 2 * ((p / 20) / 10)) as u32)
        .collect();
    let sp = Superpixels {
        width: 20,
        height: 20,
        labels,
        count: 4,
    };
    let big = det(0, [0.0, 0.0, 20.0, 20.0], 0.9, 5, 0.9);
    // Holds superpixel 0 whole and 85% of superpixel 1 (columns 10..18.5 -> 9 of 10 columns
    // with ceil), and 70% of superpixel 2.
    let small = det(1, [0.0, 0.0, 18.5, 17.0], 0.9, 7, 0.9);
    let masks = segment(&[big, small], &sp, None, &DetectionConfig::default());
    let sp_of = |m: &Vec<u32>| {
        let mut s: Vec<u32> = m.iter().map(|&p| sp.labels[p as usize]).collect();
        s.dedup();
        s.sort_unstable();
        s.dedup();
        s
    };
    assert_eq!(
        sp_of(&masks[1]),
        [0, 1],
        "the smaller box takes superpixels 0 and 1"
    );
    assert_eq!(sp_of(&masks[0]), [2, 3], "the big box gets the rest");
}

#[test]
fn detection_files_and_coco_results_read_and_wrong_frames_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("dets.json");
    std::fs::write(
        &p,
        r#"{"format": "support-graph/detections", "version": 1, "frames": [
        {"frame": "synth-1-0003", "width": 640, "height": 480,
         "detections": [{"box": [1, 2, 30, 40], "sb": 0.9, "sc": {"chair": 0.8}}]}]}"#,
    )
    .unwrap();
    let f = DetectionFile::read(&p, None).unwrap();
    assert_eq!(
        f.for_frame(&p, "synth-1-0003", 3).unwrap().detections.len(),
        1
    );
    let err = f.for_frame(&p, "nyu-0433", 0).unwrap_err().to_string();
    assert!(
        err.contains("dets.json") && err.contains("nyu-0433") && err.contains("synth-1-0003"),
        "{err}"
    );

    let coco = dir.path().join("coco.json");
    std::fs::write(
        &coco,
        r#"[{"image_id": 3, "category_id": 5, "bbox": [10, 20, 30, 40], "score": 0.7}]"#,
    )
    .unwrap();
    let f = DetectionFile::read(&coco, None).unwrap();
    let d = &f.for_frame(&coco, "synth-1-0003", 3).unwrap().detections[0];
    assert_eq!(d.bbox, [10.0, 20.0, 40.0, 60.0]);
    assert_eq!(
        d.sc.get("chair"),
        Some(&0.7),
        "category 5 is the working class 'chair'"
    );

    for (name, text, what) in [
        ("broken.json", "{ \"format\": ", "invalid JSON"),
        (
            "other.json",
            r#"{"format": "x", "version": 1, "frames": []}"#,
            "format is 'x'",
        ),
        (
            "newer.json",
            r#"{"format": "support-graph/detections", "version": 7, "frames": []}"#,
            "newer",
        ),
        (
            "cat.json",
            r#"[{"image_id": 1, "category_id": 999, "bbox": [0, 0, 1, 1], "score": 0.5}]"#,
            "unknown category_id 999",
        ),
    ] {
        let q = dir.path().join(name);
        std::fs::write(&q, text).unwrap();
        let err = DetectionFile::read(&q, None).unwrap_err().to_string();
        assert!(err.contains(name) && err.contains(what), "{err}");
    }
}

#[test]
fn simulated_detections_segment_into_regions_close_to_the_objects() {
    let f = synth::generate(9, 6, &SynthConfig::default()).frame;
    let cfg = AlignConfig::default();
    let cloud = PointCloud::from_depth(&f.depth, &f.intrinsics);
    let normals = normals::estimate(&cloud, cfg.normal_radius, cfg.edge_threshold);
    let alignment = align_frame(&f, &cfg).unwrap();
    let geo = FrameGeometry {
        cloud: &cloud,
        normals: &normals,
        alignment: &alignment,
    };
    let dets = SimulatedDetector::default().detect(&f);
    assert!(!dets.detections.is_empty());
    let again = SimulatedDetector::default().detect(&f);
    assert_eq!(dets, again, "seeded");
    let sp = slic(&f.rgb, &f.depth, &SlicConfig::default());
    let (regions, _) = regions_from_detections(
        &f,
        &geo,
        &dets,
        &sp,
        &DetectionConfig::default(),
        &RegionConfig::default(),
    );
    let truth = from_labels(&f, &geo, &RegionConfig::default());
    let mut ious = Vec::new();
    for t in &truth {
        let set: std::collections::HashSet<u32> = t.pixels.iter().copied().collect();
        let best = regions
            .iter()
            .map(|r| {
                let inter = r.pixels.iter().filter(|p| set.contains(p)).count();
                inter as f64 / (t.pixels.len() + r.pixels.len() - inter) as f64
            })
            .fold(0.0, f64::max);
        ious.push(best);
    }
    let mean = ious.iter().sum::<f64>() / ious.len() as f64;
    assert!(
        mean > 0.55,
        "mean IoU {mean:.3} over {} objects",
        ious.len()
    );
    for r in &regions {
        assert!((r.class_probs.iter().sum::<f32>() - 1.0).abs() < 1e-3);
    }
}

/// Real frames 433 and 464 (no instance maps: instances are components per class) each have
/// one floor, which a table or chair divides in the image: its pieces lie on the floor plane of
/// the aligned room and are one region. Walls in pieces are joined on their planes too.
#[test]
fn real_frames_433_and_464_have_one_floor() {
    let Some(shared) = common::shared_dir("real_frames_433_and_464_have_one_floor") else {
        return;
    };
    let ds = support_graph::frame::open_dataset(&shared.join("nyuv2")).expect("open samples");
    let classes = ClassList::builtin();
    for index in [0, 1] {
        let frame = ds.load(index).expect("load sample");
        let name = ds.frames()[index].name.clone();
        let cue = support_graph::geometry::SurfaceCue::from_labels(&frame);
        let a = support_graph::geometry::analyse(&frame, cue.as_ref(), &AlignConfig::default());
        let geo = FrameGeometry {
            cloud: &a.cloud,
            normals: &a.normals,
            alignment: &a.alignment,
        };
        let regions = from_labels(&frame, &geo, &RegionConfig::default());
        let count = |class: &str| {
            regions
                .iter()
                .filter(|r| classes.working_name(r.class) == class)
                .count()
        };
        // The floor's components as the labels split them, for the message.
        let labels = frame.labels.as_ref().expect("labels");
        let instances = frame.instances.as_ref().expect("instances");
        let floor = classes.working_id("floor").expect("floor class");
        let mut pieces: Vec<u16> = instances
            .map
            .values
            .iter()
            .zip(&labels.values)
            .filter(|&(&i, &c)| i != 0 && c == floor)
            .map(|(&i, _)| i)
            .collect();
        pieces.sort_unstable();
        pieces.dedup();
        eprintln!(
            "{name}: floor in {} label components -> {} floor regions; walls {}",
            pieces.len(),
            count("floor"),
            count("wall")
        );
        assert!(pieces.len() >= 2, "{name}: the labels split the floor");
        assert_eq!(count("floor"), 1, "{name}: one floor region");
        // Every floor pixel of the joined components belongs to the floor region.
        let floor_region = regions
            .iter()
            .find(|r| r.class == floor)
            .expect("floor region");
        let floor_pixels = labels
            .values
            .iter()
            .zip(&instances.map.values)
            .filter(|&(&c, &i)| c == floor && i != 0)
            .count();
        assert_eq!(floor_region.pixel_count, floor_pixels, "{name}");
    }
}
