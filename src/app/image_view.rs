//! The image view: RGB, colour-mapped depth or labels, with zoom and pan, and overlays that
//! toggle: region outlines coloured by class, boxes, class names, and support arrows from the
//! supported region to its supporter (green from below, blue from behind, a cross for a
//! hidden supporter), as in the paper's figures.

use egui::{Color32, FontId, Pos2, Rect, Sense, Stroke, StrokeKind, TextureHandle, Vec2};
use support_graph::frame::colour::class_colour;
use support_graph::frame::support::SupportType;
use support_graph::regions::truth::RegionSupporter;

use super::labels::{self, LabelRequest, PlacedLabel};
use super::paint::{BEHIND, BELOW, arrow};
use super::worker::FrameResult;

/// Which picture of the frame is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Channel {
    Rgb,
    Depth,
    Labels,
}

/// The overlays that are on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Overlays {
    pub outlines: bool,
    pub boxes: bool,
    pub class_names: bool,
    pub arrows: bool,
}

impl Default for Overlays {
    fn default() -> Self {
        Self {
            outlines: true,
            boxes: false,
            class_names: true,
            arrows: true,
        }
    }
}

/// Zoom and pan of the image view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewTransform {
    pub zoom: f32,
    pub pan: Vec2,
    /// Where image pixel (0, 0) was last drawn on screen, and the pixel's size.
    pub screen: Option<(Pos2, f32)>,
}

impl Default for ViewTransform {
    fn default() -> Self {
        Self {
            zoom: 1.0,
            pan: Vec2::ZERO,
            screen: None,
        }
    }
}

/// The textures of a frame, made once per frame change.
pub struct FrameTextures {
    pub rgb: TextureHandle,
    pub depth: TextureHandle,
    pub labels: TextureHandle,
    pub outlines: TextureHandle,
}

fn colour_image(img: &image::RgbImage) -> egui::ColorImage {
    egui::ColorImage::from_rgb([img.width() as usize, img.height() as usize], img.as_raw())
}

impl FrameTextures {
    pub fn new(ctx: &egui::Context, r: &FrameResult) -> Self {
        let opts = egui::TextureOptions::NEAREST;
        let labels = r.frame.labels.as_ref().map_or_else(
            || image::RgbImage::new(r.frame.width(), r.frame.height()),
            support_graph::frame::colour::label_image,
        );
        let outlines = outline_image(r);
        Self {
            rgb: ctx.load_texture("rgb", colour_image(&r.frame.rgb), opts),
            depth: ctx.load_texture(
                "depth",
                colour_image(&support_graph::frame::colour::depth_image(&r.frame.depth)),
                opts,
            ),
            labels: ctx.load_texture("labels", colour_image(&labels), opts),
            outlines: ctx.load_texture("outlines", outlines, opts),
        }
    }

    /// Redraws the outlines after the regions changed (an edit).
    pub fn update_outlines(&mut self, r: &FrameResult) {
        self.outlines
            .set(outline_image(r), egui::TextureOptions::NEAREST);
    }
}

/// Outlines: pixels with a 4-neighbour in another region, in the region's class colour.
fn outline_image(r: &FrameResult) -> egui::ColorImage {
    let w = r.frame.width() as usize;
    let h = r.frame.height() as usize;
    {
        let mut outline = vec![Color32::TRANSPARENT; w * h];
        for y in 0..h {
            for x in 0..w {
                let o = r.owner[y * w + x];
                if o == u32::MAX {
                    continue;
                }
                let edge = (x + 1 < w && r.owner[y * w + x + 1] != o)
                    || (y + 1 < h && r.owner[(y + 1) * w + x] != o)
                    || (x > 0 && r.owner[y * w + x - 1] != o)
                    || (y > 0 && r.owner[(y - 1) * w + x] != o);
                if edge {
                    let c = r
                        .regions
                        .get(o as usize)
                        .map_or([255, 255, 255], |reg| class_colour(reg.class));
                    outline[y * w + x] = Color32::from_rgb(c[0], c[1], c[2]);
                }
            }
        }
        egui::ColorImage::new([w, h], outline)
    }
}

