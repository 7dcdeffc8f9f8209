//! What inference reads of a frame ([`InferenceInput`]) and what it answers, per region and
//! per frame: the supporter, support type, class and colour with their shares of the energy
//! (the paper's equation `eq:energy`), the scene type, the solver's figures and flags.

use serde::{Deserialize, Serialize};

use crate::frame::Frame;
use crate::geometry::FrameAnalysis;
use crate::regions::truth::RegionSupporter;
use crate::regions::{ClassCondition, Region};

use super::Method;
use super::confidence::SupporterConfidence;
use super::lp::{LpStats, Optimality};

/// What inference reads of a frame.
pub struct InferenceInput<'a> {
    pub frame: &'a Frame,
    pub analysis: &'a FrameAnalysis,
    pub regions: &'a [Region],
    /// Whether label regions' classes (the truth) are read as P_C (`Given`, an oracle) or
    /// inferred by the class classifier (`Inferred`, the paper's protocol); detection
    /// regions and classes set by hand keep their scores either way
    /// ([`Region::class_scores_under`]).
    pub classes: ClassCondition,
    /// The scene classifier's D_SC when already known (the GUI runs inference again on
    /// every edit, and the image has not changed); `None` computes it.
    pub scene: Option<&'a [f64]>,
}

/// The answer for one region with its share of the energy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegionInference {
    pub region: usize,
    pub class: u16,
    pub class_name: String,
    pub supporter: RegionSupporter,
    /// -log D_SP of the chosen supporter and type (0 for the floor).
    pub e_sp: f64,
    /// -log(P_C P(C | scene)).
    pub e_c: f64,
    /// alpha_C C_C.
    pub c_class_pair: f64,
    /// C_dist (unweighted): squared vertical gap (below) or horizontal distance (behind).
    pub c_dist: f64,
    /// Whether C_SPC charged a hidden supporter.
    pub hidden: bool,
    pub colour: String,
    pub colour_probability: f64,
    /// The confidence of the chosen supporter and type ([`super::confidence`]); absent for
    /// the nearest-surface baseline and where the answer breaks a constraint (a failed solve).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confidence: Option<SupporterConfidence>,
}

/// The answer for a frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameInference {
    pub frame: String,
    pub index: usize,
    pub method: Method,
    /// Label regions' classes inferred or given (an oracle): what the figures of this
    /// inference may be compared with.
    #[serde(default)]
    pub classes: ClassCondition,
    /// The most probable scene type (index into the class list's) and D_SC.
    pub scene_type: usize,
    pub scene_probabilities: Vec<f64>,
    pub regions: Vec<RegionInference>,
    pub energy: f64,
    pub lp_bound: f64,
    pub optimality: Optimality,
    pub lp: LpStats,
    pub solves: usize,
    /// Time building the problem (features, classifiers; the scene classifier's share
    /// separately) and solving it.
    pub build_ms: f64,
    #[serde(default)]
    pub scene_ms: f64,
    pub solve_ms: f64,
    /// Why the answer is doubtful, if it is (empty frame, solver trouble, no floor).
    pub flags: Vec<String>,
}

impl FrameInference {
    /// What ground truth the inference had in its input, if any (the true classes given).
    #[must_use]
    pub fn oracle(&self) -> Option<String> {
        (self.classes == ClassCondition::Given)
            .then(|| "classes given: each region's true class (oracle)".to_owned())
    }
}

/// A flag for each cycle of regions supporting each other (the integer program does not
/// rule them out: two regions may each be the other's cheapest supporter). The scene graph
/// cannot hold a cycle: it puts the lowest of the regions under the hidden vertex
/// (the graph layer's construction), so the flag says why the graph and the supporters differ.
#[must_use]
pub fn support_cycles(regions: &[RegionInference]) -> Vec<String> {
    let n = regions.len();
    let next = |i: usize| match regions[i].supporter {
        RegionSupporter::Region { region, .. } if region < n => Some(region),
        _ => None,
    };
    let mut out = Vec::new();
    // 0 unvisited, 1 on the current path, 2 done.
    let mut state = vec![0_u8; n];
    for start in 0..n {
        let mut path = Vec::new();
        let mut v = Some(start);
        while let Some(i) = v.filter(|&i| state[i] == 0) {
            state[i] = 1;
            path.push(i);
            v = next(i);
        }
        if let Some(i) = v.filter(|&i| state[i] == 1) {
            let from = path.iter().position(|&x| x == i).unwrap_or(0);
            let names: Vec<String> = path[from..]
                .iter()
                .chain(std::iter::once(&i))
                .map(|&r| format!("region {r} ({})", regions[r].class_name))
                .collect();
            out.push(format!(
                "support cycle: {} is supported by the next; the scene graph puts the lowest of them under the hidden vertex",
                names.join(" -> ")
            ));
        }
        for x in path {
            state[x] = 2;
        }
    }
    out
}
