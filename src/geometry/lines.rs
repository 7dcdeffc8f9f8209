//! Straight line segments of the RGB image and their 3D directions.
//!
//! A line segment detector in the manner of LSD (von Gioi et al. 2010), on a half-resolution
//! grey image: pixels are taken in order of falling gradient magnitude, and each seeds a
//! line-support region grown over 8-neighbours whose gradient angle stays within a tolerance
//! of the region's; elongated regions become segments. `imageproc` offers Canny edges and Hough
//! lines but no segment detector; this keeps the regions, which give each segment its pixels.
//! A segment's 3D direction is the principal axis of the back-projected points beside it.

use super::cloud::PointCloud;
use crate::util::hypot_finite;

/// A segment in full-resolution pixel coordinates, with its 3D direction where depth allows.
#[derive(Clone, Debug, PartialEq)]
pub struct LineSegment {
    pub start: [f64; 2],
    pub end: [f64; 2],
    /// Unit direction in camera coordinates, if enough valid depth lies along the segment.
    pub direction: Option<[f64; 3]>,
}

impl LineSegment {
    #[must_use]
    pub fn length(&self) -> f64 {
        (self.end[0] - self.start[0]).hypot(self.end[1] - self.start[1])
    }
}

/// Settings of the detector.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LineConfig {
    /// Smallest gradient magnitude (grey levels per pixel) of a line pixel.
    pub min_gradient: f64,
    /// Angle tolerance of a line-support region, degrees.
    pub angle_tolerance_deg: f64,
    /// Shortest segment kept, full-resolution pixels.
    pub min_length: f64,
    /// Points needed to give a segment a 3D direction.
    pub min_points_3d: usize,
}

impl Default for LineConfig {
    fn default() -> Self {
        Self {
            min_gradient: 8.0,
            angle_tolerance_deg: 22.5,
            min_length: 20.0,
            min_points_3d: 12,
        }
    }
}

