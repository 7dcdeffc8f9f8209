//! What several subcommands share: the models and configuration they load, where a frame's
//! regions come from, and the progress bar.

use std::path::Path;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use support_graph::support::{Models, SupportConfig};
use support_graph::util::progress::Progress;

/// Where a frame's regions come from (`--regions`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Source {
    Labels,
    Detections,
    /// The automatic class-agnostic segmentation (no labels, no detections; classes from the
    /// class classifier).
    Automatic,
}

/// The models in `dir`, or the shipped ones.
pub fn load_models(dir: Option<&Path>) -> Result<Models> {
    match dir {
        Some(d) => Models::load(d).with_context(|| format!("loading the models in {}", d.display())),
        None => Models::shipped().context(
            "loading the shipped models (rebuild them with `support-graph train all --data synth:7:800:derived=0.3 --out assets`)",
        ),
    }
}

/// The folder the models are read from: `dir`, or the shipped models' (an input of every
/// command that infers, which its outputs must not overwrite).
pub fn models_dir(dir: Option<&Path>) -> std::path::PathBuf {
    dir.map_or_else(
        support_graph::support::models::assets_dir,
        Path::to_path_buf,
    )
}

/// The energy's configuration from `path` (`tune`'s output), or the default one.
pub fn load_config(path: Option<&Path>) -> Result<SupportConfig> {
    let Some(p) = path else {
        return Ok(SupportConfig::default());
    };
    let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
    let cfg: SupportConfig = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a support configuration", p.display()))?;
    let problems = cfg.problems();
    if !problems.is_empty() {
        bail!("{}: {}", p.display(), problems.join("; "));
    }
    Ok(cfg)
}

/// A progress bar as the library's progress callback: frames done set its position, fitting
/// its message, done clears it.
pub fn on_progress(bar: &ProgressBar) -> impl Fn(Progress) + Sync + '_ {
    move |p| match p {
        Progress::Frames { done, .. } => bar.set_position(done as u64),
        Progress::Fitting => bar.set_message("fitting"),
        Progress::Done => bar.finish_and_clear(),
    }
}

/// The progress bar every subcommand shows on standard error: what it does, the bar, done of
/// all, the time taken and the time left.
pub fn progress_bar(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64).with_message(what.to_owned());
    bar.set_style(
        ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}
