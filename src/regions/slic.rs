//! SLIC superpixels (Achanta et al. 2012) on colour plus depth: k-means in (L, a, b, depth,
//! x, y) restricted to 2S x 2S windows around grid-seeded centres, then a connectivity pass
//! that merges fragments into a neighbour. No maintained crate offers SLIC with a depth
//! channel, so it is written here.

use wide::{f32x4, f32x8, u32x4, u32x8};

use crate::frame::DepthMap;
use crate::util::components::Components;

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

/// sRGB component to linear light in single precision, for each of the 256 values.
static SRGB_TO_LINEAR_F32: std::sync::LazyLock<[f32; 256]> = std::sync::LazyLock::new(|| {
    std::array::from_fn(|i| crate::frame::colour::linear_rgb([i as u8, 0, 0])[0] as f32)
});

/// The cube roots of four positive finite numbers in single precision, as
/// [`crate::frame::colour::cube_root`]: an exponent-thirding guess and two Halley steps.
fn cube_root_x4(t: f32x4) -> f32x4 {
    // The bit pattern divided by three (multiplying by 2^33 / 3, rounded up, and keeping the
    // high word shifted by one is exact for every u32).
    let third = t.to_bits().mul_keep_high(u32x4::splat(0xaaaa_aaab)) >> 1;
    let mut y = f32x4::from_bits(third + u32x4::splat(0x2a51_37a0));
    for _ in 0..2 {
        let y3 = y * y * y;
        y *= (y3 + t + t) / (y3 + y3 + t);
    }
    y
}

/// CIELAB (D65) of a run of sRGB pixels (`rgb` three bytes a pixel) into `l`, `a` and `b`,
/// in single precision, four pixels at a time: [`lab`] to about 1e-4 Lab units.
fn lab_run(rgb: &[u8], l: &mut [f32], a: &mut [f32], b: &mut [f32]) {
    let lut = &*SRGB_TO_LINEAR_F32;
    let n = (rgb.len() / 3).min(l.len()).min(a.len()).min(b.len());
    let knee = f32x4::splat(0.008_856);
    let f = |t: f32x4| {
        // The cube root of a clamped value, so that it stays positive; the linear part below
        // the knee.
        let root = cube_root_x4(t.max(f32x4::splat(1e-6)));
        let linear = t * 7.787 + 16.0 / 116.0;
        t.simd_gt(knee).select(root, linear)
    };
    let mut i = 0;
    while i < n {
        let m = (n - i).min(4);
        let (mut r, mut g, mut bl) = ([0.0_f32; 4], [0.0_f32; 4], [0.0_f32; 4]);
        for k in 0..m {
            let px = &rgb[3 * (i + k)..3 * (i + k) + 3];
            r[k] = lut[usize::from(px[0])];
            g[k] = lut[usize::from(px[1])];
            bl[k] = lut[usize::from(px[2])];
        }
        let (r, g, bl) = (f32x4::new(r), f32x4::new(g), f32x4::new(bl));
        let x = (r * 0.412_456_4 + g * 0.357_576_1 + bl * 0.180_437_5) / 0.950_47;
        let y = r * 0.212_672_9 + g * 0.715_152_2 + bl * 0.072_175;
        let z = (r * 0.019_333_9 + g * 0.119_192 + bl * 0.950_304_1) / 1.088_83;
        let (fx, fy, fz) = (f(x), f(y), f(z));
        let (ll, aa, bb) = (
            (fy * 116.0 - 16.0).to_array(),
            ((fx - fy) * 500.0).to_array(),
            ((fy - fz) * 200.0).to_array(),
        );
        l[i..i + m].copy_from_slice(&ll[..m]);
        a[i..i + m].copy_from_slice(&aa[..m]);
        b[i..i + m].copy_from_slice(&bb[..m]);
        i += m;
    }
}

