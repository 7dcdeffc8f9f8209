//! Headless rendering of the real UI (egui_kittest with its wgpu renderer, which runs on
//! Mesa's software Vulkan): `support-graph render` writes what a user would see as a PNG.

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use egui_kittest::Harness;
use support_graph::annotate::store::AnnotationFolder;
use support_graph::frame::Dataset;
use support_graph::support::Models;

use super::commands::UiCommand;
use super::{Settings, ViewLayout, ViewerApp};

/// Which part of the UI to render.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RenderView {
    Image,
    Cloud,
    Graph,
    /// The whole window: panels, both views and the inspector.
    All,
}

/// How the viewer is set up for the picture, besides the frame, the view and the size.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RenderOptions {
    /// Compare mode: the inferred graph over the ground truth.
    pub compare: bool,
    /// In the whole-window view, the point cloud in place of the image.
    pub point_cloud: bool,
    /// After the picture, time an edit and its re-inference through the UI.
    pub edit: bool,
    /// How the central area shows the views.
    pub layout: ViewLayout,
    /// The region selected before the picture (an id of the frame's regions as loaded).
    pub select: Option<usize>,
    /// Focus mode of the graph view, on the selection.
    pub focus: bool,
    /// Each object's supporter confidence as rings, the least confident object selected.
    pub confidence: bool,
    /// The Models window open.
    pub models_window: bool,
    /// A model set (`train all --out DIR`) shown in the Models window as the new one.
    pub new_models: Option<std::path::PathBuf>,
}

/// What rendering measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderStats {
    /// Loading the frame in the background (geometry, regions, inference), milliseconds.
    pub load_ms: f64,
    /// One whole UI frame (layout, paint, software render and read-back), milliseconds:
    /// the median of `frames` renders.
    pub frame_ms: f64,
    /// Of it, the UI's own work (layout and paint, as egui runs it each frame): the median.
    pub ui_ms: f64,
    /// Of it, tessellation, the renderer and the read-back of the image: the median.
    pub draw_ms: f64,
    pub frames: usize,
    /// Points in the cloud, where it was drawn.
    pub points: usize,
    /// With `edit`: how long the annotator waits, from the edit to the rendered frame.
    pub edit: Option<EditLatency>,
}

/// One edit as the annotator sees it, through the real UI: a supporter set by hand
/// ([`super::timing::edit_to_time`]), then inference again on the worker with the edit held.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EditLatency {
    pub regions: usize,
    /// From the edit command to its frame rendered (derivation, graph, layout, paint,
    /// render and read-back), milliseconds.
    pub edit_shown_ms: f64,
    /// From the re-inference command to the frame that shows its answer rendered.
    pub reinference_shown_ms: f64,
    /// Of it, inference on the worker as it reported.
    pub reinference_ms: f64,
}

/// Times an edit and its re-inference through the UI of `harness`.
fn time_edit(harness: &mut Harness<'_, ViewerApp>) -> Result<EditLatency, String> {
    let (command, regions) = super::timing::edit_to_time(harness.state())
        .ok_or("no object rests on another: nothing to edit")?;
    let ctx = harness.ctx.clone();
    let t = Instant::now();
    harness.state_mut().apply(&ctx, command);
    harness.step();
    harness.render()?;
    let edit_shown_ms = t.elapsed().as_secs_f64() * 1000.0;
    harness.state_mut().open.reinfer_ms = None;
    let t = Instant::now();
    harness.state_mut().apply(&ctx, UiCommand::Reinfer);
    loop {
        harness.step();
        if let Some(ms) = harness.state().open.reinfer_ms {
            harness.render()?;
            return Ok(EditLatency {
                regions,
                edit_shown_ms,
                reinference_shown_ms: t.elapsed().as_secs_f64() * 1000.0,
                reinference_ms: ms,
            });
        }
        if let Some(e) = &harness.state().open.error {
            return Err(e.clone());
        }
        if t.elapsed() > Duration::from_mins(1) {
            return Err("inference again did not answer within 60 s".into());
        }
    }
}

/// The offscreen renderer, as egui_kittest sets it up (software rasterisers first), or an
/// error saying that no graphics adapter answered (where egui_kittest would panic).
pub fn render_state() -> Result<eframe::egui_wgpu::RenderState, String> {
    let setup = egui_kittest::wgpu::default_wgpu_setup();
    let instance = pollster::block_on(setup.new_instance());
    pollster::block_on(eframe::egui_wgpu::RenderState::create(
        &eframe::egui_wgpu::WgpuConfiguration {
            wgpu_setup: setup,
            ..Default::default()
        },
        &instance,
        None,
        eframe::egui_wgpu::RendererOptions::PREDICTABLE,
    ))
    .map_err(|e| {
        format!(
            "no graphics adapter to render with ({e}); install Mesa's software Vulkan (lavapipe) \
             and set WGPU_BACKEND=vulkan, or check WGPU_BACKEND"
        )
    })
}

/// Renders frame `index` of `dataset` as the viewer shows it, set up as `options` say, and
/// writes a PNG to `out`.
/// The start of `render`'s private folders' names in the temporary folder.
const RENDER_PREFIX: &str = "support-graph-render-";

