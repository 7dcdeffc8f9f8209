//! Class names on the image, placed so that they neither cover each other nor the support
//! arrows: a label that cannot stay on its region's centre moves beside it with a leader line;
//! the label of a region too small to carry one is shown only while the region is hovered or
//! selected. Drawn after the confidence rings, so that the rings lie under the labels.

use egui::{Color32, FontId, Pos2, Rect, Stroke, Vec2};

/// The labels' font size, points.
pub const FONT_SIZE: f32 = 12.0;

/// A region's screen box smaller than this (square points) carries no label unless hovered
/// or selected.
const MIN_AREA: f32 = 400.0;

/// Room around a label's text.
const PAD: Vec2 = Vec2::new(3.0, 1.0);

/// What one region asks for.
#[derive(Clone, Debug)]
pub struct LabelRequest {
    pub region: usize,
    /// The region's centre on screen, where the label goes if it can.
    pub anchor: Pos2,
    /// The text's size on screen.
    pub size: Vec2,
    /// The region's screen box area, square points: larger regions are labelled first.
    pub area: f32,
    pub text: String,
    /// Hovered or selected: labelled whatever its size, and first.
    pub always: bool,
}

/// A label where it is drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct PlacedLabel {
    pub region: usize,
    /// The label's box (its text centred in it).
    pub rect: Rect,
    /// The region's centre: where the leader line starts.
    pub anchor: Pos2,
    /// The label moved off its centre: a line joins it to its region.
    pub leader: bool,
    pub text: String,
}

