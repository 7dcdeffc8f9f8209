//! Trains the learned parts from frames' samples ([`FrameSamples`]) with a held-out split:
//! what `support-graph train` and the benchmark share.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::classes::{ClassClassifier, ClassFit};
use super::colours::ColourClassifier;
use super::forest::ForestConfig;
use super::logistic::FitConfig;
use super::priors::Priors;
use super::samples::FrameSamples;
use super::scenes::{SceneClassifier, SceneConfig};
use super::support::SupportClassifier;
use super::{AnnotationRecord, Evaluation, LearnError, ModelFile, ModelKind, TrainingRecord};

/// The most visual words a scene codebook may have (the shipped models have 128).
pub const MAX_WORDS: usize = 4096;

/// What to train and how.
#[derive(Clone, Debug)]
pub struct TrainConfig {
    /// The dataset, as the models' files will name it.
    pub dataset: String,
    /// The models to train (the scene classifier trains a class classifier for its object
    /// presence whether or not the class classifier is among them).
    pub kinds: Vec<ModelKind>,
    /// The logistic regressions of D_SP and the colours.
    pub fit: FitConfig,
    /// P_C's model: a random forest by default.
    pub classes: ClassFit,
    /// The scene classifier's logistic regressions (many more features than frames).
    pub scene_fit: FitConfig,
    pub scene: SceneConfig,
    /// The priors' Laplace smoothing.
    pub smoothing: f64,
}

impl TrainConfig {
    /// The settings `support-graph train` uses by default (those of the shipped models), for
    /// the models `kinds`.
    #[must_use]
    pub fn new(dataset: String, kinds: Vec<ModelKind>) -> Self {
        let fit = FitConfig {
            l2: 1e-3,
            balanced: false,
            ..FitConfig::default()
        };
        Self {
            dataset,
            kinds,
            fit,
            classes: ClassFit::Forest(ForestConfig::default()),
            scene_fit: FitConfig { l2: 1.0, ..fit },
            scene: SceneConfig {
                words: 128,
                ..SceneConfig::default()
            },
            smoothing: 1.0,
        }
    }

    /// Refuses settings whose models could not be written or read back: a penalty that is not
    /// a number or is negative, a smoothing that is not positive, no visual words or more
    /// than [`MAX_WORDS`].
    pub fn check(&self) -> Result<(), LearnError> {
        let penalty = |l2: f64| l2.is_finite() && l2 >= 0.0;
        let class_fit = match &self.classes {
            ClassFit::Logistic(f) => Some(f),
            ClassFit::Forest(_) => None,
        };
        if !penalty(self.fit.l2)
            || !penalty(self.scene_fit.l2)
            || class_fit.is_some_and(|f| !penalty(f.l2))
        {
            return Err(LearnError::Invalid(
                "an L2 penalty must be zero or a positive number".into(),
            ));
        }
        if !(self.smoothing.is_finite() && self.smoothing > 0.0) {
            return Err(LearnError::Invalid(format!(
                "the priors' smoothing {} must be a positive number",
                self.smoothing
            )));
        }
        if !(1..=MAX_WORDS).contains(&self.scene.words) {
            return Err(LearnError::Invalid(format!(
                "the scene classifier's visual words {}: from 1 to {MAX_WORDS}",
                self.scene.words
            )));
        }
        Ok(())
    }

    /// [`Self::new`] with all five models.
    #[must_use]
    pub fn all(dataset: String) -> Self {
        Self::new(
            dataset,
            vec![
                ModelKind::Support,
                ModelKind::Classes,
                ModelKind::Scenes,
                ModelKind::Colours,
                ModelKind::Priors,
            ],
        )
    }

    fn wants(&self, kind: ModelKind) -> bool {
        self.kinds.contains(&kind)
    }
}

/// A trained model with its held-out figures.
#[derive(Clone, Debug)]
pub struct Trained<T> {
    pub model: T,
    /// On the held-out frames' samples (`None` for the priors, which count every frame).
    pub held_out: Option<Evaluation>,
    /// Frames fitted on and frames held out.
    pub frames: usize,
    pub held_out_frames: usize,
    /// Seconds the fit and the held-out evaluation took.
    pub seconds: f64,
    /// When it finished (RFC 3339, UTC).
    pub finished: String,
}

