//! Dense local descriptors for the scene classifier: HOG-like gradient orientation histograms
//! of the grey image and of the depth map on a regular grid, with the patch's mean colour and
//! its room geometry (height above the floor, shares of horizontal and vertical normals),
//! quantised by a k-means codebook into a spatial pyramid (levels 0, 1, 2) of visual words
//! (Lazebnik et al. 2006).

use serde::{Deserialize, Serialize};

use crate::frame::Frame;
use crate::frame::colour::{lab_of_linear, linear_rgb};
use crate::geometry::FrameAnalysis;
use crate::synth::rng::Rng;
use crate::util::hypot_finite;

/// Working resolution of the descriptors (the frame is resampled to it).
const WIDTH: usize = 160;
const HEIGHT: usize = 120;
/// Cell size in working pixels; a descriptor covers 2 x 2 cells, on a grid of one cell.
const CELL: usize = 8;
const ORIENTATIONS: usize = 8;
/// Length of one descriptor: grey and depth histograms, the patch's mean Lab, and its mean
/// height, horizontal share and vertical share.
pub const DESCRIPTOR_LEN: usize = 2 * 4 * ORIENTATIONS + 6;

/// One descriptor and its position in the image (0..1 on both axes).
#[derive(Clone, Debug)]
pub struct Descriptor {
    pub x: f64,
    pub y: f64,
    pub values: [f32; DESCRIPTOR_LEN],
}

/// Area-averaged resampling of two channels at once to the working resolution; NaN values
/// are skipped. One pass over the input in row order, each pixel added to the working pixel
/// it falls in (for 640x480, blocks of 4 x 4, summed in the same order as block by block).
fn resample(
    width: usize,
    height: usize,
    value: impl Fn(usize, usize) -> [f32; 2],
) -> [Vec<f32>; 2] {
    let mut sum = [vec![0.0f32; WIDTH * HEIGHT], vec![0.0f32; WIDTH * HEIGHT]];
    let mut count = [vec![0u32; WIDTH * HEIGHT], vec![0u32; WIDTH * HEIGHT]];
    let column: Vec<usize> = (0..width)
        .map(|x| (x * WIDTH / width.max(1)).min(WIDTH - 1))
        .collect();
    for y in 0..height {
        let row = (y * HEIGHT / height.max(1)).min(HEIGHT - 1) * WIDTH;
        for (x, &u) in column.iter().enumerate() {
            for (k, q) in value(x, y).into_iter().enumerate() {
                if q.is_finite() {
                    sum[k][row + u] += q;
                    count[k][row + u] += 1;
                }
            }
        }
    }
    std::array::from_fn(|k| {
        sum[k]
            .iter()
            .zip(&count[k])
            .map(|(&s, &n)| if n > 0 { s / n as f32 } else { f32::NAN })
            .collect()
    })
}

/// [`resample`] of the grey image and of depth (NaN where not positive) for a frame of
/// exactly 4 x 4 input pixels per working pixel, bit for bit its values: each input row's
/// grey values computed into a row buffer (a loop the compiler vectorises, with the same
/// operations in the same order per pixel), then added to their working pixels in the same
/// order as there, and missing depth added as 0.0 (which leaves a sum of positive values
/// as it is) rather than branched over.
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
fn resample_grey_depth(raw: &[u8], depth: &[f32]) -> [Vec<f32>; 2] {
    const BLOCK: usize = 4;
    let w = WIDTH * BLOCK;
    let mut grey = vec![0.0f32; WIDTH * HEIGHT];
    let mut depth_sum = vec![0.0f32; WIDTH * HEIGHT];
    let mut depth_count = vec![0u32; WIDTH * HEIGHT];
    let mut row = vec![0.0f32; w];
    for (y, (rgb, d)) in raw
        .chunks_exact(w * 3)
        .zip(depth.chunks_exact(w))
        .take(HEIGHT * BLOCK)
        .enumerate()
    {
        for (g, p) in row.iter_mut().zip(rgb.chunks_exact(3)) {
            *g = (0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2]))
                / 255.0;
        }
        let out = (y / BLOCK) * WIDTH;
        let sums = grey[out..out + WIDTH]
            .iter_mut()
            .zip(row.chunks_exact(BLOCK));
        for (s, g) in sums {
            *s = *s + g[0] + g[1] + g[2] + g[3];
        }
        let sums = depth_sum[out..out + WIDTH]
            .iter_mut()
            .zip(&mut depth_count[out..out + WIDTH])
            .zip(d.chunks_exact(BLOCK));
        for ((s, n), d) in sums {
            for &v in d {
                let ok = v.is_finite() && v > 0.0;
                *s += if ok { v } else { 0.0 };
                *n += u32::from(ok);
            }
        }
    }
    let cell = (BLOCK * BLOCK) as f32;
    for g in &mut grey {
        *g /= cell;
    }
    let depth = depth_sum
        .iter()
        .zip(&depth_count)
        .map(|(&s, &n)| if n > 0 { s / n as f32 } else { f32::NAN })
        .collect();
    [grey, depth]
}

