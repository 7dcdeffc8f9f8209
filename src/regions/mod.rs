//! Regions: one per object, each with a mask, class probabilities and its 3D extent in room
//! coordinates, computed once and shared by every later stage. Regions come from ground-truth
//! labels ([`from_labels`]), from detections plus superpixels ([`detections`]), or from the
//! automatic class-agnostic segmentation ([`segment`]).

pub mod detections;
pub mod hull;
pub mod planes;
pub mod segment;
pub mod simulate;
pub mod slic;
pub mod truth;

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

/// The regions as inference sees them under `condition`: with classes inferred, label
/// regions lose their class and its score (they keep everything else); detection regions and
/// classes set by hand keep their scores either way.
#[must_use]
pub fn for_inference(
    regions: &[Region],
    condition: ClassCondition,
) -> std::borrow::Cow<'_, [Region]> {
    if condition == ClassCondition::Given
        || regions.iter().all(|r| r.source != RegionSource::Labels)
    {
        return std::borrow::Cow::Borrowed(regions);
    }
    std::borrow::Cow::Owned(
        regions
            .iter()
            .map(|r| {
                let mut r = r.clone();
                if r.source == RegionSource::Labels {
                    r.class = 0;
                    r.class_probs.iter_mut().for_each(|p| *p = 0.0);
                }
                r
            })
            .collect(),
    )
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

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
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
    let w = frame.width() as usize;
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    let mut touches_border = false;
    let rot = geo.alignment.rotation();
    let up = rot.row(1).transpose();
    let ch = cfg.horizontal_deg.to_radians().cos();
    let sv = cfg.vertical_deg.to_radians().sin();
    let (mut horizontal, mut vertical) = (0, 0);
    let mut points = Vec::new();
    let mut horizontal_floor = Vec::new();
    for &p in &pixels {
        let (x, y) = (p as usize % w, p as usize / w);
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x + 1);
        y1 = y1.max(y + 1);
        if x == 0 || y == 0 || x + 1 == w || y + 1 == frame.height() as usize {
            touches_border = true;
        }
        let c = geo.cloud.points[p as usize];
        let room = c[2].is_finite().then(|| {
            geo.alignment
                .to_room([f64::from(c[0]), f64::from(c[1]), f64::from(c[2])])
        });
        if let Some(r) = room {
            points.push([r[0] as f32, r[1] as f32, r[2] as f32]);
        }
        let n = geo.normals.normals[p as usize];
        if n[0].is_finite() {
            let d = up.dot(&nalgebra::Vector3::new(
                f64::from(n[0]),
                f64::from(n[1]),
                f64::from(n[2]),
            ));
            if d >= ch {
                horizontal += 1;
                if let Some(r) = room {
                    horizontal_floor.push([r[0], r[2]]);
                }
            } else if d.abs() <= sv {
                vertical += 1;
            }
        }
    }
    let mut axes: [Vec<f64>; 3] = Default::default();
    for p in &points {
        for a in 0..3 {
            axes[a].push(f64::from(p[a]));
        }
    }
    for a in &mut axes {
        a.sort_by(f64::total_cmp);
    }
    let lo = |a: usize| percentile(&axes[a], 0.01);
    let hi = |a: usize| percentile(&axes[a], 0.99);
    let floor_points: Vec<[f64; 2]> = points
        .iter()
        .step_by((points.len() / 2000).max(1))
        .map(|p| [f64::from(p[0]), f64::from(p[2])])
        .collect();
    let class = class_probs
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(i, _)| i as u16 + 1);
    Some(Region {
        id: 0,
        source,
        origin,
        pixel_count: pixels.len(),
        pixels,
        bbox: Box2 {
            x0: x0 as f64,
            y0: y0 as f64,
            x1: x1 as f64,
            y1: y1 as f64,
        },
        class_probs,
        class,
        bottom: lo(1),
        top: hi(1),
        min: [lo(0), lo(1), lo(2)],
        max: [hi(0), hi(1), hi(2)],
        horizontal_pixels: horizontal,
        vertical_pixels: vertical,
        floor_hull: hull::convex_hull(&floor_points),
        horizontal_hull: hull::convex_hull(
            &horizontal_floor
                .iter()
                .step_by((horizontal_floor.len() / 2000).max(1))
                .copied()
                .collect::<Vec<_>>(),
        ),
        points,
        neighbours: Vec::new(),
        touches_border,
    })
}

impl Region {
    /// Whether the region carries class scores of its own (a detector's, or a class set by
    /// hand), which P_C then takes as they are.
    #[must_use]
    pub fn has_class_scores(&self) -> bool {
        self.class_probs.iter().any(|&p| p > 0.0)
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
    let mut pairs = std::collections::BTreeSet::new();
    for y in 0..h {
        for x in 0..w {
            let a = owner[y * w + x];
            if a == u32::MAX {
                continue;
            }
            // Neighbours within 2 pixels, so that a thin unlabelled seam does not separate.
            for (dx, dy) in [(1, 0), (2, 0), (0, 1), (0, 2)] {
                let (nx, ny) = (x + dx, y + dy);
                if nx < w && ny < h {
                    let b = owner[ny * w + nx];
                    if b != u32::MAX && b != a {
                        pairs.insert((a.min(b), a.max(b)));
                    }
                }
            }
        }
    }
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
    let mut by_instance: std::collections::BTreeMap<u16, InstancePixels> =
        std::collections::BTreeMap::new();
    for (p, (&i, &c)) in instances.map.values.iter().zip(&labels.values).enumerate() {
        if i == 0 || c == 0 {
            continue;
        }
        let e = by_instance.entry(i).or_default();
        e.0.push(p as u32);
        *e.1.entry(c).or_insert(0) += 1;
    }
    if instances.derived {
        by_instance = join_surface_pieces(frame, by_instance, geo);
    }
    let mut regions = Vec::new();
    for (instance, (pixels, classes)) in by_instance {
        // The instance's class: the most frequent label under it.
        let class = instance_class(&classes);
        let mut probs = vec![0.0_f32; n_classes];
        if let Some(p) = probs.get_mut(usize::from(class).saturating_sub(1)) {
            *p = 1.0;
        }
        if let Some(r) = build_region(
            frame,
            geo,
            RegionSource::Labels,
            usize::from(instance),
            pixels,
            probs,
            cfg,
        ) {
            regions.push(r);
        }
    }
    finish(&mut regions, frame.width(), frame.height());
    regions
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
                e.0.extend(pixels);
                for (c, n) in counts {
                    *e.1.entry(c).or_insert(0) += n;
                }
            }
        }
        if let Some(e) = out.get_mut(&first) {
            e.0.sort_unstable();
        }
    }
    out
}
