//! Background work, off the UI thread: loading a frame, its geometry and regions, inference
//! and the scene graph. Results come back through a channel; the UI asks for a repaint.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::Instant;
use support_graph::regions::ClassCondition;

use support_graph::annotate::{RegionBasis, RegionOrigin};
use support_graph::frame::{Dataset, Frame};
use support_graph::geometry::FrameAnalysis;
use support_graph::graph::SceneGraph;
use support_graph::graph::build::GraphConfig;
use support_graph::pipeline::{self, PreparedFrame, RegionChoice};
use support_graph::regions::detections::DetectionFile;
use support_graph::regions::segment::SegmentConfig;
use support_graph::regions::truth::RegionSupporter;
use support_graph::regions::{Region, RegionSource};
use support_graph::support::cache::FeatureCache;
use support_graph::support::energy::{FrameInference, HeldSupport, infer_cached};
use support_graph::support::{InferenceInput, Method, Models, SupportConfig};

/// Everything the views show of one frame.
pub struct FrameResult {
    pub index: usize,
    pub frame: Arc<Frame>,
    pub analysis: Arc<FrameAnalysis>,
    /// The regions the frame was loaded with (labels, detections or automatic); annotations
    /// name them.
    pub base_regions: Arc<Vec<Region>>,
    /// Where the base regions came from, their count and fingerprint.
    pub basis: RegionBasis,
    /// What the views show: the annotation's regions (or the base regions), with the
    /// region under each pixel (`u32::MAX` for none), each region's supporter and the graph.
    pub regions: Vec<Region>,
    pub owner: Vec<u32>,
    pub supporters: Vec<RegionSupporter>,
    pub graph: Option<SceneGraph>,
    /// The dataset's ground truth over the base regions.
    pub truth: Vec<RegionSupporter>,
    /// The dataset's further supporters over the base regions (NYUv2's second supporters):
    /// (region, supporter).
    pub truth_alternatives: Vec<(usize, RegionSupporter)>,
    /// The dataset's support rows that cannot be right for the frame (a cycle, a floor with
    /// a supporter), left out of its truth ([`support_graph::frame::support::check_rows`]).
    pub truth_problems: Vec<String>,
    /// The class classifier's guess for each base region (class id and probability), shown
    /// beside a class taken from the labels; empty without models.
    pub class_guesses: Vec<(u16, f64)>,
    pub truth_colours: Vec<Option<String>>,
    pub inference: Option<FrameInference>,
    pub inferred_graph: Option<SceneGraph>,
    pub truth_graph: Option<SceneGraph>,
    pub camera_height: f64,
    /// Each pixel's point in room coordinates (NaN where depth is missing).
    pub room_points: Vec<[f32; 3]>,
    /// The camera's position in room coordinates.
    pub camera: [f32; 3],
    /// Loading, geometry, regions and inference, milliseconds.
    pub load_ms: f64,
    /// The regions' features from the last inference, for inference again after an edit.
    pub features: Arc<Mutex<FeatureCache>>,
    /// The model set the inference came from (its name, [`super::model_set::ModelSet`]).
    pub inferred_with: Option<String>,
}

impl FrameResult {
    /// Shows `regions` with their supporters and graph.
    pub fn show(
        &mut self,
        regions: Vec<Region>,
        supporters: Vec<RegionSupporter>,
        graph: Option<SceneGraph>,
    ) {
        self.owner = owner_map(&regions, self.frame.depth.metres.len());
        self.regions = regions;
        self.supporters = supporters;
        self.graph = graph;
    }
}

fn owner_map(regions: &[Region], n: usize) -> Vec<u32> {
    let mut owner = vec![u32::MAX; n];
    for r in regions {
        for &p in &r.pixels {
            if let Some(o) = owner.get_mut(p as usize) {
                *o = r.id as u32;
            }
        }
    }
    owner
}

pub enum Message {
    Loaded(Box<FrameResult>),
    Failed {
        index: usize,
        error: String,
    },
    /// Inference again over an annotation's regions with its edits held.
    Reinferred {
        index: usize,
        generation: u64,
        inference: FrameInference,
        ms: f64,
    },
    /// One frame of a run over all frames, by the model set named.
    Inferred {
        index: usize,
        inference: Box<FrameInference>,
        models: Option<String>,
    },
    /// A run over all frames ended (finished or cancelled).
    AllDone {
        done: usize,
        cancelled: bool,
    },
}

/// Progress of a run over all frames, shared with its thread.
pub struct BatchProgress {
    pub total: usize,
    pub done: AtomicUsize,
    pub cancel: AtomicBool,
}

