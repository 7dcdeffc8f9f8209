//! One frame through the method, in one place, in the paper's order:
//!
//! 1. geometry: point cloud, normals and the room's alignment ("Coordinate Alignment");
//! 2. regions: from the labels, or from detections plus superpixels ("Object Segmentation");
//! 3. the ground truth, where the frame has some, mapped onto the regions;
//!
//! (the three of them [`PreparedFrame::prepare`], or [`PreparedFrame::load`] from a dataset;
//! [`use_regions`] then replaces the label regions by those a [`RegionChoice`] names), then
//!
//! 4. inference of every region's supporter, support type and class by the energy
//!    ("Modeling Support Relationships", "Energy minimization"): [`infer`], [`infer_cached`];
//! 5. the scene graph ("Scene Graph Construction"): [`inferred_graph`], or [`truth_graph`]
//!    from the ground truth.
//!
//! The command line, the viewer's worker, evaluation and training all take frames through
//! here.

pub use crate::regions::prepared::{
    DetectedFrame, PrepareError, PreparedFrame, prepare_all, prepare_detected,
    prepare_detected_with,
};

/// Why a frame could not be taken through the pipeline.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Frame(#[from] crate::frame::FrameError),
    #[error("a worker thread panicked while preparing frames")]
    Panicked,
    #[error(
        "classes given gives label regions their true classes; detected and automatic regions have no true class to give"
    )]
    GivenClassesNeedLabelRegions,
    #[error("{0}: no labels for the simulated detector; give detections")]
    NoLabelsToSimulate(String),
}

impl From<PrepareError> for PipelineError {
    fn from(e: PrepareError) -> Self {
        match e {
            PrepareError::Frame(f) => Self::Frame(f),
            PrepareError::Panicked => Self::Panicked,
        }
    }
}

use crate::eval::{SupportScore, score_frame};
use crate::frame::support::FrameAnnotation;
use crate::frame::{Dataset, Frame};
use crate::graph::SceneGraph;
use crate::graph::build::{GraphConfig, from_inference, from_truth};
use crate::regions::ClassCondition;
use crate::regions::detections::FrameDetections;
use crate::regions::segment::SegmentConfig;
use crate::regions::simulate::SimulatedDetector;
use crate::regions::slic::SlicConfig;
use crate::support::cache::FeatureCache;
use crate::support::energy::{FrameInference, HeldSupport, InferenceInput, infer_cached as energy};
use crate::support::{Method, Models, SupportConfig};

/// Stage 4: inference on a prepared frame, its label regions' classes inferred by the class
/// classifier or given (an oracle) as `classes` says.
#[must_use]
pub fn infer(
    f: &PreparedFrame,
    models: &Models,
    cfg: &SupportConfig,
    method: Method,
    classes: ClassCondition,
) -> FrameInference {
    infer_cached(f, models, cfg, method, classes, &[], None)
}

/// [`infer`] with supporters held fixed (an annotator's edits) and the regions' features
/// kept in `cache` for inference again.
#[must_use]
pub fn infer_cached(
    f: &PreparedFrame,
    models: &Models,
    cfg: &SupportConfig,
    method: Method,
    classes: ClassCondition,
    held: &[HeldSupport],
    cache: Option<&mut FeatureCache>,
) -> FrameInference {
    energy(
        &InferenceInput {
            scene: None,
            classes,
            frame: &f.frame,
            analysis: &f.analysis,
            regions: &f.regions,
        },
        models,
        cfg,
        method,
        held,
        cache,
    )
}

/// Stage 5: the scene graph of a frame's inference.
#[must_use]
pub fn inferred_graph(
    f: &PreparedFrame,
    inference: &FrameInference,
    cfg: &GraphConfig,
) -> SceneGraph {
    from_inference(&f.frame, &f.analysis, &f.regions, inference, cfg)
}

/// Stage 5 on the ground truth: the graph of the frame's annotated supporters and colours.
#[must_use]
pub fn truth_graph(f: &PreparedFrame, cfg: &GraphConfig) -> SceneGraph {
    from_truth(f, cfg)
}

