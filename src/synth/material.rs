//! Material patterns of generated surfaces: what a surface's albedo is at a point, from the
//! class of its object. Real rooms' surfaces are patterned at the scale of centimetres
//! (floor tiles and their grout, wooden planks and their grain, wallpaper and fabric
//! stripes, book spines, the content and frame of a picture), which a smooth noise alone does
//! not give; the sizes are those of common materials (tiles 20-60 cm, planks 8-20 cm, book
//! spines 1.5-5 cm, picture frames 2-6 cm), and where a size is not known it is drawn from a
//! wide range (domain randomisation).
//!
//! Every choice comes from hashes of the object's index and the frame's salt, so the pattern
//! draws nothing from the generator's random stream: layout, depth and labels are unchanged.

use super::layout::{Aabb, COLOUR_RGB, RoomObject};
use super::rng::hash3;

/// A surface's pattern.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pattern {
    /// Smooth paint or plastic: the shading's texture noise alone.
    Paint,
    /// Square tiles of `size` metres with grout lines between them.
    Tiles { size: f64 },
    /// Wooden planks (or veneer strips) `width` metres wide along the surface's longer
    /// horizontal axis, with grain along them.
    Wood { width: f64 },
    /// Carpet or rough fabric: fine noise.
    Carpet,
    /// Stripes of a second colour across the surface, `period` metres.
    Stripes { period: f64 },
    /// A picture or poster: a frame around content of several colours.
    Picture { frame: f64 },
    /// Book spines side by side, each of its own colour.
    Spines,
}

/// The pattern of an object of `class`, `pick` a uniform draw in [0, 1).
#[must_use]
pub fn pattern_of(class: &str, pick: f64) -> Pattern {
    let size = |lo: f64, hi: f64| lo + (hi - lo) * hash_of(pick);
    match class {
        "floor" if pick < 0.35 => Pattern::Tiles {
            size: size(0.2, 0.6),
        },
        "floor" if pick < 0.7 => Pattern::Wood {
            width: size(0.08, 0.2),
        },
        "floor" | "floor mat" => Pattern::Carpet,
        "wall" if pick < 0.2 => Pattern::Stripes {
            period: size(0.04, 0.4),
        },
        "counter" if pick < 0.5 => Pattern::Tiles {
            size: size(0.1, 0.4),
        },
        "cabinet" | "table" | "desk" | "counter" | "dresser" | "night stand" | "bookshelf"
        | "shelves" | "door" | "other furniture"
            if pick < 0.7 =>
        {
            Pattern::Wood {
                width: size(0.08, 0.25),
            }
        }
        "bed" | "sofa" | "chair" | "pillow" | "curtain" | "clothes" | "towel" | "bag" => {
            if pick < 0.3 {
                Pattern::Stripes {
                    period: size(0.01, 0.15),
                }
            } else {
                Pattern::Carpet
            }
        }
        "picture" => Pattern::Picture {
            frame: size(0.02, 0.06),
        },
        "books" => Pattern::Spines,
        _ => Pattern::Paint,
    }
}

/// A second uniform draw from a first (a hash of its bits).
fn hash_of(u: f64) -> f64 {
    hash3((u * 1e9) as i64, 11, 13, 0x6d61_7465_7269_616c)
}

