//! The desktop viewer (egui, eframe with the wgpu renderer): a dataset panel, the image view
//! and the scene graph side by side, and an inspector for the selection. It only calls the
//! library; loading and inference run on a worker thread.
//!
//! A module per part of the window, each with its own state and a `ui` function that returns
//! the [`UiCommand`]s asked for: [`menu`] and [`status_bar`] (the top bar), [`dataset_panel`],
//! [`inspector`], [`views`] (image or point cloud beside the graph, with [`image_view`],
//! [`cloud_view`], [`graph_view`] and [`compare`] mode), [`windows`] (class list, shortcuts,
//! recovery). [`ViewerApp`] holds the session's state: its options ([`settings`]), the open
//! frame with its editor ([`open_frame`]), how it is viewed ([`view_state`]), the dataset,
//! the unsaved annotations and the model sets; [`dispatch`] is where commands take effect,
//! [`commands`] lists them with their shortcuts, and [`frames`] follows a frame from the
//! worker into the editor.

pub mod adapter;
mod cloud_view;
mod commands;
mod compare;
mod confidence_view;
mod dataset_panel;
mod dialogs;
mod dispatch;
mod editor;
pub mod fonts;
mod frames;
mod graph_layout;
mod graph_view;
mod image_view;
mod inspector;
mod labels;
mod menu;
mod model_set;
mod models_menu;
mod open_frame;
mod paint;
pub mod render;
mod settings;
mod stats;
mod status_bar;
mod timing;
mod view_state;
mod views;
mod windows;
mod worker;

#[cfg(test)]
mod detection_tests;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_loop;
#[cfg(test)]
mod view_tests;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use support_graph::annotate::Annotation;
use support_graph::annotate::store::{AnnotationFolder, AtomicWriter, FileWriter};
use support_graph::frame::Dataset;
use support_graph::support::Models;
use support_graph::support::energy::FrameInference;

pub use commands::UiCommand;
use compare::CompareMode;
use dataset_panel::DatasetPanel;
use open_frame::OpenFrame;
pub use settings::{GraphSource, Settings, ViewLayout};
use status_bar::Notice;
use view_state::{Mode, ViewState};
use windows::Windows;
use worker::{BatchProgress, Worker};

const SETTINGS_KEY: &str = "support-graph-viewer";
/// Unsaved edits go to the recovery file this long after the last change.
const AUTOSAVE_SECS: f32 = 3.0;
/// How long a frame that asked for inference again waits for the worker's answer before it
/// is drawn. With the regions' features kept, inference after an edit takes about 8 ms at 40
/// regions on one core (13-17 ms in a window sharing the cores with a software renderer), so
/// the frame that asked shows the answer instead of the one after it; longer work shows a
/// frame later, and the UI never waits longer than this.
const REINFER_WAIT: std::time::Duration = std::time::Duration::from_millis(30);

/// The brush's radius, image pixels.
const BRUSH_RADIUS: f32 = 4.0;

/// The largest share of the window's width a side panel (the frame list, the inspector) may
/// take; the views keep the rest.
const SIDE_PANEL_SHARE: f32 = 0.3;

