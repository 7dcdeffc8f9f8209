//! Regions from detections ("object segmentation", the paper's Section 3): a detection file
//! format, COCO-style results, weighted non-maximum suppression, and segmentation of each kept
//! box by superpixels.
//!
//! The detection file (`support-graph/detections`, version 1):
//!
//! ```json
//! { "format": "support-graph/detections", "version": 1,
//!   "frames": [ { "frame": "nyu-0433", "width": 640, "height": 480,
//!     "detections": [ { "box": [120.0, 200.0, 260.0, 410.0], "sb": 0.93,
//!                       "sc": { "chair": 0.81, "sofa": 0.12 } } ] } ] }
//! ```
//!
//! `box` is [x0, y0, x1, y1] in pixels, `sb` the box confidence and `sc` per-class scores over
//! working class names. COCO results (`[{"image_id", "category_id", "bbox": [x, y, w, h],
//! "score"}]`) are read too; `category_id` is the working class id unless a categories list
//! (`{"categories": [{"id", "name"}]}`) names them.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::slic::Superpixels;
use super::{
    Box2, FrameGeometry, Region, RegionConfig, RegionRequest, RegionSource, build_regions, finish,
};
use crate::frame::classes::ClassList;
use crate::frame::{DepthMap, Frame};

/// One detection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// [x0, y0, x1, y1] in pixels.
    #[serde(rename = "box")]
    pub bbox: [f64; 4],
    /// Box confidence.
    pub sb: f64,
    /// Per-class scores by working class name.
    pub sc: BTreeMap<String, f64>,
}

/// The detections of one frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameDetections {
    pub frame: String,
    pub width: u32,
    pub height: u32,
    pub detections: Vec<Detection>,
}

/// A detection file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DetectionFile {
    pub format: String,
    pub version: u32,
    pub frames: Vec<FrameDetections>,
}

/// Format name of detection files.
pub const DETECTIONS_FORMAT: &str = "support-graph/detections";

/// Errors reading detections; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum DetectionError {
    #[error("{path}: {source}")]
    Io {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Format {
        path: std::path::PathBuf,
        message: String,
    },
}

#[derive(Deserialize)]
struct CocoResult {
    image_id: serde_json::Value,
    category_id: u32,
    bbox: [f64; 4],
    score: f64,
}

#[derive(Deserialize)]
struct CocoCategory {
    id: u32,
    name: String,
}

#[derive(Deserialize)]
struct CocoCategories {
    categories: Vec<CocoCategory>,
}

