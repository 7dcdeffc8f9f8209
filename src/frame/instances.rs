//! Instances derived from class labels where a dataset has no instance maps: each class is
//! split into 4-connected components, and components under [`MIN_REGION_PIXELS`] are dropped,
//! as Silberman et al.'s region extraction does.

use super::{InstanceMap, LabelMap};

/// Components smaller than this many pixels get no instance (id 0).
pub const MIN_REGION_PIXELS: usize = 10;

/// Splits each labelled class into connected components; returns instance ids 1..=n in scan
/// order of each component's first pixel, 0 for unlabeled pixels and dropped components.
#[must_use]
pub fn derive_instances(labels: &LabelMap) -> InstanceMap {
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
            let mut visit = |q: usize| {
                if !visited[q] && labels.values[q] == class {
                    visited[q] = true;
                    stack.push(q);
                }
            };
            if x > 0 {
                visit(p - 1);
            }
            if x + 1 < w {
                visit(p + 1);
            }
            if y > 0 {
                visit(p - w);
            }
            if y + 1 < h {
                visit(p + w);
            }
        }
        if component.len() >= MIN_REGION_PIXELS && next < u16::MAX {
            for &p in &component {
                ids[p] = next;
            }
            next += 1;
        }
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
