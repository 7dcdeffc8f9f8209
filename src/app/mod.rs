//! The desktop viewer (egui, eframe with the wgpu renderer): a dataset panel, the image view
//! and the scene graph side by side, and an inspector for the selection. It only calls the
//! library; loading and inference run on a worker thread.

mod cloud_view;
mod commands;
mod graph_view;
mod image_view;
mod worker;

#[cfg(test)]
mod tests;

use std::sync::Arc;

use egui::{Color32, RichText};
use support_graph::frame::Dataset;
use support_graph::frame::classes::ClassList;
use support_graph::regions::truth::RegionSupporter;
use support_graph::support::Models;

use cloud_view::{CloudColour, CloudData, Orbit};
use commands::UiCommand;
use image_view::{Channel, FrameTextures, Overlays, ViewTransform};
use worker::{FrameResult, Message, Worker};

/// Settings that persist between runs (eframe storage).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Settings {
    pub channel: Channel,
    pub overlays: Overlays,
    pub frame: usize,
    pub scene_filter: Option<usize>,
    pub show_truth_graph: bool,
    pub point_cloud: bool,
    pub cloud_colour: CloudColour,
    /// The status filter of the dataset panel.
    pub only_not_done: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            channel: Channel::Rgb,
            overlays: Overlays::default(),
            frame: 0,
            scene_filter: None,
            show_truth_graph: false,
            point_cloud: false,
            cloud_colour: CloudColour::Rgb,
            only_not_done: false,
        }
    }
}

const SETTINGS_KEY: &str = "support-graph-viewer";

/// Per-frame status in the dataset panel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Status {
    NotAnnotated,
    Inferred,
}

pub struct ViewerApp {
    dataset: Arc<dyn Dataset>,
    worker: Worker,
    settings: Settings,
    status: Vec<Status>,
    current: Option<FrameResult>,
    textures: Option<FrameTextures>,
    loading: Option<usize>,
    error: Option<String>,
    models_error: Option<String>,
    view: ViewTransform,
    selected: Option<usize>,
    hovered: Option<usize>,
    cloud: Option<CloudData>,
    cloud_key: Option<(usize, CloudColour, Option<usize>)>,
    cloud_generation: u64,
    orbit: Orbit,
}

impl ViewerApp {
    /// A viewer on a dataset; without models it shows frames and regions only.
    pub fn new(
        dataset: Arc<dyn Dataset>,
        models: Result<Models, String>,
        settings: Settings,
    ) -> Self {
        let (models, models_error) = match models {
            Ok(m) => (Some(Arc::new(m)), None),
            Err(e) => (None, Some(e)),
        };
        let n = dataset.len();
        let mut settings = settings;
        if settings.frame >= n {
            settings.frame = 0;
        }
        Self {
            worker: Worker::new(Arc::clone(&dataset), models),
            dataset,
            settings,
            status: vec![Status::NotAnnotated; n],
            current: None,
            textures: None,
            loading: None,
            error: None,
            models_error,
            view: ViewTransform::default(),
            selected: None,
            hovered: None,
            cloud: None,
            cloud_key: None,
            cloud_generation: 0,
            orbit: Orbit::default(),
        }
    }

    fn request(&mut self, ctx: &egui::Context, index: usize) {
        if index >= self.dataset.len() || self.loading == Some(index) {
            return;
        }
        self.settings.frame = index;
        self.loading = Some(index);
        let ctx = ctx.clone();
        self.worker.request(index, move || ctx.request_repaint());
    }

