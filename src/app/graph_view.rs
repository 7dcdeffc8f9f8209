//! The scene graph view, drawn with egui's painter in the paper's layers: the scene root on
//! top, the structure layer below it, then the objects by their depth in the support tree.
//! Support edges are green (dashed blue from behind), relative positions are not drawn here
//! (they are listed in the inspector, and drawn in focus mode: the selected object with its
//! supporter, what it supports and its relations only). Clicking a vertex selects its region; the view pans,
//! zooms and lets vertices be dragged; a drag with the secondary button (or Shift) from one
//! vertex onto another sets the first one's supporter.

use egui::{Align2, Color32, FontId, Pos2, Rect, Sense, Stroke, StrokeKind, Vec2};
use support_graph::frame::support::SupportType;
use support_graph::graph::{SceneGraph, VertexKind};

use super::graph_layout;
use super::paint::{BEHIND, BELOW, arrow};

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

/// Pan, zoom and moved vertices of the graph view (reset when the frame changes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GraphViewState {
    pub pan: Vec2,
    pub zoom: f32,
    /// Vertices the user dragged, by vertex id: their offset from the layered place.
    pub moved: std::collections::BTreeMap<usize, Vec2>,
    /// The vertex a support drag started from (secondary button, or Shift with the primary).
    pub support_from: Option<usize>,
    /// Where each vertex was last drawn (for tests and tools that point at vertices).
    pub drawn: Vec<Rect>,
    /// The vertex under the pointer: its incoming and outgoing edges are highlighted.
    pub hovered: Option<usize>,
    /// Whether zoom and pan were fitted to the panel (done on the first drawing after a
    /// frame opens or the view is reset).
    pub fitted: bool,
    /// The vertex focus mode showed last (the view is fitted again when it changes).
    pub focus: Option<usize>,
    /// The panel's size when the view was last fitted: a resize fits it again, so that a
    /// smaller window never clips the graph.
    pub fitted_size: Option<Vec2>,
}

/// What the user did in the graph view.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GraphOutput {
    /// A vertex clicked.
    pub clicked: Option<usize>,
    /// A support drag from the first vertex onto the second: "this rests on that".
    pub support_drag: Option<(usize, usize)>,
}

/// How each support edge is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum EdgeLook {
    Plain,
    Right,
    Wrong,
    Missing,
}

const RIGHT: Color32 = Color32::from_rgb(40, 210, 60);
const WRONG: Color32 = Color32::from_rgb(230, 50, 50);
const MISSING: Color32 = Color32::from_rgb(240, 200, 40);
/// Relative positions, drawn in focus mode.
const RELATION: Color32 = Color32::from_rgb(170, 170, 210);

/// How an edge is drawn while a vertex is hovered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Emphasis {
    Normal,
    Highlighted,
    Dimmed,
}

/// A hovered vertex's incoming and outgoing edges stand out, the others fade.
fn emphasis(supporter: usize, supported: usize, hovered: Option<usize>) -> Emphasis {
    match hovered {
        None => Emphasis::Normal,
        Some(v) if v == supporter || v == supported => Emphasis::Highlighted,
        Some(_) => Emphasis::Dimmed,
    }
}

/// Font size of the labels at zoom 1.
const FONT_SIZE: f32 = 11.0;

/// The edges the layered layout orders by: support edges and the root's edges to the
/// structure layer.
fn layout_edges(g: &SceneGraph) -> Vec<(usize, usize)> {
    let mut edges: Vec<(usize, usize)> = g
        .supports
        .iter()
        .filter(|e| !e.structural)
        .map(|e| (e.supporter, e.supported))
        .collect();
    edges.extend(
        g.vertices
            .iter()
            .filter(|v| v.kind.is_structure())
            .map(|v| (0, v.id)),
    );
    edges
}

/// Focus mode's vertices around vertex `v`: `v`, its supporter, what it supports (as the view
/// draws support: the root above the structure layer, support edges between the others) and
/// the vertices it has a relative position with.
#[must_use]
pub fn focus_set(g: &SceneGraph, v: usize) -> Vec<bool> {
    let n = g.vertices.len();
    let mut keep = vec![false; n];
    let Some(focus) = g.vertices.get(v) else {
        return keep;
    };
    keep[v] = true;
    let mut mark = |u: usize| {
        if let Some(k) = keep.get_mut(u) {
            *k = true;
        }
    };
    for e in g.supports.iter().filter(|e| !e.structural) {
        if e.supported == v {
            mark(e.supporter);
        }
        if e.supporter == v {
            mark(e.supported);
        }
    }
    for x in &g.vertices {
        let root_link = (focus.kind == VertexKind::Root && x.kind.is_structure())
            || (focus.kind.is_structure() && x.kind == VertexKind::Root);
        if root_link {
            mark(x.id);
        }
    }
    for r in &g.relations {
        if r.subject == v {
            mark(r.object);
        }
        if r.object == v {
            mark(r.subject);
        }
    }
    keep
}

