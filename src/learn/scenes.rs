//! The scene classifier D_SC: a spatial pyramid (levels 0, 1, 2) of a bag of dense local
//! descriptors quantised by a k-means codebook, and logistic regression over the scene types.

use serde::{Deserialize, Serialize};

use crate::features::scene::{APPEARANCE, Codebook, DESCRIPTOR_LEN, SURFACE, dense_descriptors};
use crate::frame::Frame;
use crate::frame::classes::ClassList;
use crate::geometry::FrameAnalysis;

use super::data::AnnotatedFrame;
use super::logistic::{FitConfig, LogisticModel};
use super::{Evaluation, LearnError};

/// The joined spatial pyramids of every codebook.
fn pyramids(codebooks: &[Codebook], d: &[crate::features::scene::Descriptor]) -> Vec<f64> {
    codebooks.iter().flat_map(|b| b.pyramid(d)).collect()
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneClassifier {
    /// One codebook for appearance, one for colour and surface; their pyramids are joined.
    pub codebooks: Vec<Codebook>,
    pub model: LogisticModel,
}

/// Codebook size and k-means settings.
#[derive(Clone, Copy, Debug)]
pub struct SceneConfig {
    pub words: usize,
    pub iterations: usize,
    /// Descriptors per frame sampled for k-means.
    pub per_frame: usize,
    pub seed: u64,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            words: 64,
            iterations: 12,
            per_frame: 60,
            seed: 1,
        }
    }
}

impl SceneClassifier {
    pub fn train(
        frames: &[AnnotatedFrame],
        cfg: &SceneConfig,
        fit: &FitConfig,
    ) -> Result<Self, LearnError> {
        let labelled: Vec<&AnnotatedFrame> = frames
            .iter()
            .filter(|f| f.frame.scene_type.is_some())
            .collect();
        if labelled.is_empty() {
            return Err(LearnError::EmptyTrainingSet);
        }
        let descriptors: Vec<_> = labelled
            .iter()
            .map(|f| dense_descriptors(&f.frame, &f.analysis))
            .collect();
        let mut pool: Vec<[f32; DESCRIPTOR_LEN]> = Vec::new();
        for d in &descriptors {
            let step = (d.len() / cfg.per_frame.max(1)).max(1);
            pool.extend(d.iter().step_by(step).map(|x| x.values));
        }
        let codebooks = vec![
            Codebook::train(&pool, APPEARANCE, cfg.words, cfg.iterations, cfg.seed),
            Codebook::train(&pool, SURFACE, cfg.words, cfg.iterations, cfg.seed + 1),
        ];
        let x: Vec<Vec<f64>> = descriptors
            .iter()
            .map(|d| pyramids(&codebooks, d))
            .collect();
        let y: Vec<usize> = labelled.iter().filter_map(|f| f.frame.scene_type).collect();
        let names = (0..x.first().map_or(0, Vec::len))
            .map(|k| format!("pyramid_{k}"))
            .collect();
        let model =
            LogisticModel::fit(&x, &y, ClassList::builtin().scene_types.clone(), names, fit)?;
        Ok(Self { codebooks, model })
    }

    /// D_SC: the probability of each scene type.
    #[must_use]
    pub fn probabilities(&self, frame: &Frame, analysis: &FrameAnalysis) -> Vec<f64> {
        self.model.predict(&pyramids(
            &self.codebooks,
            &dense_descriptors(frame, analysis),
        ))
    }

    #[must_use]
    pub fn evaluate(&self, frames: &[AnnotatedFrame]) -> Evaluation {
        Evaluation::new(
            self.model.labels.clone(),
            frames.iter().filter_map(|f| {
                f.frame.scene_type.map(|s| {
                    (
                        s,
                        super::logistic::argmax(&self.probabilities(&f.frame, &f.analysis)),
                    )
                })
            }),
        )
    }

    pub fn check(&self) -> Result<(), LearnError> {
        self.model.check()?;
        let words: usize = self.codebooks.iter().map(|b| b.centres.len()).sum();
        if self.model.feature_names.len() != 21 * words
            || self.codebooks.iter().any(|b| {
                b.end > DESCRIPTOR_LEN || b.centres.iter().any(|c| c.len() != b.end - b.start)
            })
        {
            return Err(LearnError::Invalid(
                "scene model: codebook and classifier sizes disagree".into(),
            ));
        }
        Ok(())
    }
}