/// The features of an image, one plane each (L, a, b, and depth times its weight, NaN where
/// depth is missing), so that the distance to a centre is computed for a run of a row's
/// pixels at once.
struct Planes {
    w: usize,
    h: usize,
    l: Vec<f32>,
    a: Vec<f32>,
    b: Vec<f32>,
    d: Vec<f32>,
}

impl Planes {
    fn of(rgb: &image::RgbImage, depth: &DepthMap, cfg: &SlicConfig) -> Self {
        let (w, h) = (rgb.width() as usize, rgb.height() as usize);
        let n = w * h;
        let (mut l, mut a, mut b) = (vec![0.0_f32; n], vec![0.0_f32; n], vec![0.0_f32; n]);
        lab_run(rgb.as_raw(), &mut l, &mut a, &mut b);
        let dw = cfg.depth_weight as f32;
        let mut d: Vec<f32> = depth
            .metres
            .iter()
            .map(|&d| {
                if d.is_finite() && d > 0.0 {
                    d * dw
                } else {
                    f32::NAN
                }
            })
            .collect();
        d.resize(n, f32::NAN);
        Self { w, h, l, a, b, d }
    }
}

/// Computes superpixels of an RGB image with its depth (missing depth leaves the depth term
/// out).
#[must_use]
pub fn slic(rgb: &image::RgbImage, depth: &DepthMap, cfg: &SlicConfig) -> Superpixels {
    let planes = Planes::of(rgb, depth, cfg);
    let (w, h) = (planes.w, planes.h);
    let s = cfg.step.max(2);
    // Centres: (L, a, b, depth, x, y).
    let mut centres: Vec<[f32; 6]> = Vec::new();
    let mut y = s / 2;
    while y < h {
        let mut x = s / 2;
        while x < w {
            let i = y * w + x;
            centres.push([
                planes.l[i],
                planes.a[i],
                planes.b[i],
                planes.d[i],
                x as f32,
                y as f32,
            ]);
            x += s;
        }
        y += s;
    }
    let mut labels = vec![u32::MAX; w * h];
    let mut dist = vec![f32::INFINITY; w * h];
    let spatial = (cfg.compactness / s as f64).powi(2) as f32;
    let mut acc = Vec::new();
    for iteration in 0..cfg.iterations {
        assign(&planes, &centres, s, spatial, &mut labels, &mut dist);
        // The last assignment's labels are the answer: the centres it would move are not
        // used.
        if iteration + 1 < cfg.iterations {
            update(&planes, &labels, &mut centres, &mut acc);
        }
    }
    enforce_connectivity(&labels, w, h, s * s / 4)
}

