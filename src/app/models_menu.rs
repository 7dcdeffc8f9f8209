//! The Models menu in the viewer (issue 19): retrain every model from the annotation folder
//! on a background thread (progress, cancel), the new set's held-out accuracy beside the set
//! in use, and the switch to it. After a switch inference runs again on the frames nobody has
//! edited; a frame with unsaved edits, a saved annotation or a verified one is never touched.

use std::sync::Arc;
use std::sync::atomic::Ordering;

use egui::Color32;

use support_graph::annotate::training::{
    CollectOptions, held_out_accuracy, train_from_annotations,
};
use support_graph::learn::training::TrainConfig;
use support_graph::util::progress::Progress;

use super::dataset_panel::Status;
use super::model_set::{
    KINDS, ModelSet, Retrain, RetrainProgress, Retrained, SameFrames, TrainJob, percent,
};
use super::{UiCommand, ViewerApp};

/// Frames with truth a model set needs before a switch to it is allowed: with every fifth
/// held out ([`support_graph::learn::is_held_out`]), five give one held-out frame.
const MIN_FRAMES_TO_MEASURE: usize = 5;

impl ViewerApp {
    /// The Models menu's commands and the confidence commands.
    pub(super) fn apply_loop_command(&mut self, ctx: &egui::Context, cmd: &UiCommand) {
        match cmd {
            UiCommand::RetrainModels => self.start_retrain(ctx),
            UiCommand::ShowModels => self.model_sets.window_open = !self.model_sets.window_open,
            UiCommand::SwitchModels => self.switch_models(ctx),
            UiCommand::LoadModels => self.load_models(),
            UiCommand::ToggleConfidence => {
                self.settings.show_confidence = !self.settings.show_confidence;
            }
            UiCommand::ToggleDoubtOrder => self.settings.doubt_order = !self.settings.doubt_order,
            UiCommand::NextLeastConfident => self.next_least_confident(),
            _ => {}
        }
    }

    /// Whether nobody has touched frame `index`: no saved annotation (edited or verified), no
    /// unsaved edits, no recovery offered. Only such frames take a new model set's inference.
    pub(super) fn untouched(&self, index: usize) -> bool {
        let open = self.open.editor.as_ref().filter(|e| e.index == index);
        matches!(
            self.dataset_panel.status.get(index),
            Some(Status::NotAnnotated | Status::Inferred)
        ) && !self.pending.contains_key(&index)
            && !open.is_some_and(|e| {
                e.dirty
                    || e.can_undo()
                    || e.annotation.provenance.edited
                    || e.annotation.provenance.verified
                    || self.windows.recovery_offer.is_some()
            })
    }

    fn load_models(&mut self) {
        let start = self.folder.dir.join("models");
        let start = if start.is_dir() {
            start
        } else {
            self.folder.dir.clone()
        };
        let Some(dir) = (self.pick_folder)(Some(&start)) else {
            return;
        };
        match ModelSet::load(&dir) {
            Ok(set) => {
                self.model_sets.candidate = Some(Retrained {
                    set,
                    report: vec![format!("loaded from {}", dir.display())],
                    in_use_on_same: None,
                });
                self.model_sets.window_open = true;
                self.tell("new models loaded: compare them in the Models window, switch with Ctrl+Shift+R");
            }
            Err(e) => self.tell_error(format!("models not loaded: {e}")),
        }
    }

    /// Starts training a new set from the annotation folder's saved annotations.
    fn start_retrain(&mut self, ctx: &egui::Context) {
        if self.model_sets.retrain.is_some() {
            self.tell("already retraining (Models window: cancel)");
            return;
        }
        let stamp = support_graph::util::now_rfc3339().replace(':', "-");
        let out = self.folder.dir.join("models").join(stamp);
        let job = self.retrain_job(&out);
        let c = ctx.clone();
        self.model_sets.retrain = Some(Retrain::start(job, out, move || {
            c.request_repaint();
        }));
        self.model_sets.window_open = true;
        let unsaved =
            self.pending.len() + usize::from(self.open.editor.as_ref().is_some_and(|e| e.dirty));
        if unsaved > 0 {
            self.tell(format!(
                "retraining from the saved annotations ({unsaved} frame(s) with unsaved edits left out)"
            ));
        } else {
            self.tell("retraining from the saved annotations...");
        }
    }

