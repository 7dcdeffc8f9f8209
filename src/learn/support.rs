//! The support classifier D_SP(F_SP(i, j) | y), y in {below, behind, none}: multinomial
//! logistic regression on the 20 support features, trained on every (region, candidate
//! supporter) pair of annotated frames, balanced so that the many "none" pairs weigh as much
//! as the few supports.

use std::borrow::Borrow;

use serde::{Deserialize, Serialize};

use crate::features::{
    SUPPORT_FEATURE_NAMES, SupportContext, support_features, support_features_hidden,
};
use crate::frame::support::SupportType;
use crate::regions::truth::RegionSupporter;

use super::logistic::{FitConfig, LogisticModel};
use super::samples::FrameSamples;
use super::{Evaluation, LearnError};
use crate::pipeline::PreparedFrame;

/// The labels, in the model's order.
pub const SUPPORT_LABELS: [&str; 3] = ["below", "behind", "none"];
pub const BELOW: usize = 0;
pub const BEHIND: usize = 1;
pub const NONE: usize = 2;

/// The candidate supporter of a pair: a region id, or the hidden supporter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Candidate {
    Region(usize),
    Hidden,
}

/// A trained D_SP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SupportClassifier {
    pub model: LogisticModel,
}

/// The label of pair (i, candidate) under the ground truth; `None` where region i's support
/// is unknown or i is the floor (the floor is supported by nothing).
fn pair_label(truth: RegionSupporter, c: Candidate) -> Option<usize> {
    let hit = |t: SupportType| match t {
        SupportType::Below => BELOW,
        SupportType::Behind => BEHIND,
    };
    match (truth, c) {
        (RegionSupporter::Floor | RegionSupporter::Unknown, _) => None,
        (
            RegionSupporter::Region {
                region,
                support_type,
            },
            Candidate::Region(j),
        ) if region == j => Some(hit(support_type)),
        (RegionSupporter::Hidden { support_type }, Candidate::Hidden) => Some(hit(support_type)),
        _ => Some(NONE),
    }
}

/// Every labelled pair of a frame: features and label.
#[must_use]
pub fn frame_pairs(f: &PreparedFrame) -> Vec<([f64; 20], usize)> {
    let ctx = SupportContext::new(&f.regions, f.analysis.camera());
    let mut out = Vec::new();
    for (i, r) in f.regions.iter().enumerate() {
        let truth = f.supporters[i];
        if let Some(l) = pair_label(truth, Candidate::Hidden) {
            out.push((support_features_hidden(r), l));
        }
        for (j, s) in f.regions.iter().enumerate() {
            if i == j {
                continue;
            }
            if let Some(l) = pair_label(truth, Candidate::Region(j)) {
                out.push((support_features(&ctx, r, s), l));
            }
        }
    }
    out
}

/// The features of every ordered (region, candidate supporter) pair of a frame, labelled or
/// not, as inference reads them (the domain-gap report compares these).
#[must_use]
pub fn all_pairs(f: &PreparedFrame) -> Vec<[f64; 20]> {
    let ctx = SupportContext::new(&f.regions, f.analysis.camera());
    let mut out = Vec::new();
    for (i, r) in f.regions.iter().enumerate() {
        for (j, s) in f.regions.iter().enumerate() {
            if i != j {
                out.push(support_features(&ctx, r, s));
            }
        }
    }
    out
}

impl SupportClassifier {
    /// Fits on the support pairs of the frames' samples.
    pub fn train<S: Borrow<FrameSamples>>(
        frames: &[S],
        cfg: &FitConfig,
    ) -> Result<Self, LearnError> {
        let (mut x, y): (Vec<Vec<f64>>, Vec<usize>) = frames
            .iter()
            .flat_map(|f| &f.borrow().support_pairs)
            .map(|(f, l)| (f.to_vec(), *l))
            .unzip();
        super::logistic::impute_missing(&mut x);
        if !y.contains(&BELOW) && !y.contains(&BEHIND) {
            return Err(LearnError::EmptyTrainingSet);
        }
        let model = LogisticModel::fit(
            &x,
            &y,
            SUPPORT_LABELS.iter().map(|s| (*s).to_owned()).collect(),
            SUPPORT_FEATURE_NAMES
                .iter()
                .map(|s| (*s).to_owned())
                .collect(),
            cfg,
        )?;
        Ok(Self { model })
    }

    /// D_SP for one pair: probabilities of [below, behind, none].
    #[must_use]
    pub fn probabilities(&self, features: &[f64; 20]) -> [f64; 3] {
        let p = self.model.predict(features);
        [p[BELOW], p[BEHIND], p[NONE]]
    }

    /// Pair accuracy and per-label recall on the frames' support pairs.
    #[must_use]
    pub fn evaluate<S: Borrow<FrameSamples>>(&self, frames: &[S]) -> Evaluation {
        Evaluation::new(
            SUPPORT_LABELS.iter().map(|s| (*s).to_owned()).collect(),
            frames
                .iter()
                .flat_map(|f| &f.borrow().support_pairs)
                .map(|(f, l)| (*l, self.model.predict_label(f))),
        )
    }

    pub fn check(&self) -> Result<(), LearnError> {
        self.model.check()?;
        if self.model.labels != SUPPORT_LABELS || self.model.feature_names != SUPPORT_FEATURE_NAMES
        {
            return Err(LearnError::Invalid(
                "support model: labels or features differ from this build's 20 support features"
                    .into(),
            ));
        }
        Ok(())
    }
}
