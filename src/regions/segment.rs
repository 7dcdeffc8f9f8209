//! Automatic class-agnostic RGB-D segmentation for frames without labels or detections (the
//! "initial segmentation" of the paper's Table 2, there Silberman et al.'s hierarchical one).
//!
//! The frame's SLIC superpixels on colour and depth ([`super::slic`]) are the vertices of a
//! graph whose edges join image neighbours; an edge weighs the difference of the two
//! superpixels' mean colour (CIELAB), of their mean normals, and the share of their common
//! boundary that is a depth discontinuity. Superpixels on the aligned room's floor plane or on
//! one of its wall planes ([`super::detections::structure_from_geometry`]) start joined per
//! plane; the others are merged by Felzenszwalb and Huttenlocher's (2004) criterion on that
//! graph: edges in ascending weight, two components joined when the edge weighs no more than
//! either's largest internal edge plus `scale / size`. Components smaller than `min_pixels`
//! then join the neighbour they are most alike. Regions carry no class scores: their classes
//! come from the class classifier (P_C), as with ground-truth regions and classes inferred.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::slic::{SlicConfig, Superpixels, lab_pixels, slic};
use super::{
    FrameGeometry, Region, RegionConfig, RegionRequest, RegionSource, build_regions, finish,
};
use crate::frame::Frame;
use crate::frame::classes::ClassList;

/// Settings of the automatic segmentation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SegmentConfig {
    /// The superpixels merged.
    pub slic: SlicConfig,
    /// Felzenszwalb-Huttenlocher's k, in edge-weight x pixels: larger gives larger segments.
    pub scale: f64,
    /// Colour difference (CIELAB Delta E) that weighs 1.
    pub colour_unit: f64,
    /// Angle between mean normals that weighs 1, degrees.
    pub normal_unit_deg: f64,
    /// Share of a common boundary at a depth discontinuity that weighs 1.
    pub depth_unit: f64,
    /// Components smaller than this join their most alike neighbour, pixels.
    pub min_pixels: usize,
    /// Start from the floor and wall planes of the aligned room (when it could be aligned).
    pub structure_from_geometry: bool,
}

impl Default for SegmentConfig {
    fn default() -> Self {
        Self {
            slic: SlicConfig::default(),
            scale: 2000.0,
            colour_unit: 12.0,
            normal_unit_deg: 45.0,
            depth_unit: 0.3,
            min_pixels: 400,
            structure_from_geometry: true,
        }
    }
}

/// Whether two 4-adjacent pixels at camera depths `a` and `b` (metres) lie across a depth
/// discontinuity: a step larger than 4 cm plus 1 cm per square metre of depth, above the
/// sensor's noise and disparity quantisation at range.
#[must_use]
pub fn depth_step(a: f32, b: f32) -> bool {
    let z = f64::from(a.min(b));
    f64::from((a - b).abs()) > 0.04 + 0.01 * z * z
}

/// What two adjacent superpixels share: boundary pixel pairs, those with depth on both sides,
/// and those of them across a depth discontinuity.
#[derive(Clone, Copy, Debug, Default)]
struct Boundary {
    pairs: u32,
    with_depth: u32,
    steps: u32,
}

/// A superpixel's means.
#[derive(Clone, Copy, Debug, Default)]
struct Stats {
    pixels: u32,
    lab: [f64; 3],
    normal: [f64; 3],
    normals: u32,
}

/// Disjoint sets over superpixels with Felzenszwalb-Huttenlocher's component state.
struct Components {
    parent: Vec<usize>,
    /// Pixels of the component (at its root).
    size: Vec<f64>,
    /// Largest edge weight inside the component (at its root): Int(C).
    internal: Vec<f64>,
    /// Fixed components (a structure plane) take no part in the criterion's merges.
    fixed: Vec<bool>,
}

impl Components {
    fn find(&mut self, mut a: usize) -> usize {
        while self.parent[a] != a {
            self.parent[a] = self.parent[self.parent[a]];
            a = self.parent[a];
        }
        a
    }

    fn union(&mut self, a: usize, b: usize, w: f64) -> usize {
        let (a, b) = (self.find(a), self.find(b));
        if a == b {
            return a;
        }
        // The smaller index stays the root, so the result does not depend on the edge order
        // among equal weights.
        let (root, child) = if a < b { (a, b) } else { (b, a) };
        self.parent[child] = root;
        self.size[root] += self.size[child];
        self.internal[root] = self.internal[root].max(self.internal[child]).max(w);
        self.fixed[root] = self.fixed[root] || self.fixed[child];
        root
    }
}

