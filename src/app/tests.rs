//! The viewer driven headless by egui_kittest: it loads a generated frame in the background,
//! shows it, and takes commands.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::Arc;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use support_graph::support::Models;
use support_graph::synth::SynthDataset;

use super::{Settings, ViewerApp};

fn app() -> ViewerApp {
    let dataset = Arc::new(SynthDataset::builtin());
    ViewerApp::new(
        dataset,
        Models::shipped().map_err(|e| e.to_string()),
        Settings::default(),
    )
}

/// Runs the UI until a label containing `text` shows (the worker is on another thread), for
/// at most 12 s.
fn wait_for<S>(harness: &mut Harness<'_, S>, text: &str) {
    for _ in 0..600 {
        harness.run();
        std::thread::sleep(std::time::Duration::from_millis(20));
        if harness.query_by_label_contains(text).is_some() {
            return;
        }
    }
}

/// Zeroes the measured times shown in the inspector: they differ from run to run.
fn zero_times(app: &mut ViewerApp) {
    if let Some(inf) = app.current.as_mut().and_then(|c| c.inference.as_mut()) {
        inf.build_ms = 0.0;
        inf.solve_ms = 0.0;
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
#[test]
fn renders_the_viewer_on_a_built_in_frame() {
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
    harness.snapshot("viewer_builtin_3");
}

/// The point cloud of built-in frame 3, drawn by the wgpu paint callback (the pipeline is
/// set up on the test renderer as the viewer sets it up on its window).
#[test]
fn renders_the_point_cloud_through_wgpu() {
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
            .cloud
            .as_ref()
            .is_some_and(|c| c.points.len() > 100_000)
    );
    harness.snapshot("viewer_point_cloud_3");
}