/// A detection file opened in the viewer (File > Open detections..., `gui --detections`).
pub struct OpenDetections {
    pub path: std::path::PathBuf,
    pub file: DetectionFile,
}

impl OpenDetections {
    /// The file's name, as annotations record it.
    pub fn name(&self) -> String {
        self.path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
    }
}

/// Which regions a frame is opened with.
#[derive(Clone)]
pub enum RegionRequest {
    /// The frame's own: its label regions, or the automatic regions (default settings)
    /// where it has no labels.
    Own,
    /// The automatic segmentation with these settings.
    Automatic(SegmentConfig),
    /// Detections plus superpixels from an open detection file (the frame's own regions
    /// where the file has no detections for it).
    Detections(Arc<OpenDetections>),
}

/// Runs one job per request on its own thread.
pub struct Worker {
    dataset: Arc<dyn Dataset>,
    pub models: Option<Arc<Models>>,
    /// The name of the model set `models` is ([`super::model_set::ModelSet::name`]).
    pub models_name: Option<String>,
    /// What inference is told of label regions' classes (`gui --classes`).
    pub classes: ClassCondition,
    sender: Sender<Message>,
    pub receiver: Receiver<Message>,
}

impl Worker {
    pub fn new(dataset: Arc<dyn Dataset>, models: Option<Arc<Models>>) -> Self {
        let (sender, receiver) = channel();
        Self {
            dataset,
            models,
            models_name: None,
            // The viewer starts from the dataset's labels where a frame has them.
            classes: ClassCondition::Given,
            sender,
            receiver,
        }
    }

    /// Starts loading frame `index` (with its inference if already known, and the name of
    /// the model set that made it); `repaint` is called when the result is ready.
    pub fn request(
        &self,
        index: usize,
        regions: RegionRequest,
        cached: Option<(FrameInference, Option<String>)>,
        repaint: impl Fn() + Send + 'static,
    ) {
        let dataset = Arc::clone(&self.dataset);
        let models = self.models.clone();
        let sender = self.sender.clone();
        let classes = self.classes;
        let (cached, cached_with) = cached.map_or((None, None), |(c, w)| (Some(c), w));
        let inferred_with = if cached.is_some() {
            cached_with
        } else {
            self.models.as_ref().and(self.models_name.clone())
        };
        std::thread::spawn(move || {
            let message = match load(
                dataset.as_ref(),
                models.as_deref(),
                index,
                &regions,
                cached,
                classes,
            ) {
                Ok(mut r) => {
                    if r.inference.is_some() {
                        r.inferred_with = inferred_with;
                    }
                    Message::Loaded(Box::new(r))
                }
                Err(error) => Message::Failed { index, error },
            };
            // The receiver is gone only when the app closed: nothing to tell.
            let _ = sender.send(message);
            repaint();
        });
    }

    /// Runs inference over an annotation's regions with `held` fixed.
    pub fn reinfer(
        &self,
        r: &FrameResult,
        regions: Arc<Vec<Region>>,
        held: Vec<HeldSupport>,
        generation: u64,
        repaint: impl Fn() + Send + 'static,
    ) {
        let Some(models) = self.models.clone() else {
            return;
        };
        let (frame, analysis) = (Arc::clone(&r.frame), Arc::clone(&r.analysis));
        let scene = r.inference.as_ref().map(|i| i.scene_probabilities.clone());
        let (index, sender) = (r.index, self.sender.clone());
        let features = Arc::clone(&r.features);
        std::thread::spawn(move || {
            let t = Instant::now();
            // A poisoned lock only means an earlier inference panicked: its cache is still
            // whole (entries are added complete), so it is used.
            let mut cache = features
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            let inference = infer_cached(
                &InferenceInput {
                    frame: &frame,
                    analysis: &analysis,
                    regions: &regions,
                    scene: scene.as_deref(),
                    // The editor has already taken the truth's classes off the label regions
                    // where classes are inferred, keeping those the annotator set by hand.
                    classes: support_graph::regions::ClassCondition::Given,
                },
                &models,
                &SupportConfig::default(),
                Method::Full,
                &held,
                Some(&mut cache),
            );
            drop(cache);
            let _ = sender.send(Message::Reinferred {
                index,
                generation,
                inference,
                ms: t.elapsed().as_secs_f64() * 1000.0,
            });
            repaint();
        });
    }

