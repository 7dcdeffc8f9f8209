//! Pieces of one room surface joined into one instance. Instances derived from labels
//! (connected components per class, [`crate::frame::instances`]) split a floor that a table
//! divides into two floors, a wall behind a cabinet into two walls. Where the aligned room is
//! known, the pieces of the floor that lie on the floor plane, of a wall that lie on one
//! vertical plane, and of the ceiling at one height are one surface: the room's layout, as the
//! paper's structure layer has one floor (NOTES: structure classes; Algorithm 1).

/// Which room surface a class is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    /// On the floor plane (height 0 in room coordinates).
    Floor,
    /// A vertical plane.
    Wall,
    /// A horizontal plane above the floor.
    Ceiling,
}

impl Surface {
    /// The surface of a working class name (`floor`, `wall`, `ceiling`), if it is one.
    #[must_use]
    pub fn of_class(name: &str) -> Option<Self> {
        match name {
            "floor" => Some(Surface::Floor),
            "wall" => Some(Surface::Wall),
            "ceiling" => Some(Surface::Ceiling),
            _ => None,
        }
    }
}

/// How close a piece must lie to a plane to be on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneJoinConfig {
    /// Median distance of a piece's points from the plane, metres.
    pub tolerance_m: f64,
    /// Largest angle between a wall piece's own plane and the plane it joins, degrees.
    pub max_angle_deg: f64,
}

impl Default for PlaneJoinConfig {
    fn default() -> Self {
        Self {
            tolerance_m: 0.12,
            max_angle_deg: 20.0,
        }
    }
}

/// One piece: its key (instance id), surface, class and room-coordinate points (y up, floor at 0).
pub struct Piece {
    pub key: u16,
    pub class: u16,
    pub surface: Surface,
    pub points: Vec<[f64; 3]>,
    /// For a floor piece without depth (raw depth has holes): whether the camera rays through
    /// its pixels meet the floor plane, so that it can lie there.
    pub rays_meet_floor: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// A vertical plane through the points' floor projection: centroid, unit normal in (x, z),
/// and the spread along and across the plane (standard deviations).
struct WallPlane {
    centre: [f64; 2],
    normal: [f64; 2],
    along: f64,
    across: f64,
}

fn wall_plane(points: &[[f64; 3]]) -> Option<WallPlane> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let cx = points.iter().map(|p| p[0]).sum::<f64>() / n;
    let cz = points.iter().map(|p| p[2]).sum::<f64>() / n;
    let (mut sxx, mut sxz, mut szz) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dz) = (p[0] - cx, p[2] - cz);
        sxx += dx * dx;
        sxz += dx * dz;
        szz += dz * dz;
    }
    let (sxx, sxz, szz) = (sxx / n, sxz / n, szz / n);
    // Eigen-decomposition of the 2x2 covariance: the normal is the minor axis.
    let mean = f64::midpoint(sxx, szz);
    let d = (((sxx - szz) / 2.0).powi(2) + sxz * sxz).sqrt();
    let (major, minor) = (mean + d, (mean - d).max(0.0));
    let angle = 0.5 * (2.0 * sxz).atan2(sxx - szz);
    let (dir_x, dir_z) = (angle.cos(), angle.sin());
    Some(WallPlane {
        centre: [cx, cz],
        normal: [-dir_z, dir_x],
        along: major.sqrt(),
        across: minor.sqrt(),
    })
}

fn wall_distance(plane: &WallPlane, p: &[f64; 3]) -> f64 {
    ((p[0] - plane.centre[0]) * plane.normal[0] + (p[2] - plane.centre[1]) * plane.normal[1]).abs()
}

/// Whether `piece` lies on the plane of the points `group`.
fn on_plane(
    surface: Surface,
    group: &[[f64; 3]],
    piece: &[[f64; 3]],
    cfg: &PlaneJoinConfig,
) -> bool {
    match surface {
        Surface::Floor => median(piece.iter().map(|p| p[1].abs()).collect()) <= cfg.tolerance_m,
        Surface::Ceiling => {
            let h = median(group.iter().map(|p| p[1]).collect());
            median(piece.iter().map(|p| (p[1] - h).abs()).collect()) <= cfg.tolerance_m
        }
        Surface::Wall => {
            let Some(plane) = wall_plane(group) else {
                return false;
            };
            // The group must itself be a plane, and the piece on it.
            if plane.across > cfg.tolerance_m
                || median(piece.iter().map(|p| wall_distance(&plane, p)).collect())
                    > cfg.tolerance_m
            {
                return false;
            }
            // A piece long enough to have a direction of its own must run along the plane.
            match wall_plane(piece) {
                Some(own) if own.along >= 3.0 * own.across.max(0.01) => {
                    let cos =
                        (own.normal[0] * plane.normal[0] + own.normal[1] * plane.normal[1]).abs();
                    cos >= cfg.max_angle_deg.to_radians().cos()
                }
                _ => true,
            }
        }
    }
}