/// The layered places of the vertices in `keep` alone (their layers closed up, the others
/// [`Rect::NOTHING`]).
fn layered_subset(
    layer: &[usize],
    sizes: &[Vec2],
    edges: &[(usize, usize)],
    keep: &[bool],
    panel: Rect,
) -> Vec<Rect> {
    let ids: Vec<usize> = (0..layer.len()).filter(|&i| keep[i]).collect();
    let mut index = vec![usize::MAX; layer.len()];
    for (k, &i) in ids.iter().enumerate() {
        index[i] = k;
    }
    let mut used: Vec<usize> = ids.iter().map(|&i| layer[i]).collect();
    used.sort_unstable();
    used.dedup();
    let sub_layer: Vec<usize> = ids
        .iter()
        .map(|&i| used.partition_point(|&l| l < layer[i]))
        .collect();
    let sub_sizes: Vec<Vec2> = ids.iter().map(|&i| sizes[i]).collect();
    let sub_edges: Vec<(usize, usize)> = edges
        .iter()
        .filter(|&&(a, b)| a < keep.len() && b < keep.len() && keep[a] && keep[b])
        .map(|&(a, b)| (index[a], index[b]))
        .collect();
    let sub = graph_layout::layered(&sub_layer, &sub_sizes, &sub_edges, panel.min, panel.width());
    let mut rects = vec![Rect::NOTHING; layer.len()];
    for (k, &i) in ids.iter().enumerate() {
        rects[i] = sub[k];
    }
    rects
}

/// Support layers and edges of a graph as the layout takes them (for tests and the README's
/// crossing counts).
pub fn layout_input(g: &SceneGraph) -> (Vec<usize>, Vec<(usize, usize)>) {
    (layers(g), layout_edges(g))
}

