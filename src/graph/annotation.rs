//! Authoring a ground-truth scene graph: an annotation of one frame's objects (their class,
//! colour, supporter and support type), the edits an annotator makes to it, and the regions
//! and graph it stands for. The GUI keeps one [`Annotation`] per open frame and runs every
//! change through [`Annotation::apply`]; undo is a stack of earlier annotations (they are
//! small: no pixels, only region ids).
//!
//! Objects are numbered once and keep their number: a deleted object stays in the list,
//! marked deleted, so that supporters and undo history never point at the wrong object.

use serde::{Deserialize, Serialize};

use crate::frame::Frame;
use crate::frame::classes::ClassList;
use crate::frame::support::SupportType;
use crate::geometry::FrameAnalysis;
use crate::regions::segment::SegmentConfig;
use crate::regions::truth::RegionSupporter;
use crate::regions::{FrameGeometry, Region, RegionConfig, RegionSource, build_region, finish};
use crate::support::energy::{FrameInference, HeldSupport};

use super::build::{GraphConfig, build_graph, frame_ref, objects_from_regions};
use super::model::{FrameRef, Provenance, Relation, RelationEdge, SceneGraph};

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

/// An edit of pixels ([`Annotation::apply_pixel_edit`]): it needs the regions the annotation
/// names and the image size.
#[derive(Clone, Debug, PartialEq)]
pub enum PixelEdit {
    /// Cut `object` along a drawn line (image points, pixels): the largest piece left keeps
    /// the object (its id, supporter and everything it supports, the cut's own pixels); the
    /// other pieces become a new object of the same class, colour and supporter.
    Split { object: usize, cut: Vec<[f64; 2]> },
    /// The brush: every pixel within `radius` of the stroke (image points) moves to
    /// `object`, whichever object had it. An object left without pixels is deleted, as by
    /// [`Edit::Delete`] (what it supported becomes unknown).
    Paint {
        object: usize,
        stroke: Vec<[f64; 2]>,
        radius: f64,
    },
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

/// One change an annotator makes. Objects are named by their index in
/// [`Annotation::objects`].
#[derive(Clone, Debug, PartialEq)]
pub enum Edit {
    SetClass {
        object: usize,
        class: u16,
    },
    SetColour {
        object: usize,
        colour: Option<String>,
    },
    /// Set the supporter (`Region { region }` names an object).
    SetSupporter {
        object: usize,
        supporter: RegionSupporter,
    },
    /// From below to from behind and back.
    FlipSupportType {
        object: usize,
    },
    /// Supported by something hidden, keeping the support type.
    MarkHidden {
        object: usize,
    },
    /// A new object for what the regions missed, from a box in pixels.
    AddObject {
        drawn_box: [f64; 4],
        class: u16,
    },
    Delete {
        object: usize,
    },
    /// `from` becomes part of `into`; whatever `from` supported, `into` supports.
    Merge {
        into: usize,
        from: usize,
    },
    SetRelation {
        subject: usize,
        object: usize,
        relation: Option<Relation>,
    },
    SetSceneType {
        scene_type: String,
    },
    SetVerified {
        verified: bool,
    },
}

/// Why an edit was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EditError {
    #[error("there is no object {0}")]
    NoObject(usize),
    #[error("object {0} cannot support itself")]
    SelfSupport(usize),
    #[error("object {0} has no support type to flip (it is the floor or its supporter is unknown)")]
    NoSupportType(usize),
    #[error("unknown class id {0}")]
    UnknownClass(u16),
    #[error("unknown colour {0:?}")]
    UnknownColour(String),
    #[error("unknown scene type {0:?}")]
    UnknownSceneType(String),
    #[error("an object cannot be merged with itself")]
    MergeSelf,
    #[error("the box {0:?} is empty")]
    EmptyBox([f64; 4]),
    #[error("the cut does not divide object {0} into two pieces")]
    CutDoesNotDivide(usize),
    #[error("the stroke covers no pixel of the image")]
    EmptyStroke,
}

/// Something an annotator must fix, with the objects involved.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AnnotationProblem {
    pub message: String,
    pub objects: Vec<usize>,
}

/// The regions an annotation stands for and which object each came from.
#[derive(Clone, Debug, Default)]
pub struct Derived {
    pub regions: Vec<Region>,
    /// `object_of[k]`: the object of region `k`.
    pub object_of: Vec<usize>,
    /// `region_of[o]`: the region of object `o` (none when deleted or empty).
    pub region_of: Vec<Option<usize>>,
    /// Objects that have no pixels left (a box over other objects only).
    pub empty: Vec<usize>,
}

