//! Focus mode of the graph view and the three-views layout, driven headless (egui_kittest)
//! on the real app.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use support_graph::graph::{SceneGraph, VertexKind};
use support_graph::support::Models;

use super::graph_view::focus_set;
use super::tests::{
    adapter_for, app, folder, open_frame_3, snapshot_options, wait_for, zero_times,
};
use super::{UiCommand, ViewLayout, ViewerApp};

/// Whether `u` and `v` are joined in the drawing: a support edge, the root's line to a
/// structure vertex, or a relative position.
fn joined(g: &SceneGraph, u: usize, v: usize) -> bool {
    let pair = |a: usize, b: usize| (a == u && b == v) || (a == v && b == u);
    g.supports
        .iter()
        .any(|e| !e.structural && pair(e.supporter, e.supported))
        || g.relations.iter().any(|e| pair(e.subject, e.object))
        || ((g.vertices[u].kind == VertexKind::Root && g.vertices[v].kind.is_structure())
            || (g.vertices[v].kind == VertexKind::Root && g.vertices[u].kind.is_structure()))
}

#[test]
fn focus_mode_draws_the_selected_object_with_its_neighbours_only() {
    let dir = folder("focus");
    let mut harness = open_frame_3(&dir);
    harness.run();
    // An object with a supporter and something it supports or a relation: a vertex with
    // several neighbours, so that the focus set is neither one vertex nor everything.
    let (vertex, region, all) = {
        let app = harness.state();
        let g = app.open.current.as_ref().unwrap().graph.as_ref().unwrap();
        let v = g
            .vertices
            .iter()
            .filter(|v| v.kind == VertexKind::Object)
            .max_by_key(|v| focus_set(g, v.id).iter().filter(|k| **k).count())
            .unwrap();
        (v.id, v.region.unwrap(), g.vertices.len())
    };
    harness.state_mut().view.selected = Some(region);
    harness.key_press(egui::Key::X);
    harness.run();
    harness.run();
    let app = harness.state();
    assert!(app.settings.graph_focus, "X did not turn focus mode on");
    let g = app.open.current.as_ref().unwrap().graph.as_ref().unwrap();
    let keep = focus_set(g, vertex);
    let shown: Vec<usize> = (0..all)
        .filter(|&i| app.view.graph.drawn[i].is_positive())
        .collect();
    assert!(shown.contains(&vertex), "the focused vertex is not drawn");
    assert!(
        shown.len() > 1 && shown.len() < all,
        "{} of {all} vertices drawn",
        shown.len()
    );
    assert_eq!(keep.len(), all);
    for (u, &kept) in keep.iter().enumerate() {
        let expected = u == vertex || joined(g, u, vertex);
        assert_eq!(kept, expected, "vertex {u} in the focus set");
        assert_eq!(shown.contains(&u), expected, "vertex {u} drawn");
    }
    // The focus drawing is fitted to its panel: no two vertices overlap, none leaves it.
    let panel = app
        .view
        .graph
        .drawn
        .iter()
        .fold(egui::Rect::NOTHING, |a, r| {
            if r.is_positive() { a.union(*r) } else { a }
        });
    assert!(panel.is_positive());
    for (k, &a) in shown.iter().enumerate() {
        for &b in &shown[k + 1..] {
            let (ra, rb) = (app.view.graph.drawn[a], app.view.graph.drawn[b]);
            assert!(!ra.intersects(rb), "vertices {a} and {b} overlap");
        }
        assert!(
            app.view.graph.drawn[a].max.x <= 1400.0 && app.view.graph.drawn[a].min.x >= 0.0,
            "vertex {a} leaves the window"
        );
    }
    // X again shows the whole graph.
    harness.key_press(egui::Key::X);
    harness.run();
    harness.run();
    let app = harness.state();
    assert!(!app.settings.graph_focus);
    assert_eq!(
        app.view
            .graph
            .drawn
            .iter()
            .filter(|r| r.is_positive())
            .count(),
        all
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn focus_mode_without_a_selection_draws_the_whole_graph() {
    let dir = folder("focus-none");
    let mut harness = open_frame_3(&dir);
    let ctx = harness.ctx.clone();
    harness.state_mut().apply(&ctx, UiCommand::ToggleGraphFocus);
    harness.run();
    harness.run();
    let app = harness.state();
    let all = app
        .open
        .current
        .as_ref()
        .unwrap()
        .graph
        .as_ref()
        .unwrap()
        .vertices
        .len();
    assert!(app.settings.graph_focus);
    assert_eq!(
        app.view
            .graph
            .drawn
            .iter()
            .filter(|r| r.is_positive())
            .count(),
        all
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The three views at once on built-in frame 3 against `tests/snapshots/viewer_three_views_3.png`:
/// the image as wide as its column above the point cloud, the graph beside them; a click in
/// the image selects in the graph and the cloud.
#[test]
fn the_three_views_layout_shows_image_cloud_and_graph_at_once() {
    if !adapter_for("the_three_views_layout_shows_image_cloud_and_graph_at_once") {
        return;
    }
    let state = egui_kittest::wgpu::create_render_state(
        egui_kittest::wgpu::default_wgpu_setup(),
        eframe::egui_wgpu::RendererOptions::PREDICTABLE,
    );
    super::cloud_view::init(&state);
    let mut app = app();
    app.settings.frame = 3;
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1400.0, 820.0))
        .renderer(egui_kittest::wgpu::WgpuTestRenderer::from_render_state(
            state,
        ))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    wait_for(&mut harness, "synth-1-0003: ");
    harness.key_press(egui::Key::W);
    harness.run();
    harness.run();
    assert_eq!(harness.state().settings.layout, ViewLayout::ThreeViews);
    {
        let app = harness.state();
        let r = app.open.current.as_ref().unwrap();
        let (origin, scale) = app.view.transform.screen.unwrap();
        // The image fills its column's width (a 640x480 frame in a column of about
        // 440 pixels), at the frame's own aspect.
        let w = r.frame.width() as f32 * scale;
        assert!(w > 400.0, "image drawn {w} pixels wide");
        assert!(origin.x > 200.0 && origin.x < 260.0, "image at {origin:?}");
        assert!(app.view.cloud.is_some(), "no point cloud built");
    }
    // Linked: selecting a region outlines it in the image, its vertex in the graph and
    // colours the cloud (the cloud's data is rebuilt for the selection).
    let region = harness.state().open.current.as_ref().unwrap().regions.len() / 2;
    let before = harness.state().view.cloud.as_ref().unwrap().generation;
    harness.state_mut().view.selected = Some(region);
    harness.run();
    assert!(harness.state().view.cloud.as_ref().unwrap().generation > before);
    harness.state_mut().view.selected = None;
    harness.run();
    zero_times(harness.state_mut());
    harness.run();
    harness.snapshot_options("viewer_three_views_3", &snapshot_options());
}

/// Real NYUv2 frame 433 in focus mode and in the three-views layout, rendered as `render`
/// does into `screenshots/nyu-0433-focus.png` and `nyu-0433-three-views.png` (ignored by
/// git: the data is not ours to ship).
#[test]
fn renders_real_frame_433_in_focus_mode_and_three_views() {
    let shared = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/nyuv2");
    let name = "renders_real_frame_433_in_focus_mode_and_three_views";
    if !shared.join("README.md").is_file() {
        assert!(
            std::env::var_os("CI").is_none(),
            "{name}: needs {}; CI is set, so this is a failure",
            shared.display()
        );
        eprintln!("{name}: SKIPPED: no {}", shared.display());
        return;
    }
    if !adapter_for(name) {
        return;
    }
    let out = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("screenshots");
    let select = focus_region_433(&shared);
    for (file, options) in [
        (
            "nyu-0433-three-views.png",
            super::render::RenderOptions {
                layout: ViewLayout::ThreeViews,
                select: Some(select),
                ..Default::default()
            },
        ),
        (
            "nyu-0433-focus.png",
            super::render::RenderOptions {
                select: Some(select),
                focus: true,
                ..Default::default()
            },
        ),
    ] {
        let dataset = support_graph::open_dataset(&shared).unwrap();
        assert_eq!(dataset.frames()[0].name, "nyu-0433");
        let path = out.join(file);
        let stats = super::render::render(
            dataset,
            Models::shipped().map_err(|e| e.to_string()),
            0,
            super::render::RenderView::All,
            [1400.0, 820.0],
            &options,
            &path,
        )
        .unwrap();
        let img = image::open(&path).unwrap().to_rgba8();
        assert_eq!(img.dimensions(), (1400, 820));
        let distinct: std::collections::BTreeSet<[u8; 4]> =
            img.pixels().step_by(97).map(|p| p.0).collect();
        assert!(
            distinct.len() > 50,
            "{file}: only {} colours",
            distinct.len()
        );
        if options.layout == ViewLayout::ThreeViews {
            assert!(stats.points > 100_000, "{} points", stats.points);
        }
        println!("{file}: one UI frame {:.1} ms", stats.frame_ms);
    }
}

/// The region of frame 433 focus mode is shown on: the object with the most neighbours in
/// the graph the viewer opens with (its inference).
fn focus_region_433(shared: &std::path::Path) -> usize {
    use support_graph::pipeline::{self, PreparedFrame};
    let dataset = support_graph::open_dataset(shared).unwrap();
    let (f, _) = PreparedFrame::load(dataset.as_ref(), 0).unwrap();
    let models = Models::shipped().unwrap();
    let inf = pipeline::infer(
        &f,
        &models,
        &support_graph::support::SupportConfig::default(),
        support_graph::support::Method::Full,
        support_graph::regions::ClassCondition::Inferred,
    );
    let g = pipeline::inferred_graph(&f, &inf, &support_graph::graph::GraphConfig::default());
    g.vertices
        .iter()
        .filter(|v| v.kind == VertexKind::Object)
        .max_by_key(|v| {
            (
                focus_set(&g, v.id).iter().filter(|k| **k).count(),
                std::cmp::Reverse(v.id),
            )
        })
        .and_then(|v| v.region)
        .unwrap()
}

/// Issue 37, 4: the three-views layout holds from 1024x640 to 1920x1080: the graph fits the
/// part of its column that can be seen (at 1024x640 it ran under the inspector, its buttons
/// clipped), and fits again when the window is resized.
#[test]
fn the_three_views_layout_holds_at_1024x640() {
    three_views_at(1024.0, 640.0);
}

/// [`the_three_views_layout_holds_at_1024x640`] on a large window.
#[test]
fn the_three_views_layout_holds_at_1920x1080() {
    three_views_at(1920.0, 1080.0);
}

fn three_views_at(w: f32, h: f32) {
    if !adapter_for("the_three_views_layout_holds") {
        return;
    }
    {
        let state = egui_kittest::wgpu::create_render_state(
            egui_kittest::wgpu::default_wgpu_setup(),
            eframe::egui_wgpu::RendererOptions::PREDICTABLE,
        );
        super::cloud_view::init(&state);
        let mut app = app();
        app.settings.frame = 3;
        app.settings.layout = ViewLayout::ThreeViews;
        let mut harness = Harness::builder()
            .with_size(egui::vec2(w, h))
            .renderer(egui_kittest::wgpu::WgpuTestRenderer::from_render_state(
                state,
            ))
            .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
        wait_for(&mut harness, "synth-1-0003: ");
        harness.run();
        harness.run();
        // Every vertex lies left of the inspector (which starts at least 250 pixels from the
        // right edge) and inside the window.
        let drawn = harness.state().view.graph.drawn.clone();
        assert!(!drawn.is_empty());
        for r in &drawn {
            assert!(
                r.max.x <= w - 250.0 && r.max.y <= h && r.min.x >= 0.0,
                "{w}x{h}: a vertex at {r:?} leaves the graph's panel"
            );
        }
        assert!(
            harness.query_by_label_contains("ground truth").is_some()
                && harness.query_by_label_contains("compare").is_some()
        );
        zero_times(harness.state_mut());
        harness.run();
        harness.snapshot_options(format!("viewer_three_views_{w}x{h}"), &snapshot_options());
    }
}

/// The shortcuts window (F1) fits a 1024x640 window and scrolls its list (issue 37, 4): its
/// end was cut off at the bottom of a small window.
#[test]
fn the_shortcuts_window_fits_a_small_window() {
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1024.0, 640.0))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app());
    wait_for(&mut harness, "regions, camera");
    let ctx = harness.ctx.clone();
    harness.state_mut().apply(&ctx, UiCommand::Help);
    harness.run();
    harness.run();
    assert!(
        harness
            .query_by_label_contains("onto its supporter")
            .is_some(),
        "the shortcuts window did not open"
    );
    let rect = harness
        .ctx
        .memory(|m| m.area_rect(egui::Id::unique(super::windows::SHORTCUTS_WINDOW)))
        .expect("no area for the shortcuts window");
    assert!(
        rect.bottom() <= 640.5 && rect.top() >= -0.5,
        "the shortcuts window runs off a 1024x640 window: {rect:?}"
    );
}

