//! SLIC superpixels (Achanta et al. 2012) on colour plus depth: k-means in (L, a, b, depth,
//! x, y) restricted to 2S x 2S windows around grid-seeded centres, then a connectivity pass
//! that merges fragments into a neighbour. No maintained crate offers SLIC with a depth
//! channel, so it is written here.

use crate::frame::DepthMap;

/// SLIC settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SlicConfig {
    /// Grid step S in pixels (superpixel size about S x S).
    pub step: usize,
    /// Compactness m: weight of the spatial distance against colour.
    pub compactness: f64,
    /// Lab units per metre of depth difference.
    pub depth_weight: f64,
    pub iterations: usize,
}

impl Default for SlicConfig {
    fn default() -> Self {
        Self {
            step: 12,
            compactness: 5.0,
            depth_weight: 40.0,
            iterations: 5,
        }
    }
}

/// A superpixel label per pixel (row-major), 0..count.
#[derive(Clone, Debug)]
pub struct Superpixels {
    pub width: u32,
    pub height: u32,
    pub labels: Vec<u32>,
    pub count: usize,
}

/// CIELAB (D65) of an sRGB pixel, in single precision ([`crate::frame::colour::lab`]).
#[must_use]
pub fn lab(rgb: [u8; 3]) -> [f32; 3] {
    let l = crate::frame::colour::lab(rgb);
    [l[0] as f32, l[1] as f32, l[2] as f32]
}

/// Computes superpixels of an RGB image with its depth (missing depth leaves the depth term out).
#[must_use]
pub fn slic(rgb: &image::RgbImage, depth: &DepthMap, cfg: &SlicConfig) -> Superpixels {
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let s = cfg.step.max(2);
    // Lab colour via a 4096-entry table of quantised RGB would be faster; direct is fine here.
    let feats: Vec<[f32; 4]> = rgb
        .pixels()
        .zip(&depth.metres)
        .map(|(p, &d)| {
            let l = lab(p.0);
            let dz = if d.is_finite() && d > 0.0 {
                d * cfg.depth_weight as f32
            } else {
                f32::NAN
            };
            [l[0], l[1], l[2], dz]
        })
        .collect();
    // Centres: (L, a, b, depth, x, y).
    let mut centres: Vec<[f32; 6]> = Vec::new();
    let mut y = s / 2;
    while y < h {
        let mut x = s / 2;
        while x < w {
            let f = feats[y * w + x];
            centres.push([f[0], f[1], f[2], f[3], x as f32, y as f32]);
            x += s;
        }
        y += s;
    }
    let mut labels = vec![u32::MAX; w * h];
    let mut dist = vec![f32::INFINITY; w * h];
    let spatial = (cfg.compactness / s as f64).powi(2) as f32;
    for _ in 0..cfg.iterations {
        dist.fill(f32::INFINITY);
        for (k, c) in centres.iter().enumerate() {
            let (cx, cy) = (c[4] as i64, c[5] as i64);
            let (x0, x1) = (
                (cx - s as i64).max(0) as usize,
                ((cx + s as i64) as usize).min(w - 1),
            );
            let (y0, y1) = (
                (cy - s as i64).max(0) as usize,
                ((cy + s as i64) as usize).min(h - 1),
            );
            for yy in y0..=y1 {
                let row = yy * w;
                let dy = yy as f32 - c[5];
                for xx in x0..=x1 {
                    let f = &feats[row + xx];
                    let dl = f[0] - c[0];
                    let da = f[1] - c[1];
                    let db = f[2] - c[2];
                    let dd = f[3] - c[3];
                    let dd2 = if dd.is_finite() { dd * dd } else { 0.0 };
                    let dx = xx as f32 - c[4];
                    let d = dl * dl + da * da + db * db + dd2 + spatial * (dx * dx + dy * dy);
                    if d < dist[row + xx] {
                        dist[row + xx] = d;
                        labels[row + xx] = k as u32;
                    }
                }
            }
        }
        // Update centres (the depth mean over pixels that have depth).
        let mut acc = vec![[0.0_f64; 8]; centres.len()];
        for (y, (row, frow)) in labels
            .chunks_exact(w)
            .zip(feats.chunks_exact(w))
            .enumerate()
        {
            let yf = y as f64;
            for ((x, &l), f) in row.iter().enumerate().zip(frow) {
                if l == u32::MAX {
                    continue;
                }
                let a = &mut acc[l as usize];
                a[0] += f64::from(f[0]);
                a[1] += f64::from(f[1]);
                a[2] += f64::from(f[2]);
                if f[3].is_finite() {
                    a[3] += f64::from(f[3]);
                    a[7] += 1.0;
                }
                a[4] += x as f64;
                a[5] += yf;
                a[6] += 1.0;
            }
        }
        for (c, a) in centres.iter_mut().zip(&acc) {
            if a[6] > 0.0 {
                let n = a[6];
                let d = if a[7] > 0.0 {
                    (a[3] / a[7]) as f32
                } else {
                    f32::NAN
                };
                *c = [
                    (a[0] / n) as f32,
                    (a[1] / n) as f32,
                    (a[2] / n) as f32,
                    d,
                    (a[4] / n) as f32,
                    (a[5] / n) as f32,
                ];
            }
        }
    }
    enforce_connectivity(&mut labels, w, h, s * s / 4)
}

