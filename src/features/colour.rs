//! Colour statistics of a region in CIELAB, the input of the colour attribute classifier.

use crate::frame::Frame;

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

/// CIELAB (D65) of an sRGB colour.
#[must_use]
pub fn lab(rgb: [u8; 3]) -> [f64; 3] {
    let lut = &*SRGB_TO_LINEAR;
    let (r, g, b) = (
        lut[usize::from(rgb[0])],
        lut[usize::from(rgb[1])],
        lut[usize::from(rgb[2])],
    );
    let x = (0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b) / 0.950_47;
    let y = 0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b;
    let z = (0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b) / 1.088_83;
    let f = |t: f64| {
        if t > 0.008_856 {
            t.cbrt()
        } else {
            7.787 * t + 16.0 / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// Mean, standard deviation and median of L, a, b over the pixels, and the share of pixels
/// nearest (in Lab) to each of the eight reference colours. At most 2000 pixels are read,
/// evenly spaced. All zeros for an empty mask.
#[must_use]
pub fn colour_features(frame: &Frame, pixels: &[u32]) -> [f64; 17] {
    let mut out = [0.0; 17];
    if pixels.is_empty() {
        return out;
    }
    let protos: Vec<[f64; 3]> = PROTOTYPES.iter().map(|p| lab(*p)).collect();
    let w = frame.width();
    let step = (pixels.len() / 2000).max(1);
    let labs: Vec<[f64; 3]> = pixels
        .iter()
        .step_by(step)
        .map(|&p| lab(frame.rgb.get_pixel(p % w, p / w).0))
        .collect();
    let n = labs.len() as f64;
    for c in 0..3 {
        let mut v: Vec<f64> = labs.iter().map(|l| l[c]).collect();
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        v.sort_by(f64::total_cmp);
        out[c] = mean;
        out[3 + c] = var.sqrt();
        out[6 + c] = v[v.len() / 2];
    }
    for l in &labs {
        let mut best = (0, f64::INFINITY);
        for (k, p) in protos.iter().enumerate() {
            let d = (l[0] - p[0]).powi(2) + (l[1] - p[1]).powi(2) + (l[2] - p[2]).powi(2);
            if d < best.1 {
                best = (k, d);
            }
        }
        out[9 + best.0] += 1.0 / n;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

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
