//! SLIC superpixels (Achanta et al. 2012) on colour plus depth: k-means in (L, a, b, depth,
//! x, y) restricted to 2S x 2S windows around grid-seeded centres, then a connectivity pass
//! that merges fragments into a neighbour. No maintained crate offers SLIC with a depth
//! channel, so it is written here.

use wide::{f32x8, u32x8};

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

/// [`lab`] of every pixel of an sRGB image (three bytes a pixel), bit for bit: four pixels
/// at a time ([`crate::frame::colour::lab_x4`], by AVX intrinsics where AVX2 is chosen).
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
#[must_use]
pub fn lab_pixels(raw: &[u8]) -> Vec<[f32; 3]> {
    // Four colours' Lab in this version's instruction set: AVX intrinsics in the AVX2 one.
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
    #[multiversion::target::target_cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    #[multiversion::inherit_target]
    #[inline]
    fn lab4(rgb: [[u8; 3]; 4]) -> [[f64; 3]; 4] {
        crate::frame::colour::lab_x4_avx2(rgb)
    }
    #[cfg(not(all(target_arch = "x86_64", not(target_feature = "avx2"))))]
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn lab4(rgb: [[u8; 3]; 4]) -> [[f64; 3]; 4] {
        crate::frame::colour::lab_x4(rgb)
    }
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
    #[multiversion::target::target_cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn lab4(rgb: [[u8; 3]; 4]) -> [[f64; 3]; 4] {
        crate::frame::colour::lab_x4(rgb)
    }

    let mut out = vec![[0.0_f32; 3]; raw.len() / 3];
    for (dst, four) in out.chunks_mut(4).zip(raw.chunks(12)) {
        let mut rgb = [[0u8; 3]; 4];
        for (c, p) in rgb.iter_mut().zip(four.chunks_exact(3)) {
            c.copy_from_slice(p);
        }
        for (d, l) in dst.iter_mut().zip(lab4(rgb)) {
            *d = [l[0] as f32, l[1] as f32, l[2] as f32];
        }
    }
    out
}

/// sRGB component to linear light in single precision, for each of the 256 values.
static SRGB_TO_LINEAR_F32: std::sync::LazyLock<[f32; 256]> = std::sync::LazyLock::new(|| {
    std::array::from_fn(|i| crate::frame::colour::linear_rgb([i as u8, 0, 0])[0] as f32)
});

/// The cube roots of eight positive finite numbers in single precision, as
/// [`crate::frame::colour::cube_root`]: an exponent-thirding guess and two Halley steps.
fn cube_root_x8(t: f32x8) -> f32x8 {
    // The bit pattern divided by three (multiplying by 2^33 / 3, rounded up, and keeping the
    // high word shifted by one is exact for every u32).
    let third = t.to_bits().mul_keep_high(u32x8::splat(0xaaaa_aaab)) >> 1;
    let mut y = f32x8::from_bits(third + u32x8::splat(0x2a51_37a0));
    for _ in 0..2 {
        let y3 = y * y * y;
        y *= (y3 + t + t) / (y3 + y3 + t);
    }
    y
}

/// CIELAB (D65) of a run of sRGB pixels (`rgb` three bytes a pixel) into `l`, `a` and `b`,
/// in single precision, eight pixels at a time: [`lab`] to about 1e-4 Lab units.
// Runs with AVX2 where the CPU has them, through AVX intrinsics ([`lab8_avx2`]) for the
// reason [`assign`] gives; the same operations in the same order, so the same answers.
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
fn lab_run(rgb: &[u8], l: &mut [f32], a: &mut [f32], b: &mut [f32]) {
    // The eight-pixel step of this version, chosen as in `assign`.
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
    #[multiversion::target::target_cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    #[multiversion::inherit_target]
    #[inline]
    fn lab8(linear: [[f32; 8]; 3]) -> [[f32; 8]; 3] {
        lab8_avx2(linear)
    }
    #[cfg(not(all(target_arch = "x86_64", not(target_feature = "avx2"))))]
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn lab8(linear: [[f32; 8]; 3]) -> [[f32; 8]; 3] {
        lab8_wide(linear)
    }
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
    #[multiversion::target::target_cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn lab8(linear: [[f32; 8]; 3]) -> [[f32; 8]; 3] {
        lab8_wide(linear)
    }

    let lut = &*SRGB_TO_LINEAR_F32;
    let n = (rgb.len() / 3).min(l.len()).min(a.len()).min(b.len());
    let mut i = 0;
    while i < n {
        let m = (n - i).min(8);
        let mut linear = [[0.0_f32; 8]; 3];
        for k in 0..m {
            let px = &rgb[3 * (i + k)..3 * (i + k) + 3];
            for (c, v) in linear.iter_mut().zip(px) {
                c[k] = lut[usize::from(*v)];
            }
        }
        let [ll, aa, bb] = lab8(linear);
        copy_run::<f32, 8>(&mut l[i..i + m], &ll);
        copy_run::<f32, 8>(&mut a[i..i + m], &aa);
        copy_run::<f32, 8>(&mut b[i..i + m], &bb);
        i += m;
    }
}