/// Where [`infer_frame`] takes a frame's regions from.
#[derive(Clone, Debug)]
pub enum RegionChoice {
    /// The label regions (the ground-truth segmentation).
    Labels,
    /// The label regions, or the automatic segmentation (default settings) where the frame
    /// has no labels: how the viewer opens a frame.
    LabelsOrAutomatic,
    /// The automatic class-agnostic segmentation with these settings, as on a frame without
    /// labels (the room aligned without the labels' cue).
    Automatic(SegmentConfig),
    /// Regions from these detections plus superpixels of these settings.
    Detections {
        detections: FrameDetections,
        superpixels: SlicConfig,
    },
    /// Detections of this simulated detector, made from the frame's labels (an oracle: the
    /// graph's provenance says so), plus superpixels of these settings.
    Simulated {
        detector: SimulatedDetector,
        superpixels: SlicConfig,
    },
}

impl RegionChoice {
    /// The automatic segmentation with its default settings.
    #[must_use]
    pub fn automatic() -> Self {
        Self::Automatic(SegmentConfig::default())
    }

    /// Regions from `detections` plus the default superpixels.
    #[must_use]
    pub fn detections(detections: FrameDetections) -> Self {
        Self::Detections {
            detections,
            superpixels: SlicConfig::default(),
        }
    }

    /// The default simulated detector's regions, with the default superpixels.
    #[must_use]
    pub fn simulated() -> Self {
        Self::Simulated {
            detector: SimulatedDetector::default(),
            superpixels: SlicConfig::default(),
        }
    }
}

/// How [`infer_frame`] runs: `support-graph infer`'s `--method`, `--classes`, `--regions`
/// and `--truth-out`.
#[derive(Clone, Debug)]
pub struct FrameOptions {
    pub method: Method,
    pub classes: ClassCondition,
    pub regions: RegionChoice,
    /// Whether to build the graph of the frame's ground truth too ([`FrameRun::truth`]).
    pub truth_graph: bool,
}

/// A frame taken through every stage by [`infer_frame`].
pub struct FrameRun {
    pub prepared: PreparedFrame,
    pub inference: FrameInference,
    pub graph: SceneGraph,
    /// The graph of the frame's ground truth, where it has an annotation and
    /// [`FrameOptions::truth_graph`] asked for it.
    pub truth: Option<SceneGraph>,
    /// The support accuracy on label regions against the frame's truth (an unannotated frame
    /// scores no object); `None` for detected and automatic regions, which `eval` and
    /// `benchmark` score by matching them to the true objects.
    pub score: Option<SupportScore>,
    /// The frame's warnings (no usable depth, the segmentation's), also in the inference's
    /// flags.
    pub warnings: Vec<String>,
}

/// [`infer_frame`] on frame `index` of a dataset, with its annotation.
pub fn load_and_infer(
    dataset: &dyn Dataset,
    index: usize,
    models: &Models,
    cfg: &SupportConfig,
    options: FrameOptions,
) -> Result<FrameRun, PipelineError> {
    let (frame, annotation) = dataset.load_annotated(index)?;
    infer_frame(index, frame, annotation.as_ref(), models, cfg, options)
}

