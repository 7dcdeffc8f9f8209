//! What each [`UiCommand`] does: the one place commands take effect, and the edits, undo,
//! inference, saving and export they run.

use std::sync::atomic::Ordering;

use support_graph::annotate::{Edit, PixelEdit};
use support_graph::regions::truth::RegionSupporter;

use super::cloud_view::{CloudColour, Orbit};
use super::dataset_panel::Status;
use super::editor::Editor;
use super::graph_view::GraphViewState;
use super::image_view::{Channel, DragState, ViewTransform};
use super::{Mode, UiCommand, ViewLayout, ViewerApp};

impl ViewerApp {
    /// Applies one command: the only place commands take effect.
    // Long by design: one short arm per `UiCommand`, so that every command's effect is
    // found in one match (rerun's command pattern).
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
                self.view.transform = ViewTransform::default();
                self.view.orbit = Orbit::default();
                self.view.graph = GraphViewState::default();
                self.view.cloud_key = None;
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
            UiCommand::ToggleGraphFocus => {
                self.settings.graph_focus = !self.settings.graph_focus;
                if self.settings.graph_focus && self.view.selected.is_none() {
                    self.tell("graph focus: select an object");
                }
            }
            UiCommand::ToggleThreeViews => {
                self.settings.layout = match self.settings.layout {
                    ViewLayout::SideBySide => ViewLayout::ThreeViews,
                    ViewLayout::ThreeViews => ViewLayout::SideBySide,
                };
            }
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
            UiCommand::ToggleClassesFromLabels => self.toggle_classes_from_labels(ctx),
            UiCommand::Cancel => {
                // With nothing to leave (no mode, dialog or run), Escape clears the selection.
                let idle = self.view.mode == Mode::Normal
                    && self.windows.class_search.is_none()
                    && !self.windows.help_open
                    && self.batch.is_none();
                if idle {
                    self.view.selected = None;
                }
                if let Some(b) = &self.batch {
                    b.cancel.store(true, Ordering::Relaxed);
                }
                self.view.mode = Mode::Normal;
                self.windows.class_search = None;
                self.windows.help_open = false;
                self.view.drag = DragState::default();
            }
            UiCommand::Undo => self.undo_redo(ctx, true),
            UiCommand::Redo => self.undo_redo(ctx, false),
            UiCommand::Save => self.save(),
            UiCommand::ToggleVerified => {
                let verified = self
                    .open
                    .editor
                    .as_ref()
                    .is_some_and(|e| !e.annotation.provenance.verified);
                if verified
                    && let Some(ed) = &self.open.editor
                    && !ed.problems.is_empty()
                {
                    let n = ed.problems.len();
                    self.tell_error(format!("marked verified with {n} problem(s) left"));
                }
                self.edit(ctx, &Edit::SetVerified { verified });
                if let Some(ed) = &self.open.editor {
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
                if let Some(ed) = &self.open.editor {
                    match ed
                        .annotation
                        .next_unsupported(self.view.selected.and_then(|s| ed.object_of(s)))
                    {
                        Some(o) => self.view.selected = ed.region_of(o),
                        None => self.tell("every object has a supporter"),
                    }
                }
            }
            UiCommand::DeleteObject => {
                if let Some(object) = self.selected_object() {
                    self.edit(ctx, &Edit::Delete { object });
                    self.view.selected = None;
                }
            }
            UiCommand::PickClass => {
                if self.selected_object().is_some() {
                    self.windows.class_search = Some(String::new());
                } else {
                    self.tell("select an object first");
                }
            }
            UiCommand::PickSupporter => self.enter_mode(Mode::PickSupporter),
            UiCommand::MergeWith => self.enter_mode(Mode::Merge),
            UiCommand::SplitObject => {
                self.settings.point_cloud = false;
                self.enter_mode(Mode::Cut);
            }
            UiCommand::Brush => {
                self.settings.point_cloud = false;
                self.enter_mode(Mode::Brush);
            }
            UiCommand::DrawObject => {
                self.settings.point_cloud = false;
                self.view.mode = Mode::Draw;
                self.tell("drag a box on the image around the missed object (Esc cancels)");
            }
            UiCommand::OpenDataset => {
                if let Some(p) = (self.pick_folder)(None) {
                    self.open_dataset(&p);
                }
            }
            UiCommand::OpenDetections => {
                let start = self.dataset.sources().first().and_then(|p| {
                    if p.is_dir() {
                        Some(p.clone())
                    } else {
                        p.parent().map(std::path::Path::to_path_buf)
                    }
                });
                if let Some(p) = (self.pick_file)(start.as_deref()) {
                    self.apply(ctx, UiCommand::LoadDetections(p));
                }
            }
            UiCommand::LoadDetections(p) => self.load_detections(ctx, &p),
            UiCommand::ChooseAnnotationFolder => {
                let start = self.folder.dir.clone();
                if let Some(p) = (self.pick_folder)(Some(&start)) {
                    self.set_folder(&p);
                }
            }
            UiCommand::ExportAnnotations => self.export(),
            UiCommand::Help => self.windows.help_open = !self.windows.help_open,
            UiCommand::RetrainModels
            | UiCommand::ShowModels
            | UiCommand::SwitchModels
            | UiCommand::LoadModels
            | UiCommand::ToggleConfidence
            | UiCommand::NextLeastConfident
            | UiCommand::ToggleDoubtOrder => self.apply_loop_command(ctx, &cmd),
            UiCommand::Edit(e) => self.edit(ctx, &e),
            UiCommand::OpenFrame(index) => self.request(ctx, index),
            UiCommand::Select(region) => self.view.selected = region,
            UiCommand::RecoverEdits => {
                if let Some(a) = self.windows.recovery_offer.take() {
                    if let Some(r) = self.open.current.as_ref()
                        && let Err(e) = a.check_regions(&r.basis)
                    {
                        let p = self.folder.recovery_path(&a.frame.name);
                        return self.tell_error(format!(
                            "{}: not recovered: {e} (the file is left as it is)",
                            p.display()
                        ));
                    }
                    if let (Some(ed), Some(r)) =
                        (self.open.editor.as_mut(), self.open.current.as_mut())
                    {
                        *ed = Editor::new(a, r, true);
                        if let Some(t) = self.open.textures.as_mut() {
                            t.update_outlines(r);
                        }
                    }
                    self.tell("recovered the unsaved edits");
                }
            }
            UiCommand::DiscardRecovery => {
                if let Some(a) = self.windows.recovery_offer.take()
                    && let Err(e) = self.folder.discard_recovery(&a.frame.name)
                {
                    self.tell_error(e.to_string());
                }
            }
        }
    }

    pub(super) fn run_all(&mut self, ctx: &egui::Context, commands: Vec<UiCommand>) {
        for c in commands {
            self.apply(ctx, c);
        }
    }

    pub(super) fn enter_mode(&mut self, mode: Mode) {
        if self.selected_object().is_some() {
            self.view.mode = mode;
            self.tell(match mode {
                Mode::Merge => "click the region or vertex to merge into the selected object",
                Mode::Cut => "draw a line across the selected object to split it (Esc cancels)",
                Mode::Brush => "drag over pixels to move them to the selected object (Esc ends)",
                _ => "click the supporter (a region or a vertex; Esc cancels)",
            });
        } else {
            self.tell("select an object first");
        }
    }

    pub(super) fn selected_object(&self) -> Option<usize> {
        let ed = self.open.editor.as_ref()?;
        ed.object_of(self.view.selected?)
    }

    /// Runs one edit on the open frame; the selection follows its object.
    pub(super) fn edit(&mut self, ctx: &egui::Context, e: &Edit) {
        let (Some(ed), Some(r)) = (self.open.editor.as_mut(), self.open.current.as_mut()) else {
            return;
        };
        let keep = self.view.selected.and_then(|s| ed.object_of(s));
        let generation = ed.generation;
        match ed.edit(e, r) {
            Ok(()) => {
                self.view.selected = keep.and_then(|o| ed.region_of(o));
                if let Edit::AddObject { .. } = e {
                    self.view.selected = ed.region_of(ed.annotation.objects.len() - 1);
                }
                if let Some(t) = self.open.textures.as_mut() {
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

    /// A line drawn with the cut (splits the selected object; the mode ends) or the brush
    /// (its pixels go to the selected object; the mode stays).
    pub(super) fn stroke(&mut self, ctx: &egui::Context, line: Vec<[f64; 2]>) {
        let Some(object) = self.selected_object() else {
            return;
        };
        let edit = match self.view.mode {
            Mode::Cut => PixelEdit::Split { object, cut: line },
            Mode::Brush => PixelEdit::Paint {
                object,
                stroke: line,
                radius: f64::from(super::BRUSH_RADIUS),
            },
            _ => return,
        };
        let (Some(ed), Some(r)) = (self.open.editor.as_mut(), self.open.current.as_mut()) else {
            return;
        };
        let generation = ed.generation;
        match ed.pixel_edit(&edit, r) {
            Ok(_) => {
                self.view.selected = ed.region_of(object);
                if let Some(t) = self.open.textures.as_mut() {
                    t.update_outlines(r);
                }
                self.notice = None;
                if self.view.mode == Mode::Cut {
                    self.view.mode = Mode::Normal;
                }
                if self.settings.reinfer_on_edit
                    && ed.generation != generation
                    && self.worker.models.is_some()
                {
                    self.start_reinfer(ctx, true);
                }
            }
            // A failed cut ends the mode as a good one does, saying so; the brush stays.
            Err(err) if self.view.mode == Mode::Cut => {
                self.view.mode = Mode::Normal;
                self.tell_error(format!("{err}: nothing split (Shift+S draws another cut)"));
            }
            Err(err) => self.tell_error(err.to_string()),
        }
        ctx.request_repaint();
    }

    pub(super) fn undo_redo(&mut self, ctx: &egui::Context, undo: bool) {
        let (Some(ed), Some(r)) = (self.open.editor.as_mut(), self.open.current.as_mut()) else {
            return;
        };
        let keep = self.view.selected.and_then(|s| ed.object_of(s));
        let done = if undo { ed.undo(r) } else { ed.redo(r) };
        if done {
            self.view.selected = keep.and_then(|o| ed.region_of(o));
            if let Some(t) = self.open.textures.as_mut() {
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

    pub(super) fn accept_inferred(&mut self, ctx: &egui::Context) {
        let Some(object) = self.selected_object() else {
            return;
        };
        let (Some(ed), Some(r)) = (&self.open.editor, &self.open.current) else {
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

    pub(super) fn reinfer(&mut self, ctx: &egui::Context) {
        if self.worker.models.is_none() {
            self.tell_error("no models: inference is off");
            return;
        }
        self.start_reinfer(ctx, false);
    }

    /// Inference again on the worker with the edits held; `after_edit`: its answer joins
    /// the last edit's undo step.
    pub(super) fn start_reinfer(&mut self, ctx: &egui::Context, after_edit: bool) {
        let (Some(ed), Some(r)) = (&self.open.editor, &self.open.current) else {
            return;
        };
        self.open.reinfer_joins = after_edit.then_some(ed.generation);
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
        self.open.reinfer_asked = Some(std::time::Instant::now());
        self.tell("inference running, edits held...");
    }

    pub(super) fn infer_all(&mut self, ctx: &egui::Context) {
        if self.batch.is_some() {
            self.tell("inference on all frames is already running");
            return;
        }
        let todo: Vec<_> = (0..self.dataset.len())
            .filter(|i| !self.inferences.contains_key(i))
            .map(|i| (i, self.region_request(i)))
            .collect();
        let ctx = ctx.clone();
        self.batch = self.worker.infer_all(todo, move || ctx.request_repaint());
        if self.batch.is_none() {
            self.tell_error("no models: inference is off");
        }
    }

    pub(super) fn save(&mut self) {
        let (Some(ed), Some(r)) = (self.open.editor.as_mut(), self.open.current.as_ref()) else {
            return;
        };
        if let Some(why) = ed.refused.clone() {
            return self.tell_error(format!("not saved: {why} (the file is left as it is)"));
        }
        let mut a = ed.annotation.clone();
        if !self.settings.annotator.trim().is_empty() {
            a.provenance.annotator = Some(self.settings.annotator.trim().to_owned());
        }
        a.provenance.modified = Some(support_graph::util::now_rfc3339());
        let mut g = ed.graph.clone();
        g.provenance = a.provenance.clone();
        let stats = self.frame_stats(&a, r);
        let Some(ed) = self.open.editor.as_mut() else {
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
                if let Some(s) = self.dataset_panel.status.get_mut(r.index) {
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

    pub(super) fn export(&mut self) {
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
                    support_graph::annotate::store::file_stem(&g.frame.name)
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
}
