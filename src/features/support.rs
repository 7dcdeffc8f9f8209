//! The support features F_SP(i, j) for "region j supports region i": exactly the 20 of the
//! paper's supplementary table (geometry G1-G6, shape S1-S5, relations R1-R3). They are
//! asymmetric: swapping i and j changes them.

use crate::regions::{Region, hull};

/// The names of the 20 features, in the order [`support_features`] returns them.
pub const SUPPORT_FEATURE_NAMES: [&str; 20] = [
    "g1_vertical_gap",
    "g1_horizontal_distance",
    "g2_centroid_distance",
    "g3_supported_bottom",
    "g3_supporting_bottom",
    "g4_supporting_farther",
    "g5_inside_floor_hull",
    "g6_inside_horizontal_hull",
    "s1_supported_horizontal_count",
    "s1_supported_horizontal_share",
    "s2_supported_vertical_count",
    "s2_supported_vertical_share",
    "s3_supporting_horizontal_count",
    "s3_supporting_horizontal_share",
    "s4_supporting_vertical_count",
    "s4_supporting_vertical_share",
    "s5_floor_chi_squared",
    "r1_pixel_ratio",
    "r2_neighbours",
    "r3_hidden",
];

/// Points kept per region for the pair features.
const SAMPLE: usize = 400;
/// Bins per axis of the floor-projected histograms of S5.
const BINS: usize = 8;

/// What the pair features need of a frame beyond the two regions, computed once per frame.
pub struct SupportContext {
    /// The camera's position in room coordinates.
    pub camera: [f64; 3],
    /// Per region: centroid and a subsample of its room points.
    summaries: Vec<Summary>,
}

struct Summary {
    centroid: [f64; 3],
    sample: Vec<[f64; 3]>,
    /// The sample's distances to the camera, sorted (G4 counts those beyond the other
    /// region's median).
    distances: Vec<f64>,
    /// The sample's floor-projection bounds, (x, z) (S5's grid spans both regions').
    floor_lo: [f64; 2],
    floor_hi: [f64; 2],
}

impl SupportContext {
    /// Summarises the frame's regions (indexed by region id).
    #[must_use]
    pub fn new(regions: &[Region], camera: [f64; 3]) -> Self {
        let summaries = regions
            .iter()
            .map(|r| {
                let step = (r.points.len() / SAMPLE).max(1);
                let sample: Vec<[f64; 3]> = r
                    .points
                    .iter()
                    .step_by(step)
                    .map(|p| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])])
                    .collect();
                let n = sample.len() as f64;
                let mut centroid = [f64::NAN; 3];
                if !sample.is_empty() {
                    for (a, c) in centroid.iter_mut().enumerate() {
                        *c = sample.iter().map(|p| p[a]).sum::<f64>() / n;
                    }
                }
                let mut d: Vec<f64> = sample.iter().map(|p| dist(*p, camera)).collect();
                d.sort_by(f64::total_cmp);
                let (floor_lo, floor_hi) = floor_bounds(&sample);
                Summary {
                    centroid,
                    sample,
                    distances: d,
                    floor_lo,
                    floor_hi,
                }
            })
            .collect();
        Self { camera, summaries }
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn share(count: usize, total: usize) -> f64 {
    if total == 0 {
        0.0
    } else {
        count as f64 / total as f64
    }
}

/// S1-S4 for one region: ln(1 + horizontal pixels), horizontal share, ln(1 + vertical pixels),
/// vertical share. Counts enter as logarithms so that one large region does not dominate
/// the standardised scale.
fn shape(r: &Region) -> [f64; 4] {
    [
        (r.horizontal_pixels as f64).ln_1p(),
        share(r.horizontal_pixels, r.pixel_count),
        (r.vertical_pixels as f64).ln_1p(),
        share(r.vertical_pixels, r.pixel_count),
    ]
}

/// Share of the points of `sample` whose floor projection lies inside `polygon` (G5, G6).
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
fn inside_share(sample: &[[f64; 3]], polygon: &[[f64; 2]]) -> f64 {
    if sample.is_empty() || polygon.len() < 3 {
        return 0.0;
    }
    // The polygon's bounding box, widened by a micrometre for the inside test's tolerance,
    // rejects most points before the edge tests.
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for v in polygon {
        for k in 0..2 {
            lo[k] = lo[k].min(v[k] - 1e-6);
            hi[k] = hi[k].max(v[k] + 1e-6);
        }
    }
    let n = sample
        .iter()
        .filter(|p| {
            p[0] >= lo[0]
                && p[0] <= hi[0]
                && p[2] >= lo[1]
                && p[2] <= hi[1]
                && hull::inside(polygon, [p[0], p[2]])
        })
        .count();
    n as f64 / sample.len() as f64
}

