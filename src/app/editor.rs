//! The annotation being edited on the open frame: every change goes through
//! [`Editor::edit`] (or undo and redo), which keeps the regions, graph and problems the views
//! show in step with the annotation.

use std::sync::Arc;
use std::time::Instant;

use support_graph::annotate::{Annotation, AnnotationProblem, Derived, Edit, EditError, PixelEdit};
use support_graph::graph::SceneGraph;
use support_graph::graph::build::GraphConfig;
use support_graph::regions::Region;
use support_graph::support::energy::FrameInference;

use super::worker::FrameResult;

/// How many edits undo remembers.
const UNDO_DEPTH: usize = 500;

pub struct Editor {
    pub index: usize,
    pub annotation: Annotation,
    undo: Vec<Annotation>,
    redo: Vec<Annotation>,
    pub derived: Derived,
    pub graph: SceneGraph,
    pub problems: Vec<AnnotationProblem>,
    /// Changed since the last save.
    pub dirty: bool,
    /// Changed since the last autosave.
    pub since_autosave: bool,
    pub last_change: Instant,
    /// Counts changes, so that a late re-inference can tell it is stale.
    pub generation: u64,
    /// How long the last edit took to show (derive, graph), milliseconds.
    pub edit_ms: f64,
    /// Why the frame's saved annotation was not attached (it was made on other regions):
    /// saving and autosaving this frame are refused, so that the file stays as it is.
    pub refused: Option<String>,
    /// The last inference again over the derived regions, with the generation it was taken
    /// at: its confidences are the rings' while nothing changed since.
    pub reinferred: Option<(u64, FrameInference)>,
}

impl Editor {
    /// An editor on `annotation`; it fills the views of `r` at once.
    pub fn new(annotation: Annotation, r: &mut FrameResult, dirty: bool) -> Self {
        let mut e = Self {
            index: r.index,
            annotation,
            undo: Vec::new(),
            redo: Vec::new(),
            derived: Derived::default(),
            graph: SceneGraph {
                frame: support_graph::graph::model::FrameRef::default(),
                scene_type: String::new(),
                vertices: Vec::new(),
                supports: Vec::new(),
                other_supports: Vec::new(),
                relations: Vec::new(),
                provenance: support_graph::graph::model::Provenance::default(),
            },
            problems: Vec::new(),
            dirty,
            since_autosave: dirty,
            last_change: Instant::now(),
            generation: 0,
            edit_ms: 0.0,
            refused: None,
            reinferred: None,
        };
        e.refresh(r);
        e
    }

    /// Recomputes what the views show from the annotation.
    pub fn refresh(&mut self, r: &mut FrameResult) {
        let t = Instant::now();
        self.derived = self
            .annotation
            .derive(&r.frame, &r.analysis, &r.base_regions);
        self.graph = self
            .annotation
            .graph(&r.analysis, &self.derived, &GraphConfig::default());
        self.problems = self.annotation.problems();
        let supporters = self.annotation.region_supporters(&self.derived);
        r.show(
            self.derived.regions.clone(),
            supporters,
            Some(self.graph.clone()),
        );
        self.edit_ms = t.elapsed().as_secs_f64() * 1000.0;
    }

    fn changed(&mut self, r: &mut FrameResult) {
        self.dirty = true;
        self.since_autosave = true;
        self.last_change = Instant::now();
        self.generation += 1;
        self.refresh(r);
    }

    /// Applies one edit, undoably; on an error nothing changes.
    pub fn edit(&mut self, edit: &Edit, r: &mut FrameResult) -> Result<(), EditError> {
        let before = self.annotation.clone();
        self.annotation.apply(edit)?;
        if self.annotation == before {
            return Ok(());
        }
        self.push_undo(before);
        self.changed(r);
        Ok(())
    }

    /// Applies a cut or a brush stroke over the frame's regions, undoably; on an error
    /// nothing changes. Returns the new object of a split.
    pub fn pixel_edit(
        &mut self,
        edit: &PixelEdit,
        r: &mut FrameResult,
    ) -> Result<Option<usize>, EditError> {
        let before = self.annotation.clone();
        let made = self.annotation.apply_pixel_edit(
            edit,
            &r.base_regions,
            r.frame.width(),
            r.frame.height(),
        )?;
        if self.annotation != before {
            self.push_undo(before);
            self.changed(r);
        }
        Ok(made)
    }

    fn push_undo(&mut self, before: Annotation) {
        self.undo.push(before);
        if self.undo.len() > UNDO_DEPTH {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    pub fn undo(&mut self, r: &mut FrameResult) -> bool {
        let Some(a) = self.undo.pop() else {
            return false;
        };
        self.redo.push(std::mem::replace(&mut self.annotation, a));
        self.changed(r);
        true
    }

    pub fn redo(&mut self, r: &mut FrameResult) -> bool {
        let Some(a) = self.redo.pop() else {
            return false;
        };
        self.undo.push(std::mem::replace(&mut self.annotation, a));
        self.changed(r);
        true
    }

    /// Takes a re-inference's answer for everything not held: one undoable step, or, with
    /// `joins_last_edit` (inference after every edit), part of the last edit's step, so that
    /// one undo takes back the edit and what inference changed with it. `models` names the
    /// model set that inferred it (the provenance records it).
    pub fn take_inference(
        &mut self,
        inference: &FrameInference,
        r: &mut FrameResult,
        joins_last_edit: bool,
        models: Option<String>,
    ) {
        let before = self.annotation.clone();
        self.annotation
            .update_from_inference(&self.derived, inference, r.frame.scene_type);
        if models.is_some() {
            self.annotation.provenance.models = models;
        }
        if self.annotation != before {
            if !joins_last_edit || self.undo.is_empty() {
                self.push_undo(before);
            }
            self.changed(r);
        }
        self.reinferred = Some((self.generation, inference.clone()));
    }

    /// The inference again over the derived regions as they are now, if one was taken since
    /// the last change.
    #[must_use]
    pub fn current_reinference(&self) -> Option<&FrameInference> {
        self.reinferred
            .as_ref()
            .filter(|(g, _)| *g == self.generation)
            .map(|(_, i)| i)
    }

    /// The derived regions as inference sees them under `classes`: with classes inferred,
    /// label regions lose their class and its score, except where the annotator set the
    /// class (held). Shared with the worker.
    pub fn regions_for_inference(
        &self,
        classes: support_graph::regions::ClassCondition,
    ) -> Arc<Vec<Region>> {
        let mut regions = self.derived.regions.clone();
        if classes == support_graph::regions::ClassCondition::Inferred {
            for (k, r) in regions.iter_mut().enumerate() {
                let held = self
                    .derived
                    .object_of
                    .get(k)
                    .and_then(|&o| self.annotation.objects.get(o))
                    .is_some_and(|o| o.class_held);
                if !held && r.source == support_graph::regions::RegionSource::Labels {
                    r.class = 0;
                    r.class_probs.iter_mut().for_each(|p| *p = 0.0);
                }
            }
        }
        Arc::new(regions)
    }

    /// The object shown as region `region`.
    pub fn object_of(&self, region: usize) -> Option<usize> {
        self.derived.object_of.get(region).copied()
    }

    /// The region that shows object `object`.
    pub fn region_of(&self, object: usize) -> Option<usize> {
        self.derived.region_of.get(object).copied().flatten()
    }

    /// The object made of base region `base` (where inference named it), if any.
    pub fn object_of_base(&self, base: usize) -> Option<usize> {
        self.annotation
            .live_objects()
            .find(|(_, o)| o.parts.contains(&base))
            .map(|(k, _)| k)
    }
}
