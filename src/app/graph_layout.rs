//! The scene graph's layered drawing (Sugiyama et al.'s scheme, as the paper draws its graphs):
//! layers by support depth, the order within each layer by barycentres of the neighbours in
//! the layers above and below (sweeps down and up), each vertex as wide as its label, and a
//! layer too wide for the panel wrapped into several rows. Written here rather than taken from
//! `rust-sugiyama`: that crate is not in this build's registry, and it neither wraps layers
//! into rows nor sizes vertices by their labels.

use egui::{Pos2, Rect, Vec2};

/// Gaps between vertices in a row, between rows of one layer and between layers.
pub const GAP_X: f32 = 12.0;
pub const GAP_ROW: f32 = 14.0;
pub const GAP_LAYER: f32 = 34.0;
/// Space kept free around the drawing.
pub const MARGIN: f32 = 8.0;

/// Sweeps of barycentre ordering (each one down and one up).
const SWEEPS: usize = 6;

/// Orders the vertices of each layer by barycentres; returns the layers, each in order.
#[must_use]
pub fn order_layers(layer: &[usize], edges: &[(usize, usize)]) -> Vec<Vec<usize>> {
    let depth = layer.iter().copied().max().map_or(0, |d| d + 1);
    let mut layers: Vec<Vec<usize>> = vec![Vec::new(); depth];
    for (v, &l) in layer.iter().enumerate() {
        layers[l].push(v);
    }
    let mut neighbours: Vec<Vec<usize>> = vec![Vec::new(); layer.len()];
    for &(a, b) in edges {
        if a < layer.len() && b < layer.len() && a != b {
            neighbours[a].push(b);
            neighbours[b].push(a);
        }
    }
    let mut index = vec![0.0_f32; layer.len()];
    let set_index = |layers: &[Vec<usize>], index: &mut [f32]| {
        for ids in layers {
            for (k, &v) in ids.iter().enumerate() {
                index[v] = k as f32;
            }
        }
    };
    set_index(&layers, &mut index);
    for sweep in 0..2 * SWEEPS {
        let down = sweep % 2 == 0;
        let order: Vec<usize> = if down {
            (1..depth).collect()
        } else {
            (0..depth.saturating_sub(1)).rev().collect()
        };
        for l in order {
            let fixed = if down { l - 1 } else { l + 1 };
            let mut keyed: Vec<(f32, usize)> = layers[l]
                .iter()
                .map(|&v| {
                    let ns: Vec<f32> = neighbours[v]
                        .iter()
                        .filter(|&&u| layer[u] == fixed)
                        .map(|&u| index[u])
                        .collect();
                    // A vertex with no neighbour there keeps its place.
                    let key = if ns.is_empty() {
                        index[v]
                    } else {
                        ns.iter().sum::<f32>() / ns.len() as f32
                    };
                    (key, v)
                })
                .collect();
            keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            layers[l] = keyed.into_iter().map(|(_, v)| v).collect();
            for (k, &v) in layers[l].iter().enumerate() {
                index[v] = k as f32;
            }
        }
    }
    layers
}

