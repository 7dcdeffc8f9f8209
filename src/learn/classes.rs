//! The region class classifier P_C for regions without detector scores: a random forest (or,
//! in older model files, a multinomial logistic regression) on the region features of
//! [`crate::features::region`] over the working classes, behind the structure gate.

use std::borrow::Borrow;

use serde::{Deserialize, Serialize};

use crate::features::colour::colour_features;
use crate::features::region::{region_feature_names, region_features_with_colour};
use crate::features::structure::{GateInputs, STRUCTURE_FEATURE_NAMES, StructureGate};
use crate::frame::classes::ClassList;
use crate::regions::ClassCondition;

use super::calibration::Reliability;
use super::forest::{ForestConfig, RandomForest};
use super::logistic::{FitConfig, LogisticModel};
use super::samples::{FrameSamples, RegionSamples};
use super::{Evaluation, LearnError};

/// A trained P_C.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ClassClassifierFile", into = "ClassClassifierFile")]
pub struct ClassClassifier {
    pub model: ClassModel,
    /// Working class ids never seen in training: they get only the smoothing floor.
    pub unseen: Vec<u16>,
    /// How the model's probabilities are calibrated before the structure gate; none in
    /// older files.
    pub calibration: Option<Calibration>,
    /// P_C of regions without depth ([`WithoutDepth`]); none in older files and for a
    /// logistic P_C, where such regions take the training means of their missing features.
    pub without_depth: Option<WithoutDepth>,
}

/// P_C of a region without depth (a window, a screen, a far ceiling or a picture under glass,
/// where the Kinect returns nothing): a forest on the features that need no depth (image
/// position and size, colour), trained on every training region with its depth withheld, and
/// calibrated as [`Calibration`] says. Without it such a region would read as the training
/// means of its geometry: an average region, which P_C calls a chair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WithoutDepth {
    pub forest: RandomForest,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Calibration>,
}

/// The model of P_C's classes: a random forest (what `train` fits) or a multinomial
/// logistic regression (model files written before, `train --class-model logistic`).
#[derive(Clone, Debug, PartialEq)]
pub enum ClassModel {
    Forest(RandomForest),
    Logistic(LogisticModel),
}

/// [`ClassClassifier`] as saved: the model under its kind's name, `forest`, or `model` for
/// a logistic regression (as files written before forests were). Read field by field, so a
/// large forest is not buffered as serde's internally tagged or flattened forms would.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct ClassClassifierFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    forest: Option<RandomForest>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    model: Option<LogisticModel>,
    unseen: Vec<u16>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    calibration: Option<Calibration>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    without_depth: Option<WithoutDepth>,
}

impl TryFrom<ClassClassifierFile> for ClassClassifier {
    type Error = String;

    fn try_from(f: ClassClassifierFile) -> Result<Self, String> {
        let model = match (f.forest, f.model) {
            (Some(forest), None) => ClassModel::Forest(forest),
            (None, Some(m)) => ClassModel::Logistic(m),
            _ => {
                return Err(
                    "a class model holds exactly one of `forest` and `model` (a logistic regression)"
                        .into(),
                );
            }
        };
        Ok(Self {
            model,
            unseen: f.unseen,
            calibration: f.calibration,
            without_depth: f.without_depth,
        })
    }
}

impl From<ClassClassifier> for ClassClassifierFile {
    fn from(c: ClassClassifier) -> Self {
        let (forest, model) = match c.model {
            ClassModel::Forest(f) => (Some(f), None),
            ClassModel::Logistic(m) => (None, Some(m)),
        };
        Self {
            forest,
            model,
            unseen: c.unseen,
            calibration: c.calibration,
            without_depth: c.without_depth,
        }
    }
}

/// Which model P_C fits, with its settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ClassFit {
    Forest(ForestConfig),
    Logistic(FitConfig),
}

impl ClassModel {
    /// The label names (the working classes), in order.
    #[must_use]
    pub fn labels(&self) -> &[String] {
        match self {
            ClassModel::Forest(f) => &f.labels,
            ClassModel::Logistic(m) => &m.labels,
        }
    }

