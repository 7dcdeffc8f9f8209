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
        (
            "twice.json",
            r#"{"format": "support-graph/detections", "version": 1, "frames": [
            {"frame": "a", "width": 4, "height": 4, "detections": []},
            {"frame": "a", "width": 4, "height": 4, "detections": []}]}"#,
            "frame 'a' is listed more than once",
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
    // The segmentation is measured on the `good` detector's boxes: how well the default
    // detector finds objects is the test below.
    let detector = SimulatedDetector::preset("good").unwrap();
    let dets = detector.detect(&f);
    assert!(!dets.detections.is_empty());
    let again = detector.detect(&f);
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
    let cl = ClassList::builtin();
    // Objects the detector found (a box at IoU 0.5), and the floor and walls from geometry.
    let found = |t: &support_graph::regions::Region| {
        ["floor", "wall"].contains(&cl.working_name(t.class))
            || dets.detections.iter().any(|d| {
                let b = Box2 {
                    x0: d.bbox[0],
                    y0: d.bbox[1],
                    x1: d.bbox[2],
                    y1: d.bbox[3],
                };
                b.iou(&t.bbox) >= 0.5
            })
    };
    for t in truth.iter().filter(|t| found(t)) {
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
        mean > 0.55 && ious.len() >= 5,
        "mean IoU {mean:.3} over {} found objects",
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

/// The best box IoU of `b` among the label regions, and that region's class.
fn best_truth(b: &Box2, truth: &[support_graph::regions::Region]) -> Option<(f64, u16)> {
    truth
        .iter()
        .map(|t| (t.bbox.iou(b), t.class))
        .max_by(|a, b| a.0.total_cmp(&b.0))
}

/// What the detector test counts: (found, total) pairs, top-class scores, box counts.
#[derive(Default, Debug)]
struct Stats {
    found_small: (usize, usize),
    found_large: (usize, usize),
    found_bed: (usize, usize),
    found_props: (usize, usize),
    right: Vec<f64>,
    wrong: Vec<f64>,
    cross_structure: usize,
    false_positives: usize,
    structure_boxes: usize,
}

/// The default detector behaves like a real one over 30 generated rooms: no floor, wall or
/// ceiling boxes; misses by size and by class; confusions across structure classes; right and
/// wrong top classes with overlapping scores; false positives; and the `good` and `poor`
/// settings on either side of it.
#[test]
fn the_simulated_detector_models_a_real_one() {
    let cl = ClassList::builtin();
    let frames: Vec<_> = (0..30)
        .map(|k| synth::generate(31, k, &SynthConfig::default()).frame)
        .collect();
    let truths: Vec<_> = frames
        .iter()
        .map(|f| {
            let cfg = AlignConfig::default();
            let cloud = PointCloud::from_depth(&f.depth, &f.intrinsics);
            let normals = normals::estimate(&cloud, cfg.normal_radius, cfg.edge_threshold);
            let alignment = align_frame(f, &cfg).unwrap();
            let geo = FrameGeometry {
                cloud: &cloud,
                normals: &normals,
                alignment: &alignment,
            };
            from_labels(f, &geo, &RegionConfig::default())
        })
        .collect();
    let run = |d: &SimulatedDetector| {
        let mut s = Stats::default();
        for (f, truth) in frames.iter().zip(&truths) {
            let dets = d.detect(f);
            let boxes: Vec<(Box2, String, f64)> = dets
                .detections
                .iter()
                .map(|x| {
                    let (name, score) =
                        x.sc.iter()
                            .max_by(|a, b| a.1.total_cmp(b.1))
                            .map(|(n, v)| (n.clone(), *v))
                            .unwrap();
                    let b = Box2 {
                        x0: x.bbox[0],
                        y0: x.bbox[1],
                        x1: x.bbox[2],
                        y1: x.bbox[3],
                    };
                    (b, name, score)
                })
                .collect();
            for (b, name, score) in &boxes {
                if ["floor", "wall", "ceiling"].contains(&name.as_str()) {
                    s.structure_boxes += 1;
                }
                match best_truth(b, truth) {
                    Some((iou, class)) if iou >= 0.5 => {
                        let truth_name = cl.working_name(class);
                        if truth_name == name {
                            s.right.push(*score);
                        } else {
                            s.wrong.push(*score);
                            let id = cl.working_id(name).unwrap();
                            if cl.structure_of(id) != cl.structure_of(class) {
                                s.cross_structure += 1;
                            }
                        }
                    }
                    _ => s.false_positives += 1,
                }
            }
            for t in truth {
                let name = cl.working_name(t.class);
                if ["floor", "wall", "ceiling"].contains(&name) {
                    continue;
                }
                let found = usize::from(boxes.iter().any(|(b, _, _)| b.iou(&t.bbox) >= 0.5));
                let add = |x: &mut (usize, usize)| {
                    x.0 += found;
                    x.1 += 1;
                };
                if t.pixel_count < 500 {
                    add(&mut s.found_small);
                } else if t.pixel_count > 5000 {
                    add(&mut s.found_large);
                }
                if name == "bed" {
                    add(&mut s.found_bed);
                }
                if ["books", "paper", "box", "other prop"].contains(&name) {
                    add(&mut s.found_props);
                }
            }
        }
        s
    };
    let rate = |x: (usize, usize)| x.0 as f64 / x.1.max(1) as f64;
    let d = run(&SimulatedDetector::default());
    println!("{d:?}");
    assert_eq!(
        d.structure_boxes, 0,
        "object detectors box no floor or walls"
    );
    assert!(
        rate(d.found_small) + 0.2 < rate(d.found_large),
        "misses by size: {:?} {:?}",
        d.found_small,
        d.found_large
    );
    assert!(
        d.found_bed.1 > 5 && rate(d.found_props) + 0.2 < rate(d.found_bed),
        "misses by class: beds {:?}, props {:?}",
        d.found_bed,
        d.found_props
    );
    let share_wrong = d.wrong.len() as f64 / (d.wrong.len() + d.right.len()) as f64;
    assert!(
        (0.1..0.5).contains(&share_wrong),
        "confusions {share_wrong:.3}"
    );
    assert!(d.cross_structure > 0, "confusions across structure classes");
    // Overlapping scores: some wrong top classes score above the median right one.
    let mut right = d.right.clone();
    right.sort_by(f64::total_cmp);
    let median = right[right.len() / 2];
    assert!(d.wrong.iter().filter(|&&w| w > median).count() * 10 > d.wrong.len());
    assert!(
        d.false_positives >= 30,
        "{} false positives",
        d.false_positives
    );
    let good = run(&SimulatedDetector::preset("good").unwrap());
    let poor = run(&SimulatedDetector::preset("poor").unwrap());
    let found = |s: &Stats| s.right.len() + s.wrong.len();
    assert!(found(&good) > found(&d) && found(&d) > found(&poor));
    let wrong = |s: &Stats| s.wrong.len() as f64 / found(s) as f64;
    assert!(wrong(&good) < wrong(&d) && wrong(&d) < wrong(&poor));
    assert!(good.false_positives < d.false_positives && d.false_positives < poor.false_positives);
    assert!(SimulatedDetector::preset("perfect").is_none());
    // Boxing the structure is a knob.
    let with = run(&SimulatedDetector {
        box_structure: true,
        ..SimulatedDetector::default()
    });
    assert!(with.structure_boxes > 30);
}

/// A detector that boxes no floor or walls still gives a floor and walls, from geometry (the
/// aligned floor plane and the wall planes), close to the true ones; turned off, they vanish.
#[test]
fn floor_and_walls_come_from_geometry_when_no_box_holds_them() {
    let cl = ClassList::builtin();
    let (floor, wall) = (
        cl.working_id("floor").unwrap(),
        cl.working_id("wall").unwrap(),
    );
    let mut floors = Vec::new();
    let mut walls = Vec::new();
    for k in 0..6 {
        let f = synth::generate(9, k, &SynthConfig::default()).frame;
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
        let pixel_iou = |a: &[u32], b: &[u32]| {
            let set: std::collections::HashSet<u32> = a.iter().copied().collect();
            let inter = b.iter().filter(|p| set.contains(p)).count();
            inter as f64 / (a.len() + b.len() - inter) as f64
        };
        for t in truth.iter().filter(|t| t.class == floor || t.class == wall) {
            // Walls that show only a sliver are not asked for.
            if t.pixel_count < 10_000 {
                continue;
            }
            let best = regions
                .iter()
                .filter(|r| r.class == t.class)
                .map(|r| pixel_iou(&t.pixels, &r.pixels))
                .fold(0.0, f64::max);
            if t.class == floor {
                floors.push(best);
            } else {
                walls.push(best);
            }
        }
        for r in regions
            .iter()
            .filter(|r| r.class == floor || r.class == wall)
        {
            assert_eq!(r.source, support_graph::regions::RegionSource::Geometry);
        }
        let (off, _) = regions_from_detections(
            &f,
            &geo,
            &dets,
            &sp,
            &DetectionConfig {
                structure_from_geometry: false,
                ..DetectionConfig::default()
            },
            &RegionConfig::default(),
        );
        assert!(off.iter().all(|r| r.class != floor && r.class != wall));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    println!("floor IoU {floors:?}, wall IoU {walls:?}");
    assert!(floors.len() >= 4 && mean(&floors) > 0.5, "{floors:?}");
    assert!(walls.len() >= 6 && mean(&walls) > 0.5, "{walls:?}");
}
