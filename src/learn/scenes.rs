//! The scene classifier D_SC: a spatial pyramid (levels 0, 1, 2) of a bag of dense local
//! descriptors quantised by a k-means codebook (the paper's Section 3, after Lazebnik et al.
//! 2006), joined with the presence of each object class in the frame (after Object Bank, Li
//! et al. 2010: the probability that some region is of the class, from P_C), and logistic
//! regression over the scene types.

use std::borrow::Borrow;

use serde::{Deserialize, Serialize};

use crate::features::scene::{
    APPEARANCE, Codebook, DESCRIPTOR_LEN, Descriptor, SURFACE, dense_descriptors,
};
use crate::frame::Frame;
use crate::frame::classes::ClassList;
use crate::geometry::FrameAnalysis;

use super::classes::ClassClassifier;
use super::logistic::{FitConfig, LogisticModel};
use super::samples::FrameSamples;
use super::{Evaluation, LearnError};

/// The joined spatial pyramids of every codebook.
fn pyramids(codebooks: &[Codebook], d: &[crate::features::scene::Descriptor]) -> Vec<f64> {
    codebooks.iter().flat_map(|b| b.pyramid(d)).collect()
}

/// Object presence: for each of `classes` working classes, the probability that at least one
/// region is of it, 1 - prod_i (1 - P_C(i, class)), with each region's P_C independent.
#[must_use]
pub fn object_presence(region_probs: &[Vec<f64>], classes: usize) -> Vec<f64> {
    let mut absent = vec![1.0; classes];
    for p in region_probs {
        for (a, q) in absent.iter_mut().zip(p) {
            *a *= (1.0 - q).clamp(0.0, 1.0);
        }
    }
    absent.into_iter().map(|a| 1.0 - a).collect()
}

/// The object presence part of D_SC: logistic regression on [`object_presence`], fused
/// with the pyramid model as p ∝ p_pyramid^w · p_presence (a product of experts: the two
/// see different evidence; `w` is chosen on a validation split of the training frames).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PresenceModel {
    /// Working classes whose presence is read (ids 1..=classes).
    pub classes: usize,
    pub model: LogisticModel,
    /// The exponent w of the pyramid model's probabilities.
    pub pyramid_weight: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneClassifier {
    /// One codebook for appearance, one for colour and surface; their pyramids are joined.
    pub codebooks: Vec<Codebook>,
    /// Logistic regression on the joined pyramids.
    pub model: LogisticModel,
    /// The object presence model, fused with the pyramid one (absent in models written
    /// before it was added: then D_SC is the pyramid model alone).
    #[serde(default)]
    pub presence: Option<PresenceModel>,
}

/// Codebook size and k-means settings.
#[derive(Clone, Copy, Debug)]
pub struct SceneConfig {
    pub words: usize,
    pub iterations: usize,
    /// Descriptors per frame sampled for k-means.
    pub per_frame: usize,
    pub seed: u64,
    /// Fuse an object presence model with the pyramid model.
    pub object_presence: bool,
    /// L2 penalty of the presence model (35 features: far fewer than the pyramids').
    pub presence_l2: f64,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            words: 64,
            iterations: 12,
            per_frame: 60,
            seed: 1,
            object_presence: true,
            presence_l2: 0.01,
        }
    }
}

/// P_C of every region of a frame's samples, as the energy computes it.
fn frame_region_probs(f: &FrameSamples, classes: &ClassClassifier) -> Vec<Vec<f64>> {
    f.regions
        .iter()
        .map(|r| classes.probabilities_of_samples(r))
        .collect()
}

/// p ∝ p_pyramid^w · p_presence, normalised.
fn fuse(pyramid: &[f64], presence: &[f64], w: f64) -> Vec<f64> {
    let logs: Vec<f64> = pyramid
        .iter()
        .zip(presence)
        .map(|(a, b)| w * a.max(1e-300).ln() + b.max(1e-300).ln())
        .collect();
    let top = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = logs.iter().map(|l| (l - top).exp()).collect();
    let sum: f64 = e.iter().sum();
    e.into_iter().map(|v| v / sum).collect()
}

/// The pyramid exponents tried when fusing.
const PYRAMID_WEIGHTS: [f64; 6] = [0.0, 0.1, 0.25, 0.5, 0.75, 1.0];

