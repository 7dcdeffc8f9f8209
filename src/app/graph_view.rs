//! The scene graph view, drawn with egui's painter in the paper's layers: the scene root on
//! top, the structure layer below it, then the objects by their depth in the support tree.
//! Support edges are green (dashed blue from behind), relative positions are not drawn here
//! (they are listed in the inspector). Clicking a vertex selects its region.

use egui::{Align2, Color32, FontId, Pos2, Rect, Sense, Stroke, StrokeKind, Vec2};
use support_graph::frame::support::SupportType;
use support_graph::graph::{SceneGraph, VertexKind};

use super::image_view::{BEHIND, BELOW, arrow};

/// The layer of each vertex: 0 root, 1 structure, then one more per support step.
fn layers(g: &SceneGraph) -> Vec<usize> {
    let n = g.vertices.len();
    let mut layer = vec![usize::MAX; n];
    for v in &g.vertices {
        layer[v.id] = match v.kind {
            VertexKind::Root => 0,
            k if k.is_structure() => 1,
            _ => usize::MAX,
        };
    }
    // Breadth-first: vertices come in that order already, so one pass settles them.
    for _ in 0..n {
        let mut changed = false;
        for e in g.supports.iter().filter(|e| !e.structural) {
            if layer[e.supporter] != usize::MAX && layer[e.supported] == usize::MAX {
                layer[e.supported] = layer[e.supporter] + 1;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    layer
        .into_iter()
        .map(|l| if l == usize::MAX { 2 } else { l })
        .collect()
}

/// Draws the graph; returns the region of a clicked vertex.
pub fn show(ui: &mut egui::Ui, g: &SceneGraph, selected: Option<usize>) -> Option<usize> {
    let size = ui.available_size();
    let (response, painter) = ui.allocate_painter(size, Sense::click());
    let layer = layers(g);
    let depth = layer.iter().copied().max().unwrap_or(0) + 1;
    let mut per_layer: Vec<Vec<usize>> = vec![Vec::new(); depth];
    for v in &g.vertices {
        per_layer[layer[v.id]].push(v.id);
    }
    let r = response.rect;
    let mut pos = vec![Pos2::ZERO; g.vertices.len()];
    for (l, ids) in per_layer.iter().enumerate() {
        let y = r.top() + r.height() * (l as f32 + 0.5) / depth as f32;
        // Crowded layers alternate between two rows so that the labels do not overlap.
        let crowded = r.width() / (ids.len().max(1) as f32) < 90.0;
        for (k, &id) in ids.iter().enumerate() {
            let x = r.left() + r.width() * (k as f32 + 0.5) / ids.len() as f32;
            let dy = if crowded && k % 2 == 1 { 22.0 } else { 0.0 };
            pos[id] = Pos2::new(x, y + dy);
        }
    }
    for v in g.vertices.iter().filter(|v| v.kind.is_structure()) {
        painter.line_segment([pos[0], pos[v.id]], Stroke::new(1.0, Color32::GRAY));
    }
    for e in g.supports.iter().filter(|e| !e.structural) {
        let colour = if e.support_type == SupportType::Below {
            BELOW
        } else {
            BEHIND
        };
        // From below the supporter's label to above the supported one's.
        let (a, b) = (
            pos[e.supporter] + Vec2::new(0.0, 10.0),
            pos[e.supported] - Vec2::new(0.0, 11.0),
        );
        arrow(&painter, a, b, Stroke::new(1.5, colour));
    }
    let mut clicked = None;
    let font = FontId::proportional(11.0);
    for v in &g.vertices {
        let label = match &v.colour {
            Some(c) => format!("{} ({c})", v.class),
            None => v.class.clone(),
        };
        let galley = painter.layout_no_wrap(label.clone(), font.clone(), Color32::WHITE);
        let rect = Rect::from_center_size(pos[v.id], galley.size() + Vec2::new(10.0, 6.0));
        let fill = match v.kind {
            VertexKind::Root => Color32::from_gray(90),
            k if k.is_structure() => Color32::from_rgb(50, 50, 90),
            _ => Color32::from_gray(40),
        };
        let is_selected = v.region.is_some() && v.region == selected;
        painter.rect_filled(rect, 4.0, fill);
        painter.rect_stroke(
            rect,
            4.0,
            Stroke::new(
                if is_selected { 2.5 } else { 1.0 },
                if is_selected {
                    Color32::YELLOW
                } else {
                    Color32::GRAY
                },
            ),
            StrokeKind::Outside,
        );
        painter.text(
            pos[v.id],
            Align2::CENTER_CENTER,
            label,
            font.clone(),
            Color32::WHITE,
        );
        if response.clicked()
            && response
                .interact_pointer_pos()
                .is_some_and(|p| rect.contains(p))
        {
            clicked = v.region;
        }
    }
    clicked
}
