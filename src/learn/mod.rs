//! The learned parts of the energy: the support classifier D_SP, the region class classifier
//! P_C, the scene classifier D_SC, the priors P(class | scene) and P_SP, and the colour
//! attribute. Each is trained by `support-graph train ...`, saved as a versioned JSON model
//! ([`ModelFile`]) and shipped in `assets/` as a default trained on generated rooms.

pub mod calibration;
pub mod classes;
pub mod colours;
pub mod forest;
pub mod logistic;
pub mod pairs;
pub mod priors;
pub mod samples;
pub mod scenes;
pub mod support;
pub mod training;

pub use training::{TrainConfig, Trained, TrainedModels, train_all};

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize, de::DeserializeOwned};

use crate::frame::classes::ClassList;

/// Why learning, loading or applying a model failed.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    #[error("the training set is empty (no frames, or no samples of the kind this model learns)")]
    EmptyTrainingSet,
    #[error("training row {row}: feature {feature} is not finite (NaN or infinite)")]
    NonFinite { row: usize, feature: String },
    #[error("{0}")]
    Invalid(String),
    #[error("{path}: {message}")]
    Model { path: PathBuf, message: String },
    #[error(transparent)]
    Frame(#[from] crate::frame::FrameError),
    #[error("training cancelled")]
    Cancelled,
}

/// The format name of every model file.
pub const MODEL_FORMAT: &str = "support-graph/model";
/// The schema version of model files this build reads and writes.
pub const MODEL_VERSION: u32 = 2;

/// The five kinds of model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    Support,
    Classes,
    Scenes,
    Priors,
    Colours,
}

impl ModelKind {
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Support => "support",
            ModelKind::Classes => "classes",
            ModelKind::Scenes => "scenes",
            ModelKind::Priors => "priors",
            ModelKind::Colours => "colours",
        }
    }

    /// The shipped default's file name in `assets/` (`classes.json` there is the class
    /// list, so every model file is `KIND-model.json`).
    #[must_use]
    pub fn asset_file(self) -> String {
        format!("{}-model.json", self.name())
    }
}

/// A model as saved: the envelope says what it is and which class list it was trained on, so
/// that a model of another version or class list is refused rather than misread.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelFile<T> {
    pub format: String,
    pub version: u32,
    pub kind: ModelKind,
    /// The working class names, scene types and colours the model's indices refer to.
    pub classes: Vec<String>,
    pub scene_types: Vec<String>,
    pub colours: Vec<String>,
    /// What it was trained on, as given to the train command.
    pub trained_on: String,
    /// Held-out accuracy measured by the train command, if any.
    pub held_out_accuracy: Option<f64>,
    /// How it was trained: frames, when and how long (absent in files written before it
    /// was recorded, and in the shipped defaults, which `train all` reproduces byte for byte
    /// without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training: Option<TrainingRecord>,
    pub model: T,
}

/// What a model was trained on, recorded in its file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingRecord {
    /// The dataset, as given to the command.
    pub dataset: String,
    /// Frames the model was fitted on.
    pub frames: usize,
    /// Frames held out to measure it.
    pub held_out_frames: usize,
    /// When training finished (RFC 3339, UTC).
    pub finished: String,
    /// Seconds the fit took (after the frames' samples were prepared).
    pub seconds: f64,
    /// The annotation folder and authored frames it was trained on, where it was
    /// (`support_graph::annotate::training::train_from_annotations`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub annotations: Option<AnnotationRecord>,
}

impl<T: Serialize + DeserializeOwned> ModelFile<T> {
    #[must_use]
    pub fn new(
        kind: ModelKind,
        trained_on: String,
        held_out_accuracy: Option<f64>,
        model: T,
    ) -> Self {
        let cl = ClassList::builtin();
        Self {
            format: MODEL_FORMAT.into(),
            version: MODEL_VERSION,
            kind,
            classes: cl.working.iter().map(|c| c.name.clone()).collect(),
            scene_types: cl.scene_types.clone(),
            colours: cl.colours.clone(),
            trained_on,
            held_out_accuracy,
            training: None,
            model,
        }
    }

    /// The model file with its training record.
    #[must_use]
    pub fn with_training(mut self, record: TrainingRecord) -> Self {
        self.training = Some(record);
        self
    }

