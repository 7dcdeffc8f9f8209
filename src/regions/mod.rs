//! Regions: one per object, each with a mask, class probabilities and its 3D extent in room
//! coordinates, computed once and shared by every later stage. Regions come from ground-truth
//! labels ([`from_labels`]), from detections plus superpixels ([`detections`]), or from the
//! automatic class-agnostic segmentation ([`segment`]).

pub mod detections;
pub mod hull;
pub mod planes;
pub mod prepared;
#[cfg(test)]
mod reference;
pub mod segment;
pub mod simulate;
pub mod slic;
pub mod truth;

pub use prepared::{DetectedFrame, PrepareError, PreparedFrame, prepare_all, prepare_detected};

use serde::{Deserialize, Serialize};

use crate::frame::Frame;
use crate::frame::classes::ClassList;
use crate::geometry::{Alignment, Normals, PointCloud};

/// Where a region came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RegionSource {
    /// An instance of the ground-truth labels (class known with probability 1).
    Labels,
    /// A detection segmented with superpixels.
    Detection,
    /// The floor or a wall found from geometry (the aligned floor plane, wall planes) where
    /// the detector boxed none.
    Geometry,
    /// A segment of the automatic class-agnostic segmentation ([`segment`]).
    Segmentation,
}

/// A 2D box in pixels: columns x0..x1, rows y0..y1 (exclusive ends).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Box2 {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl Box2 {
    #[must_use]
    pub fn area(&self) -> f64 {
        (self.x1 - self.x0).max(0.0) * (self.y1 - self.y0).max(0.0)
    }

    #[must_use]
    pub fn iou(&self, o: &Box2) -> f64 {
        let inter = Box2 {
            x0: self.x0.max(o.x0),
            y0: self.y0.max(o.y0),
            x1: self.x1.min(o.x1),
            y1: self.y1.min(o.y1),
        }
        .area();
        let union = self.area() + o.area() - inter;
        if union > 0.0 { inter / union } else { 0.0 }
    }

    #[must_use]
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x0 && x < self.x1 && y >= self.y0 && y < self.y1
    }
}

/// What inference is told of ground-truth regions' classes. The paper's protocol with
/// ground-truth regions gives the segmentation, not the classes: each region's class is
/// inferred (P_C from the class classifier, so E_C, the class prior and the class-pair prior
/// matter). Giving each region its true class at probability 1 is an oracle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ClassCondition {
    /// Classes inferred by the class classifier (the paper's protocol).
    #[default]
    Inferred,
    /// Each region's true class given (an oracle).
    Given,
}

impl ClassCondition {
    /// How tables and files name the condition.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            ClassCondition::Inferred => "classes inferred",
            ClassCondition::Given => "classes given (oracle)",
        }
    }
}

/// One region with everything later stages need.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Region {
    /// 0-based index in the frame's region list.
    pub id: usize,
    pub source: RegionSource,
    /// Instance id of the labels (label regions) or detection index (detected regions).
    pub origin: usize,
    /// Row-major pixel indices of the mask, ascending.
    #[serde(skip)]
    pub pixels: Vec<u32>,
    pub pixel_count: usize,
    pub bbox: Box2,
    /// Probability of each working class (index = class id - 1).
    pub class_probs: Vec<f32>,
    /// The most probable working class id.
    pub class: u16,
    /// Room-coordinate points of the mask with valid depth (y up, floor at 0).
    #[serde(skip)]
    pub points: Vec<[f32; 3]>,
    /// H_b and H_t: the lowest and highest point above the floor (robust: 1st and 99th
    /// percentile), metres; NaN without depth.
    pub bottom: f64,
    pub top: f64,
    /// Extents in room coordinates: min and max of x, y, z (robust percentiles).
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// Pixels whose normal is within the horizontal/vertical tolerance of up / the floor plane.
    pub horizontal_pixels: usize,
    pub vertical_pixels: usize,
    /// Convex hull of the points' floor projection (x, z), counter-clockwise.
    pub floor_hull: Vec<[f64; 2]>,
    /// Convex hull of the floor projection of the horizontal points only (empty if none).
    #[serde(default)]
    pub horizontal_hull: Vec<[f64; 2]>,
    /// Ids of regions adjacent in the image, ascending.
    pub neighbours: Vec<usize>,
    pub touches_border: bool,
}