/// Removes the private folders of `render` runs that are no longer running (killed), where
/// they are this user's.
fn remove_stale_render_folders() {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let Ok(me) = std::fs::metadata("/proc/self").map(|m| m.uid()) else {
            return;
        };
        let Ok(rd) = std::fs::read_dir(std::env::temp_dir()) else {
            return;
        };
        for e in rd.filter_map(Result::ok) {
            let name = e.file_name();
            let Some(pid) = name
                .to_str()
                .and_then(|n| support_graph::util::temporary_pid(n, RENDER_PREFIX))
            else {
                continue;
            };
            let ours =
                std::fs::symlink_metadata(e.path()).is_ok_and(|m| m.is_dir() && m.uid() == me);
            if ours && support_graph::util::process_alive(pid) == Some(false) {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
}

pub fn render(
    dataset: Box<dyn Dataset>,
    models: Result<Models, String>,
    index: usize,
    view: RenderView,
    size: [f32; 2],
    options: &RenderOptions,
    out: &Path,
) -> Result<RenderStats, String> {
    let RenderOptions {
        compare,
        point_cloud,
        edit,
        layout,
        select,
        focus,
        confidence,
        models_window,
        new_models,
    } = options.clone();
    if index >= dataset.len() {
        return Err(format!(
            "frame {index} is out of range: the dataset has {} frame(s)",
            dataset.len()
        ));
    }
    let state = render_state()?;
    super::cloud_view::init(&state);
    let settings = Settings {
        frame: index,
        point_cloud: point_cloud || view == RenderView::Cloud,
        compare,
        show_confidence: confidence,
        layout,
        graph_focus: focus,
        ..Settings::default()
    };
    // A fresh private folder (removed when rendering ends): rendering never saves, and
    // nothing another user left in a shared temporary folder is read as an annotation.
    // Its name holds this process's id, so that a later run removes what a killed one left.
    remove_stale_render_folders();
    let private = tempfile::Builder::new()
        .prefix(&format!("{RENDER_PREFIX}{}-", std::process::id()))
        .tempdir()
        .map_err(|e| format!("creating a private temporary folder: {e}"))?;
    // Removed also when a signal ends the program (the folder is untracked when it drops).
    support_graph::util::track_in_flight(private.path());
    let folder = AnnotationFolder::new(private.path());
    let mut app = ViewerApp::new(Arc::from(dataset), models, settings, folder);
    app.view.solo = match view {
        RenderView::All => None,
        v => Some(v),
    };
    let mut harness = Harness::builder()
        .with_size(egui::vec2(size[0], size[1]))
        .allow_missing_glyphs()
        .renderer(egui_kittest::wgpu::WgpuTestRenderer::from_render_state(
            state,
        ))
        .build_ui_state(|ui, app: &mut ViewerApp| app.show(ui), app);
    super::fonts::install(&harness.ctx);
    let t = Instant::now();
    while harness.state().open.current.is_none() {
        if let Some(e) = &harness.state().open.error {
            return Err(e.clone());
        }
        if t.elapsed() > Duration::from_mins(5) {
            return Err("the frame did not load within 300 s".into());
        }
        harness.step();
        std::thread::sleep(Duration::from_millis(10));
    }
    let load_ms = harness
        .state()
        .open
        .current
        .as_ref()
        .map_or(0.0, |c| c.load_ms);
    if confidence {
        let ctx = harness.ctx.clone();
        harness
            .state_mut()
            .apply(&ctx, super::UiCommand::NextLeastConfident);
    }
    harness.state_mut().model_sets.window_open = models_window;
    if let Some(dir) = new_models {
        let set = super::model_set::ModelSet::load(&dir)?;
        harness.state_mut().model_sets.candidate = Some(super::model_set::Retrained {
            set,
            report: vec![format!("loaded from {}", dir.display())],
            in_use_on_same: None,
        });
    }
    if let Some(region) = select {
        let regions = harness
            .state()
            .open
            .current
            .as_ref()
            .map_or(0, |c| c.regions.len());
        if region >= regions {
            return Err(format!(
                "--select {region}: frame {index} has {regions} regions (0 to {})",
                regions.saturating_sub(1)
            ));
        }
        harness.state_mut().view.selected = Some(region);
    }
    harness.run_steps(4);
    let (mut times, mut ui, mut draw) = (Vec::new(), Vec::new(), Vec::new());
    let mut image = None;
    for _ in 0..5 {
        let t = Instant::now();
        harness.step();
        let stepped = t.elapsed();
        image = Some(harness.render()?);
        let all = t.elapsed();
        times.push(all.as_secs_f64() * 1000.0);
        ui.push(stepped.as_secs_f64() * 1000.0);
        draw.push(all.saturating_sub(stepped).as_secs_f64() * 1000.0);
    }
    let median = support_graph::util::median;
    let image = image.ok_or("nothing rendered")?;
    support_graph::util::output::write_image(out, &image::DynamicImage::ImageRgba8(image))
        .map_err(|e| e.to_string())?;
    let edit = if edit {
        Some(time_edit(&mut harness)?)
    } else {
        None
    };
    Ok(RenderStats {
        edit,
        load_ms,
        frame_ms: median(&mut times),
        ui_ms: median(&mut ui),
        draw_ms: median(&mut draw),
        frames: times.len(),
        points: harness
            .state()
            .view
            .cloud
            .as_ref()
            .map_or(0, |c| c.points.len()),
    })
}
