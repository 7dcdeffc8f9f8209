//! A simulated detector for frames with ground truth (generated or label-derived), modelled on
//! a real RGB-D object detector rather than on the truth: it stands in for an external
//! detector (a CNN, read through a detection file) wherever "detected regions" are measured.
//!
//! The model and its defaults follow the published behaviour of Gupta et al. 2014's RGB-D R-CNN
//! on NYUv2 (mean AP 37.3% over 19 classes; good on beds, toilets and sofas, poor on boxes and
//! small props):
//! - each class has a quality q in [0, 1] ([`class_quality`]), shaped after that detector's
//!   per-class results; the mean over the classes it was measured on is about a third;
//! - an object is found with probability `recall_scale` * (0.45 + 0.5 q) * a / (a + a_half),
//!   a its visible pixels and a_half = `half_recall_pixels`: misses by class and by size;
//! - the top class is a confusable class with probability `confusion` * (1 - q), drawn from its
//!   confusion group ([`confusion_group`]), which crosses structure classes (table, counter,
//!   night stand, cabinet; picture, window, whiteboard, mirror, television; ...);
//! - class scores overlap: the right class scores N(`score_right` + 0.2 q, `score_sd`), a
//!   wrong class N(`score_wrong`, `score_sd`) (clamped to [0.01, 0.99]); a confused detection
//!   ranks the wrong class first; two further classes get wrong-class scores;
//! - false positives on clutter: a Poisson number a frame (`false_positives`), boxes around
//!   pixels of props, clutter or unlabelled surfaces, with wrong-class scores;
//! - box jitter (`jitter`, a share of the box's size) and duplicates (`duplicates`);
//! - object detectors box no floor, walls or ceiling (`box_structure` false); the regions then
//!   take them from geometry (`regions::detections`).
//!
//! [`SimulatedDetector::preset`] names three settings: `default` (the above), `good` (a detector
//! well above that one) and `poor` (well below), so that figures can show how the accuracy
//! depends on the detector.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::detections::{Detection, FrameDetections};
use crate::frame::Frame;
use crate::frame::classes::ClassList;
use crate::synth::rng::Rng;

/// An instance's box, pixel count and pixels per class.
type InstanceBox = ([f64; 4], usize, BTreeMap<u16, usize>);

/// The simulated detector's knobs (see the module documentation for the model).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimulatedDetector {
    pub seed: u64,
    /// Box side jitter, as a share of the box's size (standard deviation).
    pub jitter: f64,
    /// Multiplies every class's recall (capped at 0.98).
    pub recall_scale: f64,
    /// Visible pixels at which an object's recall is half its class's.
    pub half_recall_pixels: f64,
    /// Probability of a confusion for a class of quality 0 (times 1 - q).
    pub confusion: f64,
    /// Mean score of the right class for quality 0 (plus 0.2 q).
    pub score_right: f64,
    /// Mean score of a wrong class.
    pub score_wrong: f64,
    /// Standard deviation of every score.
    pub score_sd: f64,
    /// Expected false positives per frame, on clutter.
    pub false_positives: f64,
    /// Probability of a second, overlapping box for one object.
    pub duplicates: f64,
    /// Box the floor, walls and ceiling too (object detectors do not).
    pub box_structure: bool,
}

impl Default for SimulatedDetector {
    fn default() -> Self {
        Self {
            seed: 1,
            jitter: 0.07,
            recall_scale: 1.0,
            half_recall_pixels: 400.0,
            confusion: 0.4,
            score_right: 0.55,
            score_wrong: 0.35,
            score_sd: 0.15,
            false_positives: 2.0,
            duplicates: 0.2,
            box_structure: false,
        }
    }
}

/// The named settings of [`SimulatedDetector::preset`].
pub const PRESETS: [&str; 3] = ["default", "good", "poor"];

/// A class's quality q for the detector model: shaped after Gupta et al. 2014's per-class
/// results on NYUv2 (beds, toilets and sofas high; tables, desks and doors low; boxes near
/// zero), with classes outside its 19 placed by their size and distinctiveness.
#[must_use]
pub fn class_quality(name: &str) -> f64 {
    match name {
        "floor" | "wall" | "ceiling" => 0.9,
        "bed" => 0.75,
        "toilet" => 0.65,
        "sofa" => 0.55,
        "bathtub" | "person" => 0.5,
        "chair" | "counter" | "television" | "refrigerator" => 0.45,
        "sink" | "curtain" | "pillow" | "night stand" | "bookshelf" | "lamp" => 0.35,
        "cabinet" | "table" | "door" | "picture" | "window" | "whiteboard" => 0.3,
        "mirror" | "shelves" => 0.25,
        "other furniture" => 0.2,
        "clothes" | "towel" | "other structure" => 0.15,
        "books" | "bag" | "other prop" => 0.1,
        _ => 0.05,
    }
}