/// Mean log-likelihood of the truth under the fused probabilities, for each weight.
fn fused_likelihoods(pyramid: &[Vec<f64>], presence: &[Vec<f64>], y: &[usize]) -> Vec<f64> {
    PYRAMID_WEIGHTS
        .iter()
        .map(|&w| {
            pyramid
                .iter()
                .zip(presence)
                .zip(y)
                .map(|((a, b), &t)| fuse(a, b, w)[t].max(1e-12).ln())
                .sum::<f64>()
                / y.len().max(1) as f64
        })
        .collect()
}

impl SceneClassifier {
    /// Trains the codebooks and both models; `classes` gives the regions' P_C for the
    /// object presence (the class classifier trained on the same frames). The pyramid weight
    /// is chosen by training both models on four fifths of the frames and scoring the
    /// other fifth; the models are then trained again on all of them.
    pub fn train<S: Borrow<FrameSamples>>(
        frames: &[S],
        classes: &ClassClassifier,
        cfg: &SceneConfig,
        fit: &FitConfig,
    ) -> Result<Self, LearnError> {
        let labelled: Vec<&FrameSamples> = frames
            .iter()
            .map(Borrow::borrow)
            .filter(|f| f.scene_type.is_some())
            .collect();
        if labelled.is_empty() {
            return Err(LearnError::EmptyTrainingSet);
        }
        if cfg.words == 0 {
            return Err(LearnError::Invalid(
                "scene classifier: at least one visual word".into(),
            ));
        }
        let mut pool: Vec<[f32; DESCRIPTOR_LEN]> = Vec::new();
        for f in &labelled {
            let d = &f.descriptors;
            let step = (d.len() / cfg.per_frame.max(1)).max(1);
            pool.extend(d.iter().step_by(step).map(|x| x.values));
        }
        let codebooks = vec![
            Codebook::train(&pool, APPEARANCE, cfg.words, cfg.iterations, cfg.seed),
            Codebook::train(&pool, SURFACE, cfg.words, cfg.iterations, cfg.seed + 1),
        ];
        let cl = ClassList::builtin();
        let x: Vec<Vec<f64>> = labelled
            .iter()
            .map(|f| pyramids(&codebooks, &f.descriptors))
            .collect();
        let y: Vec<usize> = labelled.iter().filter_map(|f| f.scene_type).collect();
        let names: Vec<String> = (0..x.first().map_or(0, Vec::len))
            .map(|k| format!("pyramid_{k}"))
            .collect();
        let scenes = cl.scene_types.clone();
        let model = LogisticModel::fit(&x, &y, scenes.clone(), names, fit)?;
        if !cfg.object_presence {
            return Ok(Self {
                codebooks,
                model,
                presence: None,
            });
        }
        let n = cl.working.len();
        let px: Vec<Vec<f64>> = labelled
            .iter()
            .map(|f| object_presence(&frame_region_probs(f, classes), n))
            .collect();
        let pnames: Vec<String> = cl
            .working
            .iter()
            .map(|c| format!("presence_{}", c.name))
            .collect();
        let pfit = FitConfig {
            l2: cfg.presence_l2,
            ..*fit
        };
        // The pyramid weight, from an inner split (every fifth training frame validates).
        let (fit_rows, val_rows): (Vec<usize>, Vec<usize>) = (0..y.len()).partition(|k| k % 5 != 4);
        let pick = |rows: &[usize], v: &[Vec<f64>]| rows.iter().map(|&k| v[k].clone()).collect();
        let pick_y = |rows: &[usize]| rows.iter().map(|&k| y[k]).collect::<Vec<usize>>();
        let pyramid_weight = if val_rows.is_empty() || fit_rows.is_empty() {
            1.0
        } else {
            let inner_pyr: Vec<Vec<f64>> = pick(&fit_rows, &x);
            let inner_pres: Vec<Vec<f64>> = pick(&fit_rows, &px);
            let a = LogisticModel::fit(
                &inner_pyr,
                &pick_y(&fit_rows),
                scenes.clone(),
                model.feature_names.clone(),
                fit,
            )?;
            let b = LogisticModel::fit(
                &inner_pres,
                &pick_y(&fit_rows),
                scenes.clone(),
                pnames.clone(),
                &pfit,
            )?;
            let pa: Vec<Vec<f64>> = val_rows.iter().map(|&k| a.predict(&x[k])).collect();
            let pb: Vec<Vec<f64>> = val_rows.iter().map(|&k| b.predict(&px[k])).collect();
            let ll = fused_likelihoods(&pa, &pb, &pick_y(&val_rows));
            let best = (0..ll.len()).fold(0, |best, k| if ll[k] > ll[best] { k } else { best });
            PYRAMID_WEIGHTS[best]
        };
        let presence = LogisticModel::fit(&px, &y, scenes, pnames, &pfit)?;
        Ok(Self {
            codebooks,
            model,
            presence: Some(PresenceModel {
                classes: n,
                model: presence,
                pyramid_weight,
            }),
        })
    }

