//! Room alignment after the paper's Section "Coordinate Alignment" (after Silberman et al.
//! 2012): mean-shift modes of the surface normals and 3D directions of image lines give
//! candidate triples of orthogonal principal directions; each is scored by
//! S = sum_j (SN_j + SL_j) with
//! SN_j = w_N / N_N * sum_i exp(-(N_i . v_j)^2 / sigma^2 + I(y_i) P_i) and
//! SL_j = w_L / N_L * sum_i exp(-(L_i . v_j)^2 / sigma^2)
//! (the paper's equations for S, SN and SL), where I(y_i) P_i rewards normals of pixels classed
//! as floor or wall by their probability. The best triple is refined (an orthogonal Procrustes
//! fit to the normals and lines near its axes), the axis closest to the camera's up (-Y) is the
//! room's up, and the floor is the lowest large horizontal surface (or the labelled floor).

use std::time::Instant;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::GeometryError;
use super::cloud::PointCloud;
use super::lines::{self, LineConfig, LineSegment};
use super::normals::{self, Normals};
use crate::frame::Frame;
use crate::frame::classes::ClassList;

/// Every weight and threshold of the alignment, with its default.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AlignConfig {
    /// Half size of the normal estimation window, pixels (default 4).
    pub normal_radius: usize,
    /// Relative depth jump that marks a depth edge for the normals (default 0.05).
    pub edge_threshold: f64,
    /// Use every n-th pixel in each direction for scoring and refinement (default 3).
    pub sample_step: usize,
    /// sigma of the score, as the sine of an angle (default 0.15, about 8.6 degrees).
    pub sigma: f64,
    /// w_N: weight of the normals' score (default 1).
    pub w_normals: f64,
    /// w_L: weight of the lines' score (default 0.5).
    pub w_lines: f64,
    /// Bandwidth of the mean shift on the sphere, degrees (default 8).
    pub mean_shift_bandwidth_deg: f64,
    /// Up candidates lie within this angle of the camera's up, degrees (default 50).
    pub up_candidate_max_deg: f64,
    /// Inlier angle of the final refinement, degrees (default 6).
    pub refine_inlier_deg: f64,
    /// A normal within this angle of up is horizontal (floor-like), degrees (default 12).
    pub horizontal_deg: f64,
    /// Height histogram bin for the floor, metres (default 0.02).
    pub floor_bin: f64,
    /// Take the up direction from a plane fitted to the floor's points where the floor is in
    /// view (default true): see [`floor_plane_up`].
    #[serde(default = "default_true")]
    pub floor_plane: bool,
    /// The fitted floor plane replaces up only within this angle of the directions' up,
    /// degrees (default 5).
    #[serde(default = "default_floor_plane_max_deg")]
    pub floor_plane_max_deg: f64,
    /// A floor candidate needs this share of the horizontal samples (default 0.02).
    pub floor_min_share: f64,
    pub lines: LineConfig,
}

impl Default for AlignConfig {
    fn default() -> Self {
        Self {
            normal_radius: 4,
            edge_threshold: 0.05,
            sample_step: 3,
            sigma: 0.15,
            w_normals: 1.0,
            w_lines: 0.5,
            mean_shift_bandwidth_deg: 8.0,
            up_candidate_max_deg: 50.0,
            refine_inlier_deg: 6.0,
            horizontal_deg: 12.0,
            floor_bin: 0.02,
            floor_plane: true,
            floor_plane_max_deg: 5.0,
            floor_min_share: 0.02,
            lines: LineConfig::default(),
        }
    }
}

fn default_true() -> bool {
    true
}

fn default_floor_plane_max_deg() -> f64 {
    5.0
}

/// Milliseconds each step took.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AlignTimings {
    pub cloud_ms: f64,
    pub normals_ms: f64,
    pub lines_ms: f64,
    pub directions_ms: f64,
    pub floor_ms: f64,
}

/// The result of aligning a frame to its room.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Alignment {
    /// Rows: the room's x, y (up) and z axes in camera coordinates; `p_room = R p_camera`
    /// before the floor shift.
    pub room_from_camera: [[f64; 3]; 3],
    /// The room's up direction in camera coordinates (x right, y down, z forward).
    pub up: [f64; 3],
    /// The two wall directions in camera coordinates.
    pub wall_x: [f64; 3],
    pub wall_z: [f64; 3],
    /// Height of the floor in the rotated camera frame (negative: below the camera); room
    /// coordinates are `R p - (0, floor_height, 0)`.
    pub floor_height: f64,
    /// The camera's height above the floor, metres.
    pub camera_height: f64,
    /// In [0, 1]: share of normals that agree with the axes, lowered where the floor or the
    /// up direction is doubtful.
    pub confidence: f64,
    /// Why the confidence is low, if it is.
    pub warnings: Vec<String>,
    pub normals_used: usize,
    pub lines_used: usize,
    pub timings: AlignTimings,
}