/// Detects segments in `rgb` and gives them 3D directions from `cloud` (same size).
#[must_use]
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
pub fn detect(rgb: &image::RgbImage, cloud: &PointCloud, cfg: &LineConfig) -> Vec<LineSegment> {
    let (fw, fh) = (rgb.width() as usize, rgb.height() as usize);
    let (w, h) = (fw / 2, fh / 2);
    if w < 4 || h < 4 {
        return Vec::new();
    }
    // Half-resolution grey image (2x2 means).
    let raw = rgb.as_raw();
    let mut grey = vec![0.0_f32; w * h];
    for v in 0..h {
        for u in 0..w {
            let mut s = 0.0;
            for (du, dv) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let i = ((2 * v + dv) * fw + 2 * u + du) * 3;
                s += 0.299 * f32::from(raw[i])
                    + 0.587 * f32::from(raw[i + 1])
                    + 0.114 * f32::from(raw[i + 2]);
            }
            grey[v * w + u] = s * 0.25;
        }
    }
    // Gradients (2x2 differences, as LSD): magnitude and unit direction (cos, sin of the
    // gradient angle), so that growing a region needs no trigonometry.
    let mut mag = vec![0.0_f32; w * h];
    let mut dir = vec![[0.0_f32; 2]; w * h];
    for v in 0..h - 1 {
        let (r0, r1) = (&grey[v * w..(v + 1) * w], &grey[(v + 1) * w..(v + 2) * w]);
        let (m, d) = (&mut mag[v * w..(v + 1) * w], &mut dir[v * w..(v + 1) * w]);
        for u in 0..w - 1 {
            let (a, b, c, e) = (r0[u], r0[u + 1], r1[u], r1[u + 1]);
            let gx = 0.5 * (b + e - a - c);
            let gy = 0.5 * (c + e - a - b);
            // hypot, correctly rounded: the squares of f32 values are exact in f64.
            let g = (f64::from(gx) * f64::from(gx) + f64::from(gy) * f64::from(gy)).sqrt();
            m[u] = g as f32;
            if g > 0.0 {
                d[u] = [(f64::from(gx) / g) as f32, (f64::from(gy) / g) as f32];
            }
        }
    }
    // Pixels by falling magnitude (a stable counting sort into buckets).
    let max = mag.iter().copied().fold(0.0_f32, f32::max);
    let min_g = cfg.min_gradient as f32;
    if max <= min_g {
        return Vec::new();
    }
    let buckets = 1024;
    let bucket = |m: f32| {
        let b = (((m - min_g) / (max - min_g)) * (buckets - 1) as f32) as usize;
        buckets - 1 - b.min(buckets - 1)
    };
    let mut starts = vec![0_usize; buckets + 1];
    for &m in &mag {
        if m > min_g {
            starts[bucket(m) + 1] += 1;
        }
    }
    for b in 0..buckets {
        starts[b + 1] += starts[b];
    }
    let mut order = vec![0_u32; starts[buckets]];
    for (i, &m) in mag.iter().enumerate() {
        if m > min_g {
            let b = bucket(m);
            order[starts[b]] = i as u32;
            starts[b] += 1;
        }
    }
    // A pixel is free until a region takes it; pixels too weak to be line pixels never are.
    let mut used: Vec<bool> = mag.iter().map(|&m| m <= min_g).collect();
    // angle(q) within `tol` of the region's angle theta: cos(angle - theta) >= cos(tol), with
    // (cos theta, sin theta) the normalised sum of the region's unit gradients.
    let cos_tol = cfg.angle_tolerance_deg.to_radians().cos() as f32;
    let mut segments = Vec::new();
    let mut region: Vec<usize> = Vec::new();
    let offsets = {
        let w = w as isize;
        [-w - 1, -w, -w + 1, -1, 1, w - 1, w, w + 1]
    };
    for seed in order {
        let seed = seed as usize;
        if used[seed] {
            continue;
        }
        region.clear();
        region.push(seed);
        used[seed] = true;
        let [mut sx, mut sy] = dir[seed];
        let mut limit = cos_tol * hypot_finite(sx, sy);
        let mut k = 0;
        while k < region.len() {
            let p = region[k];
            k += 1;
            let (pu, pv) = (p % w, p / w);
            let mut visit = |q: usize| {
                let [cx, cy] = dir[q];
                if used[q] || cx * sx + cy * sy < limit {
                    return;
                }
                used[q] = true;
                region.push(q);
                sx += cx;
                sy += cy;
                limit = cos_tol * hypot_finite(sx, sy);
            };
            if pu >= 1 && pv >= 1 && pu + 1 < w && pv + 1 < h {
                for o in offsets {
                    visit(p.wrapping_add_signed(o));
                }
            } else {
                for dv in -1..=1_isize {
                    for du in -1..=1_isize {
                        let (Some(nu), Some(nv)) =
                            (pu.checked_add_signed(du), pv.checked_add_signed(dv))
                        else {
                            continue;
                        };
                        if nu < w && nv < h && (du, dv) != (0, 0) {
                            visit(nv * w + nu);
                        }
                    }
                }
            }
        }
        if region.len() < 8 {
            continue;
        }
        if let Some(seg) = fit_segment(&region, &mag, w, cfg) {
            segments.push(seg);
        }
    }
    for seg in &mut segments {
        seg.direction = direction_3d(seg, cloud, cfg.min_points_3d);
    }
    segments
}