/// CIELAB of eight pixels from their linear red, green and blue (the step of [`lab_run`]),
/// by `wide`'s vectors.
// Inlined into its multiversioned caller, so that it is compiled for the caller's target.
#[inline(always)]
#[allow(clippy::inline_always)]
fn lab8_wide([r, g, bl]: [[f32; 8]; 3]) -> [[f32; 8]; 3] {
    let knee = f32x8::splat(0.008_856);
    let f = |t: f32x8| {
        // The cube root of a clamped value, so that it stays positive; the linear part below
        // the knee.
        let root = cube_root_x8(t.max(f32x8::splat(1e-6)));
        let linear = t * 7.787 + 16.0 / 116.0;
        t.simd_gt(knee).select(root, linear)
    };
    let (r, g, bl) = (f32x8::new(r), f32x8::new(g), f32x8::new(bl));
    let x = (r * 0.412_456_4 + g * 0.357_576_1 + bl * 0.180_437_5) / 0.950_47;
    let y = r * 0.212_672_9 + g * 0.715_152_2 + bl * 0.072_175;
    let z = (r * 0.019_333_9 + g * 0.119_192 + bl * 0.950_304_1) / 1.088_83;
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [
        (fy * 116.0 - 16.0).to_array(),
        ((fx - fy) * 500.0).to_array(),
        ((fy - fz) * 200.0).to_array(),
    ]
}