impl Alignment {
    /// The rotation as a matrix.
    #[must_use]
    pub fn rotation(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| self.room_from_camera[r][c])
    }

    /// The camera's own axes (up = -y of the camera), floor at the camera, confidence 0: what
    /// later stages use for a frame that could not be aligned, with the reason.
    #[must_use]
    pub fn unaligned(reason: String) -> Self {
        Self {
            room_from_camera: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
            up: [0.0, -1.0, 0.0],
            wall_x: [1.0, 0.0, 0.0],
            wall_z: [0.0, 0.0, -1.0],
            floor_height: 0.0,
            camera_height: 0.0,
            confidence: 0.0,
            warnings: vec![reason],
            normals_used: 0,
            lines_used: 0,
            timings: AlignTimings::default(),
        }
    }

    /// A camera point in room coordinates (y up, floor at 0).
    #[must_use]
    pub fn to_room(&self, p: [f64; 3]) -> [f64; 3] {
        let r = &self.room_from_camera;
        let row = |i: usize| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2];
        [row(0), row(1) - self.floor_height, row(2)]
    }
}

/// Per-pixel weights of the floor/wall cue: the probability that the pixel belongs to a floor
/// or wall region (0 where unknown), and whether it is labelled floor.
#[derive(Clone, Debug, Default)]
pub struct SurfaceCue {
    pub floor_or_wall: Vec<f32>,
    pub floor: Vec<bool>,
}

impl SurfaceCue {
    /// From a frame's labels (probability 1 for labelled floor and wall pixels).
    #[must_use]
    pub fn from_labels(frame: &Frame) -> Option<Self> {
        let labels = frame.labels.as_ref()?;
        let classes = ClassList::builtin();
        let floor = classes.working_id("floor")?;
        let wall = classes.working_id("wall")?;
        Some(Self {
            floor_or_wall: labels
                .values
                .iter()
                .map(|&v| if v == floor || v == wall { 1.0 } else { 0.0 })
                .collect(),
            floor: labels.values.iter().map(|&v| v == floor).collect(),
        })
    }
}