/// Principal axis of the region's pixels (weighted by gradient magnitude); a segment when the
/// region is long and thin.
fn fit_segment(region: &[usize], mag: &[f32], w: usize, cfg: &LineConfig) -> Option<LineSegment> {
    let (mut sw, mut mx, mut my) = (0.0, 0.0, 0.0);
    for &p in region {
        let m = f64::from(mag[p]);
        sw += m;
        mx += m * (p % w) as f64;
        my += m * (p / w) as f64;
    }
    mx /= sw;
    my /= sw;
    let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
    for &p in region {
        let m = f64::from(mag[p]);
        let (dx, dy) = ((p % w) as f64 - mx, (p / w) as f64 - my);
        cxx += m * dx * dx;
        cxy += m * dx * dy;
        cyy += m * dy * dy;
    }
    let tr = cxx + cyy;
    let det = cxx * cyy - cxy * cxy;
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(1e-9));
    if l1 / l2 < 30.0 {
        return None;
    }
    let (dx, dy) = if cxy.abs() > 1e-12 {
        let (a, b) = (l1 - cyy, cxy);
        let n = a.hypot(b);
        (a / n, b / n)
    } else if cxx >= cyy {
        (1.0, 0.0)
    } else {
        (0.0, 1.0)
    };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &p in region {
        let t = ((p % w) as f64 - mx) * dx + ((p / w) as f64 - my) * dy;
        lo = lo.min(t);
        hi = hi.max(t);
    }
    // Back to full resolution: half-resolution pixel u covers full columns 2u and 2u + 1.
    let full = |t: f64| [2.0 * (mx + t * dx) + 0.5, 2.0 * (my + t * dy) + 0.5];
    let seg = LineSegment {
        start: full(lo),
        end: full(hi),
        direction: None,
    };
    (seg.length() >= cfg.min_length).then_some(seg)
}

