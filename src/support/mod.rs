//! Support inference (the paper's Section 4): jointly choose for every region its supporter
//! S_i (another region, a hidden supporter, or none because it is the floor), its support type
//! ST_i and its class C_i by minimising E(S, ST, C) = E_SP + E_C + E_PC through the LP
//! relaxation of an integer program ([`lp`]).

pub mod baselines;
pub mod cache;
pub mod confidence;
pub mod doubt;
pub mod energy;
pub mod inference;
pub mod lp;
pub mod models;
pub mod problem;

use serde::{Deserialize, Serialize};

pub use energy::{InferenceInput, infer};
pub use models::Models;

/// Every weight of the energy, with its default.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SupportConfig {
    /// alpha_C: weight of the class-pair prior C_C = -log P_SP(C_{S_i}, ST_i | C_i).
    pub alpha_class: f64,
    /// alpha_dist: weight of C_dist (squared vertical gap for support from below, minimum
    /// horizontal distance for support from behind).
    pub alpha_dist: f64,
    /// alpha_SPC: weight of C_SPC, the cost of a hidden supporter.
    pub alpha_spc: f64,
    /// k_hidden: C_SPC of one hidden supporter.
    pub k_hidden: f64,
    /// K: candidate classes kept per region (the most probable).
    pub top_classes: usize,
    /// Region supporters kept per region (the cheapest by class-independent cost), besides
    /// the hidden supporter and the floor option.
    pub max_supporters: usize,
    /// A supporter may reach this far above the supported region's top (metres) and still be
    /// possible: "the supporter's lowest point is not above the supported object's highest
    /// point", with a tolerance for depth noise.
    pub height_tolerance: f64,
    /// A region can be the floor only if its bottom is within this of the lowest region's
    /// bottom (metres): nothing is lower than the floor.
    pub floor_tolerance: f64,
    /// Solve to the proven optimum (branch and bound) instead of LP plus rounding.
    pub exact: bool,
}

impl Default for SupportConfig {
    fn default() -> Self {
        Self {
            alpha_class: 1.0,
            alpha_dist: 1.0,
            alpha_spc: 1.0,
            k_hidden: 2.0,
            top_classes: 3,
            max_supporters: 12,
            height_tolerance: 0.1,
            floor_tolerance: 0.15,
            exact: false,
        }
    }
}

impl SupportConfig {
    /// What is wrong with the weights, if anything: each weight and tolerance finite and not
    /// negative (a negative cost would reward hidden supporters or wrong classes without
    /// bound), at least one candidate class.
    #[must_use]
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, v) in [
            ("alpha_class", self.alpha_class),
            ("alpha_dist", self.alpha_dist),
            ("alpha_spc", self.alpha_spc),
            ("k_hidden", self.k_hidden),
            ("height_tolerance", self.height_tolerance),
            ("floor_tolerance", self.floor_tolerance),
        ] {
            if !v.is_finite() || v < 0.0 {
                out.push(format!(
                    "{name} is {v}; it must be a finite number, 0 or more"
                ));
            }
        }
        if self.top_classes == 0 {
            out.push("top_classes is 0; at least one candidate class is needed".into());
        }
        out
    }
}

/// Which model answers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The paper's energy with every learned part.
    Full,
    /// Silberman et al.'s: the four structure classes, no class-pair prior of the 35 classes.
    Structure,
    /// The nearest supporting surface below or behind, no learning.
    Nearest,
}