pub struct ViewerApp {
    dataset: Arc<dyn Dataset>,
    worker: Worker,
    /// The viewer's options: what the user chose, saved across runs.
    settings: Settings,
    /// The frames and their status.
    dataset_panel: DatasetPanel,
    /// The frame open now: its load, its editor, what was inferred from it.
    open: OpenFrame,
    /// How the open frame is looked at: zoom, selection, orbit, the graph's layout, the mode.
    view: ViewState,
    models_error: Option<String>,
    folder: AnnotationFolder,
    writer: Arc<dyn FileWriter>,
    /// Unsaved annotations of frames the user left (also in their recovery files).
    pending: BTreeMap<usize, Annotation>,
    /// Inference per frame, from this frame's load or a run over all frames.
    inferences: BTreeMap<usize, FrameInference>,
    batch: Option<Arc<BatchProgress>>,
    /// The class list, the shortcuts and the recovery offer.
    windows: Windows,
    notice: Option<Notice>,
    /// `gui --time-window`: frame and edit timings of the real window.
    window_timing: Option<timing::WindowTiming>,
    /// Seconds after the last change that unsaved edits go to the recovery file.
    autosave_after: f32,
    /// Asks for a folder (to open a dataset, to choose the annotation folder).
    pick_folder: dialogs::FolderDialog,
    /// Asks for a detection file.
    pick_file: dialogs::FileDialog,
    /// The detection file opened (File > Open detections..., `gui --detections`): frames
    /// not yet annotated open with its regions.
    detections: Option<Arc<worker::OpenDetections>>,
    /// Compare mode's figures and edge judgements.
    compare: CompareMode,
    /// The model set in use, a new one, a retrain (the Models menu).
    model_sets: model_set::ModelsState,
    /// Seconds each frame was open, for the annotation statistics.
    clock: stats::AnnotationClock,
}

impl ViewerApp {
    /// A viewer on a dataset; without models it shows frames and regions only. Annotations
    /// go to `folder`.
    pub fn new(
        dataset: Arc<dyn Dataset>,
        models: Result<Models, String>,
        settings: Settings,
        folder: AnnotationFolder,
    ) -> Self {
        let mut settings = settings;
        // The set chosen in an earlier run, where it still loads; else the shipped one, and
        // the notice says why.
        let mut chosen_error = None;
        let chosen = settings
            .models_dir
            .clone()
            .and_then(|dir| match model_set::ModelSet::load(&dir) {
                Ok(set) => Some(set),
                Err(e) => {
                    chosen_error = Some(format!(
                        "the model set chosen before ({}) did not load: {e}; inferring with the shipped models",
                        dir.display()
                    ));
                    settings.models_dir = None;
                    None
                }
            });
        let (set, models_error) = match (chosen, models) {
            (Some(set), _) => (Some(set), None),
            (None, Ok(m)) => (Some(model_set::ModelSet::shipped(m)), None),
            (None, Err(e)) => (None, Some(e)),
        };
        let models = set.as_ref().map(|s| Arc::clone(&s.models));
        if settings.frame >= dataset.len() {
            settings.frame = 0;
        }
        let folder = settings
            .annotation_dir
            .clone()
            .map_or(folder, AnnotationFolder::new);
        let mut app = Self {
            worker: Worker::new(Arc::clone(&dataset), models),
            dataset_panel: DatasetPanel::default(),
            dataset,
            settings,
            open: OpenFrame::default(),
            view: ViewState::default(),
            models_error,
            folder,
            writer: Arc::new(AtomicWriter),
            pending: BTreeMap::new(),
            inferences: BTreeMap::new(),
            batch: None,
            windows: Windows::default(),
            notice: None,
            window_timing: None,
            autosave_after: AUTOSAVE_SECS,
            pick_folder: dialogs::native_folder_dialog(),
            pick_file: dialogs::native_json_dialog(),
            detections: None,
            compare: CompareMode::default(),
            model_sets: model_set::ModelsState::new(set),
            clock: stats::AnnotationClock::default(),
        };
        app.worker.models_name = app.model_sets.current_name();
        app.read_statuses();
        if let Some(e) = chosen_error {
            app.tell_error(e);
        }
        app
    }

    /// Replaces how files are written (the tests simulate a full disk).
    #[cfg(test)]
    pub fn set_writer(&mut self, writer: Arc<dyn FileWriter>) {
        self.writer = writer;
    }

    /// Shows the answer to what the user just did.
    fn tell(&mut self, text: impl Into<String>) {
        self.notice = Some(Notice {
            text: fonts::shown(&text.into()).into_owned(),
            error: false,
        });
    }

