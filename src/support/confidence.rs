//! What the model doubts: per region, a confidence for its chosen supporter and support type,
//! and per frame, a doubt that orders frames for annotation (least confident first).
//!
//! The confidence reads the energy of the paper's Section 4 (equation `eq:energy`,
//! E(S, ST, C) = E_SP + E_C + E_PC, NOTES 2) as a Gibbs distribution P(S, ST, C) ∝ exp(-E):
//! a region's confidence is the conditional probability of its chosen option (S_i, ST_i)
//! given every other region's answer, its own class C_i marginalised:
//!
//! P(o_i | rest) = sum_c exp(-E(o_i, c | rest)) / sum_{o, c} exp(-E(o, c | rest)),
//!
//! over the options the problem keeps for the region (the hidden supporter, the floor and the
//! cheapest region supporters). Answers that break a constraint (the floor option without the
//! floor class, an impossible class pair for a region it supports) have probability 0. The
//! margin is the energy of the best other option minus that of the chosen answer (negative
//! where rounding left a cheaper one). Both need the support problem; the nearest-surface
//! baseline has none and gets no confidence.

use serde::{Deserialize, Serialize};

use super::energy::FrameInference;
use super::problem::{Assignment, SupportProblem};

/// The confidence of one region's chosen supporter and support type.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SupporterConfidence {
    /// P(S_i, ST_i = the chosen | every other region's answer) under exp(-E), in [0, 1].
    pub probability: f64,
    /// Energy of the best other option of the region (any class) minus the chosen answer's;
    /// infinite when the region has no other possible option.
    pub margin: f64,
}

/// Every region's [`SupporterConfidence`] under `assignment` (`None` for all when the
/// assignment itself breaks a constraint, as the fallback after a failed solve may).
#[must_use]
pub fn supporter_confidence(
    problem: &SupportProblem,
    assignment: &Assignment,
) -> Vec<Option<SupporterConfidence>> {
    let n = problem.regions.len();
    let Some(chosen) = problem.energy(assignment).map(|e| e.total()) else {
        return vec![None; n];
    };
    let mut trial = assignment.clone();
    (0..n)
        .map(|i| {
            let (o_chosen, _) = assignment[i];
            let r = &problem.regions[i];
            // Energies of every (option, class) of region i, the others held.
            let mut energies: Vec<(usize, f64)> = Vec::new();
            for o in 0..r.options.len() {
                for c in 0..r.classes.len() {
                    trial[i] = (o, c);
                    if let Some(e) = problem.energy(&trial) {
                        energies.push((o, e.total()));
                    }
                }
            }
            trial[i] = assignment[i];
            let lowest = energies.iter().map(|x| x.1).fold(chosen, f64::min);
            let (mut own, mut all) = (0.0, 0.0);
            let mut best_other = f64::INFINITY;
            for &(o, e) in &energies {
                let w = (lowest - e).exp();
                all += w;
                if o == o_chosen {
                    own += w;
                } else {
                    best_other = best_other.min(e);
                }
            }
            let probability = if all > 0.0 { own / all } else { 0.0 };
            Some(SupporterConfidence {
                probability: probability.clamp(0.0, 1.0),
                margin: best_other - chosen,
            })
        })
        .collect()
}

/// How a frame's doubt sums up its regions' confidences.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum DoubtMeasure {
    /// The lowest confidence of any region (the frame's weakest supporter).
    #[default]
    Lowest,
    /// The mean confidence of its regions.
    Mean,
    /// The expected number of wrong supporters, sum_i (1 - confidence_i): the corrections
    /// the model expects an annotator to make.
    ExpectedWrong,
}

/// A frame's doubt: what its regions' confidences say.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameDoubt {
    /// The frame's position in its dataset.
    pub index: usize,
    /// Regions with a confidence.
    pub objects: usize,
    /// The lowest and the mean confidence (`None` without any region with a confidence).
    pub lowest: Option<f64>,
    pub mean: Option<f64>,
    /// sum_i (1 - confidence_i).
    pub expected_wrong: f64,
}

impl FrameDoubt {
    /// The doubt of frame `index` from its inference.
    #[must_use]
    pub fn of(index: usize, inference: &FrameInference) -> Self {
        let c: Vec<f64> = inference
            .regions
            .iter()
            .filter_map(|r| r.confidence.map(|c| c.probability))
            .collect();
        let lowest = c.iter().copied().reduce(f64::min);
        let mean = (!c.is_empty()).then(|| c.iter().sum::<f64>() / c.len() as f64);
        Self {
            index,
            objects: c.len(),
            lowest,
            mean,
            expected_wrong: c.iter().map(|p| 1.0 - p).sum(),
        }
    }

    /// The frame's confidence under `measure` (higher: surer), `None` without any region
    /// with a confidence. For [`DoubtMeasure::ExpectedWrong`] it is minus the expected count.
    #[must_use]
    pub fn confidence(&self, measure: DoubtMeasure) -> Option<f64> {
        match measure {
            DoubtMeasure::Lowest => self.lowest,
            DoubtMeasure::Mean => self.mean,
            DoubtMeasure::ExpectedWrong => (self.objects > 0).then_some(-self.expected_wrong),
        }
    }
}