/// SLIC's assignment step: each pixel to the nearest centre whose 2S x 2S window holds it,
/// the first of equals in the centres' order.
fn assign(
    p: &Planes,
    centres: &[[f32; 6]],
    s: usize,
    spatial: f32,
    labels: &mut [u32],
    dist: &mut [f32],
) {
    let (w, h) = (p.w, p.h);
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
        let k = k as u32;
        for yy in y0..=y1 {
            let (r0, r1) = (yy * w + x0, yy * w + x1 + 1);
            let dy = yy as f32 - c[5];
            let dy2 = dy * dy;
            let l = &p.l[r0..r1];
            let len = l.len();
            let (a, b, d) = (&p.a[r0..r1], &p.b[r0..r1], &p.d[r0..r1]);
            let best = &mut dist[r0..r1];
            let owner = &mut labels[r0..r1];
            let (a, b, d) = (&a[..len], &b[..len], &d[..len]);
            let (best, owner) = (&mut best[..len], &mut owner[..len]);
            // Eight pixels at a time (from arrays, no bounds checks in the loop), the same
            // arithmetic as one at a time.
            let (cl, ca, cb, cd) = (
                f32x8::splat(c[0]),
                f32x8::splat(c[1]),
                f32x8::splat(c[2]),
                f32x8::splat(c[3]),
            );
            let (cx8, sp8, dy8) = (f32x8::splat(c[4]), f32x8::splat(spatial), f32x8::splat(dy2));
            let k8 = u32x8::splat(k);
            // The columns of eight pixels from the first one's (exact: whole numbers far
            // below 2^24).
            let lanes = f32x8::new([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
            let eight = |l8: &[f32; 8],
                         a8: &[f32; 8],
                         b8: &[f32; 8],
                         d8: &[f32; 8],
                         first: usize,
                         best8: &mut [f32; 8],
                         owner8: &mut [u32; 8]| {
                let dx = (f32x8::splat(first as f32) + lanes) - cx8;
                let spatial8 = sp8 * (dx * dx + dy8);
                let old = f32x8::new(*best8);
                // The distance is its colour and depth part, a sum of squares, plus this
                // spatial part; rounding is monotone, so the sum is not below the spatial
                // part, and where that is not below a pixel's distance so far, the pixel
                // stays as it is. Eight such pixels are left without the colour part.
                if spatial8.simd_ge(old).all() {
                    return;
                }
                let dl = f32x8::new(*l8) - cl;
                let da = f32x8::new(*a8) - ca;
                let db = f32x8::new(*b8) - cb;
                let dd = f32x8::new(*d8) - cd;
                let dd2 = dd.is_finite().select(dd * dd, f32x8::ZERO);
                let e = dl * dl + da * da + db * db + dd2 + spatial8;
                let closer = e.simd_lt(old);
                // `e < old ? e : old` by the minimum instruction, which is exactly that
                // (a select of the old value would be compiled to a masked store, slow
                // on some CPUs).
                *best8 = e.fast_min(old).to_array();
                *owner8 = closer.select(k8, u32x8::new(*owner8)).to_array();
            };
            let (l8, _) = l.as_chunks::<8>();
            let (a8, _) = a.as_chunks::<8>();
            let (b8, _) = b.as_chunks::<8>();
            let (d8, _) = d.as_chunks::<8>();
            let (best8, _) = best.as_chunks_mut::<8>();
            let (owner8, _) = owner.as_chunks_mut::<8>();
            for (j, (((((l8, a8), b8), d8), best8), owner8)) in l8
                .iter()
                .zip(a8)
                .zip(b8)
                .zip(d8)
                .zip(best8.iter_mut())
                .zip(owner8.iter_mut())
                .enumerate()
            {
                eight(l8, a8, b8, d8, x0 + 8 * j, best8, owner8);
            }
            if len.is_multiple_of(8) {
                continue;
            }
            // The rest as the last eight pixels of the run: those among them already
            // done are left as they are (their distance is not below itself), so this
            // is the same as one at a time, without the compiler's masked stores.
            if let (Some(l8), Some(a8), Some(b8), Some(d8), Some(best8), Some(owner8)) = (
                l.as_rchunks::<8>().1.last(),
                a.as_rchunks::<8>().1.last(),
                b.as_rchunks::<8>().1.last(),
                d.as_rchunks::<8>().1.last(),
                best.as_rchunks_mut::<8>().1.last_mut(),
                owner.as_rchunks_mut::<8>().1.last_mut(),
            ) {
                eight(l8, a8, b8, d8, x0 + len - 8, best8, owner8);
                continue;
            }
            // Runs of under eight pixels (narrow images, small steps at the borders).
            for i in 0..len {
                let dl = l[i] - c[0];
                let da = a[i] - c[1];
                let db = b[i] - c[2];
                let dd = d[i] - c[3];
                let dd2 = if dd.is_finite() { dd * dd } else { 0.0 };
                let dx = (x0 + i) as f32 - c[4];
                let e = dl * dl + da * da + db * db + dd2 + spatial * (dx * dx + dy2);
                if e < best[i] {
                    best[i] = e;
                    owner[i] = k;
                }
            }
        }
    }
}

/// SLIC's update step: each centre to the mean of its pixels (the depth mean over pixels
/// that have depth), a row's run of one label at a time; `acc` is room for the sums.
fn update(p: &Planes, labels: &[u32], centres: &mut [[f32; 6]], acc: &mut Vec<[f64; 8]>) {
    let (w, h) = (p.w, p.h);
    // Update centres (the depth mean over pixels that have depth), a row's run of one
    // label at a time.
    acc.clear();
    acc.resize(centres.len(), [0.0; 8]);
    for y in 0..h {
        let row = y * w;
        let yf = y as f64;
        let mut x = 0;
        while x < w {
            let l = labels[row + x];
            let start = x;
            let mut sums = [0.0_f64; 5];
            while x < w && labels[row + x] == l {
                let i = row + x;
                sums[0] += f64::from(p.l[i]);
                sums[1] += f64::from(p.a[i]);
                sums[2] += f64::from(p.b[i]);
                if p.d[i].is_finite() {
                    sums[3] += f64::from(p.d[i]);
                    sums[4] += 1.0;
                }
                x += 1;
            }
            if l == u32::MAX {
                continue;
            }
            let count = (x - start) as f64;
            let a = &mut acc[l as usize];
            a[0] += sums[0];
            a[1] += sums[1];
            a[2] += sums[2];
            a[3] += sums[3];
            a[7] += sums[4];
            // The sum of the run's columns start..x.
            a[4] += (start + x - 1) as f64 * count / 2.0;
            a[5] += yf * count;
            a[6] += count;
        }
    }
    for (c, a) in centres.iter_mut().zip(acc.iter()) {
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

/// Relabels into 4-connected components numbered 0..count in scan order of their first
/// pixels; a component under `min_size` joins the component of the pixel left of its first
/// pixel (above it at a row's start). The components are found on runs ([`Components`]).
fn enforce_connectivity(labels: &[u32], w: usize, h: usize, min_size: usize) -> Superpixels {
    let components = Components::of(labels, w, h, None);
    let runs = components.runs();
    // The number of each component, at its root; each row's first run.
    let mut number = vec![u32::MAX; runs.len()];
    let mut row_first = Vec::with_capacity(h);
    let mut next = 0_u32;
    for (r, run) in runs.iter().enumerate() {
        if run.start == 0 {
            row_first.push(r);
        }
        if components.root(r) != r {
            continue;
        }
        // The runs of a row cover it, so the run before is the pixel to the left.
        let adjacent = if run.start > 0 {
            Some(r - 1)
        } else if run.row > 0 {
            row_first.get(run.row - 1).copied()
        } else {
            None
        };
        number[r] = match adjacent {
            Some(a) if components.size(r) < min_size => number[components.root(a)],
            _ => {
                next += 1;
                next - 1
            }
        };
    }
    let mut out = vec![u32::MAX; w * h];
    for (r, run) in runs.iter().enumerate() {
        out[run.row * w + run.start..run.row * w + run.end].fill(number[components.root(r)]);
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

    /// The flood fill that [`enforce_connectivity`] replaced.
    fn enforce_connectivity_by_flood_fill(
        labels: &[u32],
        w: usize,
        h: usize,
        min_size: usize,
    ) -> Superpixels {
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
            // Pixels with their column (no division a pixel).
            stack.push((start, sx));
            out[start] = next;
            while let Some((p, x)) = stack.pop() {
                comp.push(p);
                let mut visit = |q: usize, qx: usize| {
                    if out[q] == u32::MAX && labels[q] == l {
                        out[q] = next;
                        stack.push((q, qx));
                    }
                };
                if x > 0 {
                    visit(p - 1, x - 1);
                }
                if x + 1 < w {
                    visit(p + 1, x + 1);
                }
                if p >= w {
                    visit(p - w, x);
                }
                if p + w < w * h {
                    visit(p + w, x);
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

    #[test]
    fn connectivity_by_runs_is_that_of_the_flood_fill() {
        // Superpixel-like label maps: blocks of a label with noise that leaves fragments of
        // every size, on sizes with one row, one column and odd widths.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for (w, h) in [(1, 1), (1, 30), (30, 1), (17, 13), (64, 48), (101, 77)] {
            for (block, noise, min_size) in [(4, 10, 4), (8, 30, 20), (3, 50, 2), (16, 5, 64)] {
                let mut labels: Vec<u32> = (0..w * h)
                    .map(|p| ((p % w) / block + 7 * ((p / w) / block)) as u32)
                    .collect();
                for _ in 0..w * h * noise / 100 {
                    let p = (next() % (w * h) as u64) as usize;
                    labels[p] = (next() % 6) as u32;
                }
                let got = enforce_connectivity(&labels, w, h, min_size);
                let want = enforce_connectivity_by_flood_fill(&labels, w, h, min_size);
                assert_eq!(
                    got.labels, want.labels,
                    "{w}x{h}, blocks {block}, noise {noise}%"
                );
                assert_eq!(got.count, want.count, "{w}x{h}");
            }
        }
    }

    /// The single-precision Lab of a run of pixels is the double-precision one to 1e-3 Lab
    /// units, over a grid of the sRGB cube (every channel value below 8, every 7th above).
    #[test]
    fn lab_runs_agree_with_the_double_precision_conversion() {
        let values: Vec<u8> = (0..=255_u8)
            .filter(|v| *v < 8 || v % 7 == 0 || *v == 255)
            .collect();
        let mut rgb = Vec::new();
        for &r in &values {
            for &g in &values {
                for &b in &values {
                    rgb.extend([r, g, b]);
                }
            }
        }
        let n = rgb.len() / 3;
        let (mut l, mut a, mut b) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        lab_run(&rgb, &mut l, &mut a, &mut b);
        let mut worst = 0.0_f64;
        for (i, px) in rgb.chunks_exact(3).enumerate() {
            let want = crate::frame::colour::lab([px[0], px[1], px[2]]);
            for (got, want) in [l[i], a[i], b[i]].into_iter().zip(want) {
                worst = worst.max((f64::from(got) - want).abs());
            }
        }
        assert!(worst < 1e-3, "worst difference {worst} Lab units");
    }

    /// The assignment step one pixel at a time, with the same update and connectivity pass:
    /// what [`slic`]'s four-lane loop and its tail must give, label for label.
    fn slic_one_at_a_time(rgb: &image::RgbImage, depth: &DepthMap, cfg: &SlicConfig) -> Vec<u32> {
        let (w, h) = (rgb.width() as usize, rgb.height() as usize);
        let n = w * h;
        let s = cfg.step.max(2);
        let (mut fl, mut fa, mut fb) = (vec![0.0_f32; n], vec![0.0_f32; n], vec![0.0_f32; n]);
        lab_run(rgb.as_raw(), &mut fl, &mut fa, &mut fb);
        let dw = cfg.depth_weight as f32;
        let fd: Vec<f32> = depth
            .metres
            .iter()
            .map(|&d| {
                if d.is_finite() && d > 0.0 {
                    d * dw
                } else {
                    f32::NAN
                }
            })
            .collect();
        let mut centres: Vec<[f32; 6]> = Vec::new();
        for y in (s / 2..h).step_by(s) {
            for x in (s / 2..w).step_by(s) {
                let i = y * w + x;
                centres.push([fl[i], fa[i], fb[i], fd[i], x as f32, y as f32]);
            }
        }
        let spatial = (cfg.compactness / s as f64).powi(2) as f32;
        let mut labels = vec![u32::MAX; n];
        for _ in 0..cfg.iterations {
            let mut dist = vec![f32::INFINITY; n];
            for (k, c) in centres.iter().enumerate() {
                let (cx, cy) = (c[4] as i64, c[5] as i64);
                let x0 = (cx - s as i64).max(0) as usize;
                let x1 = ((cx + s as i64) as usize).min(w - 1);
                let y0 = (cy - s as i64).max(0) as usize;
                let y1 = ((cy + s as i64) as usize).min(h - 1);
                for y in y0..=y1 {
                    let dy = y as f32 - c[5];
                    let dy2 = dy * dy;
                    for x in x0..=x1 {
                        let i = y * w + x;
                        let (dl, da, db) = (fl[i] - c[0], fa[i] - c[1], fb[i] - c[2]);
                        let dd = fd[i] - c[3];
                        let dd2 = if dd.is_finite() { dd * dd } else { 0.0 };
                        let dx = x as f32 - c[4];
                        let e = dl * dl + da * da + db * db + dd2 + spatial * (dx * dx + dy2);
                        if e < dist[i] {
                            dist[i] = e;
                            labels[i] = k as u32;
                        }
                    }
                }
            }
            let mut acc = vec![[0.0_f64; 8]; centres.len()];
            for y in 0..h {
                let mut x = 0;
                while x < w {
                    let l = labels[y * w + x];
                    let start = x;
                    let mut sums = [0.0_f64; 5];
                    while x < w && labels[y * w + x] == l {
                        let i = y * w + x;
                        sums[0] += f64::from(fl[i]);
                        sums[1] += f64::from(fa[i]);
                        sums[2] += f64::from(fb[i]);
                        if fd[i].is_finite() {
                            sums[3] += f64::from(fd[i]);
                            sums[4] += 1.0;
                        }
                        x += 1;
                    }
                    if l == u32::MAX {
                        continue;
                    }
                    let count = (x - start) as f64;
                    let a = &mut acc[l as usize];
                    for q in 0..4 {
                        a[q] += sums[q];
                    }
                    a[7] += sums[4];
                    a[4] += (start + x - 1) as f64 * count / 2.0;
                    a[5] += y as f64 * count;
                    a[6] += count;
                }
            }
            for (c, a) in centres.iter_mut().zip(acc.iter()) {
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
        enforce_connectivity(&labels, w, h, s * s / 4).labels
    }

    /// The four-lane assignment (with its overlapping last four pixels of each window row)
    /// gives the labels of the plain loop, on noisy images with depth holes whose widths and
    /// grid steps leave every remainder of a window row, and on images under four pixels wide.
    #[test]
    fn superpixels_are_those_of_the_plain_loop() {
        let mut rng = crate::synth::rng::Rng::new(21);
        // Strong noise, and weak noise on smooth depth, where most of a window's far pixels
        // are left by the spatial bound alone.
        for ((w, h, step), noise) in [
            (53, 41, 6),
            (64, 48, 7),
            (37, 29, 5),
            (70, 33, 8),
            (3, 20, 2),
            (1, 9, 2),
        ]
        .into_iter()
        .flat_map(|size| [(size, 40.0), (size, 2.0)])
        {
            let rgb = image::RgbImage::from_fn(w, h, |x, y| {
                let base = if (x / 9 + y / 7) % 2 == 0 {
                    60.0
                } else {
                    180.0
                };
                let mut c = [0_u8; 3];
                for v in &mut c {
                    *v = (base + rng.range(-noise, noise)).clamp(0.0, 255.0) as u8;
                }
                image::Rgb(c)
            });
            let metres = (0..w * h)
                .map(|p| {
                    if rng.unit() < 0.1 {
                        f32::NAN
                    } else if noise < 10.0 {
                        2.0 + 0.001 * (p % w) as f32
                    } else {
                        rng.range(1.0, 4.0) as f32
                    }
                })
                .collect();
            let depth = DepthMap {
                width: w,
                height: h,
                metres,
            };
            let cfg = SlicConfig {
                step,
                ..SlicConfig::default()
            };
            let want = slic_one_at_a_time(&rgb, &depth, &cfg);
            assert_eq!(
                slic(&rgb, &depth, &cfg).labels,
                want,
                "{w}x{h}, step {step}, noise {noise}"
            );
        }
    }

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
