//! Painting helpers the views share: the support colours, the selection colour and the
//! support arrow.

use egui::{Color32, Pos2, Stroke, Vec2};

/// A support from below.
pub const BELOW: Color32 = Color32::from_rgb(40, 200, 60);
/// A support from behind.
pub const BEHIND: Color32 = Color32::from_rgb(60, 140, 255);
/// The selected vertex's outline: magenta, which no confidence ring (red through yellow to
/// green, [`super::confidence_view::colour`]) takes.
pub const SELECTION_COLOUR: Color32 = Color32::from_rgb(255, 80, 255);

/// An arrow from `from` to `to` with a head of fixed size (egui's own scales its head with
/// the length).
pub fn arrow(painter: &egui::Painter, from: Pos2, to: Pos2, stroke: Stroke) {
    let d = to - from;
    let len = d.length();
    if len < 1.0 {
        return;
    }
    let dir = d / len;
    let head = 8.0_f32.min(len / 2.0);
    let normal = Vec2::new(-dir.y, dir.x);
    painter.line_segment([from, to], stroke);
    painter.line_segment([to, to - dir * head + normal * head * 0.5], stroke);
    painter.line_segment([to, to - dir * head - normal * head * 0.5], stroke);
}
