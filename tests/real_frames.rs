//! The shipped models on real NYUv2 frames, classes inferred on label regions with no class
//! of the labels in the input (`support-graph class-accuracy`). Frames 433, 464 and 551 are
//! in NYUv2's test split: they measure the models, which never saw them; these bounds only
//! guard what the README reports against regressions.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use support_graph::frame::classes::ClassList;
use support_graph::pipeline::{PreparedFrame, infer};
use support_graph::regions::ClassCondition;
use support_graph::support::{Method, Models, SupportConfig};

/// Right and counted over the three frames: (35 classes, 4 structure classes, floor / wall /
/// ceiling).
fn counts(shared: &std::path::Path) -> ([usize; 2], [usize; 2], [usize; 2]) {
    let ds = support_graph::open_dataset(&shared.join("nyuv2")).expect("open the samples");
    let models = Models::shipped().expect("shipped models");
    let cl = ClassList::builtin();
    let structure: Vec<u16> = ["floor", "wall", "ceiling"]
        .iter()
        .map(|n| cl.working_id(n).expect("structure class"))
        .collect();
    let (mut classes, mut four, mut fwc) = ([0; 2], [0; 2], [0; 2]);
    for name in ["nyu-0433", "nyu-0464", "nyu-0551"] {
        let index = ds
            .frames()
            .iter()
            .position(|f| f.name == name)
            .unwrap_or_else(|| panic!("{name} is missing from {}", shared.display()));
        let (frame, annotation) = ds.load_annotated(index).expect("load");
        let f = PreparedFrame::prepare_without_label_cue(index, frame, annotation.as_ref());
        let inference = infer(
            &f,
            &models,
            &SupportConfig::default(),
            Method::Full,
            ClassCondition::Inferred,
        );
        for (r, ri) in f.regions.iter().zip(&inference.regions) {
            if r.class == 0 {
                continue;
            }
            classes[1] += 1;
            four[1] += 1;
            classes[0] += usize::from(ri.class == r.class);
            four[0] += usize::from(cl.structure_of(ri.class) == cl.structure_of(r.class));
            if structure.contains(&r.class) {
                fwc[1] += 1;
                fwc[0] += usize::from(ri.class == r.class);
            }
        }
    }
    (classes, four, fwc)
}

#[test]
fn shipped_models_name_real_frames_as_the_readme_reports() {
    let Some(shared) = common::shared_dir("shipped_models_name_real_frames_as_the_readme_reports")
    else {
        return;
    };
    let (classes, four, fwc) = counts(&shared);
    eprintln!(
        "35 classes {}/{}, 4 structure classes {}/{}, floor/wall/ceiling {}/{}",
        classes[0], classes[1], four[0], four[1], fwc[0], fwc[1]
    );
    // What the README reports (class-accuracy ../shared/nyuv2 --frames 0,1,7), less one.
    assert_eq!(classes[1], 54, "labelled regions");
    assert!(classes[0] >= CLASSES_RIGHT - 1, "35 classes: {classes:?}");
    assert!(four[0] >= FOUR_RIGHT - 1, "4 structure classes: {four:?}");
    assert!(fwc[0] >= FWC_RIGHT - 1, "floor/wall/ceiling: {fwc:?}");
}

/// The README's figures.
const CLASSES_RIGHT: usize = 28;
const FOUR_RIGHT: usize = 43;
const FWC_RIGHT: usize = 10;

/// The generator's aim (issue 35): every region feature P_C reads has its real median within
/// one generated standard deviation of generated rooms' (`domain-gap ../shared/nyuv2 --frames
/// 0,1,7 --against synth:7:40`, docs/real-frames.md); the features beyond it are the ones P_C
/// leaves out. A change to the generator or to the features that moves a read feature past
/// it fails here.
#[test]
fn every_feature_the_class_classifier_reads_lies_within_one_generated_sd_of_real_frames() {
    let Some(shared) = common::shared_dir(
        "every_feature_the_class_classifier_reads_lies_within_one_generated_sd_of_real_frames",
    ) else {
        return;
    };
    let out = tempfile::tempdir().unwrap();
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_support-graph"))
        .arg("domain-gap")
        .arg(shared.join("nyuv2"))
        .args(["--frames", "0,1,7", "--against", "synth:7:40", "--out"])
        .arg(out.path())
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let csv = std::fs::read_to_string(out.path().join("gaps.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (group, feature, offset) = (col("group"), col("feature"), col("median_offset"));
    let read = support_graph::learn::classes::class_feature_names();
    let mut checked = 0;
    let mut beyond = Vec::new();
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        if cells[group] != "region" || !read.iter().any(|n| n == cells[feature]) {
            continue;
        }
        checked += 1;
        let shift: f64 = cells[offset].parse().unwrap();
        if shift.abs() > 1.0 {
            beyond.push(format!("{} {shift:.2}", cells[feature]));
        }
    }
    assert_eq!(
        checked,
        read.len(),
        "every feature P_C reads is in the report"
    );
    assert!(beyond.is_empty(), "read by P_C but over 1 sd: {beyond:?}");
}

/// Support accuracy on the three frames over the objects judged by eye
/// (`tests/data/nyu-judged-supports.csv`, `class-accuracy --supports`), with classes inferred
/// and given, and the colour attribute over the objects whose colour was judged
/// (`tests/data/nyu-judged-colours.csv`, `--colours`): what the README reports, less one.
#[test]
fn supports_and_colours_on_real_frames_match_the_judged_ones_as_the_readme_reports() {
    let Some(shared) = common::shared_dir(
        "supports_and_colours_on_real_frames_match_the_judged_ones_as_the_readme_reports",
    ) else {
        return;
    };
    let out = tempfile::tempdir().unwrap();
    let json = out.path().join("figures.json");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_support-graph"))
        .arg("class-accuracy")
        .arg(shared.join("nyuv2"))
        .args(["--frames", "0,1,7", "--supports"])
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/nyu-judged-supports.csv"
        ))
        .arg("--colours")
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/nyu-judged-colours.csv"
        ))
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let total = &v["total"];
    let count = |what: &str| {
        (
            total[what]["right"].as_u64().unwrap(),
            total[what]["of"].as_u64().unwrap(),
        )
    };
    let (inferred, of) = count("support");
    let (given, of_given) = count("support_classes_given");
    eprintln!("supports right: classes inferred {inferred}/{of}, given {given}/{of_given}");
    assert_eq!((of, of_given), (39, 39), "judged objects");
    assert!(
        inferred + 1 >= SUPPORTS_RIGHT_INFERRED,
        "classes inferred: {inferred}"
    );
    assert!(given + 1 >= SUPPORTS_RIGHT_GIVEN, "classes given: {given}");
    let (colours, of_colours) = count("colour");
    eprintln!("colours right: {colours}/{of_colours}");
    assert_eq!(of_colours, 23, "judged colours");
    assert!(colours + 1 >= COLOURS_RIGHT, "colours: {colours}");
}

/// The README's figures.
const SUPPORTS_RIGHT_INFERRED: u64 = 31;
const SUPPORTS_RIGHT_GIVEN: u64 = 36;
const COLOURS_RIGHT: u64 = 20;