/// Settings shared by region construction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegionConfig {
    /// A normal within this angle of up counts as horizontal, degrees.
    pub horizontal_deg: f64,
    /// A normal within this angle of the floor plane counts as vertical, degrees.
    pub vertical_deg: f64,
    /// Regions smaller than this are dropped.
    pub min_pixels: usize,
}

impl Default for RegionConfig {
    fn default() -> Self {
        Self {
            horizontal_deg: 20.0,
            vertical_deg: 20.0,
            min_pixels: 10,
        }
    }
}

/// The geometry a frame's regions are computed with.
pub struct FrameGeometry<'a> {
    pub cloud: &'a PointCloud,
    pub normals: &'a Normals,
    pub alignment: &'a Alignment,
}

/// The `lo` and `hi` quantiles of `values` (as `sorted[round((n - 1) q)]` of the sorted values
/// would give them), by selection rather than a full sort; `values` is reordered. NaN for no
/// values. `order` is the values' total order (`f32::total_cmp` or `f64::total_cmp`: an f32's
/// quantile is that of the same values widened to f64, which keeps their order).
fn percentiles<T: Copy + Into<f64>>(
    values: &mut [T],
    lo: f64,
    hi: f64,
    order: impl Fn(&T, &T) -> std::cmp::Ordering + Copy,
) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let at = |q: f64| ((values.len() - 1) as f64 * q).round() as usize;
    let (i, j) = (at(lo), at(hi));
    let (_, &mut a, right) = values.select_nth_unstable_by(i, order);
    // The higher quantile lies at or right of the lower one.
    let b = if j > i {
        *right.select_nth_unstable_by(j - i - 1, order).1
    } else {
        a
    };
    (a.into(), b.into())
}

/// The `lo` and `hi` quantiles of each coordinate of `points` (as `sorted[round((n - 1) q)]`
/// of the sorted values would give them). For many points, a sorted sample of them gives
/// bounds that hold each quantile's rank with a wide margin; one pass counts the values below
/// the bounds and gathers those between, and the quantile is selected among the few gathered.
/// Where the sample misled (the rank is not among those gathered), or a coordinate is not
/// finite, the axis falls back to selection over all its values. NaN for no points.
fn axis_percentiles(points: &[[f32; 3]], lo: f64, hi: f64) -> [(f64, f64); 3] {
    const SAMPLE: usize = 1024;
    // Sample ranks either side of a quantile's expected rank in the sample (its standard
    // deviation is under 5 for the 1st and 99th percentiles of up to 2048 samples).
    const MARGIN: usize = 24;
    let n = points.len();
    let full = |a: usize| {
        let mut values: Vec<f32> = points.iter().map(|p| p[a]).collect();
        percentiles(&mut values, lo, hi, f32::total_cmp)
    };
    if n < 8 * SAMPLE || points.iter().any(|p| p.iter().any(|v| !v.is_finite())) {
        return std::array::from_fn(full);
    }
    let at = |q: f64| ((n - 1) as f64 * q).round() as usize;
    let ranks = [at(lo), at(hi)];
    let step = n / SAMPLE;
    // Per axis and quantile: the bounds (values at or between them are gathered).
    let bounds: [[(f32, f32); 2]; 3] = std::array::from_fn(|a| {
        let mut sample: Vec<f32> = points.iter().step_by(step).map(|p| p[a]).collect();
        let m = sample.len();
        // The sample's values at the bounds' ranks, by selection.
        let mut at_rank = |r: usize| *sample.select_nth_unstable_by(r, f32::total_cmp).1;
        ranks.map(|rank| {
            let k = rank * (m - 1) / (n - 1);
            let low = if k >= MARGIN {
                at_rank(k - MARGIN)
            } else {
                f32::NEG_INFINITY
            };
            let high = if k + MARGIN < m {
                at_rank(k + MARGIN)
            } else {
                f32::INFINITY
            };
            (low, high)
        })
    });
    let mut below = [[0_usize; 2]; 3];
    let mut gathered: [[Vec<f32>; 2]; 3] = Default::default();
    for p in points {
        for a in 0..3 {
            let v = p[a];
            for (k, &(low, high)) in bounds[a].iter().enumerate() {
                if v < low {
                    below[a][k] += 1;
                } else if v <= high {
                    gathered[a][k].push(v);
                }
            }
        }
    }
    std::array::from_fn(|a| {
        let mut out = [f64::NAN; 2];
        for k in 0..2 {
            let values = &mut gathered[a][k];
            let Some(r) = ranks[k]
                .checked_sub(below[a][k])
                .filter(|&r| r < values.len())
            else {
                return full(a);
            };
            out[k] = f64::from(*values.select_nth_unstable_by(r, f32::total_cmp).1);
        }
        (out[0], out[1])
    })
}