/// The grey image (0..1) and depth (NaN where missing) at the working resolution.
#[inline]
fn grey_and_depth(frame: &Frame) -> [Vec<f32>; 2] {
    let (w, h) = (frame.width() as usize, frame.height() as usize);
    let raw = frame.rgb.as_raw();
    if w == 4 * WIDTH && h == 4 * HEIGHT && raw.len() == w * h * 3 {
        return resample_grey_depth(raw, &frame.depth.metres);
    }
    resample(w, h, |x, y| {
        let p = &raw[(y * w + x) * 3..(y * w + x) * 3 + 3];
        let d = frame.depth.metres[y * w + x];
        [
            (0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2])) / 255.0,
            if d.is_finite() && d > 0.0 {
                d
            } else {
                f32::NAN
            },
        ]
    })
}

/// The unsigned orientation bin (0..8 over 0..pi) of a gradient, by which side of each bin
/// boundary it lies on (no arctangent: this runs for every working pixel of two channels).
// Inlined into its multiversioned callers, so that it is compiled for their instruction set.
#[inline(always)]
#[allow(clippy::inline_always)]
fn orientation_bin(gx: f32, gy: f32) -> u8 {
    // Fold onto the upper half plane: orientation is unsigned.
    let (gx, gy) = if gy < 0.0 || (gy == 0.0 && gx < 0.0) {
        (-gx, -gy)
    } else {
        (gx, gy)
    };
    let mut bin = 0u8;
    for &(c, s) in &BOUNDARIES {
        // The angle of (gx, gy) is at least the boundary's where the cross product is >= 0.
        if c * gy - s * gx >= 0.0 {
            bin += 1;
        }
    }
    bin.min(ORIENTATIONS as u8 - 1)
}

/// cos and sin of the bin boundaries k pi / 8, k = 1..7.
const BOUNDARIES: [(f32, f32); ORIENTATIONS - 1] = [
    (0.923_879_5, 0.382_683_43),
    (0.707_106_77, 0.707_106_77),
    (0.382_683_43, 0.923_879_5),
    (0.0, 1.0),
    (-0.382_683_43, 0.923_879_5),
    (-0.707_106_77, 0.707_106_77),
    (-0.923_879_5, 0.382_683_43),
];

/// The gradient of a channel at every working pixel: its magnitude and its unsigned
/// orientation bin (8 bins over 0..pi), or magnitude 0 where a neighbour is missing or the
/// pixel is on the border. Computed once per channel, not once per overlapping descriptor.
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
fn gradients(channel: &[f32]) -> Vec<(f32, u8)> {
    let mut out = vec![(0.0, 0); WIDTH * HEIGHT];
    for y in 1..HEIGHT - 1 {
        for x in 1..WIDTH - 1 {
            let at = |xx: usize, yy: usize| channel[yy * WIDTH + xx];
            let gx = at(x + 1, y) - at(x - 1, y);
            let gy = at(x, y + 1) - at(x, y - 1);
            if !gx.is_finite() || !gy.is_finite() {
                continue;
            }
            out[y * WIDTH + x] = (hypot_finite(gx, gy), orientation_bin(gx, gy));
        }
    }
    out
}

/// Gradient orientation histograms (unsigned, 8 bins, magnitude-weighted) of the 2 x 2 cells
/// whose top-left cell is (cx, cy), L2-normalised with SIFT's clipping at 0.2.
#[inline]
fn hog(gradients: &[(f32, u8)], cx: usize, cy: usize, out: &mut [f32]) {
    for v in out.iter_mut() {
        *v = 0.0;
    }
    for y in cy * CELL..(cy + 2) * CELL {
        let row = &gradients[y * WIDTH + cx * CELL..y * WIDTH + (cx + 2) * CELL];
        for (dx, &(m, bin)) in row.iter().enumerate() {
            let x = cx * CELL + dx;
            let cell = (y / CELL - cy) * 2 + (x / CELL - cx);
            out[cell * ORIENTATIONS + usize::from(bin)] += m;
        }
    }
    for _ in 0..2 {
        let norm = out.iter().map(|v| v * v).sum::<f32>().sqrt();
        if norm > 1e-9 {
            for v in out.iter_mut() {
                *v = (*v / norm).min(0.2);
            }
        }
    }
    let norm = out.iter().map(|v| v * v).sum::<f32>().sqrt();
    if norm > 1e-9 {
        for v in out.iter_mut() {
            *v /= norm;
        }
    }
}

