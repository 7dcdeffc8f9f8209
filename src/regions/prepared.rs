//! A frame prepared for inference, the output of the first stages: its geometry (cloud, normals, the room's
//! alignment: the paper's "Coordinate Alignment"), its regions (from the labels, or from
//! detections plus superpixels: "Object Segmentation"), and the ground truth mapped onto the
//! regions (each region's supporter and colour).

use super::segment::SegmentConfig;
use super::truth::{RegionSupporter, region_truth};
use super::{FrameGeometry, Region, RegionConfig, from_labels};
use crate::frame::classes::ClassList;
use crate::frame::support::FrameAnnotation;
use crate::frame::{Dataset, Frame, FrameError};
use crate::geometry::{AlignConfig, FrameAnalysis, analyse};
use crate::util::progress::{OnProgress, Progress};

/// Why frames could not be prepared.
#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    #[error(transparent)]
    Frame(#[from] FrameError),
    #[error("a worker thread panicked while preparing frames")]
    Panicked,
}

/// One frame with its geometry and label regions, and its ground truth mapped onto them.
pub struct PreparedFrame {
    pub index: usize,
    pub frame: Frame,
    pub analysis: FrameAnalysis,
    pub regions: Vec<Region>,
    /// Per region (by id): its ground-truth supporter (the first row of its annotation).
    pub supporters: Vec<RegionSupporter>,
    /// Further ground-truth supporters of regions with several rows (NYUv2), as
    /// (region, supporter) in row order; scoring accepts any of a region's supporters.
    pub alternatives: Vec<(usize, RegionSupporter)>,
    /// Per region: index into the class list's colours, where annotated.
    pub colours: Vec<Option<usize>>,
}

impl PreparedFrame {
    /// Geometry and label regions of a frame, with its annotation mapped onto the regions.
    #[must_use]
    pub fn prepare(index: usize, frame: Frame, annotation: Option<&FrameAnnotation>) -> Self {
        // Label regions come with labels: they are the alignment's floor/wall cue too.
        let cue = crate::geometry::SurfaceCue::from_labels(&frame);
        let analysis = analyse(&frame, cue.as_ref(), &AlignConfig::default());
        Self::with_analysis(index, frame, analysis, annotation)
    }

    /// [`Self::prepare`] with the room aligned without the labels' floor/wall cue: the label
    /// regions (the ground-truth segmentation) with no class of the labels in the geometry,
    /// as classes inferred on ground-truth regions must be measured.
    #[must_use]
    pub fn prepare_without_label_cue(
        index: usize,
        frame: Frame,
        annotation: Option<&FrameAnnotation>,
    ) -> Self {
        let analysis = analyse(&frame, None, &AlignConfig::default());
        Self::with_analysis(index, frame, analysis, annotation)
    }

    fn with_analysis(
        index: usize,
        frame: Frame,
        analysis: FrameAnalysis,
        annotation: Option<&FrameAnnotation>,
    ) -> Self {
        let geo = FrameGeometry {
            cloud: &analysis.cloud,
            normals: &analysis.normals,
            alignment: &analysis.alignment,
        };
        let regions = from_labels(&frame, &geo, &RegionConfig::default());
        let classes = ClassList::builtin();
        let (truth, colours) = match annotation {
            Some(a) => (
                region_truth(&regions, &a.support_labels),
                regions
                    .iter()
                    .map(|r| {
                        u16::try_from(r.origin)
                            .ok()
                            .and_then(|i| a.colours.get(&i))
                            .and_then(|c| classes.colours.iter().position(|n| n == c))
                    })
                    .collect(),
            ),
            None => (
                crate::regions::truth::RegionTruth {
                    supporters: vec![RegionSupporter::Unknown; regions.len()],
                    alternatives: Vec::new(),
                },
                vec![None; regions.len()],
            ),
        };
        Self {
            index,
            frame,
            analysis,
            regions,
            supporters: truth.supporters,
            alternatives: truth.alternatives,
            colours,
        }
    }

    /// Frame `index` of a dataset, loaded and prepared, with the support annotation it came
    /// with (`None` for a frame without one).
    pub fn load(
        dataset: &dyn Dataset,
        index: usize,
    ) -> Result<(Self, Option<FrameAnnotation>), FrameError> {
        let (frame, annotation) = dataset.load_annotated(index)?;
        let f = Self::prepare(index, frame, annotation.as_ref());
        Ok((f, annotation))
    }