/// The automatic segmentation of `frame` over given superpixels: one pixel list per segment,
/// ascending, segments ordered by their first pixel.
#[must_use]
pub fn segment_superpixels(
    frame: &Frame,
    geo: &FrameGeometry<'_>,
    sp: &Superpixels,
    cfg: &SegmentConfig,
) -> Vec<Vec<u32>> {
    let (w, h) = (sp.width as usize, sp.height as usize);
    let n = sp.count;
    if n == 0 || sp.labels.len() != w * h {
        return Vec::new();
    }
    let depth = &frame.depth.metres;
    let valid = |p: usize| depth.get(p).is_some_and(|d| d.is_finite() && *d > 0.0);
    // Means per superpixel.
    let mut stats = vec![Stats::default(); n];
    let labs = lab_pixels(frame.rgb.as_raw());
    for (p, (&l, c)) in sp.labels.iter().zip(labs).enumerate() {
        let s = &mut stats[l as usize];
        s.pixels += 1;
        for (sum, v) in s.lab.iter_mut().zip(c) {
            *sum += f64::from(v);
        }
        if let Some(v) = geo.normals.normals.get(p).filter(|v| v[0].is_finite()) {
            for (sum, x) in s.normal.iter_mut().zip(v) {
                *sum += f64::from(*x);
            }
            s.normals += 1;
        }
    }
    for s in &mut stats {
        let m = f64::from(s.pixels.max(1));
        s.lab.iter_mut().for_each(|v| *v /= m);
        let len = s.normal.iter().map(|v| v * v).sum::<f64>().sqrt();
        if len > 0.0 {
            s.normal.iter_mut().for_each(|v| *v /= len);
        }
    }
    // Boundaries between 4-adjacent superpixels.
    let mut boundaries: BTreeMap<(u32, u32), Boundary> = BTreeMap::new();
    for y in 0..h {
        for x in 0..w {
            let p = y * w + x;
            for q in [(x + 1 < w).then(|| p + 1), (y + 1 < h).then(|| p + w)]
                .into_iter()
                .flatten()
            {
                let (a, b) = (sp.labels[p], sp.labels[q]);
                if a == b {
                    continue;
                }
                let e = boundaries.entry((a.min(b), a.max(b))).or_default();
                e.pairs += 1;
                if valid(p) && valid(q) {
                    e.with_depth += 1;
                    if depth_step(depth[p], depth[q]) {
                        e.steps += 1;
                    }
                }
            }
        }
    }
    let weight = |a: usize, b: usize, e: &Boundary| -> f64 {
        let (sa, sb) = (&stats[a], &stats[b]);
        let colour = (0..3)
            .map(|k| (sa.lab[k] - sb.lab[k]).powi(2))
            .sum::<f64>()
            .sqrt()
            / cfg.colour_unit;
        let normal = if sa.normals > 0 && sb.normals > 0 {
            let dot: f64 = (0..3).map(|k| sa.normal[k] * sb.normal[k]).sum();
            dot.clamp(-1.0, 1.0).acos().to_degrees() / cfg.normal_unit_deg
        } else {
            0.0
        };
        let step = if e.with_depth > 0 {
            f64::from(e.steps) / f64::from(e.with_depth) / cfg.depth_unit
        } else {
            0.0
        };
        colour + normal + step
    };
    let mut edges: Vec<(f64, usize, usize)> = boundaries
        .iter()
        .map(|(&(a, b), e)| (weight(a as usize, b as usize, e), a as usize, b as usize))
        .collect();
    edges.sort_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
    let mut comps = Components {
        parent: (0..n).collect(),
        size: stats.iter().map(|s| f64::from(s.pixels)).collect(),
        internal: vec![0.0; n],
        fixed: vec![false; n],
    };
    // The floor and wall planes: a superpixel joins the plane holding most of its pixels.
    if cfg.structure_from_geometry && geo.alignment.confidence > 0.0 {
        let taken = vec![false; w * h];
        let planes = super::detections::structure_from_geometry(frame, geo, &taken, true, true);
        let mut votes: Vec<BTreeMap<usize, u32>> = vec![BTreeMap::new(); n];
        for (k, (_, pixels)) in planes.iter().enumerate() {
            for &p in pixels {
                if let Some(&l) = sp.labels.get(p as usize) {
                    *votes[l as usize].entry(k).or_insert(0) += 1;
                }
            }
        }
        let mut first: Vec<Option<usize>> = vec![None; planes.len()];
        for (l, v) in votes.iter().enumerate() {
            let Some((&k, &count)) = v.iter().max_by_key(|(k, c)| (**c, std::cmp::Reverse(**k)))
            else {
                continue;
            };
            if 2 * count <= stats[l].pixels {
                continue;
            }
            comps.fixed[l] = true;
            match first[k] {
                Some(f) => {
                    comps.union(f, l, 0.0);
                }
                None => first[k] = Some(l),
            }
        }
    }
    // Felzenszwalb-Huttenlocher's merge criterion.
    for &(wt, a, b) in &edges {
        let (ra, rb) = (comps.find(a), comps.find(b));
        if ra == rb || comps.fixed[ra] || comps.fixed[rb] {
            continue;
        }
        let limit = (comps.internal[ra] + cfg.scale / comps.size[ra])
            .min(comps.internal[rb] + cfg.scale / comps.size[rb]);
        if wt <= limit {
            comps.union(ra, rb, wt);
        }
    }
    // Small components join their most alike neighbour (the lightest edge leaving them).
    let min = cfg.min_pixels as f64;
    for &(wt, a, b) in &edges {
        let (ra, rb) = (comps.find(a), comps.find(b));
        if ra != rb && (comps.size[ra] < min || comps.size[rb] < min) {
            comps.union(ra, rb, wt);
        }
    }
    // Pixel lists, segments in the order of their first pixel.
    let mut index: Vec<usize> = vec![usize::MAX; n];
    let mut out: Vec<Vec<u32>> = Vec::new();
    for (p, &l) in sp.labels.iter().enumerate() {
        let root = comps.find(l as usize);
        if index[root] == usize::MAX {
            index[root] = out.len();
            out.push(Vec::new());
        }
        out[index[root]].push(p as u32);
    }
    out
}