/// The dense descriptors of a frame, with its geometry.
#[must_use]
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
pub fn dense_descriptors(frame: &Frame, analysis: &FrameAnalysis) -> Vec<Descriptor> {
    let (w, h) = (frame.width() as usize, frame.height() as usize);
    // The grey image, and depth in log scale so that gradients are comparable near and far
    // (the logarithm of each cell's mean, which is cheaper than the mean of the logarithms).
    let [grey, mut depth] = grey_and_depth(frame);
    for d in &mut depth {
        *d = d.ln();
    }
    // Height above the floor / 3 m, horizontal (1) or vertical (1) normal.
    let rot = analysis.alignment.rotation();
    let up = rot.row(1).transpose();
    // Sampled at the centre of each working pixel (not averaged: it is the costly part).
    let room_y = rot.row(1);
    let geo: Vec<Vec<f32>> = {
        let mut channels = vec![vec![f32::NAN; WIDTH * HEIGHT]; 3];
        for v in 0..HEIGHT {
            for u in 0..WIDTH {
                let (x, y) = (
                    (2 * u + 1) * w / (2 * WIDTH),
                    (2 * v + 1) * h / (2 * HEIGHT),
                );
                let i = y * w + x;
                let c = analysis.cloud.points[i];
                if c[2].is_finite() {
                    let q =
                        nalgebra::Vector3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]));
                    channels[0][v * WIDTH + u] = ((room_y.transpose().dot(&q)
                        - analysis.alignment.floor_height)
                        / 3.0) as f32;
                }
                let n = analysis.normals.normals[i];
                if n[0].is_finite() {
                    let d = up.dot(&nalgebra::Vector3::new(
                        f64::from(n[0]),
                        f64::from(n[1]),
                        f64::from(n[2]),
                    ));
                    channels[1][v * WIDTH + u] = f32::from(u8::from(d > 0.94));
                    channels[2][v * WIDTH + u] = f32::from(u8::from(d.abs() < 0.34));
                }
            }
        }
        channels
    };
    // Linear-light RGB at the centre of each working pixel; a descriptor's colour is the
    // Lab of its pixels' mean (one Lab conversion per descriptor, not per pixel).
    let colour: Vec<[f32; 3]> = (0..WIDTH * HEIGHT)
        .map(|i| {
            let (u, v) = (i % WIDTH, i / WIDTH);
            let p = frame
                .rgb
                .get_pixel((u * w / WIDTH) as u32, (v * h / HEIGHT) as u32)
                .0;
            linear_rgb(p).map(|c| c as f32)
        })
        .collect();
    let (grey, depth) = (gradients(&grey), gradients(&depth));
    // Per cell: the sums of the mean Lab's three channels and of the geometry's three
    // channels with their finite counts, so that each descriptor adds four cells.
    let (cells_x, cells_y) = (WIDTH / CELL, HEIGHT / CELL);
    let mut cell_sums = vec![[0.0f32; 9]; cells_x * cells_y];
    for y in 0..cells_y * CELL {
        for x in 0..cells_x * CELL {
            let sums = &mut cell_sums[(y / CELL) * cells_x + x / CELL];
            let i = y * WIDTH + x;
            for (m, c) in sums[..3].iter_mut().zip(colour[i]) {
                *m += c;
            }
            for (k, channel) in geo.iter().enumerate() {
                let v = channel[i];
                if v.is_finite() {
                    sums[3 + k] += v;
                    sums[6 + k] += 1.0;
                }
            }
        }
    }
    let mut out = Vec::new();
    for cy in 0..cells_y - 1 {
        for cx in 0..cells_x - 1 {
            let mut values = [0.0f32; DESCRIPTOR_LEN];
            hog(&grey, cx, cy, &mut values[..4 * ORIENTATIONS]);
            hog(
                &depth,
                cx,
                cy,
                &mut values[4 * ORIENTATIONS..8 * ORIENTATIONS],
            );
            let mut sums = [0.0f32; 9];
            for (dy, dx) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                for (s, c) in sums
                    .iter_mut()
                    .zip(cell_sums[(cy + dy) * cells_x + cx + dx])
                {
                    *s += c;
                }
            }
            let n = (4 * CELL * CELL) as f64;
            let mean = lab_of_linear([
                f64::from(sums[0]) / n,
                f64::from(sums[1]) / n,
                f64::from(sums[2]) / n,
            ]);
            for k in 0..3 {
                values[8 * ORIENTATIONS + k] = (mean[k] / 100.0) as f32;
                values[8 * ORIENTATIONS + 3 + k] = if sums[6 + k] > 0.0 {
                    sums[3 + k] / sums[6 + k]
                } else {
                    0.0
                };
            }
            out.push(Descriptor {
                x: ((cx + 1) * CELL) as f64 / WIDTH as f64,
                y: ((cy + 1) * CELL) as f64 / HEIGHT as f64,
                values,
            });
        }
    }
    out
}

