//! Convex hulls of floor projections, and point-in-hull tests.

/// Convex hull (Andrew's monotone chain), counter-clockwise, without repeated points. Points
/// well inside the polygon of the extreme points in eight directions cannot be hull vertices
/// and are dropped before the sort (Akl and Toussaint's heuristic), so that the hull of a few
/// thousand points sorts only those near its boundary.
#[must_use]
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|q| q[0].is_finite() && q[1].is_finite())
        .collect();
    if p.len() > 32 {
        drop_interior(&mut p);
    }
    // Equal points are equal in both coordinates, so the unstable sort gives the stable
    // sort's order.
    p.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut lower: Vec<[f64; 2]> = Vec::new();
    for q in &p {
        while lower.len() >= 2 && cross(&lower[lower.len() - 2], &lower[lower.len() - 1], q) <= 0.0
        {
            lower.pop();
        }
        lower.push(*q);
    }
    let mut upper: Vec<[f64; 2]> = Vec::new();
    for q in p.iter().rev() {
        while upper.len() >= 2 && cross(&upper[upper.len() - 2], &upper[upper.len() - 1], q) <= 0.0
        {
            upper.pop();
        }
        upper.push(*q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// Drops the points strictly inside the polygon of the extreme points in eight directions
/// (the axes and the diagonals), by a margin well above rounding: such a point is inside the
/// hull, not a vertex of it, so the hull of what is left is the hull of all.
// Inlined into its multiversioned caller, so that it is compiled for the caller's
// instruction set too (a call out would run the baseline's code).
#[inline(always)]
#[allow(clippy::inline_always)]
fn drop_interior(p: &mut Vec<[f64; 2]>) {
    // Directions in counter-clockwise order; the extreme point of each lies on the hull, and
    // in this order they go round it counter-clockwise.
    const DIRECTIONS: [[f64; 2]; 8] = [
        [1.0, 0.0],
        [1.0, 1.0],
        [0.0, 1.0],
        [-1.0, 1.0],
        [-1.0, 0.0],
        [-1.0, -1.0],
        [0.0, -1.0],
        [1.0, -1.0],
    ];
    let mut best = [(f64::NEG_INFINITY, [0.0; 2]); 8];
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for q in p.iter() {
        for (b, d) in best.iter_mut().zip(&DIRECTIONS) {
            let s = d[0] * q[0] + d[1] * q[1];
            if s > b.0 {
                *b = (s, *q);
            }
        }
        for a in 0..2 {
            lo[a] = lo[a].min(q[a]);
            hi[a] = hi[a].max(q[a]);
        }
    }
    let mut polygon: Vec<[f64; 2]> = Vec::with_capacity(8);
    for (_, q) in best {
        if polygon.last() != Some(&q) && polygon.first() != Some(&q) {
            polygon.push(q);
        }
    }
    if polygon.len() < 3 {
        return;
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    // Each edge as (start, direction, margin): a point is well inside when it is left of
    // every edge by more than the margin.
    let edges: Vec<([f64; 2], [f64; 2], f64)> = (0..polygon.len())
        .map(|i| {
            let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
            let d = [b[0] - a[0], b[1] - a[1]];
            (a, d, 1e-9 * span * d[0].hypot(d[1]))
        })
        .collect();
    p.retain(|q| {
        !edges
            .iter()
            .all(|(a, d, m)| d[0] * (q[1] - a[1]) - d[1] * (q[0] - a[0]) > *m)
    });
}

/// Whether `q` lies inside (or on) a counter-clockwise convex polygon.
#[must_use]
pub fn inside(hull: &[[f64; 2]], q: [f64; 2]) -> bool {
    if hull.len() < 3 {
        return false;
    }
    hull.iter()
        .zip(hull.iter().cycle().skip(1))
        .all(|(a, b)| (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]) >= -1e-12)
}

/// The squared distance from `p` to the segment from `a` to `b`. The division is only for
/// a foot strictly inside the segment; the ends are the clamped cases.
fn segment_distance2(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let dot = (p[0] - a[0]) * dx + (p[1] - a[1]) * dy;
    let t = if len2 > 0.0 && dot > 0.0 {
        if dot >= len2 { 1.0 } else { dot / len2 }
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)
}

fn segments_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (o1, o2, o3, o4) = (
        orient(a, b, c),
        orient(a, b, d),
        orient(c, d, a),
        orient(c, d, b),
    );
    o1 * o2 < 0.0 && o3 * o4 < 0.0
}

/// The edges of a polygon given as a point list (a single point is one degenerate edge).
fn edges(p: &[[f64; 2]]) -> Vec<([f64; 2], [f64; 2])> {
    match p.len() {
        0 => Vec::new(),
        1 => vec![(p[0], p[0])],
        2 => vec![(p[0], p[1])],
        n => (0..n).map(|i| (p[i], p[(i + 1) % n])).collect(),
    }
}

/// The smallest distance between two convex polygons (0 where they overlap); infinite when
/// either is empty.
#[must_use]
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
pub fn distance(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::INFINITY;
    }
    if a.iter().any(|q| inside(b, *q)) || b.iter().any(|q| inside(a, *q)) {
        return 0.0;
    }
    let (ea, eb) = (edges(a), edges(b));
    for &(p, q) in &ea {
        for &(r, s) in &eb {
            if segments_cross(p, q, r, s) {
                return 0.0;
            }
        }
    }
    // Apart: the nearest pair is a vertex of one and a point on an edge of the other. Each
    // vertex once, squared distances compared, one square root at the end (it is monotone).
    // Plain loops rather than an iterator adapter (whose fold is a function of its own, not
    // compiled for the multiversioned caller's instruction set).
    let nearest = |vertices: &[[f64; 2]], edges: &[([f64; 2], [f64; 2])]| {
        let mut best = f64::INFINITY;
        for &v in vertices {
            for &(r, s) in edges {
                best = best.min(segment_distance2(v, r, s));
            }
        }
        best
    };
    nearest(a, &eb).min(nearest(b, &ea)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_inner_points() {
        let pts = [
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
            [0.2, 0.7],
        ];
        let h = convex_hull(&pts);
        assert_eq!(h.len(), 4);
        assert!(inside(&h, [0.5, 0.5]));
        assert!(inside(&h, [1.0, 0.5]));
        assert!(!inside(&h, [1.1, 0.5]));
    }

    #[test]
    fn distance_between_squares() {
        let a = convex_hull(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        let b = convex_hull(&[[3.0, 0.0], [4.0, 0.0], [4.0, 1.0], [3.0, 1.0]]);
        assert!((distance(&a, &b) - 2.0).abs() < 1e-12);
        let c = convex_hull(&[[0.5, 0.5], [2.0, 0.5], [2.0, 2.0], [0.5, 2.0]]);
        assert_eq!(distance(&a, &c), 0.0);
        // A cross of two thin bars overlaps with no vertex inside the other.
        let h = convex_hull(&[[-2.0, -0.1], [2.0, -0.1], [2.0, 0.1], [-2.0, 0.1]]);
        let v = convex_hull(&[[-0.1, -2.0], [0.1, -2.0], [0.1, 2.0], [-0.1, 2.0]]);
        assert_eq!(distance(&h, &v), 0.0);
        assert!(distance(&a, &[]).is_infinite());
        assert!((distance(&[[0.0, 3.0]], &a) - 2.0).abs() < 1e-12);
    }

    /// The distance the way it was first written: every edge pair, all four end-to-segment
    /// distances with their square roots.
    fn distance_by_edge_pairs(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
        if a.is_empty() || b.is_empty() {
            return f64::INFINITY;
        }
        if a.iter().any(|q| inside(b, *q)) || b.iter().any(|q| inside(a, *q)) {
            return 0.0;
        }
        let d = |p: [f64; 2], a: [f64; 2], b: [f64; 2]| {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let t = if len2 > 0.0 {
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
        };
        let mut best = f64::INFINITY;
        for &(p, q) in &edges(a) {
            for &(r, s) in &edges(b) {
                if segments_cross(p, q, r, s) {
                    return 0.0;
                }
                best = best
                    .min(d(p, r, s))
                    .min(d(q, r, s))
                    .min(d(r, p, q))
                    .min(d(s, p, q));
            }
        }
        best
    }

    /// Each vertex once with squared distances gives the same bits as every edge pair.
    #[test]
    fn distance_equals_the_edge_pair_form() {
        let mut rng = crate::synth::rng::Rng::new(11);
        for case in 0..2000 {
            let mut polygon = |n: usize| {
                let (cx, cz, r) = (
                    rng.range(-3.0, 3.0),
                    rng.range(-3.0, 3.0),
                    rng.range(0.01, 1.5),
                );
                let pts: Vec<[f64; 2]> = (0..n)
                    .map(|_| [cx + r * rng.range(-1.0, 1.0), cz + r * rng.range(-1.0, 1.0)])
                    .collect();
                convex_hull(&pts)
            };
            let (a, b) = (polygon(1 + case % 9), polygon(1 + case % 7));
            let (got, want) = (distance(&a, &b), distance_by_edge_pairs(&a, &b));
            assert_eq!(got.to_bits(), want.to_bits(), "case {case}: {a:?} {b:?}");
        }
    }
}
