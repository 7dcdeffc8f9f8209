//! Pictures of a frame's channels: depth through a perceptual colour map, labels through a
//! fixed palette (the same colour for a class everywhere in the program); and the one sRGB to
//! CIELAB conversion of the program.

use super::{DepthMap, LabelMap};

/// A turbo-like colour map of t in [0, 1] (near = blue, far = red).
#[must_use]
pub fn colour_map(t: f64) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    // Polynomial fit of Google's Turbo (Mikhailov 2019).
    let r = 0.135_721_4
        + t * (4.615_392_6
            + t * (-42.660_322_2 + t * (132.131_082_8 + t * (-152.942_393_9 + t * 59.286_379_3))));
    let g = 0.091_402_6
        + t * (2.194_188_4
            + t * (4.842_966_6 + t * (-14.185_033_3 + t * (4.277_298_9 + t * 2.829_566_0))));
    let b = 0.106_673_3
        + t * (12.641_946_5
            + t * (-60.582_048_5 + t * (110.362_767_0 + t * (-89.903_109_1 + t * 27.348_249_3))));
    [
        (r.clamp(0.0, 1.0) * 255.0) as u8,
        (g.clamp(0.0, 1.0) * 255.0) as u8,
        (b.clamp(0.0, 1.0) * 255.0) as u8,
    ]
}

/// Depth coloured from 0.5 m to 8 m; missing depth is black.
#[must_use]
pub fn depth_image(depth: &DepthMap) -> image::RgbImage {
    image::RgbImage::from_fn(depth.width, depth.height, |x, y| {
        let d = depth.at(x, y);
        if d.is_finite() && d > 0.0 {
            image::Rgb(colour_map((f64::from(d) - 0.5) / 7.5))
        } else {
            image::Rgb([0, 0, 0])
        }
    })
}

/// A distinct colour per class id (0 = unlabeled is black).
#[must_use]
pub fn class_colour(id: u16) -> [u8; 3] {
    if id == 0 {
        return [0, 0, 0];
    }
    // Golden-ratio hues at two lightness levels.
    let h = (f64::from(id) * 0.618_033_988_75).fract();
    let v = if id.is_multiple_of(2) { 0.95 } else { 0.75 };
    let s = 0.65;
    let i = (h * 6.0).floor();
    let f = h * 6.0 - i;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - f * s), v * (1.0 - (1.0 - f) * s));
    let (r, g, b) = match i as u32 % 6 {
        0 => (v, t, p),
        1 => (q, v, p),
        2 => (p, v, t),
        3 => (p, q, v),
        4 => (t, p, v),
        _ => (v, p, q),
    };
    [(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8]
}

/// Labels coloured by class.
#[must_use]
pub fn label_image(labels: &LabelMap) -> image::RgbImage {
    image::RgbImage::from_fn(labels.width, labels.height, |x, y| {
        image::Rgb(class_colour(labels.at(x, y)))
    })
}

/// sRGB component to linear light, for each of the 256 values.
static SRGB_TO_LINEAR: std::sync::LazyLock<[f64; 256]> = std::sync::LazyLock::new(|| {
    let mut t = [0.0; 256];
    for (i, v) in t.iter_mut().enumerate() {
        let c = i as f64 / 255.0;
        *v = if c <= 0.040_45 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        };
    }
    t
});

/// The cube root of a positive finite number, to about 1e-12 relative: an exponent-thirding
/// first guess (a few percent off) and two Halley steps, whose error cubes each time. Lab
/// conversion runs for thousands of pixels per region, and the standard library's correctly
/// rounded `cbrt` is several times slower.
#[must_use]
pub fn cube_root(t: f64) -> f64 {
    if !(t.is_finite() && t > 0.0) {
        return t.cbrt();
    }
    // A guess within a few percent: a third of the exponent (the bit pattern's division by
    // three, Kahan's trick).
    let mut y = f64::from_bits(t.to_bits() / 3 + 0x2a9f_7893_782d_a1ce);
    for _ in 0..2 {
        let y3 = y * y * y;
        y *= (y3 + 2.0 * t) / (2.0 * y3 + t);
    }
    y
}