/// Side panels shrink with the window (issue 37, 4): the inspector, widened by dragging its
/// edge on a 1920x1080 window, keeps at most 30% of the width, and when the window shrinks to
/// 1024x640 it shrinks with it, leaving the views their room (egui alone kept it as wide as
/// the window allowed, the views squeezed to nothing).
#[test]
fn side_panels_shrink_with_the_window() {
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1920.0, 1080.0))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app());
    wait_for(&mut harness, "regions, camera");
    harness.run();
    let left_of = |h: &Harness<'_, ViewerApp>| h.get_by_label("Inspector").rect().min.x;
    // The inspector's edge lies just left of its heading; drag it most of the way across.
    let edge = left_of(&harness) - 9.0;
    let (a, b) = (egui::pos2(edge, 600.0), egui::pos2(300.0, 600.0));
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
    harness.run();
    let wide = left_of(&harness);
    assert!(
        wide < edge - 100.0,
        "the drag did not widen the inspector: {edge} -> {wide}"
    );
    assert!(
        wide > 1920.0 * 0.7 - 20.0,
        "the inspector takes more than 30% of 1920: from {wide}"
    );
    harness.set_size(egui::vec2(1024.0, 640.0));
    harness.run();
    harness.run();
    let small = left_of(&harness);
    assert!(
        small > 1024.0 * 0.7 - 20.0,
        "at 1024x640 the inspector starts at {small}: the views are squeezed"
    );
}