    /// Applies one command: the only place commands take effect.
    pub fn apply(&mut self, ctx: &egui::Context, cmd: UiCommand) {
        let o = &mut self.settings.overlays;
        match cmd {
            UiCommand::NextFrame => {
                let next = (self.settings.frame + 1).min(self.dataset.len().saturating_sub(1));
                self.request(ctx, next);
            }
            UiCommand::PreviousFrame => {
                let prev = self.settings.frame.saturating_sub(1);
                self.request(ctx, prev);
            }
            UiCommand::ShowRgb => self.settings.channel = Channel::Rgb,
            UiCommand::ShowDepth => self.settings.channel = Channel::Depth,
            UiCommand::ShowLabels => self.settings.channel = Channel::Labels,
            UiCommand::ToggleOutlines => o.outlines = !o.outlines,
            UiCommand::ToggleBoxes => o.boxes = !o.boxes,
            UiCommand::ToggleClassNames => o.class_names = !o.class_names,
            UiCommand::ToggleSupportArrows => o.arrows = !o.arrows,
            UiCommand::ResetView => {
                self.view = ViewTransform::default();
                self.orbit = Orbit::default();
            }
            UiCommand::TogglePointCloud => self.settings.point_cloud = !self.settings.point_cloud,
            UiCommand::NextCloudColour => {
                self.settings.cloud_colour = match self.settings.cloud_colour {
                    CloudColour::Rgb => CloudColour::Class,
                    CloudColour::Class => CloudColour::Region,
                    CloudColour::Region => CloudColour::Height,
                    CloudColour::Height => CloudColour::Rgb,
                };
            }
            UiCommand::Reinfer => {
                let f = self.settings.frame;
                self.loading = None;
                self.request(ctx, f);
            }
        }
    }

    fn receive(&mut self, ctx: &egui::Context) {
        while let Ok(m) = self.worker.receiver.try_recv() {
            match m {
                Message::Loaded(r) => {
                    if self.loading == Some(r.index) {
                        self.loading = None;
                    }
                    if r.inference.is_some()
                        && let Some(s) = self.status.get_mut(r.index)
                    {
                        *s = Status::Inferred;
                    }
                    self.textures = Some(FrameTextures::new(ctx, &r));
                    self.error = None;
                    self.selected = None;
                    self.current = Some(*r);
                }
                Message::Failed { index, error } => {
                    if self.loading == Some(index) {
                        self.loading = None;
                    }
                    self.error = Some(format!("frame {index}: {error}"));
                }
            }
        }
    }

