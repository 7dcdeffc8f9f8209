//! Surface normals for every valid pixel, from box-averaged neighbourhoods (integral images of
//! the valid points), with one-sided differences where a depth edge cuts a neighbourhood, and
//! oriented towards the camera.

use super::cloud::PointCloud;

/// Integral images of x, y, z and the count of valid points.
struct Integral {
    w: usize,
    sums: Vec<[f64; 4]>,
}

impl Integral {
    fn new(cloud: &PointCloud) -> Self {
        let (w, h) = (cloud.width as usize, cloud.height as usize);
        let mut sums = vec![[0.0; 4]; (w + 1) * (h + 1)];
        for v in 0..h {
            let mut row = [0.0; 4];
            for u in 0..w {
                let p = cloud.points[v * w + u];
                if p[2].is_finite() {
                    row[0] += f64::from(p[0]);
                    row[1] += f64::from(p[1]);
                    row[2] += f64::from(p[2]);
                    row[3] += 1.0;
                }
                let above = sums[v * (w + 1) + u + 1];
                sums[(v + 1) * (w + 1) + u + 1] = [
                    above[0] + row[0],
                    above[1] + row[1],
                    above[2] + row[2],
                    above[3] + row[3],
                ];
            }
        }
        Self { w, sums }
    }

    /// Mean of the valid points in columns u0..u1, rows v0..v1 (exclusive ends), with count.
    fn mean(&self, u0: usize, v0: usize, u1: usize, v1: usize) -> Option<([f64; 3], f64)> {
        let s = |u: usize, v: usize| self.sums[v * (self.w + 1) + u];
        let (a, b, c, d) = (s(u1, v1), s(u0, v1), s(u1, v0), s(u0, v0));
        let n = a[3] - b[3] - c[3] + d[3];
        if n < 1.0 {
            return None;
        }
        Some((
            [
                (a[0] - b[0] - c[0] + d[0]) / n,
                (a[1] - b[1] - c[1] + d[1]) / n,
                (a[2] - b[2] - c[2] + d[2]) / n,
            ],
            n,
        ))
    }
}

/// Normal per pixel (row-major, unit length, pointing towards the camera); NaN where the
/// neighbourhood has too few points.
#[derive(Clone, Debug)]
pub struct Normals {
    pub width: u32,
    pub height: u32,
    pub normals: Vec<[f32; 3]>,
}

