//! The desktop viewer (egui, eframe with the wgpu renderer): a dataset panel, the image view
//! and the scene graph side by side, and an inspector for the selection. It only calls the
//! library; loading and inference run on a worker thread.

pub mod adapter;
mod cloud_view;
mod commands;
mod confidence_view;
mod dialogs;
mod editor;
pub mod fonts;
mod graph_layout;
mod graph_view;
mod image_view;
mod model_set;
mod models_menu;
pub mod render;
mod stats;
mod timing;
mod worker;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_loop;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;

use egui::{Color32, RichText};
use support_graph::frame::Dataset;
use support_graph::frame::classes::ClassList;
use support_graph::frame::support::SupportType;
use support_graph::graph::annotation::{Annotation, Edit};
use support_graph::graph::store::{AnnotationFolder, AtomicWriter, FileWriter, FrameStatus};
use support_graph::graph::{Relation, SceneGraph, VertexKind};
use support_graph::regions::truth::RegionSupporter;
use support_graph::support::Models;
use support_graph::support::energy::FrameInference;

use cloud_view::{CloudColour, CloudData, Orbit};
pub use commands::UiCommand;
use editor::Editor;
use graph_view::GraphViewState;
use image_view::{Channel, DragState, FrameTextures, Overlays, ViewTransform};
use worker::{BatchProgress, FrameResult, Message, Worker};

/// Which graph the graph view shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum GraphSource {
    /// The annotation being edited.
    Annotation,
    Inferred,
    /// The dataset's own ground truth (or a graph file dropped on the window).
    Truth,
}

/// Settings that persist between runs (eframe storage).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Settings {
    pub channel: Channel,
    pub overlays: Overlays,
    pub frame: usize,
    pub scene_filter: Option<usize>,
    pub graph_source: GraphSource,
    pub point_cloud: bool,
    pub cloud_colour: CloudColour,
    /// The status filter of the dataset panel.
    pub only_not_done: bool,
    /// Compare mode: the inferred graph over the ground truth.
    pub compare: bool,
    /// The annotator's name, recorded in every saved graph.
    pub annotator: String,
    /// The annotation folder chosen in the GUI, over the default.
    pub annotation_dir: Option<PathBuf>,
    /// Inference again after every edit, its answer part of the edit's undo step.
    pub reinfer_on_edit: bool,
    /// Each object's supporter confidence drawn in the image and graph views.
    pub show_confidence: bool,
    /// The dataset panel lists frames by the model's doubt, least confident first.
    pub doubt_order: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            channel: Channel::Rgb,
            overlays: Overlays::default(),
            frame: 0,
            scene_filter: None,
            graph_source: GraphSource::Annotation,
            point_cloud: false,
            cloud_colour: CloudColour::Rgb,
            only_not_done: false,
            compare: false,
            annotator: String::new(),
            annotation_dir: None,
            reinfer_on_edit: false,
            show_confidence: false,
            doubt_order: false,
        }
    }
}

const SETTINGS_KEY: &str = "support-graph-viewer";
/// Unsaved edits go to the recovery file this long after the last change.
const AUTOSAVE_SECS: f32 = 3.0;
/// How long a frame that asked for inference again waits for the worker's answer before it
/// is drawn. With the regions' features kept, inference after an edit takes about 8 ms at 40
/// regions on one core (13-17 ms in a window sharing the cores with a software renderer), so
/// the frame that asked shows the answer instead of the one after it; longer work shows a
/// frame later, and the UI never waits longer than this.
const REINFER_WAIT: std::time::Duration = std::time::Duration::from_millis(30);

/// Per-frame status in the dataset panel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Status {
    NotAnnotated,
    Inferred,
    Edited,
    Verified,
}

impl Status {
    fn name(self) -> &'static str {
        match self {
            Status::NotAnnotated => "not annotated",
            Status::Inferred => "inferred",
            Status::Edited => "edited",
            Status::Verified => "verified",
        }
    }
}

/// What the next click or drag in a view means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Normal,
    PickSupporter,
    Merge,
    Draw,
}

/// A line for the user: what happened, or what went wrong.
#[derive(Clone, Debug, PartialEq)]
struct Notice {
    text: String,
    error: bool,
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
    cloud_key: Option<(usize, CloudColour, Option<usize>, u64)>,
    cloud_generation: u64,
    orbit: Orbit,
    folder: AnnotationFolder,
    writer: Arc<dyn FileWriter>,
    editor: Option<Editor>,
    /// Unsaved annotations of frames the user left (also in their recovery files).
    pending: BTreeMap<usize, Annotation>,
    /// Inference per frame, from this frame's load or a run over all frames.
    inferences: BTreeMap<usize, FrameInference>,
    batch: Option<Arc<BatchProgress>>,
    mode: Mode,
    drag: DragState,
    graph_state: GraphViewState,
    /// The class search field, while the class list is open.
    class_search: Option<String>,
    help_open: bool,
    /// Unsaved edits found in a recovery file, offered back.
    recovery_offer: Option<Annotation>,
    notice: Option<Notice>,
    /// A graph file dropped on the window: the ground truth to compare with.
    reference: Option<SceneGraph>,
    /// How long the last re-inference took, milliseconds.
    reinfer_ms: Option<f64>,
    /// When inference again was asked for in this frame (the frame waits a little for it).
    reinfer_asked: Option<std::time::Instant>,
    /// The editor generation whose inference again (after an edit, with
    /// `reinfer_on_edit`) joins the edit's undo step.
    reinfer_joins: Option<u64>,
    /// `gui --time-window`: frame and edit timings of the real window.
    window_timing: Option<timing::WindowTiming>,
    /// Only this view, filling the window (headless rendering).
    solo: Option<render::RenderView>,
    /// Seconds after the last change that unsaved edits go to the recovery file.
    autosave_after: f32,
    /// Asks for a folder (to open a dataset, to choose the annotation folder).
    pick_folder: dialogs::FolderDialog,
    /// Compare mode's figures and edge judgements for (frame, dropped reference or not):
    /// eigenvalues are not worth recomputing on every repaint.
    compare_cache: Option<CompareCache>,
    /// The model set in use, a new one, a retrain (the Models menu).
    model_sets: model_set::ModelsState,
    /// Seconds each frame was open, for the annotation statistics.
    clock: stats::AnnotationClock,
}