/// [`lab8_wide`] by AVX intrinsics, the same operations in the same order (the cube root's
/// first guess is [`cube_root_x8`]'s, its high words of the products by two even-lane
/// multiplications).
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
#[target_feature(enable = "avx,avx2")]
#[inline]
fn lab8_avx2([r, g, bl]: [[f32; 8]; 3]) -> [[f32; 8]; 3] {
    use std::arch::x86_64::{
        __m256, _CMP_GT_OQ, _mm256_add_epi32, _mm256_add_ps, _mm256_blend_epi32, _mm256_blendv_ps,
        _mm256_castps_si256, _mm256_castsi256_ps, _mm256_cmp_ps, _mm256_div_ps, _mm256_max_ps,
        _mm256_mul_epu32, _mm256_mul_ps, _mm256_set1_epi32, _mm256_set1_ps, _mm256_srli_epi32,
        _mm256_srli_epi64, _mm256_sub_ps,
    };
    let v = |x: [f32; 8]| -> __m256 { bytemuck::cast(x) };
    let k = |c: f32| _mm256_set1_ps(c);
    let mul = |a: __m256, c: f32| _mm256_mul_ps(a, k(c));
    let cube_root = |t: __m256| {
        let bits = _mm256_castps_si256(t);
        let third = _mm256_set1_epi32(0xaaaa_aaab_u32.cast_signed());
        let even = _mm256_srli_epi64::<32>(_mm256_mul_epu32(bits, third));
        let odd = _mm256_mul_epu32(_mm256_srli_epi64::<32>(bits), third);
        let high = _mm256_blend_epi32::<0b1010_1010>(even, odd);
        let guess = _mm256_add_epi32(_mm256_srli_epi32::<1>(high), _mm256_set1_epi32(0x2a51_37a0));
        let mut y = _mm256_castsi256_ps(guess);
        for _ in 0..2 {
            let y3 = _mm256_mul_ps(_mm256_mul_ps(y, y), y);
            let num = _mm256_add_ps(_mm256_add_ps(y3, t), t);
            let den = _mm256_add_ps(_mm256_add_ps(y3, y3), t);
            y = _mm256_mul_ps(y, _mm256_div_ps(num, den));
        }
        y
    };
    let f = |t: __m256| {
        let root = cube_root(_mm256_max_ps(t, k(1e-6)));
        let linear = _mm256_add_ps(mul(t, 7.787), k(16.0 / 116.0));
        _mm256_blendv_ps(linear, root, _mm256_cmp_ps::<_CMP_GT_OQ>(t, k(0.008_856)))
    };
    let (r, g, bl) = (v(r), v(g), v(bl));
    let sum3 = |cr: f32, cg: f32, cb: f32| {
        _mm256_add_ps(_mm256_add_ps(mul(r, cr), mul(g, cg)), mul(bl, cb))
    };
    let x = _mm256_div_ps(sum3(0.412_456_4, 0.357_576_1, 0.180_437_5), k(0.950_47));
    let y = sum3(0.212_672_9, 0.715_152_2, 0.072_175);
    let z = _mm256_div_ps(sum3(0.019_333_9, 0.119_192, 0.950_304_1), k(1.088_83));
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [
        bytemuck::cast(_mm256_sub_ps(mul(fy, 116.0), k(16.0))),
        bytemuck::cast(mul(_mm256_sub_ps(fx, fy), 500.0)),
        bytemuck::cast(mul(_mm256_sub_ps(fy, fz), 200.0)),
    ]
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
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused;
// the assignment and the Lab conversion choose their own versions).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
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
    let tiles = Tiles::of(&planes);
    let mut lists = TileCentres::default();
    let mut labels = vec![u32::MAX; w * h];
    let spatial = (cfg.compactness / s as f64).powi(2) as f32;
    let mut acc = Vec::new();
    for iteration in 0..cfg.iterations {
        assign(
            &planes,
            &tiles,
            &centres,
            s,
            spatial,
            &mut labels,
            &mut lists,
        );
        // The last assignment's labels are the answer: the centres it would move are not
        // used.
        if iteration + 1 < cfg.iterations {
            update(&planes, &labels, &mut centres, &mut acc);
        }
    }
    enforce_connectivity(&labels, w, h, s * s / 4)
}

/// `dst` from the start of `src`; a run of `N` (the common case) is copied as a whole, without
/// a call to `memcpy`.
fn copy_run<T: Copy, const N: usize>(dst: &mut [T], src: &[T]) {
    if let (Ok(dst), Some(src)) = (<&mut [T; N]>::try_from(&mut *dst), src.first_chunk::<N>()) {
        *dst = *src;
    } else {
        dst.copy_from_slice(&src[..dst.len()]);
    }
}

/// Columns of an assignment tile: four groups of eight pixels.
const TILE_W: usize = 32;
/// Rows of an assignment tile.
const TILE_H: usize = 16;
/// Pixels of an assignment tile.
const TILE: usize = TILE_W * TILE_H;
/// Groups of eight pixels in a tile row.
const GROUPS: usize = TILE_W / 8;

/// The features of [`Planes`] again, in tiles of [`TILE_H`] x [`TILE_W`] pixels, each tile's
/// L, a, b and depth contiguous (zero outside the image): the assignment tries every centre
/// whose window meets a tile on the tile's pixels while they are in the first-level cache,
/// instead of reading a window's pixels from memory for each of the four or so centres whose
/// windows hold them.
struct Tiles {
    across: usize,
    down: usize,
    /// Tile by tile, its planes one after the other, each [`TILE`] values row by row.
    features: Vec<f32>,
}

impl Tiles {
    fn of(p: &Planes) -> Self {
        let (across, down) = (p.w.div_ceil(TILE_W), p.h.div_ceil(TILE_H));
        // Each value written once (a zeroed vector would be written twice).
        let mut features = Vec::with_capacity(across * down * 4 * TILE);
        for t in 0..across * down {
            let (x0, y0) = ((t % across) * TILE_W, (t / across) * TILE_H);
            let (len, rows) = (TILE_W.min(p.w - x0), TILE_H.min(p.h - y0));
            for src in [&p.l, &p.a, &p.b, &p.d] {
                for r in 0..rows {
                    let i = (y0 + r) * p.w + x0;
                    match src[i..].first_chunk::<TILE_W>() {
                        Some(run) if len == TILE_W => features.extend_from_slice(run),
                        _ => {
                            features.extend_from_slice(&src[i..i + len]);
                            features.resize(features.len() + TILE_W - len, 0.0);
                        }
                    }
                }
                features.resize(features.len() + (TILE_H - rows) * TILE_W, 0.0);
            }
        }
        Self {
            across,
            down,
            features,
        }
    }

