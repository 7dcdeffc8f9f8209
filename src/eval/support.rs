//! Support accuracy: correct supports divided by the number of ground-truth supported
//! objects, without support type (right supporter) and with it (right supporter and type).

use serde::{Deserialize, Serialize};

use crate::regions::truth::RegionSupporter;

/// Counts over one or more frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SupportScore {
    /// Ground-truth objects with a supporter (the floor and unannotated regions excluded).
    pub objects: usize,
    /// Right supporter.
    pub correct: usize,
    /// Right supporter and type.
    pub correct_with_type: usize,
}

impl SupportScore {
    #[must_use]
    pub fn accuracy(&self) -> f64 {
        if self.objects == 0 {
            0.0
        } else {
            self.correct as f64 / self.objects as f64
        }
    }

    #[must_use]
    pub fn accuracy_with_type(&self) -> f64 {
        if self.objects == 0 {
            0.0
        } else {
            self.correct_with_type as f64 / self.objects as f64
        }
    }

    pub fn add(&mut self, o: SupportScore) {
        self.objects += o.objects;
        self.correct += o.correct;
        self.correct_with_type += o.correct_with_type;
    }
}

/// Whether a predicted supporter is right, and right with its type. A hidden supporter
/// compares as NYUv2 encodes it (supporting id 0): any hidden prediction matches a hidden
/// truth.
#[must_use]
pub fn judge(pred: RegionSupporter, truth: RegionSupporter) -> (bool, bool) {
    match (pred, truth) {
        (
            RegionSupporter::Region {
                region: a,
                support_type: s,
            },
            RegionSupporter::Region {
                region: b,
                support_type: t,
            },
        ) if a == b => (true, s == t),
        (
            RegionSupporter::Hidden { support_type: s },
            RegionSupporter::Hidden { support_type: t },
        ) => (true, s == t),
        _ => (false, false),
    }
}

/// Scores one frame whose predictions and truth are over the same regions.
#[must_use]
pub fn score_frame(pred: &[RegionSupporter], truth: &[RegionSupporter]) -> SupportScore {
    let mut s = SupportScore::default();
    for (i, t) in truth.iter().enumerate() {
        if matches!(t, RegionSupporter::Floor | RegionSupporter::Unknown) {
            continue;
        }
        s.objects += 1;
        let (a, b) = judge(pred.get(i).copied().unwrap_or(RegionSupporter::Unknown), *t);
        s.correct += usize::from(a);
        s.correct_with_type += usize::from(b);
    }
    s
}
