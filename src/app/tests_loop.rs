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
    h.state().open.current.as_ref().map(|r| r.index)
}

/// What an annotator does before verifying a frame whose inference put two objects on each
/// other (training leaves such an annotation out): the first of each pair marked hidden.
fn break_mutual_supports(app: &mut ViewerApp) {
    use support_graph::annotate::Edit;
    use support_graph::regions::truth::RegionSupporter;
    let (Some(ed), Some(r)) = (app.open.editor.as_mut(), app.open.current.as_mut()) else {
        return;
    };
    let supporter = |k: usize| match ed.annotation.objects.get(k).map(|o| o.supporter) {
        Some(RegionSupporter::Region { region, .. }) => Some(region),
        _ => None,
    };
    let mut firsts: Vec<usize> = ed
        .annotation
        .live_objects()
        .filter_map(|(k, _)| {
            let j = supporter(k)?;
            (supporter(j) == Some(k)).then_some(k.min(j))
        })
        .collect();
    firsts.sort_unstable();
    firsts.dedup();
    for k in firsts {
        ed.edit(&Edit::MarkHidden { object: k }, r).unwrap();
    }
}

/// Frame 3 verified and saved, frame 4 edited and not saved, frame 5 untouched and open;
/// `switch` then puts a new model set in use and names it. Checks that the untouched frame
/// takes the new set's inference and the others keep theirs, and ends on frame 3.
fn three_frames_then(
    dir: &std::path::Path,
    switch: impl FnOnce(&mut Harness<'static, ViewerApp>) -> String,
) -> Harness<'static, ViewerApp> {
    let mut h = open_frame_3(dir);
    let (obj, _) = supported_and_wall(h.state());
    h.state_mut().view.selected = Some(obj);
    h.key_press(egui::Key::F);
    h.run();
    break_mutual_supports(h.state_mut());
    h.key_press(egui::Key::V);
    h.run();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run();
    let graph3 = dir.join("synth-1-0003.graph.json");
    let saved3 = std::fs::read(&graph3).unwrap();
    let ann3 = h.state().open.editor.as_ref().unwrap().annotation.clone();
    assert!(ann3.provenance.verified);
    assert_eq!(ann3.provenance.models.as_deref(), Some("shipped"));
    h.key_press(egui::Key::N);
    wait_until(&mut h, |a| open_index_of(a) == Some(4));
    let (obj4, _) = supported_and_wall(h.state());
    h.state_mut().view.selected = Some(obj4);
    h.key_press(egui::Key::F);
    h.run();
    let ann4 = h.state().open.editor.as_ref().unwrap().annotation.clone();
    assert!(h.state().open.editor.as_ref().unwrap().dirty);
    h.key_press(egui::Key::N);
    wait_until(&mut h, |a| open_index_of(a) == Some(5));
    let inf3 = h.state().inferences.get(&3).cloned().unwrap();
    let inf4 = h.state().inferences.get(&4).cloned().unwrap();
    let name = switch(&mut h);
    // The open, untouched frame reopens from the new set's inference.
    wait_until(&mut h, |a| {
        a.open
            .current
            .as_ref()
            .is_some_and(|r| r.index == 5 && r.inferred_with.as_deref() == Some(name.as_str()))
    });
    let ed5 = h.state().open.editor.as_ref().unwrap();
    assert_eq!(
        ed5.annotation.provenance.models.as_deref(),
        Some(name.as_str())
    );
    // The edited and the verified frame kept their inference and their annotations.
    assert_eq!(h.state().inferences.get(&3), Some(&inf3));
    assert_eq!(h.state().inferences.get(&4), Some(&inf4));
    assert_eq!(h.state().pending.get(&4), Some(&ann4));
    h.key_press(egui::Key::P);
    wait_until(&mut h, |a| open_index_of(a) == Some(4));
    let ed4 = h.state().open.editor.as_ref().unwrap();
    assert_eq!(ed4.annotation, ann4);
    assert!(ed4.dirty);
    h.key_press(egui::Key::P);
    wait_until(&mut h, |a| open_index_of(a) == Some(3));
    assert_eq!(h.state().open.editor.as_ref().unwrap().annotation, ann3);
    assert_eq!(std::fs::read(&graph3).unwrap(), saved3);
    h
}

