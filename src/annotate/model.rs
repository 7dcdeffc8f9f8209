//! The annotation of one frame (authoring a ground-truth scene graph): an annotation of one frame's objects (their class,
//! colour, supporter and support type), the edits an annotator makes to it, and the regions
//! and graph it stands for. The GUI keeps one [`Annotation`] per open frame and runs every
//! change through [`Annotation::apply`]; undo is a stack of earlier annotations (they are
//! small: no pixels, only region ids).
//!
//! Objects are numbered once and keep their number: a deleted object stays in the list,
//! marked deleted, so that supporters and undo history never point at the wrong object.

use serde::{Deserialize, Serialize};

use crate::frame::Frame;
use crate::graph::build::frame_ref;
use crate::graph::model::{FrameRef, Provenance, Relation};
use crate::regions::segment::SegmentConfig;
use crate::regions::truth::RegionSupporter;
use crate::regions::{Region, RegionSource};

/// Format name of `*.annotation.json`.
pub const ANNOTATION_FORMAT: &str = "support-graph/annotation";
/// The version this build writes; it reads this one and every earlier one. Version 2 added
/// [`Annotation::regions`] and the objects' pixel runs (`added`, `removed`).
pub const ANNOTATION_VERSION: u32 = 2;

/// Where the regions an annotation names by their ids came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "source", rename_all = "lowercase", deny_unknown_fields)]
pub enum RegionOrigin {
    /// The frame's ground-truth labels, one region per instance.
    Labels,
    /// Detections plus superpixels (as `infer --detections` builds them) from the detection
    /// file of this name (empty when not known).
    Detections { file: String },
    /// The automatic class-agnostic segmentation with these settings.
    Automatic { settings: SegmentConfig },
}

impl std::fmt::Display for RegionOrigin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RegionOrigin::Labels => write!(f, "label regions"),
            RegionOrigin::Detections { file } if file.is_empty() => write!(f, "detections"),
            RegionOrigin::Detections { file } => write!(f, "detections from {file}"),
            RegionOrigin::Automatic { settings } if *settings == SegmentConfig::default() => {
                write!(f, "automatic regions (default settings)")
            }
            RegionOrigin::Automatic { .. } => write!(f, "automatic regions (other settings)"),
        }
    }
}

/// The regions an annotation indexes: where they came from, how many, and a fingerprint of
/// the frame's per-pixel region map, so that an annotation is never attached to other
/// regions than it was made on. A version 1 file records none of it: it reads as label
/// regions, unfingerprinted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionBasis {
    pub origin: RegionOrigin,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<usize>,
    /// [`region_fingerprint`] of the regions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingerprint: Option<String>,
}

impl Default for RegionBasis {
    /// What a version 1 file stands for: label regions, unfingerprinted.
    fn default() -> Self {
        Self {
            origin: RegionOrigin::Labels,
            count: None,
            fingerprint: None,
        }
    }
}

impl RegionBasis {
    /// The basis of `regions` of a `width` x `height` frame, from `origin`.
    #[must_use]
    pub fn of(origin: RegionOrigin, regions: &[Region], width: u32, height: u32) -> Self {
        Self {
            origin,
            count: Some(regions.len()),
            fingerprint: Some(region_fingerprint(regions, width, height)),
        }
    }

    /// `regions` with the origin their sources tell (detections and automatic regions from
    /// an unknown file and the default settings).
    #[must_use]
    pub fn guess(regions: &[Region], width: u32, height: u32) -> Self {
        let origin = if regions
            .iter()
            .any(|r| r.source == RegionSource::Segmentation)
        {
            RegionOrigin::Automatic {
                settings: SegmentConfig::default(),
            }
        } else if regions
            .iter()
            .any(|r| matches!(r.source, RegionSource::Detection | RegionSource::Geometry))
        {
            RegionOrigin::Detections {
                file: String::new(),
            }
        } else {
            RegionOrigin::Labels
        };
        Self::of(origin, regions, width, height)
    }

    /// Whether an annotation made on `self` names the same regions as `current` (the basis of
    /// the regions a frame has now): same count and fingerprint; an unfingerprinted
    /// (version 1) annotation was made on the frame's own regions, labels or, on a frame
    /// without labels, the automatic ones.
    #[must_use]
    pub fn agrees_with(&self, current: &RegionBasis) -> bool {
        match (&self.fingerprint, &current.fingerprint) {
            (Some(a), Some(b)) => a == b && self.count == current.count,
            _ => !matches!(current.origin, RegionOrigin::Detections { .. }),
        }
    }
}

impl std::fmt::Display for RegionBasis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.count, &self.fingerprint) {
            (Some(n), Some(fp)) => write!(f, "{} ({n} regions, {fp})", self.origin),
            _ => write!(f, "{} (unfingerprinted: annotation version 1)", self.origin),
        }
    }
}

/// A fingerprint of the regions of a `width` x `height` frame: FNV-1a (64 bits) of the size
/// and the per-pixel region map (each pixel's region id, `u32::MAX` for none, little-endian),
/// as `fnv1a64:` and 16 hex digits. Regions with the same ids over the same pixels have the
/// same fingerprint, whatever else differs.
#[must_use]
pub fn region_fingerprint(regions: &[Region], width: u32, height: u32) -> String {
    use std::hash::Hasher;
    let n = width as usize * height as usize;
    let mut map = vec![u32::MAX; n];
    for r in regions {
        for &p in &r.pixels {
            if let Some(m) = map.get_mut(p as usize) {
                *m = u32::try_from(r.id).unwrap_or(u32::MAX);
            }
        }
    }
    let mut h = fnv::FnvHasher::default();
    h.write(&width.to_le_bytes());
    h.write(&height.to_le_bytes());
    for m in map {
        h.write(&m.to_le_bytes());
    }
    format!("fnv1a64:{:016x}", h.finish())
}

