//! Edits of pixels: the cut and the brush ([`PixelEdit`]), an object's pixels, pixel runs.

use crate::regions::{Region, RegionConfig};

use super::edit::{Edit, EditError};
use super::model::{AnnotatedObject, Annotation, runs_within, to_runs};

/// An edit of pixels ([`Annotation::apply_pixel_edit`]): it needs the regions the annotation
/// names and the image size.
#[derive(Clone, Debug, PartialEq)]
pub enum PixelEdit {
    /// Cut `object` along a drawn line (image points, pixels): the largest piece left keeps
    /// the object (its id, supporter and everything it supports, the cut's own pixels); the
    /// other pieces become a new object of the same class, colour and supporter.
    Split { object: usize, cut: Vec<[f64; 2]> },
    /// The brush: every pixel within `radius` of the stroke (image points) moves to
    /// `object`, whichever object had it. An object left without pixels is deleted, as by
    /// [`Edit::Delete`] (what it supported becomes unknown).
    Paint {
        object: usize,
        stroke: Vec<[f64; 2]>,
        radius: f64,
    },
}

impl Annotation {
    /// Pixels of the live objects' parts, which a drawn box does not take.
    pub(super) fn parts_taken(&self, base: &[Region], n_pixels: usize) -> Vec<bool> {
        let mut taken = vec![false; n_pixels];
        if self.live_objects().any(|(_, o)| o.drawn_box.is_some()) {
            for (_, o) in self.live_objects() {
                for p in o.parts.iter().filter_map(|&r| base.get(r)) {
                    for &px in &p.pixels {
                        if let Some(t) = taken.get_mut(px as usize) {
                            *t = true;
                        }
                    }
                }
            }
        }
        taken
    }

    /// Every object's pixels (none for a deleted one), ascending; `width` and `n_pixels` of
    /// the image the base regions were found in.
    #[must_use]
    pub fn object_pixels(&self, base: &[Region], width: usize, n_pixels: usize) -> Vec<Vec<u32>> {
        let taken = self.parts_taken(base, n_pixels);
        self.objects
            .iter()
            .map(|o| {
                if o.deleted {
                    Vec::new()
                } else {
                    pixels_of(o, base, &taken, width)
                }
            })
            .collect()
    }

    /// Gives object `k` exactly `pixels` (ascending), recording what it took and gave away
    /// against its parts and box.
    pub(super) fn set_pixels(
        &mut self,
        k: usize,
        pixels: &[u32],
        base: &[Region],
        taken: &[bool],
        w: usize,
    ) {
        let own = base_pixels(&self.objects[k], base, taken, w);
        let now: std::collections::BTreeSet<u32> = pixels.iter().copied().collect();
        let own_set: std::collections::BTreeSet<u32> = own.iter().copied().collect();
        let added: Vec<u32> = pixels
            .iter()
            .copied()
            .filter(|p| !own_set.contains(p))
            .collect();
        let removed: Vec<u32> = own.into_iter().filter(|p| !now.contains(p)).collect();
        let o = &mut self.objects[k];
        o.added = to_runs(&added);
        o.removed = to_runs(&removed);
    }