/// The rectangle of every vertex (`sizes` by vertex id) in a panel `width` wide starting at
/// `origin`: layers top to bottom, each in barycentre order, wrapped into rows no wider than
/// the panel (a vertex wider than the panel gets a row of its own), rows centred.
#[must_use]
pub fn layered(
    layer: &[usize],
    sizes: &[Vec2],
    edges: &[(usize, usize)],
    origin: Pos2,
    width: f32,
) -> Vec<Rect> {
    let mut rects = vec![Rect::NOTHING; layer.len()];
    let usable = (width - 2.0 * MARGIN).max(1.0);
    let mut y = origin.y + MARGIN;
    for ids in order_layers(layer, edges) {
        if ids.is_empty() {
            continue;
        }
        // The fewest rows that fit: vertex k of the layer's order goes to row k mod rows,
        // so that every row runs across the panel in that order and edges keep it.
        let packed = |row: &[usize]| {
            row.iter().map(|&v| sizes[v].x).sum::<f32>()
                + GAP_X * row.len().saturating_sub(1) as f32
        };
        let split = |n: usize| -> Vec<Vec<usize>> {
            let mut rows = vec![Vec::new(); n];
            for (k, &v) in ids.iter().enumerate() {
                rows[k % n].push(v);
            }
            rows
        };
        // Better still, supporters of the next layer in the last row and the rest above
        // them: edges from the layer above to upper rows then cross no edge going down.
        let parents: Vec<usize> = ids
            .iter()
            .copied()
            .filter(|&v| {
                edges
                    .iter()
                    .any(|&(a, b)| a == v && b < layer.len() && layer[b] > layer[v])
            })
            .collect();
        let leaves: Vec<usize> = ids
            .iter()
            .copied()
            .filter(|v| !parents.contains(v))
            .collect();
        let split_parents_last = |n: usize| -> Vec<Vec<usize>> {
            let mut rows = vec![Vec::new(); n - 1];
            for (k, &v) in leaves.iter().enumerate() {
                rows[k % (n - 1)].push(v);
            }
            rows.push(parents.clone());
            rows
        };
        let fits =
            |rows: &Vec<Vec<usize>>| rows.iter().all(|r| r.len() <= 1 || packed(r) <= usable);
        let rows = if fits(&vec![ids.clone()]) {
            vec![ids.clone()]
        } else {
            (2..=ids.len().max(2))
                .flat_map(|n| [split_parents_last(n), split(n)])
                .map(|mut rows| {
                    rows.retain(|r| !r.is_empty());
                    rows
                })
                .find(|rows| fits(rows))
                .unwrap_or_default()
        };
        for (k, row) in rows.iter().enumerate() {
            if k > 0 {
                y += GAP_ROW;
            }
            let row_w: f32 =
                row.iter().map(|&v| sizes[v].x).sum::<f32>() + GAP_X * (row.len() - 1) as f32;
            let row_h = row.iter().map(|&v| sizes[v].y).fold(0.0, f32::max);
            // A full row spreads its free space between its vertices; a short one is centred.
            let free = (usable - row_w).max(0.0);
            let spread = if rows.len() > 1 && row.len() > 1 {
                free / row.len() as f32
            } else {
                0.0
            };
            let mut x = origin.x
                + MARGIN
                + if spread > 0.0 {
                    spread / 2.0
                } else {
                    free / 2.0
                };
            for &v in row {
                let s = sizes[v];
                rects[v] = Rect::from_min_size(Pos2::new(x, y + (row_h - s.y) / 2.0), s);
                x += s.x + GAP_X + spread;
            }
            y += row_h;
        }
        y += GAP_LAYER;
    }
    rects
}

/// The drawing's bounding box with its margin.
#[must_use]
pub fn bounds(rects: &[Rect]) -> Rect {
    rects
        .iter()
        .filter(|r| r.is_positive())
        .fold(Rect::NOTHING, |a, r| a.union(*r))
        .expand(MARGIN)
}

/// Zoom and pan that fit `content` into `panel`, about the panel's centre as the view zooms
/// (`screen = centre + (p - centre) * zoom + pan`); never enlarges past 1.
#[must_use]
pub fn fit(content: Rect, panel: Rect) -> (f32, Vec2) {
    if !content.is_positive() || !panel.is_positive() {
        return (1.0, Vec2::ZERO);
    }
    let zoom = (panel.width() / content.width())
        .min(panel.height() / content.height())
        .min(1.0);
    let centre = panel.center();
    let pan = centre - (centre + (content.center() - centre) * zoom);
    (zoom, pan)
}