    /// Shows news from the background (inference finished): never over an error still shown,
    /// such as a broken annotation file of the frame just opened.
    fn tell_background(&mut self, text: impl Into<String>) {
        if !self.notice.as_ref().is_some_and(|n| n.error) {
            self.tell(text);
        }
    }

    fn tell_error(&mut self, text: impl Into<String>) {
        let text = text.into();
        eprintln!("support-graph: {text}");
        self.notice = Some(Notice {
            text: fonts::shown(&text).into_owned(),
            error: true,
        });
    }

    /// The whole UI inside `ui` (the tests drive this).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.receive(&ctx);
        self.dropped_files(&ctx);
        if self.open.current.is_none()
            && self.open.loading.is_none()
            && self.open.error.is_none()
            && !self.dataset.is_empty()
        {
            self.request(&ctx, self.settings.frame);
        }
        if !ctx.text_edit_focused() {
            for c in commands::pressed(&ctx) {
                self.apply(&ctx, c);
            }
        }
        self.await_reinference(&ctx);
        self.poll_retrain(&ctx);
        self.autosave(&ctx);
        if self.batch.is_some() {
            ctx.request_repaint_after(std::time::Duration::from_millis(200));
        }
        // The panels draw no background: the window is cleared to the panel colour
        // (`clear_color`), and a software renderer pays for every filled pixel.
        let (side, central) = {
            let style = ui.style();
            (
                egui::Frame::side_top_panel(style).fill(egui::Color32::TRANSPARENT),
                egui::Frame::central_panel(style).fill(egui::Color32::TRANSPARENT),
            )
        };
        if self.view.solo.is_some() {
            egui::CentralPanel::default()
                .frame(central)
                .show(ui, |ui| self.views(ui));
            return;
        }
        egui::Panel::top("menu").frame(side).show(ui, |ui| {
            let chosen = menu::ui(ui, &self.settings, self.worker.classes);
            self.run_all(&ctx, chosen);
        });
        // The status bar has its own row: beside the menus it was pushed out of the window.
        egui::Panel::bottom("status").frame(side).show(ui, |ui| {
            ui.horizontal(|ui| {
                status_bar::StatusBar {
                    dataset: &self.dataset.describe(),
                    loading: self.open.loading,
                    batch: self.batch.as_deref(),
                    models_error: self.models_error.as_deref(),
                    models: self.models_in_use(),
                    notice: self.notice.as_ref(),
                }
                .ui(ui);
                self.retrain_progress(ui);
            });
        });
        // Each side panel takes at most this share of the window's width, so that a panel
        // widened on a large window shrinks with the window instead of squeezing the views
        // out (egui only keeps a panel within the space left to it).
        let widest = ui.available_width() * SIDE_PANEL_SHARE;
        let most = |least: f32| least..=widest.max(least);
        egui::Panel::left("dataset")
            .frame(side)
            .resizable(true)
            .default_size(220.0)
            .size_range(most(160.0))
            .show(ui, |ui| {
                let editor = self.open.editor.as_ref();
                let pending = &self.pending;
                // The status an unsaved annotation will be saved with.
                let unsaved = |i: usize| {
                    let a = pending.get(&i).or_else(|| {
                        editor
                            .filter(|e| e.index == i && e.dirty)
                            .map(|e| &e.annotation)
                    })?;
                    Some(if a.provenance.verified {
                        dataset_panel::Status::Verified
                    } else {
                        dataset_panel::Status::Edited
                    })
                };
                let frames = self.panel_frames();
                let doubts = self.panel_doubts();
                let doubt = |i: usize| doubts.get(&i).copied();
                let pick = self
                    .dataset_panel
                    .ui(ui, &mut self.settings, &frames, unsaved, doubt);
                self.run_all(&ctx, pick.into_iter().collect());
            });
        egui::Panel::right("inspector")
            .frame(side)
            .resizable(true)
            .default_size(280.0)
            .size_range(most(200.0))
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    let asked = inspector::ui(
                        ui,
                        inspector::Inspector {
                            error: self.open.error.as_deref(),
                            current: self.open.current.as_ref(),
                            editor: self.open.editor.as_ref(),
                            folder: &self.folder.dir,
                            annotator: &mut self.settings.annotator,
                            reinfer_ms: self.open.reinfer_ms,
                            selected: self.view.selected,
                            hovered: self.view.hovered,
                        },
                    );
                    self.run_all(&ctx, asked);
                });
            });
        egui::CentralPanel::default()
            .frame(central)
            .show(ui, |ui| self.views(ui));
        let asked = self.windows.ui(&ctx, self.selected_object());
        self.run_all(&ctx, asked);
        self.models_window(&ctx);
    }
}

