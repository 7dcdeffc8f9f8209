//! Support accuracy: correct supports divided by the number of ground-truth supported
//! objects, without support type (right supporter) and with it (right supporter and type).
//!
//! One definition everywhere (`infer`, `tune`, `benchmark`, `eval`, the tests): the
//! benchmark's, after the paper's count of objects (Table 2): only objects are counted; the
//! floor, walls and ceilings (the structure layer of the scene graph, supported by default)
//! are not. [`ACCURACY_DEFINITION`] names it wherever a figure is printed.

use serde::{Deserialize, Serialize};

use crate::regions::truth::RegionSupporter;

/// How support accuracy is counted, for every output line that prints it.
pub const ACCURACY_DEFINITION: &str = "objects only: floor, walls and ceilings not counted";

/// Whether a ground-truth class is counted by support accuracy: every class but the floor,
/// walls and ceilings (the vertices the scene graph does not make objects).
#[must_use]
pub fn counts_as_object(class: u16) -> bool {
    !matches!(
        crate::frame::classes::ClassList::builtin().working_name(class),
        "floor" | "wall" | "ceiling"
    )
}

/// Counts over one or more frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SupportScore {
    /// Ground-truth objects with a supporter (the floor, walls, ceilings and unannotated
    /// regions excluded).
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

/// Scores one frame whose predictions and truth are over the same regions; `classes` holds
/// each region's ground-truth class, and only objects are counted ([`counts_as_object`]).
#[must_use]
pub fn score_frame(
    pred: &[RegionSupporter],
    truth: &[RegionSupporter],
    classes: &[u16],
) -> SupportScore {
    let mut s = SupportScore::default();
    for (i, t) in truth.iter().enumerate() {
        if matches!(t, RegionSupporter::Floor | RegionSupporter::Unknown)
            || classes.get(i).is_none_or(|&c| !counts_as_object(c))
        {
            continue;
        }
        s.objects += 1;
        let (a, b) = judge(pred.get(i).copied().unwrap_or(RegionSupporter::Unknown), *t);
        s.correct += usize::from(a);
        s.correct_with_type += usize::from(b);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::classes::ClassList;
    use crate::frame::support::SupportType;

    #[test]
    fn walls_and_ceilings_are_not_counted() {
        let cl = ClassList::builtin();
        let id = |n: &str| cl.working_id(n).unwrap_or(0);
        let on = |region| RegionSupporter::Region {
            region,
            support_type: SupportType::Below,
        };
        let classes = [
            id("floor"),
            id("wall"),
            id("ceiling"),
            id("table"),
            id("chair"),
        ];
        let truth = [RegionSupporter::Floor, on(0), on(1), on(0), on(0)];
        // Walls and ceiling right, the table wrong, the chair right.
        let pred = [RegionSupporter::Floor, on(0), on(1), on(1), on(0)];
        let s = score_frame(&pred, &truth, &classes);
        assert_eq!((s.objects, s.correct), (2, 1));
        assert!((s.accuracy() - 0.5).abs() < 1e-12);
        assert!(!counts_as_object(id("wall")) && counts_as_object(id("door")));
    }
}