/// One frame through every stage as `support-graph infer` takes each frame: geometry, the
/// regions `regions` names, inference, the scene graph that `infer --out` writes as
/// `FRAME.graph.json` and, on label regions, the support score against the frame's truth.
/// The frame's warnings (no usable depth, the segmentation's) are in the inference's flags.
pub fn infer_frame(
    index: usize,
    frame: Frame,
    annotation: Option<&FrameAnnotation>,
    models: &Models,
    cfg: &SupportConfig,
    options: FrameOptions,
) -> Result<FrameRun, PipelineError> {
    let FrameOptions {
        method,
        classes,
        regions,
        truth_graph: want_truth,
    } = options;
    if classes == ClassCondition::Given && !matches!(regions, RegionChoice::Labels) {
        return Err(PipelineError::GivenClassesNeedLabelRegions);
    }
    let mut f = PreparedFrame::prepare(index, frame, annotation);
    let truth =
        (want_truth && annotation.is_some()).then(|| truth_graph(&f, &GraphConfig::default()));
    // The label regions' truth, before other regions replace them.
    let label_truth = matches!(regions, RegionChoice::Labels).then(|| {
        let classes: Vec<u16> = f.regions.iter().map(|r| r.class).collect();
        (f.supporters.clone(), classes)
    });
    let used = use_regions(&mut f, regions)?;
    let MethodRun {
        inference, graph, ..
    } = infer_and_graph(&f, models, cfg, method, classes, &used);
    let score = label_truth.map(|(truth, classes)| {
        let pred: Vec<_> = inference.regions.iter().map(|r| r.supporter).collect();
        score_frame(&pred, &truth, &classes)
    });
    Ok(FrameRun {
        prepared: f,
        inference,
        graph,
        truth,
        score,
        warnings: used.warnings,
    })
}

/// What [`use_regions`] did to a prepared frame: its warnings (no usable depth, the
/// segmentation's) and, for the simulated detector's regions, the oracle's name.
#[derive(Clone, Debug, Default)]
pub struct UsedRegions {
    pub warnings: Vec<String>,
    pub oracle: Option<String>,
}

/// Stage 3's choice: the prepared frame's label regions replaced by the regions `regions`
/// names (`Labels` keeps them), as [`infer_frame`] and `benchmark` take each condition.
pub fn use_regions(
    f: &mut PreparedFrame,
    regions: RegionChoice,
) -> Result<UsedRegions, PipelineError> {
    let mut used = UsedRegions {
        warnings: f.frame.depth_warning().into_iter().collect(),
        oracle: None,
    };
    match regions {
        RegionChoice::Labels => {}
        RegionChoice::LabelsOrAutomatic => {
            if f.regions.is_empty() && f.frame.labels.is_none() {
                f.use_automatic();
            }
        }
        RegionChoice::Automatic(settings) => f.use_automatic_with(&settings),
        RegionChoice::Detections {
            detections,
            superpixels,
        } => {
            used.warnings.extend(f.use_detected(prepare_detected_with(
                &f.frame,
                &detections,
                &superpixels,
            )));
        }
        RegionChoice::Simulated {
            detector,
            superpixels,
        } => {
            if f.frame.labels.is_none() {
                return Err(PipelineError::NoLabelsToSimulate(
                    f.frame.source.name.clone(),
                ));
            }
            used.oracle = Some(SIMULATED_DETECTOR.to_owned());
            let dets = detector.detect(&f.frame);
            used.warnings.extend(f.use_detected(prepare_detected_with(
                &f.frame,
                &dets,
                &superpixels,
            )));
        }
    }
    Ok(used)
}

/// One method's result on a prepared frame ([`infer_and_graph`]).
pub struct MethodRun {
    pub inference: FrameInference,
    pub graph: SceneGraph,
    /// Milliseconds building the graph took.
    pub graph_ms: f64,
}

/// Stages 4 and 5 on a prepared frame: one method's inference, with the warnings of
/// [`use_regions`] in its flags, and the scene graph of it (its provenance naming the
/// oracle, for the simulated detector's regions). `infer_frame` takes each frame through
/// this once; `benchmark` takes each prepared frame through it for every method and
/// condition.
#[must_use]
pub fn infer_and_graph(
    f: &PreparedFrame,
    models: &Models,
    cfg: &SupportConfig,
    method: Method,
    classes: ClassCondition,
    used: &UsedRegions,
) -> MethodRun {
    let mut inference = infer(f, models, cfg, method, classes);
    inference.flags.extend(used.warnings.iter().cloned());
    if let Some(o) = &used.oracle {
        inference
            .flags
            .push(format!("{o}: its figures are an oracle's"));
    }
    let t = std::time::Instant::now();
    let mut graph = inferred_graph(f, &inference, &GraphConfig::default());
    let graph_ms = t.elapsed().as_secs_f64() * 1000.0;
    if used.oracle.is_some() {
        graph.provenance.oracle.clone_from(&used.oracle);
    }
    MethodRun {
        inference,
        graph,
        graph_ms,
    }
}