    /// Tile `t`'s L, a, b and depth.
    fn planes(&self, t: usize) -> &[[f32; TILE]] {
        let (planes, _) = self.features.as_chunks::<TILE>();
        &planes[4 * t..4 * t + 4]
    }
}

/// A centre's 2S x 2S window, clipped to the image: first and last column, first and last
/// row.
fn window(c: &[f32; 6], s: usize, w: usize, h: usize) -> [usize; 4] {
    let (cx, cy) = (c[4] as i64, c[5] as i64);
    [
        (cx - s as i64).max(0) as usize,
        ((cx + s as i64) as usize).min(w - 1),
        (cy - s as i64).max(0) as usize,
        ((cy + s as i64) as usize).min(h - 1),
    ]
}

/// The centres whose windows meet each tile, in the centres' order; `first` and `members` are
/// reused from one assignment to the next.
#[derive(Default)]
struct TileCentres {
    first: Vec<usize>,
    members: Vec<u32>,
}

impl TileCentres {
    fn fill(&mut self, windows: &[[usize; 4]], tiles: &Tiles) {
        let n = tiles.across * tiles.down;
        let tiles_of = |win: &[usize; 4]| {
            let cols = win[0] / TILE_W..=win[1] / TILE_W;
            (win[2] / TILE_H..=win[3] / TILE_H)
                .flat_map(move |ty| cols.clone().map(move |tx| ty * tiles.across + tx))
        };
        // A counting sort: the count of each tile, their running sum, then the centres.
        self.first.clear();
        self.first.resize(n + 1, 0);
        for win in windows {
            for t in tiles_of(win) {
                self.first[t + 1] += 1;
            }
        }
        for t in 0..n {
            self.first[t + 1] += self.first[t];
        }
        self.members.clear();
        self.members.resize(self.first[n], 0);
        let mut next = self.first.clone();
        for (k, win) in windows.iter().enumerate() {
            for t in tiles_of(win) {
                self.members[next[t]] = k as u32;
                next[t] += 1;
            }
        }
    }

    fn of(&self, t: usize) -> &[u32] {
        &self.members[self.first[t]..self.first[t + 1]]
    }
}