/// Whether the segment a-b crosses `rect` (Liang-Barsky clipping).
fn segment_hits(a: Pos2, b: Pos2, rect: Rect) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0_f32, 1.0_f32);
    for (p, q) in [
        (-d.x, a.x - rect.min.x),
        (d.x, rect.max.x - a.x),
        (-d.y, a.y - rect.min.y),
        (d.y, rect.max.y - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// Places the labels within `bounds`, largest region first (hovered and selected ones before
/// all): each takes the first of its centre and the spots around it that overlaps no label
/// placed before and crosses no arrow; failing that, the first that overlaps no label (an
/// arrow may cross it); failing that it is left out, unless hovered or selected, which keep
/// their centre. Arrows are screen segments, supported region's centre to supporter's.
#[must_use]
pub fn place(requests: &[LabelRequest], arrows: &[[Pos2; 2]], bounds: Rect) -> Vec<PlacedLabel> {
    let mut order: Vec<&LabelRequest> = requests
        .iter()
        .filter(|r| r.always || r.area >= MIN_AREA)
        .collect();
    order.sort_by(|a, b| {
        b.always
            .cmp(&a.always)
            .then(b.area.total_cmp(&a.area))
            .then(a.region.cmp(&b.region))
    });
    let mut placed: Vec<PlacedLabel> = Vec::new();
    for req in order {
        let size = req.size + 2.0 * PAD;
        let (dx, dy) = (size.x + 2.0, size.y + 2.0);
        let mut spots = vec![Vec2::ZERO];
        for k in 1..=3 {
            let k = k as f32;
            spots.extend([
                Vec2::new(0.0, -k * dy),
                Vec2::new(0.0, k * dy),
                Vec2::new(-k * dx, 0.0),
                Vec2::new(k * dx, 0.0),
                Vec2::new(-k * dx, -k * dy),
                Vec2::new(k * dx, -k * dy),
                Vec2::new(-k * dx, k * dy),
                Vec2::new(k * dx, k * dy),
            ]);
        }
        let rect_at = |o: Vec2| Rect::from_center_size(req.anchor + o, size);
        let free = |rect: &Rect| {
            bounds.contains_rect(*rect) && !placed.iter().any(|p| p.rect.intersects(*rect))
        };
        let clear = |rect: &Rect| !arrows.iter().any(|&[a, b]| segment_hits(a, b, *rect));
        let chosen = spots
            .iter()
            .copied()
            .find(|&o| {
                let r = rect_at(o);
                free(&r) && clear(&r)
            })
            .or_else(|| spots.iter().copied().find(|&o| free(&rect_at(o))))
            .or_else(|| req.always.then_some(Vec2::ZERO));
        if let Some(o) = chosen {
            placed.push(PlacedLabel {
                region: req.region,
                rect: rect_at(o),
                anchor: req.anchor,
                leader: o != Vec2::ZERO,
                text: req.text.clone(),
            });
        }
    }
    placed
}

/// Draws placed labels: a leader line where one moved, a dark box, white text.
pub fn paint(painter: &egui::Painter, labels: &[PlacedLabel]) {
    let font = FontId::proportional(FONT_SIZE);
    for l in labels {
        if l.leader {
            let to = l.rect.clamp(l.anchor);
            painter.line_segment([l.anchor, to], Stroke::new(1.0, Color32::from_gray(220)));
            painter.circle_filled(l.anchor, 2.0, Color32::from_gray(220));
        }
        painter.rect_filled(l.rect, 2.0, Color32::from_black_alpha(160));
        painter.text(
            l.rect.center(),
            egui::Align2::CENTER_CENTER,
            &l.text,
            font.clone(),
            Color32::WHITE,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn req(region: usize, x: f32, y: f32, area: f32, always: bool) -> LabelRequest {
        LabelRequest {
            region,
            anchor: Pos2::new(x, y),
            size: Vec2::new(40.0, 12.0),
            area,
            text: format!("r{region}"),
            always,
        }
    }

    fn bounds() -> Rect {
        Rect::from_min_max(Pos2::ZERO, Pos2::new(400.0, 300.0))
    }

    #[test]
    fn labels_of_nearby_regions_do_not_overlap_and_the_moved_one_has_a_leader() {
        let placed = place(
            &[
                req(0, 100.0, 100.0, 5000.0, false),
                req(1, 105.0, 102.0, 3000.0, false),
                req(2, 98.0, 99.0, 2000.0, false),
            ],
            &[],
            bounds(),
        );
        assert_eq!(placed.len(), 3);
        for (i, a) in placed.iter().enumerate() {
            for b in &placed[i + 1..] {
                assert!(!a.rect.intersects(b.rect), "{a:?} overlaps {b:?}");
            }
        }
        // The largest region keeps its centre; the others move, with a leader line.
        assert_eq!(placed[0].region, 0);
        assert!(!placed[0].leader);
        assert!(placed[1..].iter().all(|p| p.leader));
    }

    #[test]
    fn a_small_region_is_labelled_only_when_hovered_or_selected() {
        let small = req(4, 200.0, 150.0, 100.0, false);
        assert!(place(std::slice::from_ref(&small), &[], bounds()).is_empty());
        let hovered = LabelRequest {
            always: true,
            ..small
        };
        let placed = place(&[hovered], &[], bounds());
        assert_eq!(placed.len(), 1);
        assert_eq!(placed[0].rect.center(), Pos2::new(200.0, 150.0));
    }

    #[test]
    fn a_label_moves_off_an_arrow_through_its_centre() {
        let arrow = [Pos2::new(0.0, 100.0), Pos2::new(400.0, 100.0)];
        let placed = place(&[req(0, 200.0, 100.0, 5000.0, false)], &[arrow], bounds());
        assert_eq!(placed.len(), 1);
        assert!(placed[0].leader);
        assert!(!segment_hits(arrow[0], arrow[1], placed[0].rect));
        // Where every spot is crossed, the label stays in the free spot nearest its centre.
        let walls: Vec<[Pos2; 2]> = (0..30)
            .map(|k| {
                let y = k as f32 * 10.0;
                [Pos2::new(0.0, y), Pos2::new(400.0, y)]
            })
            .collect();
        let placed = place(&[req(0, 200.0, 100.0, 5000.0, false)], &walls, bounds());
        assert_eq!(placed[0].rect.center(), Pos2::new(200.0, 100.0));
    }

    #[test]
    fn segments_are_tested_against_boxes() {
        let r = Rect::from_min_max(Pos2::new(10.0, 10.0), Pos2::new(20.0, 20.0));
        assert!(segment_hits(Pos2::new(0.0, 15.0), Pos2::new(30.0, 15.0), r));
        assert!(segment_hits(
            Pos2::new(12.0, 12.0),
            Pos2::new(13.0, 13.0),
            r
        ));
        assert!(!segment_hits(Pos2::new(0.0, 0.0), Pos2::new(30.0, 5.0), r));
        assert!(!segment_hits(Pos2::new(0.0, 30.0), Pos2::new(5.0, 0.0), r));
    }
}
