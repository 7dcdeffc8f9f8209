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
const CLASSES_RIGHT: usize = 21;
const FOUR_RIGHT: usize = 41;
const FWC_RIGHT: usize = 7;
