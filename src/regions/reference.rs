//! The region building as it was before it was made faster, kept for the tests that check
//! that the faster code gives the same regions, bit for bit.

#![allow(clippy::pedantic)]

use std::collections::BTreeMap;

use super::detections::{DetectionConfig, FrameDetections, clean, segment, suppress};
use super::slic::Superpixels;
use super::{
    Box2, FrameGeometry, InstancePixels, Region, RegionConfig, RegionSource, instance_class,
    percentiles, planes,
};
use crate::frame::Frame;
use crate::frame::classes::ClassList;

const BIN: f64 = 0.04;
const MIN_WALL_PIXELS: usize = super::detections::MIN_WALL_PIXELS;

/// Builds a region from its mask and class probabilities; `None` if it is too small.
#[must_use]
pub(crate) fn build_region(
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
    let floor_height = geo.alignment.floor_height;
    let up = rot.row(1).transpose();
    let ch = cfg.horizontal_deg.to_radians().cos();
    let sv = cfg.vertical_deg.to_radians().sin();
    let (mut horizontal, mut vertical) = (0, 0);
    let mut points = Vec::with_capacity(pixels.len());
    let mut horizontal_floor = Vec::new();
    let last_row = frame.height() as usize;
    for &p in &pixels {
        let (x, y) = (p as usize % w, p as usize / w);
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x + 1);
        y1 = y1.max(y + 1);
        if x == 0 || y == 0 || x + 1 == w || y + 1 == last_row {
            touches_border = true;
        }
        let c = geo.cloud.points[p as usize];
        // Alignment::to_room with the rotation built once for the region.
        let room = c[2].is_finite().then(|| {
            let q = rot * nalgebra::Vector3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]));
            [q.x, q.y - floor_height, q.z]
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
    // Robust extents: the 1st and 99th percentile along each axis.
    let mut values: Vec<f64> = Vec::with_capacity(points.len());
    let extents: [(f64, f64); 3] = std::array::from_fn(|a| {
        values.clear();
        values.extend(points.iter().map(|p| f64::from(p[a])));
        percentiles(&mut values, 0.01, 0.99, f64::total_cmp)
    });
    let lo = |a: usize| extents[a].0;
    let hi = |a: usize| extents[a].1;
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
        floor_hull: convex_hull(&floor_points),
        horizontal_hull: convex_hull(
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

/// Numbers the regions and finds their image neighbours (4-adjacent pixels of two regions),
/// replacing any they had (a region kept from an earlier numbering names old ids).
pub(crate) fn finish(regions: &mut [Region], width: u32, height: u32) {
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
        for x in 0..w {
            let a = owner[y * w + x];
            if a == u32::MAX {
                continue;
            }
            // Neighbours within 2 pixels, so that a thin unlabelled seam does not separate.
            for (dx, dy) in [(1, 0), (2, 0), (0, 1), (0, 2)] {
                let (nx, ny) = (x + dx, y + dy);
                if nx < w && ny < h {
                    add(a, owner[ny * w + nx]);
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

/// One region per labelled instance ("ground-truth segmentation"), its class known with
/// probability 1. Returns no regions for a frame without labels.
#[must_use]
pub(crate) fn from_labels(
    frame: &Frame,
    geo: &FrameGeometry<'_>,
    cfg: &RegionConfig,
) -> Vec<Region> {
    let (Some(labels), Some(instances)) = (&frame.labels, &frame.instances) else {
        return Vec::new();
    };
    let n_classes = ClassList::builtin().working.len();
    // Pixels and class counts per instance id, in arrays indexed by id (a map lookup per
    // pixel cost more than the rest of the region building).
    let mut slots: Vec<(Vec<u32>, Vec<usize>)> = Vec::new();
    for (p, (&i, &c)) in instances.map.values.iter().zip(&labels.values).enumerate() {
        if i == 0 || c == 0 {
            continue;
        }
        let (i, c) = (usize::from(i), usize::from(c));
        if slots.len() <= i {
            slots.resize_with(i + 1, Default::default);
        }
        let e = &mut slots[i];
        e.0.push(p as u32);
        if e.1.len() <= c {
            e.1.resize(c + 1, 0);
        }
        e.1[c] += 1;
    }
    let mut by_instance: std::collections::BTreeMap<u16, InstancePixels> = slots
        .into_iter()
        .enumerate()
        .filter(|(_, (pixels, _))| !pixels.is_empty())
        .map(|(i, (pixels, counts))| {
            let classes = counts
                .into_iter()
                .enumerate()
                .filter(|&(_, n)| n > 0)
                .map(|(c, n)| (c as u16, n))
                .collect();
            (i as u16, (pixels, classes))
        })
        .collect();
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

/// Convex hull (Andrew's monotone chain), counter-clockwise, without repeated points.
#[must_use]
pub(crate) fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|q| q[0].is_finite() && q[1].is_finite())
        .collect();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut lower: Vec<[f64; 2]> = Vec::new();
    for q in &p {
        while lower.len() >= 2 && cross(&lower[lower.len() - 2], &lower[lower.len() - 1], q) <= 0.0
        {
            lower.pop();
        }
        lower.push(*q);
    }
    let mut upper: Vec<[f64; 2]> = Vec::new();
    for q in p.iter().rev() {
        while upper.len() >= 2 && cross(&upper[upper.len() - 2], &upper[upper.len() - 1], q) <= 0.0
        {
            upper.pop();
        }
        upper.push(*q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// A pixel in room coordinates: its point, its normal (where known) and its camera depth.
type RoomPixel = ([f64; 3], Option<[f64; 3]>, f64);

/// Tolerance of the floor and wall planes at camera depth `z` (metres): 3 cm plus 1 cm a metre,
/// about the sensor's noise at range.
fn plane_tolerance(z: f64) -> f64 {
    0.03 + 0.01 * z
}

/// The floor and the walls from geometry, for detectors that box neither (most do not): the
/// floor is the pixels on the aligned floor plane (height within [`plane_tolerance`], normal
/// within 25 degrees of up where known); each wall is the farthest plane along one of the four
/// wall directions (room x and z, both ways) that holds at least [`MIN_WALL_PIXELS`] vertical
/// pixels facing it, at least 30 cm from the camera: nothing stands beyond a wall. Only pixels
/// `taken` by no detection are used. Returns (working class id, pixels) per region, the floor
/// first, walls in the order +x, -x, +z, -z.
#[must_use]
pub(crate) fn structure_from_geometry(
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
    // Room coordinates, room normals (None where unknown) and camera depth of each pixel.
    let mut room: Vec<Option<RoomPixel>> = Vec::with_capacity(n);
    for p in 0..n {
        let c = geo.cloud.points.get(p).copied().unwrap_or([f32::NAN; 3]);
        if taken.get(p).copied().unwrap_or(true) || !c[2].is_finite() {
            room.push(None);
            continue;
        }
        // Alignment::to_room with the rotation built once.
        let q = rot * nalgebra::Vector3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]));
        let r = [q.x, q.y - geo.alignment.floor_height, q.z];
        let nn = geo.normals.normals.get(p).copied().unwrap_or([f32::NAN; 3]);
        let normal = nn[0].is_finite().then(|| {
            let v =
                rot * nalgebra::Vector3::new(f64::from(nn[0]), f64::from(nn[1]), f64::from(nn[2]));
            [v.x, v.y, v.z]
        });
        room.push(Some((r, normal, f64::from(c[2]))));
    }
    let mut out = Vec::new();
    let mut used = vec![false; n];
    if floor {
        let pixels: Vec<u32> = (0..n)
            .filter(|&p| {
                room[p].is_some_and(|(r, normal, z)| {
                    r[1].abs() <= plane_tolerance(z) && normal.is_none_or(|v| v[1] >= cos_floor)
                })
            })
            .map(|p| p as u32)
            .collect();
        for &p in &pixels {
            used[p as usize] = true;
        }
        if !pixels.is_empty() {
            out.push((floor_id, pixels));
        }
    }
    if !walls {
        return out;
    }
    let camera = geo.alignment.to_room([0.0, 0.0, 0.0]);
    for (axis, sign) in [(0usize, 1.0f64), (0, -1.0), (2, 1.0), (2, -1.0)] {
        // Vertical pixels facing along this direction, by their distance from the camera.
        let mut bins: BTreeMap<i64, usize> = BTreeMap::new();
        for (p, x) in room.iter().enumerate() {
            if let Some((r, Some(v), _)) = x
                && !used[p]
                && r[1] > 0.05
                && v[axis].abs() >= cos_wall
            {
                let d = sign * (r[axis] - camera[axis]);
                if d > 0.3 {
                    *bins.entry((d / BIN).floor() as i64).or_insert(0) += 1;
                }
            }
        }
        // The farthest bin that, with its two neighbours, holds enough pixels.
        let Some(&plane_bin) = bins.keys().rev().find(|&&b| {
            (b - 1..=b + 1)
                .map(|k| bins.get(&k).copied().unwrap_or(0))
                .sum::<usize>()
                >= MIN_WALL_PIXELS
        }) else {
            continue;
        };
        // The plane's distance: the pixel-weighted mean of the three bins.
        let (mut sum, mut count) = (0.0, 0usize);
        for k in plane_bin - 1..=plane_bin + 1 {
            let c = bins.get(&k).copied().unwrap_or(0);
            sum += (k as f64 + 0.5) * BIN * c as f64;
            count += c;
        }
        let plane = sum / count.max(1) as f64;
        let pixels: Vec<u32> = (0..n)
            .filter(|&p| {
                !used[p]
                    && room[p].is_some_and(|(r, normal, z)| {
                        r[1] > plane_tolerance(z)
                            && (sign * (r[axis] - camera[axis]) - plane).abs()
                                <= plane_tolerance(z) + BIN
                            && normal.is_none_or(|v| v[axis].abs() >= cos_wall)
                    })
            })
            .map(|p| p as u32)
            .collect();
        for &p in &pixels {
            used[p as usize] = true;
        }
        if !pixels.is_empty() {
            out.push((wall_id, pixels));
        }
    }
    out
}

/// Regions from detections: clean, suppress, segment, build. Returns the regions and the
/// warnings about the detections.
#[must_use]
pub(crate) fn regions_from_detections(
    frame: &Frame,
    geo: &FrameGeometry<'_>,
    dets: &FrameDetections,
    sp: &Superpixels,
    cfg: &DetectionConfig,
    rcfg: &RegionConfig,
) -> (Vec<Region>, Vec<String>) {
    let (clean, warnings) = clean(dets, frame.width(), frame.height());
    let kept = suppress(clean, cfg);
    let masks = segment(&kept, sp, Some(&frame.depth), cfg);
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
    let mut regions = Vec::new();
    for (d, pixels) in kept.iter().zip(masks) {
        // Class probabilities: the detector's scores, normalised, with a floor so no class is
        // impossible.
        let total: f64 = d.scores.iter().sum::<f64>() + 1e-3 * d.scores.len() as f64;
        let probs: Vec<f32> = d
            .scores
            .iter()
            .map(|s| ((s + 1e-3) / total) as f32)
            .collect();
        if let Some(r) = build_region(
            frame,
            geo,
            RegionSource::Detection,
            d.index,
            pixels,
            probs,
            rcfg,
        ) {
            regions.push(r);
        }
    }
    for (k, (class, pixels)) in structure.into_iter().enumerate() {
        let n = classes.working.len();
        let mut probs = vec![0.1 / (n.max(2) - 1) as f32; n];
        if let Some(p) = probs.get_mut(usize::from(class).saturating_sub(1)) {
            *p = 0.9;
        }
        if let Some(r) = build_region(frame, geo, RegionSource::Geometry, k, pixels, probs, rcfg) {
            regions.push(r);
        }
    }
    finish(&mut regions, frame.width(), frame.height());
    (regions, warnings)
}

#[cfg(test)]
mod tests {
    use crate::frame::Frame;
    use crate::geometry::{AlignConfig, SurfaceCue, analyse};
    use crate::regions::detections::{DetectionConfig, detection_masks, regions_from_masks};
    use crate::regions::simulate::SimulatedDetector;
    use crate::regions::slic::{SlicConfig, slic};
    use crate::regions::{FrameGeometry, Region, RegionConfig};

    /// Every field of two region lists, bit for bit (their debug forms print each number
    /// exactly).
    fn assert_same(what: &str, new: &[Region], old: &[Region]) {
        assert_eq!(new.len(), old.len(), "{what}: region counts");
        for (a, b) in new.iter().zip(old) {
            assert_eq!(a.pixels, b.pixels, "{what}: region {} pixels", a.id);
            assert_eq!(
                a.points.len(),
                b.points.len(),
                "{what}: region {} points",
                a.id
            );
            assert!(
                a.points
                    .iter()
                    .zip(&b.points)
                    .all(|(p, q)| p.map(f32::to_bits) == q.map(f32::to_bits)),
                "{what}: region {} points differ",
                a.id
            );
            assert_eq!(
                format!("{a:?}"),
                format!("{b:?}"),
                "{what}: region {}",
                a.id
            );
        }
    }

    /// Generated rooms, and the real frames 433 and 464 where `../shared` holds them.
    fn frames() -> Vec<(String, Frame)> {
        let mut out: Vec<(String, Frame)> = (0..6)
            .map(|k| {
                (
                    format!("generated {k}"),
                    crate::synth::generate(
                        17 + k,
                        k as usize,
                        &crate::synth::SynthConfig::default(),
                    )
                    .frame,
                )
            })
            .collect();
        let shared = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/nyuv2");
        if shared.join("README.md").is_file() {
            let ds = crate::open_dataset(&shared).expect("the NYUv2 sample opens");
            for (index, nyu) in [(0, 433), (1, 464)] {
                out.push((
                    format!("nyu {nyu}"),
                    ds.load(index).expect("the frame loads"),
                ));
            }
        } else if std::env::var_os("CI").is_some() {
            panic!("../shared/nyuv2 is missing (CI is set)");
        } else {
            eprintln!("skipped the real frames: no ../shared/nyuv2");
        }
        out
    }

    /// Label regions and detection regions (structure from geometry included) are the same,
    /// bit for bit, as the building they replace gives.
    #[test]
    fn regions_are_the_same_as_before_they_were_made_faster() {
        let rcfg = RegionConfig::default();
        let dcfg = DetectionConfig::default();
        for (name, frame) in frames() {
            let cue = SurfaceCue::from_labels(&frame);
            let analysis = analyse(&frame, cue.as_ref(), &AlignConfig::default());
            let geo = FrameGeometry {
                cloud: &analysis.cloud,
                normals: &analysis.normals,
                alignment: &analysis.alignment,
            };
            let new = crate::regions::from_labels(&frame, &geo, &rcfg);
            let old = super::from_labels(&frame, &geo, &rcfg);
            assert!(!new.is_empty(), "{name}: no label regions");
            assert_same(&format!("{name}, labels"), &new, &old);

            let dets = SimulatedDetector::default().detect(&frame);
            let sp = slic(&frame.rgb, &frame.depth, &SlicConfig::default());
            let masks = detection_masks(&frame, &dets, &sp, &dcfg);
            let (new, _) = regions_from_masks(&frame, &geo, masks, &dcfg, &rcfg);
            let (old, _) = super::regions_from_detections(&frame, &geo, &dets, &sp, &dcfg, &rcfg);
            assert_same(&format!("{name}, detections"), &new, &old);
        }
    }

    /// Masks built together are the masks built one at a time by the old building: disjoint
    /// ascending ones in one pass, and overlapping or unordered ones (built one at a time).
    #[test]
    fn regions_built_together_are_those_built_alone() {
        let frame = crate::synth::generate(23, 2, &crate::synth::SynthConfig::default()).frame;
        let analysis = analyse(&frame, None, &AlignConfig::default());
        let geo = FrameGeometry {
            cloud: &analysis.cloud,
            normals: &analysis.normals,
            alignment: &analysis.alignment,
        };
        let rcfg = RegionConfig::default();
        let n = frame.width() * frame.height();
        let stripes: Vec<Vec<u32>> = (0..5_u32)
            .map(|k| (0..n).filter(|p| p % 5 == k && p % 7 != 0).collect())
            .collect();
        let mut overlapping = stripes.clone();
        overlapping.push((0..n / 3).collect());
        let mut unordered = stripes.clone();
        unordered[2].reverse();
        let mut small = stripes.clone();
        small.push(vec![3, 7]);
        for (what, masks) in [
            ("disjoint", stripes),
            ("overlapping", overlapping),
            ("unordered", unordered),
            ("one too small", small),
        ] {
            let requests = masks
                .iter()
                .enumerate()
                .map(|(k, m)| crate::regions::RegionRequest {
                    source: crate::regions::RegionSource::Segmentation,
                    origin: k,
                    pixels: m.clone(),
                    class_probs: vec![0.5, 0.5],
                })
                .collect();
            let together = crate::regions::build_regions(&frame, &geo, requests, &rcfg);
            assert_eq!(together.len(), masks.len(), "{what}");
            for (k, (r, m)) in together.into_iter().zip(&masks).enumerate() {
                let old = super::build_region(
                    &frame,
                    &geo,
                    crate::regions::RegionSource::Segmentation,
                    k,
                    m.clone(),
                    vec![0.5, 0.5],
                    &rcfg,
                );
                assert_eq!(r.is_some(), old.is_some(), "{what}, mask {k}");
                if let (Some(r), Some(old)) = (r, old) {
                    assert_same(&format!("{what}, mask {k}"), &[r], &[old]);
                }
            }
        }
    }

    /// The hull with the interior dropped first is the hull of all the points: random clouds,
    /// grids with many collinear and repeated points, thin slivers.
    #[test]
    fn hulls_are_the_same_as_before() {
        let mut rng = crate::synth::rng::Rng::new(5);
        for case in 0..400 {
            let n = 1 + case * 7 % 3000;
            let pts: Vec<[f64; 2]> = match case % 4 {
                0 => (0..n)
                    .map(|_| [rng.range(-2.0, 2.0), rng.range(-1.0, 3.0)])
                    .collect(),
                1 => (0..n)
                    .map(|_| {
                        [
                            (rng.range(0.0, 20.0)).floor() * 0.01,
                            (rng.range(0.0, 9.0)).floor() * 0.01,
                        ]
                    })
                    .collect(),
                2 => (0..n)
                    .map(|_| {
                        let t = rng.range(0.0, 1.0);
                        [t, 2.0 * t + 1e-7 * rng.range(-1.0, 1.0)]
                    })
                    .collect(),
                _ => (0..n)
                    .map(|_| {
                        let a = rng.range(0.0, std::f64::consts::TAU);
                        let r = rng.range(0.0, 1.0).sqrt();
                        [r * a.cos() + 3.0, r * a.sin() - 1.0]
                    })
                    .collect(),
            };
            assert_eq!(
                crate::regions::hull::convex_hull(&pts),
                super::convex_hull(&pts),
                "case {case}"
            );
        }
    }
}
