//! What the model doubts of a region: a confidence for its chosen supporter and support type
//! (the doubt order of frames and regions built on it: [`super::doubt`]).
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
}