impl DetectionFile {
    /// Reads a detection file or COCO results (told apart by their shape). `categories`
    /// optionally names COCO category ids.
    pub fn read(path: &Path, categories: Option<&Path>) -> Result<Self, DetectionError> {
        let fmt = |message: String| DetectionError::Format {
            path: path.to_path_buf(),
            message,
        };
        let text = crate::util::output::read_regular_string(path).map_err(|source| {
            DetectionError::Io {
                path: path.to_path_buf(),
                source,
            }
        })?;
        let value: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| fmt(format!("invalid JSON: {e}")))?;
        if value.is_array() {
            let results: Vec<CocoResult> = serde_json::from_value(value)
                .map_err(|e| fmt(format!("not COCO detection results: {e}")))?;
            let names = match categories {
                Some(c) => {
                    let t = crate::util::output::read_regular_string(c).map_err(|source| {
                        DetectionError::Io {
                            path: c.to_path_buf(),
                            source,
                        }
                    })?;
                    let cats: CocoCategories =
                        serde_json::from_str(&t).map_err(|e| DetectionError::Format {
                            path: c.to_path_buf(),
                            message: format!("not a COCO categories list: {e}"),
                        })?;
                    cats.categories
                        .into_iter()
                        .map(|c| (c.id, c.name))
                        .collect()
                }
                None => ClassList::builtin()
                    .working
                    .iter()
                    .map(|c| (u32::from(c.id), c.name.clone()))
                    .collect::<BTreeMap<_, _>>(),
            };
            let mut frames: BTreeMap<String, FrameDetections> = BTreeMap::new();
            for (k, r) in results.into_iter().enumerate() {
                let name = names.get(&r.category_id).ok_or_else(|| {
                    fmt(format!(
                        "detection {k}: unknown category_id {}",
                        r.category_id
                    ))
                })?;
                let image = match &r.image_id {
                    serde_json::Value::String(s) => s.clone(),
                    other => other.to_string(),
                };
                let [x, y, bw, bh] = r.bbox;
                if bw < 0.0 || bh < 0.0 {
                    return Err(fmt(format!(
                        "detection {k}: bbox width {bw} or height {bh} is negative (COCO boxes \
                         are [x, y, width, height])"
                    )));
                }
                frames
                    .entry(image.clone())
                    .or_insert_with(|| FrameDetections {
                        frame: image,
                        width: 0,
                        height: 0,
                        detections: Vec::new(),
                    })
                    .detections
                    .push(Detection {
                        bbox: [x, y, x + bw, y + bh],
                        sb: r.score,
                        sc: BTreeMap::from([(name.clone(), r.score)]),
                    });
            }
            return Ok(Self {
                format: DETECTIONS_FORMAT.into(),
                version: 1,
                frames: frames.into_values().collect(),
            });
        }
        let file: DetectionFile =
            serde_json::from_value(value).map_err(|e| fmt(format!("not a detection file: {e}")))?;
        if file.format != DETECTIONS_FORMAT {
            return Err(fmt(format!(
                "format is '{}', expected '{DETECTIONS_FORMAT}'",
                file.format
            )));
        }
        if file.version > 1 {
            return Err(fmt(format!(
                "version {} is newer than this program reads (1)",
                file.version
            )));
        }
        // Two entries of one frame: which to take would be a guess.
        let mut seen = std::collections::BTreeSet::new();
        if let Some(f) = file.frames.iter().find(|f| !seen.insert(f.frame.as_str())) {
            return Err(fmt(format!(
                "frame '{}' is listed more than once; merge its detections into one entry",
                f.frame
            )));
        }
        Ok(file)
    }

    /// The detections of a frame by name, or by its index in the dataset (COCO image ids).
    pub fn for_frame(
        &self,
        path: &Path,
        name: &str,
        index: usize,
    ) -> Result<&FrameDetections, DetectionError> {
        self.frames
            .iter()
            .find(|f| f.frame == name || f.frame == index.to_string())
            .ok_or_else(|| DetectionError::Format {
                path: path.to_path_buf(),
                message: if self.frames.is_empty() {
                    format!("no detections for frame '{name}' (the file lists no frame)")
                } else {
                    format!(
                        "no detections for frame '{name}' (the file has: {})",
                        self.frames
                            .iter()
                            .map(|f| f.frame.as_str())
                            .take(10)
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                },
            })
    }
}

impl FrameDetections {
    /// An error naming `path` when these detections were made for an image of another size
    /// than the frame's `width` x `height` (a size of 0 x 0, as COCO results have, is not
    /// checked).
    pub fn check_size(&self, path: &Path, width: u32, height: u32) -> Result<(), DetectionError> {
        if (self.width, self.height) == (0, 0) || (self.width, self.height) == (width, height) {
            return Ok(());
        }
        Err(DetectionError::Format {
            path: path.to_path_buf(),
            message: format!(
                "the detections of '{}' were made for a {}x{} image, but the frame is {width}x{height}",
                self.frame, self.width, self.height
            ),
        })
    }
}

/// A checked detection: clipped box, scores over working classes.
#[derive(Clone, Debug)]
pub struct CleanDetection {
    pub index: usize,
    pub bbox: Box2,
    pub sb: f64,
    /// Score per working class (index = id - 1).
    pub scores: Vec<f64>,
    /// The best class id and its score.
    pub class: u16,
    pub class_score: f64,
}