    /// The regions replaced by regions from detections ([`prepare_detected`]): their
    /// geometry too, and no ground truth (detected regions are matched to the true objects
    /// when scored). Returns the segmentation's warnings.
    pub fn use_detected(&mut self, d: DetectedFrame) -> Vec<String> {
        self.analysis = d.analysis;
        self.supporters = vec![RegionSupporter::Unknown; d.regions.len()];
        self.alternatives = Vec::new();
        self.colours = vec![None; d.regions.len()];
        self.regions = d.regions;
        d.warnings
    }

    /// The regions replaced by the automatic class-agnostic segmentation, as on a frame
    /// without labels (its geometry too, the room aligned without the labels' cue), and no
    /// ground truth, as [`Self::use_detected`].
    pub fn use_automatic(&mut self) {
        self.use_automatic_with(&SegmentConfig::default());
    }

    /// [`Self::use_automatic`] with other settings of the segmentation than the defaults
    /// (those an annotation was made with).
    pub fn use_automatic_with(&mut self, settings: &SegmentConfig) {
        let automatic = self.automatic_regions(settings);
        self.use_detected(automatic);
    }

    /// The automatic segmentation's regions of this frame with `settings`, and the geometry
    /// they are found with (the room aligned without the labels' cue), not yet taken
    /// ([`Self::use_detected`] takes them).
    #[must_use]
    pub fn automatic_regions(&self, settings: &SegmentConfig) -> DetectedFrame {
        let analysis = analyse(&self.frame, None, &AlignConfig::default());
        let geo = FrameGeometry {
            cloud: &analysis.cloud,
            normals: &analysis.normals,
            alignment: &analysis.alignment,
        };
        let regions = super::segment::automatic_regions(
            &self.frame,
            &geo,
            settings,
            &RegionConfig::default(),
        );
        DetectedFrame {
            analysis,
            regions,
            warnings: Vec::new(),
        }
    }
}

/// Loads and prepares frames `indices` of a dataset on every core, in index order. A frame
/// that fails to load is an error naming it. `progress` hears of every frame done.
pub fn prepare_all(
    dataset: &dyn Dataset,
    indices: &[usize],
    progress: OnProgress<'_>,
) -> Result<Vec<PreparedFrame>, PrepareError> {
    let total = indices.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let all = crate::util::parallel_map(total, 0, |k| {
        let index = indices[k];
        let r = dataset
            .load_annotated(index)
            .map(|(f, a)| PreparedFrame::prepare(index, f, a.as_ref()))
            .map_err(PrepareError::from);
        let done = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(Progress::Frames { done, total });
        r
    });
    if all.len() != indices.len() {
        return Err(PrepareError::Panicked);
    }
    all.into_iter().collect()
}

/// A frame's geometry and regions from detections plus superpixels (the paper's object
/// segmentation): the detections' floor and wall scores are the alignment's cue.
pub struct DetectedFrame {
    pub analysis: FrameAnalysis,
    pub regions: Vec<Region>,
    pub warnings: Vec<String>,
}

/// Regions of a frame from detections.
#[must_use]
pub fn prepare_detected(frame: &Frame, dets: &super::detections::FrameDetections) -> DetectedFrame {
    prepare_detected_with(frame, dets, &super::slic::SlicConfig::default())
}

/// [`prepare_detected`] with superpixels of other settings than the defaults.
#[must_use]
pub fn prepare_detected_with(
    frame: &Frame,
    dets: &super::detections::FrameDetections,
    superpixels: &super::slic::SlicConfig,
) -> DetectedFrame {
    use super::detections::{DetectionConfig, detection_masks, regions_from_masks, surface_cue_of};
    let dcfg = DetectionConfig::default();
    let sp = super::slic::slic(&frame.rgb, &frame.depth, superpixels);
    // Cleaned, suppressed and segmented once, for the cue and the regions.
    let masks = detection_masks(frame, dets, &sp, &dcfg);
    let cue = surface_cue_of(frame, &masks);
    let analysis = analyse(frame, Some(&cue), &AlignConfig::default());
    let geo = FrameGeometry {
        cloud: &analysis.cloud,
        normals: &analysis.normals,
        alignment: &analysis.alignment,
    };
    let (regions, warnings) =
        regions_from_masks(frame, &geo, masks, &dcfg, &RegionConfig::default());
    DetectedFrame {
        analysis,
        regions,
        warnings,
    }
}