/// The 3D direction of a segment: for samples 2 pixels to either side, the principal axis of
/// the back-projected points; the straighter side wins.
// Inlined into its multiversioned caller, so that it is compiled for the caller's
// instruction set too (a call out would run the baseline's code).
#[inline(always)]
#[allow(clippy::inline_always)]
fn direction_3d(seg: &LineSegment, cloud: &PointCloud, min_points: usize) -> Option<[f64; 3]> {
    let (w, h) = (cloud.width as i64, cloud.height as i64);
    let len = seg.length();
    let (dx, dy) = (
        (seg.end[0] - seg.start[0]) / len,
        (seg.end[1] - seg.start[1]) / len,
    );
    let mut best: Option<([f64; 3], f64)> = None;
    for side in [-2.0, 2.0] {
        let mut pts: Vec<[f64; 3]> = Vec::new();
        let steps = len as usize;
        for k in 0..=steps {
            let t = k as f64;
            let u = (seg.start[0] + t * dx - side * dy).round() as i64;
            let v = (seg.start[1] + t * dy + side * dx).round() as i64;
            if u < 0 || v < 0 || u >= w || v >= h {
                continue;
            }
            let p = cloud.points[(v * w + u) as usize];
            if p[2].is_finite() {
                pts.push([f64::from(p[0]), f64::from(p[1]), f64::from(p[2])]);
            }
        }
        if pts.len() < min_points {
            continue;
        }
        let n = pts.len() as f64;
        let mut m = [0.0; 3];
        for p in &pts {
            for a in 0..3 {
                m[a] += p[a] / n;
            }
        }
        let mut c = nalgebra::Matrix3::<f64>::zeros();
        for p in &pts {
            let d = nalgebra::Vector3::new(p[0] - m[0], p[1] - m[1], p[2] - m[2]);
            c += d * d.transpose();
        }
        let eig = nalgebra::SymmetricEigen::new(c);
        let mut idx = [0, 1, 2];
        idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let (l1, l2) = (eig.eigenvalues[idx[0]], eig.eigenvalues[idx[1]].max(1e-12));
        let ratio = l1 / l2;
        if ratio < 100.0 {
            continue;
        }
        let d = eig.eigenvectors.column(idx[0]);
        if best.as_ref().is_none_or(|(_, r)| ratio > *r) {
            best = Some(([d[0], d[1], d[2]], ratio));
        }
    }
    best.map(|(d, _)| d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{DepthMap, Intrinsics};

    #[test]
    fn finds_the_edge_of_a_bright_square() {
        let (w, h) = (160_u32, 120_u32);
        let rgb = image::RgbImage::from_fn(w, h, |x, y| {
            if (40..120).contains(&x) && (30..90).contains(&y) {
                image::Rgb([220, 220, 220])
            } else {
                image::Rgb([30, 30, 30])
            }
        });
        let depth = DepthMap {
            width: w,
            height: h,
            metres: vec![2.0; (w * h) as usize],
        };
        let k = Intrinsics {
            fx: 200.0,
            fy: 200.0,
            cx: 80.0,
            cy: 60.0,
        };
        let cloud = PointCloud::from_depth(&depth, &k);
        let segs = detect(&rgb, &cloud, &LineConfig::default());
        assert!(segs.len() >= 4, "{segs:?}");
        // A horizontal edge of length about 80 with a 3D direction along camera x.
        let top = segs
            .iter()
            .find(|s| (s.start[1] - 30.0).abs() < 3.0 && (s.end[1] - 30.0).abs() < 3.0)
            .expect("top edge");
        assert!(top.length() > 60.0, "{top:?}");
        let d = top.direction.expect("3D direction");
        assert!(d[0].abs() > 0.99, "{d:?}");
    }

    /// The detector before its trigonometry-free region growing, kept as the reference.
    mod reference {
        use super::super::{LineConfig, LineSegment, PointCloud, direction_3d, fit_segment};

        pub(super) fn detect(
            rgb: &image::RgbImage,
            cloud: &PointCloud,
            cfg: &LineConfig,
        ) -> Vec<LineSegment> {
            let (fw, fh) = (rgb.width() as usize, rgb.height() as usize);
            let (w, h) = (fw / 2, fh / 2);
            if w < 4 || h < 4 {
                return Vec::new();
            }
            // Half-resolution grey image (2x2 means).
            let raw = rgb.as_raw();
            let mut grey = vec![0.0_f32; w * h];
            for v in 0..h {
                for u in 0..w {
                    let mut s = 0.0;
                    for (du, dv) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let i = ((2 * v + dv) * fw + 2 * u + du) * 3;
                        s += 0.299 * f32::from(raw[i])
                            + 0.587 * f32::from(raw[i + 1])
                            + 0.114 * f32::from(raw[i + 2]);
                    }
                    grey[v * w + u] = s * 0.25;
                }
            }
            // Gradients (2x2 differences, as LSD).
            let mut mag = vec![0.0_f32; w * h];
            let mut ang = vec![0.0_f32; w * h];
            for v in 0..h - 1 {
                for u in 0..w - 1 {
                    let (a, b, c, d) = (
                        grey[v * w + u],
                        grey[v * w + u + 1],
                        grey[(v + 1) * w + u],
                        grey[(v + 1) * w + u + 1],
                    );
                    let gx = 0.5 * (b + d - a - c);
                    let gy = 0.5 * (c + d - a - b);
                    mag[v * w + u] = gx.hypot(gy);
                    ang[v * w + u] = gy.atan2(gx);
                }
            }
            // Pixels by falling magnitude (bucket sort).
            let max = mag.iter().copied().fold(0.0_f32, f32::max);
            let min_g = cfg.min_gradient as f32;
            if max <= min_g {
                return Vec::new();
            }
            let buckets = 1024;
            let mut order: Vec<Vec<u32>> = vec![Vec::new(); buckets];
            for (i, &m) in mag.iter().enumerate() {
                if m > min_g {
                    let b = (((m - min_g) / (max - min_g)) * (buckets - 1) as f32) as usize;
                    order[buckets - 1 - b.min(buckets - 1)].push(i as u32);
                }
            }
            let tol = cfg.angle_tolerance_deg.to_radians() as f32;
            let mut used = vec![false; w * h];
            let mut segments = Vec::new();
            let mut region: Vec<usize> = Vec::new();
            let angle_diff = |a: f32, b: f32| {
                let mut d = (a - b).abs();
                if d > std::f32::consts::PI {
                    d = std::f32::consts::TAU - d;
                }
                d
            };
            for seed in order.into_iter().flatten() {
                let seed = seed as usize;
                if used[seed] {
                    continue;
                }
                region.clear();
                region.push(seed);
                used[seed] = true;
                let (mut sx, mut sy) = (ang[seed].cos(), ang[seed].sin());
                let mut theta = ang[seed];
                let mut k = 0;
                while k < region.len() {
                    let p = region[k];
                    k += 1;
                    let (pu, pv) = ((p % w) as i64, (p / w) as i64);
                    for dv in -1..=1_i64 {
                        for du in -1..=1_i64 {
                            let (nu, nv) = (pu + du, pv + dv);
                            if nu < 0 || nv < 0 || nu >= w as i64 || nv >= h as i64 {
                                continue;
                            }
                            let q = nv as usize * w + nu as usize;
                            if used[q] || mag[q] <= min_g || angle_diff(ang[q], theta) > tol {
                                continue;
                            }
                            used[q] = true;
                            region.push(q);
                            sx += ang[q].cos();
                            sy += ang[q].sin();
                            theta = sy.atan2(sx);
                        }
                    }
                }
                if region.len() < 8 {
                    continue;
                }
                if let Some(seg) = fit_segment(&region, &mag, w, cfg) {
                    segments.push(seg);
                }
            }
            for seg in &mut segments {
                seg.direction = direction_3d(seg, cloud, cfg.min_points_3d);
            }
            segments
        }
    }

    /// Segments of `detect` and of the reference on a frame: the count in each and how many of
    /// the new ones have a reference segment with both ends within a pixel and the same
    /// 3D direction (or none in both).
    fn compare(f: &crate::frame::Frame) -> (usize, usize, usize) {
        let cloud = PointCloud::from_depth(&f.depth, &f.intrinsics);
        let cfg = LineConfig::default();
        let new = detect(&f.rgb, &cloud, &cfg);
        let old = reference::detect(&f.rgb, &cloud, &cfg);
        let close = |a: &[f64; 2], b: &[f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) < 1.0;
        let same_dir = |a: Option<[f64; 3]>, b: Option<[f64; 3]>| match (a, b) {
            (Some(a), Some(b)) => (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).abs() > 0.9999,
            (None, None) => true,
            _ => false,
        };
        let matched = new
            .iter()
            .filter(|s| {
                old.iter().any(|o| {
                    close(&s.start, &o.start)
                        && close(&s.end, &o.end)
                        && same_dir(s.direction, o.direction)
                })
            })
            .count();
        (new.len(), old.len(), matched)
    }

    #[test]
    fn agrees_with_the_reference_detector_on_generated_and_real_frames() {
        let mut frames =
            vec![crate::synth::generate(1, 3, &crate::synth::SynthConfig::default()).frame];
        let shared = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/nyuv2");
        if shared.join("README.md").is_file() {
            let ds = crate::open_dataset(&shared).unwrap();
            frames.push(ds.load(0).unwrap());
            frames.push(ds.load(1).unwrap());
        } else {
            assert!(
                std::env::var_os("CI").is_none(),
                "needs the NYUv2 samples at {}; CI is set, so this is a failure",
                shared.display()
            );
            eprintln!(
                "real frames SKIPPED: no NYUv2 samples at {}",
                shared.display()
            );
        }
        for f in &frames {
            let (new, old, matched) = compare(f);
            println!(
                "{}: {new} segments, reference {old}, {matched} matched",
                f.source.name
            );
            assert!(new > 20, "{new}");
            assert!(new.abs_diff(old) * 100 <= old, "{new} against {old}");
            assert!(matched * 100 >= 99 * new, "{matched} of {new}");
        }
    }
}