/// A mask to build a region of ([`build_regions`]).
pub struct RegionRequest {
    pub source: RegionSource,
    pub origin: usize,
    /// Row-major pixel indices, ascending.
    pub pixels: Vec<u32>,
    pub class_probs: Vec<f32>,
}

/// What one pass over a region's pixels gathers: its box, whether it touches the border, its
/// room points and the floor projection of its horizontal ones, and its horizontal and
/// vertical counts.
struct Gathered {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
    touches_border: bool,
    points: Vec<[f32; 3]>,
    /// The pixels of the horizontal points (their floor projection is computed again for
    /// the sample that the hull takes, rather than stored for every pixel).
    horizontal_floor: Vec<u32>,
    horizontal: usize,
    vertical: usize,
}

/// The per-pixel work of region building, with what is fixed for the frame computed once.
struct Gatherer<'a> {
    geo: &'a FrameGeometry<'a>,
    w: usize,
    h: usize,
    rot: nalgebra::Matrix3<f64>,
    up: nalgebra::Vector3<f64>,
    floor_height: f64,
    /// cos of the horizontal tolerance and sin of the vertical one.
    ch: f64,
    sv: f64,
}

impl<'a> Gatherer<'a> {
    fn new(frame: &Frame, geo: &'a FrameGeometry<'a>, cfg: &RegionConfig) -> Self {
        let rot = geo.alignment.rotation();
        Self {
            geo,
            w: frame.width() as usize,
            h: frame.height() as usize,
            rot,
            up: rot.row(1).transpose(),
            floor_height: geo.alignment.floor_height,
            ch: cfg.horizontal_deg.to_radians().cos(),
            sv: cfg.vertical_deg.to_radians().sin(),
        }
    }

    fn start(capacity: usize) -> Gathered {
        Gathered {
            x0: usize::MAX,
            y0: usize::MAX,
            x1: 0,
            y1: 0,
            touches_border: false,
            points: Vec::with_capacity(capacity),
            horizontal_floor: Vec::new(),
            horizontal: 0,
            vertical: 0,
        }
    }

    /// A camera point in room axes (`Alignment::to_room` with the rotation built once, the
    /// floor height not yet subtracted).
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn rotated(&self, c: [f32; 3]) -> nalgebra::Vector3<f64> {
        self.rot * nalgebra::Vector3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]))
    }

    /// The floor projections (x, z) of every `len / 2000`-th horizontal point of `g`, the
    /// hull's sample: the values [`Gatherer::add`] computed for them.
    fn horizontal_sample(&self, g: &Gathered) -> Vec<[f64; 2]> {
        g.horizontal_floor
            .iter()
            .step_by((g.horizontal_floor.len() / 2000).max(1))
            .filter_map(|&p| self.geo.cloud.points.get(p as usize))
            .map(|&c| {
                let q = self.rotated(c);
                [q.x, q.z]
            })
            .collect()
    }

    /// Pixel `p` at column `x`, row `y` into `g`.
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn add(&self, g: &mut Gathered, p: usize, x: usize, y: usize) {
        self.add_span(g, x, x + 1, y);
        self.add_point(g, p);
    }

    /// The pixels of row `y`, columns `x0..x1`, into `g`: the box and the border once for
    /// the run, then each pixel's point and normal in order.
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn add_run(&self, g: &mut Gathered, y: usize, x0: usize, x1: usize) {
        self.add_span(g, x0, x1, y);
        for p in y * self.w + x0..y * self.w + x1 {
            self.add_point(g, p);
        }
    }

    /// Columns `x0..x1` (not empty) of row `y` into `g`'s box and border flag.
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn add_span(&self, g: &mut Gathered, x0: usize, x1: usize, y: usize) {
        g.x0 = g.x0.min(x0);
        g.y0 = g.y0.min(y);
        g.x1 = g.x1.max(x1);
        g.y1 = g.y1.max(y + 1);
        if x0 == 0 || y == 0 || x1 == self.w || y + 1 == self.h {
            g.touches_border = true;
        }
    }

    /// Pixel `p`'s room point and its normal's class into `g`. Inlined into the pixel loops
    /// (left to itself the compiler made it a call a pixel, a third of label regions' time).
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn add_point(&self, g: &mut Gathered, p: usize) {
        let c = self.geo.cloud.points[p];
        let room = c[2].is_finite().then(|| {
            let q = self.rotated(c);
            [q.x, q.y - self.floor_height, q.z]
        });
        if let Some(r) = room {
            g.points.push([r[0] as f32, r[1] as f32, r[2] as f32]);
        }
        let n = self.geo.normals.normals[p];
        if n[0].is_finite() {
            let d = self.up.dot(&nalgebra::Vector3::new(
                f64::from(n[0]),
                f64::from(n[1]),
                f64::from(n[2]),
            ));
            if d >= self.ch {
                g.horizontal += 1;
                if room.is_some() {
                    g.horizontal_floor.push(p as u32);
                }
            } else if d.abs() <= self.sv {
                g.vertical += 1;
            }
        }
    }
}

