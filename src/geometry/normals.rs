//! Surface normals for every valid pixel, from box-averaged neighbourhoods (separable box sums
//! of the valid points), with one-sided differences where a depth edge cuts a neighbourhood,
//! and oriented towards the camera.

use super::cloud::PointCloud;

/// Normal per pixel (row-major, unit length, pointing towards the camera); NaN where the
/// neighbourhood has too few points.
#[derive(Clone, Debug)]
pub struct Normals {
    pub width: u32,
    pub height: u32,
    pub normals: Vec<[f32; 3]>,
}

/// The smoothed point around each pixel: the mean of the valid points in a (2s+1)^2 box clipped
/// to the image, NaN where the box holds fewer than `min_count`; as x, y and z planes
/// (row-major). The box sums run along rows, then along columns over whole rows, so that both
/// passes are plain slice arithmetic the compiler vectorises; the row sums are kept for the
/// last 2s+1 rows only (a ring of rows), which stays in the cache.
// Inlined into its multiversioned caller, so that it is compiled for the caller's
// instruction set too (a call out would run the baseline's code).
#[inline(always)]
#[allow(clippy::inline_always)]
fn smoothed(cloud: &PointCloud, s: usize, min_count: f32) -> [Vec<f32>; 3] {
    let (w, h) = (cloud.width as usize, cloud.height as usize);
    let k = 2 * s + 1;
    // The row sums of x, y, z and the count of rows v - s..=v + s, row v in slot v % k.
    let mut ring: [Vec<f32>; 4] = std::array::from_fn(|_| vec![0.0_f32; k * w]);
    let mut line: [Vec<f32>; 4] = std::array::from_fn(|_| vec![0.0_f32; w]);
    let mut means: [Vec<f32>; 3] = std::array::from_fn(|_| vec![0.0_f32; w * h]);
    let mut sum = vec![0.0_f32; w];
    let mut count = vec![0.0_f32; w];
    let mut filled = 0;
    for v in 0..h {
        let (v0, v1) = (v.saturating_sub(s), (v + s + 1).min(h));
        while filled < v1 {
            row_sums(cloud, filled, s, &mut line, &mut ring);
            filled += 1;
        }
        column_sum(&ring[3], w, k, v0..v1, &mut count);
        for (plane, mean) in ring.iter().zip(means.iter_mut()) {
            column_sum(plane, w, k, v0..v1, &mut sum);
            for ((m, &a), &n) in mean[v * w..(v + 1) * w].iter_mut().zip(&sum).zip(&count) {
                *m = if n >= min_count { a / n } else { f32::NAN };
            }
        }
    }
    means
}

/// The row sums of x, y, z and the count of points of row `v` into the ring of rows, row v in
/// slot v % (2s+1), with `line` as scratch space.
#[inline(always)]
#[allow(clippy::inline_always)]
fn row_sums(
    cloud: &PointCloud,
    v: usize,
    s: usize,
    line: &mut [Vec<f32>; 4],
    ring: &mut [Vec<f32>; 4],
) {
    let w = cloud.width as usize;
    let k = 2 * s + 1;
    let src = &cloud.points[v * w..(v + 1) * w];
    let [lx, ly, lz, ln] = line;
    for ((((p, x), y), z), n) in src
        .iter()
        .zip(lx.iter_mut())
        .zip(ly.iter_mut())
        .zip(lz.iter_mut())
        .zip(ln.iter_mut())
    {
        let ok = p[2].is_finite();
        *x = if ok { p[0] } else { 0.0 };
        *y = if ok { p[1] } else { 0.0 };
        *z = if ok { p[2] } else { 0.0 };
        *n = if ok { 1.0 } else { 0.0 };
    }
    let slot = v % k;
    for (plane, l) in ring.iter_mut().zip(line.iter()) {
        row_box_sum(l, s, &mut plane[slot * w..(slot + 1) * w]);
    }
}