/// S5: the chi-squared distance 1/2 sum (a - b)^2 / (a + b) of the two regions' normalised
/// floor-projected (x, z) histograms on a common 8 x 8 grid over both; in [0, 1], 1 when
/// either region has no points.
#[must_use]
pub fn floor_chi_squared(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let (la, ha) = floor_bounds(a);
    let (lb, hb) = floor_bounds(b);
    chi_squared_within(
        a,
        b,
        [la[0].min(lb[0]), la[1].min(lb[1])],
        [ha[0].max(hb[0]), ha[1].max(hb[1])],
    )
}

/// The (x, z) bounds of points' floor projections.
fn floor_bounds(points: &[[f64; 3]]) -> ([f64; 2], [f64; 2]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for (k, axis) in [0, 2].into_iter().enumerate() {
            lo[k] = lo[k].min(p[axis]);
            hi[k] = hi[k].max(p[axis]);
        }
    }
    (lo, hi)
}

/// The bin of S5's grid at `x` bins from its low edge: `(x as usize).min(BINS - 1)` (NaN and
/// below 0 to the first bin, beyond the last to the last), clamped as a float and truncated
/// to a signed 32-bit integer, which x86 does in one instruction where an unsigned 64-bit
/// conversion takes several.
fn grid_bin(x: f64) -> usize {
    x.max(0.0).min((BINS - 1) as f64) as i32 as usize
}

/// S5 on the grid spanning `lo..hi` (both regions' bounds, which the support context keeps
/// per region); 1 when either has no points.
fn chi_squared_within(a: &[[f64; 3]], b: &[[f64; 3]], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return 1.0;
    }
    // Bins per metre on each axis: a multiplication per point, not a division.
    let scale = [
        BINS as f64 / (hi[0] - lo[0]).max(1e-9),
        BINS as f64 / (hi[1] - lo[1]).max(1e-9),
    ];
    let hist = |pts: &[[f64; 3]]| {
        let bin = |p: &[f64; 3]| {
            let at = |k: usize, v: f64| grid_bin((v - lo[k]) * scale[k]);
            at(1, p[2]) * BINS + at(0, p[0])
        };
        // Four tables, the points taken in turn, added at the end: neighbouring points fall
        // in one bin, and one table would make each count wait for the one before.
        let mut counts = [[0u32; BINS * BINS]; 4];
        let mut fours = pts.chunks_exact(4);
        for four in &mut fours {
            for (table, p) in counts.iter_mut().zip(four) {
                table[bin(p)] += 1;
            }
        }
        for p in fours.remainder() {
            counts[0][bin(p)] += 1;
        }
        let n = pts.len() as f64;
        std::array::from_fn::<f64, { BINS * BINS }, _>(|k| {
            f64::from(counts[0][k] + counts[1][k] + counts[2][k] + counts[3][k]) / n
        })
    };
    let (ha, hb) = (hist(a), hist(b));
    0.5 * ha
        .iter()
        .zip(&hb)
        .map(|(x, y)| {
            if x + y > 0.0 {
                (x - y).powi(2) / (x + y)
            } else {
                0.0
            }
        })
        .sum::<f64>()
}