/// What compare mode shows for one frame.
struct CompareCache {
    key: (usize, bool),
    comparison: support_graph::eval::compare::Comparison,
    judged: support_graph::eval::compare::EdgeJudgements,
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
        let (set, models_error) = match models {
            Ok(m) => (Some(model_set::ModelSet::shipped(m)), None),
            Err(e) => (None, Some(e)),
        };
        let models = set.as_ref().map(|s| Arc::clone(&s.models));
        let mut settings = settings;
        if settings.frame >= dataset.len() {
            settings.frame = 0;
        }
        let folder = settings
            .annotation_dir
            .clone()
            .map_or(folder, AnnotationFolder::new);
        let mut app = Self {
            worker: Worker::new(Arc::clone(&dataset), models),
            status: Vec::new(),
            dataset,
            settings,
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
            folder,
            writer: Arc::new(AtomicWriter),
            editor: None,
            pending: BTreeMap::new(),
            inferences: BTreeMap::new(),
            batch: None,
            mode: Mode::Normal,
            drag: DragState::default(),
            graph_state: GraphViewState::default(),
            class_search: None,
            help_open: false,
            recovery_offer: None,
            notice: None,
            reference: None,
            reinfer_ms: None,
            reinfer_asked: None,
            reinfer_joins: None,
            window_timing: None,
            solo: None,
            autosave_after: AUTOSAVE_SECS,
            pick_folder: dialogs::native_folder_dialog(),
            compare_cache: None,
            model_sets: model_set::ModelsState::new(set),
            clock: stats::AnnotationClock::default(),
        };
        app.worker.models_name = app.model_sets.current_name();
        app.read_statuses();
        app
    }

    /// Replaces how files are written (the tests simulate a full disk).
    #[cfg(test)]
    pub fn set_writer(&mut self, writer: Arc<dyn FileWriter>) {
        self.writer = writer;
    }

    fn read_statuses(&mut self) {
        self.status = vec![Status::NotAnnotated; self.dataset.len()];
        match self.folder.statuses() {
            Ok(saved) => {
                for f in self.dataset.frames() {
                    if let (Some(s), Some(slot)) =
                        (saved.get(&f.name), self.status.get_mut(f.index))
                    {
                        *slot = match s {
                            FrameStatus::Edited => Status::Edited,
                            FrameStatus::Verified => Status::Verified,
                        };
                    }
                }
            }
            Err(e) => self.tell_error(e.to_string()),
        }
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

    fn request(&mut self, ctx: &egui::Context, index: usize) {
        if index >= self.dataset.len() || self.loading == Some(index) {
            return;
        }
        self.settings.frame = index;
        self.loading = Some(index);
        let ctx = ctx.clone();
        let cached = self.inferences.get(&index).cloned().map(|i| {
            let with = self.model_sets.inferred_with.get(&index).cloned().flatten();
            (i, with)
        });
        self.worker
            .request(index, cached, move || ctx.request_repaint());
    }

    /// Opens another dataset (from the menu or a drop); unsaved edits are kept in their
    /// recovery files.
    fn open_dataset(&mut self, path: &std::path::Path) {
        match support_graph::open_dataset(path) {
            Ok(d) => {
                self.stash_editor();
                let d: Arc<dyn Dataset> = Arc::from(d);
                let classes = self.worker.classes;
                let name = self.worker.models_name.take();
                self.worker = Worker::new(Arc::clone(&d), self.worker.models.clone());
                self.worker.classes = classes;
                self.worker.models_name = name;
                self.model_sets.inferred_with.clear();
                self.dataset = d;
                self.settings.frame = 0;
                self.current = None;
                self.textures = None;
                self.loading = None;
                self.pending.clear();
                self.inferences.clear();
                self.read_statuses();
                self.tell(format!("opened {}", path.display()));
            }
            Err(e) => self.tell_error(format!("{}: {e}", path.display())),
        }
    }

    fn set_folder(&mut self, dir: &std::path::Path) {
        self.stash_editor();
        self.folder = AnnotationFolder::new(dir);
        self.settings.annotation_dir = Some(dir.to_path_buf());
        self.read_statuses();
        // The open frame's annotation again, from its unsaved edits or the new folder.
        if let Some(mut r) = self.current.take() {
            self.open_editor(&mut r);
            if let Some(t) = self.textures.as_mut() {
                t.update_outlines(&r);
            }
            self.current = Some(r);
        }
        self.tell(format!("annotations go to {}", dir.display()));
    }

    /// Keeps the open frame's unsaved edits in memory and in the recovery file.
    fn stash_editor(&mut self) {
        if let Some(ed) = self.editor.take()
            && ed.dirty
        {
            if let Err(e) = self.folder.autosave(&ed.annotation, self.writer.as_ref()) {
                self.tell_error(format!("autosave failed: {e}"));
            }
            self.pending.insert(ed.index, ed.annotation);
        }
    }

    /// The editor on frame `r`, with the annotation it opens with ([`Self::open_annotation`]).
    fn open_editor(&mut self, r: &mut FrameResult) {
        let (a, dirty) = self.open_annotation(r);
        self.editor = Some(Editor::new(a, r, dirty));
    }

    /// The annotation a frame opens with: unsaved edits, a saved annotation, its inference,
    /// or its ground truth.
    fn open_annotation(&mut self, r: &FrameResult) -> (Annotation, bool) {
        if let Some(a) = self.pending.remove(&r.index) {
            return (a, true);
        }
        let name = r.frame.source.name.clone();
        match self.folder.recovery(&name) {
            Ok(Some(a)) => self.recovery_offer = Some(a),
            Ok(None) => {}
            Err(e) => self.tell_error(format!("recovery file unreadable: {e}")),
        }
        match self.folder.load_annotation(&name) {
            Ok(Some(a)) => return (a, false),
            Ok(None) => {}
            Err(e) => self.tell_error(format!(
                "{e}; starting from inference (the file is left as it is)"
            )),
        }
        let a = match &r.inference {
            Some(inf) => {
                let mut a = Annotation::from_inference(&r.frame, &r.base_regions, inf);
                a.provenance.models.clone_from(&r.inferred_with);
                a
            }
            None => Annotation::from_regions(&r.frame, &r.base_regions, &r.truth, &r.truth_colours),
        };
        (a, false)
    }

    /// Applies one command: the only place commands take effect.
    #[allow(clippy::too_many_lines)]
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
                self.graph_state = GraphViewState::default();
                self.cloud_key = None;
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
            UiCommand::ToggleCompare => self.settings.compare = !self.settings.compare,
            UiCommand::Reinfer => self.reinfer(ctx),
            UiCommand::ToggleReinferOnEdit => {
                self.settings.reinfer_on_edit = !self.settings.reinfer_on_edit;
                self.tell(if self.settings.reinfer_on_edit {
                    "inference again after every edit: on (undo takes back both)"
                } else {
                    "inference again after every edit: off"
                });
            }
            UiCommand::InferAllFrames => self.infer_all(ctx),
            UiCommand::Cancel => {
                if let Some(b) = &self.batch {
                    b.cancel.store(true, Ordering::Relaxed);
                }
                self.mode = Mode::Normal;
                self.class_search = None;
                self.help_open = false;
                self.drag = DragState::default();
            }
            UiCommand::Undo => self.undo_redo(ctx, true),
            UiCommand::Redo => self.undo_redo(ctx, false),
            UiCommand::Save => self.save(),
            UiCommand::ToggleVerified => {
                let verified = self
                    .editor
                    .as_ref()
                    .is_some_and(|e| !e.annotation.provenance.verified);
                if verified
                    && let Some(ed) = &self.editor
                    && !ed.problems.is_empty()
                {
                    let n = ed.problems.len();
                    self.tell_error(format!("marked verified with {n} problem(s) left"));
                }
                self.edit(ctx, &Edit::SetVerified { verified });
                if let Some(ed) = &self.editor {
                    self.clock
                        .verified(ed.index, ed.annotation.provenance.verified);
                }
            }
            UiCommand::FlipSupportType => {
                if let Some(object) = self.selected_object() {
                    self.edit(ctx, &Edit::FlipSupportType { object });
                }
            }
            UiCommand::MarkHidden => {
                if let Some(object) = self.selected_object() {
                    self.edit(ctx, &Edit::MarkHidden { object });
                }
            }
            UiCommand::AcceptInferred => self.accept_inferred(ctx),
            UiCommand::NextUnsupported => {
                if let Some(ed) = &self.editor {
                    match ed
                        .annotation
                        .next_unsupported(self.selected.and_then(|s| ed.object_of(s)))
                    {
                        Some(o) => self.selected = ed.region_of(o),
                        None => self.tell("every object has a supporter"),
                    }
                }
            }
            UiCommand::DeleteObject => {
                if let Some(object) = self.selected_object() {
                    self.edit(ctx, &Edit::Delete { object });
                    self.selected = None;
                }
            }
            UiCommand::PickClass => {
                if self.selected_object().is_some() {
                    self.class_search = Some(String::new());
                } else {
                    self.tell("select an object first");
                }
            }
            UiCommand::PickSupporter => self.enter_mode(Mode::PickSupporter),
            UiCommand::MergeWith => self.enter_mode(Mode::Merge),
            UiCommand::DrawObject => {
                self.settings.point_cloud = false;
                self.mode = Mode::Draw;
                self.tell("drag a box on the image around the missed object (Esc cancels)");
            }
            UiCommand::OpenDataset => {
                if let Some(p) = (self.pick_folder)(None) {
                    self.open_dataset(&p);
                }
            }
            UiCommand::ChooseAnnotationFolder => {
                let start = self.folder.dir.clone();
                if let Some(p) = (self.pick_folder)(Some(&start)) {
                    self.set_folder(&p);
                }
            }
            UiCommand::ExportAnnotations => self.export(),
            UiCommand::Help => self.help_open = !self.help_open,
            UiCommand::RetrainModels
            | UiCommand::ShowModels
            | UiCommand::SwitchModels
            | UiCommand::LoadModels
            | UiCommand::ToggleConfidence
            | UiCommand::NextLeastConfident
            | UiCommand::ToggleDoubtOrder => self.apply_loop_command(ctx, &cmd),
            UiCommand::Edit(e) => self.edit(ctx, &e),
        }
    }

    fn enter_mode(&mut self, mode: Mode) {
        if self.selected_object().is_some() {
            self.mode = mode;
            self.tell(match mode {
                Mode::Merge => "click the region or vertex to merge into the selected object",
                _ => "click the supporter (a region or a vertex; Esc cancels)",
            });
        } else {
            self.tell("select an object first");
        }
    }

    fn selected_object(&self) -> Option<usize> {
        let ed = self.editor.as_ref()?;
        ed.object_of(self.selected?)
    }

    /// Runs one edit on the open frame; the selection follows its object.
    fn edit(&mut self, ctx: &egui::Context, e: &Edit) {
        let (Some(ed), Some(r)) = (self.editor.as_mut(), self.current.as_mut()) else {
            return;
        };
        let keep = self.selected.and_then(|s| ed.object_of(s));
        let generation = ed.generation;
        match ed.edit(e, r) {
            Ok(()) => {
                self.selected = keep.and_then(|o| ed.region_of(o));
                if let Edit::AddObject { .. } = e {
                    self.selected = ed.region_of(ed.annotation.objects.len() - 1);
                }
                if let Some(t) = self.textures.as_mut() {
                    t.update_outlines(r);
                }
                self.notice = None;
                if self.settings.reinfer_on_edit
                    && ed.generation != generation
                    && self.worker.models.is_some()
                {
                    self.start_reinfer(ctx, true);
                }
            }
            Err(err) => self.tell_error(err.to_string()),
        }
        ctx.request_repaint();
    }

    fn undo_redo(&mut self, ctx: &egui::Context, undo: bool) {
        let (Some(ed), Some(r)) = (self.editor.as_mut(), self.current.as_mut()) else {
            return;
        };
        let keep = self.selected.and_then(|s| ed.object_of(s));
        let done = if undo { ed.undo(r) } else { ed.redo(r) };
        if done {
            self.selected = keep.and_then(|o| ed.region_of(o));
            if let Some(t) = self.textures.as_mut() {
                t.update_outlines(r);
            }
        } else {
            self.tell(if undo {
                "nothing to undo"
            } else {
                "nothing to redo"
            });
        }
        ctx.request_repaint();
    }

    fn accept_inferred(&mut self, ctx: &egui::Context) {
        let Some(object) = self.selected_object() else {
            return;
        };
        let (Some(ed), Some(r)) = (&self.editor, &self.current) else {
            return;
        };
        let o = &ed.annotation.objects[object];
        let inferred = match (o.parts.as_slice(), o.drawn_box, &r.inference) {
            ([base], None, Some(inf)) => inf.regions.get(*base).map(|x| x.supporter),
            _ => None,
        };
        let supporter = match inferred {
            Some(RegionSupporter::Region {
                region,
                support_type,
            }) => ed.object_of_base(region).map(|s| RegionSupporter::Region {
                region: s,
                support_type,
            }),
            other => other,
        };
        match supporter {
            Some(supporter) => self.edit(ctx, &Edit::SetSupporter { object, supporter }),
            None => self.tell("no inferred supporter for this object (run inference again)"),
        }
    }

    fn reinfer(&mut self, ctx: &egui::Context) {
        if self.worker.models.is_none() {
            self.tell_error("no models: inference is off");
            return;
        }
        self.start_reinfer(ctx, false);
    }

    /// Inference again on the worker with the edits held; `after_edit`: its answer joins
    /// the last edit's undo step.
    fn start_reinfer(&mut self, ctx: &egui::Context, after_edit: bool) {
        let (Some(ed), Some(r)) = (&self.editor, &self.current) else {
            return;
        };
        self.reinfer_joins = after_edit.then_some(ed.generation);
        let held = ed.annotation.held(&ed.derived);
        let ctx = ctx.clone();
        self.worker.reinfer(
            r,
            ed.regions_for_inference(self.worker.classes),
            held,
            ed.generation,
            move || {
                ctx.request_repaint();
            },
        );
        self.reinfer_asked = Some(std::time::Instant::now());
        self.tell("inference running, edits held...");
    }

    fn infer_all(&mut self, ctx: &egui::Context) {
        if self.batch.is_some() {
            self.tell("inference on all frames is already running");
            return;
        }
        let todo: Vec<usize> = (0..self.dataset.len())
            .filter(|i| !self.inferences.contains_key(i))
            .collect();
        let ctx = ctx.clone();
        self.batch = self.worker.infer_all(todo, move || ctx.request_repaint());
        if self.batch.is_none() {
            self.tell_error("no models: inference is off");
        }
    }

    fn save(&mut self) {
        let (Some(ed), Some(r)) = (self.editor.as_mut(), self.current.as_ref()) else {
            return;
        };
        let mut a = ed.annotation.clone();
        if !self.settings.annotator.trim().is_empty() {
            a.provenance.annotator = Some(self.settings.annotator.trim().to_owned());
        }
        a.provenance.modified = Some(support_graph::util::now_rfc3339());
        let mut g = ed.graph.clone();
        g.provenance = a.provenance.clone();
        let stats = self.frame_stats(&a, r);
        let Some(ed) = self.editor.as_mut() else {
            return;
        };
        match self
            .folder
            .save_with_stats(&a, &g, Some(&stats), self.writer.as_ref())
        {
            Ok(paths) => {
                ed.annotation.provenance = a.provenance.clone();
                ed.graph.provenance = a.provenance.clone();
                ed.dirty = false;
                ed.since_autosave = false;
                let name = a.frame.name.clone();
                if let Some(s) = self.status.get_mut(r.index) {
                    *s = if a.provenance.verified {
                        Status::Verified
                    } else {
                        Status::Edited
                    };
                }
                let shown = paths
                    .first()
                    .map_or_else(String::new, |p| p.display().to_string());
                match self.folder.discard_recovery(&name) {
                    Ok(()) => self.tell(format!("saved {shown}")),
                    Err(e) => self.tell_error(format!("saved {shown}, but {e}")),
                }
            }
            Err(e) => self.tell_error(format!("not saved (edits kept): {e}")),
        }
    }

    fn export(&mut self) {
        let graphs = match self.folder.graphs() {
            Ok(g) => g,
            Err(e) => return self.tell_error(format!("export: {e}")),
        };
        let out = self.folder.dir.join("export");
        let result = (|| -> Result<(), support_graph::graph::file::GraphError> {
            std::fs::create_dir_all(&out).map_err(|source| {
                support_graph::graph::file::GraphError::Io {
                    path: out.clone(),
                    source,
                }
            })?;
            support_graph::graph::export::write_bundle(
                &self.dataset.describe(),
                &graphs,
                &out.join("bundle.json"),
            )?;
            for g in &graphs {
                let p = out.join(format!(
                    "{}.adjacency.csv",
                    support_graph::graph::store::file_stem(&g.frame.name)
                ));
                self.writer
                    .write(
                        &p,
                        support_graph::graph::export::adjacency_csv(g).as_bytes(),
                    )
                    .map_err(|source| support_graph::graph::file::GraphError::Io {
                        path: p,
                        source,
                    })?;
            }
            Ok(())
        })();
        match result {
            Ok(()) => self.tell(format!(
                "exported {} graph(s) to {}",
                graphs.len(),
                out.display()
            )),
            Err(e) => self.tell_error(format!("export: {e}")),
        }
    }

    fn receive(&mut self, ctx: &egui::Context) {
        while let Ok(m) = self.worker.receiver.try_recv() {
            self.take_message(ctx, m);
        }
    }

    /// Waits up to [`REINFER_WAIT`] for inference again asked for in this frame, taking
    /// whatever else arrives meanwhile, so that the frame that asked shows the answer.
    fn await_reinference(&mut self, ctx: &egui::Context) {
        let Some(asked) = self.reinfer_asked.take() else {
            return;
        };
        while let Some(left) = REINFER_WAIT.checked_sub(asked.elapsed()) {
            let Ok(m) = self.worker.receiver.recv_timeout(left) else {
                break;
            };
            let answer = matches!(m, Message::Reinferred { .. });
            self.take_message(ctx, m);
            if answer {
                break;
            }
        }
    }

    #[allow(clippy::too_many_lines)]
    fn take_message(&mut self, ctx: &egui::Context, m: Message) {
        match m {
            Message::Loaded(r) => {
                if self.loading == Some(r.index) {
                    self.loading = None;
                }
                let mut r = *r;
                if let Some(inf) = &r.inference
                    && self.model_sets.is_current(r.inferred_with.as_deref())
                {
                    self.inferences.insert(r.index, inf.clone());
                    self.model_sets.record(r.index, r.inferred_with.clone());
                    if let Some(s) = self.status.get_mut(r.index)
                        && *s == Status::NotAnnotated
                    {
                        *s = Status::Inferred;
                    }
                }
                self.stash_editor();
                self.recovery_offer = None;
                self.open_editor(&mut r);
                self.clock.open(r.index);
                self.textures = Some(FrameTextures::new(ctx, &r));
                self.error = None;
                self.selected = None;
                self.mode = Mode::Normal;
                self.graph_state = GraphViewState::default();
                self.compare_cache = None;
                self.current = Some(r);
            }
            Message::Failed { index, error } => {
                if self.loading == Some(index) {
                    self.loading = None;
                }
                self.error = Some(format!("frame {index}: {error}"));
            }
            Message::Reinferred {
                index,
                generation,
                inference,
                ms,
            } => {
                self.reinfer_ms = Some(ms);
                if let (Some(ed), Some(r)) = (self.editor.as_mut(), self.current.as_mut())
                    && ed.index == index
                {
                    if ed.generation == generation {
                        let keep = self.selected.and_then(|s| ed.object_of(s));
                        let joins = self.reinfer_joins.take() == Some(generation);
                        let models = self.worker.models_name.clone();
                        ed.take_inference(&inference, r, joins, models);
                        self.selected = keep.and_then(|o| ed.region_of(o));
                        if let Some(t) = self.textures.as_mut() {
                            t.update_outlines(r);
                        }
                        self.tell_background(format!("inference again in {ms:.0} ms, edits held"));
                    } else {
                        self.tell_background("edited meanwhile: that inference was dropped");
                    }
                }
            }
            Message::Inferred {
                index,
                inference,
                models,
            } => {
                // A run by models switched away from meanwhile is dropped.
                if !self.model_sets.is_current(models.as_deref()) {
                    return;
                }
                self.inferences.insert(index, *inference);
                self.model_sets.record(index, models);
                if let Some(s) = self.status.get_mut(index)
                    && *s == Status::NotAnnotated
                {
                    *s = Status::Inferred;
                }
            }
            Message::AllDone { done, cancelled } => {
                self.batch = None;
                if cancelled {
                    self.tell_background(format!("inference on all frames cancelled after {done}"));
                } else {
                    self.tell_background(format!("inference done on {done} frame(s)"));
                }
            }
        }
    }

    /// Writes the recovery file a few seconds after the last unsaved change.
    fn autosave(&mut self, ctx: &egui::Context) {
        let Some(ed) = self.editor.as_mut() else {
            return;
        };
        if !ed.since_autosave {
            return;
        }
        let wait = self.autosave_after - ed.last_change.elapsed().as_secs_f32();
        if wait > 0.0 {
            ctx.request_repaint_after(std::time::Duration::from_secs_f32(wait));
            return;
        }
        ed.since_autosave = false;
        if let Err(e) = self.folder.autosave(&ed.annotation, self.writer.as_ref()) {
            self.tell_error(format!("autosave failed (edits kept in memory): {e}"));
        }
    }

    /// Datasets and graph files dropped on the window.
    fn dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        for p in dropped {
            let is_graph = p
                .file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.ends_with(".graph.json"));
            if is_graph {
                match support_graph::graph::file::load(&p) {
                    Ok(g) => {
                        self.reference = Some(g);
                        self.compare_cache = None;
                        self.settings.compare = true;
                        self.tell(format!("comparing with {}", p.display()));
                    }
                    Err(e) => self.tell_error(e.to_string()),
                }
            } else {
                self.open_dataset(&p);
            }
        }
    }

    /// The whole UI inside `ui` (the tests drive this).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.receive(&ctx);
        self.dropped_files(&ctx);
        if self.current.is_none()
            && self.loading.is_none()
            && self.error.is_none()
            && !self.dataset.is_empty()
        {
            self.request(&ctx, self.settings.frame);
        }
        if !ctx.text_edit_focused() {
            // More modifiers first: Ctrl+Shift+Z must not run as Ctrl+Z.
            let mut all: Vec<(usize, egui::KeyboardShortcut, UiCommand)> = UiCommand::ALL
                .into_iter()
                .flat_map(|c| {
                    c.shortcuts().into_iter().map(move |s| {
                        let m = s.modifiers;
                        (
                            usize::from(m.shift)
                                + usize::from(m.command || m.ctrl)
                                + usize::from(m.alt),
                            s,
                            c.clone(),
                        )
                    })
                })
                .collect();
            all.sort_by_key(|(n, _, _)| std::cmp::Reverse(*n));
            for (_, s, c) in all {
                if ctx.input_mut(|i| i.consume_shortcut(&s)) {
                    self.apply(&ctx, c);
                }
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
        if self.solo.is_some() {
            egui::CentralPanel::default()
                .frame(central)
                .show(ui, |ui| self.views(ui));
            return;
        }
        egui::Panel::top("menu")
            .frame(side)
            .show(ui, |ui| self.menu(ui));
        egui::Panel::left("dataset")
            .frame(side)
            .resizable(true)
            .default_size(220.0)
            .show(ui, |ui| self.dataset_panel(ui));
        egui::Panel::right("inspector")
            .frame(side)
            .resizable(true)
            .default_size(280.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.inspector(ui));
            });
        egui::CentralPanel::default()
            .frame(central)
            .show(ui, |ui| self.views(ui));
        self.windows(&ctx);
    }

    /// Whether a toggle's setting is on, or a channel the one shown (`None` for commands
    /// with no state), for the menu to show.
    fn is_on(&self, cmd: &UiCommand) -> Option<bool> {
        let o = &self.settings.overlays;
        Some(match cmd {
            UiCommand::ToggleOutlines => o.outlines,
            UiCommand::ToggleBoxes => o.boxes,
            UiCommand::ToggleClassNames => o.class_names,
            UiCommand::ToggleSupportArrows => o.arrows,
            UiCommand::TogglePointCloud => self.settings.point_cloud,
            UiCommand::ToggleCompare => self.settings.compare,
            UiCommand::ToggleReinferOnEdit => self.settings.reinfer_on_edit,
            UiCommand::ToggleConfidence => self.settings.show_confidence,
            UiCommand::ToggleDoubtOrder => self.settings.doubt_order,
            UiCommand::ShowRgb => self.settings.channel == Channel::Rgb,
            UiCommand::ShowDepth => self.settings.channel == Channel::Depth,
            UiCommand::ShowLabels => self.settings.channel == Channel::Labels,
            _ => return None,
        })
    }

    fn menu(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        ui.horizontal(|ui| {
            egui::MenuBar::new().ui(ui, |ui| {
                for menu in ["File", "Edit", "View", "Inference", "Models", "Help"] {
                    ui.menu_button(menu, |ui| {
                        for cmd in UiCommand::ALL.into_iter().filter(|c| c.menu() == menu) {
                            let text = format!(
                                "{}    {}",
                                cmd.label(),
                                cmd.shortcuts()
                                    .first()
                                    .map_or_else(String::new, |s| ctx.format_shortcut(s))
                            );
                            let on = self.is_on(&cmd);
                            let button = egui::Button::new(text).selected(on == Some(true));
                            if ui.add(button).clicked() {
                                self.apply(&ctx, cmd);
                                ui.close();
                            }
                        }
                    });
                }
            });
            ui.separator();
            ui.label(fonts::shown(&self.dataset.describe()));
            if let Some(i) = self.loading {
                ui.spinner();
                ui.label(format!("loading frame {i}..."));
            }
            if let Some(b) = &self.batch {
                let done = b.done.load(Ordering::Relaxed);
                ui.add(
                    egui::ProgressBar::new(done as f32 / b.total.max(1) as f32)
                        .desired_width(160.0)
                        .text(format!("inference {done}/{}", b.total)),
                );
                if ui.button("cancel").clicked() {
                    b.cancel.store(true, Ordering::Relaxed);
                }
            }
            self.retrain_progress(ui);
            if let Some(e) = &self.models_error {
                ui.colored_label(Color32::YELLOW, format!("no inference: {e}"));
            }
            if let Some(n) = &self.notice {
                ui.separator();
                if n.error {
                    ui.colored_label(Color32::from_rgb(255, 90, 90), &n.text);
                } else {
                    ui.label(&n.text);
                }
            }
        });
    }

    fn dataset_panel(&mut self, ui: &mut egui::Ui) {
        let cl = ClassList::builtin();
        let ctx = ui.ctx().clone();
        ui.heading("Frames");
        let count = |s: Status| self.status.iter().filter(|x| **x == s).count();
        ui.label(format!(
            "{} frames: {} inferred, {} edited, {} verified",
            self.status.len(),
            count(Status::Inferred),
            count(Status::Edited),
            count(Status::Verified)
        ));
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
        ui.checkbox(&mut self.settings.only_not_done, "only frames not verified");
        ui.checkbox(
            &mut self.settings.doubt_order,
            "order by doubt (least confident first)",
        );
        let mut pick = None;
        egui::ScrollArea::vertical().show(ui, |ui| {
            for f in self.panel_frames() {
                if self.settings.scene_filter.is_some()
                    && f.scene_type != self.settings.scene_filter
                {
                    continue;
                }
                let status = self
                    .status
                    .get(f.index)
                    .copied()
                    .unwrap_or(Status::NotAnnotated);
                if self.settings.only_not_done && status == Status::Verified {
                    continue;
                }
                let scene = f
                    .scene_type
                    .and_then(|s| cl.scene_types.get(s))
                    .map_or("-", String::as_str);
                let unsaved = if self.pending.contains_key(&f.index)
                    || self
                        .editor
                        .as_ref()
                        .is_some_and(|e| e.index == f.index && e.dirty)
                {
                    " *"
                } else {
                    ""
                };
                let doubt = if self.settings.doubt_order {
                    self.panel_doubt(f.index).map_or_else(String::new, |c| {
                        format!("  {}", confidence_view::percent(c))
                    })
                } else {
                    String::new()
                };
                let text = format!(
                    "{:>3} {}  {scene}  ({}){unsaved}{doubt}",
                    f.index,
                    fonts::shown(&f.name),
                    status.name()
                );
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

    #[allow(clippy::too_many_lines)]
    fn inspector(&mut self, ui: &mut egui::Ui) {
        let cl = ClassList::builtin();
        let ctx = ui.ctx().clone();
        ui.heading("Inspector");
        if let Some(e) = &self.error {
            ui.colored_label(Color32::RED, fonts::shown(e));
        }
        let Some(r) = &self.current else {
            ui.label("no frame yet");
            return;
        };
        if let Some(w) = r.frame.depth_warning() {
            ui.colored_label(Color32::YELLOW, fonts::shown(&w));
        }
        ui.label(format!(
            "{}: {} regions, camera {:.2} m above the floor",
            fonts::shown(&r.frame.source.name),
            r.regions.len(),
            r.camera_height
        ));
        ui.label(format!("loaded in {:.0} ms", r.load_ms));
        if let Some(inf) = &r.inference {
            ui.label(format!(
                "inferred scene: {}; energy {:.2} (LP bound {:.2}, {:?}); build {:.1} ms, LP {:.1} ms",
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
        let mut commands: Vec<UiCommand> = Vec::new();
        if let Some(ed) = &self.editor {
            ui.separator();
            let p = &ed.annotation.provenance;
            ui.label(
                RichText::new(format!(
                    "Annotation{}{}",
                    if ed.dirty { " (unsaved)" } else { "" },
                    if p.verified { ", verified" } else { "" }
                ))
                .strong(),
            );
            ui.label(format!("saved to {}", self.folder.dir.display()));
            if let (Some(who), Some(when)) = (&p.annotator, &p.modified) {
                ui.label(format!("last saved by {who} at {when}"));
            }
            ui.horizontal(|ui| {
                let label = ui.label("annotator:");
                ui.text_edit_singleline(&mut self.settings.annotator)
                    .labelled_by(label.id);
            });
            ui.horizontal(|ui| {
                egui::ComboBox::from_label("scene type ")
                    .selected_text(ed.annotation.scene_type.as_str())
                    .show_ui(ui, |ui| {
                        for s in &cl.scene_types {
                            if ui
                                .selectable_label(*s == ed.annotation.scene_type, s)
                                .clicked()
                            {
                                commands.push(UiCommand::Edit(Edit::SetSceneType {
                                    scene_type: s.clone(),
                                }));
                            }
                        }
                    });
            });
            ui.horizontal(|ui| {
                for c in [
                    UiCommand::Undo,
                    UiCommand::Redo,
                    UiCommand::Save,
                    UiCommand::Reinfer,
                    UiCommand::ToggleVerified,
                ] {
                    let enabled = match c {
                        UiCommand::Undo => ed.can_undo(),
                        UiCommand::Redo => ed.can_redo(),
                        _ => true,
                    };
                    let label = match c {
                        UiCommand::Undo => "undo",
                        UiCommand::Redo => "redo",
                        UiCommand::Save => "save",
                        UiCommand::Reinfer => "infer again",
                        _ if p.verified => "unverify",
                        _ => "verify",
                    };
                    if ui.add_enabled(enabled, egui::Button::new(label)).clicked() {
                        commands.push(c);
                    }
                }
            });
            if let Some(ms) = self.reinfer_ms {
                ui.label(format!(
                    "last edit shown in {:.1} ms, last re-inference {ms:.0} ms",
                    ed.edit_ms
                ));
            }
            if ed.problems.is_empty() {
                ui.colored_label(Color32::from_rgb(90, 200, 90), "no problems");
            } else {
                ui.label(format!("{} problem(s):", ed.problems.len()));
                for p in &ed.problems {
                    if ui
                        .link(RichText::new(&p.message).color(Color32::from_rgb(255, 160, 60)))
                        .clicked()
                        && let Some(&o) = p.objects.first()
                    {
                        self.selected = ed.region_of(o);
                    }
                }
            }
        }
        ui.separator();
        let Some(id) = self.selected.or(self.hovered) else {
            ui.label("hover or click a region");
            self.run_all(&ctx, commands);
            return;
        };
        let Some(reg) = r.regions.get(id) else {
            self.run_all(&ctx, commands);
            return;
        };
        ui.label(RichText::new(format!("region {id}: {}", cl.working_name(reg.class))).strong());
        ui.label(format!(
            "{} pixels; heights {:.2} to {:.2} m",
            reg.pixel_count, reg.bottom, reg.top
        ));
        let describe = |s: RegionSupporter, regions: &[support_graph::regions::Region]| match s {
            RegionSupporter::Floor => "is the floor".to_owned(),
            RegionSupporter::Region {
                region,
                support_type,
            } => format!(
                "supported from {} by region {region} ({})",
                support_type.name(),
                regions
                    .get(region)
                    .map_or("?", |x| cl.working_name(x.class))
            ),
            RegionSupporter::Hidden { support_type } => {
                format!("supported from {} by something hidden", support_type.name())
            }
            RegionSupporter::Unknown => "supporter unknown".to_owned(),
        };
        if let Some(s) = r.supporters.get(id) {
            ui.label(format!("annotation: {}", describe(*s, &r.regions)));
        }
        let base = self
            .editor
            .as_ref()
            .and_then(|e| e.object_of(id))
            .and_then(|o| self.editor.as_ref().map(|e| &e.annotation.objects[o]))
            .and_then(|o| match (o.parts.as_slice(), o.drawn_box) {
                ([b], None) => Some(*b),
                _ => None,
            });
        if let Some(ri) = base.and_then(|b| r.inference.as_ref().and_then(|i| i.regions.get(b))) {
            ui.label(format!(
                "inferred: {} (regions as loaded)",
                describe(ri.supporter, &r.base_regions)
            ));
            ui.label(format!(
                "E_SP {:.3}, E_C {:.3}, C_C {:.3}, C_dist {:.3}",
                ri.e_sp, ri.e_c, ri.c_class_pair, ri.c_dist
            ));
            if let Some(c) = ri.confidence {
                ui.colored_label(
                    confidence_view::colour(c.probability),
                    format!(
                        "supporter confidence {} (energy margin {:.2})",
                        confidence_view::percent(c.probability),
                        c.margin
                    ),
                );
            }
        }
        if let Some(t) = base.and_then(|b| r.truth.get(b))
            && *t != RegionSupporter::Unknown
        {
            ui.label(format!("dataset: {}", describe(*t, &r.base_regions)));
        }
        // Editing the selected object.
        if let (Some(ed), Some(sel)) = (&self.editor, self.selected)
            && let Some(object) = ed.object_of(sel)
        {
            let obj = &ed.annotation.objects[object];
            ui.separator();
            ui.label(RichText::new(format!("object {object}")).strong());
            ui.horizontal(|ui| {
                if ui
                    .button(format!("class: {}", cl.working_name(obj.class)))
                    .clicked()
                {
                    commands.push(UiCommand::PickClass);
                }
                egui::ComboBox::new("colour", "colour")
                    .selected_text(obj.colour.as_deref().unwrap_or("no colour"))
                    .show_ui(ui, |ui| {
                        if ui
                            .selectable_label(obj.colour.is_none(), "no colour")
                            .clicked()
                        {
                            commands.push(UiCommand::Edit(Edit::SetColour {
                                object,
                                colour: None,
                            }));
                        }
                        for c in &cl.colours {
                            if ui
                                .selectable_label(obj.colour.as_ref() == Some(c), c)
                                .clicked()
                            {
                                commands.push(UiCommand::Edit(Edit::SetColour {
                                    object,
                                    colour: Some(c.clone()),
                                }));
                            }
                        }
                    });
            });
            let support_type = obj.supporter.support_type().unwrap_or(SupportType::Below);
            let supporter_text = match obj.supporter {
                RegionSupporter::Region { region, .. } => format!(
                    "{} ({region})",
                    ed.annotation
                        .objects
                        .get(region)
                        .map_or("?", |o| cl.working_name(o.class))
                ),
                RegionSupporter::Hidden { .. } => "hidden".into(),
                RegionSupporter::Floor => "none: is the floor".into(),
                RegionSupporter::Unknown => "unknown".into(),
            };
            egui::ComboBox::from_label("supporter")
                .selected_text(supporter_text)
                .show_ui(ui, |ui| {
                    let mut choose = |ui: &mut egui::Ui, text: String, s: RegionSupporter| {
                        if ui.selectable_label(obj.supporter == s, text).clicked() {
                            commands.push(UiCommand::Edit(Edit::SetSupporter {
                                object,
                                supporter: s,
                            }));
                        }
                    };
                    choose(
                        ui,
                        "hidden".into(),
                        RegionSupporter::Hidden { support_type },
                    );
                    choose(ui, "none: is the floor".into(), RegionSupporter::Floor);
                    for (k, o) in ed.annotation.live_objects().filter(|(k, _)| *k != object) {
                        choose(
                            ui,
                            format!("{} ({k})", cl.working_name(o.class)),
                            RegionSupporter::Region {
                                region: k,
                                support_type,
                            },
                        );
                    }
                });
            ui.horizontal_wrapped(|ui| {
                for c in [
                    UiCommand::FlipSupportType,
                    UiCommand::MarkHidden,
                    UiCommand::AcceptInferred,
                    UiCommand::PickSupporter,
                    UiCommand::MergeWith,
                    UiCommand::DeleteObject,
                ] {
                    if ui.button(c.label()).clicked() {
                        commands.push(c);
                    }
                }
            });
            // Relative positions of this object, as the graph has them; each can be changed
            // or removed, and one added.
            let vertex = ed
                .graph
                .vertices
                .iter()
                .find(|v| v.region == Some(sel))
                .map(|v| v.id);
            if let Some(v) = vertex {
                ui.label("relative positions:");
                let object_of_vertex = |w: usize| {
                    ed.graph
                        .vertices
                        .get(w)
                        .and_then(|x| x.region)
                        .and_then(|r| ed.object_of(r))
                };
                // A pair can hold several relations (above and left of, say): each row's
                // id has its place in the list, not only the other vertex.
                let of_v = ed.graph.relations.iter().filter(|e| e.subject == v);
                for (k, e) in of_v.enumerate() {
                    let Some(other) = object_of_vertex(e.object) else {
                        continue;
                    };
                    ui.horizontal(|ui| {
                        egui::ComboBox::new(
                            ("rel", e.object, k),
                            ed.graph.vertices[e.object].class.as_str(),
                        )
                        .selected_text(e.relation.words())
                        .show_ui(ui, |ui| {
                            for rel in Relation::ALL {
                                if ui
                                    .selectable_label(rel == e.relation, rel.words())
                                    .clicked()
                                {
                                    commands.push(UiCommand::Edit(Edit::SetRelation {
                                        subject: object,
                                        object: other,
                                        relation: Some(rel),
                                    }));
                                }
                            }
                        });
                        if ui.small_button("remove").clicked() {
                            commands.push(UiCommand::Edit(Edit::SetRelation {
                                subject: object,
                                object: other,
                                relation: None,
                            }));
                        }
                    });
                }
                egui::ComboBox::new("add-relation", "add a relation")
                    .selected_text("left of ...")
                    .show_ui(ui, |ui| {
                        for (k, o) in ed.annotation.live_objects().filter(|(k, _)| *k != object) {
                            if ui
                                .selectable_label(
                                    false,
                                    format!("{} ({k})", cl.working_name(o.class)),
                                )
                                .clicked()
                            {
                                commands.push(UiCommand::Edit(Edit::SetRelation {
                                    subject: object,
                                    object: k,
                                    relation: Some(Relation::LeftOf),
                                }));
                            }
                        }
                    });
            }
        }
        self.run_all(&ctx, commands);
    }

    fn run_all(&mut self, ctx: &egui::Context, commands: Vec<UiCommand>) {
        for c in commands {
            self.apply(ctx, c);
        }
    }

    /// The class list, the help overlay, the recovery offer and the Models window.
    fn windows(&mut self, ctx: &egui::Context) {
        self.models_window(ctx);
        let cl = ClassList::builtin();
        if let Some(mut search) = self.class_search.take() {
            let mut open = true;
            let mut chosen = None;
            egui::Window::new("Class")
                .open(&mut open)
                .collapsible(false)
                .show(ctx, |ui| {
                    let label = ui.label("type to search:");
                    let field = ui.text_edit_singleline(&mut search).labelled_by(label.id);
                    field.request_focus();
                    let needle = search.to_lowercase();
                    let matches: Vec<&support_graph::frame::classes::WorkingClass> = cl
                        .working
                        .iter()
                        .filter(|c| c.name.to_lowercase().contains(&needle))
                        .collect();
                    if ui.input(|i| i.key_pressed(egui::Key::Enter))
                        && let Some(c) = matches.first()
                    {
                        chosen = Some(c.id);
                    }
                    egui::ScrollArea::vertical()
                        .max_height(300.0)
                        .show(ui, |ui| {
                            for c in &matches {
                                if ui.selectable_label(false, &c.name).clicked() {
                                    chosen = Some(c.id);
                                }
                            }
                        });
                });
            let escape = ctx.input(|i| i.key_pressed(egui::Key::Escape));
            match (chosen, self.selected_object()) {
                (Some(class), Some(object)) => {
                    self.apply(ctx, UiCommand::Edit(Edit::SetClass { object, class }));
                }
                _ if open && !escape => self.class_search = Some(search),
                _ => {}
            }
        }
        if self.help_open {
            let mut open = true;
            egui::Window::new("Keyboard shortcuts")
                .open(&mut open)
                .show(ctx, |ui| {
                    egui::Grid::new("help").striped(true).show(ui, |ui| {
                        for c in UiCommand::ALL {
                            let keys: Vec<String> =
                                c.shortcuts().iter().map(|s| ctx.format_shortcut(s)).collect();
                            ui.label(keys.join(", "));
                            ui.label(c.label());
                            ui.end_row();
                        }
                    });
                    ui.label("Drag from a region (or Shift/right-drag from a vertex) onto its supporter.");
                });
            self.help_open = open;
        }
        if let Some(a) = self.recovery_offer.clone() {
            let mut decision = None;
            egui::Window::new("Unsaved edits found")
                .collapsible(false)
                .show(ctx, |ui| {
                    ui.label(format!(
                        "{} has edits from an earlier session that were never saved.",
                        fonts::shown(&a.frame.name)
                    ));
                    ui.horizontal(|ui| {
                        if ui.button("Recover").clicked() {
                            decision = Some(true);
                        }
                        if ui.button("Discard").clicked() {
                            decision = Some(false);
                        }
                    });
                });
            match decision {
                Some(true) => {
                    self.recovery_offer = None;
                    if let (Some(ed), Some(r)) = (self.editor.as_mut(), self.current.as_mut()) {
                        *ed = Editor::new(a, r, true);
                        if let Some(t) = self.textures.as_mut() {
                            t.update_outlines(r);
                        }
                    }
                    self.tell("recovered the unsaved edits");
                }
                Some(false) => {
                    self.recovery_offer = None;
                    if let Err(e) = self.folder.discard_recovery(&a.frame.name) {
                        self.tell_error(e.to_string());
                    }
                }
                None => {}
            }
        }
    }

    #[allow(clippy::too_many_lines)]
    fn views(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        let (Some(r), Some(tex)) = (&self.current, &self.textures) else {
            ui.centered_and_justified(|ui| ui.label("loading..."));
            return;
        };
        let generation = self.editor.as_ref().map_or(0, |e| e.generation);
        let confidence = if self.settings.show_confidence {
            self.shown_confidence()
        } else {
            Vec::new()
        };
        // The point cloud's vertices are rebuilt only when frame, colouring, selection or
        // the annotation change.
        if self.settings.point_cloud {
            let key = (
                r.index,
                self.settings.cloud_colour,
                self.selected,
                generation,
            );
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
        let mut image_out = image_view::ImageOutput::default();
        let mut graph_out = graph_view::GraphOutput::default();
        let mut shown_graph = None;
        let reference = self.reference.as_ref().or(r.truth_graph.as_ref());
        let key = (r.index, self.reference.is_some());
        let compare = match (self.settings.compare, r.inferred_graph.as_ref(), reference) {
            (true, Some(p), Some(g)) => {
                if self.compare_cache.as_ref().is_none_or(|c| c.key != key) {
                    let cfg = support_graph::eval::compare::CompareConfig::default();
                    self.compare_cache = Some(CompareCache {
                        key,
                        comparison: support_graph::eval::compare::compare(p, g, &cfg),
                        judged: support_graph::eval::compare::judge_edges(p, g, &cfg),
                    });
                }
                self.compare_cache.as_ref().map(|c| (p, &c.comparison))
            }
            _ => None,
        };
        let judged = compare
            .is_some()
            .then(|| self.compare_cache.as_ref().map(|c| &c.judged))
            .flatten();
        // Which column shows the image (or cloud) and which the graph; one alone when
        // rendering a single view.
        let (image_col, graph_col, n_cols) = match self.solo {
            None => (Some(0), Some(1), 2),
            Some(render::RenderView::Graph) => (None, Some(0), 1),
            Some(_) => (Some(0), None, 1),
        };
        ui.columns(n_cols, |cols| {
            if let Some(ic) = image_col {
            cols[ic].horizontal(|ui| {
                ui.selectable_value(&mut self.settings.point_cloud, false, "image");
                ui.selectable_value(&mut self.settings.point_cloud, true, "point cloud");
                let mode = match self.mode {
                    Mode::Normal => "",
                    Mode::PickSupporter => "picking a supporter: click it",
                    Mode::Merge => "merging: click the other object",
                    Mode::Draw => "drawing: drag a box",
                };
                ui.colored_label(Color32::YELLOW, mode);
            });
            if let (Some(data), true) = (&self.cloud, self.settings.point_cloud) {
                cloud_view::show(&mut cols[ic], data, &mut self.orbit);
            } else {
                let area = cols[ic].available_rect_before_wrap();
                image_out = image_view::show(
                    &mut cols[ic],
                    r,
                    tex,
                    self.settings.channel,
                    self.settings.overlays,
                    &mut self.view,
                    self.selected,
                    &mut self.drag,
                    self.mode == Mode::Draw,
                );
                if let (true, Some(screen)) = (self.settings.show_confidence, self.view.screen) {
                    let painter = cols[ic].painter_at(area);
                    confidence_view::image_rings(&painter, r, screen, &confidence);
                }
            }
            }
            let Some(gc) = graph_col else { return };
            cols[gc].horizontal(|ui| {
                ui.label("scene graph:");
                ui.selectable_value(
                    &mut self.settings.graph_source,
                    GraphSource::Annotation,
                    "annotation",
                );
                ui.selectable_value(
                    &mut self.settings.graph_source,
                    GraphSource::Inferred,
                    "inferred",
                );
                ui.selectable_value(
                    &mut self.settings.graph_source,
                    GraphSource::Truth,
                    "ground truth",
                );
                ui.checkbox(&mut self.settings.compare, "compare");
            });
            let g = match (&compare, self.settings.graph_source) {
                (Some((p, _)), _) => Some(*p),
                (None, GraphSource::Annotation) => r.graph.as_ref(),
                (None, GraphSource::Inferred) => r.inferred_graph.as_ref(),
                (None, GraphSource::Truth) => reference,
            };
            match g {
                Some(g) => {
                    shown_graph = Some(g);
                    let rect = cols[gc].available_rect_before_wrap();
                    graph_out = graph_view::show(
                        &mut cols[gc],
                        g,
                        self.selected,
                        &mut self.graph_state,
                        judged,
                    );
                    if self.settings.show_confidence {
                        // Vertices of the annotation's graph name shown regions; the others
                        // name the regions as loaded.
                        let own = compare.is_none()
                            && self.settings.graph_source == GraphSource::Annotation;
                        let ed = self.editor.as_ref();
                        let painter = cols[gc].painter_at(rect);
                        confidence_view::graph_rings(&painter, g, &self.graph_state.drawn, |v| {
                            let k = if own {
                                v
                            } else {
                                let ed = ed?;
                                ed.region_of(ed.object_of_base(v)?)?
                            };
                            confidence.get(k).copied().flatten()
                        });
                    }
                    if let Some((_, c)) = &compare {
                        let text = format!(
                            "inferred vs ground truth: support {:.1}% ({:.1}% with type)\nCheeger {:.3}  Spectral {:.3}  Naive {:.3}\ngreen right, red wrong, dashed yellow missing",
                            100.0 * c.support.accuracy(),
                            100.0 * c.support.accuracy_with_type(),
                            c.cheeger,
                            c.spectral,
                            c.naive
                        );
                        cols[gc].painter().text(
                            rect.right_top() + egui::vec2(-8.0, 8.0),
                            egui::Align2::RIGHT_TOP,
                            text,
                            egui::FontId::monospace(11.0),
                            Color32::WHITE,
                        );
                    }
                }
                None => {
                    cols[gc].label(if self.settings.compare {
                        "compare needs an inferred and a ground-truth graph"
                    } else {
                        "no graph for this frame"
                    });
                }
            }
        });
        self.hovered = image_out.hovered;
        // Vertices stand for regions of the graph shown: the annotation's regions when it
        // is the annotation's graph, the loaded regions otherwise.
        let is_annotation =
            compare.is_none() && self.settings.graph_source == GraphSource::Annotation;
        let vertex_region = |v: usize| -> Option<usize> {
            let g = shown_graph?;
            let region = g.vertices.get(v)?.region?;
            if is_annotation {
                Some(region)
            } else {
                let ed = self.editor.as_ref()?;
                ed.region_of(ed.object_of_base(region)?)
            }
        };
        let vertex_is_hidden = |v: usize| {
            shown_graph
                .and_then(|g| g.vertices.get(v))
                .is_some_and(|x| x.kind == VertexKind::Hidden)
        };
        let clicked = image_out
            .clicked
            .or_else(|| graph_out.clicked.and_then(vertex_region));
        let clicked_hidden = graph_out.clicked.is_some_and(vertex_is_hidden);
        let mut commands = Vec::new();
        if let Some(ed) = &self.editor {
            let to_obj = |region: usize| ed.object_of(region);
            let support = |from: usize, to: usize| {
                let support_type = ed.annotation.objects[from]
                    .supporter
                    .support_type()
                    .unwrap_or(SupportType::Below);
                UiCommand::Edit(Edit::SetSupporter {
                    object: from,
                    supporter: RegionSupporter::Region {
                        region: to,
                        support_type,
                    },
                })
            };
            if let Some((a, b)) = image_out.support_drag
                && let (Some(a), Some(b)) = (to_obj(a), to_obj(b))
            {
                commands.push(support(a, b));
            }
            if let Some((a, b)) = graph_out.support_drag
                && let Some(a) = vertex_region(a).and_then(to_obj)
            {
                if vertex_is_hidden(b) {
                    commands.push(UiCommand::Edit(Edit::MarkHidden { object: a }));
                } else if let Some(b) = vertex_region(b).and_then(to_obj) {
                    commands.push(support(a, b));
                }
            }
            if let Some(b) = image_out.drawn_box {
                let class = cl_default_class();
                commands.push(UiCommand::Edit(Edit::AddObject {
                    drawn_box: b,
                    class,
                }));
            }
            let selected_obj = self.selected.and_then(to_obj);
            match (self.mode, selected_obj) {
                (Mode::PickSupporter, Some(a)) if clicked_hidden => {
                    commands.push(UiCommand::Edit(Edit::MarkHidden { object: a }));
                }
                (Mode::PickSupporter, Some(a)) => {
                    if let Some(b) = clicked.and_then(to_obj) {
                        commands.push(support(a, b));
                    }
                }
                (Mode::Merge, Some(a)) => {
                    if let Some(b) = clicked.and_then(to_obj) {
                        commands.push(UiCommand::Edit(Edit::Merge { into: a, from: b }));
                    }
                }
                _ => {}
            }
        }
        let picking = matches!(self.mode, Mode::PickSupporter | Mode::Merge);
        if picking && (clicked.is_some() || clicked_hidden) {
            self.mode = Mode::Normal;
        } else if clicked.is_some() {
            self.selected = clicked;
        }
        if image_out.drawn_box.is_some() {
            self.mode = Mode::Normal;
        }
        let drew = image_out.drawn_box.is_some();
        self.run_all(&ctx, commands);
        if drew {
            self.class_search = Some(String::new());
        }
    }
}

/// The class a drawn object starts with, until the annotator types one.
fn cl_default_class() -> u16 {
    let cl = ClassList::builtin();
    cl.working_id("box")
        .or_else(|| cl.working_id("object"))
        .unwrap_or(1)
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
                    self.reinfer_ms = None;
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
        if let Some(ed) = &self.editor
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