    /// Applies a cut or a brush stroke over the regions `base` the annotation names, in an
    /// image of `width` x `height`; on an error nothing has changed. Returns the new object
    /// of a split.
    pub fn apply_pixel_edit(
        &mut self,
        edit: &PixelEdit,
        base: &[Region],
        width: u32,
        height: u32,
    ) -> Result<Option<usize>, EditError> {
        let (w, h) = (width as usize, height as usize);
        let taken = self.parts_taken(base, w * h);
        match edit {
            PixelEdit::Split { object, cut } => {
                let o = self.live(*object)?;
                let pixels = pixels_of(o, base, &taken, w);
                let line = line_pixels(cut, 0.0, w, h);
                let pieces = cut_pieces(&pixels, &line, w, h);
                // The largest piece keeps the object; pieces of fewer pixels than a region
                // needs stay with it too.
                let min = RegionConfig::default().min_pixels;
                let mut new: Vec<u32> = pieces
                    .iter()
                    .skip(1)
                    .filter(|p| p.len() >= min)
                    .flatten()
                    .copied()
                    .collect();
                if new.is_empty() {
                    return Err(EditError::CutDoesNotDivide(*object));
                }
                new.sort_unstable();
                let new_set: std::collections::BTreeSet<u32> = new.iter().copied().collect();
                let kept: Vec<u32> = pixels
                    .into_iter()
                    .filter(|p| !new_set.contains(p))
                    .collect();
                let mut part = self.objects[*object].clone();
                // The dataset named further supporters for the object, not for the new piece.
                part.other_supporters = Vec::new();
                part.parts = Vec::new();
                part.drawn_box = None;
                part.added = to_runs(&new);
                part.removed = Vec::new();
                self.set_pixels(*object, &kept, base, &taken, w);
                self.objects.push(part);
                self.provenance.edited = true;
                Ok(Some(self.objects.len() - 1))
            }
            PixelEdit::Paint {
                object,
                stroke,
                radius,
            } => {
                self.live(*object)?;
                let painted = line_pixels(stroke, radius.max(0.0), w, h);
                if painted.is_empty() {
                    return Err(EditError::EmptyStroke);
                }
                let set: std::collections::BTreeSet<u32> = painted.iter().copied().collect();
                let current = self.object_pixels(base, w, w * h);
                let mut emptied = Vec::new();
                for (k, pixels) in current.iter().enumerate() {
                    if k == *object || !pixels.iter().any(|p| set.contains(p)) {
                        continue;
                    }
                    let left: Vec<u32> = pixels
                        .iter()
                        .copied()
                        .filter(|p| !set.contains(p))
                        .collect();
                    if left.is_empty() {
                        emptied.push(k);
                    }
                    self.set_pixels(k, &left, base, &taken, w);
                }
                let mut mine = current[*object].clone();
                mine.extend(painted);
                mine.sort_unstable();
                mine.dedup();
                self.set_pixels(*object, &mine, base, &taken, w);
                for k in emptied {
                    self.apply(&Edit::Delete { object: k })?;
                }
                self.provenance.edited = true;
                Ok(None)
            }
        }
    }
}

/// An object's pixels from its parts and its drawn box alone (the box takes the pixels
/// in it that no live object's part has), ascending.
pub(super) fn base_pixels(
    o: &AnnotatedObject,
    base: &[Region],
    taken: &[bool],
    w: usize,
) -> Vec<u32> {
    let n_pixels = taken.len();
    let mut pixels: Vec<u32> = o
        .parts
        .iter()
        .filter_map(|&r| base.get(r))
        .flat_map(|r| r.pixels.iter().copied())
        .collect();
    if let Some([x0, y0, x1, y1]) = o.drawn_box {
        let h = n_pixels / w.max(1);
        let clamp = |v: f64, hi: usize| (v.max(0.0) as usize).min(hi);
        for y in clamp(y0, h)..clamp(y1, h) {
            for x in clamp(x0, w)..clamp(x1, w) {
                let p = y * w + x;
                if !taken[p] {
                    pixels.push(p as u32);
                }
            }
        }
    }
    pixels.sort_unstable();
    pixels.dedup();
    pixels
}

/// An object's pixels: those of its parts and box, less what it gave away, plus what it
/// took ([`AnnotatedObject::added`], [`AnnotatedObject::removed`]), ascending.
pub(super) fn pixels_of(
    o: &AnnotatedObject,
    base: &[Region],
    taken: &[bool],
    w: usize,
) -> Vec<u32> {
    let mut pixels = base_pixels(o, base, taken, w);
    // Runs are kept to the image (`taken` has a flag a pixel): a hand-edited file's run past
    // it would index out of the frame, a huge count take gigabytes.
    let n = taken.len();
    if !o.removed.is_empty() {
        let removed: std::collections::BTreeSet<u32> =
            runs_within(&o.removed, n).into_iter().collect();
        pixels.retain(|p| !removed.contains(p));
    }
    if !o.added.is_empty() {
        pixels.extend(runs_within(&o.added, n));
        pixels.sort_unstable();
        pixels.dedup();
    }
    pixels
}

