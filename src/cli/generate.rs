//! `support-graph generate`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use support_graph::frame::classes::ClassList;
use support_graph::synth::{self, SynthConfig};

/// Generate synthetic RGB-D rooms with full ground truth, in the folder format.
///
/// Each frame folder gets rgb.png, depth.png, labels.png, instances.png, frame.json and
/// truth.json (support triples, camera, 3D boxes, colours). The same seed gives the same
/// bytes.
///
/// Example: support-graph generate --count 3 --seed 1 out/
#[derive(clap::Args, Debug)]
pub struct GenerateArgs {
    /// Output folder (one sub-folder per frame).
    pub out: PathBuf,
    /// Frames to generate (at most 1,000,000).
    #[arg(long, default_value_t = 10)]
    pub count: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Only rooms of this scene type (bedroom, kitchen, living_room, bathroom, dining_room,
    /// office, home_office, classroom, bookstore, other).
    #[arg(long)]
    pub scene_type: Option<String>,
    /// Scales the number of objects (1 = NYUv2-like; at most 100).
    #[arg(long, default_value_t = 1.0)]
    pub clutter: f64,
    /// Scales the depth noise (1 = Kinect v1).
    #[arg(long, default_value_t = 1.0)]
    pub noise: f64,
    /// Probability of each of two foreground objects in front of the camera.
    #[arg(long, default_value_t = 0.3)]
    pub occlusion: f64,
    /// Index of the first frame (to extend a set, or to split one across machines).
    #[arg(long, default_value_t = 0)]
    pub first: usize,
    /// The generator's style: `default` (the shipped models' rooms) or `b` (other class
    /// statistics, colours and placements; frames named synth-b-SEED-INDEX).
    #[arg(long, value_enum, default_value_t = support_graph::synth::layout::Style::Default)]
    pub style: support_graph::synth::layout::Style,
    /// Replace frame folders that are already there (without it, a folder of the range is
    /// an error: a dataset of two seeds would look like one).
    #[arg(long)]
    pub force: bool,
}

/// The largest `--clutter`: object counts scale with it, and far above NYUv2's 10-40 labelled
/// objects a frame the room fills up and placing more only retries.
const MAX_CLUTTER: f64 = 100.0;

pub fn run(args: &GenerateArgs) -> Result<()> {
    let classes = ClassList::builtin();
    let scene_type = match &args.scene_type {
        None => None,
        Some(name) => Some(classes.scene_type_index(name).with_context(|| {
            format!(
                "unknown scene type '{name}'; one of: {}",
                classes.scene_types.join(", ")
            )
        })?),
    };
    if !(args.clutter > 0.0 && args.clutter <= MAX_CLUTTER) {
        bail!(
            "--clutter {}: must be above 0 and at most {MAX_CLUTTER}",
            args.clutter
        );
    }
    if args.count > support_graph::frame::MAX_FRAMES {
        bail!(
            "--count {}: at most {} frames",
            args.count,
            support_graph::frame::MAX_FRAMES
        );
    }
    if !(args.noise >= 0.0 && args.noise.is_finite()) {
        bail!("--noise must be zero or positive");
    }
    if !(0.0..=1.0).contains(&args.occlusion) {
        bail!("--occlusion must be a probability in [0, 1]");
    }
    let cfg = SynthConfig {
        clutter: args.clutter,
        noise: args.noise,
        occlusion: args.occlusion,
        style: args.style,
        scene_type,
        ..SynthConfig::default()
    };
    let Some(end) = args.first.checked_add(args.count) else {
        bail!(
            "--first {} with --count {}: past the largest frame index",
            args.first,
            args.count
        );
    };
    if args.count == 0 {
        errln!("warning: --count 0: no frame to generate");
    }
    if !args.force
        && let Some(k) = (args.first..end).find(|k| args.out.join(format!("{k:04}")).exists())
    {
        bail!(
            "{}: frame {k:04} is already there; give --first past the frames there, another folder, or --force to replace them",
            args.out.join(format!("{k:04}")).display()
        );
    }
    super::output_folder("the output folder", &args.out)?;
    let bar = super::common::progress_bar(args.count, "generating");
    let start = Instant::now();
    let mut generating = std::time::Duration::ZERO;
    for k in args.first..end {
        let t = Instant::now();
        let frame = synth::generate(args.seed, k, &cfg);
        generating += t.elapsed();
        let dir = args.out.join(format!("{k:04}"));
        synth::write(&frame, &dir)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let n = args.count.max(1) as f64;
    outln!(
        "wrote {} frames to {} in {:.2} s: {:.1} ms per frame to generate, {:.1} ms with writing",
        args.count,
        args.out.display(),
        start.elapsed().as_secs_f64(),
        generating.as_secs_f64() * 1e3 / n,
        start.elapsed().as_secs_f64() * 1e3 / n
    );
    Ok(())
}