/// F_SP(i, j): the features of "region `j` supports region `i`" (the paper's supplementary
/// table). Each, by the table's label:
/// - G1: the minimum vertical distance, as the signed gap H_b(i) - H_t(j) between the
///   supported region's bottom and the supporting one's top (negative where they overlap in
///   height); and the minimum horizontal distance between their floor projections' convex
///   hulls (0 where they overlap).
/// - G2: the distance between the regions' 3D centroids.
/// - G3: the lowest heights H_b(i) and H_b(j) above the floor.
/// - G4: the share of the supporting region's points farther from the camera than the
///   supported region's median distance (support from behind puts the supporter behind).
/// - G5: the share of the supported region's points whose floor projection lies inside the
///   convex hull of the supporting region's floor projection.
/// - G6: the same against the hull of the supporting region's horizontal points only.
/// - S1-S4: number (as ln(1 + n)) and share of horizontal and of vertical pixels in the
///   supported (S1, S2) and the supporting region (S3, S4).
/// - S5: [`floor_chi_squared`] of the two floor-projected point distributions.
/// - R1: the pixel count ratio, as ln(n_i / n_j).
/// - R2: 1 if the regions are neighbours in the image, else 0.
/// - R3: 1 if the supporting region is hidden (always 0 here; see
///   [`support_features_hidden`]).
#[must_use]
pub fn support_features(ctx: &SupportContext, i: &Region, j: &Region) -> [f64; 20] {
    let (si, sj) = (&ctx.summaries[i.id], &ctx.summaries[j.id]);
    let [a1, a2, a3, a4] = shape(i);
    let [b1, b2, b3, b4] = shape(j);
    let median = si.distances.get(si.distances.len() / 2).copied();
    let farther = match median {
        Some(m) if m.is_finite() && !sj.sample.is_empty() => {
            let nearer = sj.distances.partition_point(|d| d.total_cmp(&m).is_le());
            (sj.distances.len() - nearer) as f64 / sj.sample.len() as f64
        }
        _ => 0.0,
    };
    let horizontal = hull::distance(&i.floor_hull, &j.floor_hull);
    [
        i.bottom - j.top,
        if horizontal.is_finite() {
            horizontal
        } else {
            f64::NAN
        },
        dist(si.centroid, sj.centroid),
        i.bottom,
        j.bottom,
        farther,
        inside_share(&si.sample, &j.floor_hull),
        inside_share(&si.sample, &j.horizontal_hull),
        a1,
        a2,
        a3,
        a4,
        b1,
        b2,
        b3,
        b4,
        chi_squared_within(
            &si.sample,
            &sj.sample,
            [
                si.floor_lo[0].min(sj.floor_lo[0]),
                si.floor_lo[1].min(sj.floor_lo[1]),
            ],
            [
                si.floor_hi[0].max(sj.floor_hi[0]),
                si.floor_hi[1].max(sj.floor_hi[1]),
            ],
        ),
        (i.pixel_count.max(1) as f64 / j.pixel_count.max(1) as f64).ln(),
        r2_neighbours(i, j),
        0.0,
    ]
}

/// The index of R2 in [`support_features`].
pub const R2: usize = 18;

/// R2: 1 if the regions are neighbours in the image, else 0 (the one pair feature that
/// depends on region ids rather than on the regions' pixels).
#[must_use]
pub fn r2_neighbours(i: &Region, j: &Region) -> f64 {
    if i.neighbours.binary_search(&j.id).is_ok() {
        1.0
    } else {
        0.0
    }
}