/// Groups pieces of one class and surface that lie on one plane; returns the groups as lists
/// of keys, each sorted, groups in order of their smallest key. Largest pieces found the
/// groups; a floor piece off the floor plane, or a piece without points, stays alone.
#[must_use]
pub fn group_pieces(pieces: &[Piece], cfg: &PlaneJoinConfig) -> Vec<Vec<u16>> {
    let mut order: Vec<usize> = (0..pieces.len()).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(pieces[i].points.len()), pieces[i].key));
    // Pieces without points last (the sort above puts them there).
    // Each group: its pieces' indices and the points found so far.
    let mut groups: Vec<(Vec<usize>, Vec<[f64; 3]>)> = Vec::new();
    for i in order {
        let piece = &pieces[i];
        // A floor piece without depth can only be placed by its rays: it joins the floor
        // found from the pieces with depth (which come first, being larger).
        if piece.points.is_empty() {
            let floor = (piece.surface == Surface::Floor && piece.rays_meet_floor)
                .then(|| {
                    groups.iter().position(|(members, points)| {
                        pieces[members[0]].class == piece.class && !points.is_empty()
                    })
                })
                .flatten();
            match floor {
                Some(g) => groups[g].0.push(i),
                None => groups.push((vec![i], Vec::new())),
            }
            continue;
        }
        let joinable =
            piece.surface != Surface::Floor || on_plane(Surface::Floor, &[], &piece.points, cfg);
        let found = joinable
            .then(|| {
                groups.iter().position(|(members, points)| {
                    let first = &pieces[members[0]];
                    first.class == piece.class
                        && first.surface == piece.surface
                        && !points.is_empty()
                        && on_plane(piece.surface, points, &piece.points, cfg)
                })
            })
            .flatten();
        match found {
            Some(g) => {
                groups[g].0.push(i);
                groups[g].1.extend_from_slice(&piece.points);
            }
            None if joinable => groups.push((vec![i], piece.points.clone())),
            None => groups.push((vec![i], Vec::new())),
        }
    }
    let mut out: Vec<Vec<u16>> = groups
        .into_iter()
        .map(|(members, _)| {
            let mut keys: Vec<u16> = members.iter().map(|&i| pieces[i].key).collect();
            keys.sort_unstable();
            keys
        })
        .collect();
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn piece(key: u16, surface: Surface, f: impl Fn(f64, f64) -> [f64; 3]) -> Piece {
        let mut points = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                points.push(f(f64::from(i) / 20.0, f64::from(j) / 20.0));
            }
        }
        Piece {
            key,
            class: match surface {
                Surface::Wall => 1,
                Surface::Floor => 2,
                Surface::Ceiling => 18,
            },
            surface,
            points,
            rays_meet_floor: false,
        }
    }

    #[test]
    fn floor_pieces_on_the_floor_plane_join_and_a_raised_one_does_not() {
        let pieces = [
            piece(1, Surface::Floor, |a, b| [a, 0.01, 2.0 + b]),
            piece(4, Surface::Floor, |a, b| [2.0 + a, -0.02, 2.5 + b]),
            // A platform 40 cm up, labelled floor: not on the floor plane.
            piece(6, Surface::Floor, |a, b| [a, 0.4, 4.0 + b * 0.5]),
        ];
        let groups = group_pieces(&pieces, &PlaneJoinConfig::default());
        assert_eq!(groups, vec![vec![1, 4], vec![6]]);
    }

    #[test]
    fn a_floor_piece_without_depth_joins_the_floor_where_its_rays_meet_it() {
        let mut hole = piece(9, Surface::Floor, |a, b| [a, 0.0, b]);
        hole.points.clear();
        hole.rays_meet_floor = true;
        let mut above = piece(11, Surface::Floor, |a, b| [a, 0.0, b]);
        above.points.clear();
        let mut wall_hole = piece(12, Surface::Wall, |a, b| [a, 0.0, b]);
        wall_hole.points.clear();
        wall_hole.rays_meet_floor = true;
        let pieces = [
            hole,
            piece(3, Surface::Floor, |a, b| [a, 0.0, 2.0 + b]),
            above,
            wall_hole,
            piece(13, Surface::Wall, |a, b| [3.0, 2.0 * b, a]),
        ];
        let groups = group_pieces(&pieces, &PlaneJoinConfig::default());
        assert_eq!(groups, vec![vec![3, 9], vec![11], vec![12], vec![13]]);
    }

    #[test]
    fn wall_pieces_join_on_one_vertical_plane_only() {
        let pieces = [
            // Two pieces of the wall x = 3, either side of a cabinet.
            piece(2, Surface::Wall, |a, b| [3.0, 2.0 * b, a]),
            piece(3, Surface::Wall, |a, b| [3.01, 2.0 * b, 2.0 + a]),
            // The wall z = 4, at right angles.
            piece(5, Surface::Wall, |a, b| [1.0 + a, 2.0 * b, 4.0]),
            // A parallel wall 1 m behind the first (an alcove).
            piece(7, Surface::Wall, |a, b| [4.0, 2.0 * b, 1.0 + a]),
        ];
        let groups = group_pieces(&pieces, &PlaneJoinConfig::default());
        assert_eq!(groups, vec![vec![2, 3], vec![5], vec![7]]);
    }

    #[test]
    fn ceiling_pieces_join_at_one_height_and_classes_stay_apart() {
        let pieces = [
            piece(1, Surface::Ceiling, |a, b| [a, 2.6, b]),
            piece(2, Surface::Ceiling, |a, b| [2.0 + a, 2.62, b]),
            piece(3, Surface::Ceiling, |a, b| [4.0 + a, 2.2, b]),
            // A floor piece is never joined to a ceiling.
            piece(4, Surface::Floor, |a, b| [a, 0.0, b]),
        ];
        let groups = group_pieces(&pieces, &PlaneJoinConfig::default());
        assert_eq!(groups, vec![vec![1, 2], vec![3], vec![4]]);
    }
}