/// Checks detections against the frame: boxes are clipped to the image, and empty boxes, NaN
/// scores and unknown class names are dropped with a warning that names the detection.
#[must_use]
pub fn clean(
    dets: &FrameDetections,
    width: u32,
    height: u32,
) -> (Vec<CleanDetection>, Vec<String>) {
    let classes = ClassList::builtin();
    let mut out = Vec::new();
    let mut warnings = Vec::new();
    for (k, d) in dets.detections.iter().enumerate() {
        let [x0, y0, x1, y1] = d.bbox;
        if !d.bbox.iter().all(|v| v.is_finite()) || !d.sb.is_finite() {
            warnings.push(format!(
                "detection {k} of '{}': NaN or infinite box or score; dropped",
                dets.frame
            ));
            continue;
        }
        if x1 < x0 || y1 < y0 {
            warnings.push(format!(
                "detection {k} of '{}': box {:?} is inverted (x1 < x0 or y1 < y0); its corners \
                 were swapped",
                dets.frame, d.bbox
            ));
        }
        let sb = d.sb.clamp(0.0, 1.0);
        if sb != d.sb {
            warnings.push(format!(
                "detection {k} of '{}': box score sb {} is outside [0, 1]; clamped",
                dets.frame, d.sb
            ));
        }
        let b = Box2 {
            x0: x0.min(x1).clamp(0.0, f64::from(width)),
            y0: y0.min(y1).clamp(0.0, f64::from(height)),
            x1: x1.max(x0).clamp(0.0, f64::from(width)),
            y1: y1.max(y0).clamp(0.0, f64::from(height)),
        };
        if b.x0 != x0.min(x1) || b.x1 != x1.max(x0) || b.y0 != y0.min(y1) || b.y1 != y1.max(y0) {
            warnings.push(format!(
                "detection {k} of '{}': box reaches outside the image; clipped",
                dets.frame
            ));
        }
        if b.area() < 1.0 {
            warnings.push(format!(
                "detection {k} of '{}': empty box; dropped",
                dets.frame
            ));
            continue;
        }
        let mut scores = vec![0.0; classes.working.len()];
        for (name, &s) in &d.sc {
            match classes.working_id(name) {
                Some(id) if s.is_finite() => {
                    if !(0.0..=1.0).contains(&s) {
                        warnings.push(format!(
                            "detection {k} of '{}': score {s} for '{name}' is outside [0, 1]; \
                             clamped",
                            dets.frame
                        ));
                    }
                    scores[usize::from(id) - 1] = s.clamp(0.0, 1.0);
                }
                Some(_) => warnings.push(format!(
                    "detection {k} of '{}': NaN score for '{name}'; ignored",
                    dets.frame
                )),
                None => warnings.push(format!(
                    "detection {k} of '{}': unknown class '{name}'; ignored",
                    dets.frame
                )),
            }
        }
        let (best, &score) = scores
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap_or((0, &0.0));
        if score <= 0.0 {
            warnings.push(format!(
                "detection {k} of '{}': no known class with a score; dropped",
                dets.frame
            ));
            continue;
        }
        out.push(CleanDetection {
            index: k,
            bbox: b,
            sb,
            scores,
            class: best as u16 + 1,
            class_score: score,
        });
    }
    (out, warnings)
}

/// Detection settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DetectionConfig {
    /// w of the weighted score sw = sb + w * sc that ranks boxes in suppression (the paper
    /// leaves it open; see NOTES.md, 9).
    pub score_weight: f64,
    /// Boxes of one class overlapping more than this (IoU) are suppressed.
    pub nms_iou: f64,
    /// A superpixel goes to a box when more than this share of its area lies inside.
    pub inside_share: f64,
    /// When no kept detection is of the floor (or of a wall), take the floor (the walls) from
    /// geometry: [`structure_from_geometry`].
    pub structure_from_geometry: bool,
}