impl<T: Serialize + DeserializeOwned + Clone> Trained<T> {
    /// Held-out accuracy, where there were held-out samples.
    #[must_use]
    pub fn accuracy(&self) -> Option<f64> {
        self.held_out
            .as_ref()
            .filter(|e| e.total() > 0)
            .map(Evaluation::accuracy)
    }

    /// The model's file: what it is, what it was trained on and how it scored.
    #[must_use]
    pub fn file(&self, kind: ModelKind, trained_on: String, dataset: &str) -> ModelFile<T> {
        self.file_with(kind, trained_on, dataset, None)
    }

    /// [`Self::file`] recording the annotation folder it was trained from.
    #[must_use]
    pub fn file_with(
        &self,
        kind: ModelKind,
        trained_on: String,
        dataset: &str,
        annotations: Option<AnnotationRecord>,
    ) -> ModelFile<T> {
        ModelFile::new(kind, trained_on, self.accuracy(), self.model.clone()).with_training(
            TrainingRecord {
                dataset: dataset.to_owned(),
                frames: self.frames,
                held_out_frames: self.held_out_frames,
                finished: self.finished.clone(),
                seconds: self.seconds,
                annotations,
            },
        )
    }
}

/// Every model [`train_all`] trained (those not asked for are `None`).
#[derive(Clone, Debug)]
pub struct TrainedModels {
    /// The dataset, as given in [`TrainConfig::dataset`].
    pub dataset: String,
    pub support: Option<Trained<SupportClassifier>>,
    pub classes: Option<Trained<ClassClassifier>>,
    pub scenes: Option<Trained<SceneClassifier>>,
    pub colours: Option<Trained<ColourClassifier>>,
    /// Counted over every frame given, held-out ones included; its sources name the dataset
    /// where frames were counted.
    pub priors: Option<Trained<Priors>>,
    /// The annotation folder the models were trained from, if any (recorded in each file).
    pub annotations: Option<AnnotationRecord>,
}

impl TrainedModels {
    /// Saves the model of `kind`, if trained, to `path` (atomically); returns whether it was.
    pub fn save(&self, kind: ModelKind, path: &Path) -> Result<bool, LearnError> {
        let d = &self.dataset;
        let a = || self.annotations.clone();
        match kind {
            ModelKind::Support => self
                .support
                .as_ref()
                .map(|t| t.file_with(kind, d.clone(), d, a()).save(path)),
            ModelKind::Classes => self
                .classes
                .as_ref()
                .map(|t| t.file_with(kind, d.clone(), d, a()).save(path)),
            ModelKind::Scenes => self
                .scenes
                .as_ref()
                .map(|t| t.file_with(kind, d.clone(), d, a()).save(path)),
            ModelKind::Colours => self
                .colours
                .as_ref()
                .map(|t| t.file_with(kind, d.clone(), d, a()).save(path)),
            ModelKind::Priors => self.priors.as_ref().map(|t| {
                t.file_with(kind, t.model.sources.join("; "), d, a())
                    .save(path)
            }),
        }
        .transpose()
        .map(|saved| saved.is_some())
    }

    /// Saves every trained model in `dir` (created if needed) as `KIND-model.json`, the
    /// shipped defaults' names; returns the files written.
    pub fn save_all(&self, dir: &Path) -> Result<Vec<PathBuf>, LearnError> {
        std::fs::create_dir_all(dir).map_err(|e| LearnError::Model {
            path: dir.to_path_buf(),
            message: format!("creating the models folder: {e}"),
        })?;
        let mut written = Vec::new();
        for kind in [
            ModelKind::Support,
            ModelKind::Classes,
            ModelKind::Scenes,
            ModelKind::Colours,
            ModelKind::Priors,
        ] {
            let path = dir.join(kind.asset_file());
            if self.save(kind, &path)? {
                written.push(path);
            }
        }
        Ok(written)
    }
}