/// The part of a descriptor that describes appearance (the two gradient histograms) and the
/// part that describes colour and surface (mean Lab, height, normal shares). Each gets its own
/// codebook, so that the few surface values are not drowned by the 64 histogram bins.
pub const APPEARANCE: std::ops::Range<usize> = 0..8 * ORIENTATIONS;
pub const SURFACE: std::ops::Range<usize> = 8 * ORIENTATIONS..DESCRIPTOR_LEN;

/// A k-means codebook of visual words over one part (`start..end`) of the descriptor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Codebook {
    pub start: usize,
    pub end: usize,
    pub centres: Vec<Vec<f32>>,
}

/// Squared Euclidean distance, summed in eight lanes so that the compiler can vectorise it
/// (a single running sum forces one addition after another): word assignment is most of
/// the scene classifier's time.
// Inlined into its multiversioned callers, so that it is compiled for their instruction set.
#[inline(always)]
#[allow(clippy::inline_always)]
fn distance2(a: &[f32], b: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            let d = x[k] - y[k];
            lanes[k] += d * d;
        }
    }
    let tail: f32 = ra.iter().zip(rb).map(|(x, y)| (x - y) * (x - y)).sum();
    lanes.iter().sum::<f32>() + tail
}

impl Codebook {
    /// k-means (k-means++ seeding, Lloyd iterations) over the descriptors, seeded.
    #[must_use]
    pub fn train(
        all: &[[f32; DESCRIPTOR_LEN]],
        part: std::ops::Range<usize>,
        k: usize,
        iterations: usize,
        seed: u64,
    ) -> Self {
        let mut rng = Rng::new(seed);
        let mut centres: Vec<Vec<f32>> = Vec::new();
        let (start, end) = (part.start.min(DESCRIPTOR_LEN), part.end.min(DESCRIPTOR_LEN));
        let descriptors: Vec<&[f32]> = all.iter().map(|d| &d[start..end]).collect();
        if descriptors.is_empty() || k == 0 || start >= end {
            return Self {
                start,
                end,
                centres,
            };
        }
        centres.push(descriptors[rng.int(0, descriptors.len() - 1)].to_vec());
        let mut nearest: Vec<f32> = descriptors
            .iter()
            .map(|d| distance2(d, &centres[0]))
            .collect();
        while centres.len() < k.min(descriptors.len()) {
            let total: f64 = nearest.iter().map(|&v| f64::from(v)).sum();
            let mut target = rng.unit() * total;
            let mut pick = descriptors.len() - 1;
            for (i, &v) in nearest.iter().enumerate() {
                target -= f64::from(v);
                if target <= 0.0 {
                    pick = i;
                    break;
                }
            }
            let c = descriptors[pick].to_vec();
            for (n, d) in nearest.iter_mut().zip(&descriptors) {
                *n = n.min(distance2(d, &c));
            }
            centres.push(c);
        }
        let mut book = Self {
            start,
            end,
            centres,
        };
        for _ in 0..iterations {
            let mut sums = vec![vec![0.0f64; end - start]; book.centres.len()];
            let mut counts = vec![0usize; book.centres.len()];
            for d in &descriptors {
                let w = book.nearest(d);
                counts[w] += 1;
                for (s, v) in sums[w].iter_mut().zip(d.iter()) {
                    *s += f64::from(*v);
                }
            }
            for ((c, s), n) in book.centres.iter_mut().zip(&sums).zip(&counts) {
                if *n > 0 {
                    for (cv, sv) in c.iter_mut().zip(s) {
                        *cv = (sv / *n as f64) as f32;
                    }
                }
            }
        }
        book
    }

    /// The visual word of a whole descriptor.
    #[must_use]
    // Inlined into the multiversioned pyramid, so that it is compiled for its instruction set.
    #[inline(always)]
    #[allow(clippy::inline_always)]
    pub fn word(&self, d: &[f32]) -> usize {
        self.nearest(d.get(self.start..self.end).unwrap_or(&[]))
    }