impl Default for DetectionConfig {
    fn default() -> Self {
        Self {
            score_weight: 1.0,
            nms_iou: 0.5,
            inside_share: 0.8,
            structure_from_geometry: true,
        }
    }
}

/// Non-maximum suppression per class, ranking by sw = sb + w * sc.
#[must_use]
pub fn suppress(mut dets: Vec<CleanDetection>, cfg: &DetectionConfig) -> Vec<CleanDetection> {
    let sw = |d: &CleanDetection| d.sb + cfg.score_weight * d.class_score;
    dets.sort_by(|a, b| sw(b).total_cmp(&sw(a)).then(a.index.cmp(&b.index)));
    let mut kept: Vec<CleanDetection> = Vec::new();
    for d in dets {
        if !kept
            .iter()
            .any(|k| k.class == d.class && k.bbox.iou(&d.bbox) > cfg.nms_iou)
        {
            kept.push(d);
        }
    }
    kept
}

/// Segments the kept boxes with superpixels: from the smallest box up, a superpixel goes to a
/// box when more than `inside_share` of its area lies inside, and stays with the first (smaller)
/// box that takes it (NOTES.md, 10). With depth, a superpixel also has to lie at the depth of
/// the box's object (within 2.5 median absolute deviations plus 15 cm of the candidates'
/// median depth), so that a small box in front of a larger object does not take the pieces of
/// it that show around its own object. Returns one pixel list per detection (maybe empty).
#[must_use]
pub fn segment(
    dets: &[CleanDetection],
    sp: &Superpixels,
    depth: Option<&DepthMap>,
    cfg: &DetectionConfig,
) -> Vec<Vec<u32>> {
    let w = sp.width as usize;
    let mut sizes = vec![0_u32; sp.count];
    let mut depth_sum = vec![0.0_f64; sp.count];
    let mut depth_n = vec![0_u32; sp.count];
    for (p, &l) in sp.labels.iter().enumerate() {
        sizes[l as usize] += 1;
        if let Some(d) = depth
            .map(|d| d.metres[p])
            .filter(|d| d.is_finite() && *d > 0.0)
        {
            depth_sum[l as usize] += f64::from(d);
            depth_n[l as usize] += 1;
        }
    }
    let sp_depth: Vec<f64> = depth_sum
        .iter()
        .zip(&depth_n)
        .map(|(s, &n)| if n > 0 { s / f64::from(n) } else { f64::NAN })
        .collect();
    let mut taken = vec![false; sp.count];
    let mut order: Vec<usize> = (0..dets.len()).collect();
    order.sort_by(|&a, &b| {
        dets[a]
            .bbox
            .area()
            .total_cmp(&dets[b].bbox.area())
            .then(a.cmp(&b))
    });
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); dets.len()];
    let mut inside = vec![0_u32; sp.count];
    for k in order {
        let b = dets[k].bbox;
        let (x0, y0, x1, y1) = (
            b.x0 as usize,
            b.y0 as usize,
            (b.x1.ceil() as usize).min(w),
            (b.y1.ceil() as usize).min(sp.height as usize),
        );
        let mut touched = Vec::new();
        for y in y0..y1 {
            for x in x0..x1 {
                let l = sp.labels[y * w + x] as usize;
                if inside[l] == 0 {
                    touched.push(l);
                }
                inside[l] += 1;
            }
        }
        let mut chosen: Vec<usize> = touched
            .iter()
            .copied()
            .filter(|&l| !taken[l] && f64::from(inside[l]) > cfg.inside_share * f64::from(sizes[l]))
            .collect();
        // Depth consistency, weighted by superpixel size.
        let mut ds: Vec<(f64, u32)> = chosen
            .iter()
            .filter(|&&l| sp_depth[l].is_finite())
            .map(|&l| (sp_depth[l], sizes[l]))
            .collect();
        if ds.len() >= 3 {
            let wmedian = |v: &mut Vec<(f64, u32)>| {
                v.sort_by(|a, b| a.0.total_cmp(&b.0));
                let total: u64 = v.iter().map(|x| u64::from(x.1)).sum();
                let mut acc = 0;
                for x in v.iter() {
                    acc += u64::from(x.1);
                    if 2 * acc >= total {
                        return x.0;
                    }
                }
                v.last().map_or(0.0, |x| x.0)
            };
            let med = wmedian(&mut ds);
            let mut dev: Vec<(f64, u32)> = ds.iter().map(|(d, n)| ((d - med).abs(), *n)).collect();
            let mad = wmedian(&mut dev);
            let limit = 2.5 * mad + 0.15;
            chosen.retain(|&l| !sp_depth[l].is_finite() || (sp_depth[l] - med).abs() <= limit);
        }
        for &l in &touched {
            inside[l] = 0;
        }
        for l in chosen {
            taken[l] = true;
            members[k].push(l as u32);
        }
    }
    // Pixel lists in one pass.
    let mut owner = vec![u32::MAX; sp.count];
    for (k, m) in members.iter().enumerate() {
        for &l in m {
            owner[l as usize] = k as u32;
        }
    }
    let mut out: Vec<Vec<u32>> = vec![Vec::new(); dets.len()];
    for (p, &l) in sp.labels.iter().enumerate() {
        let o = owner[l as usize];
        if o != u32::MAX {
            out[o as usize].push(p as u32);
        }
    }
    out
}