    /// Infers every frame of `indices` (each with its regions) on a background thread (all
    /// cores), reporting each; stops early when `progress.cancel` is set.
    pub fn infer_all(
        &self,
        indices: Vec<(usize, RegionRequest)>,
        repaint: impl Fn() + Send + Sync + 'static,
    ) -> Option<Arc<BatchProgress>> {
        let models = self.models.clone()?;
        let progress = Arc::new(BatchProgress {
            total: indices.len(),
            done: AtomicUsize::new(0),
            cancel: AtomicBool::new(false),
        });
        let (dataset, sender, p) = (
            Arc::clone(&self.dataset),
            self.sender.clone(),
            Arc::clone(&progress),
        );
        let classes = self.classes;
        let name = self.models_name.clone();
        std::thread::spawn(move || {
            let sender = std::sync::Mutex::new(sender);
            let threads = std::thread::available_parallelism()
                .map_or(1, std::num::NonZero::get)
                .saturating_sub(1)
                .max(1);
            support_graph::util::parallel_map(indices.len(), threads, |k| {
                if p.cancel.load(Ordering::Relaxed) {
                    return;
                }
                let (index, regions) = &indices[k];
                let index = *index;
                if let Ok(inference) =
                    infer_frame(dataset.as_ref(), &models, index, regions, classes)
                    && let Ok(s) = sender.lock()
                {
                    let _ = s.send(Message::Inferred {
                        index,
                        inference: Box::new(inference),
                        models: name.clone(),
                    });
                }
                p.done.fetch_add(1, Ordering::Relaxed);
                repaint();
            });
            if let Ok(s) = sender.lock() {
                let _ = s.send(Message::AllDone {
                    done: p.done.load(Ordering::Relaxed),
                    cancelled: p.cancel.load(Ordering::Relaxed),
                });
            }
            repaint();
        });
        Some(progress)
    }
}

/// What [`prepare`] gives: the frame, its regions' basis, its ground truth's problems (none
/// without ground truth) and its inference.
type Prepared = (
    PreparedFrame,
    RegionBasis,
    Option<Vec<String>>,
    Option<FrameInference>,
);

/// A frame prepared as it is opened: with its geometry and label regions (automatic
/// regions where it has no labels), or the regions `request` asks for, their basis, its
/// ground truth's problems where it has ground truth, and its inference where models are
/// given (keeping the regions' features in `cache`).
fn prepare(
    dataset: &dyn Dataset,
    models: Option<&Models>,
    index: usize,
    request: &RegionRequest,
    cache: Option<&mut FeatureCache>,
    classes: ClassCondition,
) -> Result<Prepared, String> {
    let (mut f, annotation) = PreparedFrame::load(dataset, index).map_err(|e| e.to_string())?;
    // The regions the request names, through the pipeline's step (the frame's own where a
    // detection file has none for it).
    let (choice, origin) = match request {
        RegionRequest::Detections(d) => {
            let name = &f.frame.source.name;
            match d.file.for_frame(&d.path, name, index) {
                Ok(dets) => {
                    dets.check_size(&d.path, f.frame.width(), f.frame.height())
                        .map_err(|e| e.to_string())?;
                    (
                        RegionChoice::detections(dets.clone()),
                        Some(RegionOrigin::Detections { file: d.name() }),
                    )
                }
                // A detection file need not cover every frame.
                Err(_) => (RegionChoice::LabelsOrAutomatic, None),
            }
        }
        RegionRequest::Automatic(settings) if *settings != SegmentConfig::default() => (
            RegionChoice::Automatic(*settings),
            Some(RegionOrigin::Automatic {
                settings: *settings,
            }),
        ),
        RegionRequest::Automatic(_) | RegionRequest::Own => (RegionChoice::LabelsOrAutomatic, None),
    };
    let used = pipeline::use_regions(&mut f, choice).map_err(|e| e.to_string())?;
    // The depth warning is the inspector's to show; the segmentation's go to the log.
    let depth_warning = f.frame.depth_warning();
    for w in used
        .warnings
        .iter()
        .filter(|w| Some(*w) != depth_warning.as_ref())
    {
        eprintln!("support-graph: {}: {w}", f.frame.source.name);
    }
    let origin = origin.unwrap_or_else(|| {
        if f.regions.iter().all(|r| r.source == RegionSource::Labels) {
            RegionOrigin::Labels
        } else {
            RegionOrigin::Automatic {
                settings: SegmentConfig::default(),
            }
        }
    });
    let basis = RegionBasis::of(origin, &f.regions, f.frame.width(), f.frame.height());
    // Without usable depth the energy's geometry means nothing: no inference, the frame
    // opens for annotation from its labels (the inspector says why).
    let models = models.filter(|_| has_usable_depth(&f.frame));
    let inference = models.map(|m| {
        pipeline::infer_cached(
            &f,
            m,
            &SupportConfig::default(),
            Method::Full,
            classes,
            &[],
            cache,
        )
    });
    Ok((f, basis, annotation.map(|a| a.problems), inference))
}