/// The region of a mask from what was gathered over its pixels: robust extents, hulls, class.
fn region_from(horizontal_sample: &[[f64; 2]], g: Gathered, request: RegionRequest) -> Region {
    let RegionRequest {
        source,
        origin,
        pixels,
        class_probs,
    } = request;
    // Robust extents: the 1st and 99th percentile along each axis.
    let extents = axis_percentiles(&g.points, 0.01, 0.99);
    let lo = |a: usize| extents[a].0;
    let hi = |a: usize| extents[a].1;
    let floor_points: Vec<[f64; 2]> = g
        .points
        .iter()
        .step_by((g.points.len() / 2000).max(1))
        .map(|p| [f64::from(p[0]), f64::from(p[2])])
        .collect();
    let class = class_probs
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(i, _)| i as u16 + 1);
    Region {
        id: 0,
        source,
        origin,
        pixel_count: pixels.len(),
        pixels,
        bbox: Box2 {
            x0: g.x0 as f64,
            y0: g.y0 as f64,
            x1: g.x1 as f64,
            y1: g.y1 as f64,
        },
        class_probs,
        class,
        bottom: lo(1),
        top: hi(1),
        min: [lo(0), lo(1), lo(2)],
        max: [hi(0), hi(1), hi(2)],
        horizontal_pixels: g.horizontal,
        vertical_pixels: g.vertical,
        floor_hull: hull::convex_hull(&floor_points),
        horizontal_hull: hull::convex_hull(horizontal_sample),
        points: g.points,
        neighbours: Vec::new(),
        touches_border: g.touches_border,
    }
}

/// Builds a region from its mask and class probabilities; `None` if it is too small.
#[must_use]
pub fn build_region(
    frame: &Frame,
    geo: &FrameGeometry<'_>,
    source: RegionSource,
    origin: usize,
    pixels: Vec<u32>,
    class_probs: Vec<f32>,
    cfg: &RegionConfig,
) -> Option<Region> {
    if pixels.len() < cfg.min_pixels {
        return None;
    }
    let gatherer = Gatherer::new(frame, geo, cfg);
    let w = gatherer.w;
    let mut g = Gatherer::start(pixels.len());
    for &p in &pixels {
        let p = p as usize;
        gatherer.add(&mut g, p, p % w, p / w);
    }
    Some(region_from(
        &gatherer.horizontal_sample(&g),
        g,
        RegionRequest {
            source,
            origin,
            pixels,
            class_probs,
        },
    ))
}

