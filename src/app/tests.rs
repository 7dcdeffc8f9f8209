//! The viewer driven headless by egui_kittest: it loads a generated frame in the background,
//! shows it, and takes commands.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::Arc;

use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, SnapshotOptions};
use support_graph::support::Models;
use support_graph::synth::SynthDataset;

use super::{Settings, ViewerApp};

/// A fresh annotation folder for one test.
pub(super) fn folder(test: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("sg-app-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn app_in(dir: &std::path::Path) -> ViewerApp {
    let dataset = Arc::new(SynthDataset::builtin());
    ViewerApp::new(
        dataset,
        Models::shipped().map_err(|e| e.to_string()),
        Settings::default(),
        support_graph::annotate::store::AnnotationFolder::new(dir),
    )
}

/// An app whose annotation folder (shown in the inspector, so in snapshots) has a fixed
/// name; these tests never save.
pub(super) fn app() -> ViewerApp {
    app_in(&std::env::temp_dir().join("sg-app-snapshots"))
}

/// Runs the UI until a label containing `text` shows (the worker is on another thread), for
/// at most 12 s.
pub(super) fn wait_for<S>(harness: &mut Harness<'_, S>, text: &str) {
    for _ in 0..600 {
        harness.run();
        std::thread::sleep(std::time::Duration::from_millis(20));
        if harness.query_by_label_contains(text).is_some() {
            return;
        }
    }
}

/// Zeroes the measured times shown in the inspector: they differ from run to run.
pub(super) fn zero_times(app: &mut ViewerApp) {
    if let Some(inf) = app.open.current.as_mut().and_then(|c| c.inference.as_mut()) {
        inf.build_ms = 0.0;
        inf.solve_ms = 0.0;
    }
    if let Some(c) = app.open.current.as_mut() {
        c.load_ms = 0.0;
    }
}

#[test]
fn loads_the_first_frame_in_the_background_and_steps_on() {
    let mut app = app();
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .build_ui(|ui| app.show(ui));
    wait_for(&mut harness, "regions, camera");
    assert!(
        harness.query_by_label_contains("synth-1-0000: ").is_some(),
        "the first frame never showed"
    );
    harness.get_by_label_contains("View").click();
    harness.run();
    harness.get_by_label_contains("Next frame").click();
    wait_for(&mut harness, "synth-1-0001: ");
    assert!(
        harness.query_by_label_contains("synth-1-0001: ").is_some(),
        "Next frame did not load frame 1"
    );
}

/// The viewer on built-in frame 3, rendered by wgpu (Vulkan lavapipe where `WGPU_BACKEND`
/// pins it) against `tests/snapshots/viewer_builtin_3.png`. The measured times in the
/// inspector are zeroed first: they differ from run to run.
/// Pixels a snapshot may differ in: software adapters (Vulkan lavapipe, GL llvmpipe) rasterise
/// a few dozen edge pixels of the point cloud differently; a view drawn wrong or not at all
/// differs in tens of thousands of the 1400x820 window's pixels.
const SNAPSHOT_TOLERANCE_PIXELS: usize = 400;

/// Snapshot comparison with [`SNAPSHOT_TOLERANCE_PIXELS`].
pub(super) fn snapshot_options() -> SnapshotOptions {
    SnapshotOptions::new().max_failed_pixels(SNAPSHOT_TOLERANCE_PIXELS)
}

/// Whether a graphics adapter answers for the rendering tests, printing which one. Without
/// one the test fails under `CI` and otherwise says it skipped.
pub(super) fn adapter_for(test: &str) -> bool {
    match super::adapter::probe() {
        Ok(info) => {
            eprintln!("{test}: rendering on {}", super::adapter::describe(&info));
            true
        }
        Err(e) => {
            assert!(
                std::env::var_os("CI").is_none(),
                "{test}: {e}; CI is set, so this is a failure"
            );
            eprintln!("{test}: SKIPPED: {e}");
            false
        }
    }
}

#[test]
fn renders_the_viewer_on_a_built_in_frame() {
    if !adapter_for("renders_the_viewer_on_a_built_in_frame") {
        return;
    }
    let mut app = app();
    app.settings.frame = 3;
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .wgpu()
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    wait_for(&mut harness, "synth-1-0003: ");
    assert!(harness.query_by_label_contains("synth-1-0003: ").is_some());
    zero_times(harness.state_mut());
    harness.run();
    harness.snapshot_options("viewer_builtin_3", &snapshot_options());
}

/// The point cloud of built-in frame 3, drawn by the wgpu paint callback (the pipeline is
/// set up on the test renderer as the viewer sets it up on its window).
#[test]
fn renders_the_point_cloud_through_wgpu() {
    if !adapter_for("renders_the_point_cloud_through_wgpu") {
        return;
    }
    let state = egui_kittest::wgpu::create_render_state(
        egui_kittest::wgpu::default_wgpu_setup(),
        eframe::egui_wgpu::RendererOptions::PREDICTABLE,
    );
    super::cloud_view::init(&state);
    let mut app = app();
    app.settings.frame = 3;
    app.settings.point_cloud = true;
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .renderer(egui_kittest::wgpu::WgpuTestRenderer::from_render_state(
            state,
        ))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    wait_for(&mut harness, "synth-1-0003: ");
    assert!(harness.query_by_label_contains("synth-1-0003: ").is_some());
    zero_times(harness.state_mut());
    harness.run();
    assert!(
        harness
            .state()
            .view
            .cloud
            .as_ref()
            .is_some_and(|c| c.points.len() > 100_000)
    );
    harness.snapshot_options("viewer_point_cloud_3", &snapshot_options());
}

/// Where region `region` of the shown frame is on screen: one of its own pixels (a centroid
/// may fall on another region).
fn region_on_screen(app: &ViewerApp, region: usize) -> egui::Pos2 {
    let r = app.open.current.as_ref().unwrap();
    let (origin, scale) = app.view.transform.screen.unwrap();
    let w = r.frame.width();
    let px = &r.regions[region].pixels;
    let p = px[px.len() / 2];
    assert_eq!(r.owner[p as usize] as usize, region);
    origin + egui::vec2((p % w) as f32 + 0.5, (p / w) as f32 + 0.5) * scale
}

/// Drags with the primary button from `a` to `b` in a few steps.
fn drag<S>(harness: &mut Harness<'_, S>, a: egui::Pos2, b: egui::Pos2) {
    harness.hover_at(a);
    harness.run();
    harness.drag_at(a);
    harness.run();
    for k in 1..=5 {
        harness.hover_at(a + (b - a) * (k as f32 / 5.0));
        harness.run();
    }
    harness.drop_at(b);
    harness.run();
}

/// Loads built-in frame 3 in an app on `dir`, waiting for it.
pub(super) fn open_frame_3(dir: &std::path::Path) -> Harness<'static, ViewerApp> {
    let mut app = app_in(dir);
    app.settings.frame = 3;
    app.autosave_after = 0.0;
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    wait_for(&mut harness, "synth-1-0003: ");
    assert!(
        harness.state().open.editor.is_some(),
        "no annotation opened"
    );
    harness
}

