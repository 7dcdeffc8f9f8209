//! The support problem of one frame in the form the integer program needs: per region, its
//! candidate classes with their unary cost, and its support options (a supporter region and
//! type, a hidden supporter, or "is the floor") with their costs, including the class-pair
//! cost of every combination of the two regions' classes.

use serde::{Deserialize, Serialize};

use crate::frame::support::SupportType;

/// Who supports a region under one option.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum OptionSupporter {
    /// The region is the floor (it needs no support); only with the floor class.
    Floor,
    /// A hidden supporter, from below or behind.
    Hidden { support_type: SupportType },
    /// Region `region` (index into the problem's regions), from below or behind.
    Region {
        region: usize,
        support_type: SupportType,
    },
}

/// One support option S_i, ST_i of a region.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SupportOption {
    pub supporter: OptionSupporter,
    /// The cost that does not depend on classes: E_SP, alpha_dist C_dist and, for a hidden
    /// supporter, alpha_SPC k_hidden.
    pub cost: f64,
    /// The class-pair cost alpha_C C_C by [class index of this region][class index of the
    /// supporter] (one column for a hidden supporter, none for the floor); infinite where
    /// the combination is impossible.
    pub pair_cost: Vec<Vec<f64>>,
}

/// One region's part of the problem.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProblemRegion {
    /// Candidate classes (working class ids) and E_C for each.
    pub classes: Vec<(u16, f64)>,
    pub options: Vec<SupportOption>,
}

/// The whole problem of a frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SupportProblem {
    pub regions: Vec<ProblemRegion>,
    /// The floor's working class id.
    pub floor_class: u16,
}

/// A discrete answer: per region, the index of its option and of its class.
pub type Assignment = Vec<(usize, usize)>;

/// The energy of an answer split into its terms.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyTerms {
    /// Class-independent option costs (E_SP + alpha_dist C_dist + hidden costs).
    pub support: f64,
    /// E_C.
    pub class: f64,
    /// alpha_C C_C.
    pub class_pair: f64,
}

impl EnergyTerms {
    #[must_use]
    pub fn total(&self) -> f64 {
        self.support + self.class + self.class_pair
    }
}

impl SupportProblem {
    /// Whether class index `c` of region `i` is the floor class.
    #[must_use]
    pub fn is_floor_class(&self, i: usize, c: usize) -> bool {
        self.regions[i]
            .classes
            .get(c)
            .is_some_and(|x| x.0 == self.floor_class)
    }

    /// The energy of an answer, or `None` if it breaks a constraint (the floor option
    /// without the floor class or the other way round, an impossible class pair, an index
    /// out of range).
    #[must_use]
    pub fn energy(&self, a: &Assignment) -> Option<EnergyTerms> {
        if a.len() != self.regions.len() {
            return None;
        }
        let mut e = EnergyTerms::default();
        for (i, &(o, c)) in a.iter().enumerate() {
            let r = &self.regions[i];
            let opt = r.options.get(o)?;
            let (_, class_cost) = r.classes.get(c)?;
            e.support += opt.cost;
            e.class += class_cost;
            let floor = self.is_floor_class(i, c);
            let pair = match opt.supporter {
                OptionSupporter::Floor => {
                    if !floor {
                        return None;
                    }
                    0.0
                }
                OptionSupporter::Hidden { .. } => *opt.pair_cost.get(c)?.first()?,
                OptionSupporter::Region { region, .. } => {
                    let cj = a.get(region)?.1;
                    *opt.pair_cost.get(c)?.get(cj)?
                }
            };
            if floor && !matches!(opt.supporter, OptionSupporter::Floor) {
                return None;
            }
            if !pair.is_finite() {
                return None;
            }
            e.class_pair += pair;
        }
        Some(e)
    }

    /// The best answer by enumerating every combination: for tests and tiny problems only
    /// (the count of combinations is the product over regions of options x classes).
    #[must_use]
    pub fn brute_force(&self) -> Option<(Assignment, f64)> {
        let sizes: Vec<usize> = self
            .regions
            .iter()
            .map(|r| r.options.len() * r.classes.len())
            .collect();
        if sizes.contains(&0) {
            return None;
        }
        let mut idx = vec![0usize; sizes.len()];
        let mut best: Option<(Assignment, f64)> = None;
        loop {
            let a: Assignment = idx
                .iter()
                .zip(&self.regions)
                .map(|(&k, r)| (k / r.classes.len(), k % r.classes.len()))
                .collect();
            if let Some(e) = self.energy(&a) {
                let t = e.total();
                if best.as_ref().is_none_or(|b| t < b.1) {
                    best = Some((a, t));
                }
            }
            // Next combination.
            let mut k = 0;
            loop {
                if k == idx.len() {
                    return best;
                }
                idx[k] += 1;
                if idx[k] < sizes[k] {
                    break;
                }
                idx[k] = 0;
                k += 1;
            }
        }
    }
}