    /// Takes a finished retrain's result.
    pub(super) fn poll_retrain(&mut self, ctx: &egui::Context) {
        let Some(rt) = &self.model_sets.retrain else {
            return;
        };
        ctx.request_repaint_after(std::time::Duration::from_millis(200));
        let Some(result) = rt.poll() else {
            return;
        };
        let out = rt.out.clone();
        self.model_sets.retrain = None;
        match result {
            Ok(r) => {
                self.tell_background(format!(
                    "new models in {}: compare them in the Models window, switch with Ctrl+Shift+R",
                    out.display()
                ));
                self.model_sets.candidate = Some(r);
                self.model_sets.window_open = true;
            }
            Err(e) => self.tell_error(format!("retrain: {e}")),
        }
    }

    /// Switches to the new set, unless it was trained on too few frames to be measured
    /// (none held out): then it stays the candidate and the notice says how many frames it
    /// needs. A new set whose held-out support accuracy is below the set in use's is taken
    /// with a warning (both on the new set's held-out frames after a retrain in the viewer,
    /// else each on its own).
    fn switch_models(&mut self, ctx: &egui::Context) {
        use support_graph::learn::ModelKind;
        let Some(c) = self.model_sets.candidate.take() else {
            return self.tell("no new models: retrain (Ctrl+R) or load a set first");
        };
        let record = c.set.headers.iter().find(|(k, _)| *k == ModelKind::Support);
        let training = record
            .and_then(|(_, h)| h.as_ref())
            .and_then(|h| h.training.clone());
        let held_out = c.set.held_out(ModelKind::Support);
        if held_out.is_none() || training.as_ref().is_some_and(|t| t.held_out_frames == 0) {
            let frames = training.as_ref().map_or(0, |t| t.frames);
            self.model_sets.candidate = Some(c);
            return self.tell_error(format!(
                "not switched: the new models were trained on {frames} frame(s) with none held out, so nothing measures them; \
                 they need at least {MIN_FRAMES_TO_MEASURE} frames with truth (every fifth is held out): verify more frames and retrain"
            ));
        }
        // On the new set's held-out frames where the retrain measured the set in use there,
        // else each set on its own held-out frames.
        let (before, frames) = match &c.in_use_on_same {
            Some(same) => (
                same.of(ModelKind::Support),
                format!("both on the new set's {} held-out frame(s)", same.frames),
            ),
            None => (
                self.model_sets
                    .current
                    .as_ref()
                    .and_then(|s| s.held_out(ModelKind::Support)),
                "each on its own held-out frames".to_owned(),
            ),
        };
        self.use_model_set(ctx, c.set);
        if let (Some(new), Some(old)) = (held_out, before)
            && new < old
        {
            self.tell_error(format!(
                "switched, but the new models' held-out support accuracy {new:.3} is below the previous set's {old:.3} \
                 ({frames}); Models > Load models... goes back"
            ));
        }
    }

    /// The status bar's line on the model set in use: its name and what its class model was
    /// trained on (generated rooms named so), or none without models.
    pub(super) fn models_in_use(&self) -> Option<String> {
        let set = self.model_sets.current.as_ref()?;
        let trained = set
            .trained_on(support_graph::learn::ModelKind::Classes)
            .map_or_else(String::new, |t| {
                if t.starts_with("synth:") {
                    format!(", trained on generated rooms ({t})")
                } else {
                    format!(", trained on {t}")
                }
            });
        Some(format!("models: {}{trained}", set.name))
    }

    /// Label regions' classes from the labels, or the classifier's, from now on: as a
    /// switch of model set, untouched frames are inferred again; edited and verified ones
    /// keep their annotations (Ctrl+I infers one again, edits held).
    pub(super) fn toggle_classes_from_labels(&mut self, ctx: &egui::Context) {
        use support_graph::regions::ClassCondition;
        if let Some(b) = &self.batch {
            b.cancel.store(true, Ordering::Relaxed);
        }
        self.worker.classes = match self.worker.classes {
            ClassCondition::Given => ClassCondition::Inferred,
            ClassCondition::Inferred => ClassCondition::Given,
        };
        let again: Vec<usize> = self
            .inferences
            .keys()
            .copied()
            .filter(|&i| self.untouched(i))
            .collect();
        for i in &again {
            self.inferences.remove(i);
            self.model_sets.inferred_with.remove(i);
        }
        let open = self.open.current.as_ref().map(|r| r.index);
        let reopened = open.filter(|&i| self.untouched(i));
        if let Some(i) = reopened {
            self.open.loading = None;
            self.request(ctx, i);
        }
        let what = match self.worker.classes {
            ClassCondition::Given => "classes from the dataset's labels",
            ClassCondition::Inferred => "classes from the classifier (its guesses)",
        };
        self.tell(if open.is_some() && reopened.is_none() {
            format!("{what}; this frame is edited: Ctrl+I infers it again, edits held")
        } else {
            what.to_owned()
        });
    }