#[cfg(test)]
/// Proper crossings of the edges drawn as straight segments between vertex centres.
#[must_use]
pub fn crossings(centres: &[Pos2], edges: &[(usize, usize)]) -> usize {
    let cross = |o: Pos2, a: Pos2, b: Pos2| (a - o).x * (b - o).y - (a - o).y * (b - o).x;
    let mut n = 0;
    for (i, &(a, b)) in edges.iter().enumerate() {
        for &(c, d) in &edges[i + 1..] {
            if a == c || a == d || b == c || b == d {
                continue;
            }
            let (p1, p2, p3, p4) = (centres[a], centres[b], centres[c], centres[d]);
            let d1 = cross(p3, p4, p1);
            let d2 = cross(p3, p4, p2);
            let d3 = cross(p1, p2, p3);
            let d4 = cross(p1, p2, p4);
            if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
                n += 1;
            }
        }
    }
    n
}

#[cfg(test)]
/// The layout before this one, for comparison: each layer evenly spread over the panel in
/// vertex order, crowded layers alternating between two rows 22 pixels apart.
#[must_use]
pub fn old_centres(layer: &[usize], r: Rect) -> Vec<Pos2> {
    let depth = layer.iter().copied().max().unwrap_or(0) + 1;
    let mut per_layer: Vec<Vec<usize>> = vec![Vec::new(); depth];
    for (v, &l) in layer.iter().enumerate() {
        per_layer[l].push(v);
    }
    let mut pos = vec![Pos2::ZERO; layer.len()];
    for (l, ids) in per_layer.iter().enumerate() {
        let y = r.top() + r.height() * (l as f32 + 0.5) / depth as f32;
        let crowded = r.width() / (ids.len().max(1) as f32) < 90.0;
        for (k, &id) in ids.iter().enumerate() {
            let x = r.left() + r.width() * (k as f32 + 0.5) / ids.len() as f32;
            let dy = if crowded && k % 2 == 1 { 22.0 } else { 0.0 };
            pos[id] = Pos2::new(x, y + dy);
        }
    }
    pos
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn barycentres_undo_a_crossing() {
        // Layer 0: a, b; layer 1: c under b, d under a (given crossed).
        let layer = [0, 0, 1, 1];
        let edges = [(0, 3), (1, 2)];
        let layers = order_layers(&layer, &edges);
        assert_eq!(layers[1], vec![3, 2]);
        let sizes = vec![Vec2::new(40.0, 16.0); 4];
        let rects = layered(&layer, &sizes, &edges, Pos2::ZERO, 400.0);
        let centres: Vec<Pos2> = rects.iter().map(Rect::center).collect();
        assert_eq!(crossings(&centres, &edges), 0);
        assert_eq!(
            crossings(
                &old_centres(
                    &layer,
                    Rect::from_min_size(Pos2::ZERO, Vec2::new(400.0, 300.0))
                ),
                &edges
            ),
            1
        );
    }

    #[test]
    fn a_wide_layer_wraps_into_rows_inside_the_panel() {
        let layer: Vec<usize> = std::iter::once(0)
            .chain(std::iter::repeat_n(1, 20))
            .collect();
        let edges: Vec<(usize, usize)> = (1..=20).map(|v| (0, v)).collect();
        let sizes: Vec<Vec2> = (0..21)
            .map(|v| Vec2::new(60.0 + 7.0 * (v % 5) as f32, 18.0))
            .collect();
        let rects = layered(&layer, &sizes, &edges, Pos2::ZERO, 300.0);
        for (i, a) in rects.iter().enumerate() {
            assert!(a.min.x >= 0.0 && a.max.x <= 300.0, "vertex {i} at {a:?}");
            for b in &rects[i + 1..] {
                assert!(!a.intersects(*b), "{a:?} overlaps {b:?}");
            }
        }
        let rows: std::collections::BTreeSet<i32> =
            rects[1..].iter().map(|r| r.center().y as i32).collect();
        assert!(rows.len() >= 4, "{} rows", rows.len());
    }

    /// Layers, edges and label sizes of a generated room's ground-truth graph with its first
    /// `n` objects (a supporter left out counts as hidden): root, structure layer, then the
    /// objects by support depth, as the graph view lays them out.
    fn generated(n: usize) -> (Vec<usize>, Vec<(usize, usize)>, Vec<Vec2>) {
        use support_graph::synth::{SynthConfig, generate};
        let cfg = SynthConfig {
            clutter: 6.0,
            ..SynthConfig::default()
        };
        let structure = |c: &str| matches!(c, "floor" | "wall" | "ceiling");
        let truth = (0..60)
            .map(|i| generate(7, i, &cfg).truth)
            .find(|t| t.objects.iter().filter(|o| !structure(&o.class)).count() >= n)
            .expect("a generated room with enough objects");
        let mut kept: Vec<&support_graph::synth::ObjectTruth> = truth
            .objects
            .iter()
            .filter(|o| structure(&o.class))
            .collect();
        kept.extend(
            truth
                .objects
                .iter()
                .filter(|o| !structure(&o.class))
                .take(n),
        );
        assert_eq!(
            kept.len() - kept.iter().filter(|o| structure(&o.class)).count(),
            n
        );
        // Vertex 0 is the root; object k is vertex k + 1.
        let vertex_of = |instance: u16| {
            kept.iter()
                .position(|o| o.instance == instance)
                .map(|k| k + 1)
        };
        let mut layer = vec![0_usize; kept.len() + 1];
        let mut edges = Vec::new();
        for (k, o) in kept.iter().enumerate() {
            if structure(&o.class) {
                layer[k + 1] = 1;
                edges.push((0, k + 1));
            }
        }
        for _ in 0..kept.len() {
            for (k, o) in kept.iter().enumerate() {
                if structure(&o.class) {
                    continue;
                }
                let l = vertex_of(o.supporter).map_or(2, |s| (layer[s] + 1).max(2));
                layer[k + 1] = l;
            }
        }
        for (k, o) in kept.iter().enumerate() {
            if let Some(s) = vertex_of(o.supporter).filter(|_| !structure(&o.class)) {
                edges.push((s, k + 1));
            }
        }
        let mut sizes = vec![Vec2::new(50.0, 20.0)];
        sizes.extend(kept.iter().map(|o| {
            let label = format!("{} ({})", o.class, o.colour);
            Vec2::new(6.5 * label.chars().count() as f32 + 10.0, 20.0)
        }));
        (layer, edges, sizes)
    }

    #[test]
    fn generated_rooms_of_30_45_60_objects_fit_the_panel_without_overlaps() {
        let panel = Rect::from_min_size(Pos2::new(900.0, 60.0), Vec2::new(480.0, 520.0));
        for n in [30, 45, 60] {
            let (layer, edges, sizes) = generated(n);
            let rects = layered(&layer, &sizes, &edges, panel.min, panel.width());
            let (zoom, pan) = fit(bounds(&rects), panel);
            let centre = panel.center();
            let shown: Vec<Rect> = rects
                .iter()
                .map(|r| {
                    Rect::from_center_size(
                        centre + (r.center() - centre) * zoom + pan,
                        r.size() * zoom,
                    )
                })
                .collect();
            for (i, a) in shown.iter().enumerate() {
                assert!(
                    panel.contains_rect(*a),
                    "{n} objects: vertex {i} {a:?} leaves {panel:?}"
                );
                for (j, b) in shown.iter().enumerate().skip(i + 1) {
                    assert!(
                        !a.intersects(*b),
                        "{n} objects: vertices {i} and {j} overlap"
                    );
                }
            }
            let new = crossings(&shown.iter().map(Rect::center).collect::<Vec<_>>(), &edges);
            let old = crossings(&old_centres(&layer, panel), &edges);
            eprintln!(
                "{n} objects ({} vertices, {} edges): {old} edge crossings before, {new} now, zoom {zoom:.2}",
                layer.len(),
                edges.len()
            );
        }
    }
}
