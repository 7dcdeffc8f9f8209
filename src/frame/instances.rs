//! Instances derived from class labels where a dataset has no instance maps: each class is
//! split into 4-connected components, and components under [`MIN_REGION_PIXELS`] are dropped,
//! as Silberman et al.'s region extraction does.

use super::{InstanceMap, LabelMap};
use crate::util::components::Components;

/// Components smaller than this many pixels get no instance (id 0).
pub const MIN_REGION_PIXELS: usize = 10;

/// Splits each labelled class into connected components; returns instance ids 1..=n in scan
/// order of each component's first pixel, 0 for unlabeled pixels and dropped components.
/// The components are found on runs ([`Components`]), in the order of a flood fill started at
/// each component's first pixel.
#[must_use]
pub fn derive_instances(labels: &LabelMap) -> InstanceMap {
    let (w, h) = (labels.width as usize, labels.height as usize);
    let components = Components::of(&labels.values, w, h, Some(0));
    let runs = components.runs();
    let mut id = vec![0_u16; runs.len()];
    let mut next: u16 = 1;
    for (r, id) in id.iter_mut().enumerate() {
        if components.root(r) == r && components.size(r) >= MIN_REGION_PIXELS && next < u16::MAX {
            *id = next;
            next += 1;
        }
    }
    let mut ids = vec![0_u16; w * h];
    for (r, run) in runs.iter().enumerate() {
        ids[run.row * w + run.start..run.row * w + run.end].fill(id[components.root(r)]);
    }
    InstanceMap {
        map: LabelMap {
            width: labels.width,
            height: labels.height,
            values: ids,
        },
        derived: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The flood fill the run-based labelling replaced: components in scan order of their
    /// first pixel.
    fn flood_fill_instances(labels: &LabelMap) -> Vec<u16> {
        let (w, h) = (labels.width as usize, labels.height as usize);
        let mut ids = vec![0_u16; w * h];
        let mut visited = vec![false; w * h];
        let mut next: u16 = 1;
        let mut stack = Vec::new();
        let mut component = Vec::new();
        for start in 0..w * h {
            let class = labels.values[start];
            if class == 0 || visited[start] {
                continue;
            }
            component.clear();
            stack.push(start);
            visited[start] = true;
            while let Some(p) = stack.pop() {
                component.push(p);
                let (x, y) = (p % w, p / w);
                let mut neighbours = Vec::with_capacity(4);
                if x > 0 {
                    neighbours.push(p - 1);
                }
                if x + 1 < w {
                    neighbours.push(p + 1);
                }
                if y > 0 {
                    neighbours.push(p - w);
                }
                if y + 1 < h {
                    neighbours.push(p + w);
                }
                for q in neighbours {
                    if !visited[q] && labels.values[q] == class {
                        visited[q] = true;
                        stack.push(q);
                    }
                }
            }
            if component.len() >= MIN_REGION_PIXELS && next < u16::MAX {
                for &p in &component {
                    ids[p] = next;
                }
                next += 1;
            }
        }
        ids
    }

    #[test]
    fn runs_give_the_instances_of_a_flood_fill() {
        // Blobby label maps (a few classes grown from seeds, with noise and holes, so that
        // components wind, touch diagonally only, and merge from below), of several sizes.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for (w, h, classes, noise) in [
            (1, 1, 2, 0),
            (1, 40, 3, 5),
            (40, 1, 3, 5),
            (13, 11, 2, 10),
            (64, 48, 4, 20),
            (97, 61, 6, 3),
            (160, 120, 3, 40),
        ] {
            for round in 0..6 {
                let mut values = vec![0_u16; w * h];
                // Coarse blocks of a class, then single-pixel noise.
                let block = 1 + round;
                for y in 0..h {
                    for x in 0..w {
                        let cell = ((y / block) * 7919 + (x / block) * 104_729) as u64;
                        values[y * w + x] = ((cell ^ (cell >> 3)) % (classes + 1)) as u16;
                    }
                }
                for _ in 0..(w * h * noise / 100) {
                    let p = (next() % (w * h) as u64) as usize;
                    values[p] = (next() % (classes + 1)) as u16;
                }
                let labels = LabelMap {
                    width: w as u32,
                    height: h as u32,
                    values,
                };
                assert_eq!(
                    derive_instances(&labels).map.values,
                    flood_fill_instances(&labels),
                    "{w}x{h}, {classes} classes, noise {noise}%, blocks of {block}"
                );
            }
        }
        // A spiral of one class: one component that winds back on itself row after row.
        let n = 41;
        let mut values = vec![0_u16; n * n];
        let (mut x0, mut y0, mut x1, mut y1) = (0, 0, n - 1, n - 1);
        while x0 <= x1 && y0 <= y1 {
            for x in x0..=x1 {
                values[y0 * n + x] = 1;
            }
            for y in y0..=y1 {
                values[y * n + x1] = 1;
            }
            for x in x0..=x1 {
                values[y1 * n + x] = 1;
            }
            if y0 + 2 <= y1 {
                for y in y0 + 2..=y1 {
                    values[y * n + x0] = 1;
                }
            }
            x0 += 2;
            y0 += 2;
            x1 = x1.saturating_sub(2);
            y1 = y1.saturating_sub(2);
        }
        let labels = LabelMap {
            width: n as u32,
            height: n as u32,
            values,
        };
        assert_eq!(
            derive_instances(&labels).map.values,
            flood_fill_instances(&labels)
        );
    }

    #[test]
    fn splits_classes_into_components_and_drops_specks() {
        // Two blobs of class 1 separated by class 2, and a 2-pixel speck of class 3.
        let w = 8;
        let mut values = vec![0_u16; w * 4];
        for y in 0..4 {
            for x in 0..3 {
                values[y * w + x] = 1;
            }
            values[y * w + 3] = 2;
            for x in 4..7 {
                values[y * w + x] = 1;
            }
        }
        values[7] = 3;
        values[15] = 3;
        let labels = LabelMap {
            width: w as u32,
            height: 4,
            values,
        };
        let inst = derive_instances(&labels);
        assert!(inst.derived);
        assert_eq!(inst.map.at(0, 0), 1);
        assert_eq!(
            inst.map.at(4, 0),
            2,
            "second blob of class 1 is its own instance"
        );
        assert_eq!(inst.map.at(3, 0), 0, "class 2 has only 4 pixels: dropped");
        assert_eq!(inst.map.at(7, 0), 0, "speck dropped");
        assert_eq!(inst.map.at(6, 3), 2);
    }
}
