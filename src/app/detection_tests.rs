//! A detection file opened in the viewer (File > Open detections..., driven through its
//! [`UiCommand`]): frames not yet annotated switch to detection regions, annotated frames
//! keep the regions their annotation was made on, and an annotation is never attached to
//! other regions than it was made on.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::Arc;

use egui_kittest::Harness;
use support_graph::annotate::RegionOrigin;
use support_graph::frame::Dataset;
use support_graph::regions::RegionSource;
use support_graph::regions::detections::{DETECTIONS_FORMAT, DetectionFile};
use support_graph::regions::simulate::SimulatedDetector;
use support_graph::support::Models;
use support_graph::synth::SynthDataset;

use super::tests::{folder, wait_for};
use super::{Settings, UiCommand, ViewerApp};

fn harness(dir: &std::path::Path) -> Harness<'static, ViewerApp> {
    let mut app = ViewerApp::new(
        Arc::new(SynthDataset::builtin()),
        Models::shipped().map_err(|e| e.to_string()),
        Settings::default(),
        support_graph::annotate::store::AnnotationFolder::new(dir),
    );
    app.autosave_after = 0.0;
    let mut h = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    wait_for(&mut h, "synth-1-0000: ");
    h
}

/// Runs `cmd`, then the UI until frame `index` is open (at most 12 s).
fn run_until_open(h: &mut Harness<'static, ViewerApp>, cmd: UiCommand, index: usize) {
    let ctx = h.ctx.clone();
    h.state_mut().apply(&ctx, cmd);
    for _ in 0..600 {
        h.run();
        let app = h.state();
        if app.open.loading.is_none()
            && app.open.editor.is_some()
            && app.open.current.as_ref().is_some_and(|c| c.index == index)
        {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    panic!("frame {index} never opened");
}

fn origin(h: &Harness<'static, ViewerApp>) -> RegionOrigin {
    h.state()
        .open
        .current
        .as_ref()
        .unwrap()
        .basis
        .origin
        .clone()
}

#[test]
fn opened_detections_switch_frames_not_annotated_and_annotated_frames_keep_their_regions() {
    let dir = folder("detections");
    std::fs::create_dir_all(&dir).unwrap();
    // Detections of frames 0 and 1 of the built-in dataset, from the simulated detector.
    let d = SynthDataset::builtin();
    let frames = (0..2)
        .map(|k| SimulatedDetector::default().detect(&d.load(k).unwrap()))
        .collect();
    let path = dir.join("dets.json");
    let file = DetectionFile {
        format: DETECTIONS_FORMAT.into(),
        version: 1,
        frames,
    };
    std::fs::write(&path, serde_json::to_string(&file).unwrap()).unwrap();
    let annotations = dir.join("annotations");
    let on_detections = RegionOrigin::Detections {
        file: "dets.json".into(),
    };

    // Frame 0 annotated (saved) on its label regions, then the detections opened.
    let mut h = harness(&annotations);
    assert_eq!(origin(&h), RegionOrigin::Labels);
    let ctx = h.ctx.clone();
    h.state_mut().apply(&ctx, UiCommand::Save);
    h.run();
    assert!(h.state().folder.annotation_path("synth-1-0000").exists());
    run_until_open(&mut h, UiCommand::LoadDetections(path.clone()), 0);
    assert_eq!(
        origin(&h),
        RegionOrigin::Labels,
        "the annotated frame switched"
    );
    assert!(h.state().open.editor.as_ref().unwrap().refused.is_none());
    // Frame 1, not annotated: detection regions, and saved as made on them.
    run_until_open(&mut h, UiCommand::OpenFrame(1), 1);
    assert_eq!(origin(&h), on_detections);
    let regions = &h.state().open.current.as_ref().unwrap().base_regions;
    assert!(!regions.is_empty());
    assert!(regions.iter().all(|r| r.source != RegionSource::Labels));
    h.state_mut().apply(&ctx, UiCommand::Save);
    h.run();
    let saved_path = h.state().folder.annotation_path("synth-1-0001");
    let saved = support_graph::annotate::store::read_annotation(&saved_path)
        .unwrap()
        .unwrap();
    assert_eq!(saved.regions.origin, on_detections);
    drop(h);

    // Another session without the detections: frame 1's annotation is not attached to its
    // label regions, the message names the file and both sources, and saving is refused.
    let mut h = harness(&annotations);
    run_until_open(&mut h, UiCommand::OpenFrame(1), 1);
    assert_eq!(origin(&h), RegionOrigin::Labels);
    let why = h
        .state()
        .open
        .editor
        .as_ref()
        .unwrap()
        .refused
        .clone()
        .unwrap();
    assert!(
        why.contains("synth-1-0001.annotation.json")
            && why.contains("detections from dets.json")
            && why.contains("label regions"),
        "{why}"
    );
    let notice = h.state().notice.as_ref().unwrap();
    assert!(
        notice.error && notice.text.contains("Open detections"),
        "{}",
        notice.text
    );
    let before = std::fs::read(&saved_path).unwrap();
    h.state_mut().apply(&ctx, UiCommand::Save);
    h.run();
    assert_eq!(
        std::fs::read(&saved_path).unwrap(),
        before,
        "the file was replaced"
    );
    // With the detections open the annotation opens on the regions it was made on.
    run_until_open(&mut h, UiCommand::LoadDetections(path), 1);
    assert_eq!(origin(&h), on_detections);
    let ed = h.state().open.editor.as_ref().unwrap();
    assert!(ed.refused.is_none());
    assert_eq!(ed.annotation, saved);
    // A file that is not a detection file: an error naming it, nothing changed.
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{}").unwrap();
    h.state_mut().apply(&ctx, UiCommand::LoadDetections(bad));
    let notice = h.state().notice.as_ref().unwrap();
    assert!(
        notice.error && notice.text.contains("bad.json"),
        "{}",
        notice.text
    );
    assert_eq!(origin(&h), on_detections);
    // Another dataset: the detection file was for this one.
    h.state_mut()
        .open_dataset(std::path::Path::new("synth:5:1"));
    assert!(h.state().detections.is_none());
    let _ = std::fs::remove_dir_all(&dir);
}