/// SLIC's assignment step: each pixel to the nearest centre whose 2S x 2S window holds it,
/// the first of equals in the centres' order (a pixel in no window keeps its label). A tile
/// at a time, its centres in order, eight pixels at a time: each pixel meets its centres in
/// the same order, with the same arithmetic, as in the plain loop over centres.
// Runs with AVX2 where the CPU has them (the same answers: no operation is fused or
// reordered). `wide`'s vectors are chosen when that crate is compiled (two SSE halves on the
// x86-64 baseline), so the AVX2 version takes each group of eight pixels through AVX
// intrinsics instead ([`nearer_avx2`]).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
fn assign(
    p: &Planes,
    tiles: &Tiles,
    centres: &[[f32; 6]],
    s: usize,
    spatial: f32,
    labels: &mut [u32],
    lists: &mut TileCentres,
) {
    // The group step of this version: AVX intrinsics in the AVX2 version of a build for the
    // x86-64 baseline; `wide`'s vectors otherwise (AVX themselves in a build for a CPU with
    // AVX2).
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
    #[multiversion::target::target_cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    #[multiversion::inherit_target]
    #[inline]
    fn nearer(group: &Group, old: [f32; 8], owner: [u32; 8]) -> Option<([f32; 8], [u32; 8])> {
        nearer_avx2(group, old, owner)
    }
    #[cfg(not(all(target_arch = "x86_64", not(target_feature = "avx2"))))]
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn nearer(group: &Group, old: [f32; 8], owner: [u32; 8]) -> Option<([f32; 8], [u32; 8])> {
        nearer_wide(group, old, owner)
    }
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
    #[multiversion::target::target_cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn nearer(group: &Group, old: [f32; 8], owner: [u32; 8]) -> Option<([f32; 8], [u32; 8])> {
        nearer_wide(group, old, owner)
    }

    let (w, h) = (p.w, p.h);
    let windows: Vec<[usize; 4]> = centres.iter().map(|c| window(c, s, w, h)).collect();
    lists.fill(&windows, tiles);
    let lanes = f32x8::new([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
    // A tile's distances so far and owners (its owners outside the image are never read back,
    // so they are left from the tile before).
    let mut best = [[f32::INFINITY; 8]; TILE / 8];
    let mut owner = [[u32::MAX; 8]; TILE / 8];
    for t in 0..tiles.across * tiles.down {
        let tile = tiles.planes(t);
        let (tx0, ty0) = ((t % tiles.across) * TILE_W, (t / tiles.across) * TILE_H);
        let (cols, rows) = (TILE_W.min(w - tx0), TILE_H.min(h - ty0));
        best.fill([f32::INFINITY; 8]);
        let (owner_px, _) = owner.as_flattened_mut().as_chunks_mut::<TILE_W>();
        for (r, row) in owner_px.iter_mut().enumerate().take(rows) {
            let i = (ty0 + r) * w + tx0;
            copy_run::<u32, TILE_W>(&mut row[..cols], &labels[i..]);
        }
        let (l8, _) = tile[0].as_chunks::<8>();
        let (a8, _) = tile[1].as_chunks::<8>();
        let (b8, _) = tile[2].as_chunks::<8>();
        let (d8, _) = tile[3].as_chunks::<8>();
        for &k in lists.of(t) {
            let (c, win) = (&centres[k as usize], &windows[k as usize]);
            // The window within the tile (it meets the tile, or it would not be listed).
            let (r0, r1) = (win[2].max(ty0) - ty0, win[3].min(ty0 + rows - 1) - ty0);
            let (g0, g1) = (
                (win[0].max(tx0) - tx0) / 8,
                (win[1].min(tx0 + cols - 1) - tx0) / 8,
            );
            // Per group of eight columns, dx^2, and infinity added to the spatial term of
            // columns outside the window, so that they stay as they are (adding zero to the
            // others changes nothing).
            let (first, last) = (f32x8::splat(win[0] as f32), f32x8::splat(win[1] as f32));
            let cx8 = f32x8::splat(c[4]);
            let mut dx2 = [[0.0; 8]; GROUPS];
            let mut outside = [[0.0; 8]; GROUPS];
            for g in g0..=g1 {
                let x = f32x8::splat((tx0 + 8 * g) as f32) + lanes;
                let dx = x - cx8;
                dx2[g] = (dx * dx).to_array();
                let inside = x.simd_ge(first) & x.simd_le(last);
                outside[g] = inside
                    .select(f32x8::ZERO, f32x8::splat(f32::INFINITY))
                    .to_array();
            }
            for r in r0..=r1 {
                let dy = (ty0 + r) as f32 - c[5];
                for g in g0..=g1 {
                    let i = r * GROUPS + g;
                    let group = Group {
                        pixels: [l8[i], a8[i], b8[i], d8[i]],
                        centre: [c[0], c[1], c[2], c[3]],
                        k,
                        dx2: dx2[g],
                        outside: outside[g],
                        spatial,
                        dy2: dy * dy,
                    };
                    if let Some((b, o)) = nearer(&group, best[i], owner[i]) {
                        best[i] = b;
                        owner[i] = o;
                    }
                }
            }
        }
        let (owner_px, _) = owner.as_flattened().as_chunks::<TILE_W>();
        for (r, row) in owner_px.iter().enumerate().take(rows) {
            let i = (ty0 + r) * w + tx0;
            copy_run::<u32, TILE_W>(&mut labels[i..i + cols], row);
        }
    }
}

/// Eight pixels of a tile row against one centre, in [`assign`].
struct Group {
    /// The pixels' L, a, b and weighted depth.
    pixels: [[f32; 8]; 4],
    /// The centre's L, a, b and weighted depth.
    centre: [f32; 4],
    /// The centre's index.
    k: u32,
    /// Each pixel's dx^2 to the centre, and infinity where it is outside the centre's window
    /// (zero inside).
    dx2: [f32; 8],
    outside: [f32; 8],
    /// The weight of the spatial distance, and the row's dy^2.
    spatial: f32,
    dy2: f32,
}

/// The group's new distances and owners against its centre (the first of equals kept), or
/// `None` where the spatial part alone leaves every pixel as it is. The distance is its colour
/// and depth part, a sum of squares, plus the spatial part; rounding is monotone, so the sum
/// is not below the spatial part, and where that is not below a pixel's distance so far, the
/// pixel stays as it is.
// Inlined into its multiversioned caller, so that it is compiled for the caller's
// instruction set too.
#[inline(always)]
#[allow(clippy::inline_always)]
fn nearer_wide(g: &Group, old: [f32; 8], owner: [u32; 8]) -> Option<([f32; 8], [u32; 8])> {
    let spatial8 =
        f32x8::splat(g.spatial) * (f32x8::new(g.dx2) + f32x8::splat(g.dy2)) + f32x8::new(g.outside);
    let old = f32x8::new(old);
    if spatial8.simd_ge(old).all() {
        return None;
    }
    let [l, a, b, d] = g.pixels.map(f32x8::new);
    let dl = l - f32x8::splat(g.centre[0]);
    let da = a - f32x8::splat(g.centre[1]);
    let db = b - f32x8::splat(g.centre[2]);
    let dd = d - f32x8::splat(g.centre[3]);
    let dd2 = dd.is_finite().select(dd * dd, f32x8::ZERO);
    let e = dl * dl + da * da + db * db + dd2 + spatial8;
    let closer = e.simd_lt(old);
    // `e < old ? e : old` by the minimum instruction, which is exactly that (a select of the
    // old value would be compiled to a masked store, slow on some CPUs).
    Some((
        e.fast_min(old).to_array(),
        closer
            .select(u32x8::splat(g.k), u32x8::new(owner))
            .to_array(),
    ))
}

/// [`nearer_wide`] by AVX intrinsics, the same operations in the same order.
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
#[target_feature(enable = "avx,avx2")]
#[inline]
fn nearer_avx2(g: &Group, old: [f32; 8], owner: [u32; 8]) -> Option<([f32; 8], [u32; 8])> {
    use std::arch::x86_64::{
        __m256, _CMP_GE_OQ, _CMP_LT_OQ, _mm256_add_ps, _mm256_and_ps, _mm256_blendv_ps,
        _mm256_castsi256_ps, _mm256_cmp_ps, _mm256_min_ps, _mm256_movemask_ps, _mm256_mul_ps,
        _mm256_set1_epi32, _mm256_set1_ps, _mm256_sub_ps,
    };
    let v = |x: [f32; 8]| -> __m256 { bytemuck::cast(x) };
    let spatial8 = _mm256_add_ps(
        _mm256_mul_ps(
            _mm256_set1_ps(g.spatial),
            _mm256_add_ps(v(g.dx2), _mm256_set1_ps(g.dy2)),
        ),
        v(g.outside),
    );
    let old = v(old);
    if _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(spatial8, old)) == 0xff {
        return None;
    }
    let dl = _mm256_sub_ps(v(g.pixels[0]), _mm256_set1_ps(g.centre[0]));
    let da = _mm256_sub_ps(v(g.pixels[1]), _mm256_set1_ps(g.centre[1]));
    let db = _mm256_sub_ps(v(g.pixels[2]), _mm256_set1_ps(g.centre[2]));
    let dd = _mm256_sub_ps(v(g.pixels[3]), _mm256_set1_ps(g.centre[3]));
    // Finite: below infinity once the sign is cleared (NaN compares false).
    let magnitude = _mm256_and_ps(dd, _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff)));
    let finite = _mm256_cmp_ps::<_CMP_LT_OQ>(magnitude, _mm256_set1_ps(f32::INFINITY));
    let dd2 = _mm256_and_ps(finite, _mm256_mul_ps(dd, dd));
    let e = _mm256_add_ps(
        _mm256_add_ps(
            _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(dl, dl), _mm256_mul_ps(da, da)),
                _mm256_mul_ps(db, db),
            ),
            dd2,
        ),
        spatial8,
    );
    let closer = _mm256_cmp_ps::<_CMP_LT_OQ>(e, old);
    let k = _mm256_castsi256_ps(_mm256_set1_epi32(i32::from_ne_bytes(g.k.to_ne_bytes())));
    let owner = _mm256_blendv_ps(bytemuck::cast(owner), k, closer);
    Some((bytemuck::cast(_mm256_min_ps(e, old)), bytemuck::cast(owner)))
}