/// The automatic regions of a frame: superpixels, then [`segment_superpixels`], each segment a
/// region of source [`RegionSource::Segmentation`] without class scores (class 0 until the
/// class classifier gives one). Labels and instances of the frame, if any, are not looked at.
#[must_use]
pub fn automatic_regions(
    frame: &Frame,
    geo: &FrameGeometry<'_>,
    cfg: &SegmentConfig,
    rcfg: &RegionConfig,
) -> Vec<Region> {
    let sp = slic(&frame.rgb, &frame.depth, &cfg.slic);
    regions_from_segments(frame, geo, segment_superpixels(frame, geo, &sp, cfg), rcfg)
}

/// Regions of source [`RegionSource::Segmentation`] from pixel lists, numbered and with their
/// neighbours.
#[must_use]
pub fn regions_from_segments(
    frame: &Frame,
    geo: &FrameGeometry<'_>,
    segments: Vec<Vec<u32>>,
    rcfg: &RegionConfig,
) -> Vec<Region> {
    let n_classes = ClassList::builtin().working.len();
    let requests = segments
        .into_iter()
        .enumerate()
        .map(|(k, pixels)| RegionRequest {
            source: RegionSource::Segmentation,
            origin: k,
            pixels,
            class_probs: vec![0.0; n_classes],
        })
        .collect();
    let mut regions: Vec<Region> = build_regions(frame, geo, requests, rcfg)
        .into_iter()
        .flatten()
        .map(|mut r| {
            r.class = 0;
            r
        })
        .collect();
    finish(&mut regions, frame.width(), frame.height());
    regions
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{AlignConfig, analyse};

    /// Each true object's best pixel IoU with one of `regions`.
    fn best_iou(truth: &Region, regions: &[Region]) -> f64 {
        let set: std::collections::BTreeSet<u32> = truth.pixels.iter().copied().collect();
        regions
            .iter()
            .map(|r| {
                let inter = r.pixels.iter().filter(|p| set.contains(p)).count();
                inter as f64 / (truth.pixels.len() + r.pixels.len() - inter) as f64
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn segments_generated_rooms_into_their_objects_without_labels() {
        let classes = ClassList::builtin();
        let (mut objects, mut found) = (0, 0);
        for k in 0..3 {
            let mut frame =
                crate::synth::generate(31, k, &crate::synth::SynthConfig::default()).frame;
            let truth_geo = analyse(
                &frame,
                crate::geometry::SurfaceCue::from_labels(&frame).as_ref(),
                &AlignConfig::default(),
            );
            let truth = crate::regions::from_labels(
                &frame,
                &FrameGeometry {
                    cloud: &truth_geo.cloud,
                    normals: &truth_geo.normals,
                    alignment: &truth_geo.alignment,
                },
                &RegionConfig::default(),
            );
            // The segmentation sees a frame without labels.
            frame.labels = None;
            frame.instances = None;
            let a = analyse(&frame, None, &AlignConfig::default());
            let geo = FrameGeometry {
                cloud: &a.cloud,
                normals: &a.normals,
                alignment: &a.alignment,
            };
            let regions = automatic_regions(
                &frame,
                &geo,
                &SegmentConfig::default(),
                &RegionConfig::default(),
            );
            // A partition of the image: every pixel in exactly one region.
            let mut seen = vec![0_u8; (frame.width() * frame.height()) as usize];
            for r in &regions {
                assert_eq!(r.source, RegionSource::Segmentation);
                assert!(!r.has_class_scores());
                assert!(r.pixel_count >= SegmentConfig::default().min_pixels);
                for &p in &r.pixels {
                    seen[p as usize] += 1;
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "frame {k}: not a partition");
            let floor = truth
                .iter()
                .find(|t| classes.working_name(t.class) == "floor")
                .map(|t| best_iou(t, &regions));
            assert!(
                floor.is_some_and(|v| v >= 0.7),
                "frame {k}: floor IoU {floor:?}"
            );
            for t in &truth {
                objects += 1;
                if best_iou(t, &regions) >= 0.5 {
                    found += 1;
                }
            }
        }
        assert!(
            2 * found >= objects,
            "{found} of {objects} objects found at IoU 0.5"
        );
    }

    #[test]
    fn depth_steps_grow_with_range() {
        assert!(depth_step(1.0, 1.06));
        assert!(!depth_step(1.0, 1.03));
        // At 4 m the sensor's quantisation alone is several centimetres.
        assert!(!depth_step(4.0, 4.1));
        assert!(depth_step(4.0, 4.4));
    }
}
