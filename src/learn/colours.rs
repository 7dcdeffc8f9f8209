//! The colour attribute: one of the paper's eight colour names for a region, from its CIELAB
//! statistics, by logistic regression trained on generated objects with known colours.

use std::borrow::Borrow;

use serde::{Deserialize, Serialize};

use crate::features::colour::{COLOUR_FEATURE_NAMES, colour_features};
use crate::frame::classes::ClassList;

use super::logistic::{FitConfig, LogisticModel};
use super::samples::FrameSamples;
use super::{Evaluation, LearnError};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ColourClassifier {
    pub model: LogisticModel,
}

/// The colour statistics and colours of the regions with an annotated colour.
fn samples<S: Borrow<FrameSamples>>(frames: &[S]) -> (Vec<Vec<f64>>, Vec<usize>) {
    let mut x = Vec::new();
    let mut y = Vec::new();
    for f in frames {
        for r in &f.borrow().regions {
            if let Some(c) = r.colour {
                x.push(r.colour_features.to_vec());
                y.push(c);
            }
        }
    }
    (x, y)
}

impl ColourClassifier {
    /// Fits on the regions of the frames' samples that have an annotated colour.
    pub fn train<S: Borrow<FrameSamples>>(
        frames: &[S],
        cfg: &FitConfig,
    ) -> Result<Self, LearnError> {
        let (x, y) = samples(frames);
        let model = LogisticModel::fit(
            &x,
            &y,
            ClassList::builtin().colours.clone(),
            COLOUR_FEATURE_NAMES
                .iter()
                .map(|s| (*s).to_owned())
                .collect(),
            cfg,
        )?;
        Ok(Self { model })
    }

    /// The colour (index into the class list's colours) and its probability.
    #[must_use]
    pub fn classify(&self, frame: &crate::frame::Frame, pixels: &[u32]) -> (usize, f64) {
        self.classify_features(&colour_features(frame, pixels))
    }

    /// [`Self::classify`] from the region's colour statistics, already computed.
    #[must_use]
    pub fn classify_features(&self, features: &[f64; 17]) -> (usize, f64) {
        let p = self.model.predict(features);
        let k = super::logistic::argmax(&p);
        (k, p[k])
    }

    #[must_use]
    pub fn evaluate<S: Borrow<FrameSamples>>(&self, frames: &[S]) -> Evaluation {
        let (x, y) = samples(frames);
        self.model.evaluate(&x, &y)
    }

    pub fn check(&self) -> Result<(), LearnError> {
        self.model.check()
    }
}