/// The kept detections of a frame with their superpixel masks and the warnings about the
/// detections: clean, suppress and segment, done once for both the alignment's floor/wall cue
/// ([`surface_cue_of`]) and the regions ([`regions_from_masks`]).
#[derive(Clone, Debug)]
pub struct DetectionMasks {
    pub kept: Vec<CleanDetection>,
    /// One pixel list per kept detection (maybe empty).
    pub masks: Vec<Vec<u32>>,
    pub warnings: Vec<String>,
}

/// Cleans, suppresses and segments a frame's detections.
#[must_use]
pub fn detection_masks(
    frame: &Frame,
    dets: &FrameDetections,
    sp: &Superpixels,
    cfg: &DetectionConfig,
) -> DetectionMasks {
    let (clean, warnings) = clean(dets, frame.width(), frame.height());
    let kept = suppress(clean, cfg);
    let masks = segment(&kept, sp, Some(&frame.depth), cfg);
    DetectionMasks {
        kept,
        masks,
        warnings,
    }
}

/// The floor/wall cue of the alignment from detections: each kept detection's floor and wall
/// probabilities over its superpixel mask (the paper's I(y) P term where only detections exist).
#[must_use]
pub fn surface_cue(
    frame: &Frame,
    dets: &FrameDetections,
    sp: &Superpixels,
    cfg: &DetectionConfig,
) -> crate::geometry::SurfaceCue {
    surface_cue_of(frame, &detection_masks(frame, dets, sp, cfg))
}

/// [`surface_cue`] from detections already segmented.
#[must_use]
pub fn surface_cue_of(frame: &Frame, masks: &DetectionMasks) -> crate::geometry::SurfaceCue {
    let classes = ClassList::builtin();
    let n = (frame.width() * frame.height()) as usize;
    let (mut floor, mut wall) = (vec![0.0_f32; n], vec![0.0_f32; n]);
    let idx = |name: &str| classes.working_id(name).map(|id| usize::from(id) - 1);
    let (fi, wi) = (idx("floor"), idx("wall"));
    for (d, mask) in masks.kept.iter().zip(&masks.masks) {
        let total: f64 = d.scores.iter().sum::<f64>().max(1e-9);
        let pf = fi.map_or(0.0, |i| d.scores[i] / total) as f32;
        let pw = wi.map_or(0.0, |i| d.scores[i] / total) as f32;
        for &p in mask {
            if let (Some(f), Some(w)) = (floor.get_mut(p as usize), wall.get_mut(p as usize)) {
                *f = pf;
                *w = pw;
            }
        }
    }
    crate::geometry::SurfaceCue::from_probabilities(&floor, &wall)
}