/// [`build_region`] for several masks at once, in one pass over the frame's pixels (the
/// frame's points and normals are read in order, once, rather than once a region in pieces).
/// Masks that overlap, are not ascending or reach outside the frame are built one at a time
/// instead, which gives the same regions.
#[must_use]
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
pub fn build_regions(
    frame: &Frame,
    geo: &FrameGeometry<'_>,
    requests: Vec<RegionRequest>,
    cfg: &RegionConfig,
) -> Vec<Option<Region>> {
    let gatherer = Gatherer::new(frame, geo, cfg);
    let (w, h) = (gatherer.w, gatherer.h);
    let n = (w * h)
        .min(geo.cloud.points.len())
        .min(geo.normals.normals.len());
    let kept = |r: &RegionRequest| r.pixels.len() >= cfg.min_pixels;
    // The region of each pixel, checking that the masks are disjoint and ascending.
    let mut owner = vec![u32::MAX; n];
    let mut one_pass = true;
    'masks: for (k, r) in requests.iter().enumerate().filter(|(_, r)| kept(r)) {
        let mut before = None;
        for &p in &r.pixels {
            let p = p as usize;
            if before.is_some_and(|b| p <= b) || owner.get(p) != Some(&u32::MAX) {
                one_pass = false;
                break 'masks;
            }
            owner[p] = k as u32;
            before = Some(p);
        }
    }
    if !one_pass {
        return requests
            .into_iter()
            .map(|r| build_region(frame, geo, r.source, r.origin, r.pixels, r.class_probs, cfg))
            .collect();
    }
    let mut gathered: Vec<Option<Gathered>> = requests
        .iter()
        .map(|r| kept(r).then(|| Gatherer::start(r.pixels.len())))
        .collect();
    // Each row in runs of one owner, so that a run looks its region up once.
    for (y, row) in owner.chunks(w.max(1)).enumerate() {
        let mut x = 0;
        while let Some(&k) = row.get(x) {
            let start = x;
            x += row[x..].iter().take_while(|&&o| o == k).count();
            if let Some(Some(g)) = gathered.get_mut(k as usize) {
                gatherer.add_run(g, y, start, x);
            }
        }
    }
    requests
        .into_iter()
        .zip(gathered)
        .map(|(r, g)| g.map(|g| region_from(&gatherer.horizontal_sample(&g), g, r)))
        .collect()
}

impl Region {
    /// Whether the region carries class scores of its own (a detector's, or a class set by
    /// hand), which P_C then takes as they are.
    #[must_use]
    pub fn has_class_scores(&self) -> bool {
        self.class_probs.iter().any(|&p| p > 0.0)
    }

    /// Whether inference takes the region's own class scores as P_C under `condition`: with
    /// classes inferred, a label region's class (the truth) is not read, and the classifier
    /// decides; detection regions and classes set by hand keep their scores either way.
    #[must_use]
    pub fn class_scores_under(&self, condition: ClassCondition) -> bool {
        self.has_class_scores()
            && !(condition == ClassCondition::Inferred && self.source == RegionSource::Labels)
    }
}

