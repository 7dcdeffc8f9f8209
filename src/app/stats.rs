//! Annotation statistics the viewer records into `status.json` (issue 19): per frame, the
//! objects corrected (supporter, support type, class; drawn, deleted) against the annotation
//! inference gave it ([`AnnotationStats::corrections`]), and the seconds the frame was open
//! until it was marked verified.

use std::collections::BTreeMap;
use std::time::Instant;

use support_graph::annotate::Annotation;
use support_graph::annotate::store::AnnotationStats;

use super::ViewerApp;
use super::worker::FrameResult;

/// Seconds each frame has been open in this session, and the seconds at which frames were
/// marked verified.
#[derive(Debug, Default)]
pub struct AnnotationClock {
    open: Option<(usize, Instant)>,
    spent: BTreeMap<usize, f64>,
    verified_after: BTreeMap<usize, f64>,
}

impl AnnotationClock {
    /// Frame `index` opens (the one open before stops counting).
    pub fn open(&mut self, index: usize) {
        if self.open.is_some_and(|(i, _)| i == index) {
            return;
        }
        self.close();
        self.open = Some((index, Instant::now()));
    }

    /// The open frame stops counting.
    pub fn close(&mut self) {
        if let Some((i, t)) = self.open.take() {
            *self.spent.entry(i).or_default() += t.elapsed().as_secs_f64();
        }
    }

    /// Seconds frame `index` has been open in this session, up to now.
    pub fn seconds(&self, index: usize) -> f64 {
        let running = match self.open {
            Some((i, t)) if i == index => t.elapsed().as_secs_f64(),
            _ => 0.0,
        };
        self.spent.get(&index).copied().unwrap_or(0.0) + running
    }

    /// Frame `index` was marked verified (or not) now.
    pub fn verified(&mut self, index: usize, verified: bool) {
        if verified {
            let s = self.seconds(index);
            self.verified_after.insert(index, s);
        } else {
            self.verified_after.remove(&index);
        }
    }

    /// The seconds open before frame `index` was marked verified in this session.
    pub fn verified_after(&self, index: usize) -> Option<f64> {
        self.verified_after.get(&index).copied()
    }
}

impl ViewerApp {
    /// The annotation inference gave frame `r` (or its ground truth without inference): what
    /// corrections are counted against.
    pub(super) fn initial_annotation(r: &FrameResult) -> Annotation {
        match &r.inference {
            Some(inf) => Annotation::from_inference(&r.frame, &r.base_regions, inf)
                .with_other_supporters(&r.truth_alternatives),
            None => Annotation::from_regions(&r.frame, &r.base_regions, &r.truth, &r.truth_colours)
                .with_other_supporters(&r.truth_alternatives),
        }
    }

    /// The statistics saved with annotation `a` of frame `r`: its corrections, and where it
    /// is verified, the seconds it was open until then: those recorded when it was verified
    /// in an earlier session (kept while it stays verified), else this session's.
    pub(super) fn frame_stats(&self, a: &Annotation, r: &FrameResult) -> AnnotationStats {
        let mut stats = AnnotationStats::corrections(&Self::initial_annotation(r), a);
        if a.provenance.verified {
            let earlier = self
                .folder
                .records()
                .ok()
                .and_then(|all| all.get(&a.frame.name).cloned())
                .filter(|rec| rec.status == support_graph::annotate::store::FrameStatus::Verified)
                .and_then(|rec| rec.stats)
                .and_then(|s| s.seconds_to_verified);
            stats.seconds_to_verified = earlier.or_else(|| {
                Some(
                    self.clock
                        .verified_after(r.index)
                        .unwrap_or_else(|| self.clock.seconds(r.index)),
                )
            });
        }
        stats
    }
}