impl SurfaceCue {
    /// From per-pixel probabilities of floor and of wall, as detections' class scores give
    /// them over their masks; a pixel counts as floor where its floor probability exceeds 0.5.
    #[must_use]
    pub fn from_probabilities(floor: &[f32], wall: &[f32]) -> Self {
        Self {
            floor_or_wall: floor
                .iter()
                .zip(wall)
                .map(|(f, w)| (f + w).clamp(0.0, 1.0))
                .collect(),
            floor: floor.iter().map(|&f| f > 0.5).collect(),
        }
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Aligns a frame: point cloud, normals, lines, directions, floor. Uses the frame's labels as
/// the floor/wall cue where it has them; with neither labels nor a cue, normals and lines alone
/// decide.
pub fn align_frame(frame: &Frame, cfg: &AlignConfig) -> Result<Alignment, GeometryError> {
    align_frame_with(frame, SurfaceCue::from_labels(frame).as_ref(), cfg)
}

/// [`align_frame`] with a given floor/wall cue (for example from detections), or none.
pub fn align_frame_with(
    frame: &Frame,
    cue: Option<&SurfaceCue>,
    cfg: &AlignConfig,
) -> Result<Alignment, GeometryError> {
    let t = Instant::now();
    let cloud = PointCloud::from_depth(&frame.depth, &frame.intrinsics);
    let cloud_ms = ms(t);
    let valid = cloud.points.iter().filter(|p| p[2].is_finite()).count();
    if valid == 0 {
        return Err(GeometryError::NoDepth {
            frame: frame.source.name.clone(),
            pixels: cloud.points.len(),
        });
    }
    let t = Instant::now();
    let normals = normals::estimate(&cloud, cfg.normal_radius, cfg.edge_threshold);
    let normals_ms = ms(t);
    let t = Instant::now();
    let segments = lines::detect(&frame.rgb, &cloud, &cfg.lines);
    let lines_ms = ms(t);
    let mut out = align(&frame.source.name, &cloud, &normals, &segments, cue, cfg)?;
    out.timings.cloud_ms = cloud_ms;
    out.timings.normals_ms = normals_ms;
    out.timings.lines_ms = lines_ms;
    Ok(out)
}

/// A normal sample: direction, cue bonus I(y)P, pixel index.
struct Sample {
    n: Vector3<f64>,
    bonus: f64,
    pixel: usize,
}

/// Aligns from precomputed parts (see [`align_frame`]).
pub fn align(
    name: &str,
    cloud: &PointCloud,
    normals: &Normals,
    segments: &[LineSegment],
    cue: Option<&SurfaceCue>,
    cfg: &AlignConfig,
) -> Result<Alignment, GeometryError> {
    let t = Instant::now();
    let (w, h) = (cloud.width as usize, cloud.height as usize);
    let step = cfg.sample_step.max(1);
    let mut samples = Vec::new();
    for v in (0..h).step_by(step) {
        for u in (0..w).step_by(step) {
            let i = v * w + u;
            let n = normals.normals[i];
            if n[0].is_finite() {
                let bonus = cue.map_or(0.0, |c| f64::from(c.floor_or_wall[i]));
                samples.push(Sample {
                    n: Vector3::new(f64::from(n[0]), f64::from(n[1]), f64::from(n[2])),
                    bonus,
                    pixel: i,
                });
            }
        }
    }
    if samples.len() < 50 {
        return Err(GeometryError::TooFewNormals {
            frame: name.to_owned(),
            found: samples.len(),
        });
    }
    let line_dirs: Vec<Vector3<f64>> = segments
        .iter()
        .filter_map(|s| s.direction.map(Vector3::from))
        .collect();

    // Mean-shift modes of the normals (on a subsample), antipodes as one axis.
    let sub: Vec<Vector3<f64>> = samples
        .iter()
        .step_by((samples.len() / 2500).max(1))
        .map(|s| s.n)
        .collect();
    let modes = mean_shift_modes(&sub, cfg.mean_shift_bandwidth_deg.to_radians());

    // Candidate triples.
    let cam_up = Vector3::new(0.0, -1.0, 0.0);
    let cos_up = cfg.up_candidate_max_deg.to_radians().cos();
    let mut ups: Vec<Vector3<f64>> = modes
        .iter()
        .chain(line_dirs.iter())
        .map(|d| if d.dot(&cam_up) < 0.0 { -d } else { *d })
        .filter(|d| d.dot(&cam_up) >= cos_up)
        .collect();
    ups.truncate(12);
    ups.push(cam_up);
    let score_set = ScoreSet::normals(samples.iter().step_by((samples.len() / 2000).max(1)));
    let score_lines = ScoreSet::lines(line_dirs.iter().take(300));
    // Every candidate is scored first on a quarter of the samples and lines; the best few are
    // scored again on all of them. S is a sum over the three axes (see [`ScoreSet`]), so the
    // up axis's share is computed once for all the candidates that share it.
    let coarse_set = score_set.every(4);
    let coarse_lines = score_lines.every(4);
    let mut coarse: Vec<(f64, Matrix3<f64>)> = Vec::new();
    for up in &ups {
        let up_share = axis_score(up, &coarse_set, &coarse_lines, cfg);
        let mut seconds: Vec<Vector3<f64>> = Vec::new();
        for d in modes.iter().take(12).chain(line_dirs.iter().take(24)) {
            let p = d - up * d.dot(up);
            if p.norm() > 0.9 {
                seconds.push(p.normalize());
            }
        }
        // A sweep of the plane, so that a candidate exists even without modes or lines.
        let a = up.cross(&Vector3::new(1.0, 0.0, 0.0));
        let a = if a.norm() < 0.1 {
            up.cross(&Vector3::new(0.0, 0.0, 1.0))
        } else {
            a
        }
        .normalize();
        let b = up.cross(&a);
        for k in 0..18 {
            let phi = f64::from(k) * std::f64::consts::PI / 36.0;
            seconds.push(a * phi.cos() + b * phi.sin());
        }
        // S is the same for a second axis turned by a multiple of 90 degrees about up (the
        // three axes only change places and signs), so candidates that agree modulo 90
        // degrees are scored once. Angles are measured in the plane of a and b.
        let mut scored: Vec<f64> = Vec::with_capacity(seconds.len());
        for v2 in seconds {
            let quarter = std::f64::consts::FRAC_PI_2;
            let phi = v2.dot(&b).atan2(v2.dot(&a)).rem_euclid(quarter);
            let same = |q: &f64| {
                let d = (phi - q).abs();
                d.min(quarter - d) < SAME_CANDIDATE_RAD
            };
            if scored.iter().any(same) {
                continue;
            }
            scored.push(phi);
            let v3 = up.cross(&v2);
            let r = Matrix3::from_rows(&[v2.transpose(), up.transpose(), v3.transpose()]);
            let s = axis_score(&v2, &coarse_set, &coarse_lines, cfg)
                + up_share
                + axis_score(&v3, &coarse_set, &coarse_lines, cfg);
            coarse.push((s, r));
        }
    }
    // The best candidates by the coarse score (stable: the first of equals stays first).
    coarse.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut best: Option<(f64, Matrix3<f64>)> = None;
    for (_, r) in coarse.into_iter().take(FINE_CANDIDATES) {
        let s = score(&r, &score_set, &score_lines, cfg);
        if best.as_ref().is_none_or(|(bs, _)| s > *bs) {
            best = Some((s, r));
        }
    }
    let Some((_, mut r)) = best else {
        return Err(GeometryError::TooFewNormals {
            frame: name.to_owned(),
            found: samples.len(),
        });
    };
    // Refinement: orthogonal Procrustes on the inliers, with shrinking inlier angles.
    for deg in [15.0, 10.0, cfg.refine_inlier_deg, cfg.refine_inlier_deg] {
        r = refine(&r, &samples, &line_dirs, cfg, f64::to_radians(deg));
    }
    // Where the floor is labelled, its normals decide the up axis; otherwise the camera's up.
    let mut warnings = Vec::new();
    let floor_normal = cue.and_then(|c| {
        let mut m = Vector3::zeros();
        let mut n = 0;
        for s in &samples {
            if c.floor[s.pixel] {
                m += s.n;
                n += 1;
            }
        }
        (n >= 30 && m.norm() > 1e-9).then(|| m.normalize())
    });
    let reference = floor_normal.unwrap_or(cam_up);
    let axes = [
        r.row(0).transpose(),
        r.row(1).transpose(),
        r.row(2).transpose(),
    ];
    let (up_index, up_dot) = axes
        .iter()
        .enumerate()
        .map(|(i, a)| (i, a.dot(&reference).abs()))
        .fold((1, -1.0), |acc, x| if x.1 > acc.1 { x } else { acc });
    let mut up = axes[up_index];
    if up.dot(&reference) < 0.0 {
        up = -up;
    }
    if up.dot(&cam_up) < 50.0_f64.to_radians().cos() {
        warnings.push(format!(
            "the up direction is {:.0} degrees from the camera's: a camera looking steeply up or down makes it ambiguous",
            up.dot(&cam_up).clamp(-1.0, 1.0).acos().to_degrees()
        ));
    }
    let _ = up_dot;
    // One surface filling the view square on (a camera looking straight down at the floor, or
    // at a wall): the other directions are guesses.
    let view = Vector3::new(0.0, 0.0, 1.0);
    let facing =
        samples.iter().filter(|s| s.n.dot(&view) < -0.9).count() as f64 / samples.len() as f64;
    if facing > 0.6 {
        warnings.push(format!(
            "{:.0}% of the normals face the camera: it looks straight at one surface (down at the floor?), so the room's directions are uncertain",
            100.0 * facing
        ));
    }
    // Room x: the remaining axis closest to the camera's x; z = x cross y.
    let others: Vec<Vector3<f64>> = (0..3).filter(|&i| i != up_index).map(|i| axes[i]).collect();
    let cam_x = Vector3::new(1.0, 0.0, 0.0);
    let mut x = if others[0].dot(&cam_x).abs() >= others[1].dot(&cam_x).abs() {
        others[0]
    } else {
        others[1]
    };
    if x.dot(&cam_x) < 0.0 {
        x = -x;
    }
    let x = (x - up * x.dot(&up)).normalize();
    let z = x.cross(&up);
    let rot = Matrix3::from_rows(&[x.transpose(), up.transpose(), z.transpose()]);
    let directions_ms = ms(t);

    let t = Instant::now();
    let (mut floor_height, floor_warning) = find_floor(&rot, cloud, &samples, cue, cfg);
    // The floor's own plane is the most direct evidence of gravity: where a floor was found,
    // up is the normal of a plane fitted to its points, and the floor is found again in the
    // turned frame.
    let (mut rot, mut up, mut x, mut z) = (rot, up, x, z);
    if cfg.floor_plane
        && floor_warning.is_none()
        && let Some(n) = floor_plane_up(&rot, floor_height, cloud, &samples, cue, cfg)
    {
        up = n;
        x = (x - up * x.dot(&up)).normalize();
        z = x.cross(&up);
        rot = Matrix3::from_rows(&[x.transpose(), up.transpose(), z.transpose()]);
        floor_height = find_floor(&rot, cloud, &samples, cue, cfg).0;
    }
    if let Some(wmsg) = floor_warning {
        warnings.push(wmsg);
    }
    let floor_ms = ms(t);

    // Confidence: the share of normals within 10 degrees of an axis.
    let c10 = 10.0_f64.to_radians().cos();
    let agree = samples
        .iter()
        .filter(|s| (0..3).any(|a| (rot.row(a) * s.n)[0].abs() >= c10))
        .count() as f64
        / samples.len() as f64;
    let mut confidence = agree;
    if !warnings.is_empty() {
        confidence *= 0.3;
    }
    let rows = |m: &Matrix3<f64>| {
        [
            [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
            [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
            [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
        ]
    };
    Ok(Alignment {
        room_from_camera: rows(&rot),
        up: [up.x, up.y, up.z],
        wall_x: [x.x, x.y, x.z],
        wall_z: [z.x, z.y, z.z],
        floor_height,
        camera_height: -floor_height,
        confidence,
        warnings,
        normals_used: samples.len(),
        lines_used: line_dirs.len(),
        timings: AlignTimings {
            directions_ms,
            floor_ms,
            ..AlignTimings::default()
        },
    })
}

/// Directions to score against, one plane per coordinate (so that the kernel sums vectorise),
/// with each one's cue bonus I(y)P (0 for lines).
struct ScoreSet {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    bonus: Vec<f64>,
}

impl ScoreSet {
    fn normals<'a>(samples: impl Iterator<Item = &'a Sample>) -> Self {
        let mut set = Self::empty();
        for s in samples {
            set.push(&s.n, s.bonus);
        }
        set
    }

    fn lines<'a>(dirs: impl Iterator<Item = &'a Vector3<f64>>) -> Self {
        let mut set = Self::empty();
        for d in dirs {
            set.push(d, 0.0);
        }
        set
    }

    fn empty() -> Self {
        Self {
            x: Vec::new(),
            y: Vec::new(),
            z: Vec::new(),
            bonus: Vec::new(),
        }
    }

    fn push(&mut self, d: &Vector3<f64>, bonus: f64) {
        self.x.push(d.x);
        self.y.push(d.y);
        self.z.push(d.z);
        self.bonus.push(bonus);
    }

    /// Every `step`-th entry.
    fn every(&self, step: usize) -> Self {
        let pick = |v: &[f64]| v.iter().step_by(step).copied().collect();
        Self {
            x: pick(&self.x),
            y: pick(&self.y),
            z: pick(&self.z),
            bonus: pick(&self.bonus),
        }
    }

    fn len(&self) -> usize {
        self.x.len()
    }

    /// One mean-shift step on the sphere from `m`: sum_i d_i sign(d_i . m) K(d_i, m) over the
    /// directions within the cut (|d_i . m| >= `cut`), K = exp(-2 (1 - |d_i . m|) / h^2), with
    /// the count of those directions.
    fn mean_shift_step(&self, m: &Vector3<f64>, cut: f64, h2: f64) -> (Vector3<f64>, usize) {
        mean_shift_step(self, m, cut, h2)
    }

    /// sum_i exp(-(d_i . v)^2 / sigma^2 + bonus_i), with `inv` = 1 / sigma^2. Terms below e^-36
    /// (about 2e-16 of a term at the axis) are left out: they cannot move S, and a normal along
    /// one axis makes one of its three terms that small.
    fn kernel_sum(&self, v: &Vector3<f64>, inv: f64) -> f64 {
        kernel_sum(self, v, inv)
    }
}

/// [`ScoreSet::mean_shift_step`].
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
fn mean_shift_step(set: &ScoreSet, m: &Vector3<f64>, cut: f64, h2: f64) -> (Vector3<f64>, usize) {
    let (mx, my, mz) = (m.x, m.y, m.z);
    let inv = 2.0 / h2;
    let (mut ax, mut ay, mut az) = (Lanes::default(), Lanes::default(), Lanes::default());
    let mut count = 0_usize;
    let (mut wx, mut wy, mut wz) = ([0.0_f64; BLOCK], [0.0_f64; BLOCK], [0.0_f64; BLOCK]);
    for start in (0..set.len()).step_by(BLOCK) {
        let end = (start + BLOCK).min(set.len());
        let (x, y, z) = (&set.x[start..end], &set.y[start..end], &set.z[start..end]);
        let (wx, wy, wz) = (
            &mut wx[..end - start],
            &mut wy[..end - start],
            &mut wz[..end - start],
        );
        for (((((ox, oy), oz), &x), &y), &z) in wx
            .iter_mut()
            .zip(wy.iter_mut())
            .zip(wz.iter_mut())
            .zip(x)
            .zip(y)
            .zip(z)
        {
            let c = mx * x + my * y + mz * z;
            let a = c.abs();
            let w = exp_neg(-(1.0 - a) * inv);
            let w = if a >= cut { w.copysign(c) } else { 0.0 };
            *ox = w * x;
            *oy = w * y;
            *oz = w * z;
        }
        count += x
            .iter()
            .zip(y)
            .zip(z)
            .filter(|&((&x, &y), &z)| (mx * x + my * y + mz * z).abs() >= cut)
            .count();
        ax.add(wx);
        ay.add(wy);
        az.add(wz);
    }
    (Vector3::new(ax.total(), ay.total(), az.total()), count)
}

/// [`ScoreSet::kernel_sum`].
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
fn kernel_sum(set: &ScoreSet, v: &Vector3<f64>, inv: f64) -> f64 {
    let (vx, vy, vz) = (v.x, v.y, v.z);
    let mut sum = Lanes::default();
    // Blocks of plain element-wise arithmetic into a buffer (what the compiler vectorises),
    // then summed in lanes.
    let mut t = [0.0_f64; BLOCK];
    for start in (0..set.len()).step_by(BLOCK) {
        let end = (start + BLOCK).min(set.len());
        let t = &mut t[..end - start];
        let (x, y, z, b) = (
            &set.x[start..end],
            &set.y[start..end],
            &set.z[start..end],
            &set.bonus[start..end],
        );
        for ((((t, &x), &y), &z), &b) in t.iter_mut().zip(x).zip(y).zip(z).zip(b) {
            let d = vx * x + vy * y + vz * z;
            let e = b - d * d * inv;
            *t = if e > -36.0 { exp_neg(e) } else { 0.0 };
        }
        sum.add(t);
    }
    sum.total()
}

/// Elements per block of the vectorised kernels.
const BLOCK: usize = 64;

/// Four running sums, so that a long sum is not one chain of dependent additions.
#[derive(Default)]
struct Lanes([f64; 4]);

impl Lanes {
    // Inlined into the multiversioned kernels, as `exp_neg`.
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn add(&mut self, values: &[f64]) {
        let mut chunks = values.chunks_exact(4);
        for c in &mut chunks {
            for (s, v) in self.0.iter_mut().zip(c) {
                *s += v;
            }
        }
        for (s, v) in self.0.iter_mut().zip(chunks.remainder()) {
            *s += v;
        }
    }

    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn total(&self) -> f64 {
        (self.0[0] + self.0[1]) + (self.0[2] + self.0[3])
    }
}

/// e^x for x in [-700, 1] (below e^-700, the tiny value of e^-700), to a relative error
/// under 1e-14: x = k ln 2 + r with |r| <= ln 2 / 2, e^r by its Taylor polynomial of degree
/// 11, 2^k by building the float's exponent. Plain arithmetic that the compiler vectorises,
/// unlike a call to the system's exp.
// Inlined into its multiversioned caller, so that it is compiled for the caller's
// instruction set too (a call out would run the baseline's code).
#[inline(always)]
#[allow(clippy::inline_always)]
fn exp_neg(x: f64) -> f64 {
    // 1.5 * 2^52: adding it rounds to an integer held in the low bits of the mantissa.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    let x = if x < -700.0 { -700.0 } else { x };
    let t = x * std::f64::consts::LOG2_E + SHIFT;
    let k = t - SHIFT;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut p = 1.0 / 39_916_800.0;
    for c in [
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p * r + c;
    }
    let ki = t.to_bits().wrapping_sub(SHIFT.to_bits()) as i64;
    p * f64::from_bits(((ki + 1023) as u64) << 52)
}

/// One axis's share of S: SN_j + SL_j of the paper for v_j = `v`.
fn axis_score(v: &Vector3<f64>, normals: &ScoreSet, lines: &ScoreSet, cfg: &AlignConfig) -> f64 {
    let inv = 1.0 / (cfg.sigma * cfg.sigma);
    let nn = normals.len().max(1) as f64;
    let nl = lines.len().max(1) as f64;
    cfg.w_normals / nn * normals.kernel_sum(v, inv) + cfg.w_lines / nl * lines.kernel_sum(v, inv)
}

/// S(v1, v2, v3) of the paper for the axes in the rows of `r`: the sum of the axes' shares.
fn score(r: &Matrix3<f64>, normals: &ScoreSet, lines: &ScoreSet, cfg: &AlignConfig) -> f64 {
    (0..3)
        .map(|a| axis_score(&r.row(a).transpose(), normals, lines, cfg))
        .sum()
}

/// One Procrustes step: assign each normal and line within `inlier` of an axis to it, and find
/// the rotation that best maps them onto their axes.
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
fn refine(
    r: &Matrix3<f64>,
    samples: &[Sample],
    lines: &[Vector3<f64>],
    cfg: &AlignConfig,
    inlier: f64,
) -> Matrix3<f64> {
    let c = inlier.cos();
    let mut b = Matrix3::<f64>::zeros();
    let mut count = 0_usize;
    for s in samples {
        count += refine_add(r, c, &s.n, 1.0 + s.bonus, &mut b);
    }
    let line_weight = cfg.w_lines / cfg.w_normals.max(1e-9) * samples.len() as f64
        / lines.len().max(1) as f64
        * 0.2;
    for l in lines {
        count += refine_add(r, c, l, line_weight, &mut b);
    }
    if count < 10 {
        return *r;
    }
    let svd = b.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return *r;
    };
    let d = (u * vt).determinant().signum();
    let fix = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d));
    u * fix * vt
}