    /// Writes the model atomically, as compact JSON (the scene model is about 5,000 weights
    /// and two codebooks: indented, it would pass 2 MiB).
    pub fn save(&self, path: &Path) -> Result<(), LearnError> {
        let text = serde_json::to_string(self).map_err(|e| LearnError::Model {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        crate::util::write_atomic(path, text.as_bytes()).map_err(|e| LearnError::Model {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    /// Parses a model of `kind` from text, checking format, version, kind and class list.
    pub fn parse(text: &str, path: &Path, kind: ModelKind) -> Result<Self, LearnError> {
        let err = |message: String| LearnError::Model {
            path: path.to_path_buf(),
            message,
        };
        // The envelope first, the rest of the file skipped unread (a forest or a codebook is
        // megabytes of numbers, which a `serde_json::Value` of the whole file would hold
        // several times over in memory).
        let head: Head =
            serde_json::from_str(text).map_err(|e| err(format!("invalid JSON: {e}")))?;
        let field = |v: &Option<serde_json::Value>| v.clone().unwrap_or(serde_json::Value::Null);
        let (format_value, version_value, kind_value) =
            (field(&head.format), field(&head.version), field(&head.kind));
        let format = format_value.as_str().unwrap_or("");
        if format != MODEL_FORMAT {
            return Err(err(format!(
                "not a model file (format {format:?}, expected {MODEL_FORMAT:?})"
            )));
        }
        let version = version_value.as_u64().unwrap_or(0);
        if version != u64::from(MODEL_VERSION) {
            return Err(err(format!(
                "model version {version}, but this build reads version {MODEL_VERSION}: retrain it with `support-graph train {}`",
                kind.name()
            )));
        }
        let found = kind_value.as_str().unwrap_or("");
        if found != kind.name() {
            return Err(err(format!(
                "a {found:?} model, expected a {:?} model",
                kind.name()
            )));
        }
        let file: Self = serde_json::from_str(text).map_err(|e| err(format!("{e}")))?;
        let cl = ClassList::builtin();
        let names: Vec<&str> = cl.working.iter().map(|c| c.name.as_str()).collect();
        if file
            .classes
            .iter()
            .map(String::as_str)
            .ne(names.iter().copied())
            || file.scene_types != cl.scene_types
            || file.colours != cl.colours
        {
            return Err(err(
                "trained on another class list (working classes, scene types or colours differ from assets/classes.json): retrain it".into(),
            ));
        }
        Ok(file)
    }

    /// Reads a model of `kind` from a file.
    pub fn load(path: &Path, kind: ModelKind) -> Result<Self, LearnError> {
        let text =
            crate::util::output::read_regular_string(path).map_err(|e| LearnError::Model {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        Self::parse(&text, path, kind)
    }
}

/// The envelope of a model file, read before the rest: any JSON value for each field, the
/// other fields skipped.
#[derive(Deserialize)]
struct Head {
    #[serde(default)]
    format: Option<serde_json::Value>,
    #[serde(default)]
    version: Option<serde_json::Value>,
    #[serde(default)]
    kind: Option<serde_json::Value>,
}

/// Accuracy, per-label recall and the confusion table of a classifier on held-out samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub labels: Vec<String>,
    /// `confusion[truth][predicted]`.
    pub confusion: Vec<Vec<usize>>,
    /// How well the probabilities match the accuracy, where the evaluation measured it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reliability: Option<calibration::Reliability>,
    /// P_C's: the same samples with their depth withheld
    /// ([`classes::ClassClassifier::evaluate_without_depth`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub without_depth: Option<Box<Evaluation>>,
}

impl Evaluation {
    #[must_use]
    pub fn new(labels: Vec<String>, pairs: impl IntoIterator<Item = (usize, usize)>) -> Self {
        let k = labels.len();
        let mut confusion = vec![vec![0; k]; k];
        for (t, p) in pairs {
            if t < k && p < k {
                confusion[t][p] += 1;
            }
        }
        Self {
            labels,
            confusion,
            reliability: None,
            without_depth: None,
        }
    }

    #[must_use]
    pub fn total(&self) -> usize {
        self.confusion.iter().flatten().sum()
    }

    #[must_use]
    pub fn accuracy(&self) -> f64 {
        let right: usize = (0..self.labels.len()).map(|k| self.confusion[k][k]).sum();
        right as f64 / self.total().max(1) as f64
    }

    /// Recall of each label with its count of true samples (labels with none are left out).
    #[must_use]
    pub fn recalls(&self) -> Vec<(String, f64, usize)> {
        (0..self.labels.len())
            .filter_map(|k| {
                let n: usize = self.confusion[k].iter().sum();
                (n > 0).then(|| {
                    (
                        self.labels[k].clone(),
                        self.confusion[k][k] as f64 / n as f64,
                        n,
                    )
                })
            })
            .collect()
    }

    /// The confusion table as text, rows = truth, only labels that occur.
    #[must_use]
    pub fn table(&self) -> String {
        let used: Vec<usize> = (0..self.labels.len())
            .filter(|&k| {
                self.confusion[k].iter().sum::<usize>() > 0
                    || self.confusion.iter().any(|r| r[k] > 0)
            })
            .collect();
        let width = used
            .iter()
            .map(|&k| self.labels[k].len())
            .max()
            .unwrap_or(4)
            .max(5);
        let mut s = format!("{:>width$} |", "truth");
        for &k in &used {
            let _ = write!(s, " {:>5}", abbreviate(&self.labels[k]));
        }
        s.push_str(" | recall\n");
        for &t in &used {
            let n: usize = self.confusion[t].iter().sum();
            let _ = write!(s, "{:>width$} |", self.labels[t]);
            for &p in &used {
                let _ = write!(s, " {:>5}", self.confusion[t][p]);
            }
            let r = if n > 0 {
                self.confusion[t][t] as f64 / n as f64
            } else {
                f64::NAN
            };
            let _ = writeln!(s, " | {r:.3} ({n})");
        }
        s
    }
}

fn abbreviate(s: &str) -> String {
    s.chars().filter(|c| !c.is_whitespace()).take(5).collect()
}

/// Whether frame `index` is held out: every frame whose index is 4 mod 5 (20%), so that the
/// split is the same for every model and every run.
#[must_use]
pub fn is_held_out(index: usize) -> bool {
    index % 5 == 4
}

/// What an annotation-trained model set records of its training data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnnotationRecord {
    /// The annotation folder, as given.
    pub folder: String,
    /// Whether edited, unverified frames were taken.
    pub include_edited: bool,
    /// Names of the frames trained on by truth source, and counts of those skipped.
    pub verified: Vec<String>,
    pub edited: Vec<String>,
    pub dataset_frames: usize,
    pub skipped_frames: usize,
    pub warnings: usize,
}
