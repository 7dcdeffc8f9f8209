//! Back-projection of depth to 3D points.

use crate::frame::{DepthMap, Intrinsics};

/// A point per pixel (row-major), NaN where depth is missing. Coordinates are in metres.
#[derive(Clone, Debug)]
pub struct PointCloud {
    pub width: u32,
    pub height: u32,
    pub points: Vec<[f32; 3]>,
}

impl PointCloud {
    /// Back-projects depth in camera coordinates (x right, y down, z forward) with the frame's
    /// intrinsics, which already account for its crop: pixel (u, v) has its centre at 0-based
    /// (u, v). Missing depth stays missing (NaN).
    #[must_use]
    // Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
    #[multiversion::multiversion(targets(
        "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
    ))]
    pub fn from_depth(depth: &DepthMap, k: &Intrinsics) -> PointCloud {
        let (w, h) = (depth.width as usize, depth.height as usize);
        let (ifx, ify) = (1.0 / k.fx, 1.0 / k.fy);
        // x / z of each column, once per column (the same f64 product, rounded to f32).
        let xs: Vec<f32> = (0..w).map(|u| ((u as f64 - k.cx) * ifx) as f32).collect();
        // Written in place by plain loops in this function's body, so that all of it is
        // compiled for the chosen instruction set (no call out to generic code).
        let rows = depth.metres.len() / w.max(1);
        let mut points = vec![[0.0_f32; 3]; w * h.min(rows)];
        for (v, (out, row)) in points
            .chunks_exact_mut(w.max(1))
            .zip(depth.metres.chunks_exact(w.max(1)))
            .enumerate()
        {
            let yk = ((v as f64 - k.cy) * ify) as f32;
            // A select, not a branch, so that the loop vectorises.
            for ((p, &z), &xk) in out.iter_mut().zip(row).zip(&xs) {
                *p = if z.is_finite() && z > 0.0 {
                    [xk * z, yk * z, z]
                } else {
                    [f32::NAN; 3]
                };
            }
        }
        PointCloud {
            width: depth.width,
            height: depth.height,
            points,
        }
    }

    /// Whether point `i` exists.
    #[must_use]
    pub fn valid(&self, i: usize) -> bool {
        self.points.get(i).is_some_and(|p| p[2].is_finite())
    }

    /// The cloud rotated by `rotation` (rows: the new axes in old coordinates) and shifted by
    /// `offset` along the new axes: `p' = R p + offset`.
    #[must_use]
    pub fn transformed(&self, rotation: &nalgebra::Matrix3<f64>, offset: [f64; 3]) -> Self {
        let r = rotation.cast::<f32>();
        let o = [offset[0] as f32, offset[1] as f32, offset[2] as f32];
        let points = self
            .points
            .iter()
            .map(|p| {
                if p[2].is_finite() {
                    let v = r * nalgebra::Vector3::new(p[0], p[1], p[2]);
                    [v.x + o[0], v.y + o[1], v.z + o[2]]
                } else {
                    [f32::NAN; 3]
                }
            })
            .collect();
        Self {
            width: self.width,
            height: self.height,
            points,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn back_projects_pixel_centres_and_keeps_missing_missing() {
        let k = Intrinsics {
            fx: 500.0,
            fy: 400.0,
            cx: 1.0,
            cy: 0.0,
        };
        let depth = DepthMap {
            width: 3,
            height: 2,
            metres: vec![2.0, f32::NAN, 1.0, 0.0, 4.0, -1.0],
        };
        let c = PointCloud::from_depth(&depth, &k);
        assert_eq!(c.points[0], [-2.0 / 500.0, 0.0, 2.0]);
        assert!(!c.valid(1) && !c.valid(3) && !c.valid(5));
        assert_eq!(c.points[2], [1.0 / 500.0, 0.0, 1.0]);
        assert_eq!(c.points[4], [0.0, 4.0 / 400.0, 4.0]);
    }
}