/// F_SP(i, hidden): the features of a hidden supporter, which has no pixels. Its geometry is
/// unknown, so the pair terms are 0 (S5 is 1, the largest distance), the supported region's
/// own terms are kept (G3, S1, S2), and R3 is 1.
#[must_use]
pub fn support_features_hidden(i: &Region) -> [f64; 20] {
    let [a1, a2, a3, a4] = shape(i);
    [
        0.0, 0.0, 0.0, i.bottom, 0.0, 0.0, 0.0, 0.0, a1, a2, a3, a4, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        0.0, 1.0,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The grid's bins are those of truncating to an unsigned integer and clamping, at the
    /// edges, between them, beyond them, and for NaN and the infinities.
    #[test]
    fn grid_bins_are_the_clamped_truncations() {
        let mut xs = vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            0.0,
            -1e-300,
            1e300,
            -1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
        ];
        for k in -40..=120 {
            let x = f64::from(k) / 10.0;
            xs.extend([x, x.next_down(), x.next_up()]);
        }
        for x in xs {
            assert_eq!(grid_bin(x), (x as usize).min(BINS - 1), "x = {x}");
        }
    }
    use crate::regions::{Box2, RegionSource};

    /// A box-shaped region: points on a 7 x 7 x 7 grid filling [min, max] (fewer than the
    /// 400 kept per region, so every point counts).
    fn block(id: usize, min: [f64; 3], max: [f64; 3], pixels: usize) -> Region {
        let mut points = Vec::new();
        for a in 0..7 {
            for b in 0..7 {
                for c in 0..7 {
                    let t = |k: usize, s: usize| min[k] + (max[k] - min[k]) * s as f64 / 6.0;
                    points.push([t(0, a) as f32, t(1, b) as f32, t(2, c) as f32]);
                }
            }
        }
        let hullpts = [
            [min[0], min[2]],
            [max[0], min[2]],
            [max[0], max[2]],
            [min[0], max[2]],
        ];
        Region {
            id,
            source: RegionSource::Labels,
            origin: id + 1,
            pixels: Vec::new(),
            pixel_count: pixels,
            bbox: Box2 {
                x0: 0.0,
                y0: 0.0,
                x1: 1.0,
                y1: 1.0,
            },
            class_probs: Vec::new(),
            class: 1,
            points,
            bottom: min[1],
            top: max[1],
            min,
            max,
            horizontal_pixels: pixels / 4,
            vertical_pixels: pixels / 2,
            floor_hull: hull::convex_hull(&hullpts),
            horizontal_hull: hull::convex_hull(&hullpts),
            neighbours: Vec::new(),
            touches_border: false,
        }
    }

    /// A cup (i) standing on a table top (j), seen from a camera in front.
    fn cup_on_table() -> (SupportContext, Region, Region) {
        let mut cup = block(0, [0.4, 0.75, 0.4], [0.5, 0.85, 0.5], 100);
        let mut table = block(1, [0.0, 0.0, 0.0], [1.0, 0.7, 1.0], 1000);
        cup.neighbours = vec![1];
        table.neighbours = vec![0];
        let regions = vec![cup.clone(), table.clone()];
        let ctx = SupportContext::new(&regions, [0.45, 1.5, -3.0]);
        (ctx, cup, table)
    }

    fn feature(name: &str) -> usize {
        SUPPORT_FEATURE_NAMES
            .iter()
            .position(|n| *n == name)
            .unwrap()
    }

    #[test]
    fn g1_vertical_gap_and_horizontal_distance() {
        let (ctx, cup, table) = cup_on_table();
        let f = support_features(&ctx, &cup, &table);
        assert!((f[feature("g1_vertical_gap")] - 0.05).abs() < 1e-6);
        assert_eq!(f[feature("g1_horizontal_distance")], 0.0);
        let far = block(1, [2.0, 0.0, 0.0], [3.0, 0.7, 1.0], 1000);
        let ctx2 = SupportContext::new(&[cup.clone(), far.clone()], ctx.camera);
        let g = support_features(&ctx2, &cup, &far);
        assert!((g[feature("g1_horizontal_distance")] - 1.5).abs() < 1e-6);
    }

    #[test]
    fn g2_centroid_distance() {
        let (ctx, cup, table) = cup_on_table();
        let f = support_features(&ctx, &cup, &table);
        // Centroids (0.45, 0.8, 0.45) and (0.5, 0.35, 0.5).
        let want = (0.05f64.powi(2) + 0.45f64.powi(2) + 0.05f64.powi(2)).sqrt();
        assert!((f[feature("g2_centroid_distance")] - want).abs() < 1e-5);
    }

    #[test]
    fn g3_bottoms() {
        let (ctx, cup, table) = cup_on_table();
        let f = support_features(&ctx, &cup, &table);
        assert!((f[feature("g3_supported_bottom")] - 0.75).abs() < 1e-9);
        assert_eq!(f[feature("g3_supporting_bottom")], 0.0);
    }

    #[test]
    fn g4_share_farther() {
        // A picture (i) in front of a wall slab (j): all of the wall is farther.
        let picture = block(0, [0.0, 1.0, 2.9], [1.0, 2.0, 2.95], 100);
        let wall = block(1, [-2.0, 0.0, 3.0], [2.0, 3.0, 3.05], 1000);
        let ctx = SupportContext::new(&[picture.clone(), wall.clone()], [0.0, 1.5, 0.0]);
        let f = support_features(&ctx, &picture, &wall);
        assert_eq!(f[feature("g4_supporting_farther")], 1.0);
        let g = support_features(&ctx, &wall, &picture);
        assert!(g[feature("g4_supporting_farther")] < 0.1);
    }

    #[test]
    fn g5_g6_inside_hulls() {
        let (ctx, cup, table) = cup_on_table();
        let f = support_features(&ctx, &cup, &table);
        assert_eq!(f[feature("g5_inside_floor_hull")], 1.0);
        assert_eq!(f[feature("g6_inside_horizontal_hull")], 1.0);
        // The table is mostly outside the cup's hull (asymmetric).
        let g = support_features(&ctx, &table, &cup);
        assert!(g[feature("g5_inside_floor_hull")] < 0.05);
        // Without horizontal points the horizontal hull is empty.
        let mut bare = table.clone();
        bare.horizontal_hull.clear();
        let h = support_features(&ctx, &cup, &bare);
        assert_eq!(h[feature("g6_inside_horizontal_hull")], 0.0);
    }

    #[test]
    fn s1_to_s4_shape_counts_and_shares() {
        let (ctx, cup, table) = cup_on_table();
        let f = support_features(&ctx, &cup, &table);
        assert!((f[feature("s1_supported_horizontal_count")] - 26f64.ln()).abs() < 1e-12);
        assert_eq!(f[feature("s1_supported_horizontal_share")], 0.25);
        assert!((f[feature("s2_supported_vertical_count")] - 51f64.ln()).abs() < 1e-12);
        assert_eq!(f[feature("s2_supported_vertical_share")], 0.5);
        assert!((f[feature("s3_supporting_horizontal_count")] - 251f64.ln()).abs() < 1e-12);
        assert_eq!(f[feature("s3_supporting_horizontal_share")], 0.25);
        assert!((f[feature("s4_supporting_vertical_count")] - 501f64.ln()).abs() < 1e-12);
        assert_eq!(f[feature("s4_supporting_vertical_share")], 0.5);
    }

    #[test]
    fn s5_chi_squared() {
        let a = [[0.0, 0.0, 0.0], [1.0, 0.0, 1.0]];
        assert_eq!(floor_chi_squared(&a, &a), 0.0);
        let b = [[5.0, 0.0, 5.0]];
        // Disjoint bins: the largest distance, 1.
        assert!((floor_chi_squared(&a, &b) - 1.0).abs() < 1e-12);
        assert_eq!(floor_chi_squared(&a, &[]), 1.0);
    }

    /// S5 from four count tables is S5 from one, bit for bit, on clustered point sets of
    /// every length remainder (and NaN coordinates, which fall in the first bin).
    #[test]
    fn s5_from_four_tables_is_s5_from_one() {
        let one = |a: &[[f64; 3]], b: &[[f64; 3]], lo: [f64; 2], hi: [f64; 2]| {
            let scale = [
                BINS as f64 / (hi[0] - lo[0]).max(1e-9),
                BINS as f64 / (hi[1] - lo[1]).max(1e-9),
            ];
            let hist = |pts: &[[f64; 3]]| {
                let mut counts = [0u32; BINS * BINS];
                for p in pts {
                    let bin = |k: usize, v: f64| grid_bin((v - lo[k]) * scale[k]);
                    counts[bin(1, p[2]) * BINS + bin(0, p[0])] += 1;
                }
                counts.map(|c| f64::from(c) / pts.len() as f64)
            };
            let (ha, hb) = (hist(a), hist(b));
            0.5 * ha
                .iter()
                .zip(&hb)
                .map(|(x, y)| {
                    if x + y > 0.0 {
                        (x - y).powi(2) / (x + y)
                    } else {
                        0.0
                    }
                })
                .sum::<f64>()
        };
        let mut rng = crate::synth::rng::Rng::new(5);
        for len in 1..40 {
            let mut cloud = |n: usize, centre: f64| -> Vec<[f64; 3]> {
                (0..n)
                    .map(|k| {
                        if k == 3 {
                            [f64::NAN, 0.0, 1.0]
                        } else {
                            [centre + rng.range(-0.5, 0.5), 0.0, rng.range(0.0, 2.0)]
                        }
                    })
                    .collect()
            };
            let (a, b) = (cloud(len, 0.0), cloud(len + 3, 0.3));
            let (lo, hi) = ([-0.5, 0.0], [0.8, 2.0]);
            assert_eq!(
                chi_squared_within(&a, &b, lo, hi).to_bits(),
                one(&a, &b, lo, hi).to_bits(),
                "{len} points"
            );
        }
    }

    #[test]
    fn r1_to_r3_relations() {
        let (ctx, cup, table) = cup_on_table();
        let f = support_features(&ctx, &cup, &table);
        assert!((f[feature("r1_pixel_ratio")] - 0.1f64.ln()).abs() < 1e-12);
        assert_eq!(f[feature("r2_neighbours")], 1.0);
        assert_eq!(f[feature("r3_hidden")], 0.0);
        let mut lonely = cup.clone();
        lonely.neighbours.clear();
        assert_eq!(
            support_features(&ctx, &lonely, &table)[feature("r2_neighbours")],
            0.0
        );
        let h = support_features_hidden(&cup);
        assert_eq!(h[feature("r3_hidden")], 1.0);
        assert!((h[feature("g3_supported_bottom")] - 0.75).abs() < 1e-9);
    }
}