/// SLIC's update step: each centre to the mean of its pixels (the depth mean over pixels
/// that have depth), a row's run of one label at a time; `acc` is room for the sums.
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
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
                // Without a branch: adding zero changes no sum begun at +0.
                let has_depth = p.d[i].is_finite();
                sums[3] += if has_depth { f64::from(p.d[i]) } else { 0.0 };
                sums[4] += if has_depth { 1.0 } else { 0.0 };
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

    /// The image-wide conversion (AVX2 where this CPU has it) gives each pixel's [`lab`]
    /// bit for bit, over a lattice of the sRGB cube and a length that leaves a partial four.
    #[test]
    fn lab_pixels_is_lab_bit_for_bit() {
        let values: Vec<u8> = (0..=255).step_by(5).chain([1, 2, 254]).collect();
        let mut raw = Vec::new();
        for &r in &values {
            for &g in &values {
                for &b in &values {
                    raw.extend([r, g, b]);
                }
            }
        }
        raw.extend([7, 8, 9, 10, 11, 12]);
        assert_ne!((raw.len() / 3) % 4, 0);
        let got = lab_pixels(&raw);
        assert_eq!(got.len(), raw.len() / 3);
        for (p, l) in raw.chunks_exact(3).zip(got) {
            assert_eq!(
                l.map(f32::to_bits),
                lab([p[0], p[1], p[2]]).map(f32::to_bits),
                "{p:?}"
            );
        }
    }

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

    /// The Lab step by AVX intrinsics (the version this CPU runs where it has AVX2) gives what
    /// the portable one gives, bit for bit, for every one of the 2^24 sRGB colours.
    #[test]
    fn the_avx2_lab_step_is_the_portable_one() {
        #[multiversion::multiversion(targets("x86_64+avx+avx2"))]
        fn fast(linear: [[f32; 8]; 3]) -> [[f32; 8]; 3] {
            #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
            #[multiversion::target::target_cfg(all(
                target_arch = "x86_64",
                target_feature = "avx2"
            ))]
            #[multiversion::inherit_target]
            fn step(linear: [[f32; 8]; 3]) -> [[f32; 8]; 3] {
                lab8_avx2(linear)
            }
            #[cfg(not(all(target_arch = "x86_64", not(target_feature = "avx2"))))]
            fn step(linear: [[f32; 8]; 3]) -> [[f32; 8]; 3] {
                lab8_wide(linear)
            }
            #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
            #[multiversion::target::target_cfg(not(all(
                target_arch = "x86_64",
                target_feature = "avx2"
            )))]
            fn step(linear: [[f32; 8]; 3]) -> [[f32; 8]; 3] {
                lab8_wide(linear)
            }
            step(linear)
        }
        let lut = &*SRGB_TO_LINEAR_F32;
        let bits = |lab: [[f32; 8]; 3]| lab.map(|c| c.map(f32::to_bits));
        let mut differ = 0_u32;
        // Eight blues a group, every red and green.
        for r in 0..256 {
            for g in 0..256 {
                for b0 in (0..256).step_by(8) {
                    let linear = [
                        [lut[r]; 8],
                        [lut[g]; 8],
                        std::array::from_fn(|k| lut[b0 + k]),
                    ];
                    if bits(fast(linear)) != bits(lab8_wide(linear)) {
                        differ += 1;
                    }
                }
            }
        }
        assert_eq!(differ, 0, "groups of eight colours that differ");
    }

    /// The assignment step one pixel at a time, with the same update and connectivity pass:
    /// what [`slic`]'s tiled, eight-lane assignment must give, label for label.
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

    /// The tiled, eight-lane assignment gives the labels of the plain loop, on noisy images
    /// with depth holes whose widths and grid steps leave every remainder of a tile and of a
    /// group of eight, windows wider than a tile, images under eight pixels wide, and flat
    /// images where the first of equally near centres wins.
    #[test]
    fn superpixels_are_those_of_the_plain_loop() {
        let mut rng = crate::synth::rng::Rng::new(21);
        // Strong noise, and weak noise on smooth depth, where most of a window's far pixels
        // are left by the spatial bound alone; no noise, where ties between centres decide.
        for ((w, h, step), noise) in [
            (53, 41, 6),
            (64, 48, 7),
            (37, 29, 5),
            (70, 33, 8),
            (3, 20, 2),
            (1, 9, 2),
            (100, 70, 20),
        ]
        .into_iter()
        .flat_map(|size| [(size, 40.0), (size, 2.0), (size, 0.0)])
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

    /// The assignment's group step by AVX intrinsics (the version this CPU runs where it has
    /// AVX2) gives what the portable one gives, bit for bit: distances, owners and the groups
    /// it leaves alone, with missing depth, pixels outside the window, ties and far centres.
    #[test]
    fn the_avx2_group_step_is_the_portable_one() {
        #[multiversion::multiversion(targets("x86_64+avx+avx2"))]
        fn fast(group: &Group, old: [f32; 8], owner: [u32; 8]) -> Option<([f32; 8], [u32; 8])> {
            #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
            #[multiversion::target::target_cfg(all(
                target_arch = "x86_64",
                target_feature = "avx2"
            ))]
            #[multiversion::inherit_target]
            fn step(g: &Group, old: [f32; 8], owner: [u32; 8]) -> Option<([f32; 8], [u32; 8])> {
                nearer_avx2(g, old, owner)
            }
            #[cfg(not(all(target_arch = "x86_64", not(target_feature = "avx2"))))]
            fn step(g: &Group, old: [f32; 8], owner: [u32; 8]) -> Option<([f32; 8], [u32; 8])> {
                nearer_wide(g, old, owner)
            }
            #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
            #[multiversion::target::target_cfg(not(all(
                target_arch = "x86_64",
                target_feature = "avx2"
            )))]
            fn step(g: &Group, old: [f32; 8], owner: [u32; 8]) -> Option<([f32; 8], [u32; 8])> {
                nearer_wide(g, old, owner)
            }
            step(group, old, owner)
        }
        fn unit(seed: &mut u64) -> f32 {
            *seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (*seed >> 40) as f32 / (1_u64 << 24) as f32
        }
        fn lanes(seed: &mut u64, scale: f32) -> [f32; 8] {
            std::array::from_fn(|_| scale * unit(seed))
        }
        let bits = |r: Option<([f32; 8], [u32; 8])>| r.map(|(b, o)| (b.map(f32::to_bits), o));
        let mut seed = 7_u64;
        let (mut left_alone, mut changed) = (0, 0);
        for case in 0..4000 {
            let r = &mut seed;
            let mut pixels = [
                lanes(r, 100.0),
                lanes(r, 40.0),
                lanes(r, 40.0),
                lanes(r, 30.0),
            ];
            for (j, d) in pixels[3].iter_mut().enumerate() {
                if (case + j) % 5 == 0 {
                    *d = f32::NAN;
                }
            }
            let outside = std::array::from_fn(|j| {
                if (case + j) % 7 == 0 {
                    f32::INFINITY
                } else {
                    0.0
                }
            });
            let group = Group {
                pixels,
                centre: [
                    50.0 * unit(r),
                    20.0 * unit(r),
                    20.0 * unit(r),
                    15.0 * unit(r),
                ],
                k: case as u32,
                dx2: lanes(r, 300.0),
                outside,
                spatial: 2.0 * unit(r),
                dy2: 300.0 * unit(r),
            };
            let owner = std::array::from_fn(|j| j as u32);
            // Pixels not yet reached, pixels already near another centre (nearer than the
            // spatial part alone, or some of them), and a tie.
            let mut olds = vec![[f32::INFINITY; 8], lanes(r, 3000.0), lanes(r, 1.0)];
            if let Some((tie, _)) = nearer_wide(&group, [f32::INFINITY; 8], owner) {
                olds.push(tie);
            }
            for old in olds {
                let portable = nearer_wide(&group, old, owner);
                assert_eq!(
                    bits(fast(&group, old, owner)),
                    bits(portable),
                    "case {case}"
                );
                match portable {
                    None => left_alone += 1,
                    Some(_) => changed += 1,
                }
            }
        }
        assert!(
            left_alone > 100 && changed > 100,
            "{left_alone} / {changed}"
        );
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