/// Whether a frame has depth enough for geometry ([`support_graph::frame::MIN_DEPTH_SHARE`]).
fn has_usable_depth(frame: &support_graph::frame::Frame) -> bool {
    1.0 - frame.depth.missing_share() >= support_graph::frame::MIN_DEPTH_SHARE
}

/// The class classifier's top class (id) and its probability for each region of `f`, as
/// inference with classes inferred reads it.
fn class_guesses(models: &Models, f: &PreparedFrame) -> Vec<(u16, f64)> {
    f.regions
        .iter()
        .map(|r| {
            let (p, _) = models.classes.region_probabilities_and_colour(
                &f.frame,
                &f.analysis,
                r,
                ClassCondition::Inferred,
            );
            let k = support_graph::learn::logistic::argmax(&p);
            (k as u16 + 1, p.get(k).copied().unwrap_or(0.0))
        })
        .collect()
}

fn infer_frame(
    dataset: &dyn Dataset,
    models: &Models,
    index: usize,
    request: &RegionRequest,
    classes: ClassCondition,
) -> Result<FrameInference, String> {
    prepare(dataset, Some(models), index, request, None, classes)?
        .3
        .ok_or_else(|| "no usable depth: not inferred".to_owned())
}

pub(super) fn load(
    dataset: &dyn Dataset,
    models: Option<&Models>,
    index: usize,
    request: &RegionRequest,
    cached: Option<FrameInference>,
    classes: ClassCondition,
) -> Result<FrameResult, String> {
    let t = Instant::now();
    let mut features = FeatureCache::new();
    let (f, basis, annotated, mut inferred) =
        prepare(dataset, None, index, request, None, classes)?;
    // A cached inference over these regions is used as it is; otherwise the frame is
    // inferred (the features kept).
    let cached = cached.filter(|c| c.regions.len() == f.regions.len());
    if cached.is_none()
        && let Some(m) = models.filter(|_| has_usable_depth(&f.frame))
    {
        inferred = Some(pipeline::infer_cached(
            &f,
            m,
            &SupportConfig::default(),
            Method::Full,
            classes,
            &[],
            Some(&mut features),
        ));
    }
    let gcfg = GraphConfig::default();
    let inference = cached.or(inferred);
    let inferred_graph = inference
        .as_ref()
        .map(|inf| pipeline::inferred_graph(&f, inf, &gcfg));
    let truth_graph = annotated
        .is_some()
        .then(|| pipeline::truth_graph(&f, &gcfg));
    let room_points = f
        .analysis
        .cloud
        .points
        .iter()
        .map(|c| {
            if c[2].is_finite() {
                let r = f.analysis.alignment.to_room([
                    f64::from(c[0]),
                    f64::from(c[1]),
                    f64::from(c[2]),
                ]);
                [r[0] as f32, r[1] as f32, r[2] as f32]
            } else {
                [f32::NAN; 3]
            }
        })
        .collect();
    let cam = f.analysis.camera();
    let cl = support_graph::frame::classes::ClassList::builtin();
    let truth_colours = f
        .colours
        .iter()
        .map(|c| c.and_then(|c| cl.colours.get(c).cloned()))
        .collect();
    let supporters = inference.as_ref().map_or_else(
        || f.supporters.clone(),
        |i| i.regions.iter().map(|r| r.supporter).collect(),
    );
    let mut out = FrameResult {
        camera: [cam[0] as f32, cam[1] as f32, cam[2] as f32],
        room_points,
        index,
        camera_height: f.analysis.alignment.camera_height,
        truth: f.supporters.clone(),
        truth_alternatives: f.alternatives.clone(),
        truth_problems: annotated.unwrap_or_default(),
        class_guesses: models.map_or_else(Vec::new, |m| class_guesses(m, &f)),
        truth_colours,
        regions: Vec::new(),
        owner: Vec::new(),
        supporters: Vec::new(),
        graph: None,
        base_regions: Arc::new(f.regions.clone()),
        basis,
        frame: Arc::new(f.frame),
        analysis: Arc::new(f.analysis),
        inference,
        inferred_graph: inferred_graph.clone(),
        truth_graph,
        load_ms: 0.0,
        features: Arc::new(Mutex::new(features)),
        inferred_with: None,
    };
    out.show(
        f.regions,
        supporters,
        inferred_graph.or(out.truth_graph.clone()),
    );
    out.load_ms = t.elapsed().as_secs_f64() * 1000.0;
    Ok(out)
}