    /// The feature names, in order.
    #[must_use]
    pub fn feature_names(&self) -> &[String] {
        match self {
            ClassModel::Forest(f) => &f.feature_names,
            ClassModel::Logistic(m) => &m.feature_names,
        }
    }

    /// P(class | features) for every working class.
    #[must_use]
    pub fn predict(&self, row: &[f64]) -> Vec<f64> {
        match self {
            ClassModel::Forest(f) => f.predict(row),
            ClassModel::Logistic(m) => m.predict(row),
        }
    }

    fn check(&self) -> Result<(), LearnError> {
        match self {
            ClassModel::Forest(f) => f.check(),
            ClassModel::Logistic(m) => m.check(),
        }
    }
}

/// The calibration of P_C: p_k ∝ ((1 - smoothing) p_k + smoothing / K)^(1 / temperature),
/// both chosen for the lowest log-loss on a fifth of the training frames, the model fitted
/// on the others. A temperature below 1 sharpens a forest's averaged leaves, which are
/// less confident than they are right (temperature scaling, Guo et al. 2017); smoothing
/// lifts the classes a forest's leaves give exactly zero, which the energy would read as
/// impossible.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub smoothing: f64,
    pub temperature: f64,
}

impl Calibration {
    fn apply(self, p: &mut [f64]) {
        let even = self.smoothing / p.len().max(1) as f64;
        for v in p.iter_mut() {
            *v = ((1.0 - self.smoothing) * *v + even).powf(1.0 / self.temperature);
        }
        let s: f64 = p.iter().sum();
        if s > 0.0 {
            for v in p.iter_mut() {
                *v /= s;
            }
        }
    }
}

/// The smoothing shares and temperatures tried (see [`Calibration`]).
const SMOOTHING_GRID: [f64; 8] = [0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5];
const TEMPERATURE_GRID: [f64; 9] = [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.2];

/// Region features P_C does not read, though they are computed for every region: those whose
/// real median lies more than one generated standard deviation from the generated rooms'
/// (`support-graph domain-gap` on the shared real frames against `synth:7:40`, the aim of
/// issue 35's generator), which a model fitted on generated rooms would read as evidence it
/// never saw. The brightness spread within a region (real median 1.9 generated sd above the
/// generated rooms' with their material patterns); and `touches_border`: NYUv2's labels
/// leave a band without labels or depth along the image border, so no real label region
/// touches the border while half of the generated ones do. The colour spreads in a and b lie
/// within 0.2 sd and are read.
pub const CLASS_FEATURES_LEFT_OUT: [&str; 2] = ["colour_std_l", "touches_border"];

/// The classes that lie in a wall's plane: thin, vertical, with nothing of the room behind
/// them, as a wall is. The structure gate's wall mass goes to them and the wall as P_C's
/// model shares it among them ([`StructureGate::apply`]).
pub const IN_WALL_PLANE: [&str; 5] = ["door", "curtain", "mirror", "whiteboard", "picture"];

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

/// The geometric features of a region that need no depth: its box in the image and its
/// size in pixels.
const IMAGE_GEOMETRY: [&str; 5] = [
    "centre_x",
    "centre_y",
    "box_width",
    "box_height",
    "log_pixels",
];

/// The positions in [`region_feature_names`] of the features [`WithoutDepth`] reads: those
/// P_C reads that need no depth ([`IMAGE_GEOMETRY`] and colour).
fn depth_free_columns() -> &'static [usize] {
    static COLUMNS: std::sync::OnceLock<Vec<usize>> = std::sync::OnceLock::new();
    COLUMNS.get_or_init(|| {
        let all = region_feature_names();
        class_columns()
            .iter()
            .copied()
            .filter(|&i| IMAGE_GEOMETRY.contains(&all[i].as_str()) || all[i].starts_with("colour_"))
            .collect()
    })
}

