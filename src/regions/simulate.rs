//! A simulated detector for frames with ground truth (generated or label-derived): boxes of the
//! true instances with seeded jitter, confusions between classes of the same structure class,
//! missed small objects, duplicates for the suppression to remove, and false positives. Real
//! detections come from an external detector (a CNN) through a detection file; this one lets
//! detection mode be tested and benchmarked without one.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::detections::{Detection, FrameDetections};
use crate::frame::Frame;
use crate::frame::classes::ClassList;
use crate::synth::rng::Rng;

/// An instance's box, pixel count and pixels per class.
type InstanceBox = ([f64; 4], usize, BTreeMap<u16, usize>);

/// Rates of the simulated detector's errors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimulatedDetector {
    pub seed: u64,
    /// Box side jitter, as a share of the box's size (standard deviation).
    pub jitter: f64,
    /// Probability of labelling a detection with another class of its structure class.
    pub confusion: f64,
    /// Probability of missing an object smaller than `small_pixels`.
    pub miss_small: f64,
    pub small_pixels: usize,
    /// Expected false positives per frame.
    pub false_positives: f64,
    /// Probability of a second, overlapping box for one object.
    pub duplicates: f64,
}

impl Default for SimulatedDetector {
    fn default() -> Self {
        Self {
            seed: 1,
            jitter: 0.05,
            confusion: 0.1,
            miss_small: 0.3,
            small_pixels: 600,
            false_positives: 1.0,
            duplicates: 0.2,
        }
    }
}

impl SimulatedDetector {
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
        // Instance boxes and classes, in id order.
        let mut boxes: BTreeMap<u16, InstanceBox> = BTreeMap::new();
        for (p, (&i, &c)) in inst.map.values.iter().zip(&labels.values).enumerate() {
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
        let scores = |class: u16, rng: &mut Rng| {
            let mut sc = BTreeMap::new();
            sc.insert(classes.working_name(class).to_owned(), rng.range(0.5, 0.95));
            for _ in 0..2 {
                let other = rng.int(1, classes.working.len()) as u16;
                sc.entry(classes.working_name(other).to_owned())
                    .or_insert(rng.range(0.0, 0.2));
            }
            sc
        };
        for (b, pixels, cls) in boxes.values() {
            let class = cls
                .iter()
                .max_by_key(|(c, n)| (**n, std::cmp::Reverse(**c)))
                .map_or(0, |(c, _)| *c);
            if *pixels < self.small_pixels && rng.chance(self.miss_small) {
                continue;
            }
            let mut shown = class;
            if rng.chance(self.confusion) {
                let s = classes.structure_of(class);
                let similar: Vec<u16> = classes
                    .working
                    .iter()
                    .filter(|c| c.structure == s && c.id != class)
                    .map(|c| c.id)
                    .collect();
                if let Some(&c) = rng.pick(&similar) {
                    shown = c;
                }
            }
            let n = if rng.chance(self.duplicates) { 2 } else { 1 };
            for k in 0..n {
                let sb = rng.range(0.6, 0.99) - 0.2 * f64::from(k);
                out.detections.push(Detection {
                    bbox: jitter(*b, &mut rng, self.jitter * (1.0 + f64::from(k))),
                    sb,
                    sc: scores(shown, &mut rng),
                });
            }
        }
        // False positives: a Poisson count by inversion.
        let mut n_fp = 0;
        let mut p = (-self.false_positives).exp();
        let mut cdf = p;
        let u = rng.unit();
        while u > cdf && n_fp < 20 {
            n_fp += 1;
            p *= self.false_positives / f64::from(n_fp);
            cdf += p;
        }
        for _ in 0..n_fp {
            let (bw, bh) = (rng.range(20.0, 160.0), rng.range(20.0, 160.0));
            let (x, y) = (rng.range(0.0, fw - bw), rng.range(0.0, fh - bh));
            let class = rng.int(1, classes.working.len()) as u16;
            out.detections.push(Detection {
                bbox: [x, y, x + bw, y + bh],
                sb: rng.range(0.3, 0.6),
                sc: scores(class, &mut rng),
            });
        }
        out
    }
}