/// The classes a detector takes a class for, across structure classes.
#[must_use]
pub fn confusion_group(name: &str) -> &'static [&'static str] {
    match name {
        "table" | "counter" | "night stand" | "cabinet" => &[
            "table",
            "counter",
            "night stand",
            "cabinet",
            "other furniture",
        ],
        "picture" | "window" | "whiteboard" | "mirror" | "television" => {
            &["picture", "window", "whiteboard", "mirror", "television"]
        }
        "chair" | "sofa" => &["chair", "sofa", "other furniture"],
        "bed" => &["sofa", "bed", "pillow"],
        "bookshelf" | "shelves" => &["bookshelf", "shelves", "cabinet"],
        "pillow" | "clothes" | "towel" | "bag" => &["pillow", "clothes", "towel", "bag"],
        "box" | "books" | "paper" | "other prop" => &["box", "books", "paper", "other prop", "bag"],
        "door" | "refrigerator" => &["door", "refrigerator", "cabinet", "whiteboard"],
        "sink" | "bathtub" | "toilet" => &["sink", "bathtub", "toilet"],
        "lamp" => &["lamp", "other prop"],
        "curtain" => &["curtain", "window"],
        "floor" | "wall" | "ceiling" => &["floor", "wall", "ceiling"],
        _ => &["other furniture", "other prop", "other structure"],
    }
}

/// Classes a false positive on clutter is labelled with.
const FALSE_POSITIVE_CLASSES: [&str; 8] = [
    "box",
    "chair",
    "table",
    "other prop",
    "bag",
    "lamp",
    "pillow",
    "picture",
];

/// Classes whose pixels count as clutter for false positives (with unlabelled pixels).
const CLUTTER: [&str; 7] = [
    "other prop",
    "books",
    "paper",
    "box",
    "clothes",
    "bag",
    "other structure",
];

impl SimulatedDetector {
    /// A named setting: `default`, `good` or `poor` (see [`PRESETS`]); `None` for another name.
    #[must_use]
    pub fn preset(name: &str) -> Option<Self> {
        let d = Self::default();
        match name {
            "default" => Some(d),
            "good" => Some(Self {
                jitter: 0.04,
                recall_scale: 1.25,
                half_recall_pixels: 150.0,
                confusion: 0.2,
                score_right: 0.65,
                score_wrong: 0.25,
                score_sd: 0.1,
                false_positives: 0.7,
                ..d
            }),
            "poor" => Some(Self {
                jitter: 0.12,
                recall_scale: 0.7,
                half_recall_pixels: 1200.0,
                confusion: 0.7,
                score_right: 0.45,
                score_wrong: 0.4,
                score_sd: 0.18,
                false_positives: 4.0,
                ..d
            }),
            _ => None,
        }
    }

    /// Probability of finding an object of class `name` with `pixels` visible pixels.
    #[must_use]
    pub fn recall(&self, name: &str, pixels: usize) -> f64 {
        let q = class_quality(name);
        let a = pixels as f64;
        (self.recall_scale * (0.45 + 0.5 * q)).min(0.98) * a
            / (a + self.half_recall_pixels.max(0.0))
    }