/// The pixels of a `width` x `height` image whose centre lies within `radius` of the polyline
/// through `points` (image coordinates, pixel (x, y) spanning x..x+1), or, with radius 0,
/// the pixels the line passes through (an 8-connected line, which no 4-connected path
/// crosses). Ascending.
#[must_use]
pub fn line_pixels(points: &[[f64; 2]], radius: f64, width: usize, height: usize) -> Vec<u32> {
    let mut out = std::collections::BTreeSet::new();
    let points: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    let segments: Vec<([f64; 2], [f64; 2])> = if points.len() == 1 {
        vec![(points[0], points[0])]
    } else {
        points.windows(2).map(|s| (s[0], s[1])).collect()
    };
    let mut put = |x: f64, y: f64| {
        if x >= 0.0 && y >= 0.0 && (x as usize) < width && (y as usize) < height {
            out.insert((y as usize * width + x as usize) as u32);
        }
    };
    for (a, b) in segments {
        if radius <= 0.0 {
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let steps = (len * 4.0).ceil().max(1.0) as usize;
            for i in 0..=steps {
                let t = i as f64 / steps as f64;
                put(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            }
            continue;
        }
        let (x0, x1) = (a[0].min(b[0]) - radius, a[0].max(b[0]) + radius);
        let (y0, y1) = (a[1].min(b[1]) - radius, a[1].max(b[1]) + radius);
        let d = [b[0] - a[0], b[1] - a[1]];
        let dd = d[0] * d[0] + d[1] * d[1];
        for y in (y0.floor().max(0.0) as usize)..=(y1.ceil().max(0.0) as usize).min(height) {
            for x in (x0.floor().max(0.0) as usize)..=(x1.ceil().max(0.0) as usize).min(width) {
                let c = [x as f64 + 0.5, y as f64 + 0.5];
                let t = if dd > 0.0 {
                    (((c[0] - a[0]) * d[0] + (c[1] - a[1]) * d[1]) / dd).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let q = [a[0] + t * d[0], a[1] + t * d[1]];
                if (c[0] - q[0]).powi(2) + (c[1] - q[1]).powi(2) <= radius * radius {
                    put(c[0], c[1]);
                }
            }
        }
    }
    out.into_iter().collect()
}

/// The 4-connected pieces of `pixels` once the pixels of `line` are taken out, largest first
/// (ties: the one with the lowest pixel first); the line's own pixels of the object join the
/// largest piece.
pub(super) fn cut_pieces(
    pixels: &[u32],
    line: &[u32],
    width: usize,
    height: usize,
) -> Vec<Vec<u32>> {
    let inside: std::collections::BTreeSet<u32> = pixels.iter().copied().collect();
    let cut: std::collections::BTreeSet<u32> = line.iter().copied().collect();
    let mut seen = std::collections::BTreeSet::new();
    let mut pieces: Vec<Vec<u32>> = Vec::new();
    for &start in pixels {
        if cut.contains(&start) || !seen.insert(start) {
            continue;
        }
        let mut piece = vec![start];
        let mut stack = vec![start];
        while let Some(p) = stack.pop() {
            let (x, y) = (p as usize % width, p as usize / width);
            let mut next = Vec::with_capacity(4);
            if x > 0 {
                next.push(p - 1);
            }
            if x + 1 < width {
                next.push(p + 1);
            }
            if y > 0 {
                next.push(p - width as u32);
            }
            if y + 1 < height {
                next.push(p + width as u32);
            }
            for q in next {
                if inside.contains(&q) && !cut.contains(&q) && seen.insert(q) {
                    piece.push(q);
                    stack.push(q);
                }
            }
        }
        piece.sort_unstable();
        pieces.push(piece);
    }
    pieces.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    let on_line: Vec<u32> = pixels.iter().copied().filter(|p| cut.contains(p)).collect();
    match pieces.first_mut() {
        Some(first) => {
            first.extend(on_line);
            first.sort_unstable();
        }
        None if !on_line.is_empty() => pieces.push(on_line),
        None => {}
    }
    pieces
}