    /// The nearest centre to a descriptor part.
    // Inlined into the multiversioned pyramid, so that it is compiled for its instruction set.
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn nearest(&self, d: &[f32]) -> usize {
        let mut best = (0, f32::INFINITY);
        for (i, c) in self.centres.iter().enumerate() {
            let v = distance2(d, c);
            if v < best.1 {
                best = (i, v);
            }
        }
        best.0
    }

    /// The spatial pyramid: word histograms over the whole image (level 0), 2 x 2 (level 1)
    /// and 4 x 4 cells (level 2), each normalised to sum 1 per cell and weighted 1/4, 1/4,
    /// 1/2 (Lazebnik et al.), then square-rooted (Hellinger), 21 k values.
    #[must_use]
    pub fn pyramid(&self, descriptors: &[Descriptor]) -> Vec<f64> {
        pyramid(self, descriptors)
    }
}

/// [`Codebook::pyramid`].
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
fn pyramid(book: &Codebook, descriptors: &[Descriptor]) -> Vec<f64> {
    let k = book.centres.len();
    let mut out = Vec::with_capacity(21 * k);
    let words: Vec<usize> = descriptors.iter().map(|d| book.word(&d.values)).collect();
    for (level, weight) in [(1usize, 0.25_f64), (2, 0.25), (4, 0.5)] {
        let mut hist = vec![0.0_f64; level * level * k];
        let mut counts = vec![0.0_f64; level * level];
        for (d, &w) in descriptors.iter().zip(&words) {
            let cx = ((d.x * level as f64) as usize).min(level - 1);
            let cy = ((d.y * level as f64) as usize).min(level - 1);
            hist[(cy * level + cx) * k + w] += 1.0;
            counts[cy * level + cx] += 1.0;
        }
        for (cell, n) in counts.iter().enumerate() {
            for v in &mut hist[cell * k..(cell + 1) * k] {
                *v = if *n > 0.0 {
                    (weight * *v / n).sqrt()
                } else {
                    0.0
                };
            }
        }
        out.extend(hist);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{HEIGHT, ORIENTATIONS, WIDTH, orientation_bin, resample, resample_grey_depth};

    /// The 640x480 path gives the general resampling's values bit for bit, on an image and
    /// depth map with every kind of depth the frames hold (missing, zero, negative, NaN).
    #[test]
    fn the_block_resampling_is_the_general_one_bit_for_bit() {
        let (w, h) = (4 * WIDTH, 4 * HEIGHT);
        let mut rng = crate::synth::rng::Rng::new(17);
        let raw: Vec<u8> = (0..w * h * 3).map(|_| (rng.unit() * 256.0) as u8).collect();
        let depth: Vec<f32> = (0..w * h)
            .map(|k| match k % 7 {
                0 => f32::NAN,
                1 => 0.0,
                2 if k % 5 == 0 => -1.0,
                _ => 0.5 + 9.0 * rng.unit() as f32,
            })
            .collect();
        let general = resample(w, h, |x, y| {
            let p = &raw[(y * w + x) * 3..(y * w + x) * 3 + 3];
            let d = depth[y * w + x];
            [
                (0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2]))
                    / 255.0,
                if d.is_finite() && d > 0.0 {
                    d
                } else {
                    f32::NAN
                },
            ]
        });
        let block = resample_grey_depth(&raw, &depth);
        for k in 0..2 {
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&general[k]), bits(&block[k]), "channel {k}");
        }
        // A working pixel with no depth at all stays NaN.
        let none = vec![f32::NAN; w * h];
        assert!(
            resample_grey_depth(&raw, &none)[1]
                .iter()
                .all(|d| d.is_nan())
        );
    }

    /// The boundary test gives the bin of the arctangent formula it replaced, for gradients
    /// in every direction (away from the boundaries, where rounding may differ).
    #[test]
    fn orientation_bins_match_the_arctangent() {
        let pi = std::f32::consts::PI;
        for k in 0..3600 {
            let angle = k as f32 / 3600.0 * 2.0 * pi;
            let folded = angle.rem_euclid(pi);
            let edge = folded / pi * ORIENTATIONS as f32;
            if (edge - edge.round()).abs() < 1e-3 {
                continue;
            }
            for m in [0.01f32, 1.0, 50.0] {
                let (gx, gy) = (m * angle.cos(), m * angle.sin());
                let expected = ((gy.atan2(gx).rem_euclid(pi) / pi * ORIENTATIONS as f32) as usize)
                    .min(ORIENTATIONS - 1);
                assert_eq!(
                    usize::from(orientation_bin(gx, gy)),
                    expected,
                    "angle {angle}"
                );
            }
        }
    }
}