    /// Detections for a frame with labels and instances (none without).
    #[must_use]
    pub fn detect(&self, frame: &Frame) -> FrameDetections {
        let classes = ClassList::builtin();
        let mut rng = Rng::for_item(self.seed, frame.source.index as u64 ^ 0x5eed);
        let mut out = FrameDetections {
            frame: frame.source.name.clone(),
            width: frame.width(),
            height: frame.height(),
            detections: Vec::new(),
        };
        let (Some(labels), Some(inst)) = (&frame.labels, &frame.instances) else {
            return out;
        };
        let w = frame.width() as usize;
        // Instance boxes and classes, in id order; clutter pixels for false positives.
        let mut boxes: BTreeMap<u16, InstanceBox> = BTreeMap::new();
        let clutter_ids: Vec<u16> = CLUTTER
            .iter()
            .filter_map(|n| classes.working_id(n))
            .collect();
        let mut clutter: Vec<usize> = Vec::new();
        for (p, (&i, &c)) in inst.map.values.iter().zip(&labels.values).enumerate() {
            if c == 0 || clutter_ids.contains(&c) {
                clutter.push(p);
            }
            if i == 0 || c == 0 {
                continue;
            }
            let (x, y) = ((p % w) as f64, (p / w) as f64);
            let e = boxes.entry(i).or_insert((
                [f64::INFINITY, f64::INFINITY, 0.0, 0.0],
                0,
                BTreeMap::new(),
            ));
            e.0 = [
                e.0[0].min(x),
                e.0[1].min(y),
                e.0[2].max(x + 1.0),
                e.0[3].max(y + 1.0),
            ];
            e.1 += 1;
            *e.2.entry(c).or_insert(0) += 1;
        }
        let (fw, fh) = (f64::from(frame.width()), f64::from(frame.height()));
        let jitter = |b: [f64; 4], rng: &mut Rng, s: f64| {
            let (bw, bh) = (b[2] - b[0], b[3] - b[1]);
            [
                (b[0] + s * bw * rng.normal()).clamp(0.0, fw - 1.0),
                (b[1] + s * bh * rng.normal()).clamp(0.0, fh - 1.0),
                (b[2] + s * bw * rng.normal()).clamp(1.0, fw),
                (b[3] + s * bh * rng.normal()).clamp(1.0, fh),
            ]
        };
        let score =
            |mean: f64, rng: &mut Rng| (mean + self.score_sd * rng.normal()).clamp(0.01, 0.99);
        let structure = ["floor", "wall", "ceiling"];
        // Two further classes with wrong-class scores, below the top one (and none of the
        // structure unless it is boxed: an object detector has no such classes).
        let others = |sc: &mut BTreeMap<String, f64>, top: f64, rng: &mut Rng| {
            for _ in 0..2 {
                let other = classes.working_name(rng.int(1, classes.working.len()) as u16);
                if !self.box_structure && structure.contains(&other) {
                    continue;
                }
                let s = score(self.score_wrong, rng).min(top - 0.01).max(0.0);
                sc.entry(other.to_owned()).or_insert(s);
            }
        };
        for (b, pixels, cls) in boxes.values() {
            let class = cls
                .iter()
                .max_by_key(|(c, n)| (**n, std::cmp::Reverse(**c)))
                .map_or(0, |(c, _)| *c);
            let name = classes.working_name(class);
            if !self.box_structure && structure.contains(&name) {
                continue;
            }
            if !rng.chance(self.recall(name, *pixels)) {
                continue;
            }
            let q = class_quality(name);
            let right = score(self.score_right + 0.2 * q, &mut rng);
            let mut sc = BTreeMap::new();
            if rng.chance(self.confusion * (1.0 - q)) {
                let group: Vec<&str> = confusion_group(name)
                    .iter()
                    .copied()
                    .filter(|n| *n != name && classes.working_id(n).is_some())
                    .collect();
                if let Some(&other) = rng.pick(&group) {
                    let wrong = score(self.score_wrong + 0.2 * q, &mut rng);
                    // The confuser ranks first.
                    let (hi, lo) = if wrong > right {
                        (wrong, right)
                    } else {
                        (right, wrong)
                    };
                    sc.insert(other.to_owned(), hi);
                    sc.insert(name.to_owned(), (lo - 1e-3).max(0.0));
                }
            }
            if sc.is_empty() {
                sc.insert(name.to_owned(), right);
            }
            let top = sc.values().copied().fold(0.0, f64::max);
            others(&mut sc, top, &mut rng);
            let n = if rng.chance(self.duplicates) { 2 } else { 1 };
            for k in 0..n {
                let sb = score(0.5 + 0.4 * q, &mut rng) - 0.2 * f64::from(k);
                out.detections.push(Detection {
                    bbox: jitter(*b, &mut rng, self.jitter * (1.0 + f64::from(k))),
                    sb: sb.max(0.01),
                    sc: sc.clone(),
                });
            }
        }
        // False positives on clutter: a Poisson count by inversion.
        let mut n_fp = 0;
        let mut p = (-self.false_positives).exp();
        let mut cdf = p;
        let u = rng.unit();
        while u > cdf && n_fp < 30 {
            n_fp += 1;
            p *= self.false_positives / f64::from(n_fp);
            cdf += p;
        }
        let fp_classes: Vec<&str> = FALSE_POSITIVE_CLASSES
            .iter()
            .copied()
            .filter(|n| classes.working_id(n).is_some())
            .collect();
        for _ in 0..n_fp {
            let (bw, bh) = (rng.range(25.0, 130.0), rng.range(25.0, 130.0));
            let (cx, cy) = match rng.pick(&clutter) {
                Some(&p) => ((p % w) as f64, (p / w) as f64),
                None => (rng.range(0.0, fw), rng.range(0.0, fh)),
            };
            let x = (cx - bw / 2.0).clamp(0.0, (fw - bw).max(0.0));
            let y = (cy - bh / 2.0).clamp(0.0, (fh - bh).max(0.0));
            let name = rng.pick(&fp_classes).copied().unwrap_or("other prop");
            let mut sc = BTreeMap::new();
            let top = score(self.score_wrong + 0.1, &mut rng);
            sc.insert(name.to_owned(), top);
            others(&mut sc, top, &mut rng);
            out.detections.push(Detection {
                bbox: [x, y, (x + bw).min(fw), (y + bh).min(fh)],
                sb: score(0.4, &mut rng),
                sc,
            });
        }
        out
    }
}