/// Regions from detections: clean, suppress, segment, build. Returns the regions and the
/// warnings about the detections.
#[must_use]
pub fn regions_from_detections(
    frame: &Frame,
    geo: &FrameGeometry<'_>,
    dets: &FrameDetections,
    sp: &Superpixels,
    cfg: &DetectionConfig,
    rcfg: &RegionConfig,
) -> (Vec<Region>, Vec<String>) {
    regions_from_masks(frame, geo, detection_masks(frame, dets, sp, cfg), cfg, rcfg)
}

/// [`regions_from_detections`] from detections already segmented ([`detection_masks`]).
#[must_use]
pub fn regions_from_masks(
    frame: &Frame,
    geo: &FrameGeometry<'_>,
    masks: DetectionMasks,
    cfg: &DetectionConfig,
    rcfg: &RegionConfig,
) -> (Vec<Region>, Vec<String>) {
    let DetectionMasks {
        kept,
        masks,
        warnings,
    } = masks;
    let classes = ClassList::builtin();
    let boxed = |name: &str| {
        let id = classes.working_id(name);
        kept.iter().any(|d| Some(d.class) == id)
    };
    // Object detectors box no floor or walls: then they come from geometry, from the pixels
    // no detection took (the smallest-box-first rule, walls and floor being the largest).
    let mut taken = vec![false; (frame.width() * frame.height()) as usize];
    for m in &masks {
        for &p in m {
            taken[p as usize] = true;
        }
    }
    let structure = if cfg.structure_from_geometry {
        structure_from_geometry(frame, geo, &taken, !boxed("floor"), !boxed("wall"))
    } else {
        Vec::new()
    };
    let mut requests = Vec::with_capacity(kept.len() + structure.len());
    for (d, pixels) in kept.iter().zip(masks) {
        // Class probabilities: the detector's scores, normalised, with a floor so no class is
        // impossible.
        let total: f64 = d.scores.iter().sum::<f64>() + 1e-3 * d.scores.len() as f64;
        let probs: Vec<f32> = d
            .scores
            .iter()
            .map(|s| ((s + 1e-3) / total) as f32)
            .collect();
        requests.push(RegionRequest {
            source: RegionSource::Detection,
            origin: d.index,
            pixels,
            class_probs: probs,
        });
    }
    for (k, (class, pixels)) in structure.into_iter().enumerate() {
        let n = classes.working.len();
        let mut probs = vec![0.1 / (n.max(2) - 1) as f32; n];
        if let Some(p) = probs.get_mut(usize::from(class).saturating_sub(1)) {
            *p = 0.9;
        }
        requests.push(RegionRequest {
            source: RegionSource::Geometry,
            origin: k,
            pixels,
            class_probs: probs,
        });
    }
    // Detection masks and the structure's pixels are disjoint: one pass builds them all.
    let mut regions: Vec<Region> = build_regions(frame, geo, requests, rcfg)
        .into_iter()
        .flatten()
        .collect();
    finish(&mut regions, frame.width(), frame.height());
    (regions, warnings)
}

/// Tolerance of the floor and wall planes at camera depth `z` (metres): 3 cm plus 1 cm a metre,
/// about the sensor's noise at range.
fn plane_tolerance(z: f64) -> f64 {
    0.03 + 0.01 * z
}

/// A pixel that may belong to a wall: its index, what it passes of the wall tests, its room
/// x and z and the plane tolerance at its depth.
#[derive(Clone, Copy)]
struct WallCandidate {
    p: u32,
    /// [`ABOVE_FLOOR`], [`ABOVE_TOLERANCE`], [`HAS_NORMAL`], [`FACES_X`], [`FACES_Z`].
    flags: u8,
    x: f64,
    z: f64,
    tolerance: f64,
}

