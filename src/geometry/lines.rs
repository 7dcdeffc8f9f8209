//! Straight line segments of the RGB image and their 3D directions.
//!
//! A line segment detector in the manner of LSD (von Gioi et al. 2010), on a half-resolution
//! grey image: pixels are taken in order of falling gradient magnitude, and each seeds a
//! line-support region grown over 8-neighbours whose gradient angle stays within a tolerance
//! of the region's; elongated regions become segments. `imageproc` offers Canny edges and Hough
//! lines but no segment detector; this keeps the regions, which give each segment its pixels.
//! A segment's 3D direction is the principal axis of the back-projected points beside it.

use super::cloud::PointCloud;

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
}