/// Estimates normals. `radius` is the half size of the averaging window in pixels;
/// `edge_threshold` the relative depth jump (share of depth) that marks a depth edge.
#[must_use]
pub fn estimate(cloud: &PointCloud, radius: usize, edge_threshold: f64) -> Normals {
    let (w, h) = (cloud.width as usize, cloud.height as usize);
    let mut normals = vec![[f32::NAN; 3]; w * h];
    if w < 2 * radius + 3 || h < 2 * radius + 3 {
        return Normals {
            width: cloud.width,
            height: cloud.height,
            normals,
        };
    }
    let integral = Integral::new(cloud);
    let r = radius;
    let s = (r / 2).max(1);
    let min_count = ((2 * s + 1) * (2 * s + 1)) as f64 * 0.5;
    // Smoothed point around each pixel: the mean of a (2s+1)^2 box, NaN where the box holds
    // too few points. Computed once per pixel: each normal reads five of them.
    let mut smoothed = vec![[f64::NAN; 3]; w * h];
    for v in 0..h {
        let (v0, v1) = (v.saturating_sub(s), (v + s + 1).min(h));
        for u in 0..w {
            if let Some((m, n)) = integral.mean(u.saturating_sub(s), v0, (u + s + 1).min(w), v1)
                && n >= min_count
            {
                smoothed[v * w + u] = m;
            }
        }
    }
    let smooth = |u: usize, v: usize| -> Option<[f64; 3]> {
        let m = smoothed[v * w + u];
        m[0].is_finite().then_some(m)
    };
    let near = |a: &[f64; 3], b: &[f64; 3]| (a[2] - b[2]).abs() <= edge_threshold * a[2].max(b[2]);
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    for v in r..h - r {
        for u in r..w - r {
            if !cloud.valid(v * w + u) {
                continue;
            }
            let Some(c) = smooth(u, v) else {
                continue;
            };
            // Tangent along one image axis: central difference, or one-sided across an edge.
            let tangent = |a: Option<[f64; 3]>, b: Option<[f64; 3]>| -> Option<[f64; 3]> {
                let a = a.filter(|p| near(p, &c));
                let b = b.filter(|p| near(p, &c));
                match (a, b) {
                    (Some(a), Some(b)) => Some(sub(b, a)),
                    (Some(a), None) => Some(sub(c, a)),
                    (None, Some(b)) => Some(sub(b, c)),
                    (None, None) => None,
                }
            };
            let Some(tu) = tangent(smooth(u - r, v), smooth(u + r, v)) else {
                continue;
            };
            let Some(tv) = tangent(smooth(u, v - r), smooth(u, v + r)) else {
                continue;
            };
            // n = tv x tu points towards the camera for a surface facing it.
            let n = [
                tv[1] * tu[2] - tv[2] * tu[1],
                tv[2] * tu[0] - tv[0] * tu[2],
                tv[0] * tu[1] - tv[1] * tu[0],
            ];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if len.is_nan() || len <= 1e-12 {
                continue;
            }
            let mut n = [n[0] / len, n[1] / len, n[2] / len];
            if n[0] * c[0] + n[1] * c[1] + n[2] * c[2] > 0.0 {
                n = [-n[0], -n[1], -n[2]];
            }
            normals[v * w + u] = [n[0] as f32, n[1] as f32, n[2] as f32];
        }
    }
    Normals {
        width: cloud.width,
        height: cloud.height,
        normals,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{DepthMap, Intrinsics};

    /// Depth of the plane n . p = d seen by a camera with intrinsics k.
    fn plane_depth(w: u32, h: u32, k: &Intrinsics, n: [f64; 3], d: f64) -> DepthMap {
        let mut metres = Vec::new();
        for v in 0..h {
            for u in 0..w {
                let ray = [
                    (f64::from(u) - k.cx) / k.fx,
                    (f64::from(v) - k.cy) / k.fy,
                    1.0,
                ];
                let t = d / (n[0] * ray[0] + n[1] * ray[1] + n[2] * ray[2]);
                metres.push(t as f32);
            }
        }
        DepthMap {
            width: w,
            height: h,
            metres,
        }
    }

    #[test]
    fn a_plane_gets_its_normal_facing_the_camera_even_at_an_edge() {
        let k = Intrinsics {
            fx: 500.0,
            fy: 500.0,
            cx: 40.0,
            cy: 30.0,
        };
        let n = [0.0, -0.6, -0.8];
        let mut depth = plane_depth(80, 60, &k, n, -2.0);
        // A nearer box in the left quarter makes a depth edge.
        for v in 0..60 {
            for u in 0..20 {
                depth.metres[v * 80 + u] = 0.8;
            }
        }
        depth.metres[30 * 80 + 50] = f32::NAN;
        let cloud = PointCloud::from_depth(&depth, &k);
        let normals = estimate(&cloud, 3, 0.05);
        for (u, v) in [(40_usize, 30_usize), (22, 30), (60, 10), (51, 30)] {
            let e = normals.normals[v * 80 + u];
            let dot = f64::from(e[0]) * n[0] + f64::from(e[1]) * n[1] + f64::from(e[2]) * n[2];
            assert!(dot > 0.9999, "pixel ({u}, {v}): {e:?}");
        }
        assert!(
            normals.normals[30 * 80 + 50][0].is_nan(),
            "missing depth has no normal"
        );
        // The box front faces the camera.
        let e = normals.normals[30 * 80 + 10];
        assert!(e[2] < -0.999, "{e:?}");
    }
}
