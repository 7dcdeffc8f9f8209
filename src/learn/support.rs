//! The support classifier D_SP(F_SP(i, j) | y), y in {below, behind, none}: multinomial
//! logistic regression on the 20 support features, trained on every (region, candidate
//! supporter) pair of annotated frames, balanced so that the many "none" pairs weigh as much
//! as the few supports.

use std::borrow::Borrow;

use serde::{Deserialize, Serialize};

use crate::features::SUPPORT_FEATURE_NAMES;

use super::logistic::{FitConfig, LogisticModel};
use super::samples::FrameSamples;
use super::{Evaluation, LearnError};

pub use super::pairs::{BEHIND, BELOW, Candidate, NONE, SUPPORT_LABELS, all_pairs, frame_pairs};

/// A trained D_SP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SupportClassifier {
    pub model: LogisticModel,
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
