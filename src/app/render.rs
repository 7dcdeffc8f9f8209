//! Headless rendering of the real UI (egui_kittest with its wgpu renderer, which runs on
//! Mesa's software Vulkan): `support-graph render` writes what a user would see as a PNG.

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use egui_kittest::Harness;
use support_graph::frame::Dataset;
use support_graph::graph::store::AnnotationFolder;
use support_graph::support::Models;

use super::{Settings, ViewerApp};

/// Which part of the UI to render.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RenderView {
    Image,
    Cloud,
    Graph,
    /// The whole window: panels, both views and the inspector.
    All,
}

/// What rendering measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderStats {
    /// Loading the frame in the background (geometry, regions, inference), milliseconds.
    pub load_ms: f64,
    /// One whole UI frame (layout, paint, software render and read-back), milliseconds:
    /// the median of `frames` renders.
    pub frame_ms: f64,
    pub frames: usize,
    /// Points in the cloud, where it was drawn.
    pub points: usize,
}

/// Renders frame `index` of `dataset` as the viewer shows it and writes a PNG to `out`;
/// `point_cloud` shows the cloud in place of the image in the whole-window view.
#[allow(clippy::too_many_arguments)]
pub fn render(
    dataset: Box<dyn Dataset>,
    models: Result<Models, String>,
    index: usize,
    view: RenderView,
    size: [f32; 2],
    compare: bool,
    point_cloud: bool,
    out: &Path,
) -> Result<RenderStats, String> {
    if index >= dataset.len() {
        return Err(format!(
            "frame {index} is out of range: the dataset has {} frame(s)",
            dataset.len()
        ));
    }
    let state = egui_kittest::wgpu::create_render_state(
        egui_kittest::wgpu::default_wgpu_setup(),
        eframe::egui_wgpu::RendererOptions::PREDICTABLE,
    );
    super::cloud_view::init(&state);
    let settings = Settings {
        frame: index,
        point_cloud: point_cloud || view == RenderView::Cloud,
        compare,
        ..Settings::default()
    };
    // A folder nobody writes to: rendering never saves.
    let folder = AnnotationFolder::new(std::env::temp_dir().join("support-graph-render"));
    let mut app = ViewerApp::new(Arc::from(dataset), models, settings, folder);
    app.solo = match view {
        RenderView::All => None,
        v => Some(v),
    };
    let mut harness = Harness::builder()
        .with_size(egui::vec2(size[0], size[1]))
        .renderer(egui_kittest::wgpu::WgpuTestRenderer::from_render_state(
            state,
        ))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    let t = Instant::now();
    while harness.state().current.is_none() {
        if let Some(e) = &harness.state().error {
            return Err(e.clone());
        }
        if t.elapsed() > Duration::from_mins(5) {
            return Err("the frame did not load within 300 s".into());
        }
        harness.step();
        std::thread::sleep(Duration::from_millis(10));
    }
    let load_ms = harness.state().current.as_ref().map_or(0.0, |c| c.load_ms);
    harness.run_steps(4);
    let mut times = Vec::new();
    let mut image = None;
    for _ in 0..5 {
        let t = Instant::now();
        harness.step();
        image = Some(harness.render()?);
        times.push(t.elapsed().as_secs_f64() * 1000.0);
    }
    times.sort_by(f64::total_cmp);
    let image = image.ok_or("nothing rendered")?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    image
        .save(out)
        .map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(RenderStats {
        load_ms,
        frame_ms: times[times.len() / 2],
        frames: times.len(),
        points: harness.state().cloud.as_ref().map_or(0, |c| c.points.len()),
    })
}