    /// D_SC: the probability of each scene type, from the image and the P_C of the frame's
    /// regions (`region_probs`, one per region over the working classes).
    #[must_use]
    pub fn probabilities(
        &self,
        frame: &Frame,
        analysis: &FrameAnalysis,
        region_probs: &[Vec<f64>],
    ) -> Vec<f64> {
        self.probabilities_of_descriptors(&dense_descriptors(frame, analysis), region_probs)
    }

    /// [`Self::probabilities`] from the frame's dense descriptors, already computed.
    #[must_use]
    pub fn probabilities_of_descriptors(
        &self,
        descriptors: &[Descriptor],
        region_probs: &[Vec<f64>],
    ) -> Vec<f64> {
        let pyramid = self.model.predict(&pyramids(&self.codebooks, descriptors));
        match &self.presence {
            Some(p) => fuse(
                &pyramid,
                &p.model.predict(&object_presence(region_probs, p.classes)),
                p.pyramid_weight,
            ),
            None => pyramid,
        }
    }

    /// Held-out accuracy, with the regions' P_C from `classes`.
    #[must_use]
    pub fn evaluate<S: Borrow<FrameSamples>>(
        &self,
        frames: &[S],
        classes: &ClassClassifier,
    ) -> Evaluation {
        Evaluation::new(
            self.model.labels.clone(),
            frames.iter().map(Borrow::borrow).filter_map(|f| {
                f.scene_type.map(|s| {
                    let p = self.probabilities_of_descriptors(
                        &f.descriptors,
                        &frame_region_probs(f, classes),
                    );
                    (s, super::logistic::argmax(&p))
                })
            }),
        )
    }

    pub fn check(&self) -> Result<(), LearnError> {
        self.model.check()?;
        let words: usize = self.codebooks.iter().map(|b| b.centres.len()).sum();
        if let Some(p) = &self.presence {
            p.model.check()?;
            if p.model.feature_names.len() != p.classes
                || p.classes > ClassList::builtin().working.len()
                || p.model.labels != self.model.labels
                || !p.pyramid_weight.is_finite()
            {
                return Err(LearnError::Invalid(
                    "scene model: the presence model disagrees with the class list".into(),
                ));
            }
        }
        if self.model.feature_names.len() != 21 * words
            || self.codebooks.iter().any(|b| {
                b.start > b.end
                    || b.end > DESCRIPTOR_LEN
                    || b.centres.iter().any(|c| c.len() != b.end - b.start)
            })
        {
            return Err(LearnError::Invalid(
                "scene model: codebook and classifier sizes disagree".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::{fuse, object_presence};

    /// Two regions over three classes: presence is 1 - the product of absences.
    #[test]
    fn presence_of_each_class() {
        let p = object_presence(&[vec![0.5, 0.5, 0.0], vec![0.2, 0.0, 0.8]], 3);
        let want = [1.0 - 0.5 * 0.8, 0.5, 0.8];
        for (a, b) in p.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{p:?}");
        }
        assert_eq!(object_presence(&[], 2), vec![0.0, 0.0]);
    }

    /// Fusion with weight 0 is the presence model; with weight 1 the normalised product.
    #[test]
    fn fusion_weights_the_pyramid() {
        let (a, b) = ([0.8, 0.2], [0.4, 0.6]);
        let f0 = fuse(&a, &b, 0.0);
        assert!((f0[0] - 0.4).abs() < 1e-12 && (f0[1] - 0.6).abs() < 1e-12);
        let f1 = fuse(&a, &b, 1.0);
        let z = 0.8 * 0.4 + 0.2 * 0.6;
        assert!((f1[0] - 0.32 / z).abs() < 1e-12 && (f1[1] - 0.12 / z).abs() < 1e-12);
    }
}