    /// Infers with `set` from now on: the cached inference of every untouched frame is
    /// dropped and computed again (the open frame reopens from it); edited and verified
    /// frames keep their annotations and their inference.
    pub(super) fn use_model_set(&mut self, ctx: &egui::Context, set: ModelSet) {
        // A run by the old set stops; what it still sends is dropped by its set's name.
        if let Some(b) = &self.batch {
            b.cancel.store(true, Ordering::Relaxed);
        }
        let set = Arc::new(set);
        // The choice persists: the next run opens with this set (the shipped one: none).
        self.settings.models_dir =
            (set.name != "shipped").then(|| std::path::PathBuf::from(&set.name));
        self.worker.models = Some(Arc::clone(&set.models));
        self.worker.models_name = Some(set.name.clone());
        let name = set.name.clone();
        self.model_sets.current = Some(set);
        self.models_error = None;
        let again: Vec<usize> = self
            .inferences
            .keys()
            .copied()
            .filter(|&i| self.untouched(i))
            .collect();
        for i in &again {
            self.inferences.remove(i);
            self.model_sets.inferred_with.remove(i);
        }
        let open = self
            .open
            .current
            .as_ref()
            .map(|r| r.index)
            .filter(|&i| self.untouched(i));
        if let Some(i) = open {
            self.open.loading = None;
            self.request(ctx, i);
        }
        let rest: Vec<_> = again
            .iter()
            .copied()
            .filter(|&i| Some(i) != open)
            .map(|i| (i, self.region_request(i)))
            .collect();
        if !rest.is_empty() {
            let c = ctx.clone();
            self.batch = self.worker.infer_all(rest, move || c.request_repaint());
        }
        self.tell(format!(
            "inferring with {name}: {} frame(s) not edited inferred again; edited and verified frames kept",
            again.len()
        ));
    }

    /// A compact retrain progress bar for the menu bar.
    pub(super) fn retrain_progress(&mut self, ui: &mut egui::Ui) {
        let Some(rt) = &self.model_sets.retrain else {
            return;
        };
        let p = &rt.progress;
        ui.add(
            egui::ProgressBar::new(p.fraction())
                .desired_width(160.0)
                .text(format!("retraining: {}", p.stage())),
        );
        if ui.button("cancel retrain").clicked() {
            rt.cancel();
        }
    }

    /// The Models window: the set in use beside the new one, their held-out accuracy, the
    /// retrain's progress, and the switch.
    pub(super) fn models_window(&mut self, ctx: &egui::Context) {
        if !self.model_sets.window_open {
            return;
        }
        let mut open = true;
        let mut commands = Vec::new();
        let mut discard = false;
        egui::Window::new("Models")
            .open(&mut open)
            .pivot(egui::Align2::RIGHT_BOTTOM)
            .default_pos(ctx.content_rect().right_bottom() + egui::vec2(-300.0, -16.0))
            .show(ctx, |ui| {
                let current = self.model_sets.current.as_deref();
                let new = self.model_sets.candidate.as_ref().map(|c| &c.set);
                let same = self
                    .model_sets
                    .candidate
                    .as_ref()
                    .and_then(|c| c.in_use_on_same.as_ref());
                egui::Grid::new("models-grid").striped(true).show(ui, |ui| {
                    ui.label("held-out accuracy");
                    ui.strong("in use");
                    ui.strong("new");
                    if let Some(s) = same {
                        ui.strong(format!("in use, new's {} frames", s.frames));
                    }
                    ui.end_row();
                    for k in KINDS {
                        ui.label(k.name());
                        ui.label(percent(current.and_then(|s| s.held_out(k))));
                        ui.label(percent(new.and_then(|s| s.held_out(k))));
                        if let Some(s) = same {
                            ui.label(percent(s.of(k)));
                        }
                        ui.end_row();
                    }
                    ui.label("trained on");
                    ui.label(current.and_then(|s| s.trained_on(KINDS[0])).unwrap_or("-"));
                    ui.label(new.and_then(|s| s.trained_on(KINDS[0])).unwrap_or("-"));
                    ui.end_row();
                    ui.label("set");
                    ui.label(current.map_or("none", |s| s.name.as_str()));
                    ui.label(new.map_or("none yet", |s| s.name.as_str()));
                    ui.end_row();
                });
                if let Some(c) = &self.model_sets.candidate {
                    for line in &c.report {
                        ui.label(line);
                    }
                }
                ui.checkbox(
                    &mut self.model_sets.include_edited,
                    "also train on frames edited but not verified",
                );
                if let Some(rt) = &self.model_sets.retrain {
                    let p = &rt.progress;
                    ui.add(egui::ProgressBar::new(p.fraction()).text(p.stage()));
                    if ui.button("Cancel retrain").clicked() {
                        rt.cancel();
                    }
                }
                ui.horizontal(|ui| {
                    let idle = self.model_sets.retrain.is_none();
                    if ui
                        .add_enabled(idle, egui::Button::new("Retrain from annotations"))
                        .clicked()
                    {
                        commands.push(UiCommand::RetrainModels);
                    }
                    if ui.button("Load...").clicked() {
                        commands.push(UiCommand::LoadModels);
                    }
                    let has_new = self.model_sets.candidate.is_some();
                    if ui
                        .add_enabled(has_new, egui::Button::new("Switch to the new models"))
                        .clicked()
                    {
                        commands.push(UiCommand::SwitchModels);
                    }
                    if ui
                        .add_enabled(has_new, egui::Button::new("Keep the models in use"))
                        .clicked()
                    {
                        discard = true;
                    }
                });
                ui.colored_label(
                    Color32::GRAY,
                    "after a switch, frames not edited are inferred again; edited and verified ones are kept",
                );
            });
        if discard {
            self.model_sets.candidate = None;
        }
        self.model_sets.window_open = open;
        self.run_all(ctx, commands);
    }
}