impl Annotation {
    /// An annotation that starts from an inference over `regions`.
    #[must_use]
    pub fn from_inference(frame: &Frame, regions: &[Region], inference: &FrameInference) -> Self {
        let cl = ClassList::builtin();
        let objects = regions
            .iter()
            .map(|r| {
                let ri = inference.regions.get(r.id);
                AnnotatedObject {
                    parts: vec![r.id],
                    drawn_box: None,
                    class: ri.map_or(r.class, |x| x.class),
                    colour: ri.map(|x| x.colour.clone()).filter(|c| !c.is_empty()),
                    supporter: ri.map_or(RegionSupporter::Unknown, |x| x.supporter),
                    class_held: false,
                    supporter_held: false,
                    deleted: false,
                    added: Vec::new(),
                    removed: Vec::new(),
                }
            })
            .collect();
        // The dataset's scene type where it has one (NYUv2's sceneTypes, a folder's
        // frame.json), else the scene classifier's.
        Self::new(
            frame,
            RegionBasis::guess(regions, frame.width(), frame.height()),
            frame
                .scene_type
                .and_then(|s| cl.scene_types.get(s))
                .or_else(|| cl.scene_types.get(inference.scene_type))
                .cloned(),
            objects,
            Provenance {
                inferred_by: Some(format!(
                    "support-graph {} ({:?})",
                    env!("CARGO_PKG_VERSION"),
                    inference.method
                )),
                ..Provenance::default()
            },
        )
    }

