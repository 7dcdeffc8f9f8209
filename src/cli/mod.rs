//! The subcommands' work, kept out of `main.rs` so that it stays a thin parser.

pub mod align;
pub mod annotate;
pub mod annotations;
pub mod assets;
pub mod benchmark;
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