/// Linear-light RGB (0..1) of an sRGB colour.
#[must_use]
pub fn linear_rgb(rgb: [u8; 3]) -> [f64; 3] {
    let lut = &*SRGB_TO_LINEAR;
    [
        lut[usize::from(rgb[0])],
        lut[usize::from(rgb[1])],
        lut[usize::from(rgb[2])],
    ]
}

/// CIELAB (D65) of an sRGB colour.
#[must_use]
pub fn lab(rgb: [u8; 3]) -> [f64; 3] {
    lab_of_linear(linear_rgb(rgb))
}

/// [`lab`] of four sRGB colours at once, bit for bit the same values: the same operations in
/// the same order, a colour a lane (the exponent-thirding guess of [`cube_root`] a lane at a
/// time, as vectors have no 64-bit division).
#[must_use]
pub fn lab_x4(rgb: [[u8; 3]; 4]) -> [[f64; 3]; 4] {
    use wide::f64x4;
    let lin = rgb.map(linear_rgb);
    let (r, g, b) = (
        f64x4::new(lin.map(|c| c[0])),
        f64x4::new(lin.map(|c| c[1])),
        f64x4::new(lin.map(|c| c[2])),
    );
    let x = (f64x4::splat(0.412_456_4) * r
        + f64x4::splat(0.357_576_1) * g
        + f64x4::splat(0.180_437_5) * b)
        / f64x4::splat(0.950_47);
    let y =
        f64x4::splat(0.212_672_9) * r + f64x4::splat(0.715_152_2) * g + f64x4::splat(0.072_175) * b;
    let z = (f64x4::splat(0.019_333_9) * r
        + f64x4::splat(0.119_192) * g
        + f64x4::splat(0.950_304_1) * b)
        / f64x4::splat(1.088_83);
    let f = |t: f64x4| {
        // Every lane above the knee is positive and finite, so `cube_root`'s fallback is never
        // taken there; the lanes below take the linear part.
        let guess = t
            .to_array()
            .map(|v| f64::from_bits(v.to_bits() / 3 + 0x2a9f_7893_782d_a1ce));
        let mut root = f64x4::new(guess);
        for _ in 0..2 {
            let y3 = root * root * root;
            root *= (y3 + f64x4::splat(2.0) * t) / (f64x4::splat(2.0) * y3 + t);
        }
        let linear = f64x4::splat(7.787) * t + f64x4::splat(16.0 / 116.0);
        t.simd_gt(f64x4::splat(0.008_856)).select(root, linear)
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    let l = (f64x4::splat(116.0) * fy - f64x4::splat(16.0)).to_array();
    let a = (f64x4::splat(500.0) * (fx - fy)).to_array();
    let bb = (f64x4::splat(200.0) * (fy - fz)).to_array();
    std::array::from_fn(|k| [l[k], a[k], bb[k]])
}

/// [`lab_x4`] by AVX intrinsics, for callers that choose AVX2 at run time (`wide`'s vectors
/// are fixed when that crate is compiled: two SSE halves on the x86-64 baseline). The same
/// operations in the same order, so the same bits.
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
#[target_feature(enable = "avx,avx2")]
#[inline]
#[must_use]
pub(crate) fn lab_x4_avx2(rgb: [[u8; 3]; 4]) -> [[f64; 3]; 4] {
    use std::arch::x86_64::{
        __m256d, _CMP_GT_OQ, _mm256_add_pd, _mm256_blendv_pd, _mm256_cmp_pd, _mm256_div_pd,
        _mm256_mul_pd, _mm256_set1_pd, _mm256_sub_pd,
    };
    let lin = rgb.map(linear_rgb);
    let v = |x: [f64; 4]| -> __m256d { bytemuck::cast(x) };
    let k = |c: f64| _mm256_set1_pd(c);
    let (r, g, b) = (
        v(lin.map(|c| c[0])),
        v(lin.map(|c| c[1])),
        v(lin.map(|c| c[2])),
    );
    let sum3 = |cr: f64, cg: f64, cb: f64| {
        _mm256_add_pd(
            _mm256_add_pd(_mm256_mul_pd(k(cr), r), _mm256_mul_pd(k(cg), g)),
            _mm256_mul_pd(k(cb), b),
        )
    };
    let x = _mm256_div_pd(sum3(0.412_456_4, 0.357_576_1, 0.180_437_5), k(0.950_47));
    let y = sum3(0.212_672_9, 0.715_152_2, 0.072_175);
    let z = _mm256_div_pd(sum3(0.019_333_9, 0.119_192, 0.950_304_1), k(1.088_83));
    let f = |t: __m256d| {
        let lanes: [f64; 4] = bytemuck::cast(t);
        let mut root = v(lanes.map(|v| f64::from_bits(v.to_bits() / 3 + 0x2a9f_7893_782d_a1ce)));
        for _ in 0..2 {
            let y3 = _mm256_mul_pd(_mm256_mul_pd(root, root), root);
            let num = _mm256_add_pd(y3, _mm256_mul_pd(k(2.0), t));
            let den = _mm256_add_pd(_mm256_mul_pd(k(2.0), y3), t);
            root = _mm256_mul_pd(root, _mm256_div_pd(num, den));
        }
        let linear = _mm256_add_pd(_mm256_mul_pd(k(7.787), t), k(16.0 / 116.0));
        _mm256_blendv_pd(linear, root, _mm256_cmp_pd::<_CMP_GT_OQ>(t, k(0.008_856)))
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    let l: [f64; 4] = bytemuck::cast(_mm256_sub_pd(_mm256_mul_pd(k(116.0), fy), k(16.0)));
    let a: [f64; 4] = bytemuck::cast(_mm256_mul_pd(k(500.0), _mm256_sub_pd(fx, fy)));
    let bb: [f64; 4] = bytemuck::cast(_mm256_mul_pd(k(200.0), _mm256_sub_pd(fy, fz)));
    std::array::from_fn(|i| [l[i], a[i], bb[i]])
}

/// CIELAB (D65) of a linear-light RGB colour (0..1), such as the mean of several pixels.
#[must_use]
pub fn lab_of_linear([r, g, b]: [f64; 3]) -> [f64; 3] {
    let x = (0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b) / 0.950_47;
    let y = 0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b;
    let z = (0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b) / 1.088_83;
    let f = |t: f64| {
        if t > 0.008_856 {
            cube_root(t)
        } else {
            7.787 * t + 16.0 / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

#[cfg(test)]
mod cube_root_tests {
    use super::{cube_root, lab, lab_x4};

    /// Four at a time gives the very bits of one at a time, over a lattice of the sRGB cube
    /// (every third value on each axis, both ends included) and the values near the knee.
    #[test]
    fn lab_x4_is_lab_bit_for_bit() {
        let values: Vec<u8> = (0..=255).step_by(3).chain([1, 2, 4, 5, 254]).collect();
        let mut colours = Vec::new();
        for &r in &values {
            for &g in &values {
                for &b in &values {
                    colours.push([r, g, b]);
                }
            }
        }
        for four in colours.chunks_exact(4) {
            let got = lab_x4([four[0], four[1], four[2], four[3]]);
            for (c, l) in four.iter().zip(got) {
                assert_eq!(l.map(f64::to_bits), lab(*c).map(f64::to_bits), "{c:?}");
            }
        }
    }

    /// Within 1e-11 relative of the correctly rounded cube root over the range Lab needs
    /// (and beyond); non-positive and non-finite inputs fall back to `cbrt`.
    #[test]
    fn cube_root_matches_cbrt() {
        let mut t = 1e-6;
        while t < 1e6 {
            let (got, want) = (cube_root(t), t.cbrt());
            assert!(((got - want) / want).abs() < 1e-11, "{t}: {got} vs {want}");
            t *= 1.0137;
        }
        assert_eq!(cube_root(0.0), 0.0);
        assert_eq!(cube_root(-8.0), -2.0);
        assert!(cube_root(f64::NAN).is_nan());
    }
}
