//! Geometric evidence for the structure classes (floor, wall, ceiling), read from the aligned
//! room rather than from colour, so that it holds on real frames as on generated ones: how
//! much of a region lies on the floor plane, how much near the highest surfaces the frame
//! sees, and whether a region's plane is at the room's boundary (nothing of the room lies
//! behind a wall) or stands in front of it.

use crate::geometry::RoomExtent;
use crate::regions::Region;

/// A point within this height of the floor plane lies on it, metres: the Kinect v1's depth
/// noise at 4 m (about 4.5 cm, Khoshelham and Elberink 2012) plus the alignment's error.
pub const FLOOR_TOLERANCE: f64 = 0.10;

/// A point within this height of the room's top (the frame's 99.5th percentile of heights)
/// lies near the ceiling, metres.
pub const CEILING_TOLERANCE: f64 = 0.20;

/// Points more than this beyond a region's plane lie behind it, metres (more than a
/// picture frame or a skirting board stands out of a wall, and twice the depth noise).
pub const BEYOND_MARGIN: f64 = 0.15;

/// A point is at the room's boundary where at most this share of the frame's points lies
/// beyond it ([`BEYOND_MARGIN`]) along x or along z: the middle of the wall ramp on
/// `beyond_plane_share` in [`StructureGate::new`].
pub const BOUNDARY_BEYOND: f64 = 0.05;

/// The names of [`structure_features`], in order.
pub const STRUCTURE_FEATURE_NAMES: [&str; 5] = [
    "floor_plane_share",
    "ceiling_share",
    "beyond_plane_share",
    "plane_thickness",
    "boundary_share",
];

/// At most this many of a region's points are read.
const MAX_POINTS: usize = 2000;

/// The structure evidence of a region:
/// - the share of its points on the floor plane ([`FLOOR_TOLERANCE`]);
/// - the share of its points near the room's top ([`CEILING_TOLERANCE`]);
/// - along the wall axis (x or z) on which the region is thinnest, the share of the frame's
///   points that lie beyond the region's plane ([`BEYOND_MARGIN`]): about 0 for a wall;
/// - the region's thickness along that axis (10th to 90th percentile), metres;
/// - the share of its points, each on its own, at the room's boundary ([`BOUNDARY_BEYOND`]
///   along x or z): about 1 for a wall, and for two walls meeting in a corner read as one
///   region (instances derived from class labels), which the plane of the thinnest axis
///   misses.
///
/// All NaN for a region without depth.
#[must_use]
pub fn structure_features(r: &Region, room: &RoomExtent) -> [f64; 5] {
    if r.points.is_empty() || room.is_empty() {
        return [f64::NAN; 5];
    }
    let step = (r.points.len() / MAX_POINTS).max(1);
    let points: Vec<[f32; 3]> = r.points.iter().step_by(step).copied().collect();
    let n = points.len() as f64;
    let on_floor = points
        .iter()
        .filter(|p| f64::from(p[1]).abs() < FLOOR_TOLERANCE)
        .count() as f64
        / n;
    let top = room.quantile(1, 0.995);
    let near_top = points
        .iter()
        .filter(|p| f64::from(p[1]) > top - CEILING_TOLERANCE)
        .count() as f64
        / n;
    // The wall axis: the one of x and z along which the region is thinnest.
    let spread = |axis: usize| -> (f64, f64) {
        let mut v: Vec<f32> = points.iter().map(|p| p[axis]).collect();
        v.sort_unstable_by(f32::total_cmp);
        let at = |q: f64| f64::from(v[((v.len() - 1) as f64 * q).round() as usize]);
        (at(0.9) - at(0.1), at(0.5))
    };
    let (thick_x, median_x) = spread(0);
    let (thick_z, median_z) = spread(2);
    let (axis, thickness, plane) = if thick_x <= thick_z {
        (0, thick_x, median_x)
    } else {
        (2, thick_z, median_z)
    };
    let beyond = room.share_beyond(axis, plane, BEYOND_MARGIN);
    let at_boundary = points
        .iter()
        .filter(|p| {
            [0, 2]
                .iter()
                .any(|&a| room.share_beyond(a, f64::from(p[a]), BEYOND_MARGIN) <= BOUNDARY_BEYOND)
        })
        .count() as f64
        / n;
    [on_floor, near_top, beyond, thickness, at_boundary]
}

