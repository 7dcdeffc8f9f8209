//! The subcommands' work, kept out of `main.rs` so that it stays a thin parser.

/// `eprintln!` that never panics: a message for standard error is dropped where that stream
/// is closed or full (`2>&-`), there being nowhere left to report it.
macro_rules! errln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

/// `print!` that returns an error from the enclosing function (`?`) instead of panicking
/// when standard output is closed or full.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!($($arg)*))?
    };
}

/// `println!` that returns an error from the enclosing function (`?`) instead of panicking
/// when standard output is closed or full.
macro_rules! outln {
    () => {
        $crate::cli::write_stdout(format_args!("\n"))?
    };
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!("{}\n", format_args!($($arg)*)))?
    };
}

pub mod align;
pub mod annotate;
pub mod annotation_cost;
pub mod annotation_curve;
pub mod annotations;
pub mod assets;
pub mod benchmark;
pub mod class_accuracy;
pub mod common;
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

/// Writing to standard output failed: a full disk, or a reader that went away (a closed
/// pipe, which `main` turns into a quiet exit).
#[derive(Debug, thiserror::Error)]
#[error("writing to standard output: {0}")]
pub struct StdoutError(#[source] pub std::io::Error);

/// Writes `args` to the locked standard output.
pub fn write_stdout(args: std::fmt::Arguments<'_>) -> Result<(), StdoutError> {
    use std::io::Write as _;
    std::io::stdout()
        .lock()
        .write_fmt(args)
        .map_err(StdoutError)
}

/// Flushes standard output (what a last `out!` without a newline left in its buffer).
pub fn flush_stdout() -> Result<(), StdoutError> {
    use std::io::Write as _;
    std::io::stdout().lock().flush().map_err(StdoutError)
}

/// Whether `e` comes from a closed pipe or stream (the reader went away, as with
/// `| head`): the program then ends quietly, as Unix tools do.
#[must_use]
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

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

/// Creates the output folder `dir` (given as `flag`) and declares it one the program fills:
/// a link planted inside it is replaced or refused, never followed
/// ([`support_graph::util::fill_folder`]). `dir` itself the user named: where it is a link,
/// the command says where it writes.
pub fn output_folder(flag: &str, dir: &std::path::Path) -> anyhow::Result<()> {
    use anyhow::Context as _;
    if let Some(target) = support_graph::util::fill_folder(dir) {
        errln!(
            "note: {flag} {} is a link to {}: writing there",
            dir.display(),
            target.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))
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
pub fn default_action() -> anyhow::Result<()> {
    let sample = SynthDataset::builtin();
    let classes = ClassList::builtin();
    outln!(
        "support-graph: the viewer shows the built-in sample, {}:",
        sample.describe()
    );
    for f in sample.frames() {
        let scene = f
            .scene_type
            .and_then(|s| classes.scene_types.get(s))
            .map_or("-", String::as_str);
        outln!("  {:>2}  {}  {scene}", f.index, f.name);
    }
    outln!(
        "Look at one with `support-graph snapshot builtin --frame 0 --out DIR`, list it with \
         `support-graph info builtin`, or see `support-graph --help`."
    );
    Ok(())
}
