//! The open frame's life: asking the worker for a frame, the worker's answers, the editor a
//! frame opens with, recovery files, another dataset or annotation folder, dropped files.

use std::path::PathBuf;
use std::sync::Arc;

use support_graph::annotate::store::AnnotationFolder;
use support_graph::annotate::{Annotation, RegionOrigin};
use support_graph::frame::Dataset;

use super::editor::Editor;
use super::graph_view::GraphViewState;
use super::image_view::FrameTextures;
use super::worker::{FrameResult, Message, OpenDetections, RegionRequest, Worker};
use super::{Mode, REINFER_WAIT, ViewerApp};

impl ViewerApp {
    /// Each frame's status in the dataset panel, from the annotation folder.
    pub(super) fn read_statuses(&mut self) {
        if let Err(e) = self
            .dataset_panel
            .read_statuses(self.dataset.as_ref(), &self.folder)
        {
            self.tell_error(e.to_string());
        }
    }

    pub(super) fn request(&mut self, ctx: &egui::Context, index: usize) {
        if index >= self.dataset.len() || self.open.loading == Some(index) {
            return;
        }
        self.settings.frame = index;
        self.open.loading = Some(index);
        let ctx = ctx.clone();
        let cached = self.inferences.get(&index).cloned().map(|i| {
            let with = self.model_sets.inferred_with.get(&index).cloned().flatten();
            (i, with)
        });
        let regions = self.region_request(index);
        self.worker
            .request(index, regions, cached, move || ctx.request_repaint());
    }

    /// The regions frame `index` opens with: those its annotation (unsaved edits, else the
    /// saved file) was made on; for a frame not yet annotated, the open detection file's,
    /// else its own. An annotation made on detections of a file not open gets the frame's
    /// own regions, and is refused when the frame opens ([`Self::open_annotation`]).
    pub(super) fn region_request(&self, index: usize) -> RegionRequest {
        let recorded = match self.pending.get(&index) {
            Some(a) => Some(a.regions.origin.clone()),
            None => self
                .dataset
                .frames()
                .get(index)
                .and_then(|f| self.folder.load_annotation(&f.name).ok().flatten())
                .map(|a| a.regions.origin),
        };
        match recorded {
            Some(RegionOrigin::Detections { file }) => match &self.detections {
                Some(d) if d.name() == file => RegionRequest::Detections(Arc::clone(d)),
                _ => RegionRequest::Own,
            },
            Some(RegionOrigin::Automatic { settings }) => RegionRequest::Automatic(settings),
            Some(RegionOrigin::Labels) => RegionRequest::Own,
            None => self
                .detections
                .clone()
                .map_or(RegionRequest::Own, RegionRequest::Detections),
        }
    }

    /// Opens a detection file for the dataset: frames not yet annotated open with its
    /// regions (detections plus superpixels); annotated frames keep the regions their
    /// annotation was made on. The open frame opens again.
    pub(super) fn load_detections(&mut self, ctx: &egui::Context, path: &std::path::Path) {
        let file = match support_graph::regions::detections::DetectionFile::read(path, None) {
            Ok(f) => f,
            Err(e) => return self.tell_error(format!("detections not opened: {e}")),
        };
        let n = file.frames.len();
        self.detections = Some(Arc::new(OpenDetections {
            path: path.to_path_buf(),
            file,
        }));
        // Inference cached per frame was over the regions the frames had.
        self.inferences.clear();
        self.stash_editor();
        self.open.current = None;
        self.open.textures = None;
        self.open.loading = None;
        self.request(ctx, self.settings.frame);
        self.tell(format!(
            "opened {} ({n} frame(s)): frames not yet annotated open with its detections",
            path.display()
        ));
    }