    /// The whole UI inside `ui` (the tests drive this).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.receive(&ctx);
        if self.current.is_none()
            && self.loading.is_none()
            && self.error.is_none()
            && !self.dataset.is_empty()
        {
            self.request(&ctx, self.settings.frame);
        }
        for cmd in UiCommand::ALL {
            if ctx.input_mut(|i| i.consume_shortcut(&cmd.shortcut())) {
                self.apply(&ctx, cmd);
            }
        }
        egui::Panel::top("menu").show(ui, |ui| self.menu(ui));
        egui::Panel::left("dataset")
            .resizable(true)
            .default_size(220.0)
            .show(ui, |ui| self.dataset_panel(ui));
        egui::Panel::right("inspector")
            .resizable(true)
            .default_size(260.0)
            .show(ui, |ui| self.inspector(ui));
        egui::CentralPanel::default().show(ui, |ui| self.views(ui));
    }

    fn menu(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        ui.horizontal(|ui| {
            egui::MenuBar::new().ui(ui, |ui| {
                ui.menu_button("View", |ui| {
                    for cmd in UiCommand::ALL {
                        let text = format!(
                            "{}    {}",
                            cmd.label(),
                            ctx.format_shortcut(&cmd.shortcut())
                        );
                        if ui.button(text).clicked() {
                            self.apply(&ctx, cmd);
                            ui.close();
                        }
                    }
                });
            });
            ui.separator();
            ui.label(self.dataset.describe());
            if let Some(i) = self.loading {
                ui.spinner();
                ui.label(format!("loading frame {i}..."));
            }
            if let Some(e) = &self.models_error {
                ui.colored_label(Color32::YELLOW, format!("no inference: {e}"));
            }
        });
    }

    fn dataset_panel(&mut self, ui: &mut egui::Ui) {
        let cl = ClassList::builtin();
        let ctx = ui.ctx().clone();
        ui.heading("Frames");
        let done = self
            .status
            .iter()
            .filter(|s| **s == Status::Inferred)
            .count();
        ui.label(format!("{done} of {} inferred", self.status.len()));
        egui::ComboBox::from_label("scene type")
            .selected_text(
                self.settings
                    .scene_filter
                    .and_then(|s| cl.scene_types.get(s))
                    .map_or("all", String::as_str),
            )
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut self.settings.scene_filter, None, "all");
                for (k, s) in cl.scene_types.iter().enumerate() {
                    ui.selectable_value(&mut self.settings.scene_filter, Some(k), s);
                }
            });
        ui.checkbox(
            &mut self.settings.only_not_done,
            "only frames not inferred yet",
        );
        let mut pick = None;
        egui::ScrollArea::vertical().show(ui, |ui| {
            for f in self.dataset.frames() {
                if self.settings.scene_filter.is_some()
                    && f.scene_type != self.settings.scene_filter
                {
                    continue;
                }
                if self.settings.only_not_done
                    && self.status.get(f.index) == Some(&Status::Inferred)
                {
                    continue;
                }
                let scene = f
                    .scene_type
                    .and_then(|s| cl.scene_types.get(s))
                    .map_or("-", String::as_str);
                let status = match self.status.get(f.index) {
                    Some(Status::Inferred) => "inferred",
                    _ => "not annotated",
                };
                let text = format!("{:>3} {}  {scene}  ({status})", f.index, f.name);
                if ui
                    .selectable_label(f.index == self.settings.frame, text)
                    .clicked()
                {
                    pick = Some(f.index);
                }
            }
        });
        if let Some(i) = pick {
            self.request(&ctx, i);
        }
    }

    fn inspector(&mut self, ui: &mut egui::Ui) {
        let cl = ClassList::builtin();
        ui.heading("Inspector");
        if let Some(e) = &self.error {
            ui.colored_label(Color32::RED, e);
        }
        let Some(r) = &self.current else {
            ui.label("no frame yet");
            return;
        };
        ui.label(format!(
            "{}: {} regions, camera {:.2} m above the floor",
            r.frame.source.name,
            r.regions.len(),
            r.camera_height
        ));
        if let Some(inf) = &r.inference {
            ui.label(format!(
                "scene: {}; energy {:.2} (LP bound {:.2}, {:?}); build {:.1} ms, LP {:.1} ms",
                cl.scene_types
                    .get(inf.scene_type)
                    .map_or("?", String::as_str),
                inf.energy,
                inf.lp_bound,
                inf.optimality,
                inf.build_ms,
                inf.solve_ms
            ));
            for f in &inf.flags {
                ui.colored_label(Color32::YELLOW, f);
            }
        }
        ui.separator();
        let Some(id) = self.selected.or(self.hovered) else {
            ui.label("hover or click a region");
            return;
        };
        let Some(reg) = r.regions.get(id) else { return };
        ui.label(RichText::new(format!("region {id}: {}", cl.working_name(reg.class))).strong());
        ui.label(format!(
            "{} pixels; heights {:.2} to {:.2} m",
            reg.pixel_count, reg.bottom, reg.top
        ));
        let describe = |s: RegionSupporter| match s {
            RegionSupporter::Floor => "is the floor".to_owned(),
            RegionSupporter::Region {
                region,
                support_type,
            } => {
                format!(
                    "supported from {} by region {region} ({})",
                    support_type.name(),
                    r.regions
                        .get(region)
                        .map_or("?", |x| cl.working_name(x.class))
                )
            }
            RegionSupporter::Hidden { support_type } => {
                format!("supported from {} by something hidden", support_type.name())
            }
            RegionSupporter::Unknown => "supporter unknown".to_owned(),
        };
        if let Some(ri) = r.inference.as_ref().and_then(|i| i.regions.get(id)) {
            ui.label(format!("inferred: {}", describe(ri.supporter)));
            ui.label(format!(
                "colour {} ({:.2})",
                ri.colour, ri.colour_probability
            ));
            ui.label(format!(
                "E_SP {:.3}, E_C {:.3}, C_C {:.3}, C_dist {:.3}",
                ri.e_sp, ri.e_c, ri.c_class_pair, ri.c_dist
            ));
        }
        if let Some(t) = r.truth.get(id) {
            ui.label(format!("ground truth: {}", describe(*t)));
        }
    }

    fn views(&mut self, ui: &mut egui::Ui) {
        let (Some(r), Some(tex)) = (&self.current, &self.textures) else {
            ui.centered_and_justified(|ui| ui.label("loading..."));
            return;
        };
        let mut clicked = None;
        let mut hovered = None;
        // The point cloud's vertices are rebuilt only when frame, colouring or selection change.
        if self.settings.point_cloud {
            let key = (r.index, self.settings.cloud_colour, self.selected);
            if self.cloud_key != Some(key) {
                if self.cloud_key.is_none_or(|k| k.0 != r.index) {
                    let pts: Vec<[f32; 3]> = r
                        .room_points
                        .iter()
                        .step_by(50)
                        .filter(|p| p[0].is_finite())
                        .copied()
                        .collect();
                    self.orbit = Orbit::framing(&pts, r.camera);
                }
                self.cloud_generation += 1;
                self.cloud = Some(CloudData::new(
                    r,
                    self.settings.cloud_colour,
                    self.selected,
                    self.cloud_generation,
                ));
                self.cloud_key = Some(key);
            }
        }
        ui.columns(2, |cols| {
            cols[0].horizontal(|ui| {
                ui.selectable_value(&mut self.settings.point_cloud, false, "image");
                ui.selectable_value(&mut self.settings.point_cloud, true, "point cloud");
            });
            if let (Some(data), true) = (&self.cloud, self.settings.point_cloud) {
                cloud_view::show(&mut cols[0], data, &mut self.orbit);
            } else {
                let (h, c) = image_view::show(
                    &mut cols[0],
                    r,
                    tex,
                    self.settings.channel,
                    self.settings.overlays,
                    &mut self.view,
                    self.selected,
                );
                hovered = h;
                clicked = c;
            }
            cols[1].horizontal(|ui| {
                ui.label("scene graph:");
                ui.selectable_value(&mut self.settings.show_truth_graph, false, "inferred");
                ui.selectable_value(&mut self.settings.show_truth_graph, true, "ground truth");
            });
            let g = if self.settings.show_truth_graph {
                r.truth_graph.as_ref()
            } else {
                r.graph.as_ref()
            };
            match g {
                Some(g) => {
                    if let Some(c) = graph_view::show(&mut cols[1], g, self.selected) {
                        clicked = Some(c);
                    }
                }
                None => {
                    cols[1].label("no graph for this frame");
                }
            }
        });
        self.hovered = hovered;
        if clicked.is_some() {
            self.selected = clicked;
        }
    }
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, SETTINGS_KEY, &self.settings);
    }
}

/// Opens the viewer on a dataset (blocks until the window closes).
pub fn run(dataset: Box<dyn Dataset>, models: Result<Models, String>) -> Result<(), eframe::Error> {
    let dataset: Arc<dyn Dataset> = Arc::from(dataset);
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1400.0, 820.0])
            .with_title("support-graph"),
        ..eframe::NativeOptions::default()
    };
    eframe::run_native(
        "support-graph",
        options,
        Box::new(move |cc| {
            if let Some(state) = cc.wgpu_render_state.as_ref() {
                cloud_view::init(state);
            }
            let settings = cc
                .storage
                .and_then(|s| eframe::get_value(s, SETTINGS_KEY))
                .unwrap_or_default();
            Ok(Box::new(ViewerApp::new(dataset, models, settings)))
        }),
    )
}
