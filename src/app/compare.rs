//! Compare mode: the inferred graph over the ground truth, its edges judged right, wrong or
//! missing, and the frame's figures (support accuracy, the paper's Cheeger, Spectral and
//! Naive measures) written over the graph view.

use egui::Color32;
use support_graph::eval::compare::{
    CompareConfig, Comparison, EdgeJudgements, compare, judge_edges,
};
use support_graph::graph::SceneGraph;

/// What compare mode shows for one frame.
struct CompareCache {
    /// (frame, a dropped reference or the dataset's own).
    key: (usize, bool),
    comparison: Comparison,
    judged: EdgeJudgements,
}

/// Compare mode's state: the figures and edge judgements of the frame shown, kept for
/// (frame, dropped reference or not), since eigenvalues are not worth recomputing on every
/// repaint.
#[derive(Default)]
pub struct CompareMode {
    cache: Option<CompareCache>,
}

impl CompareMode {
    /// Forgets the figures (another frame, another reference).
    pub fn clear(&mut self) {
        self.cache = None;
    }

    /// The comparison of `inferred` with `truth` and its edges judged, computed once per
    /// `key`.
    pub fn figures(
        &mut self,
        key: (usize, bool),
        inferred: &SceneGraph,
        truth: &SceneGraph,
    ) -> (&Comparison, &EdgeJudgements) {
        let c = match self.cache.take() {
            Some(c) if c.key == key => c,
            _ => {
                let cfg = CompareConfig::default();
                CompareCache {
                    key,
                    comparison: compare(inferred, truth, &cfg),
                    judged: judge_edges(inferred, truth, &cfg),
                }
            }
        };
        let c = self.cache.insert(c);
        (&c.comparison, &c.judged)
    }
}

/// The frame's figures in the top right corner of the graph view's `rect`.
pub fn overlay(ui: &egui::Ui, rect: egui::Rect, c: &Comparison) {
    let text = format!(
        "inferred vs ground truth: support {:.1}% ({:.1}% with type)\nCheeger {:.3}  Spectral {:.3}  Naive {:.3}\ngreen right, red wrong, dashed yellow missing",
        100.0 * c.support.accuracy(),
        100.0 * c.support.accuracy_with_type(),
        c.cheeger,
        c.spectral,
        c.naive
    );
    ui.painter().text(
        rect.right_top() + egui::vec2(-8.0, 8.0),
        egui::Align2::RIGHT_TOP,
        text,
        egui::FontId::monospace(11.0),
        Color32::WHITE,
    );
}
