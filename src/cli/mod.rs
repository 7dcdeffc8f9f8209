//! The subcommands' work, kept out of `main.rs` so that it stays a thin parser.

pub mod align;
pub mod annotate;
pub mod annotation_curve;
pub mod annotations;
pub mod assets;
pub mod benchmark;
pub mod class_accuracy;
pub mod domain_gap;
pub mod eval;
pub mod generate;
pub mod graph;
pub mod gui;
pub mod infer;
pub mod info;
pub mod regions;
pub mod snapshot;
pub mod train;

use support_graph::frame::Dataset;
use support_graph::frame::classes::ClassList;
use support_graph::synth::SynthDataset;

/// The frames `--frames` names (all of the dataset's when it names none), refusing a frame
/// named twice (it would count twice in every figure) and one outside the dataset.
pub fn frame_list(requested: &[usize], len: usize) -> anyhow::Result<Vec<usize>> {
    if requested.is_empty() {
        return Ok((0..len).collect());
    }
    let mut seen = std::collections::BTreeSet::new();
    for &i in requested {
        if i >= len {
            anyhow::bail!("--frames: frame {i} is out of range (the dataset has {len} frames)");
        }
        if !seen.insert(i) {
            anyhow::bail!("--frames: frame {i} is listed more than once");
        }
    }
    Ok(requested.to_vec())
}

/// NYUv2's labelled frames, for the projected time of a whole run.
pub const NYUV2_FRAMES: usize = 1449;

/// The threads `--threads` asks for: 0 (the default) is every core.
#[must_use]
pub fn thread_count(requested: usize) -> usize {
    if requested == 0 {
        std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
    } else {
        requested
    }
}

/// The batch throughput line: frames a second over the wall time of `frames` frames on
/// `threads` threads, and what NYUv2's 1449 frames take at that rate.
#[must_use]
pub fn throughput_line(frames: usize, seconds: f64, threads: usize, what: &str) -> String {
    if frames == 0 || seconds <= 0.0 {
        return format!("throughput: no frames were {what}");
    }
    let rate = frames as f64 / seconds;
    let projected = NYUV2_FRAMES as f64 / rate;
    format!(
        "throughput: {frames} frames {what} in {seconds:.2} s on {threads} thread{}: {rate:.2} \
         frames a second, {:.1} ms a frame; NYUv2's {NYUV2_FRAMES} frames at this rate: {}",
        if threads == 1 { "" } else { "s" },
        1000.0 / rate,
        if projected < 120.0 {
            format!("{projected:.0} s")
        } else {
            format!("{:.1} min", projected / 60.0)
        }
    )
}

/// What `support-graph` does with no arguments where no window can open: it says what the
/// viewer would show, the built-in sample of generated rooms.
pub fn default_action() {
    let sample = SynthDataset::builtin();
    let classes = ClassList::builtin();
    println!(
        "support-graph: the viewer shows the built-in sample, {}:",
        sample.describe()
    );
    for f in sample.frames() {
        let scene = f
            .scene_type
            .and_then(|s| classes.scene_types.get(s))
            .map_or("-", String::as_str);
        println!("  {:>2}  {}  {scene}", f.index, f.name);
    }
    println!(
        "Look at one with `support-graph snapshot builtin --frame 0 --out DIR`, list it with \
         `support-graph info builtin`, or see `support-graph --help`."
    );
}