impl ViewerApp {
    /// The job that trains every model from the annotation folder's saved annotations
    /// (verified ones, and edited ones where the Models window says so) with the dataset's
    /// own truth for the other frames ([`train_from_annotations`]), saves the set in `out`
    /// and loads it back.
    fn retrain_job(&self, out: &std::path::Path) -> TrainJob {
        let dataset = Arc::clone(&self.dataset);
        let folder = self.folder.clone();
        let out = out.to_path_buf();
        let opts = CollectOptions {
            include_edited: self.model_sets.include_edited,
        };
        let cfg = TrainConfig::new(dataset.describe(), KINDS.to_vec());
        // The set in use, measured on the new set's held-out frames when it is done.
        let in_use = self
            .model_sets
            .current
            .as_ref()
            .map(|s| Arc::clone(&s.models));
        Box::new(move |p: &RetrainProgress| {
            let progress = |t: Progress| match t {
                Progress::Frames { done, total } => {
                    // One more step for the fit.
                    p.total.store(total + 1, Ordering::Relaxed);
                    p.done.store(done, Ordering::Relaxed);
                    p.set_stage(format!("reading frames {done}/{total}"));
                }
                Progress::Fitting => p.set_stage("fitting the models"),
                Progress::Done => {
                    p.done
                        .store(p.total.load(Ordering::Relaxed), Ordering::Relaxed);
                    p.set_stage("saving");
                }
            };
            p.set_stage("reading the annotations");
            let t =
                train_from_annotations(dataset.as_ref(), &folder, opts, &cfg, &progress, &p.cancel)
                    .map_err(|e| e.to_string())?;
            t.save_all(&out)
                .map_err(|e| format!("saving the models: {e}"))?;
            let set = ModelSet::load(&out)?;
            let r = &t.report;
            let mut report = vec![format!(
                "trained on {} frame(s): {} verified, {} edited, {} with the dataset's truth; {} skipped; {:.1} s reading, {:.1} s fitting",
                r.frames(),
                r.verified.len(),
                r.edited.len(),
                r.dataset.len(),
                r.skipped.len(),
                t.samples_seconds,
                t.fit_seconds
            )];
            if !r.not_verified.is_empty() {
                report.push(format!(
                    "{} frame(s) edited but not verified were not taken as annotated",
                    r.not_verified.len()
                ));
            }
            report.extend(r.warnings.iter().map(|w| format!("skipped: {w}")));
            let in_use_on_same = in_use.filter(|_| !t.held_out.is_empty()).map(|m| {
                p.set_stage("measuring the set in use on the same frames");
                SameFrames {
                    frames: t.held_out.len(),
                    accuracy: held_out_accuracy(&m, &t.held_out),
                }
            });
            Ok(Retrained {
                set,
                report,
                in_use_on_same,
            })
        })
    }
}
