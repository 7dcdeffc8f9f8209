//! Relative positions by the rules of the paper's supplementary table, on boxes in the
//! viewer's frame (x to the right, y up, z away from the viewer along the floor):
//! - above: y_min(i) > y_max(j); z_min(j) < z_min(i) < z_max(j); the x and z extents overlap;
//! - behind: z_min(i) >= z_max(j), or the centre of i beyond z_max(j); the x extents overlap;
//! - right of: z_min(j) < centre_z(i) < z_max(j); centre_x(i) > x_max(j);
//! - under, in front of and left of are their mirror images (NOTES 11).

use super::model::{Relation, RelationEdge};

/// A box in the viewer's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewBox {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl ViewBox {
    fn centre(&self, a: usize) -> f64 {
        0.5 * (self.min[a] + self.max[a])
    }

    /// The gap between two boxes (0 where they overlap), metres.
    #[must_use]
    pub fn distance(&self, o: &ViewBox) -> f64 {
        (0..3)
            .map(|a| {
                (self.min[a] - o.max[a])
                    .max(o.min[a] - self.max[a])
                    .max(0.0)
            })
            .map(|d| d * d)
            .sum::<f64>()
            .sqrt()
    }
}

fn overlap(i: &ViewBox, j: &ViewBox, a: usize) -> bool {
    i.min[a] < j.max[a] && j.min[a] < i.max[a]
}

/// Whether `i` stands in `relation` to `j`. `tolerance` (metres) loosens the vertical test
/// of "above" for depth noise: y_min(i) > y_max(j) - tolerance.
#[must_use]
pub fn holds(relation: Relation, i: &ViewBox, j: &ViewBox, tolerance: f64) -> bool {
    match relation {
        Relation::Above => {
            i.min[1] > j.max[1] - tolerance
                && j.min[2] < i.min[2]
                && i.min[2] < j.max[2]
                && overlap(i, j, 0)
                && overlap(i, j, 2)
        }
        Relation::Behind => (i.min[2] >= j.max[2] || i.centre(2) > j.max[2]) && overlap(i, j, 0),
        Relation::RightOf => {
            j.min[2] < i.centre(2) && i.centre(2) < j.max[2] && i.centre(0) > j.max[0]
        }
        Relation::Under | Relation::InFrontOf | Relation::LeftOf => {
            holds(relation.mirror(), j, i, tolerance)
        }
    }
}