/// Relabels into 4-connected components numbered 0..count; components under `min_size` join
/// the previous adjacent component.
fn enforce_connectivity(labels: &mut [u32], w: usize, h: usize, min_size: usize) -> Superpixels {
    let mut out = vec![u32::MAX; w * h];
    let mut next = 0_u32;
    let mut stack = Vec::new();
    let mut comp = Vec::new();
    for start in 0..w * h {
        if out[start] != u32::MAX {
            continue;
        }
        let l = labels[start];
        // An adjacent, already numbered component to merge small fragments into.
        let (sx, sy) = (start % w, start / w);
        let adjacent = [(sx > 0).then(|| start - 1), (sy > 0).then(|| start - w)]
            .into_iter()
            .flatten()
            .map(|q| out[q])
            .find(|&v| v != u32::MAX);
        comp.clear();
        stack.push(start);
        out[start] = next;
        while let Some(p) = stack.pop() {
            comp.push(p);
            let (x, y) = (p % w, p / w);
            let mut visit = |q: usize| {
                if out[q] == u32::MAX && labels[q] == l {
                    out[q] = next;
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
        match adjacent {
            Some(a) if comp.len() < min_size => {
                for &p in &comp {
                    out[p] = a;
                }
            }
            _ => next += 1,
        }
    }
    Superpixels {
        width: w as u32,
        height: h as u32,
        labels: out,
        count: next as usize,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn superpixels_follow_a_colour_edge_and_are_connected() {
        let (w, h) = (96_u32, 64_u32);
        let rgb = image::RgbImage::from_fn(w, h, |x, _| {
            if x < 50 {
                image::Rgb([200, 30, 30])
            } else {
                image::Rgb([30, 30, 200])
            }
        });
        let depth = DepthMap {
            width: w,
            height: h,
            metres: vec![2.0; (w * h) as usize],
        };
        let sp = slic(
            &rgb,
            &depth,
            &SlicConfig {
                step: 12,
                ..SlicConfig::default()
            },
        );
        assert!(sp.count >= 20 && sp.count <= 80, "{} superpixels", sp.count);
        // No superpixel straddles the edge at x = 50.
        for l in 0..sp.count as u32 {
            let xs: Vec<usize> = (0..(w * h) as usize)
                .filter(|&i| sp.labels[i] == l)
                .map(|i| i % w as usize)
                .collect();
            let left = xs.iter().filter(|&&x| x < 50).count();
            assert!(
                left == 0 || left == xs.len(),
                "superpixel {l} straddles the edge"
            );
        }
        assert!(sp.labels.iter().all(|&l| (l as usize) < sp.count));
    }
}