/// One direction's part of [`refine`]: the axis of `r` it is nearest (the first of equals),
/// if within the inlier angle (cosine `c`); b's row of that axis gains weight * sign * d (the
/// outer product e_a d^T), the others nothing. Written without branches, so that the loop
/// runs straight. 1 where the direction is an inlier, else 0.
// Inlined into its multiversioned caller, so that it is compiled for the caller's
// instruction set too (a call out would run the baseline's code).
#[inline(always)]
#[allow(clippy::inline_always)]
fn refine_add(
    r: &Matrix3<f64>,
    c: f64,
    d: &Vector3<f64>,
    weight: f64,
    b: &mut Matrix3<f64>,
) -> usize {
    let p = r * d;
    let (a0, a1, a2) = (p[0].abs(), p[1].abs(), p[2].abs());
    let pick = [
        a0 >= a1 && a0 >= a2 && a0 >= c,
        a1 > a0 && a1 >= a2 && a1 >= c,
        a2 > a0 && a2 > a1 && a2 >= c,
    ];
    for k in 0..3 {
        let m = if pick[k] { weight * p[k].signum() } else { 0.0 };
        for j in 0..3 {
            b[(k, j)] += m * d[j];
        }
    }
    usize::from(pick[0] || pick[1] || pick[2])
}