/// The names of the features [`WithoutDepth`] reads, in order.
#[must_use]
pub fn depth_free_feature_names() -> Vec<String> {
    let all = region_feature_names();
    depth_free_columns()
        .iter()
        .map(|&i| all[i].clone())
        .collect()
}

/// The features [`WithoutDepth`] reads of a region's features.
fn depth_free_row(features: &[f64]) -> Vec<f64> {
    depth_free_columns()
        .iter()
        .map(|&i| features.get(i).copied().unwrap_or(f64::NAN))
        .collect()
}

/// Whether a region's features (all of [`region_feature_names`]) come from depth: its
/// height above the floor is known.
fn has_depth(features: &[f64]) -> bool {
    position("bottom")
        .and_then(|i| features.get(i))
        .is_some_and(|v| v.is_finite())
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

/// The frames of P_C's calibration (every fifth) and the others.
fn calibration_split<S: Borrow<FrameSamples>>(
    frames: &[S],
) -> (Vec<&FrameSamples>, Vec<&FrameSamples>) {
    let part = |held: bool| -> Vec<&FrameSamples> {
        frames
            .iter()
            .enumerate()
            .filter(|(i, _)| (i % 5 == 4) == held)
            .map(|(_, f)| f.borrow())
            .collect()
    };
    (part(true), part(false))
}

/// The [`Calibration`] of the grids with the lowest mean log-loss of `probabilities` on the
/// rows `x` with labels `y`.
fn best_calibration(
    x: &[Vec<f64>],
    y: &[usize],
    probabilities: impl Fn(&[f64], Calibration) -> Vec<f64>,
) -> Option<Calibration> {
    let mut best = (f64::INFINITY, None);
    for smoothing in SMOOTHING_GRID {
        for temperature in TEMPERATURE_GRID {
            let cal = Calibration {
                smoothing,
                temperature,
            };
            let loss = x
                .iter()
                .zip(y)
                .map(|(r, &l)| -probabilities(r, cal)[l].max(1e-12).ln())
                .sum::<f64>()
                / x.len().max(1) as f64;
            if loss < best.0 {
                best = (loss, Some(cal));
            }
        }
    }
    best.1
}

/// `p` floored at [`PROBABILITY_FLOOR`] and renormalised.
fn floored(mut p: Vec<f64>) -> Vec<f64> {
    for v in &mut p {
        *v = v.max(PROBABILITY_FLOOR);
    }
    let s: f64 = p.iter().sum();
    if s > 0.0 {
        for v in &mut p {
            *v /= s;
        }
    }
    p
}

impl WithoutDepth {
    /// Fits the forest on every labelled region of `frames` with its depth withheld (the
    /// features of [`depth_free_feature_names`]), and calibrates it on every fifth frame,
    /// fitted on the others, as P_C is.
    fn train<S: Borrow<FrameSamples>>(
        frames: &[S],
        cfg: &ForestConfig,
    ) -> Result<Self, LearnError> {
        let mut w = Self {
            forest: Self::fit(frames, cfg)?,
            calibration: None,
        };
        let (check, rest) = calibration_split(frames);
        let (x, y) = samples(&check);
        if !x.is_empty() && !samples(&rest).0.is_empty() {
            let part = Self {
                forest: Self::fit(&rest, cfg)?,
                calibration: None,
            };
            w.calibration = best_calibration(&x, &y, |r, cal| part.probabilities(r, Some(cal)));
        }
        Ok(w)
    }

    fn fit<S: Borrow<FrameSamples>>(
        frames: &[S],
        cfg: &ForestConfig,
    ) -> Result<RandomForest, LearnError> {
        let (x, y) = samples(frames);
        let mut x: Vec<Vec<f64>> = x.iter().map(|r| depth_free_row(r)).collect();
        super::logistic::impute_missing(&mut x);
        let labels = ClassList::builtin()
            .working
            .iter()
            .map(|c| c.name.clone())
            .collect();
        RandomForest::fit(&x, &y, labels, depth_free_feature_names(), cfg)
    }

    /// P_C of a region from its features that need no depth (all of
    /// [`region_feature_names`] given), calibrated by `calibration`.
    #[must_use]
    pub fn probabilities(&self, features: &[f64], calibration: Option<Calibration>) -> Vec<f64> {
        let mut p = self.forest.predict(&depth_free_row(features));
        if let Some(c) = calibration {
            c.apply(&mut p);
        }
        floored(p)
    }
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

    /// Fits on the labelled regions of the frames' samples. A forest's P_C is calibrated
    /// and gets its [`WithoutDepth`] part.
    pub fn train<S: Borrow<FrameSamples>>(
        frames: &[S],
        fit: &ClassFit,
    ) -> Result<Self, LearnError> {
        let mut c = Self::fit(frames, fit)?;
        if let ClassFit::Forest(cfg) = fit {
            c.calibration = Self::calibrate(frames, fit)?;
            c.without_depth = Some(WithoutDepth::train(frames, cfg)?);
        }
        Ok(c)
    }

    /// The [`Calibration`] of the grids with the lowest mean log-loss of P_C (the gate
    /// included) on every fifth of `frames`, the model fitted on the others; none where
    /// there are too few frames to hold a fifth out.
    fn calibrate<S: Borrow<FrameSamples>>(
        frames: &[S],
        fit: &ClassFit,
    ) -> Result<Option<Calibration>, LearnError> {
        let (check, rest) = calibration_split(frames);
        let (x, y) = samples(&check);
        if x.is_empty() || samples(&rest).0.is_empty() {
            return Ok(None);
        }
        let c = Self::fit(&rest, fit)?;
        Ok(best_calibration(&x, &y, |r, cal| {
            c.with_depth(r, Some(cal))
        }))
    }

    /// The model fitted on the frames' labelled regions, without smoothing.
    fn fit<S: Borrow<FrameSamples>>(frames: &[S], fit: &ClassFit) -> Result<Self, LearnError> {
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
        let labels = cl.working.iter().map(|c| c.name.clone()).collect();
        let model = match fit {
            ClassFit::Forest(cfg) => {
                ClassModel::Forest(RandomForest::fit(&x, &y, labels, names, cfg)?)
            }
            ClassFit::Logistic(cfg) => {
                ClassModel::Logistic(LogisticModel::fit(&x, &y, labels, names, cfg)?)
            }
        };
        Ok(Self {
            model,
            unseen,
            calibration: None,
            without_depth: None,
        })
    }

    /// P_C over the working classes (index = id - 1), floored at [`PROBABILITY_FLOOR`] and
    /// renormalised. Where the region has depth, the geometric first stage
    /// ([`StructureGate`]) decides how much of the mass goes to floor, wall and ceiling, and
    /// the model shares the rest among the other classes; where it has none, its
    /// [`WithoutDepth`] part (if any) decides from the image alone.
    #[must_use]
    pub fn probabilities(&self, features: &[f64]) -> Vec<f64> {
        match &self.without_depth {
            Some(w) if !has_depth(features) => w.probabilities(features, w.calibration),
            _ => self.with_depth(features, self.calibration),
        }
    }

    /// P_C of the model and the structure gate, calibrated by `calibration`.
    fn with_depth(&self, features: &[f64], calibration: Option<Calibration>) -> Vec<f64> {
        let mut p = self.model.predict(&class_row(features));
        if let Some(c) = calibration {
            c.apply(&mut p);
        }
        if let Some(gate) = self.gate(features) {
            let cl = ClassList::builtin();
            let id = |name: &str| cl.working_id(name).map(|c| usize::from(c) - 1);
            if let (Some(f), Some(w), Some(c)) = (id("floor"), id("wall"), id("ceiling")) {
                let plane: Vec<usize> = IN_WALL_PLANE.iter().filter_map(|n| id(n)).collect();
                return gate.apply(&p, [f, w, c], &plane, PROBABILITY_FLOOR);
            }
        }
        floored(p)
    }

    /// The structure gate of a region's features (all of [`region_feature_names`]), where
    /// the region has depth.
    #[must_use]
    pub fn gate(&self, features: &[f64]) -> Option<StructureGate> {
        let at =
            |name: &str| -> Option<f64> { position(name).and_then(|i| features.get(i).copied()) };
        let mut structure = [0.0; 5];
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

    /// Accuracy, confusion and reliability of P_C as inference uses it (the structure gate
    /// included).
    #[must_use]
    pub fn evaluate<S: Borrow<FrameSamples>>(&self, frames: &[S]) -> Evaluation {
        let (x, y) = samples(frames);
        let p: Vec<Vec<f64>> = x.iter().map(|r| self.probabilities(r)).collect();
        let mut e = Evaluation::new(
            self.model.labels().to_vec(),
            p.iter()
                .zip(&y)
                .map(|(p, &l)| (l, super::logistic::argmax(p))),
        );
        e.reliability = Some(Reliability::new(
            p.iter().zip(&y).map(|(p, &l)| (p.as_slice(), l)),
        ));
        e
    }

    /// Accuracy of P_C on the frames' labelled regions with their depth withheld: its
    /// [`WithoutDepth`] part's, where it has one.
    #[must_use]
    pub fn evaluate_without_depth<S: Borrow<FrameSamples>>(
        &self,
        frames: &[S],
    ) -> Option<Evaluation> {
        let w = self.without_depth.as_ref()?;
        let (x, y) = samples(frames);
        Some(Evaluation::new(
            self.model.labels().to_vec(),
            x.iter().zip(&y).map(|(r, &l)| {
                (
                    l,
                    super::logistic::argmax(&w.probabilities(r, w.calibration)),
                )
            }),
        ))
    }

    pub fn check(&self) -> Result<(), LearnError> {
        self.model.check()?;
        if let Some(c) = self.calibration {
            check_calibration(c)?;
        }
        if let Some(w) = &self.without_depth {
            w.forest.check().map_err(|e| {
                LearnError::Invalid(format!(
                    "class model, the part for regions without depth: {e}"
                ))
            })?;
            if w.forest.feature_names != depth_free_feature_names()
                || w.forest.labels != self.model.labels()
            {
                return Err(LearnError::Invalid(
                    "class model: the part for regions without depth reads other features or \
                     labels than this build's"
                        .into(),
                ));
            }
            if let Some(c) = w.calibration {
                check_calibration(c)?;
            }
        }
        if self.model.feature_names() != class_feature_names() {
            return Err(LearnError::Invalid(
                "class model: features differ from this build's region features".into(),
            ));
        }
        let working = &ClassList::builtin().working;
        if self.model.labels().len() != working.len()
            || self
                .model
                .labels()
                .iter()
                .zip(working)
                .any(|(l, c)| *l != c.name)
        {
            return Err(LearnError::Invalid(format!(
                "class model: {} labels, not the {} working classes of assets/classes.json",
                self.model.labels().len(),
                working.len()
            )));
        }
        Ok(())
    }
}

/// A calibration out of range refused.
fn check_calibration(c: Calibration) -> Result<(), LearnError> {
    if (0.0..1.0).contains(&c.smoothing) && (0.01..=100.0).contains(&c.temperature) {
        Ok(())
    } else {
        Err(LearnError::Invalid(format!(
            "class model: calibration smoothing {} (0 to 1) or temperature {} (0.01 to 100) out of range",
            c.smoothing, c.temperature
        )))
    }
}

/// A region's own class scores as P_C.
fn scores(region: &crate::regions::Region) -> Vec<f64> {
    region.class_probs.iter().map(|&p| f64::from(p)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::forest::{Node, Tree};

    fn forest() -> ClassClassifier {
        let names = class_feature_names();
        let labels: Vec<String> = ClassList::builtin()
            .working
            .iter()
            .map(|c| c.name.clone())
            .collect();
        ClassClassifier {
            model: ClassModel::Forest(RandomForest {
                labels,
                fill: vec![0.0; names.len()],
                feature_names: names,
                trees: vec![Tree {
                    nodes: vec![Node::Leaf(vec![(6, 1.0)])],
                }],
            }),
            unseen: vec![],
            calibration: Some(Calibration {
                smoothing: 0.2,
                temperature: 0.6,
            }),
            without_depth: None,
        }
    }

    /// A forest is saved under `forest`, a logistic regression under `model` (so files
    /// written before forests still load); a file with both or neither is refused.
    #[test]
    fn class_model_files_name_their_kind() {
        let c = forest();
        c.check().expect("consistent");
        let json = serde_json::to_value(&c).expect("json");
        assert!(json.get("forest").is_some() && json.get("model").is_none());
        let back: ClassClassifier = serde_json::from_value(json.clone()).expect("read");
        assert_eq!(back, c);
        let mut both = json.clone();
        both["model"] = both["forest"].clone();
        assert!(serde_json::from_value::<ClassClassifier>(both).is_err());
        let mut neither = json;
        neither.as_object_mut().expect("object").remove("forest");
        assert!(serde_json::from_value::<ClassClassifier>(neither).is_err());
    }

    /// Calibration keeps the ranking and the sum, and a calibration out of range is refused.
    #[test]
    fn calibration_keeps_the_ranking() {
        let mut p = vec![0.5, 0.3, 0.2, 0.0];
        Calibration {
            smoothing: 0.2,
            temperature: 0.6,
        }
        .apply(&mut p);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(
            p[0] > p[1] && p[1] > p[2] && p[2] > p[3] && p[3] > 0.0,
            "{p:?}"
        );
        let mut bad = forest();
        bad.calibration = Some(Calibration {
            smoothing: 1.5,
            temperature: 0.6,
        });
        assert!(bad.check().is_err());
        bad.calibration = Some(Calibration {
            smoothing: 0.1,
            temperature: 0.0,
        });
        assert!(bad.check().is_err());
    }

    /// A region without depth takes P_C from the part for regions without depth, a region
    /// with depth from the main model; a part reading other features is refused.
    #[test]
    fn regions_without_depth_take_the_image_only_part() {
        let mut c = forest();
        let labels = c.model.labels().to_vec();
        let names = depth_free_feature_names();
        assert!(
            names
                .iter()
                .all(|n| !STRUCTURE_FEATURE_NAMES.contains(&n.as_str())
                    && !CLASS_FEATURES_LEFT_OUT.contains(&n.as_str())
                    && n != "bottom"
                    && n != "distance")
        );
        assert!(
            names.contains(&"centre_y".to_owned()) && names.contains(&"colour_mean_l".to_owned())
        );
        c.without_depth = Some(WithoutDepth {
            forest: RandomForest {
                labels,
                fill: vec![0.0; names.len()],
                feature_names: names,
                trees: vec![Tree {
                    nodes: vec![Node::Leaf(vec![(2, 1.0)])],
                }],
            },
            calibration: None,
        });
        c.check().expect("consistent");
        let all = region_feature_names();
        let mut with_depth = vec![0.5; all.len()];
        let argmax = |p: &[f64]| super::super::logistic::argmax(p);
        // Far from the floor and small: no structure class, so the main model decides.
        with_depth[position("bottom").expect("bottom")] = 0.7;
        assert_eq!(argmax(&c.probabilities(&with_depth)), 6);
        let mut without = with_depth.clone();
        for name in ["bottom", "top", "height", "distance"] {
            without[position(name).expect("named")] = f64::NAN;
        }
        assert_eq!(argmax(&c.probabilities(&without)), 2);
        let back: ClassClassifier =
            serde_json::from_value(serde_json::to_value(&c).expect("json")).expect("read");
        assert_eq!(back, c);
        if let Some(w) = &mut c.without_depth {
            w.forest.feature_names.pop();
            w.forest.fill.pop();
        }
        assert!(c.check().is_err());
    }

    /// A model over other labels than the working classes is refused: inference indexes
    /// P_C by working class.
    #[test]
    fn a_model_of_other_labels_is_refused() {
        let mut c = forest();
        if let ClassModel::Forest(f) = &mut c.model {
            f.labels.truncate(3);
        }
        assert!(c.check().is_err());
    }
}