/// A ramp from 0 at `lo` to 1 at `hi` (smoothstep); NaN stays NaN.
fn ramp(v: f64, lo: f64, hi: f64) -> f64 {
    let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
    if v.is_nan() {
        f64::NAN
    } else {
        t * t * (3.0 - 2.0 * t)
    }
}

/// The geometric first stage of P_C: how strongly a region's geometry says floor, wall or
/// ceiling, each in [0, 1] with their sum at most 1, or `None` where the region has no depth.
/// The thresholds are physical: a floor lies on the floor plane and faces up; a ceiling is
/// the highest surface, faces down and hangs above head height; a wall is a large (over 1 to
/// 2 m) vertical plane that nothing of the room lies behind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StructureGate {
    pub floor: f64,
    pub wall: f64,
    pub ceiling: f64,
    /// How far geometry leaves the wall to the classifier where it does not assert one: a
    /// plane at the room's boundary smaller than a wall must be (a piece of wall between
    /// furniture, or what hangs on a wall). The classifier's own P_C(wall) keeps this share
    /// within the mass that [`Self::apply`] gives the classes other than structure.
    pub wall_possible: f64,
}

/// The inputs of [`StructureGate::new`], read from a region's features by name.
#[derive(Clone, Copy, Debug)]
pub struct GateInputs {
    pub bottom: f64,
    pub top: f64,
    pub size_x: f64,
    pub size_z: f64,
    pub normal_up: f64,
    /// The mean normal's length across the floor plane.
    pub normal_across: f64,
    pub structure: [f64; 5],
}

impl StructureGate {
    #[must_use]
    pub fn new(g: &GateInputs) -> Option<Self> {
        let [on_floor, near_top, beyond, thickness, boundary] = g.structure;
        if [
            on_floor, near_top, beyond, thickness, boundary, g.bottom, g.top,
        ]
        .iter()
        .any(|v| !v.is_finite())
        {
            return None;
        }
        // Facing up, down or across: the region's mean normal, not the share of its pixels
        // whose own normal is within a tolerance, which depth noise lowers (far floors of
        // generated rooms; every real frame, where `domain-gap` finds the shares of
        // horizontal and vertical normals well below the generated ones).
        let facing_up = ramp(g.normal_up, 0.6, 0.85);
        let facing_down = ramp(-g.normal_up, 0.6, 0.85);
        let vertical = ramp(g.normal_across, 0.6, 0.85) * (1.0 - ramp(g.normal_up.abs(), 0.3, 0.5));
        let floor = ramp(on_floor, 0.5, 0.8) * facing_up * (1.0 - ramp(g.top, 0.3, 0.6));
        let ceiling = ramp(near_top, 0.5, 0.8) * facing_down * ramp(g.bottom, 1.6, 2.0);
        // Walls are larger than what hangs on them (pictures, whiteboards, most windows).
        let extent = (g.top - g.bottom).max(g.size_x.max(g.size_z));
        // One plane at the boundary, or, point by point, a boundary whose mean normal lies
        // within 6-15 degrees of horizontal (two walls in a corner, whose mean normal is
        // short; not a shelf at the boundary, whose boards tilt it up).
        let one_plane =
            vertical * (1.0 - ramp(beyond, 0.02, 0.08)) * (1.0 - ramp(thickness, 0.15, 0.35));
        let boundary = ramp(boundary, 0.6, 0.9) * (1.0 - ramp(g.normal_up.abs(), 0.1, 0.25));
        let in_boundary_plane = one_plane.max(boundary);
        let large = ramp(extent, 1.0, 2.0);
        let wall = in_boundary_plane * large;
        let sum = floor + wall + ceiling;
        let scale = if sum > 1.0 { 1.0 / sum } else { 1.0 };
        Some(Self {
            floor: floor * scale,
            wall: wall * scale,
            ceiling: ceiling * scale,
            wall_possible: in_boundary_plane * (1.0 - large) * (1.0 - floor) * (1.0 - ceiling),
        })
    }