fn open_index_of(a: &ViewerApp) -> Option<usize> {
    a.open.current.as_ref().map(|r| r.index)
}

#[test]
fn a_model_switch_never_changes_an_edited_or_verified_frame() {
    let dir = folder("switch");
    let mut h = three_frames_then(&dir, |h| {
        let ctx = h.ctx.clone();
        h.state_mut().use_model_set(&ctx, other_models());
        "other-models".to_owned()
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

/// The shown regions in supporter confidence order as the test works it out from the frame's
/// inference: least confident first, ties by region.
fn by_confidence(app: &ViewerApp) -> Vec<(usize, f64)> {
    let r = app.open.current.as_ref().unwrap();
    let ed = app.open.editor.as_ref().unwrap();
    let mut v: Vec<(usize, f64)> = r
        .inference
        .as_ref()
        .unwrap()
        .regions
        .iter()
        .filter_map(|ri| {
            let p = ri.confidence?.probability;
            Some((ed.region_of(ed.object_of_base(ri.region)?)?, p))
        })
        .collect();
    v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    v
}

#[test]
fn the_jump_key_selects_the_least_confident_object_then_the_next() {
    let dir = folder("jump");
    let mut h = open_frame_3(&dir);
    let order = by_confidence(h.state());
    assert!(order.len() > 3, "{order:?}");
    assert!(order[0].1 < order[order.len() - 1].1, "{order:?}");
    h.key_press(egui::Key::J);
    h.run();
    assert_eq!(h.state().view.selected, Some(order[0].0));
    assert!(
        h.query_by_label_contains("energy margin").is_some(),
        "the inspector shows no confidence"
    );
    h.key_press(egui::Key::J);
    h.run();
    assert_eq!(h.state().view.selected, Some(order[1].0));
    // An object whose supporter the annotator set is passed over.
    let ed = h.state().open.editor.as_ref().unwrap();
    let first = ed.object_of(order[0].0).unwrap();
    let floor = ed
        .annotation
        .live_objects()
        .find(|(k, _)| *k != first)
        .map(|(k, _)| k)
        .unwrap();
    let ctx = h.ctx.clone();
    h.state_mut().apply(
        &ctx,
        super::UiCommand::Edit(support_graph::annotate::Edit::SetSupporter {
            object: first,
            supporter: support_graph::regions::truth::RegionSupporter::Region {
                region: floor,
                support_type: support_graph::frame::support::SupportType::Below,
            },
        }),
    );
    h.state_mut().view.selected = None;
    h.key_press(egui::Key::J);
    h.run();
    assert_eq!(h.state().view.selected, Some(order[1].0));
    // From an object selected by a click, J goes to the least confident one (issue 37, 7:
    // it went on to the next more confident after the clicked); Escape clears the selection.
    h.state_mut().view.selected = Some(order[order.len() - 2].0);
    h.key_press(egui::Key::J);
    h.run();
    assert_eq!(h.state().view.selected, Some(order[1].0));
    h.key_press(egui::Key::Escape);
    h.run();
    assert_eq!(h.state().view.selected, None);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_dataset_panel_orders_frames_by_doubt() {
    let dir = folder("doubt");
    let mut h = open_frame_3(&dir);
    h.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::I,
    );
    wait_until(&mut h, |a| a.batch.is_none() && a.inferences.len() == 12);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::D);
    h.run();
    h.run();
    assert!(h.state().settings.doubt_order);
    // The order the test works out: each frame's least confident object, then the index.
    let mut expected: Vec<(f64, usize)> = h
        .state()
        .inferences
        .iter()
        .map(|(&i, inf)| {
            let lowest = inf
                .regions
                .iter()
                .filter_map(|r| r.confidence.map(|c| c.probability))
                .fold(f64::INFINITY, f64::min);
            (lowest, i)
        })
        .collect();
    expected.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let expected: Vec<usize> = expected.into_iter().map(|(_, i)| i).collect();
    assert_ne!(
        expected,
        (0..12).collect::<Vec<_>>(),
        "doubt order is dataset order"
    );
    // The panel's rows, top to bottom.
    let mut rows: Vec<(f32, usize)> = (0..12)
        .map(|i| {
            let name = format!("synth-1-{i:04}  ");
            let node = h.get_by_label_contains(&name);
            (node.rect().min.y, i)
        })
        .collect();
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let shown: Vec<usize> = rows.into_iter().map(|(_, i)| i).collect();
    assert_eq!(shown, expected);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_retrain_in_the_viewer_never_changes_an_edited_or_verified_frame() {
    let dir = folder("retrain");
    let h = three_frames_then(&dir, |h| {
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::R);
        h.run();
        assert!(h.state().model_sets.retrain.is_some(), "no retrain started");
        assert!(h.query_all_by_label_contains("retraining").next().is_some());
        wait_until_long(h, |a| a.model_sets.retrain.is_none());
        let c = h.state().model_sets.candidate.as_ref();
        let c = c.unwrap_or_else(|| panic!("retrain failed: {:?}", h.state().notice));
        // Trained on the verified frame 3 and the dataset's truth elsewhere (frame 4's
        // edits are not saved).
        assert!(
            c.report[0].contains(": 1 verified, 0 edited"),
            "{:?}",
            c.report
        );
        let name = c.set.name.clone();
        assert!(name.starts_with(&dir.join("models").display().to_string()));
        assert!(
            c.set
                .held_out(support_graph::learn::ModelKind::Support)
                .is_some()
        );
        // The set in use was measured on the new set's held-out frames too, and the Models
        // window shows it beside the new set's figures.
        let same = c
            .in_use_on_same
            .as_ref()
            .expect("the set in use was not measured");
        assert!(same.frames > 0);
        assert!(
            same.of(support_graph::learn::ModelKind::Support)
                .is_some_and(|a| (0.0..=1.0).contains(&a))
        );
        h.run();
        assert!(
            h.query_by_label_contains("Switch to the new models")
                .is_some()
        );
        assert!(
            h.query_by_label_contains("in use, new's").is_some(),
            "the Models window does not show the set in use on the new set's frames"
        );
        h.key_press_modifiers(
            egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
            egui::Key::R,
        );
        h.run();
        name
    });
    drop(h);
    let _ = std::fs::remove_dir_all(&dir);
}

/// [`wait_until`] for at most 10 minutes (training in a debug build).
fn wait_until_long(harness: &mut Harness<'_, ViewerApp>, done: impl Fn(&ViewerApp) -> bool) {
    for _ in 0..6000 {
        harness.run();
        if done(harness.state()) {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    panic!("timed out");
}

#[test]
fn statistics_are_written_after_an_edit_and_verify() {
    let dir = folder("stats");
    let mut h = open_frame_3(&dir);
    let t = std::time::Instant::now();
    let (obj, _) = supported_and_wall(h.state());
    h.state_mut().view.selected = Some(obj);
    h.key_press(egui::Key::F);
    h.run();
    let ed = h.state().open.editor.as_ref().unwrap();
    let object = ed.object_of(obj).unwrap();
    let class = ed.annotation.objects[object].class;
    let other = if class == 1 { 2 } else { 1 };
    let ctx = h.ctx.clone();
    h.state_mut().apply(
        &ctx,
        super::UiCommand::Edit(support_graph::annotate::Edit::SetClass {
            object,
            class: other,
        }),
    );
    std::thread::sleep(std::time::Duration::from_millis(300));
    h.run();
    // Edited, then verified, and not saved yet: the frame list says what the frame will be
    // saved as, marked unsaved (it said "(inferred) *").
    assert!(
        h.query_by_label_contains("(edited) *").is_some(),
        "the frame list does not show the unsaved edit"
    );
    h.key_press(egui::Key::V);
    h.run();
    assert!(
        h.query_by_label_contains("(verified) *").is_some(),
        "the frame list does not show the unsaved verification"
    );
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run();
    assert!(h.query_by_label_contains("(verified) *").is_none());
    let open_for = t.elapsed().as_secs_f64();
    let records = support_graph::annotate::store::AnnotationFolder::new(&dir)
        .records()
        .unwrap();
    let rec = records.get("synth-1-0003").expect("no record of frame 3");
    assert_eq!(
        rec.status,
        support_graph::annotate::store::FrameStatus::Verified
    );
    let s = rec.stats.as_ref().expect("no statistics");
    assert_eq!(
        (
            s.supporter_corrections,
            s.type_corrections,
            s.class_corrections
        ),
        (0, 1, 1),
        "{s:?}"
    );
    // From opening (before `t`, by the load) to verified (before `open_for`).
    let secs = s.seconds_to_verified.expect("no time to verified");
    assert!(
        secs >= 0.3 && secs <= open_for + 15.0,
        "{secs} s, open {open_for} s"
    );
    // Saved again later, still verified: the time it took to verify stays.
    std::thread::sleep(std::time::Duration::from_millis(200));
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run();
    let again = support_graph::annotate::store::AnnotationFolder::new(&dir)
        .records()
        .unwrap();
    let s2 = again["synth-1-0003"].stats.clone().unwrap();
    assert_eq!(s2.seconds_to_verified, Some(secs));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Real NYUv2 frame 433 with the confidence rings, the least confident object selected, and
/// the Models window showing a set retrained in the viewer from built-in frame 3 (verified
/// as inferred) beside the shipped one: `screenshots/nyu-0433-confidence.png` (ignored by
/// git, as every picture of the real frames).
#[test]
fn renders_real_frame_433_with_confidence_and_the_models_window() {
    let shared = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/nyuv2");
    if !shared.join("README.md").is_file() {
        assert!(
            std::env::var_os("CI").is_none(),
            "needs {}; CI is set, so this is a failure",
            shared.display()
        );
        eprintln!(
            "renders_real_frame_433_with_confidence: SKIPPED: no {}",
            shared.display()
        );
        return;
    }
    if super::adapter::probe().is_err() {
        assert!(
            std::env::var_os("CI").is_none(),
            "no graphics adapter; CI is set"
        );
        eprintln!("renders_real_frame_433_with_confidence: SKIPPED: no graphics adapter");
        return;
    }
    let dir = folder("shot");
    let mut h = open_frame_3(&dir);
    h.key_press(egui::Key::V);
    h.run();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::R);
    wait_until_long(&mut h, |a| a.model_sets.retrain.is_none());
    let set = h
        .state()
        .model_sets
        .candidate
        .as_ref()
        .expect("retrain failed");
    let models_dir = std::path::PathBuf::from(&set.set.name);
    drop(h);
    let out = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("screenshots/nyu-0433-confidence.png");
    super::render::render(
        support_graph::open_dataset(&shared).unwrap(),
        Models::shipped().map_err(|e| e.to_string()),
        0,
        super::render::RenderView::All,
        [1400.0, 820.0],
        &super::render::RenderOptions {
            confidence: true,
            models_window: true,
            new_models: Some(models_dir),
            ..super::render::RenderOptions::default()
        },
        &out,
    )
    .unwrap();
    let img = image::open(&out).unwrap().to_rgba8();
    // Rings are drawn: pixels of the red-to-green scale's saturated colours.
    let ringed = img
        .pixels()
        .filter(|p| p.0[2] == 40 && (p.0[0] > 150 || p.0[1] > 150))
        .count();
    assert!(ringed > 200, "{ringed} ring pixels");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 37: a set trained on too few frames to measure is refused, saying what it needs;
/// a switch persists in the settings, and a chosen set that no longer loads falls back to
/// the shipped one with a notice.
#[test]
fn a_set_nothing_measures_is_refused_and_the_choice_persists() {
    let dir = folder("safe-switch");
    let mut h = open_frame_3(&dir);
    let mut unmeasured = other_models();
    unmeasured.name = "few-frames".into();
    // Headers as a retrain on one verified frame writes them: nothing held out.
    let header = super::model_set::ModelHeader {
        trained_on: "builtin".into(),
        held_out_accuracy: None,
        training: None,
    };
    unmeasured.headers = super::model_set::KINDS
        .iter()
        .map(|&k| (k, Some(header.clone())))
        .collect();
    h.state_mut().model_sets.candidate = Some(super::model_set::Retrained {
        set: unmeasured,
        report: Vec::new(),
        in_use_on_same: None,
    });
    h.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::R,
    );
    h.run();
    let app = h.state();
    assert_eq!(app.model_sets.current_name().as_deref(), Some("shipped"));
    assert!(
        app.model_sets.candidate.is_some(),
        "the candidate was dropped"
    );
    let notice = app.notice.as_ref().unwrap();
    assert!(
        notice.error && notice.text.contains("not switched") && notice.text.contains("at least 5"),
        "{}",
        notice.text
    );
    let ctx = h.ctx.clone();
    h.state_mut().use_model_set(&ctx, other_models());
    assert_eq!(
        h.state().settings.models_dir,
        Some(std::path::PathBuf::from("other-models"))
    );
    // The next run: the chosen folder is gone, so the shipped set with a notice.
    let settings = h.state().settings.clone();
    drop(h);
    let app = ViewerApp::new(
        Arc::new(support_graph::synth::SynthDataset::builtin()),
        Models::shipped().map_err(|e| e.to_string()),
        settings,
        support_graph::annotate::store::AnnotationFolder::new(&dir),
    );
    assert_eq!(app.model_sets.current_name().as_deref(), Some("shipped"));
    assert_eq!(app.settings.models_dir, None);
    let notice = app.notice.as_ref().unwrap();
    assert!(notice.text.contains("did not load"), "{}", notice.text);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Confidence rings (issue 37, 9): an object whose pixels the brush changed has no ring from
/// the inference the frame loaded with (that was over its old pixels); inference again
/// (Ctrl+I) gives every object its ring over the regions as they are now.
#[test]
fn rings_follow_inference_again_and_leave_out_a_brushed_object() {
    let dir = folder("rings");
    let mut h = open_frame_3(&dir);
    h.state_mut().settings.reinfer_on_edit = false;
    let (obj, _) = supported_and_wall(h.state());
    assert!(
        h.state()
            .shown_confidence()
            .get(obj)
            .copied()
            .flatten()
            .is_some(),
        "no ring on the object as loaded"
    );
    let object = h
        .state()
        .open
        .editor
        .as_ref()
        .unwrap()
        .object_of(obj)
        .unwrap();
    let b = h.state().open.current.as_ref().unwrap().regions[obj].bbox;
    let y = f64::midpoint(b.y0, b.y1);
    let stroke = vec![[b.x0 - 4.0, y], [b.x1 + 4.0, y]];
    {
        let app = h.state_mut();
        let (Some(ed), Some(r)) = (app.open.editor.as_mut(), app.open.current.as_mut()) else {
            panic!("no open frame");
        };
        ed.pixel_edit(
            &support_graph::annotate::PixelEdit::Paint {
                object,
                stroke,
                radius: 4.0,
            },
            r,
        )
        .unwrap();
    }
    h.run();
    let ed = h.state().open.editor.as_ref().unwrap();
    assert!(
        !ed.annotation.objects[object].added.is_empty(),
        "the stroke took no pixel"
    );
    let k = ed.region_of(object).unwrap();
    assert_eq!(
        h.state().shown_confidence().get(k).copied().flatten(),
        None,
        "a brushed object kept the ring of its loaded region"
    );
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::I);
    wait_until(&mut h, |a| {
        a.open
            .editor
            .as_ref()
            .is_some_and(|e| e.current_reinference().is_some())
    });
    let rings = h.state().shown_confidence();
    assert!(
        rings.get(k).copied().flatten().is_some(),
        "no ring on the brushed object after inference again"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
