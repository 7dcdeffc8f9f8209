//! The room a frame sees, in room coordinates: where its points lie along the two wall axes
//! and up, so that later stages can tell a surface at the room's boundary (a wall) from one
//! standing in front of it, and the highest surfaces (the ceiling) from the rest.

use super::{Alignment, PointCloud};

/// Every `SAMPLE_STEP`-th valid point of the cloud is kept (about 20,000 of a 640x480 frame
/// with full depth): enough for shares of a percent.
const SAMPLE_STEP: usize = 15;

/// Sorted samples of the frame's points along the room's axes, and the camera's position.
#[derive(Clone, Debug, Default)]
pub struct RoomExtent {
    /// Room-coordinate x, y (height above the floor) and z of the sampled points, each sorted
    /// ascending.
    pub sorted: [Vec<f32>; 3],
    /// The camera in room coordinates.
    pub camera: [f64; 3],
}

impl RoomExtent {
    /// The sampled points of `cloud` (camera coordinates) in the room coordinates of
    /// `alignment`.
    #[must_use]
    // Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
    #[multiversion::multiversion(targets(
        "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
    ))]
    pub fn new(cloud: &PointCloud, alignment: &Alignment) -> RoomExtent {
        let mut sorted: [Vec<f32>; 3] = Default::default();
        for p in cloud
            .points
            .iter()
            .filter(|p| p[2].is_finite())
            .step_by(SAMPLE_STEP)
        {
            let q = alignment.to_room([f64::from(p[0]), f64::from(p[1]), f64::from(p[2])]);
            for (axis, v) in sorted.iter_mut().zip(q) {
                axis.push(v as f32);
            }
        }
        for axis in &mut sorted {
            axis.sort_unstable_by(f32::total_cmp);
        }
        RoomExtent {
            sorted,
            camera: alignment.to_room([0.0, 0.0, 0.0]),
        }
    }

    /// Whether the frame has points at all.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.sorted[0].is_empty()
    }

    /// The share of the frame's points whose coordinate along `axis` (0 = x, 1 = up, 2 = z)
    /// lies beyond `value + margin` on the far side from the camera, in [0, 1]; NaN without
    /// points.
    #[must_use]
    pub fn share_beyond(&self, axis: usize, value: f64, margin: f64) -> f64 {
        let Some(v) = self.sorted.get(axis).filter(|v| !v.is_empty()) else {
            return f64::NAN;
        };
        let n = v.len() as f64;
        if value >= self.camera[axis] {
            let edge = (value + margin) as f32;
            (v.len() - v.partition_point(|&x| x <= edge)) as f64 / n
        } else {
            let edge = (value - margin) as f32;
            v.partition_point(|&x| x < edge) as f64 / n
        }
    }

    /// The `q`-quantile (0..1) of the points' coordinate along `axis`; NaN without points.
    #[must_use]
    pub fn quantile(&self, axis: usize, q: f64) -> f64 {
        let Some(v) = self.sorted.get(axis).filter(|v| !v.is_empty()) else {
            return f64::NAN;
        };
        let i = ((v.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
        f64::from(v[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn extent(xs: &[f32]) -> RoomExtent {
        RoomExtent {
            sorted: [xs.to_vec(), xs.to_vec(), xs.to_vec()],
            camera: [0.0, 0.0, 0.0],
        }
    }

    #[test]
    fn share_beyond_counts_the_far_side_from_the_camera() {
        let e = extent(&[-3.0, -2.0, -1.0, 0.5, 1.0, 2.0, 3.0, 4.0]);
        // A plane at x = 2 ahead of the camera: 3 and 4 lie beyond it.
        assert!((e.share_beyond(0, 2.0, 0.1) - 2.0 / 8.0).abs() < 1e-9);
        // A plane at x = -2 behind the camera: only -3 lies beyond it.
        assert!((e.share_beyond(0, -2.0, 0.1) - 1.0 / 8.0).abs() < 1e-9);
        // The outermost point is beyond no plane through it.
        assert_eq!(e.share_beyond(0, 4.0, 0.1), 0.0);
        assert!(extent(&[]).share_beyond(0, 1.0, 0.1).is_nan());
    }

    #[test]
    fn quantiles_come_from_the_sorted_points() {
        let e = extent(&[0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(e.quantile(1, 0.0), 0.0);
        assert_eq!(e.quantile(1, 0.5), 2.0);
        assert_eq!(e.quantile(1, 1.0), 4.0);
    }
}