/// An empty training set named: which model, and from how many frames.
fn name_empty(e: LearnError, kind: ModelKind, train: usize, held_out: usize) -> LearnError {
    match e {
        LearnError::EmptyTrainingSet => LearnError::Invalid(format!(
            "the {} model has nothing to learn from: {train} training frames ({held_out} more \
             held out, every fifth) give no samples of what it learns (too few frames, or \
             frames without that truth)",
            kind.name()
        )),
        other => other,
    }
}

/// Fits `f` and evaluates it, timed.
fn timed<T>(
    frames: usize,
    held_out_frames: usize,
    fit: impl FnOnce() -> Result<(T, Option<Evaluation>), LearnError>,
) -> Result<Trained<T>, LearnError> {
    let start = Instant::now();
    let (model, held_out) = fit()?;
    Ok(Trained {
        model,
        held_out,
        frames,
        held_out_frames,
        seconds: start.elapsed().as_secs_f64(),
        finished: crate::util::now_rfc3339(),
    })
}

/// Trains the models of `cfg.kinds` on the samples whose frame index is not `held_out`, and
/// measures each (but the priors) on the held-out ones. The priors count every frame given.
/// The same samples give the same models, bit for bit, whatever their order of preparation.
pub fn train_all(
    samples: &[FrameSamples],
    held_out: impl Fn(usize) -> bool,
    cfg: &TrainConfig,
) -> Result<TrainedModels, LearnError> {
    cfg.check()?;
    let (test, train): (Vec<&FrameSamples>, Vec<&FrameSamples>) =
        samples.iter().partition(|s| held_out(s.index));
    let (n, m) = (train.len(), test.len());
    let support = cfg
        .wants(ModelKind::Support)
        .then(|| {
            timed(n, m, || {
                let model = SupportClassifier::train(&train, &cfg.fit)?;
                let e = model.evaluate(&test);
                Ok((model, Some(e)))
            })
            .map_err(|e| name_empty(e, ModelKind::Support, n, m))
        })
        .transpose()?;
    let needs_classes = cfg.wants(ModelKind::Classes) || cfg.wants(ModelKind::Scenes);
    let classes = needs_classes
        .then(|| {
            timed(n, m, || {
                let model = ClassClassifier::train(&train, &cfg.classes)?;
                let mut e = model.evaluate(&test);
                e.without_depth = model.evaluate_without_depth(&test).map(Box::new);
                Ok((model, Some(e)))
            })
            .map_err(|e| name_empty(e, ModelKind::Classes, n, m))
        })
        .transpose()?;
    let scenes = match (&classes, cfg.wants(ModelKind::Scenes)) {
        // The object presence reads P_C of the regions: from the class classifier of the
        // same training frames.
        (Some(c), true) => Some(
            timed(n, m, || {
                let model = SceneClassifier::train(&train, &c.model, &cfg.scene, &cfg.scene_fit)?;
                let e = model.evaluate(&test, &c.model);
                Ok((model, Some(e)))
            })
            .map_err(|e| name_empty(e, ModelKind::Scenes, n, m))?,
        ),
        _ => None,
    };
    let colours = cfg
        .wants(ModelKind::Colours)
        .then(|| {
            timed(n, m, || {
                let model = ColourClassifier::train(&train, &cfg.fit)?;
                let e = model.evaluate(&test);
                Ok((model, Some(e)))
            })
            .map_err(|e| name_empty(e, ModelKind::Colours, n, m))
        })
        .transpose()?;
    let priors = cfg
        .wants(ModelKind::Priors)
        .then(|| {
            timed(n + m, 0, || {
                let mut p = Priors::empty(cfg.smoothing);
                if !samples.is_empty() {
                    // Priors are counts; every frame counts, held-out ones included.
                    p.add_frames(samples);
                    p.sources
                        .push(format!("{} ({} frames)", cfg.dataset, samples.len()));
                }
                Ok((p, None))
            })
        })
        .transpose()?;
    Ok(TrainedModels {
        dataset: cfg.dataset.clone(),
        support,
        classes: classes.filter(|_| cfg.wants(ModelKind::Classes)),
        scenes,
        colours,
        priors,
        annotations: None,
    })
}