/// Output row `o` as the sum of the ring's row sums of `rows` (clipped), added from the top
/// down; the ring holds `k` rows of `w`, row r in slot r % k.
#[inline(always)]
#[allow(clippy::inline_always)]
fn column_sum(ring: &[f32], w: usize, k: usize, rows: std::ops::Range<usize>, o: &mut [f32]) {
    let first = (rows.start % k) * w;
    o.copy_from_slice(&ring[first..first + w]);
    for r in rows.start + 1..rows.end {
        let at = (r % k) * w;
        for (a, b) in o.iter_mut().zip(&ring[at..at + w]) {
            *a += b;
        }
    }
}

/// `out[u]` = sum of `line[u-s..=u+s]`, clipped to the line.
#[inline(always)]
#[allow(clippy::inline_always)]
fn row_box_sum(line: &[f32], s: usize, out: &mut [f32]) {
    let w = line.len();
    for (u, o) in out.iter_mut().enumerate() {
        if u >= s && u + s < w {
            break;
        }
        *o = line[u.saturating_sub(s)..(u + s + 1).min(w)].iter().sum();
    }
    if w > 2 * s {
        let inner = &mut out[s..w - s];
        inner.copy_from_slice(&line[..w - 2 * s]);
        for k in 1..=2 * s {
            for (a, b) in inner.iter_mut().zip(&line[k..k + w - 2 * s]) {
                *a += b;
            }
        }
        for u in (w - s).max(s)..w {
            out[u] = line[u - s..w].iter().sum();
        }
    }
}