    fn new(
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

    /// An annotation that starts from the regions' own classes and the given supporters
    /// (ground truth, or unknown for a frame nobody has annotated).
    #[must_use]
    pub fn from_regions(
        frame: &Frame,
        regions: &[Region],
        supporters: &[RegionSupporter],
        colours: &[Option<String>],
    ) -> Self {
        let cl = ClassList::builtin();
        let objects = regions
            .iter()
            .map(|r| AnnotatedObject {
                parts: vec![r.id],
                drawn_box: None,
                class: r.class,
                colour: colours.get(r.id).cloned().flatten(),
                supporter: supporters
                    .get(r.id)
                    .copied()
                    .unwrap_or(RegionSupporter::Unknown),
                class_held: false,
                supporter_held: false,
                deleted: false,
                added: Vec::new(),
                removed: Vec::new(),
            })
            .collect();
        Self::new(
            frame,
            RegionBasis::guess(regions, frame.width(), frame.height()),
            frame
                .scene_type
                .and_then(|s| cl.scene_types.get(s).cloned()),
            objects,
            Provenance::default(),
        )
    }

    fn live(&self, o: usize) -> Result<&AnnotatedObject, EditError> {
        self.objects
            .get(o)
            .filter(|x| !x.deleted)
            .ok_or(EditError::NoObject(o))
    }

    fn live_mut(&mut self, o: usize) -> Result<&mut AnnotatedObject, EditError> {
        self.objects
            .get_mut(o)
            .filter(|x| !x.deleted)
            .ok_or(EditError::NoObject(o))
    }

    /// Applies one edit; on an error nothing has changed. Every accepted edit marks the
    /// annotation edited (verification apart).
    pub fn apply(&mut self, edit: &Edit) -> Result<(), EditError> {
        let cl = ClassList::builtin();
        match edit {
            Edit::SetClass { object, class } => {
                if usize::from(*class) == 0 || usize::from(*class) > cl.working.len() {
                    return Err(EditError::UnknownClass(*class));
                }
                let o = self.live_mut(*object)?;
                o.class = *class;
                o.class_held = true;
            }
            Edit::SetColour { object, colour } => {
                if let Some(c) = colour
                    && !cl.colours.contains(c)
                {
                    return Err(EditError::UnknownColour(c.clone()));
                }
                self.live_mut(*object)?.colour.clone_from(colour);
            }
            Edit::SetSupporter { object, supporter } => {
                if let RegionSupporter::Region { region, .. } = supporter {
                    if region == object {
                        return Err(EditError::SelfSupport(*object));
                    }
                    self.live(*region)?;
                }
                let o = self.live_mut(*object)?;
                o.supporter = *supporter;
                o.supporter_held = true;
            }
            Edit::FlipSupportType { object } => {
                let o = self.live_mut(*object)?;
                let flip = |t: SupportType| match t {
                    SupportType::Below => SupportType::Behind,
                    SupportType::Behind => SupportType::Below,
                };
                o.supporter = match o.supporter {
                    RegionSupporter::Region {
                        region,
                        support_type,
                    } => RegionSupporter::Region {
                        region,
                        support_type: flip(support_type),
                    },
                    RegionSupporter::Hidden { support_type } => RegionSupporter::Hidden {
                        support_type: flip(support_type),
                    },
                    _ => return Err(EditError::NoSupportType(*object)),
                };
                o.supporter_held = true;
            }
            Edit::MarkHidden { object } => {
                let o = self.live_mut(*object)?;
                let support_type = o.supporter.support_type().unwrap_or(SupportType::Below);
                o.supporter = RegionSupporter::Hidden { support_type };
                o.supporter_held = true;
            }
            Edit::AddObject { drawn_box, class } => {
                let [x0, y0, x1, y1] = *drawn_box;
                if !(x1 - x0 >= 1.0 && y1 - y0 >= 1.0) {
                    return Err(EditError::EmptyBox(*drawn_box));
                }
                if usize::from(*class) == 0 || usize::from(*class) > cl.working.len() {
                    return Err(EditError::UnknownClass(*class));
                }
                self.objects.push(AnnotatedObject {
                    parts: Vec::new(),
                    drawn_box: Some(*drawn_box),
                    class: *class,
                    colour: None,
                    supporter: RegionSupporter::Unknown,
                    class_held: true,
                    supporter_held: false,
                    deleted: false,
                    added: Vec::new(),
                    removed: Vec::new(),
                });
            }
            Edit::Delete { object } => {
                self.live(*object)?;
                self.objects[*object].deleted = true;
                for o in &mut self.objects {
                    if matches!(o.supporter, RegionSupporter::Region { region, .. } if region == *object)
                    {
                        o.supporter = RegionSupporter::Unknown;
                    }
                }
                self.relations
                    .retain(|r| r.subject != *object && r.object != *object);
            }
            Edit::Merge { into, from } => {
                if into == from {
                    return Err(EditError::MergeSelf);
                }
                self.live(*into)?;
                let taken = self.live(*from)?.clone();
                let target = &mut self.objects[*into];
                target.parts.extend(taken.parts);
                target.parts.sort_unstable();
                target.parts.dedup();
                if target.drawn_box.is_none() {
                    target.drawn_box = taken.drawn_box;
                }
                // The parts of two objects never share a pixel, so the union of what each
                // took and gave away is what the merged object took and gave away.
                for (mine, theirs) in [
                    (&mut target.added, &taken.added),
                    (&mut target.removed, &taken.removed),
                ] {
                    let mut all = from_runs(mine);
                    all.extend(from_runs(theirs));
                    all.sort_unstable();
                    all.dedup();
                    *mine = to_runs(&all);
                }
                self.objects[*from].deleted = true;
                for (k, o) in self.objects.iter_mut().enumerate() {
                    if let RegionSupporter::Region {
                        region,
                        support_type,
                    } = o.supporter
                        && region == *from
                    {
                        o.supporter = if k == *into {
                            RegionSupporter::Unknown
                        } else {
                            RegionSupporter::Region {
                                region: *into,
                                support_type,
                            }
                        };
                    }
                }
                self.relations
                    .retain(|r| r.subject != *from && r.object != *from);
            }
            Edit::SetRelation {
                subject,
                object,
                relation,
            } => {
                self.live(*subject)?;
                self.live(*object)?;
                if subject == object {
                    return Err(EditError::SelfSupport(*subject));
                }
                self.relations.retain(|r| {
                    !((r.subject == *subject && r.object == *object)
                        || (r.subject == *object && r.object == *subject))
                });
                self.relations.push(RelationOverride {
                    subject: *subject,
                    object: *object,
                    relation: *relation,
                });
            }
            Edit::SetSceneType { scene_type } => {
                if !cl.scene_types.contains(scene_type) {
                    return Err(EditError::UnknownSceneType(scene_type.clone()));
                }
                self.scene_type.clone_from(scene_type);
            }
            Edit::SetVerified { verified } => {
                self.provenance.verified = *verified;
                return Ok(());
            }
        }
        self.provenance.edited = true;
        Ok(())
    }

    /// The objects not deleted, in order.
    pub fn live_objects(&self) -> impl Iterator<Item = (usize, &AnnotatedObject)> {
        self.objects.iter().enumerate().filter(|(_, o)| !o.deleted)
    }

    /// The first live object (from `after`, wrapping) whose supporter is unknown.
    #[must_use]
    pub fn next_unsupported(&self, after: Option<usize>) -> Option<usize> {
        let n = self.objects.len();
        let start = after.map_or(0, |a| a + 1);
        (0..n).map(|k| (start + k) % n.max(1)).find(|&k| {
            self.objects
                .get(k)
                .is_some_and(|o| !o.deleted && o.supporter == RegionSupporter::Unknown)
        })
    }

    /// What an annotator must fix before the annotation is ground truth: objects whose
    /// supporter is unknown, support cycles, more than one floor, a floor that is supported
    /// or an object that claims to be the floor. Each problem names its objects.
    #[must_use]
    pub fn problems(&self) -> Vec<AnnotationProblem> {
        let cl = ClassList::builtin();
        let floor_class = cl.working_id("floor").unwrap_or(1);
        let name = |o: usize| {
            format!(
                "{} ({o})",
                self.objects
                    .get(o)
                    .map_or("?", |x| cl.working_name(x.class))
            )
        };
        let mut out = Vec::new();
        let floors: Vec<usize> = self
            .live_objects()
            .filter(|(_, o)| o.class == floor_class)
            .map(|(k, _)| k)
            .collect();
        if floors.len() > 1 {
            out.push(AnnotationProblem {
                message: format!("{} floors", floors.len()),
                objects: floors,
            });
        }
        for (k, o) in self.live_objects() {
            let problem = match (o.class == floor_class, o.supporter) {
                (false, RegionSupporter::Unknown) => Some(format!("{} has no supporter", name(k))),
                (false, RegionSupporter::Floor) => Some(format!(
                    "{} is marked as the floor but its class is not floor",
                    name(k)
                )),
                (true, RegionSupporter::Region { .. } | RegionSupporter::Hidden { .. }) => {
                    Some(format!("{} is the floor but has a supporter", name(k)))
                }
                _ => None,
            };
            if let Some(message) = problem {
                out.push(AnnotationProblem {
                    message,
                    objects: vec![k],
                });
            }
        }
        for cycle in self.support_cycles() {
            let names: Vec<String> = cycle.iter().map(|&c| name(c)).collect();
            out.push(AnnotationProblem {
                message: format!("support cycle: {}", names.join(" -> ")),
                objects: cycle,
            });
        }
        // Parts that cannot be meant: two objects made of one region, an object of nothing.
        let mut owner = std::collections::BTreeMap::new();
        for (k, o) in self.live_objects() {
            if o.parts.is_empty() && o.drawn_box.is_none() && o.added.is_empty() {
                out.push(AnnotationProblem {
                    message: format!("{} has no parts (no region, box or pixels)", name(k)),
                    objects: vec![k],
                });
            }
            for &r in &o.parts {
                if let Some(j) = owner.insert(r, k)
                    && j != k
                {
                    out.push(AnnotationProblem {
                        message: format!("{} and {} both claim region {r}", name(j), name(k)),
                        objects: vec![j, k],
                    });
                }
            }
        }
        out
    }

    /// Every cycle along "supported by" among the live objects (two objects that support each
    /// other, or a longer ring), each once, in the order the walk meets it.
    #[must_use]
    pub fn support_cycles(&self) -> Vec<Vec<usize>> {
        let next = |k: usize| match self.objects.get(k).map(|o| o.supporter) {
            Some(RegionSupporter::Region { region, .. })
                if self.objects.get(region).is_some_and(|o| !o.deleted) =>
            {
                Some(region)
            }
            _ => None,
        };
        let mut out = Vec::new();
        let mut state = vec![0u8; self.objects.len()];
        for (start, _) in self.live_objects() {
            let mut path = Vec::new();
            let mut v = start;
            // The vertex the walk came back to, if it did.
            let mut back_at = None;
            while state[v] == 0 {
                state[v] = 1;
                path.push(v);
                match next(v) {
                    Some(s) if state[s] == 1 => {
                        back_at = Some(s);
                        break;
                    }
                    Some(s) => v = s,
                    None => break,
                }
            }
            if let Some(v) = back_at
                && let Some(from) = path.iter().position(|&x| x == v)
            {
                out.push(path[from..].to_vec());
            }
            for x in path {
                state[x] = 2;
            }
        }
        out
    }

    /// Pixels of the live objects' parts, which a drawn box does not take.
    fn parts_taken(&self, base: &[Region], n_pixels: usize) -> Vec<bool> {
        let mut taken = vec![false; n_pixels];
        if self.live_objects().any(|(_, o)| o.drawn_box.is_some()) {
            for (_, o) in self.live_objects() {
                for p in o.parts.iter().filter_map(|&r| base.get(r)) {
                    for &px in &p.pixels {
                        if let Some(t) = taken.get_mut(px as usize) {
                            *t = true;
                        }
                    }
                }
            }
        }
        taken
    }

    /// Every object's pixels (none for a deleted one), ascending; `width` and `n_pixels` of
    /// the image the base regions were found in.
    #[must_use]
    pub fn object_pixels(&self, base: &[Region], width: usize, n_pixels: usize) -> Vec<Vec<u32>> {
        let taken = self.parts_taken(base, n_pixels);
        self.objects
            .iter()
            .map(|o| {
                if o.deleted {
                    Vec::new()
                } else {
                    pixels_of(o, base, &taken, width)
                }
            })
            .collect()
    }

    /// Gives object `k` exactly `pixels` (ascending), recording what it took and gave away
    /// against its parts and box.
    fn set_pixels(&mut self, k: usize, pixels: &[u32], base: &[Region], taken: &[bool], w: usize) {
        let own = base_pixels(&self.objects[k], base, taken, w);
        let now: std::collections::BTreeSet<u32> = pixels.iter().copied().collect();
        let own_set: std::collections::BTreeSet<u32> = own.iter().copied().collect();
        let added: Vec<u32> = pixels
            .iter()
            .copied()
            .filter(|p| !own_set.contains(p))
            .collect();
        let removed: Vec<u32> = own.into_iter().filter(|p| !now.contains(p)).collect();
        let o = &mut self.objects[k];
        o.added = to_runs(&added);
        o.removed = to_runs(&removed);
    }

    /// Applies a cut or a brush stroke over the regions `base` the annotation names, in an
    /// image of `width` x `height`; on an error nothing has changed. Returns the new object
    /// of a split.
    pub fn apply_pixel_edit(
        &mut self,
        edit: &PixelEdit,
        base: &[Region],
        width: u32,
        height: u32,
    ) -> Result<Option<usize>, EditError> {
        let (w, h) = (width as usize, height as usize);
        let taken = self.parts_taken(base, w * h);
        match edit {
            PixelEdit::Split { object, cut } => {
                let o = self.live(*object)?;
                let pixels = pixels_of(o, base, &taken, w);
                let line = line_pixels(cut, 0.0, w, h);
                let pieces = cut_pieces(&pixels, &line, w, h);
                // The largest piece keeps the object; pieces of fewer pixels than a region
                // needs stay with it too.
                let min = RegionConfig::default().min_pixels;
                let mut new: Vec<u32> = pieces
                    .iter()
                    .skip(1)
                    .filter(|p| p.len() >= min)
                    .flatten()
                    .copied()
                    .collect();
                if new.is_empty() {
                    return Err(EditError::CutDoesNotDivide(*object));
                }
                new.sort_unstable();
                let new_set: std::collections::BTreeSet<u32> = new.iter().copied().collect();
                let kept: Vec<u32> = pixels
                    .into_iter()
                    .filter(|p| !new_set.contains(p))
                    .collect();
                let mut part = self.objects[*object].clone();
                part.parts = Vec::new();
                part.drawn_box = None;
                part.added = to_runs(&new);
                part.removed = Vec::new();
                self.set_pixels(*object, &kept, base, &taken, w);
                self.objects.push(part);
                self.provenance.edited = true;
                Ok(Some(self.objects.len() - 1))
            }
            PixelEdit::Paint {
                object,
                stroke,
                radius,
            } => {
                self.live(*object)?;
                let painted = line_pixels(stroke, radius.max(0.0), w, h);
                if painted.is_empty() {
                    return Err(EditError::EmptyStroke);
                }
                let set: std::collections::BTreeSet<u32> = painted.iter().copied().collect();
                let current = self.object_pixels(base, w, w * h);
                let mut emptied = Vec::new();
                for (k, pixels) in current.iter().enumerate() {
                    if k == *object || !pixels.iter().any(|p| set.contains(p)) {
                        continue;
                    }
                    let left: Vec<u32> = pixels
                        .iter()
                        .copied()
                        .filter(|p| !set.contains(p))
                        .collect();
                    if left.is_empty() {
                        emptied.push(k);
                    }
                    self.set_pixels(k, &left, base, &taken, w);
                }
                let mut mine = current[*object].clone();
                mine.extend(painted);
                mine.sort_unstable();
                mine.dedup();
                self.set_pixels(*object, &mine, base, &taken, w);
                for k in emptied {
                    self.apply(&Edit::Delete { object: k })?;
                }
                self.provenance.edited = true;
                Ok(None)
            }
        }
    }

    /// The regions the objects stand for: an object of one region keeps it as it is; merged,
    /// drawn, cut and painted objects are rebuilt from their pixels. Region ids are
    /// renumbered in object order; supporters map through [`Derived::region_of`].
    #[must_use]
    pub fn derive(&self, frame: &Frame, analysis: &FrameAnalysis, base: &[Region]) -> Derived {
        let w = frame.width() as usize;
        let n_pixels = frame.depth.metres.len();
        let n_classes = ClassList::builtin().working.len();
        let taken = self.parts_taken(base, n_pixels);
        let geo = FrameGeometry {
            cloud: &analysis.cloud,
            normals: &analysis.normals,
            alignment: &analysis.alignment,
        };
        let mut out = Derived {
            region_of: vec![None; self.objects.len()],
            ..Derived::default()
        };
        for (k, o) in self.live_objects() {
            let one_hot = || {
                let mut p = vec![0.0f32; n_classes];
                if let Some(x) = p.get_mut(usize::from(o.class).saturating_sub(1)) {
                    *x = 1.0;
                }
                p
            };
            let unchanged = o.added.is_empty() && o.removed.is_empty();
            let region = if let ([r], None, true) = (o.parts.as_slice(), o.drawn_box, unchanged) {
                base.get(*r).cloned().map(|mut reg| {
                    if o.class_held {
                        reg.class_probs = one_hot();
                    }
                    reg
                })
            } else {
                let pixels = pixels_of(o, base, &taken, w);
                build_region(
                    frame,
                    &geo,
                    RegionSource::Labels,
                    o.parts
                        .first()
                        .map_or(0, |&r| base.get(r).map_or(0, |b| b.origin)),
                    pixels,
                    one_hot(),
                    &RegionConfig::default(),
                )
            };
            match region {
                Some(mut r) => {
                    r.class = o.class;
                    out.region_of[k] = Some(out.regions.len());
                    out.object_of.push(k);
                    out.regions.push(r);
                }
                None => out.empty.push(k),
            }
        }
        finish(&mut out.regions, frame.width(), frame.height());
        out
    }

    /// The supporter of each derived region, in region ids.
    #[must_use]
    pub fn region_supporters(&self, d: &Derived) -> Vec<RegionSupporter> {
        d.object_of
            .iter()
            .map(|&o| match self.objects[o].supporter {
                RegionSupporter::Region {
                    region,
                    support_type,
                } => match d.region_of.get(region).copied().flatten() {
                    Some(r) => RegionSupporter::Region {
                        region: r,
                        support_type,
                    },
                    None => RegionSupporter::Unknown,
                },
                s => s,
            })
            .collect()
    }

    /// The supporters the annotator set, as constraints for inference over the derived
    /// regions.
    #[must_use]
    pub fn held(&self, d: &Derived) -> Vec<HeldSupport> {
        let sup = self.region_supporters(d);
        d.object_of
            .iter()
            .enumerate()
            .filter(|(_, o)| self.objects[**o].supporter_held)
            .map(|(r, _)| HeldSupport {
                region: r,
                supporter: sup[r],
            })
            .collect()
    }

    /// Takes what an inference over the derived regions found for every class and supporter
    /// the annotator has not set, and its scene type where the dataset has none for the
    /// frame (`dataset_scene_type`) and the annotator has not edited.
    pub fn update_from_inference(
        &mut self,
        d: &Derived,
        inference: &FrameInference,
        dataset_scene_type: Option<usize>,
    ) {
        let cl = ClassList::builtin();
        for ri in &inference.regions {
            let Some(&o) = d.object_of.get(ri.region) else {
                continue;
            };
            let obj = &mut self.objects[o];
            if !obj.class_held {
                obj.class = ri.class;
            }
            if obj.colour.is_none() && !ri.colour.is_empty() {
                obj.colour = Some(ri.colour.clone());
            }
            if !obj.supporter_held {
                obj.supporter = match ri.supporter {
                    RegionSupporter::Region {
                        region,
                        support_type,
                    } => match d.object_of.get(region) {
                        Some(&s) => RegionSupporter::Region {
                            region: s,
                            support_type,
                        },
                        None => RegionSupporter::Unknown,
                    },
                    s => s,
                };
            }
        }
        if !self.provenance.edited
            && dataset_scene_type.is_none()
            && let Some(s) = cl.scene_types.get(inference.scene_type)
        {
            self.scene_type.clone_from(s);
        }
    }

    /// The scene graph of the annotation (Algorithm 1 over the derived regions, then the
    /// annotator's relative positions), with the annotation's provenance.
    #[must_use]
    pub fn graph(&self, analysis: &FrameAnalysis, d: &Derived, cfg: &GraphConfig) -> SceneGraph {
        let classes: Vec<u16> = d.object_of.iter().map(|&o| self.objects[o].class).collect();
        let colours: Vec<Option<String>> = d
            .object_of
            .iter()
            .map(|&o| self.objects[o].colour.clone())
            .collect();
        let supporters = self.region_supporters(d);
        let objects = objects_from_regions(
            &d.regions,
            &classes,
            &supporters,
            &colours,
            &analysis.alignment,
        );
        let mut g = build_graph(self.frame.clone(), &self.scene_type, &objects, cfg);
        let vertex_of_object = |o: usize| {
            let r = d.region_of.get(o).copied().flatten()?;
            g.vertices
                .iter()
                .find(|v| v.region == Some(r))
                .map(|v| v.id)
        };
        let mut relations = g.relations.clone();
        for ov in &self.relations {
            let (Some(a), Some(b)) = (vertex_of_object(ov.subject), vertex_of_object(ov.object))
            else {
                continue;
            };
            relations.retain(|e| {
                !((e.subject == a && e.object == b) || (e.subject == b && e.object == a))
            });
            if let Some(rel) = ov.relation {
                relations.push(RelationEdge {
                    subject: a,
                    relation: rel,
                    object: b,
                });
                relations.push(RelationEdge {
                    subject: b,
                    relation: rel.mirror(),
                    object: a,
                });
            }
        }
        relations.sort_unstable();
        relations.dedup();
        g.relations = relations;
        g.provenance = self.provenance.clone();
        g
    }
}

/// An object's pixels from its parts and its drawn box alone (the box takes the pixels
/// in it that no live object's part has), ascending.
fn base_pixels(o: &AnnotatedObject, base: &[Region], taken: &[bool], w: usize) -> Vec<u32> {
    let n_pixels = taken.len();
    let mut pixels: Vec<u32> = o
        .parts
        .iter()
        .filter_map(|&r| base.get(r))
        .flat_map(|r| r.pixels.iter().copied())
        .collect();
    if let Some([x0, y0, x1, y1]) = o.drawn_box {
        let h = n_pixels / w.max(1);
        let clamp = |v: f64, hi: usize| (v.max(0.0) as usize).min(hi);
        for y in clamp(y0, h)..clamp(y1, h) {
            for x in clamp(x0, w)..clamp(x1, w) {
                let p = y * w + x;
                if !taken[p] {
                    pixels.push(p as u32);
                }
            }
        }
    }
    pixels.sort_unstable();
    pixels.dedup();
    pixels
}

/// An object's pixels: those of its parts and box, less what it gave away, plus what it
/// took ([`AnnotatedObject::added`], [`AnnotatedObject::removed`]), ascending.
fn pixels_of(o: &AnnotatedObject, base: &[Region], taken: &[bool], w: usize) -> Vec<u32> {
    let mut pixels = base_pixels(o, base, taken, w);
    // Runs are kept to the image (`taken` has a flag a pixel): a hand-edited file's run past
    // it would index out of the frame, a huge count take gigabytes.
    let n = taken.len();
    if !o.removed.is_empty() {
        let removed: std::collections::BTreeSet<u32> =
            runs_within(&o.removed, n).into_iter().collect();
        pixels.retain(|p| !removed.contains(p));
    }
    if !o.added.is_empty() {
        pixels.extend(runs_within(&o.added, n));
        pixels.sort_unstable();
        pixels.dedup();
    }
    pixels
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
fn runs_within(runs: &[[u32; 2]], n: usize) -> Vec<u32> {
    let n = u32::try_from(n).unwrap_or(u32::MAX);
    runs.iter()
        .filter(|&&[first, _]| first < n)
        .flat_map(|&[first, count]| first..first.saturating_add(count).min(n))
        .collect()
}

/// The pixels of a `width` x `height` image whose centre lies within `radius` of the polyline
/// through `points` (image coordinates, pixel (x, y) spanning x..x+1), or, with radius 0,
/// the pixels the line passes through (an 8-connected line, which no 4-connected path
/// crosses). Ascending.
#[must_use]
pub fn line_pixels(points: &[[f64; 2]], radius: f64, width: usize, height: usize) -> Vec<u32> {
    let mut out = std::collections::BTreeSet::new();
    let points: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    let segments: Vec<([f64; 2], [f64; 2])> = if points.len() == 1 {
        vec![(points[0], points[0])]
    } else {
        points.windows(2).map(|s| (s[0], s[1])).collect()
    };
    let mut put = |x: f64, y: f64| {
        if x >= 0.0 && y >= 0.0 && (x as usize) < width && (y as usize) < height {
            out.insert((y as usize * width + x as usize) as u32);
        }
    };
    for (a, b) in segments {
        if radius <= 0.0 {
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let steps = (len * 4.0).ceil().max(1.0) as usize;
            for i in 0..=steps {
                let t = i as f64 / steps as f64;
                put(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            }
            continue;
        }
        let (x0, x1) = (a[0].min(b[0]) - radius, a[0].max(b[0]) + radius);
        let (y0, y1) = (a[1].min(b[1]) - radius, a[1].max(b[1]) + radius);
        let d = [b[0] - a[0], b[1] - a[1]];
        let dd = d[0] * d[0] + d[1] * d[1];
        for y in (y0.floor().max(0.0) as usize)..=(y1.ceil().max(0.0) as usize).min(height) {
            for x in (x0.floor().max(0.0) as usize)..=(x1.ceil().max(0.0) as usize).min(width) {
                let c = [x as f64 + 0.5, y as f64 + 0.5];
                let t = if dd > 0.0 {
                    (((c[0] - a[0]) * d[0] + (c[1] - a[1]) * d[1]) / dd).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let q = [a[0] + t * d[0], a[1] + t * d[1]];
                if (c[0] - q[0]).powi(2) + (c[1] - q[1]).powi(2) <= radius * radius {
                    put(c[0], c[1]);
                }
            }
        }
    }
    out.into_iter().collect()
}

/// The 4-connected pieces of `pixels` once the pixels of `line` are taken out, largest first
/// (ties: the one with the lowest pixel first); the line's own pixels of the object join the
/// largest piece.
fn cut_pieces(pixels: &[u32], line: &[u32], width: usize, height: usize) -> Vec<Vec<u32>> {
    let inside: std::collections::BTreeSet<u32> = pixels.iter().copied().collect();
    let cut: std::collections::BTreeSet<u32> = line.iter().copied().collect();
    let mut seen = std::collections::BTreeSet::new();
    let mut pieces: Vec<Vec<u32>> = Vec::new();
    for &start in pixels {
        if cut.contains(&start) || !seen.insert(start) {
            continue;
        }
        let mut piece = vec![start];
        let mut stack = vec![start];
        while let Some(p) = stack.pop() {
            let (x, y) = (p as usize % width, p as usize / width);
            let mut next = Vec::with_capacity(4);
            if x > 0 {
                next.push(p - 1);
            }
            if x + 1 < width {
                next.push(p + 1);
            }
            if y > 0 {
                next.push(p - width as u32);
            }
            if y + 1 < height {
                next.push(p + width as u32);
            }
            for q in next {
                if inside.contains(&q) && !cut.contains(&q) && seen.insert(q) {
                    piece.push(q);
                    stack.push(q);
                }
            }
        }
        piece.sort_unstable();
        pieces.push(piece);
    }
    pieces.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    let on_line: Vec<u32> = pixels.iter().copied().filter(|p| cut.contains(p)).collect();
    match pieces.first_mut() {
        Some(first) => {
            first.extend(on_line);
            first.sort_unstable();
        }
        None if !on_line.is_empty() => pieces.push(on_line),
        None => {}
    }
    pieces
}