/// Mean-shift modes of axis directions on the sphere (n and -n are one axis).
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
fn mean_shift_modes(dirs: &[Vector3<f64>], bandwidth: f64) -> Vec<Vector3<f64>> {
    let cut = (3.0 * bandwidth).cos();
    let h2 = bandwidth * bandwidth;
    let mut modes: Vec<(Vector3<f64>, usize)> = Vec::new();
    // Each seed's iterations read only the directions near it: those within the kernel's cut
    // plus MEAN_SHIFT_MARGIN of a centre, gathered again when the estimate leaves the margin
    // (so every direction within the cut of the estimate is among them), as planes.
    let near_cut = (3.0 * bandwidth + MEAN_SHIFT_MARGIN + 1e-6)
        .min(std::f64::consts::PI)
        .cos();
    let stay = MEAN_SHIFT_MARGIN.cos();
    let mut near = ScoreSet::empty();
    let seeds = dirs.iter().step_by((dirs.len() / 30).max(1));
    for seed in seeds {
        let mut m = *seed;
        let mut centre: Option<Vector3<f64>> = None;
        let mut support = 0;
        for _ in 0..12 {
            if centre.is_none_or(|c| c.dot(&m).abs() < stay) {
                near = ScoreSet::lines(dirs.iter().filter(|d| d.dot(&m).abs() >= near_cut));
                centre = Some(m);
            }
            let (acc, count) = near.mean_shift_step(&m, cut, h2);
            support = count;
            if acc.norm() < 1e-12 {
                break;
            }
            let next = acc.normalize();
            let moved = 1.0 - next.dot(&m).abs();
            m = next;
            if moved < 1e-7 {
                break;
            }
        }
        if let Some(existing) = modes
            .iter_mut()
            .find(|(e, _)| e.dot(&m).abs() > (2.0 * bandwidth).cos())
        {
            existing.1 = existing.1.max(support);
        } else {
            modes.push((m, support));
        }
    }
    let min_support = (dirs.len() / 100).max(5);
    modes.sort_by_key(|m| std::cmp::Reverse(m.1));
    modes
        .into_iter()
        .filter(|(_, s)| *s >= min_support)
        .map(|(m, _)| m)
        .collect()
}