/// The centre of a region's pixels, in image pixels.
pub fn centre(r: &support_graph::regions::Region, width: u32) -> Pos2 {
    let n = r.pixels.len().max(1) as f32;
    let (mut sx, mut sy) = (0.0, 0.0);
    for &p in &r.pixels {
        sx += (p % width) as f32;
        sy += (p / width) as f32;
    }
    Pos2::new(sx / n, sy / n)
}

/// What the user did in the image view.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImageOutput {
    pub hovered: Option<usize>,
    pub clicked: Option<usize>,
    /// A drag from the first region onto the second: "this rests on that".
    pub support_drag: Option<(usize, usize)>,
    /// A box drawn in draw mode, [x0, y0, x1, y1] in pixels.
    pub drawn_box: Option<[f64; 4]>,
    /// A line drawn with the cut or the brush ([`DragState::stroke_tool`]), image points.
    pub stroke: Option<Vec<[f64; 2]>>,
    /// The class names, placed: the caller draws them over whatever it draws on the image
    /// ([`labels::paint`]).
    pub labels: Vec<PlacedLabel>,
}

/// Where a drag on the image started (kept between frames of the UI).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DragState {
    /// The app's cut or brush is on: a drag draws a line (its radius in image pixels drawn
    /// around it, 0 for a cut).
    pub stroke_tool: Option<f32>,
    /// The image points of the line being drawn.
    pub stroke: Vec<Pos2>,
    /// The region a support drag started on.
    pub from_region: Option<usize>,
    /// The image point a box drag started at.
    pub box_start: Option<Pos2>,
    /// The last screen point the pointer was seen at during the drag (the pointer may be
    /// gone when the button is released).
    pub last: Option<Pos2>,
}

/// The class names of the regions placed on screen ([`labels::place`]): around the regions'
/// centres, clear of the support arrows where those are drawn, those of `always` (the
/// selected and the hovered region) whatever their size.
fn class_labels(
    painter: &egui::Painter,
    r: &FrameResult,
    (centres, to_screen): (&[Pos2], &dyn Fn(Pos2) -> Pos2),
    arrows_drawn: bool,
    always: [Option<usize>; 2],
    bounds: Rect,
) -> Vec<PlacedLabel> {
    let cl = support_graph::frame::classes::ClassList::builtin();
    let font = FontId::proportional(labels::FONT_SIZE);
    let requests: Vec<LabelRequest> = r
        .regions
        .iter()
        .map(|reg| {
            let text = cl.working_name(reg.class).to_owned();
            let size = painter
                .layout_no_wrap(text.clone(), font.clone(), Color32::WHITE)
                .size();
            let b = Rect::from_min_max(
                to_screen(Pos2::new(reg.bbox.x0 as f32, reg.bbox.y0 as f32)),
                to_screen(Pos2::new(reg.bbox.x1 as f32, reg.bbox.y1 as f32)),
            );
            LabelRequest {
                region: reg.id,
                anchor: to_screen(centres[reg.id]),
                size,
                area: b.area(),
                text,
                always: always.contains(&Some(reg.id)),
            }
        })
        .collect();
    let arrows: Vec<[Pos2; 2]> = if arrows_drawn {
        r.supporters
            .iter()
            .enumerate()
            .filter_map(|(k, s)| match *s {
                RegionSupporter::Region { region, .. } => Some([
                    to_screen(*centres.get(k)?),
                    to_screen(*centres.get(region)?),
                ]),
                _ => None,
            })
            .collect()
    } else {
        Vec::new()
    };
    labels::place(&requests, &arrows, bounds)
}

