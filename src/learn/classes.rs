//! The region class classifier P_C for regions without detector scores: multinomial logistic
//! regression on the region features of [`crate::features::region`] over the working classes.

use std::borrow::Borrow;

use serde::{Deserialize, Serialize};

use crate::features::colour::colour_features;
use crate::features::region::{region_feature_names, region_features_with_colour};
use crate::features::structure::{GateInputs, STRUCTURE_FEATURE_NAMES, StructureGate};
use crate::frame::classes::ClassList;
use crate::regions::ClassCondition;

use super::logistic::{FitConfig, LogisticModel};
use super::samples::{FrameSamples, RegionSamples};
use super::{Evaluation, LearnError};

/// A trained P_C.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClassClassifier {
    pub model: LogisticModel,
    /// Working class ids never seen in training: they get only the smoothing floor.
    pub unseen: Vec<u16>,
}

/// Region features P_C does not read, though they are computed for every region: generated
/// rooms are rendered flat-shaded, without texture, so the within-region colour spread of a
/// real region lies four to six generated standard deviations away (`support-graph
/// domain-gap`); and NYUv2's labels leave a band without labels or depth along the image
/// border, so no real label region touches the border while half of the generated ones do.
/// A model fitted on generated rooms would read both as evidence it never saw.
pub const CLASS_FEATURES_LEFT_OUT: [&str; 4] = [
    "colour_std_l",
    "colour_std_a",
    "colour_std_b",
    "touches_border",
];

/// The positions in [`region_feature_names`] of the features P_C reads.
fn class_columns() -> &'static [usize] {
    static COLUMNS: std::sync::OnceLock<Vec<usize>> = std::sync::OnceLock::new();
    COLUMNS.get_or_init(|| {
        region_feature_names()
            .iter()
            .enumerate()
            .filter(|(_, n)| !CLASS_FEATURES_LEFT_OUT.contains(&n.as_str()))
            .map(|(i, _)| i)
            .collect()
    })
}

/// The names of the features P_C reads, in order.
#[must_use]
pub fn class_feature_names() -> Vec<String> {
    let all = region_feature_names();
    class_columns().iter().map(|&i| all[i].clone()).collect()
}

/// The features P_C reads of a region's features.
fn class_row(features: &[f64]) -> Vec<f64> {
    class_columns()
        .iter()
        .map(|&i| features.get(i).copied().unwrap_or(f64::NAN))
        .collect()
}

/// The position of a region feature by name.
fn position(name: &str) -> Option<usize> {
    static NAMES: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    NAMES
        .get_or_init(region_feature_names)
        .iter()
        .position(|n| n == name)
}

/// Smallest probability any class gets, so that a class never seen in training is not
/// impossible downstream.
pub const PROBABILITY_FLOOR: f64 = 1e-4;

/// The labelled regions' features and labels (class - 1).
fn samples<S: Borrow<FrameSamples>>(frames: &[S]) -> (Vec<Vec<f64>>, Vec<usize>) {
    let mut x = Vec::new();
    let mut y = Vec::new();
    for f in frames {
        for r in &f.borrow().regions {
            if r.class == 0 {
                continue;
            }
            x.push(r.features.clone());
            y.push(usize::from(r.class) - 1);
        }
    }
    (x, y)
}

impl ClassClassifier {
    /// Names each region without class scores by this classifier's most probable class
    /// (P_C), for display (the automatic regions'); the class scores stay empty, so inference
    /// still takes P_C from the classifier (and a class set by hand later is told apart).
    pub fn name_regions(
        &self,
        frame: &crate::frame::Frame,
        analysis: &crate::geometry::FrameAnalysis,
        regions: &mut [crate::regions::Region],
    ) {
        for r in regions.iter_mut().filter(|r| !r.has_class_scores()) {
            let probs = self.region_probabilities(frame, analysis, r, ClassCondition::Given);
            r.class = probs
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map_or(0, |(i, _)| i as u16 + 1);
        }
    }

    /// Fits on the labelled regions of the frames' samples.
    pub fn train<S: Borrow<FrameSamples>>(
        frames: &[S],
        cfg: &FitConfig,
    ) -> Result<Self, LearnError> {
        let (x, y) = samples(frames);
        let mut x: Vec<Vec<f64>> = x.iter().map(|r| class_row(r)).collect();
        // Regions without depth have NaN geometry; they train with the column means.
        super::logistic::impute_missing(&mut x);
        let names = class_feature_names();
        let cl = ClassList::builtin();
        let mut seen = vec![false; cl.working.len()];
        for &l in &y {
            seen[l] = true;
        }
        let unseen = cl
            .working
            .iter()
            .filter(|c| !seen[usize::from(c.id) - 1])
            .map(|c| c.id)
            .collect();
        let model = LogisticModel::fit(
            &x,
            &y,
            cl.working.iter().map(|c| c.name.clone()).collect(),
            names,
            cfg,
        )?;
        Ok(Self { model, unseen })
    }