/// One row of the normal loop's inputs: the smoothed points (x, y, z planes) at the pixels
/// and r pixels left, right, above and below them, and whether the pixels are valid.
struct RowInputs<'a> {
    centre: [&'a [f32]; 3],
    sides: [[&'a [f32]; 3]; 4],
    valid: &'a [bool],
    edge_threshold: f32,
}

/// Normals of one row, without branches (the compiler vectorises it; the outputs are separate
/// arguments so that it knows they overlap nothing it reads): the tangent along each image
/// axis is the central difference of the smoothed points either side, or the one-sided one
/// where a depth edge cuts one side off; NaN where both sides are cut off, where the pixel or
/// its smoothed point is missing, or where the tangents are parallel.
// Inlined into its multiversioned caller, so that it is compiled for the caller's
// instruction set too (a call out would run the baseline's code).
#[inline(always)]
#[allow(clippy::inline_always)]
fn normal_row(inp: &RowInputs, nx: &mut [f32], ny: &mut [f32], nz: &mut [f32]) {
    let span = nx.len().min(ny.len()).min(nz.len());
    let [cx, cy, cz] = inp.centre.map(|p| &p[..span]);
    let sides = inp.sides.map(|s| s.map(|p| &p[..span]));
    let valid = &inp.valid[..span];
    let thr = inp.edge_threshold;
    for u in 0..span {
        let c = [cx[u], cy[u], cz[u]];
        let side = |k: usize| {
            let p = [sides[k][0][u], sides[k][1][u], sides[k][2][u]];
            // NaN (no smoothed point) compares false: not near.
            ((p[2] - c[2]).abs() <= thr * p[2].max(c[2]), p)
        };
        let tangent = |(na, a): (bool, [f32; 3]), (nb, b): (bool, [f32; 3])| {
            let a = if na { a } else { c };
            let b = if nb { b } else { c };
            (na | nb, [b[0] - a[0], b[1] - a[1], b[2] - a[2]])
        };
        let (hu, tu) = tangent(side(0), side(1));
        let (hv, tv) = tangent(side(2), side(3));
        // n = tv x tu points towards the camera for a surface facing it.
        let n = [
            tv[1] * tu[2] - tv[2] * tu[1],
            tv[2] * tu[0] - tv[0] * tu[2],
            tv[0] * tu[1] - tv[1] * tu[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let len = if n[0] * c[0] + n[1] * c[1] + n[2] * c[2] > 0.0 {
            -len
        } else {
            len
        };
        // c[2] > 0 is false for NaN: no smoothed point. Bitwise, so that the loop has no
        // branches to vectorise around.
        #[allow(clippy::needless_bitwise_bool)]
        let good = valid[u] & (c[2] > 0.0) & hu & hv & (len.abs() > 1e-12);
        let k = if good { len } else { f32::NAN };
        nx[u] = n[0] / k;
        ny[u] = n[1] / k;
        nz[u] = n[2] / k;
    }
}

/// Estimates normals. `radius` is the half size of the averaging window in pixels;
/// `edge_threshold` the relative depth jump (share of depth) that marks a depth edge.
#[must_use]
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
pub fn estimate(cloud: &PointCloud, radius: usize, edge_threshold: f64) -> Normals {
    let (w, h) = (cloud.width as usize, cloud.height as usize);
    let mut normals = vec![[f32::NAN; 3]; w * h];
    if w < 2 * radius + 3 || h < 2 * radius + 3 {
        return Normals {
            width: cloud.width,
            height: cloud.height,
            normals,
        };
    }
    let r = radius;
    let s = (r / 2).max(1);
    let min_count = ((2 * s + 1) * (2 * s + 1)) as f32 * 0.5;
    // Smoothed point around each pixel: the mean of a (2s+1)^2 box, NaN where the box holds
    // too few points. Computed once per pixel: each normal reads five of them.
    let [sx, sy, sz] = smoothed(cloud, s, min_count);
    let thr = edge_threshold as f32;
    let valid: Vec<bool> = cloud.points.iter().map(|p| p[2].is_finite()).collect();
    // Row by row, without branches (the compiler vectorises it): the tangent along each image
    // axis is the central difference of the smoothed points r pixels either side, or the
    // one-sided one where a depth edge cuts one side off; NaN where both sides are cut off.
    let span = w - 2 * r;
    let (mut nx, mut ny, mut nz) = (
        vec![0.0_f32; span],
        vec![0.0_f32; span],
        vec![0.0_f32; span],
    );
    let ri = r as isize;
    for v in r..h - r {
        // The planes' pixels du, dv from this row's first normal, for the row's span.
        let at = |du: isize, dv: isize| {
            let start = ((v as isize + dv) * w as isize + ri + du) as usize;
            [
                &sx[start..start + span],
                &sy[start..start + span],
                &sz[start..start + span],
            ]
        };
        let inputs = RowInputs {
            centre: at(0, 0),
            sides: [at(-ri, 0), at(ri, 0), at(0, -ri), at(0, ri)],
            valid: &valid[v * w + r..v * w + r + span],
            edge_threshold: thr,
        };
        normal_row(&inputs, &mut nx, &mut ny, &mut nz);
        let out = &mut normals[v * w + r..v * w + r + span];
        for (((o, &x), &y), &z) in out.iter_mut().zip(&nx).zip(&ny).zip(&nz) {
            *o = [x, y, z];
        }
    }
    Normals {
        width: cloud.width,
        height: cloud.height,
        normals,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{DepthMap, Intrinsics};

    /// Depth of the plane n . p = d seen by a camera with intrinsics k.
    fn plane_depth(w: u32, h: u32, k: &Intrinsics, n: [f64; 3], d: f64) -> DepthMap {
        let mut metres = Vec::new();
        for v in 0..h {
            for u in 0..w {
                let ray = [
                    (f64::from(u) - k.cx) / k.fx,
                    (f64::from(v) - k.cy) / k.fy,
                    1.0,
                ];
                let t = d / (n[0] * ray[0] + n[1] * ray[1] + n[2] * ray[2]);
                metres.push(t as f32);
            }
        }
        DepthMap {
            width: w,
            height: h,
            metres,
        }
    }

    /// The box mean of one pixel added up as `smoothed` adds it: each row's sum left to
    /// right, the rows' sums from the top down.
    fn box_mean(cloud: &PointCloud, s: usize, min_count: f32, u: usize, v: usize) -> [f32; 3] {
        let (w, h) = (cloud.width as usize, cloud.height as usize);
        let mut total: Option<[f32; 4]> = None;
        for r in v.saturating_sub(s)..(v + s + 1).min(h) {
            let mut row: Option<[f32; 4]> = None;
            for c in u.saturating_sub(s)..(u + s + 1).min(w) {
                let p = cloud.points[r * w + c];
                let q = if p[2].is_finite() {
                    [p[0], p[1], p[2], 1.0]
                } else {
                    [0.0; 4]
                };
                row = Some(row.map_or(q, |a| std::array::from_fn(|i| a[i] + q[i])));
            }
            let row = row.unwrap_or([0.0; 4]);
            total = Some(total.map_or(row, |a| std::array::from_fn(|i| a[i] + row[i])));
        }
        let t = total.unwrap_or([0.0; 4]);
        std::array::from_fn(|i| {
            if t[3] >= min_count {
                t[i] / t[3]
            } else {
                f32::NAN
            }
        })
    }

    #[test]
    fn the_smoothed_points_are_the_box_means_bit_for_bit() {
        let (w, h) = (37_usize, 23_usize);
        let points = (0..w * h)
            .map(|i| {
                let (u, v) = ((i % w) as f32, (i / w) as f32);
                // Holes in a few places, a ragged surface elsewhere.
                if (i * 7919) % 13 == 0 || (u > 20.0 && v < 4.0) {
                    [f32::NAN; 3]
                } else {
                    [
                        0.01 * u - 0.2,
                        0.013 * v + 0.1,
                        1.5 + 0.37 * ((i * 31) % 17) as f32 / 17.0,
                    ]
                }
            })
            .collect();
        let cloud = PointCloud {
            width: w as u32,
            height: h as u32,
            points,
        };
        for s in [1, 2, 3] {
            let min_count = ((2 * s + 1) * (2 * s + 1)) as f32 * 0.5;
            let planes = smoothed(&cloud, s, min_count);
            for v in 0..h {
                for u in 0..w {
                    let want = box_mean(&cloud, s, min_count, u, v);
                    for a in 0..3 {
                        let got = planes[a][v * w + u];
                        assert!(
                            got.to_bits() == want[a].to_bits()
                                || (got.is_nan() && want[a].is_nan()),
                            "s {s}, pixel ({u}, {v}), axis {a}: {got} against {}",
                            want[a]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn a_plane_gets_its_normal_facing_the_camera_even_at_an_edge() {
        let k = Intrinsics {
            fx: 500.0,
            fy: 500.0,
            cx: 40.0,
            cy: 30.0,
        };
        let n = [0.0, -0.6, -0.8];
        let mut depth = plane_depth(80, 60, &k, n, -2.0);
        // A nearer box in the left quarter makes a depth edge.
        for v in 0..60 {
            for u in 0..20 {
                depth.metres[v * 80 + u] = 0.8;
            }
        }
        depth.metres[30 * 80 + 50] = f32::NAN;
        let cloud = PointCloud::from_depth(&depth, &k);
        let normals = estimate(&cloud, 3, 0.05);
        for (u, v) in [(40_usize, 30_usize), (22, 30), (60, 10), (51, 30)] {
            let e = normals.normals[v * 80 + u];
            let dot = f64::from(e[0]) * n[0] + f64::from(e[1]) * n[1] + f64::from(e[2]) * n[2];
            assert!(dot > 0.9999, "pixel ({u}, {v}): {e:?}");
        }
        assert!(
            normals.normals[30 * 80 + 50][0].is_nan(),
            "missing depth has no normal"
        );
        // The box front faces the camera.
        let e = normals.normals[30 * 80 + 10];
        assert!(e[2] < -0.999, "{e:?}");
    }

    /// The f64 integral-image estimate the separable one replaced, kept as the reference.
    mod reference {
        use super::super::{Normals, PointCloud};

        struct Integral {
            w: usize,
            sums: Vec<[f64; 4]>,
        }

        impl Integral {
            fn new(cloud: &PointCloud) -> Self {
                let (w, h) = (cloud.width as usize, cloud.height as usize);
                let mut sums = vec![[0.0; 4]; (w + 1) * (h + 1)];
                for v in 0..h {
                    let mut row = [0.0; 4];
                    for u in 0..w {
                        let p = cloud.points[v * w + u];
                        if p[2].is_finite() {
                            row[0] += f64::from(p[0]);
                            row[1] += f64::from(p[1]);
                            row[2] += f64::from(p[2]);
                            row[3] += 1.0;
                        }
                        let above = sums[v * (w + 1) + u + 1];
                        sums[(v + 1) * (w + 1) + u + 1] = [
                            above[0] + row[0],
                            above[1] + row[1],
                            above[2] + row[2],
                            above[3] + row[3],
                        ];
                    }
                }
                Self { w, sums }
            }

            /// Mean of the valid points in columns u0..u1, rows v0..v1 (exclusive ends), with count.
            fn mean(&self, u0: usize, v0: usize, u1: usize, v1: usize) -> Option<([f64; 3], f64)> {
                let s = |u: usize, v: usize| self.sums[v * (self.w + 1) + u];
                let (a, b, c, d) = (s(u1, v1), s(u0, v1), s(u1, v0), s(u0, v0));
                let n = a[3] - b[3] - c[3] + d[3];
                if n < 1.0 {
                    return None;
                }
                Some((
                    [
                        (a[0] - b[0] - c[0] + d[0]) / n,
                        (a[1] - b[1] - c[1] + d[1]) / n,
                        (a[2] - b[2] - c[2] + d[2]) / n,
                    ],
                    n,
                ))
            }
        }

        /// The integral-image estimate in f64, as it was before the separable box sums: the
        /// reference the faster one must agree with.
        pub(super) fn reference(cloud: &PointCloud, radius: usize, edge_threshold: f64) -> Normals {
            let (w, h) = (cloud.width as usize, cloud.height as usize);
            let mut normals = vec![[f32::NAN; 3]; w * h];
            if w < 2 * radius + 3 || h < 2 * radius + 3 {
                return Normals {
                    width: cloud.width,
                    height: cloud.height,
                    normals,
                };
            }
            let integral = Integral::new(cloud);
            let r = radius;
            let s = (r / 2).max(1);
            let min_count = ((2 * s + 1) * (2 * s + 1)) as f64 * 0.5;
            // Smoothed point around each pixel: the mean of a (2s+1)^2 box, NaN where the box holds
            // too few points. Computed once per pixel: each normal reads five of them.
            let mut smoothed = vec![[f64::NAN; 3]; w * h];
            for v in 0..h {
                let (v0, v1) = (v.saturating_sub(s), (v + s + 1).min(h));
                for u in 0..w {
                    if let Some((m, n)) =
                        integral.mean(u.saturating_sub(s), v0, (u + s + 1).min(w), v1)
                        && n >= min_count
                    {
                        smoothed[v * w + u] = m;
                    }
                }
            }
            let smooth = |u: usize, v: usize| -> Option<[f64; 3]> {
                let m = smoothed[v * w + u];
                m[0].is_finite().then_some(m)
            };
            let near =
                |a: &[f64; 3], b: &[f64; 3]| (a[2] - b[2]).abs() <= edge_threshold * a[2].max(b[2]);
            let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            for v in r..h - r {
                for u in r..w - r {
                    if !cloud.valid(v * w + u) {
                        continue;
                    }
                    let Some(c) = smooth(u, v) else {
                        continue;
                    };
                    // Tangent along one image axis: central difference, or one-sided across an edge.
                    let tangent = |a: Option<[f64; 3]>, b: Option<[f64; 3]>| -> Option<[f64; 3]> {
                        let a = a.filter(|p| near(p, &c));
                        let b = b.filter(|p| near(p, &c));
                        match (a, b) {
                            (Some(a), Some(b)) => Some(sub(b, a)),
                            (Some(a), None) => Some(sub(c, a)),
                            (None, Some(b)) => Some(sub(b, c)),
                            (None, None) => None,
                        }
                    };
                    let Some(tu) = tangent(smooth(u - r, v), smooth(u + r, v)) else {
                        continue;
                    };
                    let Some(tv) = tangent(smooth(u, v - r), smooth(u, v + r)) else {
                        continue;
                    };
                    // n = tv x tu points towards the camera for a surface facing it.
                    let n = [
                        tv[1] * tu[2] - tv[2] * tu[1],
                        tv[2] * tu[0] - tv[0] * tu[2],
                        tv[0] * tu[1] - tv[1] * tu[0],
                    ];
                    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                    if len.is_nan() || len <= 1e-12 {
                        continue;
                    }
                    let mut n = [n[0] / len, n[1] / len, n[2] / len];
                    if n[0] * c[0] + n[1] * c[1] + n[2] * c[2] > 0.0 {
                        n = [-n[0], -n[1], -n[2]];
                    }
                    normals[v * w + u] = [n[0] as f32, n[1] as f32, n[2] as f32];
                }
            }
            Normals {
                width: cloud.width,
                height: cloud.height,
                normals,
            }
        }
    }

    /// Compares the estimate with the reference on `cloud`: normals in both, normals in one
    /// only, and the 99.9th percentile and largest angle between them (degrees).
    fn compare(cloud: &PointCloud) -> (usize, usize, f64, f64) {
        let new = estimate(cloud, 4, 0.05);
        let old = reference::reference(cloud, 4, 0.05);
        let (mut differ, mut angles) = (0_usize, Vec::new());
        for (a, b) in new.normals.iter().zip(&old.normals) {
            match (a[0].is_finite(), b[0].is_finite()) {
                (true, true) => {
                    // The angle from the cross product: acos near 1 would be all rounding.
                    let (a, b) = (a.map(f64::from), b.map(f64::from));
                    let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                    let c = [
                        a[1] * b[2] - a[2] * b[1],
                        a[2] * b[0] - a[0] * b[2],
                        a[0] * b[1] - a[1] * b[0],
                    ];
                    let s = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
                    angles.push(s.atan2(d).to_degrees());
                }
                (false, false) => {}
                _ => differ += 1,
            }
        }
        angles.sort_by(f64::total_cmp);
        let p999 = angles
            .get(angles.len() * 999 / 1000)
            .copied()
            .unwrap_or(0.0);
        let worst = angles.last().copied().unwrap_or(0.0);
        (angles.len(), differ, p999, worst)
    }

    #[test]
    fn agrees_with_the_f64_integral_image_estimate_on_a_generated_room() {
        let f = crate::synth::generate(1, 3, &crate::synth::SynthConfig::default()).frame;
        let cloud = PointCloud::from_depth(&f.depth, &f.intrinsics);
        let (both, differ, p999, worst) = compare(&cloud);
        println!(
            "generated: {both} normals in both, {differ} in one only; angle p99.9 {p999:.5} deg, max {worst:.4} deg"
        );
        assert!(both > 200_000, "{both}");
        assert!(
            differ * 10_000 < both,
            "{differ} of {both} normals exist in one estimate only"
        );
        assert!(
            p999 < 0.01 && worst < 0.05,
            "p99.9 {p999} deg, max {worst} deg"
        );
    }

    /// The same on the real NYUv2 frames in `../shared`: raw depth with holes, edges and
    /// quantisation. Skipped with a message where `../shared` is missing, a failure when `CI`
    /// is set.
    #[test]
    fn agrees_with_the_f64_integral_image_estimate_on_real_frames() {
        let shared = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/nyuv2");
        if !shared.join("README.md").is_file() {
            assert!(
                std::env::var_os("CI").is_none(),
                "needs the NYUv2 samples at {}; CI is set, so this is a failure",
                shared.display()
            );
            eprintln!("SKIPPED: no NYUv2 samples at {}", shared.display());
            return;
        }
        let ds = crate::open_dataset(&shared).unwrap();
        for index in [0, 1] {
            let f = ds.load(index).unwrap();
            let cloud = PointCloud::from_depth(&f.depth, &f.intrinsics);
            let (both, differ, p999, worst) = compare(&cloud);
            println!(
                "frame {index}: {both} normals in both, {differ} in one only; angle p99.9 {p999:.5} deg, max {worst:.4} deg"
            );
            assert!(both > 100_000, "{both}");
            assert!(
                differ * 1_000 < both,
                "{differ} of {both} normals exist in one estimate only"
            );
            assert!(p999 < 0.01, "p99.9 {p999} deg");
        }
    }
}
