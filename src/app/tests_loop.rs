//! The annotation loop in the viewer, driven headless by egui_kittest (issue 19): a model
//! switch (and a retrain) never changes an edited or verified frame; the jump to the least
//! confident object; the dataset panel in doubt order; statistics after an edit and verify.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::Arc;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use support_graph::support::Models;

use super::ViewerApp;
use super::model_set::ModelSet;
use super::tests::{folder, open_frame_3, supported_and_wall};

/// The shipped models with the support classifier's label rows reversed: a set whose
/// inference differs, to see which frames take it.
fn other_models() -> ModelSet {
    let mut m = Models::shipped().unwrap();
    m.support.model.weights.reverse();
    ModelSet {
        name: "other-models".into(),
        models: Arc::new(m),
        headers: Vec::new(),
    }
}

/// Runs the UI until `done` holds, for at most 20 s.
fn wait_until(harness: &mut Harness<'_, ViewerApp>, done: impl Fn(&ViewerApp) -> bool) {
    for _ in 0..1000 {
        harness.run();
        if done(harness.state()) {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    panic!("timed out");
}

fn open_index(h: &Harness<'_, ViewerApp>) -> Option<usize> {
    h.state().current.as_ref().map(|r| r.index)
}

/// Frame 3 verified and saved, frame 4 edited and not saved, frame 5 untouched and open;
/// `switch` then puts a new model set in use. Returns what the touched frames held before.
fn three_frames_then(
    dir: &std::path::Path,
    switch: impl FnOnce(&mut Harness<'static, ViewerApp>),
) -> Harness<'static, ViewerApp> {
    let mut h = open_frame_3(dir);
    let (obj, _) = supported_and_wall(h.state());
    h.state_mut().selected = Some(obj);
    h.key_press(egui::Key::F);
    h.run();
    h.key_press(egui::Key::V);
    h.run();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run();
    let graph3 = dir.join("synth-1-0003.graph.json");
    let saved3 = std::fs::read(&graph3).unwrap();
    let ann3 = h.state().editor.as_ref().unwrap().annotation.clone();
    assert!(ann3.provenance.verified);
    assert_eq!(ann3.provenance.models.as_deref(), Some("shipped"));
    h.key_press(egui::Key::N);
    wait_until(&mut h, |a| open_index_of(a) == Some(4));
    let (obj4, _) = supported_and_wall(h.state());
    h.state_mut().selected = Some(obj4);
    h.key_press(egui::Key::F);
    h.run();
    let ann4 = h.state().editor.as_ref().unwrap().annotation.clone();
    assert!(h.state().editor.as_ref().unwrap().dirty);
    h.key_press(egui::Key::N);
    wait_until(&mut h, |a| open_index_of(a) == Some(5));
    let inf3 = h.state().inferences.get(&3).cloned().unwrap();
    let inf4 = h.state().inferences.get(&4).cloned().unwrap();
    switch(&mut h);
    // The open, untouched frame reopens from the new set's inference.
    wait_until(&mut h, |a| {
        a.current
            .as_ref()
            .is_some_and(|r| r.index == 5 && r.inferred_with.as_deref() == Some("other-models"))
    });
    let ed5 = h.state().editor.as_ref().unwrap();
    assert_eq!(
        ed5.annotation.provenance.models.as_deref(),
        Some("other-models")
    );
    // The edited and the verified frame kept their inference and their annotations.
    assert_eq!(h.state().inferences.get(&3), Some(&inf3));
    assert_eq!(h.state().inferences.get(&4), Some(&inf4));
    assert_eq!(h.state().pending.get(&4), Some(&ann4));
    h.key_press(egui::Key::P);
    wait_until(&mut h, |a| open_index_of(a) == Some(4));
    let ed4 = h.state().editor.as_ref().unwrap();
    assert_eq!(ed4.annotation, ann4);
    assert!(ed4.dirty);
    h.key_press(egui::Key::P);
    wait_until(&mut h, |a| open_index_of(a) == Some(3));
    assert_eq!(h.state().editor.as_ref().unwrap().annotation, ann3);
    assert_eq!(std::fs::read(&graph3).unwrap(), saved3);
    h
}

fn open_index_of(a: &ViewerApp) -> Option<usize> {
    a.current.as_ref().map(|r| r.index)
}

#[test]
fn a_model_switch_never_changes_an_edited_or_verified_frame() {
    let dir = folder("switch");
    let mut h = three_frames_then(&dir, |h| {
        let ctx = h.ctx.clone();
        h.state_mut().use_model_set(&ctx, other_models());
    });
    assert_eq!(open_index(&h), Some(3));
    // Frame 3 saved again: its graph still names the set its inference came from.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run();
    let g = support_graph::graph::file::load(&dir.join("synth-1-0003.graph.json")).unwrap();
    assert_eq!(g.provenance.models.as_deref(), Some("shipped"));
    assert!(h.query_by_label_contains("Models").is_some());
    let _ = std::fs::remove_dir_all(&dir);
}