/// The albedo of `obj` at `point` on its face of normal axis `axis`, linear RGB in [0, 1].
#[must_use]
pub fn albedo_at(
    obj: &RoomObject,
    pattern: Pattern,
    point: [f64; 3],
    axis: usize,
    salt: u64,
) -> [f64; 3] {
    let base = obj.albedo;
    // The face's two axes: `along` horizontal (the longer horizontal extent of the object
    // where the face is horizontal), `across` the other (vertical on a vertical face).
    let (along, across) = face_axes(&obj.bounds, axis);
    let (s, t) = (point[along], point[across]);
    let scale = |c: [f64; 3], k: f64| c.map(|v| (v * k).clamp(0.0, 1.0));
    let mix = |a: [f64; 3], b: [f64; 3], w: f64| {
        [0, 1, 2].map(|i| (a[i] * (1.0 - w) + b[i] * w).clamp(0.0, 1.0))
    };
    let cell = |x: f64, size: f64| (x / size).floor() as i64;
    let unit = |a: i64, b: i64, k: i64| hash3(a, b, k, salt);
    match pattern {
        Pattern::Paint => base,
        Pattern::Tiles { size } => {
            let (fs, ft) = ((s / size).rem_euclid(1.0), (t / size).rem_euclid(1.0));
            let grout = 0.006 / size;
            if fs < grout || ft < grout {
                // Grout: lighter on dark tiles, darker on light ones.
                let lum = luminance(base);
                let g = if lum > 0.3 { 0.35 } else { 0.6 };
                [g * 0.95, g * 0.93, g * 0.9]
            } else {
                scale(base, 0.88 + 0.24 * unit(cell(s, size), cell(t, size), 1))
            }
        }
        Pattern::Wood { width } => {
            let plank = cell(t, width);
            let f = (t / width).rem_euclid(1.0);
            // Planks end at staggered joints 0.6-1.8 m apart.
            let length = 0.6 + 1.2 * unit(plank, 0, 2);
            let offset = length * unit(plank, 0, 3);
            let joint = ((s + offset) / length).rem_euclid(1.0) < 0.004 / length;
            if f < 0.003 / width || joint {
                return scale(base, 0.45);
            }
            let piece = cell(s + offset, length);
            let tone = 0.8 + 0.4 * unit(plank, piece, 4);
            // Grain: fine stripes across the plank, wavering along it.
            let waver = smooth_noise([s, t, 0.0], 0.15, salt ^ 5);
            let grain = (((t + 0.004 * waver) / 0.003).sin() * 0.5 + 0.5).powi(3);
            scale(base, tone * (1.0 - 0.25 * grain))
        }
        Pattern::Carpet => {
            let fine = smooth_noise([s, t, f64::from(axis as u8)], 0.004, salt ^ 6);
            scale(base, 1.0 + 0.18 * fine)
        }
        Pattern::Stripes { period } => {
            let second = COLOUR_RGB[(unit(7, 0, 7) * 8.0) as usize % 8];
            let duty = 0.2 + 0.25 * unit(7, 0, 8);
            if (s / period).rem_euclid(1.0) < duty {
                mix(base, second, 0.7)
            } else {
                base
            }
        }
        Pattern::Picture { frame } => {
            let b = &obj.bounds;
            let edge = (s - b.min[along])
                .min(b.max[along] - s)
                .min(t - b.min[across])
                .min(b.max[across] - t);
            if edge < frame {
                // Frames: black, white, brown or gold.
                const FRAMES: [[f64; 3]; 4] = [
                    [0.03, 0.03, 0.03],
                    [0.75, 0.75, 0.72],
                    [0.25, 0.13, 0.05],
                    [0.6, 0.45, 0.15],
                ];
                return FRAMES[(unit(9, 0, 9) * 4.0) as usize % 4];
            }
            // Content: the base colour and two others, in blobs of 3-15 cm.
            let blob = 0.03 + 0.12 * unit(9, 0, 10);
            let n1 = smooth_noise([s, t, 0.0], blob, salt ^ 0xb);
            let n2 = smooth_noise([s, t, 1.0], blob * 2.0, salt ^ 0xc);
            let c1 = COLOUR_RGB[(unit(9, 0, 13) * 8.0) as usize % 8];
            let c2 = COLOUR_RGB[(unit(9, 0, 14) * 8.0) as usize % 8];
            if n1 > 0.35 {
                c1
            } else if n2 > 0.3 {
                c2
            } else {
                scale(base, 1.0 + 0.3 * n1)
            }
        }
        Pattern::Spines => {
            // Spines 1.5-5 cm wide along the row; about half keep the object's colour.
            let mut edge = obj.bounds.min[along];
            let mut k = 0_i64;
            while edge <= s && k < 400 {
                edge += 0.015 + 0.035 * unit(k, 0, 15);
                k += 1;
            }
            let c = COLOUR_RGB[(unit(k, 0, 16) * 8.0) as usize % 8];
            let w = if unit(k, 0, 17) < 0.5 { 0.0 } else { 0.85 };
            scale(mix(base, c, w), 0.75 + 0.5 * unit(k, 0, 18))
        }
    }
}

/// The two in-plane axes of a face of normal axis `axis` of box `b`: on a vertical face the
/// horizontal one and then y; on a horizontal face the longer horizontal extent first.
fn face_axes(b: &Aabb, axis: usize) -> (usize, usize) {
    match axis {
        0 => (2, 1),
        2 => (0, 1),
        _ => {
            if b.max[0] - b.min[0] >= b.max[2] - b.min[2] {
                (0, 2)
            } else {
                (2, 0)
            }
        }
    }
}

/// The relative luminance of linear RGB.
fn luminance(c: [f64; 3]) -> f64 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// Smooth value noise in [-1, 1] at a point: the lattice of cell size `scale` (metres) with a
/// hashed value at each corner, interpolated trilinearly with a smoothstep.
#[must_use]
pub fn smooth_noise(p: [f64; 3], scale: f64, salt: u64) -> f64 {
    let g = [p[0] / scale, p[1] / scale, p[2] / scale];
    let base = [g[0].floor(), g[1].floor(), g[2].floor()];
    let t = [
        smoothstep(g[0] - base[0]),
        smoothstep(g[1] - base[1]),
        smoothstep(g[2] - base[2]),
    ];
    let (x, y, z) = (base[0] as i64, base[1] as i64, base[2] as i64);
    let mut sum = 0.0;
    for corner in 0..8_i64 {
        let (dx, dy, dz) = (corner & 1, (corner >> 1) & 1, (corner >> 2) & 1);
        let w = (if dx == 1 { t[0] } else { 1.0 - t[0] })
            * (if dy == 1 { t[1] } else { 1.0 - t[1] })
            * (if dz == 1 { t[2] } else { 1.0 - t[2] });
        sum += w * hash3(x + dx, y + dy, z + dz, salt);
    }
    2.0 * sum - 1.0
}

fn smoothstep(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every class of the working set has a pattern, the floor's three kinds all occur, and
    /// books always show spines.
    #[test]
    fn patterns_follow_the_class() {
        let floors: Vec<Pattern> = (0..100)
            .map(|k| pattern_of("floor", f64::from(k) / 100.0))
            .collect();
        assert!(floors.iter().any(|p| matches!(p, Pattern::Tiles { .. })));
        assert!(floors.iter().any(|p| matches!(p, Pattern::Wood { .. })));
        assert!(floors.contains(&Pattern::Carpet));
        assert_eq!(pattern_of("books", 0.9), Pattern::Spines);
        assert_eq!(pattern_of("ceiling", 0.1), Pattern::Paint);
        for k in 0..100 {
            if let Pattern::Tiles { size } = pattern_of("floor", f64::from(k) / 300.0) {
                assert!((0.2..=0.6).contains(&size), "{size}");
            }
        }
    }
}