/// Draws the view. The primary button drags a support from a region to its supporter (or,
/// with `draw` on, a box for a new object); the secondary or middle button pans; the wheel
/// zooms.
// Long: one immediate-mode pass that reads the pointer (pan, zoom, drags, the brush and
// the cut) and then paints the image, masks, arrows and labels over it.
#[allow(clippy::too_many_arguments)]
pub fn show(
    ui: &mut egui::Ui,
    r: &FrameResult,
    tex: &FrameTextures,
    channel: Channel,
    overlays: Overlays,
    view: &mut ViewTransform,
    selected: Option<usize>,
    drag: &mut DragState,
    draw: bool,
) -> ImageOutput {
    let size = ui.available_size();
    let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
    let (w, h) = (r.frame.width() as f32, r.frame.height() as f32);
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            view.zoom = (view.zoom * (1.0 + scroll * 0.002)).clamp(0.2, 20.0);
        }
    }
    let primary = ui.input(|i| i.pointer.primary_down() || i.pointer.primary_released());
    if !primary {
        view.pan += response.drag_delta();
    }
    let fit = (response.rect.width() / w).min(response.rect.height() / h);
    let scale = fit * view.zoom;
    let origin = response.rect.center() - Vec2::new(w, h) * scale / 2.0 + view.pan;
    view.screen = Some((origin, scale));
    let to_screen = |p: Pos2| origin + p.to_vec2() * scale;
    let rect = Rect::from_min_size(origin, Vec2::new(w, h) * scale);
    let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
    let texture = match channel {
        Channel::Rgb => &tex.rgb,
        Channel::Depth => &tex.depth,
        Channel::Labels => &tex.labels,
    };
    let painter = painter.with_clip_rect(response.rect);
    painter.image(texture.id(), rect, uv, Color32::WHITE);
    if overlays.outlines {
        painter.image(tex.outlines.id(), rect, uv, Color32::WHITE);
    }
    let cl = support_graph::frame::classes::ClassList::builtin();
    let centres: Vec<Pos2> = r
        .regions
        .iter()
        .map(|reg| centre(reg, r.frame.width()))
        .collect();
    for reg in &r.regions {
        let c = class_colour(reg.class);
        let colour = Color32::from_rgb(c[0], c[1], c[2]);
        let b = Rect::from_min_max(
            to_screen(Pos2::new(reg.bbox.x0 as f32, reg.bbox.y0 as f32)),
            to_screen(Pos2::new(reg.bbox.x1 as f32, reg.bbox.y1 as f32)),
        );
        let is_selected = selected == Some(reg.id);
        if overlays.boxes || is_selected {
            painter.rect_stroke(
                b,
                0.0,
                Stroke::new(if is_selected { 3.0 } else { 1.0 }, colour),
                StrokeKind::Inside,
            );
        }
    }
    if overlays.arrows {
        for (k, s) in r.supporters.iter().enumerate() {
            let Some(&c) = centres.get(k) else { continue };
            let from = to_screen(c);
            match *s {
                RegionSupporter::Region {
                    region,
                    support_type,
                } => {
                    let Some(&t) = centres.get(region) else {
                        continue;
                    };
                    let to = to_screen(t);
                    let colour = if support_type == SupportType::Below {
                        BELOW
                    } else {
                        BEHIND
                    };
                    arrow(&painter, from, to, Stroke::new(2.0, colour));
                }
                RegionSupporter::Hidden { .. } => {
                    let d = 6.0;
                    let s = Stroke::new(2.0, Color32::RED);
                    painter.line_segment([from + Vec2::new(-d, -d), from + Vec2::new(d, d)], s);
                    painter.line_segment([from + Vec2::new(-d, d), from + Vec2::new(d, -d)], s);
                }
                _ => {}
            }
        }
    }
    let region_at = |pos: Pos2| {
        let p = (pos - origin) / scale;
        if p.x < 0.0 || p.y < 0.0 || p.x >= w || p.y >= h {
            return None;
        }
        let o = r.owner[p.y as usize * r.frame.width() as usize + p.x as usize];
        (o != u32::MAX).then_some(o as usize)
    };
    let hovered = response.hover_pos().and_then(region_at);
    let mut out = ImageOutput::default();
    if overlays.class_names {
        out.labels = class_labels(
            &painter,
            r,
            (&centres, &to_screen),
            overlays.arrows,
            [selected, hovered],
            response.rect,
        );
    }
    let to_image = |pos: Pos2| {
        let p = (pos - origin) / scale;
        Pos2::new(p.x.clamp(0.0, w), p.y.clamp(0.0, h))
    };
    if response.drag_started() && primary {
        // Where the button went down: egui tells a drag only once the pointer has moved past
        // its threshold, by when it may be over another region.
        let at = ui
            .input(|i| i.pointer.press_origin())
            .or(response.interact_pointer_pos());
        if drag.stroke_tool.is_some() {
            drag.stroke = at.map(to_image).into_iter().collect();
        } else if draw {
            drag.box_start = at.map(to_image);
        } else {
            drag.from_region = at.and_then(region_at);
        }
    }
    let pointer = response.interact_pointer_pos().or(response.hover_pos());
    if pointer.is_some() && (drag.from_region.is_some() || drag.box_start.is_some()) {
        drag.last = pointer;
    }
    if let (Some(radius), false, Some(p)) = (drag.stroke_tool, drag.stroke.is_empty(), pointer)
        && response.dragged()
    {
        let p = to_image(p);
        if drag.stroke.last().is_none_or(|q| q.distance(p) >= 1.0) {
            drag.stroke.push(p);
        }
        let line: Vec<Pos2> = drag.stroke.iter().map(|&q| to_screen(q)).collect();
        let width = (2.0 * radius * scale).max(2.0);
        painter.add(egui::Shape::line(
            line,
            Stroke::new(width, Color32::from_rgba_unmultiplied(255, 255, 0, 140)),
        ));
    }
    if let (Some(from), Some(p)) = (drag.from_region, pointer)
        && let Some(&c) = centres.get(from)
    {
        arrow(&painter, to_screen(c), p, Stroke::new(2.5, Color32::YELLOW));
    }
    if let (Some(a), Some(p)) = (drag.box_start, pointer) {
        let b = to_image(p);
        painter.rect_stroke(
            Rect::from_two_pos(to_screen(a), to_screen(b)),
            0.0,
            Stroke::new(2.0, Color32::YELLOW),
            StrokeKind::Inside,
        );
    }
    if response.drag_stopped() {
        if !drag.stroke.is_empty() {
            let line = std::mem::take(&mut drag.stroke);
            out.stroke = Some(
                line.iter()
                    .map(|p| [f64::from(p.x), f64::from(p.y)])
                    .collect(),
            );
        }
        let end = drag.last.take();
        if let Some(from) = drag.from_region.take()
            && let Some(to) = end.and_then(region_at)
            && to != from
        {
            out.support_drag = Some((from, to));
        }
        if let (Some(a), Some(p)) = (drag.box_start.take(), end) {
            let b = to_image(p);
            out.drawn_box = Some([
                f64::from(a.x.min(b.x)),
                f64::from(a.y.min(b.y)),
                f64::from(a.x.max(b.x)),
                f64::from(a.y.max(b.y)),
            ]);
        }
    }
    // Hovering a region names its class, supporter and support type.
    let response = match hovered.and_then(|h| r.regions.get(h)) {
        Some(reg) => {
            let supporter = r.supporters.get(reg.id).map_or_else(
                || "not inferred".to_owned(),
                |s| match *s {
                    RegionSupporter::Region {
                        region,
                        support_type,
                    } => format!(
                        "on {} ({region}), from {}",
                        r.regions
                            .get(region)
                            .map_or("?", |x| cl.working_name(x.class)),
                        support_type.name()
                    ),
                    RegionSupporter::Hidden { support_type } => {
                        format!("hidden supporter, from {}", support_type.name())
                    }
                    RegionSupporter::Floor => "the floor".to_owned(),
                    RegionSupporter::Unknown => "unknown".to_owned(),
                },
            );
            response.on_hover_text(format!(
                "{} ({}): {supporter}",
                cl.working_name(reg.class),
                reg.id
            ))
        }
        None => response,
    };
    if response.clicked() {
        out.clicked = response.interact_pointer_pos().and_then(region_at);
    }
    out.hovered = hovered;
    out
}
