//! A generated frame read as NYUv2's 40-class label maps are read: with instances derived
//! from its labels (each class's connected pieces, [`derive_instances`]) in place of its own
//! instance map. Each derived piece stands for the generated object that holds most of its
//! pixels: it takes that object's colour and its support rows, each supporter named by the
//! piece of the supporting object that touches it most (rows whose supporter touches it not
//! at all are left out).

use std::collections::{BTreeMap, BTreeSet};

use crate::frame::Frame;
use crate::frame::instances::derive_instances;
use crate::frame::support::{FrameAnnotation, Supporter, parse_row};

/// Pixel counts of (derived piece, own instance) pairs, of every piece's own instance with
/// most pixels in it (ties to the lower id), and of pixel edges shared by two pieces.
struct Overlap {
    /// (piece, instance) -> pixels.
    shared: BTreeMap<(u16, u16), usize>,
    /// piece -> the instance holding most of it.
    majority: BTreeMap<u16, u16>,
    /// (lower piece, higher piece) -> 4-neighbour pixel edges between them.
    touching: BTreeMap<(u16, u16), usize>,
}

impl Overlap {
    fn of(derived: &[u16], own: &[u16], width: usize) -> Self {
        let mut shared: BTreeMap<(u16, u16), usize> = BTreeMap::new();
        for (&d, &o) in derived.iter().zip(own) {
            if d > 0 && o > 0 {
                *shared.entry((d, o)).or_default() += 1;
            }
        }
        let mut most: BTreeMap<u16, (usize, u16)> = BTreeMap::new();
        for (&(d, o), &n) in &shared {
            let best = most.entry(d).or_insert((0, 0));
            if n > best.0 {
                *best = (n, o);
            }
        }
        let mut touching: BTreeMap<(u16, u16), usize> = BTreeMap::new();
        let mut touch = |a: u16, b: u16| {
            if a > 0 && b > 0 && a != b {
                *touching.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        };
        let width = width.max(1);
        for (k, &d) in derived.iter().enumerate() {
            if k % width + 1 < width {
                touch(d, derived[k + 1]);
            }
            if let Some(&below) = derived.get(k + width) {
                touch(d, below);
            }
        }
        Self {
            shared,
            majority: most.into_iter().map(|(d, (_, o))| (d, o)).collect(),
            touching,
        }
    }

    /// The piece that stands for instance `s` as the supporter of piece `d`: of the pieces
    /// whose majority is `s` (or, where none is, the piece holding most of `s`), the one
    /// sharing most pixel edges with `d`, then the one holding most of `s`. `None` where no
    /// piece holds any of `s`.
    fn supporter_piece(&self, s: u16, d: u16) -> Option<u16> {
        let held = |p: u16| self.shared.get(&(p, s)).copied().unwrap_or(0);
        let mut candidates: Vec<u16> = self
            .majority
            .iter()
            .filter(|&(_, &o)| o == s)
            .map(|(&p, _)| p)
            .collect();
        if candidates.is_empty() {
            candidates.extend(
                self.shared
                    .iter()
                    .filter(|&(&(_, o), _)| o == s)
                    .max_by_key(|&(&(p, _), &n)| (n, std::cmp::Reverse(p)))
                    .map(|(&(p, _), _)| p),
            );
        }
        candidates
            .into_iter()
            .max_by_key(|&p| (self.edges(p, d), held(p), std::cmp::Reverse(p)))
    }

    /// Pixel edges shared by pieces `a` and `b`.
    fn edges(&self, a: u16, b: u16) -> usize {
        self.touching
            .get(&(a.min(b), a.max(b)))
            .copied()
            .unwrap_or(0)
    }
}

/// The support rows of the derived pieces: each piece takes the rows of the instance holding
/// most of it, with the supporting instance replaced by its piece
/// ([`Overlap::supporter_piece`]); a supporter no piece holds is hidden, as it is in the
/// frame's own reading. Left out: a row whose supporter falls in the supported piece itself
/// (two objects of one class read as one piece, as books on books), and one whose supporter's
/// pieces do not touch the supported piece (the back of a chair that a table cuts off from
/// its legs, a wall's piece between two pictures): which support such a piece shows is unclear.
fn derived_rows(rows: &[[i32; 3]], overlap: &Overlap) -> Vec<[i32; 3]> {
    let mut out = Vec::new();
    let mut seen = BTreeSet::new();
    for (&d, &o) in &overlap.majority {
        for row in rows {
            let Some((supported, supporter)) = parse_row(*row) else {
                continue;
            };
            if supported != o {
                continue;
            }
            let new = match supporter {
                Supporter::Floor => [i32::from(d), 0, 0],
                Supporter::Hidden(t) => [i32::from(d), -1, t.code()],
                Supporter::Instance(s, t) => match overlap.supporter_piece(s, d) {
                    Some(p) if p == d || overlap.edges(p, d) == 0 => continue,
                    Some(p) => [i32::from(d), i32::from(p), t.code()],
                    None => [i32::from(d), -1, t.code()],
                },
            };
            if seen.insert(new) {
                out.push(new);
            }
        }
    }
    out
}

/// The frame with instances derived from its labels and its annotation carried over to the
/// derived pieces (colours and support rows, as the module says). A frame without labels
/// or without its own instances is returned as it is.
#[must_use]
pub fn read_derived(mut frame: Frame, annotation: &FrameAnnotation) -> (Frame, FrameAnnotation) {
    let (Some(labels), Some(own)) = (frame.labels.as_ref(), frame.instances.as_ref()) else {
        return (frame, annotation.clone());
    };
    let derived = derive_instances(labels);
    let overlap = Overlap::of(
        &derived.map.values,
        &own.map.values,
        derived.map.width as usize,
    );
    let colours = overlap
        .majority
        .iter()
        .filter_map(|(&d, o)| annotation.colours.get(o).map(|c| (d, c.clone())))
        .collect();
    let support_labels = derived_rows(&annotation.support_labels, &overlap);
    frame.instances = Some(derived);
    let annotation = FrameAnnotation {
        support_labels,
        colours,
        problems: Vec::new(),
    };
    (frame, annotation)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 x 3 image: a table (instance 1) that a chair (2) cuts in two, a cup (3) on the
    /// table's right piece, all on the floor (5, the bottom row). Derived pieces, in scan
    /// order: 1 the table's left piece, 2 the chair, 3 the table's right piece, 4 the cup, 5
    /// the floor.
    #[test]
    fn a_supporter_split_in_two_is_the_piece_that_touches() {
        let own = [1, 2, 1, 3, 1, 2, 1, 3, 5, 5, 5, 5];
        let derived = [1, 2, 3, 4, 1, 2, 3, 4, 5, 5, 5, 5];
        let overlap = Overlap::of(&derived, &own, 4);
        assert_eq!(overlap.majority.get(&4), Some(&3));
        let rows = [[3, 1, 1], [1, 5, 1], [2, 5, 1], [5, 0, 0]];
        let out = derived_rows(&rows, &overlap);
        // The cup's supporter is the right piece of the table, which it touches; both of
        // the table's pieces and the chair stand on the floor; the floor's own row stays.
        for row in [[4, 3, 1], [1, 5, 1], [3, 5, 1], [2, 5, 1], [5, 0, 0]] {
            assert!(out.contains(&row), "{row:?} not in {out:?}");
        }
        assert_eq!(out.len(), 5, "{out:?}");
    }

    /// A column of one pixel: a chair's back (instance 1) above a table (2), the chair's legs
    /// (1 again) below it, the floor (3) last; the pieces 1 to 4 from the top. The back
    /// touches no floor, nor does the table: their rows are left out.
    #[test]
    fn a_piece_its_supporter_does_not_touch_has_no_row() {
        let own = [1, 2, 1, 3];
        let derived = [1, 2, 3, 4];
        let overlap = Overlap::of(&derived, &own, 1);
        let out = derived_rows(&[[1, 3, 1], [2, 3, 1], [3, 0, 0]], &overlap);
        assert_eq!(out, vec![[3, 4, 1], [4, 0, 0]]);
    }

    /// Two books of one class read as one piece: the upper one's row (supported by the lower)
    /// falls inside the piece and is left out; a supporter not in the image is hidden.
    #[test]
    fn a_supporter_inside_the_piece_is_left_out_and_an_unseen_one_is_hidden() {
        let own = [1, 1, 2, 2];
        let derived = [1, 1, 1, 1];
        let overlap = Overlap::of(&derived, &own, 4);
        let out = derived_rows(&[[1, 2, 1], [2, 9, 1]], &overlap);
        assert!(out.is_empty(), "{out:?}");
        let own = [1, 1, 1, 2];
        let overlap = Overlap::of(&derived, &own, 4);
        let out = derived_rows(&[[1, 9, 2]], &overlap);
        assert_eq!(out, vec![[1, -1, 2]]);
    }
}