    /// Opens another dataset (from the menu or a drop); unsaved edits are kept in their
    /// recovery files.
    pub(super) fn open_dataset(&mut self, path: &std::path::Path) {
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
                self.open.current = None;
                self.open.textures = None;
                self.open.loading = None;
                self.pending.clear();
                self.inferences.clear();
                // A detection file is for the dataset it was opened for.
                self.detections = None;
                self.read_statuses();
                self.tell(format!("opened {}", path.display()));
            }
            Err(e) => self.tell_error(format!("{}: {e}", path.display())),
        }
    }

    pub(super) fn set_folder(&mut self, dir: &std::path::Path) {
        self.stash_editor();
        self.folder = AnnotationFolder::new(dir);
        self.settings.annotation_dir = Some(dir.to_path_buf());
        self.read_statuses();
        // The open frame's annotation again, from its unsaved edits or the new folder.
        if let Some(mut r) = self.open.current.take() {
            self.open_editor(&mut r);
            if let Some(t) = self.open.textures.as_mut() {
                t.update_outlines(&r);
            }
            self.open.current = Some(r);
        }
        self.tell(format!("annotations go to {}", dir.display()));
    }

    /// Keeps the open frame's unsaved edits in memory and in the recovery file.
    pub(super) fn stash_editor(&mut self) {
        if let Some(ed) = self.open.editor.take()
            && ed.dirty
            && ed.refused.is_none()
        {
            if let Err(e) = self.folder.autosave(&ed.annotation, self.writer.as_ref()) {
                self.tell_error(format!("autosave failed: {e}"));
            }
            self.pending.insert(ed.index, ed.annotation);
        }
    }

    /// The editor on frame `r`, with the annotation it opens with ([`Self::open_annotation`]).
    pub(super) fn open_editor(&mut self, r: &mut FrameResult) {
        let (a, dirty, refused) = self.open_annotation(r);
        let mut ed = Editor::new(a, r, dirty);
        ed.refused = refused;
        self.open.editor = Some(ed);
    }

    /// The annotation a frame opens with: unsaved edits, a saved annotation, its inference,
    /// or its ground truth, each only when made on the regions the frame has now
    /// ([`Annotation::check_regions`]). An annotation made on other regions is never
    /// attached: the frame opens from inference, saving it is refused (the third value
    /// says why) and the file stays as it is.
    pub(super) fn open_annotation(
        &mut self,
        r: &FrameResult,
    ) -> (Annotation, bool, Option<String>) {
        let name = r.frame.source.name.clone();
        // Files are named by the frame's name: two frames of one name would share them.
        let namesake = self
            .dataset
            .frames()
            .iter()
            .find(|f| f.index != r.index && f.name == name)
            .map(|f| f.index);
        let mut refused = namesake.map(|other| {
            format!(
                "frames {} and {} are both named {name:?}, so their annotations would share one file (rename one in its frame.json)",
                r.index.min(other),
                r.index.max(other)
            )
        });
        if let Some(why) = &refused {
            self.tell_error(format!("{why}: saving refused"));
        }
        if refused.is_some() {
            // Neither the saved annotation nor unsaved edits of that name are this frame's
            // for certain.
        } else if let Some(a) = self.pending.remove(&r.index) {
            match a.check_regions(&r.basis) {
                Ok(()) => return (a, true, None),
                Err(e) => {
                    let p = self.folder.recovery_path(&name);
                    eprintln!("support-graph: {}: unsaved edits {e}", p.display());
                    let why = format!(
                        "the unsaved edits in {} are on {}, not this frame's {}",
                        file_name(&p),
                        e.recorded.origin,
                        e.current.origin
                    );
                    self.tell_error(format!("{why}: not shown, kept in that file"));
                    refused = Some(why);
                }
            }
        }
        if refused.is_none() {
            match self.folder.recovery(&name) {
                Ok(Some(a)) => self.windows.recovery_offer = Some(a),
                Ok(None) => {}
                Err(e) => self.tell_error(format!("recovery file unreadable: {e}")),
            }
            match self.folder.load_annotation(&name) {
                Ok(Some(a)) => match a.check_regions(&r.basis) {
                    Ok(()) => return (a, false, None),
                    Err(e) => {
                        // The whole story (path, counts, fingerprints) on the terminal; the
                        // status bar shows at most a line.
                        let p = self.folder.annotation_path(&name);
                        eprintln!(
                            "support-graph: {}: {e}; not shown, saving this frame refused (the file is left as it is)",
                            p.display()
                        );
                        let why = format!(
                            "{} is on {}, not this frame's {}",
                            file_name(&p),
                            e.recorded.origin,
                            e.current.origin
                        );
                        let hint = match &a.regions.origin {
                            RegionOrigin::Detections { file } if !file.is_empty() => {
                                format!("open {file} (File > Open detections...); ")
                            }
                            _ => String::new(),
                        };
                        self.tell_error(format!("{why}: {hint}not shown, saving refused"));
                        refused = Some(why);
                    }
                },
                Ok(None) => {}
                Err(e) => self.tell_error(format!(
                    "{e}; starting from inference (the file is left as it is)"
                )),
            }
        }
        let a = match &r.inference {
            Some(inf) => {
                let mut a = Annotation::from_inference(&r.frame, &r.base_regions, inf)
                    .with_other_supporters(&r.truth_alternatives);
                a.provenance.models.clone_from(&r.inferred_with);
                a
            }
            None => Annotation::from_regions(&r.frame, &r.base_regions, &r.truth, &r.truth_colours)
                .with_other_supporters(&r.truth_alternatives),
        };
        (a.on_regions(r.basis.clone()), false, refused)
    }

    pub(super) fn receive(&mut self, ctx: &egui::Context) {
        while let Ok(m) = self.worker.receiver.try_recv() {
            self.take_message(ctx, m);
        }
    }

    /// Waits up to [`REINFER_WAIT`] for inference again asked for in this frame, taking
    /// whatever else arrives meanwhile, so that the frame that asked shows the answer.
    pub(super) fn await_reinference(&mut self, ctx: &egui::Context) {
        let Some(asked) = self.open.reinfer_asked.take() else {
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

    // Long by design: one arm per message of the worker (loaded, inferred, trained, ...).
    #[allow(clippy::too_many_lines)]
    pub(super) fn take_message(&mut self, ctx: &egui::Context, m: Message) {
        match m {
            Message::Loaded(r) => {
                if self.open.loading == Some(r.index) {
                    self.open.loading = None;
                }
                let mut r = *r;
                // An inference by a set switched away from meanwhile is not kept.
                if let Some(inf) = &r.inference
                    && self.model_sets.is_current(r.inferred_with.as_deref())
                {
                    self.inferences.insert(r.index, inf.clone());
                    self.model_sets.record(r.index, r.inferred_with.clone());
                    self.dataset_panel.inferred(r.index);
                }
                self.stash_editor();
                self.windows.recovery_offer = None;
                self.open_editor(&mut r);
                self.clock.open(r.index);
                self.open.textures = Some(FrameTextures::new(ctx, &r));
                self.open.error = None;
                self.view.selected = None;
                self.view.mode = Mode::Normal;
                self.view.graph = GraphViewState::default();
                self.compare.clear();
                self.open.current = Some(r);
            }
            Message::Failed { index, error } => {
                if self.open.loading == Some(index) {
                    self.open.loading = None;
                }
                self.open.error = Some(format!("frame {index}: {error}"));
            }
            Message::Reinferred {
                index,
                generation,
                inference,
                ms,
            } => {
                self.open.reinfer_ms = Some(ms);
                if let (Some(ed), Some(r)) = (self.open.editor.as_mut(), self.open.current.as_mut())
                    && ed.index == index
                {
                    if ed.generation == generation {
                        let keep = self.view.selected.and_then(|s| ed.object_of(s));
                        let joins = self.open.reinfer_joins.take() == Some(generation);
                        let models = self.worker.models_name.clone();
                        ed.take_inference(&inference, r, joins, models);
                        self.view.selected = keep.and_then(|o| ed.region_of(o));
                        if let Some(t) = self.open.textures.as_mut() {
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
                // A run by a set switched away from meanwhile is dropped.
                if !self.model_sets.is_current(models.as_deref()) {
                    return;
                }
                self.inferences.insert(index, *inference);
                self.model_sets.record(index, models);
                self.dataset_panel.inferred(index);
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
    pub(super) fn autosave(&mut self, ctx: &egui::Context) {
        let Some(ed) = self.open.editor.as_mut() else {
            return;
        };
        if !ed.since_autosave || ed.refused.is_some() {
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
    pub(super) fn dropped_files(&mut self, ctx: &egui::Context) {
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
                        self.open.reference = Some(g);
                        self.compare.clear();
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
}

/// A path's file name, for the status bar.
fn file_name(p: &std::path::Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}
