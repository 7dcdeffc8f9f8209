//! The model set the viewer infers with, a new one trained from the annotation folder in the
//! background, and the switch to it (issue 19, "the annotation loop"): after a switch,
//! inference runs again on the frames nobody has edited; edited and verified frames keep
//! their annotations untouched.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::sync::{Arc, Mutex};

use support_graph::learn::{ModelKind, TrainingRecord};
use support_graph::support::Models;

/// The kinds of model a set holds, in the order the Models window lists them.
pub const KINDS: [ModelKind; 5] = [
    ModelKind::Support,
    ModelKind::Classes,
    ModelKind::Scenes,
    ModelKind::Colours,
    ModelKind::Priors,
];

/// What a model file records of its training (its header: `trained_on`, the held-out
/// accuracy the train command measured, the training record).
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize)]
pub struct ModelHeader {
    #[serde(default)]
    pub trained_on: String,
    #[serde(default)]
    pub held_out_accuracy: Option<f64>,
    #[serde(default)]
    pub training: Option<TrainingRecord>,
}

/// A set of the five models with the name graphs record it by.
#[derive(Clone, Debug)]
pub struct ModelSet {
    /// "shipped", or the folder the set was loaded from.
    pub name: String,
    pub models: Arc<Models>,
    /// Each kind's header, where its file could be read ([`KINDS`] order).
    pub headers: Vec<(ModelKind, Option<ModelHeader>)>,
}

impl ModelSet {
    /// The shipped models, their headers read from `assets/`.
    pub fn shipped(models: Models) -> Self {
        Self {
            name: "shipped".into(),
            models: Arc::new(models),
            headers: headers(&support_graph::support::models::assets_dir()),
        }
    }

    /// The models of a folder `train all --out DIR` wrote, named by the folder.
    pub fn load(dir: &Path) -> Result<Self, String> {
        let models = Models::load(dir).map_err(|e| e.to_string())?;
        Ok(Self {
            name: dir.display().to_string(),
            models: Arc::new(models),
            headers: headers(dir),
        })
    }

    /// The held-out accuracy of one kind, if its file recorded one.
    pub fn held_out(&self, kind: ModelKind) -> Option<f64> {
        self.headers
            .iter()
            .find(|(k, _)| *k == kind)
            .and_then(|(_, h)| h.as_ref())
            .and_then(|h| h.held_out_accuracy)
    }

    /// What one kind was trained on, as its file says.
    pub fn trained_on(&self, kind: ModelKind) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| *k == kind)
            .and_then(|(_, h)| h.as_ref())
            .map(|h| h.trained_on.as_str())
    }
}

/// Each kind's header in `dir` (`None` for a file that is missing or unreadable: the set
/// itself is checked by [`Models::load`]).
fn headers(dir: &Path) -> Vec<(ModelKind, Option<ModelHeader>)> {
    KINDS
        .iter()
        .map(|&k| {
            let h = std::fs::read_to_string(dir.join(k.asset_file()))
                .ok()
                .and_then(|t| serde_json::from_str::<ModelHeader>(&t).ok());
            (k, h)
        })
        .collect()
}

/// A percentage, or a dash where nothing was measured.
pub fn percent(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_owned(), |a| format!("{:.1}%", 100.0 * a))
}

/// Progress of a retrain, shared with its thread.
#[derive(Debug, Default)]
pub struct RetrainProgress {
    /// Steps done and in all (frames read, then models fitted), as the trainer reports them.
    pub done: AtomicUsize,
    pub total: AtomicUsize,
    /// What it is doing now.
    pub stage: Mutex<String>,
    pub cancel: AtomicBool,
}

impl RetrainProgress {
    /// The stage's text (a poisoned lock still holds a whole string).
    pub fn stage(&self) -> String {
        self.stage
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone()
    }

    pub fn set_stage(&self, text: impl Into<String>) {
        *self
            .stage
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = text.into();
    }

    /// The share done, 0 to 1.
    pub fn fraction(&self) -> f32 {
        let total = self.total.load(Ordering::Relaxed).max(1);
        (self.done.load(Ordering::Relaxed).min(total) as f32) / total as f32
    }
}

/// What a retrain gives: the new set, and what it says of its data (frames used, skipped,
/// broken files named).
pub struct Retrained {
    pub set: ModelSet,
    pub report: Vec<String>,
    /// The set in use measured on this set's held-out frames (a retrain in the viewer), so
    /// that the two are compared on the same frames; `None` for a set loaded from a folder.
    pub in_use_on_same: Option<SameFrames>,
}

/// A set's accuracy per classifier on another set's held-out frames.
#[derive(Clone, Debug)]
pub struct SameFrames {
    pub frames: usize,
    pub accuracy: Vec<(ModelKind, f64)>,
}

impl SameFrames {
    pub fn of(&self, kind: ModelKind) -> Option<f64> {
        self.accuracy
            .iter()
            .find(|(k, _)| *k == kind)
            .map(|(_, a)| *a)
    }
}

/// Trains a set on its own thread, reporting through the progress; `Err` on failure or
/// cancel.
pub type TrainJob = Box<dyn FnOnce(&RetrainProgress) -> Result<Retrained, String> + Send>;

/// A retrain running on its own thread.
pub struct Retrain {
    pub progress: Arc<RetrainProgress>,
    receiver: Receiver<Result<Retrained, String>>,
    /// Where the new set goes.
    pub out: PathBuf,
}

impl Retrain {
    /// Starts `job`; `repaint` is called when it ends.
    pub fn start(job: TrainJob, out: PathBuf, repaint: impl Fn() + Send + 'static) -> Self {
        let progress = Arc::new(RetrainProgress::default());
        let (sender, receiver) = channel();
        let p = Arc::clone(&progress);
        std::thread::spawn(move || {
            let result = job(&p);
            // The receiver is gone only when the viewer closed or dropped the retrain.
            let _ = sender.send(result);
            repaint();
        });
        Self {
            progress,
            receiver,
            out,
        }
    }

    /// The result once the thread has ended.
    pub fn poll(&self) -> Option<Result<Retrained, String>> {
        match self.receiver.try_recv() {
            Ok(r) => Some(r),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err("the training thread stopped".into())),
        }
    }

    pub fn cancel(&self) {
        self.progress.cancel.store(true, Ordering::Relaxed);
    }
}

/// The Models menu's state: the set in use, a new one waiting to be switched to, a retrain
/// running, and whether the Models window is open.
pub struct ModelsState {
    pub current: Option<Arc<ModelSet>>,
    pub candidate: Option<Retrained>,
    pub retrain: Option<Retrain>,
    pub window_open: bool,
    /// A retrain takes frames edited but not verified too.
    pub include_edited: bool,
    /// The model set each cached inference came from.
    pub inferred_with: std::collections::BTreeMap<usize, Option<String>>,
}

impl ModelsState {
    pub fn new(current: Option<ModelSet>) -> Self {
        Self {
            current: current.map(Arc::new),
            candidate: None,
            retrain: None,
            window_open: false,
            include_edited: false,
            inferred_with: std::collections::BTreeMap::new(),
        }
    }

    /// Whether an inference by the set named `by` is by the set in use.
    pub fn is_current(&self, by: Option<&str>) -> bool {
        self.current.as_ref().map(|s| s.name.as_str()) == by
    }

    /// Frame `index`'s cached inference came from the set named `by`.
    pub fn record(&mut self, index: usize, by: Option<String>) {
        self.inferred_with.insert(index, by);
    }

    /// The name graphs record for the set in use.
    pub fn current_name(&self) -> Option<String> {
        self.current.as_ref().map(|s| s.name.clone())
    }
}