/// More than 5 cm above the floor (the pixels wall planes are looked for in).
const ABOVE_FLOOR: u8 = 1;
/// Above the floor by more than the plane tolerance (the pixels a wall may take).
const ABOVE_TOLERANCE: u8 = 2;
const HAS_NORMAL: u8 = 4;
/// The normal within the wall angle of room x (of room z).
const FACES_X: u8 = 8;
const FACES_Z: u8 = 16;

/// Pixel counts per distance bin: dense for the bins of any room, a map beyond.
struct Bins {
    dense: Vec<usize>,
    sparse: BTreeMap<i64, usize>,
}

impl Bins {
    const DENSE: i64 = 1 << 16;

    fn new() -> Self {
        Self {
            dense: Vec::new(),
            sparse: BTreeMap::new(),
        }
    }

    fn add(&mut self, k: i64) {
        let e = if (0..Self::DENSE).contains(&k) {
            let i = k as usize;
            if self.dense.len() <= i {
                self.dense.resize(i + 1, 0);
            }
            &mut self.dense[i]
        } else {
            self.sparse.entry(k).or_insert(0)
        };
        *e += 1;
    }

    fn get(&self, k: i64) -> usize {
        if (0..Self::DENSE).contains(&k) {
            self.dense.get(k as usize).copied().unwrap_or(0)
        } else {
            self.sparse.get(&k).copied().unwrap_or(0)
        }
    }

    /// The bins holding pixels, farthest first.
    fn keys_descending(&self) -> impl Iterator<Item = i64> + '_ {
        let high = self.sparse.range(Self::DENSE..).rev().map(|(&k, _)| k);
        let dense = (0..self.dense.len())
            .rev()
            .filter(|&i| self.dense[i] > 0)
            .map(|i| i as i64);
        let low = self.sparse.range(..0).rev().map(|(&k, _)| k);
        high.chain(dense).chain(low)
    }
}