/// An annotation opened on other regions than it was made on.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("it was made on {recorded}, but the frame's regions are {current}")]
pub struct RegionMismatch {
    pub recorded: Box<RegionBasis>,
    pub current: Box<RegionBasis>,
}

/// One object of the annotation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnnotatedObject {
    /// The frame's regions (ids in the region list the annotation was started from) this
    /// object is made of: one, several after a merge, none for an object drawn as a box.
    pub parts: Vec<usize>,
    /// A box the annotator drew, [x0, y0, x1, y1] in pixels: the object takes the pixels in
    /// it that no other object has.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drawn_box: Option<[f64; 4]>,
    /// Working class id.
    pub class: u16,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour: Option<String>,
    /// The supporter; `Region { region }` names another object by its index here.
    pub supporter: RegionSupporter,
    /// Further supporters the dataset names (NYUv2's second supporters), as `supporter`
    /// names objects: kept through edits and saved, the graph's `other_supports`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub other_supporters: Vec<RegionSupporter>,
    /// The annotator set the class (held fixed when inference runs again).
    #[serde(default)]
    pub class_held: bool,
    /// The annotator set the supporter (held fixed when inference runs again).
    #[serde(default)]
    pub supporter_held: bool,
    #[serde(default)]
    pub deleted: bool,
    /// Pixels the object took by a cut or the brush beyond its parts and box, as runs
    /// [first row-major pixel, count].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub added: Vec<[u32; 2]>,
    /// Pixels of its parts and box it gave away by a cut or the brush, as runs.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub removed: Vec<[u32; 2]>,
}

/// An annotator's word on the relative position of two objects, over what the geometry
/// says: `Some` sets it (both directions), `None` removes any relation between them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RelationOverride {
    pub subject: usize,
    pub object: usize,
    pub relation: Option<Relation>,
}

/// The annotation of one frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Annotation {
    pub format: String,
    pub version: u32,
    pub frame: FrameRef,
    pub scene_type: String,
    pub objects: Vec<AnnotatedObject>,
    #[serde(default)]
    pub relations: Vec<RelationOverride>,
    pub provenance: Provenance,
    /// The regions [`AnnotatedObject::parts`] name (absent in version 1 files: label
    /// regions, unfingerprinted).
    #[serde(default)]
    pub regions: RegionBasis,
}

impl Annotation {
    pub(super) fn new(
        frame: &Frame,
        regions: RegionBasis,
        scene_type: Option<String>,
        objects: Vec<AnnotatedObject>,
        provenance: Provenance,
    ) -> Self {
        Self {
            format: ANNOTATION_FORMAT.into(),
            version: ANNOTATION_VERSION,
            frame: frame_ref(frame),
            scene_type: scene_type.unwrap_or_else(|| "other".into()),
            objects,
            relations: Vec::new(),
            provenance,
            regions,
        }
    }

    /// The annotation, recorded as made on the regions of `basis` (in place of what the
    /// regions' sources tell: the detection file's name, the segmentation's settings).
    #[must_use]
    pub fn on_regions(mut self, basis: RegionBasis) -> Self {
        self.regions = basis;
        self
    }

    /// Whether the annotation may be attached to regions of basis `current` (the regions a
    /// frame has now; `count` of them): it was made on the same regions
    /// ([`RegionBasis::agrees_with`]) and names none beyond them.
    pub fn check_regions(&self, current: &RegionBasis) -> Result<(), RegionMismatch> {
        let n = current.count.unwrap_or(usize::MAX);
        let in_range = self.objects.iter().all(|o| o.parts.iter().all(|&p| p < n));
        if self.regions.agrees_with(current) && in_range {
            Ok(())
        } else {
            Err(RegionMismatch {
                recorded: Box::new(self.regions.clone()),
                current: Box::new(current.clone()),
            })
        }
    }
}

/// Row-major pixel indices, ascending, as runs [first, count].
#[must_use]
pub fn to_runs(pixels: &[u32]) -> Vec<[u32; 2]> {
    let mut runs: Vec<[u32; 2]> = Vec::new();
    for &p in pixels {
        match runs.last_mut() {
            Some([first, count]) if *first + *count == p => *count += 1,
            _ => runs.push([p, 1]),
        }
    }
    runs
}

/// The pixel indices of runs [first, count], ascending when the runs are.
#[must_use]
pub fn from_runs(runs: &[[u32; 2]]) -> Vec<u32> {
    runs.iter()
        .flat_map(|&[first, count]| first..first.saturating_add(count))
        .collect()
}

/// [`from_runs`] of the pixels below `n` only.
pub(super) fn runs_within(runs: &[[u32; 2]], n: usize) -> Vec<u32> {
    let n = u32::try_from(n).unwrap_or(u32::MAX);
    runs.iter()
        .filter(|&&[first, _]| first < n)
        .flat_map(|&[first, count]| first..first.saturating_add(count).min(n))
        .collect()
}