/// Mean shift gathers the directions within its kernel's cut plus this angle of a seed's
/// estimate, radians (10 degrees), and gathers them again when the estimate moves further.
const MEAN_SHIFT_MARGIN: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// Candidates scored on all the samples after the coarse score on a quarter of them.
const FINE_CANDIDATES: usize = 6;

/// Candidate second axes within this angle of one already scored (modulo 90 degrees) are not
/// scored again, radians (0.1 degrees).
const SAME_CANDIDATE_RAD: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// The normal of a least-squares plane through the floor's points, oriented up, or `None`
/// where too few points or too small a patch support it or it lies more than
/// `floor_plane_max_deg` from `rot`'s up. The floor's points are the sampled pixels whose normal
/// is horizontal (within `horizontal_deg` of up) and whose height lies within 5 cm of
/// `floor_height` (the labelled floor's pixels where the cue labels one); the fit is trimmed
/// once at 3 cm. Normals from raw depth are biased near depth edges and by the sensor's
/// quantisation, and the walls need not be square to the floor; the floor's points average
/// over many pixels.
fn floor_plane_up(
    rot: &Matrix3<f64>,
    floor_height: f64,
    cloud: &PointCloud,
    samples: &[Sample],
    cue: Option<&SurfaceCue>,
    cfg: &AlignConfig,
) -> Option<Vector3<f64>> {
    let up = rot.row(1).transpose();
    let ch = cfg.horizontal_deg.to_radians().cos();
    let labelled = |s: &Sample| cue.is_some_and(|c| c.floor.get(s.pixel).copied().unwrap_or(false));
    let use_labels = samples.iter().filter(|s| labelled(s)).count() >= 30;
    let mut pts: Vec<Vector3<f64>> = samples
        .iter()
        .filter(|s| s.n.dot(&up) >= ch && (!use_labels || labelled(s)))
        .filter_map(|s| {
            let p = cloud.points.get(s.pixel)?;
            let v = Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            ((v.dot(&up) - floor_height).abs() <= FLOOR_PLANE_BAND).then_some(v)
        })
        .collect();
    let fit = |pts: &[Vector3<f64>]| -> Option<(Vector3<f64>, Vector3<f64>, f64)> {
        if pts.len() < FLOOR_PLANE_MIN_POINTS {
            return None;
        }
        let m = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
        let c: Matrix3<f64> = pts.iter().map(|p| (p - m) * (p - m).transpose()).sum();
        let e = nalgebra::SymmetricEigen::new(c / pts.len() as f64);
        let mut idx = [0, 1, 2];
        idx.sort_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]));
        let mut n = e.eigenvectors.column(idx[0]).into_owned();
        if n.dot(&up) < 0.0 {
            n = -n;
        }
        // The patch's smaller extent (standard deviation across it).
        Some((n, m, e.eigenvalues[idx[1]].max(0.0).sqrt()))
    };
    let (n, m, _) = fit(&pts)?;
    pts.retain(|p| (p - m).dot(&n).abs() < 0.03);
    let (n, _, spread) = fit(&pts)?;
    let max = cfg.floor_plane_max_deg.to_radians().cos();
    (spread >= FLOOR_PLANE_MIN_SPREAD && n.dot(&up) >= max && n.norm() > 0.5).then(|| n.normalize())
}