    /// P_C with this gate: `floor` and `ceiling` of the mass go to those classes, `wall` to
    /// the wall and the classes that lie in a wall's plane (`in_wall_plane`: doors,
    /// curtains, whiteboards, which geometry cannot tell from the wall around them), shared
    /// as the classifier's P_C `p` shares it among them; the rest goes to the classifier's
    /// P_C over the classes other than floor, wall and ceiling, renormalised (a region that
    /// geometry does not call structure is not called structure by its colour either), but
    /// for the share [`Self::wall_possible`] of P_C(wall).
    /// `structure_ids` are the 0-based indices of floor, wall and ceiling in `p`.
    #[must_use]
    pub fn apply(
        &self,
        p: &[f64],
        structure_ids: [usize; 3],
        in_wall_plane: &[usize],
        floor_p: f64,
    ) -> Vec<f64> {
        let [fi, wi, ci] = structure_ids;
        let possible = self.wall_possible.clamp(0.0, 1.0);
        let kept = |i: usize, v: f64| {
            if i == wi {
                v * possible
            } else if i == fi || i == ci {
                0.0
            } else {
                v
            }
        };
        let rest: f64 = p.iter().enumerate().map(|(i, &v)| kept(i, v)).sum();
        let objects = (1.0 - self.floor - self.wall - self.ceiling).max(0.0);
        let mut out: Vec<f64> = p
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                if rest <= 0.0 {
                    0.0
                } else {
                    objects * kept(i, v) / rest
                }
            })
            .collect();
        for (i, g) in [(fi, self.floor), (ci, self.ceiling)] {
            if let Some(v) = out.get_mut(i) {
                *v = g;
            }
        }
        // The wall's mass: to the wall alone where the classifier gives the others nothing.
        let plane: Vec<usize> = in_wall_plane
            .iter()
            .copied()
            .filter(|&i| ![fi, wi, ci].contains(&i) && i < p.len())
            .chain(std::iter::once(wi))
            .collect();
        let in_plane: f64 = plane.iter().filter_map(|&i| p.get(i)).sum();
        for &i in &plane {
            let share = if in_plane > 0.0 {
                p.get(i).copied().unwrap_or(0.0) / in_plane
            } else if i == wi {
                1.0
            } else {
                0.0
            };
            if let Some(v) = out.get_mut(i) {
                *v += self.wall * share;
            }
        }
        for v in &mut out {
            *v = v.max(floor_p);
        }
        let s: f64 = out.iter().sum();
        out.iter().map(|v| v / s).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs() -> GateInputs {
        GateInputs {
            bottom: 0.0,
            top: 0.02,
            size_x: 3.0,
            size_z: 2.0,
            normal_up: 0.95,
            normal_across: 0.05,
            structure: [0.95, 0.0, 0.3, 2.0, 0.2],
        }
    }

    #[test]
    fn a_region_on_the_floor_plane_is_floor_and_never_a_bed() {
        let g = StructureGate::new(&inputs()).expect("gate");
        assert!(g.floor > 0.99 && g.wall < 0.01 && g.ceiling < 0.01, "{g:?}");
        // The classifier says bed (index 3); the gate gives the floor (index 1) the mass.
        let mut p = vec![0.01; 35];
        p[3] = 0.66;
        let q = g.apply(&p, [1, 0, 17], &[], 1e-4);
        assert!(q[1] > 0.95 && q[3] < 0.02, "{:?}", &q[..5]);
        assert!((q.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_large_vertical_plane_at_the_boundary_is_a_wall_and_one_in_front_of_it_is_not() {
        let wall = GateInputs {
            bottom: 0.3,
            top: 2.4,
            size_x: 0.05,
            size_z: 3.0,
            normal_up: 0.0,
            normal_across: 0.95,
            structure: [0.0, 0.1, 0.0, 0.04, 0.95],
        };
        let g = StructureGate::new(&wall).expect("gate");
        assert!(g.wall > 0.99, "{g:?}");
        // The same plane with a fifth of the room behind it: a bookshelf's front, not a wall.
        let shelf = GateInputs {
            structure: [0.0, 0.1, 0.2, 0.04, 0.0],
            ..wall
        };
        let g = StructureGate::new(&shelf).expect("gate");
        assert!(g.wall < 0.01, "{g:?}");
        let mut p = vec![0.01; 35];
        p[0] = 0.5;
        let q = g.apply(&p, [1, 0, 17], &[], 1e-4);
        assert!(q[0] < 0.01, "{:?}", &q[..3]);
    }

    /// Two walls meeting in a corner, read as one region (derived instances): thick along
    /// both axes, a short mean normal, but every point at the room's boundary.
    #[test]
    fn two_walls_in_a_corner_read_as_one_region_are_a_wall() {
        let corner = GateInputs {
            bottom: 0.1,
            top: 2.4,
            size_x: 2.0,
            size_z: 3.0,
            normal_up: 0.0,
            normal_across: 0.7,
            structure: [0.0, 0.1, 0.4, 1.2, 0.95],
        };
        let g = StructureGate::new(&corner).expect("gate");
        assert!(g.wall > 0.99, "{g:?}");
        // The same shape with the room behind most of it: furniture, not a wall.
        let cabinet = GateInputs {
            structure: [0.0, 0.1, 0.4, 1.2, 0.3],
            ..corner
        };
        assert!(StructureGate::new(&cabinet).expect("gate").wall < 0.01);
        // At the boundary, but its shelves' boards tilt the mean normal up: not a wall.
        let shelves = GateInputs {
            normal_up: 0.3,
            ..corner
        };
        assert!(StructureGate::new(&shelves).expect("gate").wall < 0.01);
    }

    /// The wall's mass goes to the classes in a wall's plane as the classifier shares it
    /// among them: a door in the wall stays a door, a wall the classifier calls a bed stays
    /// a wall.
    #[test]
    fn a_door_in_the_wall_plane_is_a_door_and_a_bed_there_is_a_wall() {
        let g = StructureGate {
            floor: 0.0,
            wall: 1.0,
            ceiling: 0.0,
            wall_possible: 0.0,
        };
        let (wall, door, bed) = (0, 7, 3);
        let mut p = vec![0.01; 35];
        p[door] = 0.6;
        p[wall] = 0.1;
        let q = g.apply(&p, [1, wall, 17], &[door], 1e-4);
        assert!(
            q[door] > 0.8 && q[wall] > 0.1 && q[bed] < 0.01,
            "{:?}",
            &q[..8]
        );
        assert!((q.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        let mut p = vec![0.01; 35];
        p[bed] = 0.6;
        p[wall] = 0.05;
        let q = g.apply(&p, [1, wall, 17], &[door], 1e-4);
        assert!(q[wall] > 0.5 && q[bed] < 0.01, "{:?}", &q[..8]);
        // With nothing for the wall-plane classes, all of it to the wall.
        let p = vec![0.0; 35];
        let q = g.apply(&p, [1, wall, 17], &[door], 1e-4);
        assert!(q[wall] > 0.99, "{:?}", &q[..8]);
    }

    #[test]
    fn a_high_downward_plane_is_the_ceiling_and_without_depth_there_is_no_gate() {
        let ceiling = GateInputs {
            bottom: 2.5,
            top: 2.7,
            normal_up: -0.9,
            normal_across: 0.1,
            structure: [0.0, 0.9, 0.0, 1.5, 0.5],
            ..inputs()
        };
        let g = StructureGate::new(&ceiling).expect("gate");
        assert!(g.ceiling > 0.99, "{g:?}");
        let none = GateInputs {
            bottom: f64::NAN,
            ..inputs()
        };
        assert!(StructureGate::new(&none).is_none());
    }
}