/// How detected regions from the simulated detector are named: its boxes and classes come
/// from the ground truth.
pub const SIMULATED_DETECTOR: &str = "detected regions (simulated detector: oracle-derived)";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Dataset;
    use crate::regions::RegionSource;
    use crate::regions::simulate::SimulatedDetector;
    use crate::regions::truth::RegionSupporter;
    use crate::synth::{SynthConfig, SynthDataset};

    #[test]
    fn inferred_classes_read_no_label_class_and_given_ones_do() {
        let d = SynthDataset::new(11, 1, SynthConfig::default());
        let (f, _) = PreparedFrame::load(&d, 0).expect("frame 0");
        let models = Models::shipped().expect("shipped models");
        let cfg = SupportConfig::default();
        // The label regions with their classes taken off, as inference with classes inferred
        // must see them.
        let stripped: Vec<_> = f
            .regions
            .iter()
            .cloned()
            .map(|mut r| {
                r.class = 0;
                r.class_probs.iter_mut().for_each(|p| *p = 0.0);
                r
            })
            .collect();
        assert!(
            f.regions
                .iter()
                .all(crate::regions::Region::has_class_scores)
        );
        for method in [Method::Full, Method::Nearest] {
            let inferred = infer(&f, &models, &cfg, method, ClassCondition::Inferred);
            let by_hand = energy(
                &InferenceInput {
                    scene: None,
                    classes: ClassCondition::Given,
                    frame: &f.frame,
                    analysis: &f.analysis,
                    regions: &stripped,
                },
                &models,
                &cfg,
                method,
                &[],
                None,
            );
            assert_eq!(inferred.regions, by_hand.regions, "{method:?}");
            // With classes given, every region takes its true class.
            let given = infer(&f, &models, &cfg, method, ClassCondition::Given);
            let truth: Vec<u16> = f.regions.iter().map(|r| r.class).collect();
            let classes: Vec<u16> = given.regions.iter().map(|r| r.class).collect();
            assert_eq!(classes, truth, "{method:?}");
        }
    }

    #[test]
    fn detected_regions_replace_the_label_regions_and_their_truth() {
        let d = SynthDataset::new(11, 1, SynthConfig::default());
        let (mut f, annotation) = PreparedFrame::load(&d, 0).expect("frame 0");
        assert!(annotation.is_some(), "generated frames carry their truth");
        assert!(
            f.supporters.iter().any(|s| *s != RegionSupporter::Unknown),
            "label regions get their annotated supporters"
        );
        let dets = SimulatedDetector::default().detect(&f.frame);
        let detected = prepare_detected(&f.frame, &dets);
        let n = detected.regions.len();
        assert!(n > 0, "the simulated detector finds objects");
        f.use_detected(detected);
        assert_eq!(f.regions.len(), n);
        assert!(f.regions.iter().all(|r| r.source != RegionSource::Labels));
        // Truth per region would be misread by index: none is kept for detected regions.
        assert_eq!(f.supporters, vec![RegionSupporter::Unknown; n]);
        assert_eq!(f.colours, vec![None; n]);
        assert!(f.alternatives.is_empty());
    }

    #[test]
    fn infer_frame_is_the_stages_one_after_another() {
        let d = SynthDataset::new(11, 1, SynthConfig::default());
        let (frame, annotation) = d.load_annotated(0).expect("frame 0");
        let models = Models::shipped().expect("shipped models");
        let cfg = SupportConfig::default();
        let run = infer_frame(
            0,
            frame.clone(),
            annotation.as_ref(),
            &models,
            &cfg,
            FrameOptions {
                method: Method::Full,
                classes: ClassCondition::Inferred,
                regions: RegionChoice::Labels,
                truth_graph: true,
            },
        )
        .expect("inference");
        let f = PreparedFrame::prepare(0, frame.clone(), annotation.as_ref());
        let inf = infer(&f, &models, &cfg, Method::Full, ClassCondition::Inferred);
        let g = inferred_graph(&f, &inf, &GraphConfig::default());
        assert_eq!(run.graph, g);
        assert_eq!(run.inference.regions, inf.regions);
        // The truth's graph and score are those of the frame's label regions.
        assert_eq!(
            run.truth.as_ref(),
            annotation
                .as_ref()
                .map(|_| truth_graph(&f, &GraphConfig::default()))
                .as_ref()
        );
        let pred: Vec<_> = inf.regions.iter().map(|r| r.supporter).collect();
        let classes: Vec<u16> = f.regions.iter().map(|r| r.class).collect();
        assert_eq!(run.score, Some(score_frame(&pred, &f.supporters, &classes)));
        // Classes given need label regions, as `infer --classes given` says.
        let given = infer_frame(
            0,
            frame,
            None,
            &models,
            &cfg,
            FrameOptions {
                method: Method::Full,
                classes: ClassCondition::Given,
                regions: RegionChoice::automatic(),
                truth_graph: false,
            },
        );
        assert!(matches!(
            given,
            Err(PipelineError::GivenClassesNeedLabelRegions)
        ));
    }

    #[test]
    fn a_frame_without_labels_gets_the_automatic_regions() {
        let labelled = crate::synth::generate(4100, 0, &SynthConfig::default()).frame;
        let mut bare = labelled.clone();
        bare.labels = None;
        bare.instances = None;
        let mut f = PreparedFrame::prepare(0, bare, None);
        use_regions(&mut f, RegionChoice::LabelsOrAutomatic).expect("regions");
        assert!(f.regions.len() > 5, "{} regions", f.regions.len());
        assert!(
            f.regions
                .iter()
                .all(|r| r.source == RegionSource::Segmentation)
        );
        assert_eq!(f.supporters.len(), f.regions.len());
        assert_eq!(f.colours.len(), f.regions.len());
        assert!(f.supporters.iter().all(|s| *s == RegionSupporter::Unknown));
        // A labelled frame keeps its label regions.
        let mut g = PreparedFrame::prepare(0, labelled, None);
        use_regions(&mut g, RegionChoice::LabelsOrAutomatic).expect("regions");
        assert!(g.regions.iter().all(|r| r.source == RegionSource::Labels));
        // The simulated detector needs labels to simulate from.
        assert!(matches!(
            use_regions(&mut f, RegionChoice::simulated()),
            Err(PipelineError::NoLabelsToSimulate(_))
        ));
    }

    #[test]
    fn frames_from_buffers_are_checked_and_get_derived_instances() {
        use crate::frame::{FrameSource, Intrinsics};
        let d = SynthDataset::new(11, 1, SynthConfig::default());
        let frame = d.load(0).expect("frame 0");
        let (w, h) = (frame.width(), frame.height());
        let source = FrameSource {
            name: "mine".into(),
            ..FrameSource::default()
        };
        let labels = frame.labels.clone().expect("labels");
        let built = Frame::from_buffers(
            w,
            h,
            frame.rgb.clone().into_raw(),
            frame.depth.metres.clone(),
            Some(labels.values.clone()),
            None,
            frame.intrinsics,
            source.clone(),
        )
        .expect("a valid frame");
        let derived = built.instances.expect("instances derived from the labels");
        assert!(derived.derived);
        assert_eq!(derived, crate::frame::instances::derive_instances(&labels));
        let short = Frame::from_buffers(
            w,
            h,
            vec![0; 3],
            frame.depth.metres.clone(),
            None,
            None,
            Intrinsics::NYUV2,
            source,
        );
        let message = short.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(message.contains("rgb has 3 values"), "{message}");
    }
}