/// The relative positions among candidates `boxes` (vertex id, box): only between pairs
/// that are close (`near(i, j)`, for example image neighbours or within a distance), and for
/// each subject and relation only the nearest reference, the most informative one. A pair
/// whose mirror image is already kept is not kept again. Sorted.
#[must_use]
pub fn relative_positions(
    boxes: &[(usize, ViewBox)],
    near: &dyn Fn(usize, usize) -> bool,
    tolerance: f64,
) -> Vec<RelationEdge> {
    let mut out: Vec<RelationEdge> = Vec::new();
    for &(i, bi) in boxes {
        for relation in Relation::ALL {
            let best = boxes
                .iter()
                .filter(|(j, bj)| *j != i && near(i, *j) && holds(relation, &bi, bj, tolerance))
                .min_by(|a, b| {
                    bi.distance(&a.1)
                        .total_cmp(&bi.distance(&b.1))
                        .then(a.0.cmp(&b.0))
                });
            if let Some(&(j, _)) = best {
                let mirrored = RelationEdge {
                    subject: j,
                    relation: relation.mirror(),
                    object: i,
                };
                if !out.contains(&mirrored) {
                    out.push(RelationEdge {
                        subject: i,
                        relation,
                        object: j,
                    });
                }
            }
        }
    }
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(min: [f64; 3], max: [f64; 3]) -> ViewBox {
        ViewBox { min, max }
    }

    const TABLE: ViewBox = ViewBox {
        min: [0.0, 0.0, 2.0],
        max: [1.0, 0.75, 3.0],
    };

    #[test]
    fn above_on_either_side_of_each_threshold() {
        // A cup on the table: bottom 1 mm above the top.
        let cup = b([0.4, 0.751, 2.4], [0.5, 0.85, 2.5]);
        assert!(holds(Relation::Above, &cup, &TABLE, 0.0));
        assert!(holds(Relation::Under, &TABLE, &cup, 0.0));
        // 1 mm below the top: not above without tolerance, above with 5 cm.
        let sunk = b([0.4, 0.749, 2.4], [0.5, 0.85, 2.5]);
        assert!(!holds(Relation::Above, &sunk, &TABLE, 0.0));
        assert!(holds(Relation::Above, &sunk, &TABLE, 0.05));
        // Its near face in front of the table's: z_min(i) < z_min(j) breaks the rule.
        let front = b([0.4, 0.8, 1.99], [0.5, 0.9, 2.1]);
        assert!(!holds(Relation::Above, &front, &TABLE, 0.0));
        let inside = b([0.4, 0.8, 2.01], [0.5, 0.9, 2.1]);
        assert!(holds(Relation::Above, &inside, &TABLE, 0.0));
        // No x overlap.
        let aside = b([1.0, 0.8, 2.4], [1.1, 0.9, 2.5]);
        assert!(!holds(Relation::Above, &aside, &TABLE, 0.0));
        let touching = b([0.99, 0.8, 2.4], [1.1, 0.9, 2.5]);
        assert!(holds(Relation::Above, &touching, &TABLE, 0.0));
    }

    #[test]
    fn behind_by_either_rule_and_in_front() {
        let wall_side = b([0.2, 0.0, 3.0], [0.8, 1.0, 3.2]);
        assert!(holds(Relation::Behind, &wall_side, &TABLE, 0.0));
        assert!(holds(Relation::InFrontOf, &TABLE, &wall_side, 0.0));
        // Starts inside the table's depth but its centre is beyond: behind (rule 2).
        let deep = b([0.2, 0.0, 2.9], [0.8, 1.0, 3.2]);
        assert!(holds(Relation::Behind, &deep, &TABLE, 0.0));
        // Centre exactly at z_max: neither rule.
        let level = b([0.2, 0.0, 2.8], [0.8, 1.0, 3.2]);
        assert!(!holds(Relation::Behind, &level, &TABLE, 0.0));
        // Behind but no x overlap.
        let off = b([1.0, 0.0, 3.0], [1.5, 1.0, 3.2]);
        assert!(!holds(Relation::Behind, &off, &TABLE, 0.0));
    }

    #[test]
    fn right_and_left() {
        let chair = b([1.2, 0.0, 2.3], [1.6, 0.9, 2.7]);
        assert!(holds(Relation::RightOf, &chair, &TABLE, 0.0));
        assert!(holds(Relation::LeftOf, &TABLE, &chair, 0.0));
        // Centre x exactly at x_max: not right of.
        let edge = b([0.8, 0.0, 2.3], [1.2, 0.9, 2.7]);
        assert!(!holds(Relation::RightOf, &edge, &TABLE, 0.0));
        let edge2 = b([0.81, 0.0, 2.3], [1.21, 0.9, 2.7]);
        assert!(holds(Relation::RightOf, &edge2, &TABLE, 0.0));
        // Centre depth outside the table's depth range.
        let far = b([1.2, 0.0, 3.0], [1.6, 0.9, 3.2]);
        assert!(!holds(Relation::RightOf, &far, &TABLE, 0.0));
    }

    #[test]
    fn only_the_nearest_reference_and_no_mirrors() {
        let sofa = b([0.0, 0.0, 4.0], [2.0, 0.8, 5.0]);
        let wall = b([-3.0, 0.0, 6.0], [3.0, 3.0, 6.1]);
        let table = b([0.5, 0.0, 2.5], [1.5, 0.5, 3.5]);
        let boxes = [(1, sofa), (2, wall), (3, table)];
        let r = relative_positions(&boxes, &|_, _| true, 0.0);
        // The table is in front of the sofa, not of the wall: that fact is kept once, in
        // one of its two directions.
        let front = RelationEdge {
            subject: 3,
            relation: Relation::InFrontOf,
            object: 1,
        };
        let behind = RelationEdge {
            subject: 1,
            relation: Relation::Behind,
            object: 3,
        };
        assert!(r.contains(&front) != r.contains(&behind), "{r:?}");
        assert!(
            !r.iter()
                .any(|e| (e.subject, e.object) == (3, 2) || (e.subject, e.object) == (2, 3)),
            "{r:?}"
        );
        // The wall's nearest reference is the sofa (kept as "the sofa is in front of the wall").
        let sofa_front = RelationEdge {
            subject: 1,
            relation: Relation::InFrontOf,
            object: 2,
        };
        assert!(r.contains(&sofa_front), "{r:?}");
        assert_eq!(r.len(), 2, "{r:?}");
        // Nothing between pairs that are not near.
        assert!(relative_positions(&boxes, &|_, _| false, 0.0).is_empty());
    }
}