/// An object supported by another object, and a wall that is neither, as shown regions.
pub(super) fn supported_and_wall(app: &ViewerApp) -> (usize, usize) {
    let cl = support_graph::frame::classes::ClassList::builtin();
    let ed = app.open.editor.as_ref().unwrap();
    let wall = cl.working_id("wall").unwrap();
    let (obj, sup) = ed
        .annotation
        .live_objects()
        .filter(|(_, o)| !["floor", "wall", "ceiling"].contains(&cl.working_name(o.class)))
        .find_map(|(k, o)| match o.supporter {
            RegionSupporter::Region { region, .. } => Some((k, region)),
            _ => None,
        })
        .unwrap();
    let w = ed
        .annotation
        .live_objects()
        .find(|(k, o)| *k != sup && o.class == wall)
        .map(|(k, _)| k)
        .unwrap();
    (ed.region_of(obj).unwrap(), ed.region_of(w).unwrap())
}

use support_graph::annotate::Edit;
use support_graph::regions::truth::RegionSupporter;

#[test]
fn drag_a_supporter_flip_undo_redo_and_save() {
    let dir = folder("author");
    let mut harness = open_frame_3(&dir);
    let (obj, wall) = supported_and_wall(harness.state());
    let (a, b) = (
        region_on_screen(harness.state(), obj),
        region_on_screen(harness.state(), wall),
    );
    drag(&mut harness, a, b);
    let object = |h: &Harness<'_, ViewerApp>| {
        let ed = h.state().open.editor.as_ref().unwrap();
        ed.annotation.objects[ed.object_of(obj).unwrap()].clone()
    };
    let wall_object = harness
        .state()
        .open
        .editor
        .as_ref()
        .unwrap()
        .object_of(wall)
        .unwrap();
    let dragged = object(&harness).supporter;
    assert!(
        matches!(dragged, RegionSupporter::Region { region, .. } if region == wall_object),
        "the drag did not set the supporter: {dragged:?}"
    );
    // Select it, flip its type with F, undo (Ctrl+Z) and redo (Ctrl+Shift+Z).
    harness.get_by_label_contains("View"); // The UI is up.
    harness.state_mut().view.selected = Some(obj);
    harness.key_press(egui::Key::F);
    harness.run();
    let flipped = object(&harness).supporter;
    assert_ne!(flipped.support_type(), dragged.support_type());
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.run();
    assert_eq!(object(&harness).supporter, dragged);
    harness.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::Z,
    );
    harness.run();
    assert_eq!(object(&harness).supporter, flipped);
    // The same edits on the library's annotation give the expected matrix.
    let expected = {
        let app = harness.state();
        let r = app.open.current.as_ref().unwrap();
        let inf = r.inference.as_ref().unwrap();
        let mut a =
            support_graph::annotate::Annotation::from_inference(&r.frame, &r.base_regions, inf);
        let o = app.open.editor.as_ref().unwrap().object_of(obj).unwrap();
        a.apply(&Edit::SetSupporter {
            object: o,
            supporter: dragged,
        })
        .unwrap();
        a.apply(&Edit::FlipSupportType { object: o }).unwrap();
        let d = a.derive(&r.frame, &r.analysis, &r.base_regions);
        a.graph(
            &r.analysis,
            &d,
            &support_graph::graph::build::GraphConfig::default(),
        )
        .adjacency()
    };
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    harness.run();
    let path = dir.join("synth-1-0003.graph.json");
    let saved = support_graph::graph::file::load(&path).unwrap();
    assert_eq!(saved.adjacency(), expected);
    let flipped_type = flipped.support_type().unwrap();
    assert!(
        saved
            .supports
            .iter()
            .any(|e| !e.structural && e.support_type == flipped_type),
    );
    assert!(saved.provenance.edited && saved.provenance.modified.is_some());
    assert!(!harness.state().open.editor.as_ref().unwrap().dirty);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unsaved_edits_survive_a_crash_and_are_offered_back() {
    let dir = folder("recover");
    let edited = {
        let mut harness = open_frame_3(&dir);
        let (obj, _) = supported_and_wall(harness.state());
        harness.state_mut().view.selected = Some(obj);
        harness.key_press(egui::Key::H);
        harness.run();
        harness.key_press(egui::Key::F);
        harness.run();
        // The autosave runs on the next frame after the (zero) delay.
        harness.run();
        let ed = harness.state().open.editor.as_ref().unwrap();
        assert!(ed.dirty && !ed.since_autosave, "not autosaved");
        ed.annotation.clone()
        // The harness and app are dropped here without saving: the crash.
    };
    let mut harness = open_frame_3(&dir);
    wait_for(&mut harness, "Unsaved edits found");
    harness.get_by_label("Recover").click();
    harness.run();
    let ed = harness.state().open.editor.as_ref().unwrap();
    assert_eq!(ed.annotation, edited, "the recovered edits differ");
    assert!(ed.dirty);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A writer that always fails, like a full disk.
struct FullDisk;

impl support_graph::annotate::store::FileWriter for FullDisk {
    fn write(&self, _: &std::path::Path, _: &[u8]) -> std::io::Result<()> {
        Err(std::io::Error::other("No space left on device"))
    }
}

#[test]
fn a_full_disk_a_folder_that_cannot_be_made_and_broken_json_are_told_not_fatal() {
    // A full disk: the message shows, the saved file stays as it was, the edits stay.
    let dir = folder("fail");
    let mut harness = open_frame_3(&dir);
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    harness.run();
    let path = dir.join("synth-1-0003.graph.json");
    let before = std::fs::read(&path).unwrap();
    let (obj, _) = supported_and_wall(harness.state());
    harness.state_mut().view.selected = Some(obj);
    harness.key_press(egui::Key::H);
    harness.run();
    harness.state_mut().set_writer(Arc::new(FullDisk));
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    harness.run();
    assert!(
        harness
            .query_by_label_contains("not saved (edits kept)")
            .is_some()
    );
    assert!(harness.query_by_label_contains("No space left").is_some());
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert!(harness.state().open.editor.as_ref().unwrap().dirty);
    drop(harness);
    // An annotation folder that cannot be made (a file is in its place).
    let blocked = folder("blocked");
    std::fs::write(&blocked, "not a folder").unwrap();
    let mut harness = open_frame_3(&blocked);
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    harness.run();
    assert!(
        harness
            .query_by_label_contains("not saved (edits kept)")
            .is_some()
    );
    drop(harness);
    let _ = std::fs::remove_file(&blocked);
    // An annotation file broken by hand: a message naming it, the file left alone, and the
    // frame opens from inference.
    let ann = dir.join("synth-1-0003.annotation.json");
    std::fs::write(&ann, "{ \"format\": ").unwrap();
    let _ = std::fs::remove_dir_all(dir.join(".recovery"));
    let mut harness = open_frame_3(&dir);
    harness.run();
    assert!(
        harness
            .query_by_label_contains("synth-1-0003.annotation.json: invalid JSON")
            .is_some()
    );
    assert_eq!(std::fs::read_to_string(&ann).unwrap(), "{ \"format\": ");
    assert!(
        !harness
            .state()
            .open
            .editor
            .as_ref()
            .unwrap()
            .annotation
            .provenance
            .edited
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The annotator's view mid-edit, rendered by wgpu against `tests/snapshots/viewer_editing_3.png`:
/// an object selected, its supporter dragged onto a wall, the class list open.
#[test]
fn renders_the_viewer_while_editing() {
    if !adapter_for("renders_the_viewer_while_editing") {
        return;
    }
    let dir = folder("editing-snapshot");
    let mut app = app_in(&dir);
    app.settings.frame = 3;
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .wgpu()
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    wait_for(&mut harness, "synth-1-0003: ");
    let (obj, wall) = supported_and_wall(harness.state());
    let (a, b) = (
        region_on_screen(harness.state(), obj),
        region_on_screen(harness.state(), wall),
    );
    drag(&mut harness, a, b);
    harness.state_mut().view.selected = Some(obj);
    harness.key_press(egui::Key::T);
    harness.run();
    zero_times(harness.state_mut());
    harness.state_mut().folder = support_graph::annotate::store::AnnotationFolder::new(
        std::env::temp_dir().join("sg-app-snapshots"),
    );
    harness.run();
    harness.snapshot_options("viewer_editing_3", &snapshot_options());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Real frame 433 of the NYUv2 samples in `../shared`, rendered in each view into
/// `screenshots/nyu-0433-*.png` (not committed: the data is not ours to ship). Skips with a
/// message where `../shared` is missing, fails when `CI` is set.
#[test]
fn renders_real_frame_433_in_every_view() {
    let shared = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/nyuv2");
    if !shared.join("README.md").is_file() {
        assert!(
            std::env::var_os("CI").is_none(),
            "renders_real_frame_433_in_every_view: needs {}; CI is set, so this is a failure",
            shared.display()
        );
        eprintln!(
            "renders_real_frame_433_in_every_view: SKIPPED: no {}",
            shared.display()
        );
        return;
    }
    if !adapter_for("renders_real_frame_433_in_every_view") {
        return;
    }
    let out = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("screenshots");
    for (view, name) in [
        (super::render::RenderView::Image, "image"),
        (super::render::RenderView::Cloud, "cloud"),
        (super::render::RenderView::Graph, "graph"),
        (super::render::RenderView::All, "all"),
    ] {
        let dataset = support_graph::open_dataset(&shared).unwrap();
        assert_eq!(dataset.frames()[0].name, "nyu-0433");
        let path = out.join(format!("nyu-0433-{name}.png"));
        let stats = super::render::render(
            dataset,
            Models::shipped().map_err(|e| e.to_string()),
            0,
            view,
            [1400.0, 820.0],
            &super::render::RenderOptions {
                // The image view also times an edit.
                edit: view == super::render::RenderView::Image,
                ..Default::default()
            },
            &path,
        )
        .unwrap();
        // The image view also times an edit and its re-inference through the UI.
        if let Some(e) = stats.edit {
            assert!(e.regions > 3 && e.reinference_ms > 0.0, "{e:?}");
            assert!(e.reinference_shown_ms >= e.reinference_ms, "{e:?}");
            println!(
                "nyu-0433 edit on {} regions: shown in {:.0} ms, inference again shown in {:.0} ms",
                e.regions, e.edit_shown_ms, e.reinference_shown_ms
            );
        } else {
            assert!(view != super::render::RenderView::Image, "no edit timed");
        }
        let img = image::open(&path).unwrap().to_rgba8();
        assert_eq!(img.dimensions(), (1400, 820));
        // Something was drawn: many distinct colours, not one flat panel.
        let distinct: std::collections::BTreeSet<[u8; 4]> =
            img.pixels().step_by(97).map(|p| p.0).collect();
        assert!(
            distinct.len() > 50,
            "{name}: only {} colours",
            distinct.len()
        );
        if view == super::render::RenderView::Cloud {
            assert!(stats.points > 100_000, "{} points", stats.points);
        }
        println!(
            "nyu-0433 {name}: loaded in {:.0} ms, one UI frame {:.1} ms",
            stats.load_ms, stats.frame_ms
        );
    }
}

#[test]
fn a_vertex_click_selects_its_region_and_view_commands_switch_views() {
    let dir = folder("select");
    let mut harness = open_frame_3(&dir);
    harness.run();
    let (vertex, region, rect) = {
        let app = harness.state();
        let g = app.open.current.as_ref().unwrap().graph.as_ref().unwrap();
        let v = g
            .vertices
            .iter()
            .find(|v| v.kind == support_graph::graph::VertexKind::Object)
            .unwrap();
        (v.id, v.region.unwrap(), app.view.graph.drawn[v.id])
    };
    harness.get_by_label_contains("View");
    harness.hover_at(rect.center());
    harness.run();
    // Hovering a vertex highlights its edges (the view records which vertex that is).
    assert_eq!(harness.state().view.graph.hovered, Some(vertex));
    harness.drag_at(rect.center());
    harness.drop_at(rect.center());
    harness.run();
    assert_eq!(
        harness.state().view.selected,
        Some(region),
        "clicking vertex {vertex} did not select region {region}"
    );
    // The image view outlines the selected region: its box is drawn whatever the overlays.
    assert!(harness.state().view.transform.screen.is_some());
    // C switches to the point cloud, K cycles the colouring, G turns compare mode on.
    let colour = harness.state().settings.cloud_colour;
    harness.key_press(egui::Key::C);
    harness.key_press(egui::Key::K);
    harness.key_press(egui::Key::G);
    harness.run();
    let s = &harness.state().settings;
    assert!(s.point_cloud && s.compare && s.cloud_colour != colour);
    // Saved graphs export as a bundle and CSVs.
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::E);
    harness.run();
    let bundle =
        support_graph::graph::export::read_bundle(&dir.join("export/bundle.json")).unwrap();
    assert_eq!(bundle.len(), 1);
    assert!(dir.join("export/synth-1-0003.adjacency.csv").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A file dropped on the window, as a native integration hands it to egui.
#[derive(Debug)]
struct Dropped(std::path::PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &std::path::Path {
        &self.0
    }

    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

/// Drops a file onto the window.
fn drop_file(harness: &mut Harness<'_, ViewerApp>, path: &std::path::Path) {
    harness
        .input_mut()
        .dropped_files
        .push(Arc::new(Dropped(path.to_path_buf())));
    harness.run();
}

/// Drag-and-drop: a `*.graph.json` dropped on the window becomes the reference of compare
/// mode; a broken one is told, naming the file, and the reference stays; a dataset folder
/// dropped on the window opens, its first frame loading.
#[test]
fn dropped_graph_files_compare_and_dropped_datasets_open() {
    let dir = folder("drop");
    std::fs::create_dir_all(&dir).unwrap();
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app_in(&dir));
    wait_for(&mut harness, "synth-1-0000: ");
    let graph = harness.state().open.editor.as_ref().unwrap().graph.clone();
    let good = dir.join("reference.graph.json");
    support_graph::graph::file::save(&graph, &good).unwrap();
    drop_file(&mut harness, &good);
    assert!(harness.state().settings.compare, "compare mode not on");
    assert_eq!(harness.state().open.reference.as_ref(), Some(&graph));

    let broken = dir.join("broken.graph.json");
    std::fs::write(&broken, "{ not json").unwrap();
    drop_file(&mut harness, &broken);
    let notice = harness.state().notice.as_ref().unwrap();
    assert!(notice.error, "{}", notice.text);
    assert!(notice.text.contains("broken.graph.json"), "{}", notice.text);
    assert_eq!(harness.state().open.reference.as_ref(), Some(&graph));

    let data = dir.join("dropped-dataset");
    for k in 0..2 {
        let f = support_graph::synth::generate(9, k, &support_graph::synth::SynthConfig::default());
        support_graph::synth::write(&f, &data.join(format!("{k:04}"))).unwrap();
    }
    drop_file(&mut harness, &data);
    assert_eq!(harness.state().dataset.len(), 2);
    wait_for(&mut harness, "synth-9-0000: ");
    assert!(
        harness.query_by_label_contains("synth-9-0000: ").is_some(),
        "the dropped dataset's first frame never showed"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// With inference again after every edit (Alt+I), an edit brings inference's answer for
/// everything not held, and one undo takes back both; redo brings both again.
#[test]
fn inference_after_every_edit_joins_the_edits_undo_step() {
    let dir = folder("reinfer-on-edit");
    let mut harness = open_frame_3(&dir);
    let (obj, _) = supported_and_wall(harness.state());
    // An object inference would class otherwise, not held: inference again restores it.
    let (stale, inferred_class) = {
        let ed = harness.state_mut().open.editor.as_mut().unwrap();
        let (k, o) = ed
            .annotation
            .live_objects()
            .find(|(k, o)| Some(*k) != ed.object_of(obj) && !o.class_held)
            .map(|(k, o)| (k, o.clone()))
            .unwrap();
        ed.annotation.objects[k].class = if o.class == 2 { 3 } else { 2 };
        (k, o.class)
    };
    let before = harness
        .state()
        .open
        .editor
        .as_ref()
        .unwrap()
        .annotation
        .clone();
    harness.key_press_modifiers(egui::Modifiers::ALT, egui::Key::I);
    harness.run();
    assert!(harness.state().settings.reinfer_on_edit);
    harness.state_mut().open.reinfer_ms = None;
    harness.state_mut().view.selected = Some(obj);
    harness.key_press(egui::Key::H);
    for _ in 0..600 {
        harness.run();
        if harness.state().open.reinfer_ms.is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(
        harness.state().open.reinfer_ms.is_some(),
        "no inference after the edit"
    );
    let after = harness
        .state()
        .open
        .editor
        .as_ref()
        .unwrap()
        .annotation
        .clone();
    let o = harness
        .state()
        .open
        .editor
        .as_ref()
        .unwrap()
        .object_of(obj)
        .unwrap();
    assert!(after.objects[o].supporter_held);
    assert!(matches!(
        after.objects[o].supporter,
        RegionSupporter::Hidden { .. }
    ));
    assert_eq!(after.objects[stale].class, inferred_class);
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.run();
    assert_eq!(
        harness.state().open.editor.as_ref().unwrap().annotation,
        before
    );
    harness.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::Z,
    );
    harness.run();
    assert_eq!(
        harness.state().open.editor.as_ref().unwrap().annotation,
        after
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The folder dialogs, answered by the test where the native dialog would ask the user:
/// File > Open dataset (Ctrl+O) opens the folder picked, Annotation folder (Ctrl+Shift+O)
/// starts in the current folder and sends the next save to the one picked, and a cancelled
/// dialog changes nothing.
#[test]
fn the_folder_dialogs_open_a_dataset_and_choose_the_annotation_folder() {
    let dir = folder("dialogs");
    let data = dir.join("picked-dataset");
    for k in 0..2 {
        let f = support_graph::synth::generate(8, k, &support_graph::synth::SynthConfig::default());
        support_graph::synth::write(&f, &data.join(format!("{k:04}"))).unwrap();
    }
    let annotations = dir.join("picked-annotations");
    let answers = std::rc::Rc::new(std::cell::RefCell::new(vec![
        Some(annotations.clone()),
        None,
        Some(data.clone()),
    ]));
    let starts = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
    let mut app = app_in(&dir.join("first-annotations"));
    app.pick_folder = {
        let (answers, starts) = (answers.clone(), starts.clone());
        Box::new(move |start| {
            starts
                .borrow_mut()
                .push(start.map(std::path::Path::to_path_buf));
            answers.borrow_mut().pop().flatten()
        })
    };
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    wait_for(&mut harness, "synth-1-0000: ");
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::O);
    harness.run();
    assert_eq!(harness.state().dataset.len(), 2);
    wait_for(&mut harness, "synth-8-0000: ");
    assert!(harness.query_by_label_contains("synth-8-0000: ").is_some());
    // Cancelled: the annotation folder stays.
    let shift = egui::Modifiers::COMMAND | egui::Modifiers::SHIFT;
    harness.key_press_modifiers(shift, egui::Key::O);
    harness.run();
    assert_eq!(harness.state().folder.dir, dir.join("first-annotations"));
    // An unsaved edit, then the other folder: the edit stays, and the next save has it.
    let (obj, _) = supported_and_wall(harness.state());
    harness.state_mut().view.selected = Some(obj);
    harness.key_press(egui::Key::H);
    harness.run();
    let edited = harness
        .state()
        .open
        .editor
        .as_ref()
        .unwrap()
        .annotation
        .clone();
    harness.key_press_modifiers(shift, egui::Key::O);
    harness.run();
    assert_eq!(harness.state().folder.dir, annotations);
    let ed = harness.state().open.editor.as_ref().unwrap();
    assert!(
        ed.dirty && ed.annotation == edited,
        "the unsaved edit was lost"
    );
    assert_eq!(
        starts.borrow().as_slice(),
        [
            None,
            Some(dir.join("first-annotations")),
            Some(dir.join("first-annotations"))
        ]
    );
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    harness.run();
    assert!(annotations.join("synth-8-0000.graph.json").is_file());
    assert!(
        !dir.join("first-annotations")
            .join("synth-8-0000.graph.json")
            .exists()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 18, items 7 and 9: a dataset path and frame names in scripts the default fonts lack
/// (CJK, emoji), and a frame name of 10 MB, render without a panic and in bounded time.
#[test]
fn names_in_any_script_or_of_any_length_render() {
    let dir = folder("names").join("数据");
    let long = "客".repeat(10 << 20 >> 2);
    for (k, name) in ["客厅-1 🛋", long.as_str()].into_iter().enumerate() {
        let mut f =
            support_graph::synth::generate(3, k, &support_graph::synth::SynthConfig::default())
                .frame;
        f.source.name = name.to_owned();
        support_graph::frame::folder::write_frame(&f, &dir.join(format!("f{k}"))).unwrap();
    }
    for frame in [0, 1] {
        let dataset = support_graph::open_dataset(&dir).unwrap();
        let out = dir.join(format!("render-{frame}.png"));
        let t = std::time::Instant::now();
        super::render::render(
            dataset,
            Models::shipped().map_err(|e| e.to_string()),
            frame,
            super::render::RenderView::All,
            [1000.0, 700.0],
            &super::render::RenderOptions::default(),
            &out,
        )
        .unwrap();
        assert!(
            t.elapsed() < std::time::Duration::from_mins(1),
            "frame {frame} took {:?}",
            t.elapsed()
        );
        assert!(image::open(&out).is_ok());
    }
    let _ = std::fs::remove_dir_all(dir.parent().unwrap());
}

/// Issue 18, item 5: news from the background does not hide the message that the frame's
/// annotation file is broken.
#[test]
fn a_broken_annotation_stays_told_over_background_news() {
    let dir = folder("broken-kept");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("synth-1-0003.annotation.json"), "{ \"format\": ").unwrap();
    let mut harness = open_frame_3(&dir);
    harness.run();
    harness
        .state_mut()
        .tell_background("inference done on 12 frame(s)");
    harness.run();
    assert!(
        harness
            .query_by_label_contains("synth-1-0003.annotation.json: invalid JSON")
            .is_some()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The screen point of image point (x, y).
fn image_on_screen(app: &ViewerApp, x: f64, y: f64) -> egui::Pos2 {
    let (origin, scale) = app.view.transform.screen.unwrap();
    origin + egui::vec2(x as f32, y as f32) * scale
}

#[test]
fn the_cut_splits_the_selected_object_and_the_brush_moves_pixels() {
    let dir = folder("pixel-tools");
    let mut harness = open_frame_3(&dir);
    harness.get_by_label_contains("View"); // The UI is up.
    let objects = |h: &Harness<'_, ViewerApp>| {
        h.state()
            .open
            .editor
            .as_ref()
            .unwrap()
            .annotation
            .objects
            .len()
    };
    // The largest region, cut from top to bottom through the middle of its box.
    let (region, bbox, pixels) = {
        let r = harness.state().open.current.as_ref().unwrap();
        let big = r.regions.iter().max_by_key(|x| x.pixel_count).unwrap();
        (big.id, big.bbox, big.pixel_count)
    };
    let before = objects(&harness);
    harness.state_mut().view.selected = Some(region);
    harness.key_press_modifiers(egui::Modifiers::SHIFT, egui::Key::S);
    harness.run();
    let cx = f64::midpoint(bbox.x0, bbox.x1);
    let (a, b) = (
        image_on_screen(harness.state(), cx, bbox.y0.max(0.5)),
        image_on_screen(harness.state(), cx, bbox.y1 - 0.5),
    );
    drag(&mut harness, a, b);
    assert_eq!(objects(&harness), before + 1, "the cut made no new object");
    {
        let app = harness.state();
        let ed = app.open.editor.as_ref().unwrap();
        let r = app.open.current.as_ref().unwrap();
        let kept = ed.region_of(ed.object_of(region).unwrap()).unwrap();
        let new = ed.region_of(before).unwrap();
        assert_eq!(
            r.regions[kept].pixel_count + r.regions[new].pixel_count,
            pixels
        );
    }
    // Undo takes the cut back.
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.run();
    assert_eq!(objects(&harness), before);
    // The brush: a stroke from another region's pixel moves pixels to the selected object.
    let (other, from) = {
        let r = harness.state().open.current.as_ref().unwrap();
        let o = r
            .regions
            .iter()
            .find(|x| x.id != region && x.pixel_count > 2000)
            .unwrap();
        (o.id, o.pixels[o.pixels.len() / 2])
    };
    let w = harness.state().open.current.as_ref().unwrap().frame.width();
    let (x, y) = (f64::from(from % w) + 0.5, f64::from(from / w) + 0.5);
    let grown_before = harness.state().open.current.as_ref().unwrap().regions[region].pixel_count;
    harness.state_mut().view.selected = Some(region);
    harness.key_press_modifiers(egui::Modifiers::SHIFT, egui::Key::B);
    harness.run();
    let (a, b) = (
        image_on_screen(harness.state(), x, y),
        image_on_screen(harness.state(), x + 6.0, y),
    );
    drag(&mut harness, a, b);
    let app = harness.state();
    let ed = app.open.editor.as_ref().unwrap();
    let r = app.open.current.as_ref().unwrap();
    let grown = ed.region_of(ed.object_of(region).unwrap()).unwrap();
    assert!(
        r.regions[grown].pixel_count > grown_before,
        "the brush moved no pixel ({} before, {} after)",
        grown_before,
        r.regions[grown].pixel_count
    );
    assert!(ed.object_of(other).is_some());
    assert!(ed.can_undo());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two frames of one name would share their annotation files: the viewer opens them but
/// refuses to save either (and autosaves nothing), saying why.
#[test]
fn frames_of_one_name_are_never_saved_over_each_other() {
    let dir = folder("namesakes");
    let data = dir.join("data");
    for k in 0..2 {
        let frame =
            support_graph::synth::generate(1, k, &support_graph::synth::SynthConfig::default());
        let d = data.join(format!("{k:04}"));
        support_graph::synth::write(&frame, &d).unwrap();
        let meta = d.join("frame.json");
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&meta).unwrap()).unwrap();
        v["source"]["name"] = "kitchen".into();
        std::fs::write(&meta, v.to_string()).unwrap();
    }
    let dataset: Arc<dyn support_graph::frame::Dataset> =
        Arc::from(support_graph::open_dataset(&data).unwrap());
    let annotations = dir.join("annotations");
    let mut app = ViewerApp::new(
        dataset,
        Models::shipped().map_err(|e| e.to_string()),
        Settings::default(),
        support_graph::annotate::store::AnnotationFolder::new(&annotations),
    );
    app.autosave_after = 0.0;
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    wait_for(&mut harness, "kitchen: ");
    let refused = harness
        .state()
        .open
        .editor
        .as_ref()
        .and_then(|e| e.refused.clone())
        .unwrap_or_default();
    assert!(refused.contains("both named \"kitchen\""), "{refused:?}");
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    // An edit waiting for its autosave (the wait is 0 here): nothing is autosaved either.
    if let Some(ed) = harness.state_mut().open.editor.as_mut() {
        ed.since_autosave = true;
        ed.dirty = true;
    }
    harness.run();
    harness.run();
    let mut written = Vec::new();
    let mut dirs = vec![annotations.clone()];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                dirs.push(p);
            } else {
                written.push(p);
            }
        }
    }
    assert!(
        written
            .iter()
            .all(|p| !p.to_string_lossy().contains("kitchen")),
        "{written:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A frame whose dataset support rows run in a cycle (issue 36, 7): the inspector says which
/// rows were left out of its truth.
#[test]
fn support_rows_left_out_of_the_truth_are_shown() {
    let dir = folder("cycle-rows");
    let data = dir.join("data");
    let f = support_graph::synth::generate(9, 0, &support_graph::synth::SynthConfig::default());
    support_graph::synth::write(&f, &data.join("0000")).unwrap();
    let truth = data.join("0000").join("truth.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&truth).unwrap()).unwrap();
    let rows = v["support_labels"].as_array_mut().unwrap();
    let row = |r: &serde_json::Value, k: usize| r[k].as_i64().unwrap();
    // An object on another object, whose own first row is turned to point back at it.
    let (a, b) = rows
        .iter()
        .map(|r| (row(r, 0), row(r, 1)))
        .find(|&(_, b)| b > 0 && rows.iter().any(|r| row(r, 0) == b && row(r, 1) > 0))
        .unwrap();
    let under_b = rows.iter_mut().find(|r| row(r, 0) == b).unwrap();
    under_b[1] = a.into();
    std::fs::write(&truth, v.to_string()).unwrap();
    let dataset: Arc<dyn support_graph::frame::Dataset> =
        Arc::from(support_graph::open_dataset(&data).unwrap());
    let app = ViewerApp::new(
        dataset,
        Models::shipped().map_err(|e| e.to_string()),
        Settings::default(),
        support_graph::annotate::store::AnnotationFolder::new(dir.join("ann")),
    );
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    wait_for(&mut harness, "left out of its truth");
    assert!(
        harness
            .query_by_label_contains("left out of its truth")
            .is_some(),
        "the inspector does not say that rows were left out"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 37: a labelled frame opens with the dataset's classes and scene type, the
/// inspector says where a class comes from with the classifier's guess beside it, and
/// Ctrl+L switches to the classifier's classes; the status bar names the models.
#[test]
fn frames_open_with_the_dataset_classes_and_ctrl_l_shows_the_classifier() {
    use support_graph::frame::Dataset;
    let dir = folder("labels-first");
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app_in(&dir));
    wait_for(&mut harness, "synth-1-0000: ");
    let cl = support_graph::frame::classes::ClassList::builtin();
    let frame = SynthDataset::builtin().load(0).unwrap();
    let truth_scene = cl.scene_types[frame.scene_type.unwrap()].clone();
    {
        let app = harness.state();
        assert_eq!(
            app.worker.classes,
            support_graph::regions::ClassCondition::Given
        );
        let ed = app.open.editor.as_ref().unwrap();
        assert_eq!(ed.annotation.scene_type, truth_scene);
        let r = app.open.current.as_ref().unwrap();
        // Every label region's class is its label's.
        for (o, reg) in ed.annotation.objects.iter().zip(r.base_regions.iter()) {
            assert_eq!(o.class, reg.class, "region {}", reg.id);
        }
        assert_eq!(r.class_guesses.len(), r.base_regions.len());
    }
    assert!(
        harness
            .query_by_label_contains("models: shipped, trained on generated rooms")
            .is_some()
    );
    let at = region_on_screen(harness.state(), 1);
    harness.hover_at(at);
    harness.run();
    harness.get_by_label_contains("class from the dataset's labels");
    harness.get_by_label_contains("classifier: ");
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::L);
    wait_for(&mut harness, "classes from the classifier");
    assert_eq!(
        harness.state().worker.classes,
        support_graph::regions::ClassCondition::Inferred
    );
    wait_for(&mut harness, "synth-1-0000: ");
    for _ in 0..100 {
        harness.run();
        if harness.state().open.loading.is_none() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let at = region_on_screen(harness.state(), 1);
    harness.hover_at(at);
    harness.run();
    harness.get_by_label_contains("the classifier's guess");
    // The scene type stays the dataset's.
    let ed = harness.state().open.editor.as_ref().unwrap();
    assert_eq!(ed.annotation.scene_type, truth_scene);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 37, 8: a frame without usable depth is not inferred (it was given a full graph); it
/// opens for annotation from its labels, and the inspector and cloud say why.
#[test]
fn a_frame_without_depth_is_not_inferred() {
    let dir = folder("no-depth");
    let data = dir.join("data");
    let f = support_graph::synth::generate(9, 0, &support_graph::synth::SynthConfig::default());
    support_graph::synth::write(&f, &data.join("0000")).unwrap();
    let depth = data.join("0000").join("depth.png");
    let zero =
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(f.frame.width(), f.frame.height());
    zero.save(&depth).unwrap();
    let dataset: Arc<dyn support_graph::frame::Dataset> =
        Arc::from(support_graph::open_dataset(&data).unwrap());
    let app = ViewerApp::new(
        dataset,
        Models::shipped().map_err(|e| e.to_string()),
        Settings::default(),
        support_graph::annotate::store::AnnotationFolder::new(dir.join("ann")),
    );
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    wait_for(&mut harness, "not inferred");
    let app = harness.state();
    let r = app.open.current.as_ref().expect("the frame opened");
    assert!(r.inference.is_none(), "a frame without depth was inferred");
    let ed = app.open.editor.as_ref().expect("an editor");
    assert_eq!(ed.annotation.objects.len(), r.base_regions.len());
    assert!(harness.query_by_label_contains("not inferred").is_some());
    let _ = std::fs::remove_dir_all(&dir);
}
