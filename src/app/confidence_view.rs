//! What the model doubts, in the viewer (issue 19): each object's supporter confidence
//! ([`support_graph::support::confidence`]: the probability of the chosen supporter and type
//! under exp(-E), the other regions' answers held) as a ring around the object in the image
//! view and around its vertex in the graph view, red (unsure) to green (sure); a key that
//! jumps to the next least-confident object; the dataset panel in doubt order.

use std::collections::BTreeMap;

use egui::{Color32, Pos2, Rect, Stroke};
use support_graph::frame::FrameInfo;
use support_graph::graph::SceneGraph;
use support_graph::support::doubt::{DoubtMeasure, FrameDoubt, doubt_order, region_order};

use super::ViewerApp;
use super::worker::FrameResult;

/// How a frame's doubt is measured in the dataset panel: its least confident object.
pub const PANEL_DOUBT: DoubtMeasure = DoubtMeasure::Lowest;

/// Red at 0 through yellow at 0.5 to green at 1.
pub fn colour(p: f64) -> Color32 {
    let p = p.clamp(0.0, 1.0) as f32;
    let (r, g) = if p < 0.5 {
        (1.0, 2.0 * p)
    } else {
        (2.0 * (1.0 - p), 1.0)
    };
    Color32::from_rgb((r * 230.0) as u8, (g * 210.0) as u8, 40)
}

/// A confidence as a percentage.
pub fn percent(p: f64) -> String {
    format!("{:.0}%", 100.0 * p)
}

/// Rings around the shown regions' centres: `confidence[k]` for shown region `k`; `screen`
/// is where image pixel (0, 0) was drawn and a pixel's size.
pub fn image_rings(
    painter: &egui::Painter,
    r: &FrameResult,
    screen: (Pos2, f32),
    confidence: &[Option<f64>],
) {
    let (origin, scale) = screen;
    for (reg, c) in r.regions.iter().zip(confidence) {
        let Some(c) = *c else { continue };
        let centre = super::image_view::centre(reg, r.frame.width());
        let at = origin + centre.to_vec2() * scale;
        painter.circle_stroke(at, 13.0, Stroke::new(3.0, colour(c)));
    }
}

/// Rings (a thick outline) around the vertices of `g` as last drawn (`drawn[v]`), each
/// vertex's confidence found by its region through `of_region`.
pub fn graph_rings(
    painter: &egui::Painter,
    g: &SceneGraph,
    drawn: &[Rect],
    of_region: impl Fn(usize) -> Option<f64>,
) {
    for (v, rect) in g.vertices.iter().zip(drawn) {
        let Some(c) = v.region.and_then(&of_region) else {
            continue;
        };
        painter.rect_stroke(
            rect.expand(3.0),
            4.0,
            Stroke::new(3.0, colour(c)),
            egui::StrokeKind::Outside,
        );
    }
}

impl ViewerApp {
    /// The confidence of each shown region's supporter: from the frame's inference, through
    /// the object made of that one inferred region; `None` where the annotator set the
    /// supporter (held), for drawn or merged objects, and without an inference.
    pub(super) fn shown_confidence(&self) -> Vec<Option<f64>> {
        let (Some(r), Some(ed)) = (&self.open.current, &self.open.editor) else {
            return Vec::new();
        };
        let inferred = r.inference.as_ref();
        let again = ed.current_reinference();
        (0..r.regions.len())
            .map(|k| {
                let o = ed.annotation.objects.get(ed.object_of(k)?)?;
                if o.supporter_held {
                    return None;
                }
                // Inference again over the regions as they are now (Ctrl+I, or after an
                // edit): every object's own confidence.
                if let Some(again) = again {
                    let ri = again.regions.iter().find(|x| x.region == k)?;
                    return ri.confidence.map(|c| c.probability);
                }
                // Else the inference the frame loaded with, for objects still made of one
                // loaded region as it was: not a drawn, merged, cut or brushed one.
                let [b] = o.parts.as_slice() else {
                    return None;
                };
                if o.drawn_box.is_some() || !o.added.is_empty() || !o.removed.is_empty() {
                    return None;
                }
                let ri = inferred?.regions.iter().find(|x| x.region == *b)?;
                ri.confidence.map(|c| c.probability)
            })
            .collect()
    }

    /// Selects the next object in confidence order (least confident first, ties by
    /// region; [`region_order`]) after the selected one, starting over at the end; objects
    /// whose supporter the annotator set are passed over.
    pub(super) fn next_least_confident(&mut self) {
        let (Some(r), Some(ed)) = (&self.open.current, &self.open.editor) else {
            return;
        };
        let Some(inf) = &r.inference else {
            self.tell("no inference on this frame: no confidence");
            return;
        };
        let confidence = self.shown_confidence();
        // Over the regions as they are now where inference ran again since the last change,
        // else over the loaded regions, mapped to the objects they became.
        let order: Vec<usize> = match ed.current_reinference() {
            Some(again) => region_order(again),
            None => region_order(inf)
                .into_iter()
                .filter_map(|b| ed.region_of(ed.object_of_base(b)?))
                .collect(),
        }
        .into_iter()
        .filter(|&k| confidence.get(k).copied().flatten().is_some())
        .collect();
        if order.is_empty() {
            self.tell("no object with a confidence left (the annotator set every supporter)");
            return;
        }
        // On from the object J last selected; from any other selection (a click), the least
        // confident object first, not the next more confident one after the clicked.
        let next = match self
            .view
            .selected
            .filter(|&s| self.view.jumped_to == Some(s))
            .and_then(|s| order.iter().position(|&k| k == s))
        {
            Some(at) => order[(at + 1) % order.len()],
            None => order[0],
        };
        self.view.selected = Some(next);
        self.view.jumped_to = Some(next);
        if let Some(c) = confidence.get(next).copied().flatten() {
            let cl = support_graph::frame::classes::ClassList::builtin();
            let name = r
                .regions
                .get(next)
                .map_or("?", |x| cl.working_name(x.class));
            self.tell(format!(
                "{name} ({next}): supporter confidence {}",
                percent(c)
            ));
        }
    }

    /// The frames of the dataset panel: in dataset order, or with doubt order on, the
    /// inferred frames least confident first ([`doubt_order`], ties by index), then the
    /// frames not inferred yet in dataset order.
    pub(super) fn panel_frames(&self) -> Vec<FrameInfo> {
        let frames = self.dataset.frames();
        if !self.settings.doubt_order {
            return frames.to_vec();
        }
        let doubts: Vec<FrameDoubt> = self
            .inferences
            .iter()
            .map(|(&i, inf)| FrameDoubt::of(i, inf))
            .collect();
        let mut order = doubt_order(&doubts, PANEL_DOUBT);
        order.extend(
            frames
                .iter()
                .map(|f| f.index)
                .filter(|i| !self.inferences.contains_key(i)),
        );
        order
            .into_iter()
            .filter_map(|i| frames.get(i).cloned())
            .collect()
    }

    /// Each inferred frame's doubt as the dataset panel shows it (its least confident
    /// object), with doubt order on; none otherwise.
    pub(super) fn panel_doubts(&self) -> BTreeMap<usize, f64> {
        if !self.settings.doubt_order {
            return BTreeMap::new();
        }
        self.inferences
            .iter()
            .filter_map(|(&i, inf)| Some((i, FrameDoubt::of(i, inf).confidence(PANEL_DOUBT)?)))
            .collect()
    }
}
