//! Colour statistics of a region in CIELAB, the input of the colour attribute classifier.

use crate::frame::Frame;
pub use crate::frame::colour::lab;

/// Reference colours of the paper's eight colour names (sRGB), in the class list's order:
/// red, green, blue, yellow, brown, black, white, gray.
const PROTOTYPES: [[u8; 3]; 8] = [
    [200, 30, 30],
    [40, 150, 50],
    [40, 60, 180],
    [230, 210, 40],
    [120, 80, 40],
    [20, 20, 20],
    [240, 240, 240],
    [128, 128, 128],
];

/// Entries of [`colour_features`]'s table of colours met (a power of two).
const MEMO_BITS: u32 = 10;
const MEMO: usize = 1 << MEMO_BITS;

/// The names of [`colour_features`], in order.
pub const COLOUR_FEATURE_NAMES: [&str; 17] = [
    "mean_l",
    "mean_a",
    "mean_b",
    "std_l",
    "std_a",
    "std_b",
    "median_l",
    "median_a",
    "median_b",
    "near_red",
    "near_green",
    "near_blue",
    "near_yellow",
    "near_brown",
    "near_black",
    "near_white",
    "near_gray",
];

/// Mean, standard deviation and median of L, a, b over the pixels, and the share of pixels
/// nearest (in Lab) to each of the eight reference colours. At most 2000 pixels are read,
/// evenly spaced. All zeros for an empty mask.
#[must_use]
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
pub fn colour_features(frame: &Frame, pixels: &[u32]) -> [f64; 17] {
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

    let mut out = [0.0; 17];
    if pixels.is_empty() {
        return out;
    }
    let protos: [[f64; 3]; 8] = PROTOTYPES.map(lab);
    let raw = frame.rgb.as_raw();
    let step = (pixels.len() / 2000).max(1);
    // L, a and b of the read pixels, a channel each (the medians select within them).
    let mut nearest = [0u32; 8];
    let mut channels: [Vec<f64>; 3] =
        std::array::from_fn(|_| Vec::with_capacity(2000.min(pixels.len())));
    // The RGB values met so far in a small direct-mapped table, each with the first read
    // pixel of that value: a region's pixels repeat their colours, and the Lab value and
    // nearest reference colour are pure functions of the RGB value, so a repeat takes the
    // first one's and the features stay bit for bit what they were. The first of each colour
    // is computed, four at a time.
    let keys: Vec<u32> = pixels
        .iter()
        .step_by(step)
        .filter_map(|&p| {
            let k = 3 * p as usize;
            let &[r, g, b] = raw
                .get(k..k + 3)
                .and_then(|s| <&[u8; 3]>::try_from(s).ok())?;
            Some(u32::from_be_bytes([0, r, g, b]))
        })
        .collect();
    let mut memo = vec![(u32::MAX, 0usize); MEMO];
    // Each read pixel's first pixel of its colour (itself for a first).
    let mut first: Vec<usize> = Vec::with_capacity(keys.len());
    let mut firsts: Vec<usize> = Vec::new();
    for (i, &key) in keys.iter().enumerate() {
        let slot = &mut memo[(key.wrapping_mul(0x9e37_79b1) >> (32 - MEMO_BITS)) as usize];
        if slot.0 == key {
            first.push(slot.1);
        } else {
            *slot = (key, i);
            first.push(i);
            firsts.push(i);
        }
    }
    let nearest_of = |l: &[f64; 3]| {
        let mut best = (0, f64::INFINITY);
        for (k, q) in protos.iter().enumerate() {
            let d = (l[0] - q[0]).powi(2) + (l[1] - q[1]).powi(2) + (l[2] - q[2]).powi(2);
            if d < best.1 {
                best = (k, d);
            }
        }
        best.0 as u8
    };
    let mut found: Vec<([f64; 3], u8)> = vec![([0.0; 3], 0); keys.len()];
    for four in firsts.chunks(4) {
        let mut rgb = [[0u8; 3]; 4];
        for (c, &i) in rgb.iter_mut().zip(four) {
            let [_, r, g, b] = keys[i].to_be_bytes();
            *c = [r, g, b];
        }
        for (&i, l) in four.iter().zip(lab4(rgb)) {
            found[i] = (l, nearest_of(&l));
        }
    }
    for &f in &first {
        let (l, best) = found[f];
        nearest[usize::from(best)] += 1;
        for (c, v) in channels.iter_mut().zip(l) {
            c.push(v);
        }
    }
    if channels[0].is_empty() {
        return out;
    }
    let n = channels[0].len() as f64;
    // Each share as n additions of 1/n, as it was first summed pixel by pixel, so that the
    // features (and the models trained on them) keep their exact values.
    for (share, count) in out[9..].iter_mut().zip(nearest) {
        for _ in 0..count {
            *share += 1.0 / n;
        }
    }
    for (c, v) in channels.iter_mut().enumerate() {
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        // The median by selection, not a full sort.
        let mid = v.len() / 2;
        let (_, median, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
        out[c] = mean;
        out[3 + c] = var.sqrt();
        out[6 + c] = *median;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The features by the plain per-pixel computation, without the table of colours met.
    fn reference(frame: &Frame, pixels: &[u32]) -> [f64; 17] {
        let protos: [[f64; 3]; 8] = PROTOTYPES.map(lab);
        let raw = frame.rgb.as_raw();
        let mut nearest = [0u32; 8];
        let mut channels: [Vec<f64>; 3] = Default::default();
        for &p in pixels.iter().step_by((pixels.len() / 2000).max(1)) {
            let k = 3 * p as usize;
            let l = lab([raw[k], raw[k + 1], raw[k + 2]]);
            let d = |q: &[f64; 3]| {
                (l[0] - q[0]).powi(2) + (l[1] - q[1]).powi(2) + (l[2] - q[2]).powi(2)
            };
            let mut best = 0;
            for k in 1..8 {
                if d(&protos[k]) < d(&protos[best]) {
                    best = k;
                }
            }
            nearest[best] += 1;
            for (c, v) in channels.iter_mut().zip(l) {
                c.push(v);
            }
        }
        let mut out = [0.0; 17];
        let n = channels[0].len() as f64;
        for (share, count) in out[9..].iter_mut().zip(nearest) {
            for _ in 0..count {
                *share += 1.0 / n;
            }
        }
        for (c, v) in channels.iter_mut().enumerate() {
            let mean = v.iter().sum::<f64>() / n;
            let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
            v.sort_by(f64::total_cmp);
            out[c] = mean;
            out[3 + c] = var.sqrt();
            out[6 + c] = v[v.len() / 2];
        }
        out
    }

    /// Bit for bit the per-pixel computation, on a frame of many colours (more than the
    /// table holds, so that its entries collide and are replaced) and on a few regions.
    #[test]
    fn the_table_of_colours_met_keeps_the_features_exact() {
        let mut frame = crate::synth::generate(1, 3, &crate::synth::SynthConfig::default()).frame;
        let mut rng = crate::synth::rng::Rng::new(5);
        for (k, p) in frame.rgb.pixels_mut().enumerate() {
            if k % 3 == 0 {
                p.0 = [
                    rng.int(0, 255) as u8,
                    rng.int(0, 255) as u8,
                    rng.int(0, 255) as u8,
                ];
            }
        }
        let all: Vec<u32> = (0..frame.rgb.width() * frame.rgb.height()).collect();
        let some: Vec<u32> = all
            .iter()
            .copied()
            .filter(|p| p % 7 < 3)
            .take(1500)
            .collect();
        for pixels in [&all, &some, &all[..10]] {
            let (got, want) = (colour_features(&frame, pixels), reference(&frame, pixels));
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits));
        }
    }

    #[test]
    fn lab_of_white_black_and_red() {
        let w = lab([255, 255, 255]);
        assert!((w[0] - 100.0).abs() < 0.01 && w[1].abs() < 0.01 && w[2].abs() < 0.01);
        assert!(lab([0, 0, 0])[0].abs() < 1e-9);
        // sRGB red is about (53.2, 80.1, 67.2).
        let r = lab([255, 0, 0]);
        assert!(
            (r[0] - 53.24).abs() < 0.1 && (r[1] - 80.09).abs() < 0.2 && (r[2] - 67.2).abs() < 0.2
        );
    }
}