/// Frame indices in doubt order: least confident first under `measure`, ties by frame index;
/// frames without any confidence (no regions, or a method without a support problem) last,
/// by index. The same doubts give the same order whatever their order in the slice.
#[must_use]
pub fn doubt_order(doubts: &[FrameDoubt], measure: DoubtMeasure) -> Vec<usize> {
    let mut keyed: Vec<(Option<f64>, usize)> = doubts
        .iter()
        .map(|d| (d.confidence(measure), d.index))
        .collect();
    keyed.sort_by(|a, b| match (a.0, b.0) {
        (Some(x), Some(y)) => x.total_cmp(&y).then(a.1.cmp(&b.1)),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => a.1.cmp(&b.1),
    });
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// The regions of an inference in confidence order: least confident first, ties by region
/// id; regions without a confidence last (what "jump to the least-confident object" walks).
#[must_use]
pub fn region_order(inference: &FrameInference) -> Vec<usize> {
    let doubts: Vec<FrameDoubt> = inference
        .regions
        .iter()
        .map(|r| FrameDoubt {
            index: r.region,
            objects: usize::from(r.confidence.is_some()),
            lowest: r.confidence.map(|c| c.probability),
            mean: r.confidence.map(|c| c.probability),
            expected_wrong: r.confidence.map_or(0.0, |c| 1.0 - c.probability),
        })
        .collect();
    doubt_order(&doubts, DoubtMeasure::Lowest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::support::SupportType;
    use crate::support::problem::{OptionSupporter, ProblemRegion, SupportOption};

    fn option(supporter: OptionSupporter, cost: f64, pair: Vec<Vec<f64>>) -> SupportOption {
        SupportOption {
            supporter,
            cost,
            pair_cost: pair,
        }
    }

    /// Two regions: the floor (class 1) and a box (class 2) that the floor supports (cost 0)
    /// or a hidden supporter does (cost `hidden`).
    fn problem(hidden: f64) -> SupportProblem {
        let below = SupportType::Below;
        SupportProblem {
            regions: vec![
                ProblemRegion {
                    classes: vec![(1, 0.0)],
                    options: vec![option(OptionSupporter::Floor, 0.0, Vec::new())],
                },
                ProblemRegion {
                    classes: vec![(2, 0.0)],
                    options: vec![
                        option(
                            OptionSupporter::Region {
                                region: 0,
                                support_type: below,
                            },
                            0.0,
                            vec![vec![0.0]],
                        ),
                        option(
                            OptionSupporter::Hidden {
                                support_type: below,
                            },
                            hidden,
                            vec![vec![0.0]],
                        ),
                    ],
                },
            ],
            floor_class: 1,
        }
    }

    #[test]
    fn confidence_is_the_conditional_gibbs_probability() {
        let p = problem(1.0);
        let c = supporter_confidence(&p, &vec![(0, 0), (0, 0)]);
        let floor = c[0].expect("floor");
        assert!((floor.probability - 1.0).abs() < 1e-12);
        assert!(floor.margin.is_infinite());
        let b = c[1].expect("box");
        let want = 1.0 / (1.0 + (-1.0f64).exp());
        assert!((b.probability - want).abs() < 1e-12, "{b:?}");
        assert!((b.margin - 1.0).abs() < 1e-12);
        // The worse answer: the hidden supporter chosen, negative margin, low confidence.
        let w = supporter_confidence(&p, &vec![(0, 0), (1, 0)])[1].expect("box");
        assert!((w.probability - (1.0 - want)).abs() < 1e-12);
        assert!((w.margin + 1.0).abs() < 1e-12);
        // A wider margin, a higher confidence.
        let sure = supporter_confidence(&problem(5.0), &vec![(0, 0), (0, 0)])[1].expect("box");
        assert!(sure.probability > b.probability);
    }

    #[test]
    fn an_invalid_assignment_has_no_confidence() {
        // The box on the floor option without the floor class.
        let p = problem(1.0);
        let c = supporter_confidence(&p, &vec![(0, 0), (5, 0)]);
        assert!(c.iter().all(Option::is_none));
    }

    fn doubt(index: usize, lowest: Option<f64>) -> FrameDoubt {
        FrameDoubt {
            index,
            objects: usize::from(lowest.is_some()),
            lowest,
            mean: lowest,
            expected_wrong: lowest.map_or(0.0, |l| 1.0 - l),
        }
    }

    #[test]
    fn doubt_order_is_least_confident_first_ties_by_index_whatever_the_input_order() {
        let d = vec![
            doubt(4, Some(0.9)),
            doubt(2, None),
            doubt(7, Some(0.3)),
            doubt(1, Some(0.9)),
            doubt(0, None),
            doubt(3, Some(0.3)),
        ];
        let want = vec![3, 7, 1, 4, 0, 2];
        assert_eq!(doubt_order(&d, DoubtMeasure::Lowest), want);
        let mut reversed = d.clone();
        reversed.reverse();
        assert_eq!(doubt_order(&reversed, DoubtMeasure::Lowest), want);
        assert_eq!(doubt_order(&d, DoubtMeasure::ExpectedWrong), want);
    }
}