    /// P_C over the working classes (index = id - 1), floored at [`PROBABILITY_FLOOR`] and
    /// renormalised. Where the region has depth, the geometric first stage
    /// ([`StructureGate`]) decides how much of the mass goes to floor, wall and ceiling, and
    /// the logistic model shares the rest among the other classes.
    #[must_use]
    pub fn probabilities(&self, features: &[f64]) -> Vec<f64> {
        let mut p = self.model.predict(&class_row(features));
        if let Some(gate) = self.gate(features) {
            let cl = ClassList::builtin();
            let id = |name: &str| cl.working_id(name).map(|c| usize::from(c) - 1);
            if let (Some(f), Some(w), Some(c)) = (id("floor"), id("wall"), id("ceiling")) {
                return gate.apply(&p, [f, w, c], PROBABILITY_FLOOR);
            }
        }
        for v in &mut p {
            *v = v.max(PROBABILITY_FLOOR);
        }
        let s: f64 = p.iter().sum();
        for v in &mut p {
            *v /= s;
        }
        p
    }

    /// The structure gate of a region's features (all of [`region_feature_names`]), where
    /// the region has depth.
    #[must_use]
    pub fn gate(&self, features: &[f64]) -> Option<StructureGate> {
        let at =
            |name: &str| -> Option<f64> { position(name).and_then(|i| features.get(i).copied()) };
        let mut structure = [0.0; 4];
        for (v, name) in structure.iter_mut().zip(STRUCTURE_FEATURE_NAMES) {
            *v = at(name)?;
        }
        StructureGate::new(&GateInputs {
            bottom: at("bottom")?,
            top: at("top")?,
            size_x: at("size_x")?,
            size_z: at("size_z")?,
            normal_up: at("normal_up")?,
            normal_across: at("normal_across")?,
            structure,
        })
    }

    /// P_C of a region as the energy uses it under `classes`: the region's own scores (a
    /// detector's, a class set by hand, or with classes given a label region's class) where
    /// it has them, else this classifier on the region's features.
    #[must_use]
    pub fn region_probabilities(
        &self,
        frame: &crate::frame::Frame,
        analysis: &crate::geometry::FrameAnalysis,
        region: &crate::regions::Region,
        classes: ClassCondition,
    ) -> Vec<f64> {
        self.region_probabilities_and_colour(frame, analysis, region, classes)
            .0
    }

    /// [`Self::region_probabilities`] and the region's colour statistics
    /// ([`colour_features`], the tail of its region features), computed once for both P_C
    /// and the colour attribute.
    #[must_use]
    pub fn region_probabilities_and_colour(
        &self,
        frame: &crate::frame::Frame,
        analysis: &crate::geometry::FrameAnalysis,
        region: &crate::regions::Region,
        classes: ClassCondition,
    ) -> (Vec<f64>, [f64; 17]) {
        let colour = colour_features(frame, &region.pixels);
        let probs = if region.class_scores_under(classes) {
            scores(region)
        } else {
            self.probabilities(&region_features_with_colour(
                frame,
                &analysis.normals,
                &analysis.alignment,
                &analysis.room,
                region,
                &colour,
            ))
        };
        (probs, colour)
    }

    /// P_C of a region whose region features are already computed, under `classes`: its own
    /// scores where inference takes them ([`crate::regions::Region::class_scores_under`]),
    /// else the classifier's on `features`.
    #[must_use]
    pub fn probabilities_of(
        &self,
        region: &crate::regions::Region,
        features: &[f64],
        classes: ClassCondition,
    ) -> Vec<f64> {
        if region.class_scores_under(classes) {
            scores(region)
        } else {
            self.probabilities(features)
        }
    }

    /// P_C of a region's samples as the energy uses it: its own class scores where it has
    /// them, else the classifier's on its region features.
    #[must_use]
    pub fn probabilities_of_samples(&self, region: &RegionSamples) -> Vec<f64> {
        match &region.class_scores {
            Some(s) => s.iter().map(|&p| f64::from(p)).collect(),
            None => self.probabilities(&region.features),
        }
    }

    /// Accuracy and confusion of P_C as inference uses it (the structure gate included).
    #[must_use]
    pub fn evaluate<S: Borrow<FrameSamples>>(&self, frames: &[S]) -> Evaluation {
        let (x, y) = samples(frames);
        Evaluation::new(
            self.model.labels.clone(),
            x.iter()
                .zip(y)
                .map(|(r, l)| (l, super::logistic::argmax(&self.probabilities(r)))),
        )
    }

    pub fn check(&self) -> Result<(), LearnError> {
        self.model.check()?;
        if self.model.feature_names != class_feature_names() {
            return Err(LearnError::Invalid(
                "class model: features differ from this build's region features".into(),
            ));
        }
        Ok(())
    }
}

/// A region's own class scores as P_C.
fn scores(region: &crate::regions::Region) -> Vec<f64> {
    region.class_probs.iter().map(|&p| f64::from(p)).collect()
}
