//! `support-graph align` and `support-graph align-accuracy`.

use std::path::{Path, PathBuf};

use std::fmt::Write as _;

use anyhow::{Context, Result, bail};
use nalgebra::Vector3;
use support_graph::geometry::{AlignConfig, Alignment, align_frame};
use support_graph::synth::{self, SynthConfig};

/// Align a frame to its room: up and wall directions, rotation, floor and camera height.
///
/// Example: support-graph align ../shared/nyuv2 --frame 0
#[derive(clap::Args, Debug)]
pub struct AlignArgs {
    pub path: PathBuf,
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Measure the alignment's accuracy on generated rooms (known camera): up error, wall
/// rotation error (modulo 90 degrees), camera height error, and the time of each step.
///
/// Example: support-graph align-accuracy --count 200 --seed 1000
#[derive(clap::Args, Debug)]
pub struct AlignAccuracyArgs {
    #[arg(long, default_value_t = 200)]
    pub count: usize,
    #[arg(long, default_value_t = 1000)]
    pub seed: u64,
    /// Drop the labels, so that normals and lines alone decide (no floor/wall cue).
    #[arg(long)]
    pub without_labels: bool,
}

/// `support-graph align`.
pub fn align(a: &AlignArgs) -> Result<()> {
    run(&a.path, a.frame, a.json)
}

/// `support-graph align-accuracy`.
pub fn align_accuracy(a: &AlignAccuracyArgs) -> Result<()> {
    accuracy(a.count, a.seed, a.without_labels)
}

fn run(path: &Path, index: usize, json: bool) -> Result<()> {
    let dataset = support_graph::open_dataset(path)?;
    let frame = dataset.load(index)?;
    if let Some(w) = frame.depth_warning() {
        errln!("warning: {w}");
    }
    let a = align_frame(&frame, &AlignConfig::default())
        .with_context(|| format!("aligning frame {index} of {}", path.display()))?;
    if json {
        outln!("{}", serde_json::to_string_pretty(&a)?);
        return Ok(());
    }
    let v = |d: [f64; 3]| format!("({:+.4}, {:+.4}, {:+.4})", d[0], d[1], d[2]);
    outln!(
        "{} (frame {index} of {})",
        frame.source.name,
        dataset.describe()
    );
    outln!("  up (camera coordinates)   {}", v(a.up));
    outln!(
        "  wall directions           {}  {}",
        v(a.wall_x),
        v(a.wall_z)
    );
    outln!("  rotation room_from_camera {}", v(a.room_from_camera[0]));
    outln!("                            {}", v(a.room_from_camera[1]));
    outln!("                            {}", v(a.room_from_camera[2]));
    outln!(
        "  floor height              {:+.3} m (rotated camera frame)",
        a.floor_height
    );
    outln!(
        "  camera height             {:.3} m above the floor",
        a.camera_height
    );
    outln!(
        "  confidence                {:.2} ({} normals, {} lines)",
        a.confidence,
        a.normals_used,
        a.lines_used
    );
    for w in &a.warnings {
        outln!("  warning: {w}");
    }
    let t = &a.timings;
    outln!(
        "  time (ms)                 cloud {:.1}, normals {:.1}, lines {:.1}, directions {:.1}, floor {:.1}",
        t.cloud_ms,
        t.normals_ms,
        t.lines_ms,
        t.directions_ms,
        t.floor_ms
    );
    Ok(())
}

/// Errors of an alignment against a generated frame's camera: up angle (degrees), wall
/// rotation about up modulo 90 degrees (degrees), camera height (metres).
#[must_use]
pub fn errors(a: &Alignment, truth: &synth::GroundTruth) -> (f64, f64, f64) {
    let c = &truth.camera;
    let up_true = Vector3::from(c.up_in_camera);
    let up = Vector3::from(a.up);
    let up_err = up.dot(&up_true).clamp(-1.0, 1.0).acos().to_degrees();
    // The room's x axis in camera coordinates is the first column of camera_from_room.
    let x_true = Vector3::new(
        c.camera_from_room[0][0],
        c.camera_from_room[1][0],
        c.camera_from_room[2][0],
    );
    let flat = |d: Vector3<f64>| (d - up_true * d.dot(&up_true)).normalize();
    let (xt, xe) = (flat(x_true), flat(Vector3::from(a.wall_x)));
    let angle = xt.cross(&xe).dot(&up_true).atan2(xt.dot(&xe)).to_degrees();
    let wall_err = {
        let m = angle.rem_euclid(90.0);
        m.min(90.0 - m)
    };
    (up_err, wall_err, (a.camera_height - c.height).abs())
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn accuracy(count: usize, seed: u64, without_labels: bool) -> Result<()> {
    if count == 0 {
        bail!("--count 0: no frame to align");
    }
    let cfg = AlignConfig::default();
    let synth_cfg = SynthConfig::default();
    let bar = super::common::progress_bar(count, "aligning");
    let (mut ups, mut walls, mut heights) = (Vec::new(), Vec::new(), Vec::new());
    let mut worst: Vec<(f64, usize, f64, usize)> = Vec::new();
    let mut steps: [Vec<f64>; 6] = Default::default();
    let mut failed = 0;
    for k in 0..count {
        let mut f = synth::generate(seed, k, &synth_cfg);
        if without_labels {
            f.frame.labels = None;
        }
        match align_frame(&f.frame, &cfg) {
            Ok(a) => {
                let (u, w, h) = errors(&a, &f.truth);
                let floor_pixels = f
                    .truth
                    .objects
                    .iter()
                    .filter(|o| o.class == "floor")
                    .map(|o| o.pixels)
                    .sum();
                worst.push((h, k, u, floor_pixels));
                ups.push(u);
                walls.push(w);
                heights.push(h);
                let t = a.timings;
                let all = [
                    t.cloud_ms,
                    t.normals_ms,
                    t.lines_ms,
                    t.directions_ms,
                    t.floor_ms,
                ];
                for (i, x) in all.iter().enumerate() {
                    steps[i].push(*x);
                }
                steps[5].push(all.iter().sum());
            }
            Err(_) => failed += 1,
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if failed == count {
        bail!("no generated frame could be aligned");
    }
    outln!(
        "alignment on {count} generated frames (seed {seed}, {}), {failed} failed:",
        if without_labels {
            "without labels"
        } else {
            "labels as the floor/wall cue"
        }
    );
    outln!(
        "  up error (deg)            median {:.3}  p95 {:.3}  max {:.3}",
        percentile(&mut ups, 0.5),
        percentile(&mut ups, 0.95),
        percentile(&mut ups, 1.0)
    );
    outln!(
        "  wall error mod 90 (deg)   median {:.3}  p95 {:.3}  max {:.3}",
        percentile(&mut walls, 0.5),
        percentile(&mut walls, 0.95),
        percentile(&mut walls, 1.0)
    );
    outln!(
        "  camera height error (cm)  median {:.2}  p95 {:.2}  max {:.2}",
        100.0 * percentile(&mut heights, 0.5),
        100.0 * percentile(&mut heights, 0.95),
        100.0 * percentile(&mut heights, 1.0)
    );
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (h, k, u, fp) in worst.iter().take(3) {
        outln!(
            "  worst: frame {k}: camera height off by {:.1} cm, up by {u:.2} deg ({fp} floor pixels in view)",
            100.0 * h
        );
    }
    let names = ["cloud", "normals", "lines", "directions", "floor", "total"];
    let mut line = String::from("  time per frame (ms)      ");
    for (n, v) in names.iter().zip(steps.iter_mut()) {
        let _ = write!(line, " {n} {:.1}", percentile(v, 0.5));
    }
    outln!("{line} (medians)");
    Ok(())
}