/// The floor and the walls from geometry, for detectors that box neither (most do not): the
/// floor is the pixels on the aligned floor plane (height within [`plane_tolerance`], normal
/// within 25 degrees of up where known); each wall is the farthest plane along one of the four
/// wall directions (room x and z, both ways) that holds at least [`MIN_WALL_PIXELS`] vertical
/// pixels facing it, at least 30 cm from the camera: nothing stands beyond a wall. Only pixels
/// `taken` by no detection are used. Returns (working class id, pixels) per region, the floor
/// first, walls in the order +x, -x, +z, -z.
#[must_use]
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
pub fn structure_from_geometry(
    frame: &Frame,
    geo: &FrameGeometry<'_>,
    taken: &[bool],
    floor: bool,
    walls: bool,
) -> Vec<(u16, Vec<u32>)> {
    let classes = ClassList::builtin();
    let (Some(floor_id), Some(wall_id)) = (classes.working_id("floor"), classes.working_id("wall"))
    else {
        return Vec::new();
    };
    let n = (frame.width() * frame.height()) as usize;
    let rot = geo.alignment.rotation();
    let (cos_floor, cos_wall) = (25f64.to_radians().cos(), 30f64.to_radians().cos());
    // One pass: each pixel's room point and normal (Alignment::to_room with the rotation built
    // once), the floor's pixels, and the pixels that may belong to a wall.
    let mut floor_pixels: Vec<u32> = Vec::new();
    let mut candidates: Vec<WallCandidate> = Vec::new();
    for p in 0..n {
        let c = geo.cloud.points.get(p).copied().unwrap_or([f32::NAN; 3]);
        if taken.get(p).copied().unwrap_or(true) || !c[2].is_finite() {
            continue;
        }
        let q = rot * nalgebra::Vector3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]));
        let r = [q.x, q.y - geo.alignment.floor_height, q.z];
        let nn = geo.normals.normals.get(p).copied().unwrap_or([f32::NAN; 3]);
        let normal = nn[0].is_finite().then(|| {
            rot * nalgebra::Vector3::new(f64::from(nn[0]), f64::from(nn[1]), f64::from(nn[2]))
        });
        let tolerance = plane_tolerance(f64::from(c[2]));
        if floor && r[1].abs() <= tolerance && normal.is_none_or(|v| v.y >= cos_floor) {
            floor_pixels.push(p as u32);
            continue;
        }
        let mut flags = 0;
        if r[1] > 0.05 {
            flags |= ABOVE_FLOOR;
        }
        if r[1] > tolerance {
            flags |= ABOVE_TOLERANCE;
        }
        if let Some(v) = normal {
            flags |= HAS_NORMAL;
            if v.x.abs() >= cos_wall {
                flags |= FACES_X;
            }
            if v.z.abs() >= cos_wall {
                flags |= FACES_Z;
            }
        }
        if flags & (ABOVE_FLOOR | ABOVE_TOLERANCE) != 0 {
            candidates.push(WallCandidate {
                p: p as u32,
                flags,
                x: r[0],
                z: r[2],
                tolerance,
            });
        }
    }
    let mut out = Vec::new();
    if !floor_pixels.is_empty() {
        out.push((floor_id, floor_pixels));
    }
    if !walls {
        return out;
    }
    let camera = geo.alignment.to_room([0.0, 0.0, 0.0]);
    let mut used = vec![false; candidates.len()];
    for (axis, sign) in [(0usize, 1.0f64), (0, -1.0), (2, 1.0), (2, -1.0)] {
        let (faces, centre) = if axis == 0 {
            (FACES_X, camera[0])
        } else {
            (FACES_Z, camera[2])
        };
        let along = |c: &WallCandidate| sign * (if axis == 0 { c.x } else { c.z } - centre);
        // Vertical pixels facing along this direction, by their distance from the camera.
        let mut bins = Bins::new();
        for (c, _) in candidates.iter().zip(&used).filter(|(_, u)| !**u) {
            if c.flags & (ABOVE_FLOOR | HAS_NORMAL | faces) == ABOVE_FLOOR | HAS_NORMAL | faces {
                let d = along(c);
                if d > 0.3 {
                    bins.add((d / BIN).floor() as i64);
                }
            }
        }
        // The farthest bin that, with its two neighbours, holds enough pixels.
        let Some(plane_bin) = bins
            .keys_descending()
            .find(|&b| (b - 1..=b + 1).map(|k| bins.get(k)).sum::<usize>() >= MIN_WALL_PIXELS)
        else {
            continue;
        };
        // The plane's distance: the pixel-weighted mean of the three bins.
        let (mut sum, mut count) = (0.0, 0usize);
        for k in plane_bin - 1..=plane_bin + 1 {
            let c = bins.get(k);
            sum += (k as f64 + 0.5) * BIN * c as f64;
            count += c;
        }
        let plane = sum / count.max(1) as f64;
        let mut pixels: Vec<u32> = Vec::new();
        for (c, u) in candidates.iter().zip(used.iter_mut()) {
            if !*u
                && c.flags & ABOVE_TOLERANCE != 0
                && (along(c) - plane).abs() <= c.tolerance + BIN
                && (c.flags & HAS_NORMAL == 0 || c.flags & faces != 0)
            {
                *u = true;
                pixels.push(c.p);
            }
        }
        if !pixels.is_empty() {
            out.push((wall_id, pixels));
        }
    }
    out
}

/// Width of the distance bins in which wall planes are looked for, metres.
const BIN: f64 = 0.04;

/// Vertical pixels a wall plane needs to count as a wall (about 1% of a 640x480 frame).
pub const MIN_WALL_PIXELS: usize = 3000;