/// Height band around the floor's height whose points the floor plane is fitted to, metres.
const FLOOR_PLANE_BAND: f64 = 0.05;
/// Points a floor plane needs.
const FLOOR_PLANE_MIN_POINTS: usize = 200;
/// Smallest extent (standard deviation along the patch's narrower direction) of a floor patch
/// that decides up, metres (a patch about a metre across): a seat or a narrow strip of floor
/// tilts easily.
const FLOOR_PLANE_MIN_SPREAD: f64 = 0.3;

/// The floor's height in the rotated frame: the labelled floor's median height where known,
/// else the lowest large cluster of horizontal (upward-facing) samples.
fn find_floor(
    rot: &Matrix3<f64>,
    cloud: &PointCloud,
    samples: &[Sample],
    cue: Option<&SurfaceCue>,
    cfg: &AlignConfig,
) -> (f64, Option<String>) {
    let up = rot.row(1).transpose();
    let height = |i: usize| {
        let p = cloud.points[i];
        up.dot(&Vector3::new(
            f64::from(p[0]),
            f64::from(p[1]),
            f64::from(p[2]),
        ))
    };
    let ch = cfg.horizontal_deg.to_radians().cos();
    let horizontal: Vec<(f64, bool)> = samples
        .iter()
        .filter(|s| s.n.dot(&up) >= ch)
        .map(|s| (height(s.pixel), cue.is_some_and(|c| c.floor[s.pixel])))
        .collect();
    let mut labelled: Vec<f64> = horizontal
        .iter()
        .filter(|(_, f)| *f)
        .map(|(h, _)| *h)
        .collect();
    if labelled.len() >= 30 {
        return (crate::util::median(&mut labelled), None);
    }
    let below: Vec<f64> = horizontal
        .iter()
        .map(|(h, _)| *h)
        .filter(|h| *h < -0.3)
        .collect();
    let need = ((horizontal.len() as f64 * cfg.floor_min_share) as usize).max(40);
    if below.len() >= need {
        let lo = below.iter().copied().fold(f64::INFINITY, f64::min);
        let bins = ((0.0 - lo) / cfg.floor_bin) as usize + 2;
        let mut hist = vec![0_usize; bins];
        for &hgt in &below {
            hist[((hgt - lo) / cfg.floor_bin) as usize] += 1;
        }
        // The lowest window of three bins holding enough samples.
        for b in 0..bins {
            let c = hist[b]
                + hist.get(b + 1).copied().unwrap_or(0)
                + hist.get(b + 2).copied().unwrap_or(0);
            if c >= need {
                let centre = lo + (b as f64 + 1.5) * cfg.floor_bin;
                let mut near: Vec<f64> = below
                    .iter()
                    .copied()
                    .filter(|hgt| (hgt - centre).abs() <= 2.0 * cfg.floor_bin)
                    .collect();
                return (crate::util::median(&mut near), None);
            }
        }
    }
    // No floor in view: the lowest points stand in.
    let mut all: Vec<f64> = (0..cloud.points.len())
        .filter(|&i| cloud.valid(i))
        .step_by(7)
        .map(height)
        .collect();
    all.sort_by(f64::total_cmp);
    let low = all.get(all.len() / 100).copied().unwrap_or(-1.0);
    (low, Some("no floor in view: no large horizontal surface below the camera; the lowest points stand in for it".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn to_room_is_the_rotation_then_the_floor_shift() {
        let (c, s) = (0.3_f64.cos(), 0.3_f64.sin());
        let mut a = Alignment::unaligned(String::new());
        a.room_from_camera = [[c, 0.0, s], [0.0, -1.0, 0.0], [-s, 0.0, c]];
        a.floor_height = -1.25;
        let p = [0.4, -0.7, 2.5];
        let q = a.rotation() * Vector3::from(p);
        let got = a.to_room(p);
        let want = [q.x, q.y + 1.25, q.z];
        for k in 0..3 {
            assert!((got[k] - want[k]).abs() < 1e-12, "{got:?} against {want:?}");
        }
    }

    #[test]
    fn exp_neg_is_exp_to_a_part_in_1e13() {
        let mut worst = 0.0_f64;
        for k in 0..=100_000 {
            let x = -700.0 + 701.0 * f64::from(k) / 100_000.0;
            let (got, want) = (exp_neg(x), x.exp());
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 1e-13, "relative error {worst:e}");
    }

    /// S summed as the paper writes it, term by term with the system's exp.
    fn direct_score(
        r: &Matrix3<f64>,
        normals: &[(Vector3<f64>, f64)],
        lines: &[Vector3<f64>],
        cfg: &AlignConfig,
    ) -> f64 {
        let inv = 1.0 / (cfg.sigma * cfg.sigma);
        let term = |e: f64| if e > -36.0 { e.exp() } else { 0.0 };
        let sn: f64 = normals
            .iter()
            .map(|(n, b)| {
                (0..3)
                    .map(|a| term(b - (r * n)[a].powi(2) * inv))
                    .sum::<f64>()
            })
            .sum();
        let sl: f64 = lines
            .iter()
            .map(|l| (0..3).map(|a| term(-(r * l)[a].powi(2) * inv)).sum::<f64>())
            .sum();
        cfg.w_normals / normals.len() as f64 * sn + cfg.w_lines / lines.len() as f64 * sl
    }

    /// Pseudo-random unit vectors (a fixed linear congruential sequence).
    fn directions(count: usize, seed: u64) -> Vec<Vector3<f64>> {
        let mut state = seed;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1_u64 << 53) as f64 * 2.0 - 1.0
        };
        (0..count)
            .map(|_| Vector3::new(next(), next(), next()).normalize())
            .collect()
    }

    #[test]
    fn the_score_by_axes_is_the_papers_sum() {
        let cfg = AlignConfig::default();
        let dirs = directions(1003, 7);
        let normals: Vec<(Vector3<f64>, f64)> = dirs
            .iter()
            .enumerate()
            .map(|(i, d)| (*d, if i % 3 == 0 { 0.7 } else { 0.0 }))
            .collect();
        let lines = directions(77, 9);
        let set = ScoreSet {
            x: normals.iter().map(|(n, _)| n.x).collect(),
            y: normals.iter().map(|(n, _)| n.y).collect(),
            z: normals.iter().map(|(n, _)| n.z).collect(),
            bonus: normals.iter().map(|(_, b)| *b).collect(),
        };
        let line_set = ScoreSet::lines(lines.iter());
        for (k, axis) in directions(5, 11).iter().enumerate() {
            let r = nalgebra::Rotation3::from_axis_angle(
                &nalgebra::Unit::new_normalize(*axis),
                0.3 * k as f64 + 0.1,
            );
            let r = *r.matrix();
            let (got, want) = (
                score(&r, &set, &line_set, &cfg),
                direct_score(&r, &normals, &lines, &cfg),
            );
            assert!(((got - want) / want).abs() < 1e-12, "{got} against {want}");
        }
    }

    #[test]
    fn a_mean_shift_step_sums_the_directions_within_the_cut() {
        let dirs = directions(999, 3);
        let set = ScoreSet::lines(dirs.iter());
        let (bandwidth, m) = (0.3_f64, Vector3::new(0.2, -0.9, 0.3).normalize());
        let cut = (3.0 * bandwidth).cos();
        let (got, count) = set.mean_shift_step(&m, cut, bandwidth * bandwidth);
        let mut want = Vector3::zeros();
        let mut n = 0;
        for d in &dirs {
            let c = d.dot(&m);
            if c.abs() >= cut {
                want += d * ((-2.0 * (1.0 - c.abs()) / (bandwidth * bandwidth)).exp() * c.signum());
                n += 1;
            }
        }
        assert_eq!(count, n);
        assert!(n > 100 && n < 999, "{n}");
        assert!(
            (got - want).norm() < 1e-12 * want.norm(),
            "{got} against {want}"
        );
    }
}