/// Draws the graph with pan (drag the background), zoom (scroll), vertices that move with
/// a drag, and support drags; with `judged` the support edges are coloured right (green),
/// wrong (red) and missing (dashed yellow) against a ground truth. With `focus`, only the
/// selected object's vertex with its supporter, what it supports and its relations
/// ([`focus_set`]), the relations drawn too.
// Long: one immediate-mode pass that lays out, hit-tests and paints the graph in the order
// egui needs (input read before painting, edges under vertices, labels last); its steps
// share the layout, the response and the painter.
#[allow(clippy::too_many_lines)]
pub fn show(
    ui: &mut egui::Ui,
    g: &SceneGraph,
    selected: Option<usize>,
    state: &mut GraphViewState,
    judged: Option<&support_graph::eval::compare::EdgeJudgements>,
    focus: bool,
) -> GraphOutput {
    // Only what can be seen: a column wider than its panel (a narrow window) would draw the
    // graph's right part under the inspector.
    let visible = ui.available_rect_before_wrap().intersect(ui.clip_rect());
    let size = if visible.is_positive() {
        visible.size()
    } else {
        ui.available_size()
    };
    let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
    let painter = painter.with_clip_rect(response.rect);
    if state.zoom <= 0.0 {
        state.zoom = 1.0;
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            state.zoom = (state.zoom * (1.0 + scroll * 0.002)).clamp(0.1, 5.0);
        }
    }
    let r = response.rect;
    let labels: Vec<String> = g
        .vertices
        .iter()
        .map(|v| match &v.colour {
            Some(c) => format!("{} ({c})", v.class),
            None => v.class.clone(),
        })
        .collect();
    // Vertex sizes from their labels at zoom 1; the drawing scales them with the zoom.
    let base_font = FontId::proportional(FONT_SIZE);
    let sizes: Vec<Vec2> = labels
        .iter()
        .map(|l| {
            painter
                .layout_no_wrap(l.clone(), base_font.clone(), Color32::WHITE)
                .size()
                + Vec2::new(10.0, 6.0)
        })
        .collect();
    let (layer, layout_edges) = layout_input(g);
    let focused = if focus {
        selected.and_then(|s| g.vertices.iter().find(|v| v.region == Some(s)))
    } else {
        None
    }
    .map(|v| v.id);
    let keep = focused.map_or_else(|| vec![true; g.vertices.len()], |v| focus_set(g, v));
    let base_rects = match focused {
        None => graph_layout::layered(&layer, &sizes, &layout_edges, r.min, r.width()),
        Some(_) => layered_subset(&layer, &sizes, &layout_edges, &keep, r),
    };
    if state.focus != focused {
        state.focus = focused;
        state.fitted = false;
    }
    if state
        .fitted_size
        .is_some_and(|s| (s - r.size()).abs().max_elem() > 1.0)
    {
        state.fitted = false;
    }
    if !state.fitted {
        (state.zoom, state.pan) = graph_layout::fit(graph_layout::bounds(&base_rects), r);
        state.moved.clear();
        state.fitted = true;
        state.fitted_size = Some(r.size());
    }
    let base: Vec<Pos2> = base_rects.iter().map(Rect::center).collect();
    let centre = r.center();
    let place = |id: usize, state: &GraphViewState| {
        let p = base[id] + state.moved.get(&id).copied().unwrap_or(Vec2::ZERO);
        centre + (p - centre) * state.zoom + state.pan
    };
    let font = FontId::proportional(FONT_SIZE * state.zoom);
    let rects = |state: &GraphViewState| -> Vec<Rect> {
        g.vertices
            .iter()
            .map(|v| {
                if keep[v.id] {
                    Rect::from_center_size(place(v.id, state), sizes[v.id] * state.zoom)
                } else {
                    Rect::NOTHING
                }
            })
            .collect()
    };
    let vertex_at = |p: Pos2, rects: &[Rect]| rects.iter().rposition(|x| x.contains(p));
    let mut out = GraphOutput::default();
    // Dragging: a vertex moves, the background pans; the secondary button (or Shift) drags
    // a support from one vertex to another.
    let support_button =
        ui.input(|i| i.pointer.button_down(egui::PointerButton::Secondary) || i.modifiers.shift);
    if response.drag_started() {
        let current = rects(state);
        let at = response
            .interact_pointer_pos()
            .and_then(|p| vertex_at(p, &current));
        if support_button {
            state.support_from = at;
        } else if let Some(v) = at {
            // The vertex that follows this drag.
            ui.memory_mut(|m| m.data.insert_temp(response.id, Some(v)));
        } else {
            ui.memory_mut(|m| m.data.insert_temp::<Option<usize>>(response.id, None));
        }
    }
    if response.dragged() && state.support_from.is_none() {
        let dragging: Option<usize> = ui.memory(|m| m.data.get_temp(response.id)).flatten();
        let d = response.drag_delta();
        match dragging {
            Some(v) => *state.moved.entry(v).or_insert(Vec2::ZERO) += d / state.zoom,
            None => state.pan += d,
        }
    }
    let current = rects(state);
    state.drawn.clone_from(&current);
    if response.drag_stopped()
        && let Some(from) = state.support_from.take()
        && let Some(to) = response
            .interact_pointer_pos()
            .and_then(|p| vertex_at(p, &current))
        && to != from
    {
        out.support_drag = Some((from, to));
    }
    let pos: Vec<Pos2> = (0..g.vertices.len()).map(|id| place(id, state)).collect();
    for v in g
        .vertices
        .iter()
        .filter(|v| v.kind.is_structure() && keep[v.id] && keep[0])
    {
        painter.line_segment([pos[0], pos[v.id]], Stroke::new(1.0, Color32::GRAY));
    }
    // Focus mode's relation names, drawn over the vertices.
    let mut relation_labels: Vec<(Pos2, Align2, String)> = Vec::new();
    if let Some(f) = focused {
        // Focus mode draws the focused object's relative positions, as seen from it (a
        // relation the other object holds is mirrored: "under" for its "above"): one dashed
        // line per neighbour, named at the neighbour ("above, behind").
        let mut named: std::collections::BTreeMap<usize, Vec<&str>> =
            std::collections::BTreeMap::new();
        for e in &g.relations {
            let (other, relation) = match (e.subject == f, e.object == f) {
                (true, false) => (e.object, e.relation),
                (false, true) => (e.subject, e.relation.mirror()),
                _ => continue,
            };
            if other < pos.len() {
                let words = named.entry(other).or_default();
                if !words.contains(&relation.words()) {
                    words.push(relation.words());
                }
            }
        }
        for (&other, words) in &named {
            let (a, b) = (pos[f], pos[other]);
            painter.extend(egui::Shape::dashed_line(
                &[a, b],
                Stroke::new(1.0, RELATION),
                4.0,
                4.0,
            ));
            // The name sits on the neighbour's side facing the focused vertex, in the gap
            // between rows (above a neighbour in the same row).
            let nb = current[other];
            let label = if nb.center().y < a.y - 1.0 {
                (nb.center_bottom() + Vec2::new(0.0, 1.0), Align2::CENTER_TOP)
            } else {
                (nb.center_top() - Vec2::new(0.0, 1.0), Align2::CENTER_BOTTOM)
            };
            relation_labels.push((label.0, label.1, words.join(", ")));
        }
    } else if focus {
        painter.text(
            r.left_top() + Vec2::new(8.0, 8.0),
            Align2::LEFT_TOP,
            "focus mode: select an object",
            FontId::proportional(FONT_SIZE),
            Color32::GRAY,
        );
    }
    let mut edges: Vec<(usize, usize, SupportType, EdgeLook)> = g
        .supports
        .iter()
        .filter(|e| !e.structural)
        .map(|e| {
            let look = match judged {
                Some(j) if j.right.contains(&(e.supporter, e.supported)) => EdgeLook::Right,
                Some(_) => EdgeLook::Wrong,
                None => EdgeLook::Plain,
            };
            (e.supporter, e.supported, e.support_type, look)
        })
        .collect();
    if let Some(j) = judged {
        edges.extend(
            j.missing
                .iter()
                .map(|&(s, d)| (s, d, SupportType::Below, EdgeLook::Missing)),
        );
    }
    let hovered = response.hover_pos().and_then(|p| vertex_at(p, &current));
    state.hovered = hovered;
    for (s, d, t, look) in edges {
        if s >= pos.len() || d >= pos.len() || !keep[s] || !keep[d] {
            continue;
        }
        let (width, alpha) = match emphasis(s, d, hovered) {
            Emphasis::Normal => (1.5, 1.0),
            Emphasis::Highlighted => (3.0, 1.0),
            Emphasis::Dimmed => (1.0, 0.3),
        };
        let colour = match look {
            EdgeLook::Plain if t == SupportType::Below => BELOW,
            EdgeLook::Plain => BEHIND,
            EdgeLook::Right => RIGHT,
            EdgeLook::Wrong => WRONG,
            EdgeLook::Missing => MISSING,
        }
        .gamma_multiply(alpha);
        // From below the supporter's label to above the supported one's.
        let (a, b) = (
            pos[s] + Vec2::new(0.0, current[s].height() / 2.0),
            pos[d] - Vec2::new(0.0, current[d].height() / 2.0 + 1.0),
        );
        if look == EdgeLook::Missing {
            painter.extend(egui::Shape::dashed_line(
                &[a, b],
                Stroke::new(width, colour),
                6.0,
                4.0,
            ));
        } else {
            arrow(&painter, a, b, Stroke::new(width, colour));
        }
    }
    if let (Some(from), Some(p)) = (state.support_from, response.hover_pos()) {
        arrow(&painter, pos[from], p, Stroke::new(2.0, Color32::YELLOW));
    }
    for v in g.vertices.iter().filter(|v| keep[v.id]) {
        let rect = current[v.id];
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
                    super::paint::SELECTION_COLOUR
                } else {
                    Color32::GRAY
                },
            ),
            StrokeKind::Outside,
        );
        painter.text(
            pos[v.id],
            Align2::CENTER_CENTER,
            &labels[v.id],
            font.clone(),
            Color32::WHITE,
        );
    }
    for (at, align, text) in relation_labels {
        let galley = painter.layout_no_wrap(text, font.clone(), RELATION);
        let rect = align.anchor_size(at, galley.size());
        painter.rect_filled(rect.expand(2.0), 3.0, Color32::from_black_alpha(200));
        painter.galley(rect.min, galley, RELATION);
    }
    if response.clicked() {
        out.clicked = response
            .interact_pointer_pos()
            .and_then(|p| vertex_at(p, &current));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{Emphasis, emphasis};

    #[test]
    fn a_hovered_vertex_highlights_its_own_edges_only() {
        assert_eq!(emphasis(1, 5, None), Emphasis::Normal);
        assert_eq!(emphasis(1, 5, Some(1)), Emphasis::Highlighted, "outgoing");
        assert_eq!(emphasis(1, 5, Some(5)), Emphasis::Highlighted, "incoming");
        assert_eq!(emphasis(1, 5, Some(3)), Emphasis::Dimmed);
    }
}