/// Numbers the regions and finds their image neighbours (4-adjacent pixels of two regions),
/// replacing any they had (a region kept from an earlier numbering names old ids).
pub fn finish(regions: &mut [Region], width: u32, height: u32) {
    let (w, h) = (width as usize, height as usize);
    let mut owner = vec![u32::MAX; w * h];
    for (i, r) in regions.iter_mut().enumerate() {
        r.id = i;
        r.neighbours.clear();
        for &p in &r.pixels {
            owner[p as usize] = i as u32;
        }
    }
    // Pairs collected as they are met, then sorted and deduplicated (runs of one pair along a
    // boundary make most of them repeats of the last one).
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    let mut add = |a: u32, b: u32| {
        if b != u32::MAX && b != a {
            let pair = (a.min(b), a.max(b));
            if pairs.last() != Some(&pair) {
                pairs.push(pair);
            }
        }
    };
    for y in 0..h {
        let row = &owner[y * w..(y + 1) * w];
        let below = owner.get((y + 1) * w..(y + 2) * w);
        let below2 = owner.get((y + 2) * w..(y + 3) * w);
        for x in 0..w {
            let a = row[x];
            if a == u32::MAX {
                continue;
            }
            // Neighbours within 2 pixels, so that a thin unlabelled seam does not separate.
            // The one 2 pixels away only where the one between is not of this region: when it
            // is, that pixel meets the one beyond itself.
            if let Some(&b) = row.get(x + 1)
                && b != a
            {
                add(a, b);
                if let Some(&c) = row.get(x + 2) {
                    add(a, c);
                }
            }
            if let Some(below) = below {
                let b = below[x];
                if b != a {
                    add(a, b);
                    if let Some(below2) = below2 {
                        add(a, below2[x]);
                    }
                }
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    for (a, b) in pairs {
        regions[a as usize].neighbours.push(b as usize);
        regions[b as usize].neighbours.push(a as usize);
    }
    for r in regions.iter_mut() {
        r.neighbours.sort_unstable();
        r.neighbours.dedup();
    }
}

/// An instance's pixels and its pixel count per class.
type InstancePixels = (Vec<u32>, std::collections::BTreeMap<u16, usize>);

/// One region per labelled instance ("ground-truth segmentation"), its class known with
/// probability 1. Returns no regions for a frame without labels.
#[must_use]
pub fn from_labels(frame: &Frame, geo: &FrameGeometry<'_>, cfg: &RegionConfig) -> Vec<Region> {
    let (Some(labels), Some(instances)) = (&frame.labels, &frame.instances) else {
        return Vec::new();
    };
    let n_classes = ClassList::builtin().working.len();
    // Pixels and class counts per instance id, in arrays indexed by id (a map lookup per
    // pixel cost more than the rest of the region building). Both passes take the image in
    // runs of one instance and class: a first counts each instance's pixels, so that the
    // second fills lists of the right size, a run at a time.
    let n = instances.map.values.len().min(labels.values.len());
    let runs = labelled_runs(&instances.map.values[..n], &labels.values[..n]);
    let mut sizes = vec![0_usize; usize::from(u16::MAX) + 1];
    let mut classes_seen = 0;
    for &(start, end, i, c) in &runs {
        sizes[usize::from(i)] += end - start;
        classes_seen = classes_seen.max(usize::from(c) + 1);
    }
    let ids = sizes
        .iter()
        .rposition(|&n| n > 0)
        .map_or(0, |last| last + 1);
    let mut pixels: Vec<Vec<u32>> = sizes[..ids]
        .iter()
        .map(|&n| Vec::with_capacity(n))
        .collect();
    // Class counts of every instance in one table, `classes_seen` a row.
    let mut counts = vec![0_usize; ids * classes_seen];
    for &(start, end, i, c) in &runs {
        let (i, c) = (usize::from(i), usize::from(c));
        pixels[i].extend(start as u32..end as u32);
        counts[i * classes_seen + c] += end - start;
    }
    let mut by_instance: std::collections::BTreeMap<u16, InstancePixels> = pixels
        .into_iter()
        .zip(counts.chunks(classes_seen.max(1)))
        .enumerate()
        .filter(|(_, (pixels, _))| !pixels.is_empty())
        .map(|(i, (pixels, row))| {
            let classes = row
                .iter()
                .enumerate()
                .filter(|&(_, &n)| n > 0)
                .map(|(c, &n)| (c as u16, n))
                .collect();
            (i as u16, (pixels, classes))
        })
        .collect();
    if instances.derived {
        by_instance = join_surface_pieces(frame, by_instance, geo);
    }
    let requests: Vec<RegionRequest> = by_instance
        .into_iter()
        .map(|(instance, (pixels, classes))| {
            // The instance's class: the most frequent label under it.
            let class = instance_class(&classes);
            let mut probs = vec![0.0_f32; n_classes];
            if let Some(p) = probs.get_mut(usize::from(class).saturating_sub(1)) {
                *p = 1.0;
            }
            RegionRequest {
                source: RegionSource::Labels,
                origin: usize::from(instance),
                pixels,
                class_probs: probs,
            }
        })
        .collect();
    let mut regions: Vec<Region> = build_regions(frame, geo, requests, cfg)
        .into_iter()
        .flatten()
        .collect();
    finish(&mut regions, frame.width(), frame.height());
    regions
}

/// The runs of consecutive pixels (row-major, rows running on into the next) of one instance
/// and one class, both labelled (not 0): `(start, end, instance, class)`, ascending.
fn labelled_runs(instances: &[u16], classes: &[u16]) -> Vec<(usize, usize, u16, u16)> {
    let n = instances.len().min(classes.len());
    let (instances, classes) = (&instances[..n], &classes[..n]);
    let mut runs = Vec::new();
    let mut start = 0;
    while start < n {
        let (i, c) = (instances[start], classes[start]);
        let len = instances[start..]
            .iter()
            .zip(&classes[start..])
            .take_while(|&(&j, &d)| j == i && d == c)
            .count();
        let end = start + len.max(1);
        if i != 0 && c != 0 {
            runs.push((start, end, i, c));
        }
        start = end;
    }
    runs
}

/// The most frequent class under an instance's pixels.
fn instance_class(classes: &std::collections::BTreeMap<u16, usize>) -> u16 {
    classes
        .iter()
        .max_by_key(|(c, n)| (**n, std::cmp::Reverse(**c)))
        .map_or(0, |(c, _)| *c)
}

/// Joins derived instances of the floor, a wall or the ceiling that lie on one plane of the
/// aligned room ([`planes::group_pieces`]); a joined instance keeps its smallest id. Nothing is
/// joined when the room could not be aligned.
fn join_surface_pieces(
    frame: &Frame,
    by_instance: std::collections::BTreeMap<u16, InstancePixels>,
    geo: &FrameGeometry<'_>,
) -> std::collections::BTreeMap<u16, InstancePixels> {
    if geo.alignment.confidence <= 0.0 {
        return by_instance;
    }
    let classes = ClassList::builtin();
    let (w, k) = (frame.width() as usize, frame.intrinsics);
    let rot = geo.alignment.rotation();
    // Whether the ray through pixel p runs down, towards the floor in front of the camera.
    let ray_down = |p: u32| {
        let (u, v) = ((p as usize % w) as f64, (p as usize / w) as f64);
        let d = rot * nalgebra::Vector3::new((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
        d.y < 0.0
    };
    let pieces: Vec<planes::Piece> = by_instance
        .iter()
        .filter_map(|(&key, (pixels, counts))| {
            let class = instance_class(counts);
            let surface = planes::Surface::of_class(classes.working_name(class))?;
            let step = (pixels.len() / 1500).max(1);
            let points: Vec<[f64; 3]> = pixels
                .iter()
                .step_by(step)
                .filter_map(|&p| {
                    let c = geo.cloud.points.get(p as usize)?;
                    c[2].is_finite().then(|| {
                        geo.alignment
                            .to_room([f64::from(c[0]), f64::from(c[1]), f64::from(c[2])])
                    })
                })
                .collect();
            let rays_meet_floor = geo.alignment.camera_height > 0.0
                && pixels.iter().step_by(step).all(|&p| ray_down(p));
            Some(planes::Piece {
                key,
                class,
                surface,
                points,
                rays_meet_floor,
            })
        })
        .collect();
    let groups = planes::group_pieces(&pieces, &planes::PlaneJoinConfig::default());
    let mut out = by_instance;
    for group in groups {
        let Some((&first, rest)) = group.split_first() else {
            continue;
        };
        for key in rest {
            let Some((pixels, counts)) = out.remove(key) else {
                continue;
            };
            if let Some(e) = out.get_mut(&first) {
                e.0 = merge_ascending(&e.0, &pixels);
                for (c, n) in counts {
                    *e.1.entry(c).or_insert(0) += n;
                }
            }
        }
    }
    out
}

/// The union of two ascending pixel lists, ascending (an instance's pixels are listed in
/// row-major order, so joined pieces merge rather than sort).
fn merge_ascending(a: &[u32], b: &[u32]) -> Vec<u32> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    // A run at a time: the pieces' pixels alternate in long runs (a row's stretch of one
    // piece, then of the other), each found by a galloping search and copied at once. Ties
    // take `a` first, as a merge one pixel at a time would.
    while i < a.len() && j < b.len() {
        if a[i] <= b[j] {
            let k = leading_run(&a[i..], |x| x <= b[j]);
            out.extend_from_slice(&a[i..i + k]);
            i += k;
        } else {
            let k = leading_run(&b[j..], |y| y < a[i]);
            out.extend_from_slice(&b[j..j + k]);
            j += k;
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
    out
}

/// How many of the first values of `v` hold `holds`, which holds for `v[0]` and, once it
/// fails, fails for all after (a galloping search: doubling steps, then a binary search).
fn leading_run(v: &[u32], holds: impl Fn(u32) -> bool) -> usize {
    let mut hi = 1;
    while hi < v.len() && holds(v[hi]) {
        hi *= 2;
    }
    let lo = hi / 2;
    let hi = hi.min(v.len());
    lo + v[lo..hi].partition_point(|&x| holds(x))
}

#[cfg(test)]
mod tests {
    use super::{axis_percentiles, merge_ascending, percentiles};

    /// Run-at-a-time merging gives the merge of one value at a time, on lists that
    /// interleave in runs of every length, with ties, and with either list empty.
    #[test]
    fn merging_by_runs_is_merging_one_at_a_time() {
        let one_at_a_time = |a: &[u32], b: &[u32]| {
            let mut out = Vec::new();
            let (mut i, mut j) = (0, 0);
            while i < a.len() && j < b.len() {
                if a[i] <= b[j] {
                    out.push(a[i]);
                    i += 1;
                } else {
                    out.push(b[j]);
                    j += 1;
                }
            }
            out.extend_from_slice(&a[i..]);
            out.extend_from_slice(&b[j..]);
            out
        };
        let mut rng = crate::synth::rng::Rng::new(9);
        for _ in 0..300 {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            let mut v = 0_u32;
            for _ in 0..rng.range(0.0, 12.0) as usize {
                let run = rng.range(1.0, 70.0) as usize;
                let into_a = rng.unit() < 0.5;
                for _ in 0..run {
                    v += rng.range(0.0, 3.0) as u32;
                    if into_a { a.push(v) } else { b.push(v) }
                }
            }
            assert_eq!(merge_ascending(&a, &b), one_at_a_time(&a, &b));
            assert_eq!(merge_ascending(&b, &a), one_at_a_time(&b, &a));
        }
    }

    /// The sampled quantiles are those of the sorted values, on clouds large enough to be
    /// sampled: spread, clustered around one value with outliers, repeated, signed zeros, and
    /// sorted (where the sample's bounds miss and selection over all of them takes over).
    #[test]
    fn sampled_percentiles_equal_those_of_the_sorted_values() {
        let mut rng = crate::synth::rng::Rng::new(3);
        for case in 0..40 {
            let n = 4096 + case * 997;
            let points: Vec<[f32; 3]> = (0..n)
                .map(|i| {
                    let spread = rng.range(-3.0, 3.0) as f32;
                    let clustered = if i % 500 == 0 {
                        1e4 * rng.range(-1.0, 1.0) as f32
                    } else {
                        1.0 + 1e-6 * rng.range(0.0, 1.0) as f32
                    };
                    let repeated = [0.0, -0.0, 0.5, 2.0][(i * 7 + case) % 4];
                    [spread, clustered, repeated]
                })
                .collect();
            let mut points = points;
            if case % 5 == 0 {
                points.sort_by(|p, q| p[0].total_cmp(&q[0]));
            }
            let got = axis_percentiles(&points, 0.01, 0.99);
            for (a, g) in got.iter().enumerate() {
                let mut v: Vec<f64> = points.iter().map(|p| f64::from(p[a])).collect();
                let want = percentiles(&mut v, 0.01, 0.99, f64::total_cmp);
                assert_eq!(
                    (g.0.to_bits(), g.1.to_bits()),
                    (want.0.to_bits(), want.1.to_bits()),
                    "case {case}, axis {a}"
                );
            }
        }
    }

    /// Quantiles selected among f32 values are those of the same values widened to f64, on
    /// clouds too small to be sampled, with infinities, NaN and signed zeros among them.
    #[test]
    fn quantiles_of_f32_values_are_those_of_their_f64_widening() {
        let mut rng = crate::synth::rng::Rng::new(11);
        let odd = [
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
            0.0,
            -0.0,
        ];
        for n in [1_usize, 2, 3, 17, 100, 999, 5000] {
            let points: Vec<[f32; 3]> = (0..n)
                .map(|i| {
                    let x = rng.range(-3.0, 3.0) as f32;
                    let y = if i % 13 == 0 {
                        odd[i % odd.len()]
                    } else {
                        x * 0.5
                    };
                    [x, y, odd[i % odd.len()]]
                })
                .collect();
            let got = axis_percentiles(&points, 0.01, 0.99);
            for (a, g) in got.iter().enumerate() {
                let mut v: Vec<f64> = points.iter().map(|p| f64::from(p[a])).collect();
                let want = percentiles(&mut v, 0.01, 0.99, f64::total_cmp);
                assert_eq!(
                    (g.0.to_bits(), g.1.to_bits()),
                    (want.0.to_bits(), want.1.to_bits()),
                    "n {n}, axis {a}"
                );
            }
        }
    }

    /// The selection gives the values of the sorted list at round((n - 1) q), for every
    /// length from 1 to 300, with repeats and in scrambled order.
    #[test]
    fn percentiles_by_selection_equal_those_of_the_sorted_values() {
        for n in 1..300_usize {
            let values: Vec<f64> = (0..n).map(|i| ((i * 7919) % 97) as f64 * 0.5).collect();
            let mut sorted = values.clone();
            sorted.sort_by(f64::total_cmp);
            let at = |q: f64| sorted[((n - 1) as f64 * q).round() as usize];
            let mut v = values.clone();
            assert_eq!(
                percentiles(&mut v, 0.01, 0.99, f64::total_cmp),
                (at(0.01), at(0.99)),
                "n = {n}"
            );
        }
        assert!(
            percentiles::<f64>(&mut [], 0.01, 0.99, f64::total_cmp)
                .0
                .is_nan()
        );
    }
}