impl eframe::App for ViewerApp {
    /// The panel colour: the panels draw no background of their own.
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        if let Some(mut timing) = self.window_timing.take() {
            if let Some(cmd) = timing.step(self, ui.ctx()) {
                if matches!(cmd, UiCommand::Reinfer | UiCommand::Edit(_)) {
                    self.open.reinfer_ms = None;
                }
                let ctx = ui.ctx().clone();
                self.apply(&ctx, cmd);
            }
            self.window_timing = Some(timing);
        }
        self.show(ui);
        if let Some(timing) = &self.window_timing {
            timing.after_frame(self, ui.ctx());
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, SETTINGS_KEY, &self.settings);
        // Unsaved edits go to the recovery file too (eframe saves on exit).
        if let Some(ed) = &self.open.editor
            && ed.dirty
            && let Err(e) = self.folder.autosave(&ed.annotation, self.writer.as_ref())
        {
            eprintln!("support-graph: autosave failed: {e}");
        }
    }
}

/// Opens the viewer on a dataset (blocks until the window closes); annotations go to
/// `folder` unless the settings name another.
/// `time_window` times frames and one edit in the window, prints them and closes it
/// ([`timing`]; vsync off, so that frames are as fast as the renderer allows).
pub fn run(
    dataset: Box<dyn Dataset>,
    models: Result<Models, String>,
    folder: AnnotationFolder,
    time_window: bool,
    classes: support_graph::regions::ClassCondition,
    detections: Option<(PathBuf, support_graph::regions::detections::DetectionFile)>,
) -> Result<(), eframe::Error> {
    // Without an adapter the window would fail inside its setup: say what is missing.
    let info = adapter::probe().map_err(|e| eframe::Error::AppCreation(Box::new(e)))?;
    if time_window {
        // Timings are only comparable on one adapter: name it.
        eprintln!("support-graph: adapter {}", adapter::describe(&info));
    }
    let dataset: Arc<dyn Dataset> = Arc::from(dataset);
    let mut options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1400.0, 820.0])
            .with_title("support-graph"),
        ..eframe::NativeOptions::default()
    };
    if time_window {
        options.wgpu_options.surface.present_mode = eframe::wgpu::PresentMode::AutoNoVsync;
    }
    eframe::run_native(
        "support-graph",
        options,
        Box::new(move |cc| {
            fonts::install(&cc.egui_ctx);
            if let Some(state) = cc.wgpu_render_state.as_ref() {
                cloud_view::init(state);
            }
            let settings = cc
                .storage
                .and_then(|s| eframe::get_value(s, SETTINGS_KEY))
                .unwrap_or_default();
            let mut app = ViewerApp::new(dataset, models, settings, folder);
            app.worker.classes = classes;
            app.detections =
                detections.map(|(path, file)| Arc::new(worker::OpenDetections { path, file }));
            if time_window {
                // The first edit is timed without inference after it; the user's setting
                // is put back at the end.
                let user = std::mem::take(&mut app.settings.reinfer_on_edit);
                app.window_timing = Some(timing::WindowTiming::new(user));
            }
            Ok(Box::new(app))
        }),
    )
}
