//! `support-graph infer` (supporters, types and classes of every region, per frame) and
//! `support-graph support-accuracy` (the three methods scored on annotated frames).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use support_graph::eval::support::ACCURACY_DEFINITION;
use support_graph::eval::{SupportScore, score_frame};
use support_graph::graph::file;
use support_graph::pipeline::{self, FrameOptions, RegionChoice};
use support_graph::regions::ClassCondition;
use support_graph::regions::detections::DetectionFile;
use support_graph::support::energy::FrameInference;
use support_graph::support::{Method, SupportConfig};
use support_graph::util::names::UniqueStems;
use support_graph::util::output::Inputs;

use super::common::{Source, load_config, load_models, progress_bar};

#[derive(clap::Args, Debug)]
pub struct InferArgs {
    /// A frame folder or any dataset (`builtin`, `synth:SEED:COUNT`, a NYUv2 .mat, folders).
    pub path: PathBuf,
    /// Only these frames (default: all).
    #[arg(long, value_delimiter = ',')]
    pub frames: Vec<usize>,
    #[arg(long, value_enum, default_value_t = Method::Full)]
    pub method: Method,
    /// Regions from the labels (ground-truth segmentation) or from detections plus superpixels.
    #[arg(long, value_enum, default_value_t = Source::Labels)]
    pub regions: Source,
    /// With label regions: each region's class inferred by the class classifier (the paper's
    /// protocol), or its true class given (an oracle).
    #[arg(long, value_enum, default_value_t = ClassCondition::Inferred)]
    pub classes: ClassCondition,
    /// NYUv2: Silberman et al.'s support_labels.mat (default: one beside the .mat file).
    #[arg(long)]
    pub support: Option<PathBuf>,
    /// NYUv2: splits.mat, with --split: only the frames of that split (before --frames and
    /// --shard, which then count within it).
    #[arg(long, requires = "split")]
    pub splits: Option<PathBuf>,
    #[arg(long, value_enum, requires = "splits")]
    pub split: Option<Split>,
    /// With `--regions detections`: a detection file (or COCO results); without one, the
    /// simulated detector runs on frames with ground truth.
    #[arg(long)]
    pub detections: Option<PathBuf>,
    /// The folder of the five models (default: the shipped `assets/`).
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// A configuration JSON (as `support-graph tune` writes it).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Solve to the proven optimum (branch and bound).
    #[arg(long)]
    pub exact: bool,
    /// Process shard K of N (K in 1..=N): frames whose position is K-1 modulo N.
    #[arg(long)]
    pub shard: Option<String>,
    /// Write `FRAME.support.json` and the inferred scene graph `FRAME.graph.json` per frame
    /// here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write each frame's ground-truth graph `FRAME.graph.json` (where annotated) here.
    #[arg(long)]
    pub truth_out: Option<PathBuf>,
    /// Frames run in parallel on this many threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

/// One of NYUv2's two splits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Split {
    Train,
    Test,
}

fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (k, n) = s
        .split_once('/')
        .context("--shard takes K/N, for example 2/8")?;
    let (k, n): (usize, usize) = (
        k.parse().context("--shard K")?,
        n.parse().context("--shard N")?,
    );
    if n == 0 || k == 0 || k > n {
        bail!("--shard {s}: K must be in 1..=N");
    }
    Ok((k, n))
}

/// How a run's regions are named where its figures are printed; oracles say so.
fn condition_label(a: &InferArgs) -> String {
    match (a.regions, &a.detections) {
        (Source::Labels, _) => a.classes.label().to_owned(),
        (Source::Detections, Some(p)) => {
            format!("detected regions (detections of {})", p.display())
        }
        (Source::Detections, None) => SIMULATED.to_owned(),
        (Source::Automatic, _) => "automatic regions (class-agnostic segmentation)".to_owned(),
    }
}

/// Detected regions from the simulated detector, whose boxes and classes come from the
/// ground truth.
const SIMULATED: &str = pipeline::SIMULATED_DETECTOR;

pub fn run(a: &InferArgs) -> Result<()> {
    if a.classes == ClassCondition::Given && a.regions != Source::Labels {
        bail!(
            "--classes given gives label regions their true classes; detected and automatic regions have no true class to give"
        );
    }
    if let (Some(out), Some(truth)) = (&a.out, &a.truth_out) {
        // Both write FRAME.graph.json: the ground truth would replace the inferred graphs.
        support_graph::util::output::distinct_outputs([
            ("--out", out.as_path()),
            ("--truth-out", truth.as_path()),
        ])?;
    }
    let models = load_models(a.models.as_deref())?;
    let mut cfg = load_config(a.config.as_deref())?;
    cfg.exact |= a.exact;
    let dataset = support_graph::open_dataset_with_support(&a.path, a.support.as_deref())
        .with_context(|| format!("opening {}", a.path.display()))?;
    let detections = match &a.detections {
        Some(p) => Some((
            p.clone(),
            DetectionFile::read(p, None).with_context(|| format!("reading {}", p.display()))?,
        )),
        None => None,
    };
    let all: Vec<usize> = match (&a.splits, a.split) {
        (Some(p), Some(split)) => {
            let s = support_graph::frame::support::read_splits(p, dataset.len())?;
            if split == Split::Train {
                s.train
            } else {
                s.test
            }
        }
        _ => (0..dataset.len()).collect(),
    };
    // --frames counts within the split, when one is chosen.
    let mut indices: Vec<usize> = super::frame_list(&a.frames, all.len())?
        .into_iter()
        .map(|k| all[k])
        .collect();
    // Every shard names the frames of the whole run alike, so shards sharing an --out
    // never write two frames of one name to one file.
    let run_frames = indices.clone();
    if let Some(s) = &a.shard {
        let (k, n) = parse_shard(s)?;
        indices = indices
            .into_iter()
            .enumerate()
            .filter(|(p, _)| p % n == k - 1)
            .map(|(_, i)| i)
            .collect();
    }
    let mut inputs = Inputs::new();
    inputs.add_dataset(&a.path, dataset.sources());
    inputs.add(a.detections.iter().chain(&a.config));
    if let Some(out) = &a.out {
        super::output_folder("--out", out)?;
    }
    if let Some(out) = &a.truth_out {
        super::output_folder("--truth-out", out)?;
    }
    let stems = if a.out.is_some() || a.truth_out.is_some() {
        frame_stems(dataset.as_ref(), &run_frames)
    } else {
        BTreeMap::new()
    };
    let bar = progress_bar(indices.len(), "inferring");
    let threads = super::thread_count(a.threads);
    let started = std::time::Instant::now();
    let results = support_graph::util::parallel_map(
        indices.len(),
        threads,
        |k| -> Result<(FrameInference, SupportScore, FrameOutputs)> {
            let index = indices[k];
            let (frame, annotation) = dataset
                .load_annotated(index)
                .with_context(|| format!("loading frame {index}"))?;
            // Support rows that cannot be right for the frame are left out of its score;
            // each is said, as `graph` and `benchmark` say them.
            for p in annotation.iter().flat_map(|ann| &ann.problems) {
                errln!(
                    "warning: {}: support labels: {p} (left out)",
                    frame.source.name
                );
            }
            let regions = match a.regions {
                Source::Labels => RegionChoice::Labels,
                Source::Automatic => RegionChoice::automatic(),
                Source::Detections => match &detections {
                    Some((p, file)) => {
                        let d = file.for_frame(p, &frame.source.name, index)?;
                        d.check_size(p, frame.width(), frame.height())?;
                        RegionChoice::detections(d.clone())
                    }
                    None if frame.labels.is_some() => RegionChoice::simulated(),
                    None => bail!(
                        "{}: no labels for the simulated detector; pass --detections FILE",
                        frame.source.name
                    ),
                },
            };
            let options = FrameOptions {
                method: a.method,
                classes: a.classes,
                regions,
                truth_graph: a.truth_out.is_some(),
            };
            let run =
                pipeline::infer_frame(index, frame, annotation.as_ref(), &models, &cfg, options)?;
            for w in &run.warnings {
                errln!("warning: {w}");
            }
            let outputs = FrameOutputs {
                index,
                name: run.prepared.frame.source.name.clone(),
                support: match a.out {
                    Some(_) => Some(serde_json::to_string_pretty(&run.inference)?),
                    None => None,
                },
                graph: a.out.as_ref().map(|_| file::to_json(&run.graph)),
                truth: run.truth.as_ref().map(file::to_json),
            };
            let inf = run.inference;
            let score = run.score.unwrap_or_default();
            bar.inc(1);
            Ok((inf, score, outputs))
        },
    );
    let seconds = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    if results.len() != indices.len() {
        bail!("a worker thread panicked while inferring; nothing was written");
    }
    // The frames that failed are reported after the others' files are written, so that one
    // unreadable frame does not lose a long run's work.
    let mut failed = Vec::new();
    let mut results: Vec<_> = results
        .into_iter()
        .filter_map(|r| r.map_err(|e| failed.push(format!("{e:#}"))).ok())
        .collect();
    write_outputs(
        results.iter_mut().map(|r| &mut r.2),
        a.out.as_deref(),
        a.truth_out.as_deref(),
        &inputs,
        &stems,
    )?;
    let mut total = SupportScore::default();
    let mut integral = 0;
    let mut lp_failed = 0;
    let mut frames = 0;
    let mut without_depth = 0;
    for (inf, score, _) in results {
        frames += 1;
        without_depth += usize::from(inf.flags.iter().any(|f| f.contains("no usable depth")));
        integral += usize::from(inf.optimality == support_graph::support::lp::Optimality::Integral);
        lp_failed += usize::from(inf.optimality == support_graph::support::lp::Optimality::Failed);
        total.add(score);
        if indices.len() <= 20 {
            let energy = if inf.optimality == support_graph::support::lp::Optimality::Failed {
                "no energy (the LP failed)".to_owned()
            } else {
                format!(
                    "energy {:.3} (LP bound {:.3}, {:?})",
                    inf.energy, inf.lp_bound, inf.optimality
                )
            };
            outln!(
                "{}: {} regions, {energy}, {} variables, {} constraints, {} iterations, build {:.1} ms (scene {:.1}), solve {:.1} ms{}",
                inf.frame,
                inf.regions.len(),
                inf.lp.variables,
                inf.lp.constraints,
                inf.lp.iterations,
                inf.build_ms,
                inf.scene_ms,
                inf.solve_ms,
                if inf.flags.is_empty() {
                    String::new()
                } else {
                    format!("; {}", inf.flags.join("; "))
                }
            );
        }
    }
    let condition = condition_label(a);
    outln!("{frames} frames ({condition}), LP integral in {integral}");
    if lp_failed > 0 {
        errln!(
            "warning: the LP failed on {lp_failed} of {frames} frames: their supporters are a fallback (every region on a hidden supporter), not an inference"
        );
    }
    outln!(
        "{}",
        super::throughput_line(
            frames,
            seconds,
            threads.min(frames.max(1)),
            "loaded, prepared and inferred (load, geometry, regions, inference, graph)"
        )
    );
    if without_depth > 0 {
        outln!(
            "  {without_depth} of the {frames} frames had no usable depth (their geometry is nearly free): the rate and projection run fast for a dataset with depth"
        );
    }
    if total.objects > 0 {
        outln!(
            "support accuracy {:.3} (with type {:.3}) over {} annotated objects ({ACCURACY_DEFINITION}), {condition}",
            total.accuracy(),
            total.accuracy_with_type(),
            total.objects
        );
    }
    if !failed.is_empty() {
        for e in &failed {
            errln!("error: {e}");
        }
        bail!(
            "{} of {} frames failed (above); the other frames' results are written",
            failed.len(),
            indices.len()
        );
    }
    Ok(())
}

/// What one frame's inference writes, held until every frame is done so that file names
/// are handed out in frame order (two frames of one name never share a file).
#[derive(Default)]
struct FrameOutputs {
    index: usize,
    name: String,
    support: Option<String>,
    graph: Option<String>,
    truth: Option<String>,
}

/// The file stem of each frame of a run, handed out in frame order over every frame asked
/// for ([`UniqueStems`]; a frame that fails keeps its stem, so the others' names do not
/// depend on it), warning where two frames share a name.
fn frame_stems(
    dataset: &dyn support_graph::frame::Dataset,
    indices: &[usize],
) -> BTreeMap<usize, String> {
    let mut stems = UniqueStems::new();
    let mut first: BTreeMap<String, usize> = BTreeMap::new();
    let mut out = BTreeMap::new();
    for &index in indices {
        let name = dataset
            .frames()
            .get(index)
            .map_or_else(String::new, |f| f.name.clone());
        let (stem, renamed) = stems.claim(&name);
        let earlier = *first.entry(name.clone()).or_insert(index);
        if renamed {
            errln!(
                "warning: frames {earlier} and {index} are both named {name:?}; frame {index}'s files are {stem}.*"
            );
        }
        out.insert(index, stem);
    }
    out
}

/// Writes each frame's files under its stem ([`frame_stems`]), never onto an input.
fn write_outputs<'a>(
    frames: impl Iterator<Item = &'a mut FrameOutputs>,
    out: Option<&Path>,
    truth_out: Option<&Path>,
    inputs: &Inputs,
    stems: &BTreeMap<usize, String>,
) -> Result<()> {
    for f in frames {
        let stem = stems
            .get(&f.index)
            .cloned()
            .unwrap_or_else(|| support_graph::util::names::file_stem(&f.name));
        let files = [
            (out, "support", f.support.take()),
            (out, "graph", f.graph.take()),
            (truth_out, "graph", f.truth.take()),
        ];
        for (dir, kind, text) in files {
            if let (Some(dir), Some(text)) = (dir, text) {
                let path = dir.join(format!("{stem}.{kind}.json"));
                inputs.write(&path, text.as_bytes())?;
            }
        }
    }
    Ok(())
}

#[derive(clap::Args, Debug)]
pub struct TuneArgs {
    /// Annotated validation frames (seeds disjoint from the models' training seed).
    #[arg(long)]
    pub data: PathBuf,
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// The chosen configuration is written here.
    #[arg(long)]
    pub out: PathBuf,
    /// Label regions' classes inferred (the paper's protocol) or given (an oracle).
    #[arg(long, value_enum, default_value_t = ClassCondition::Inferred)]
    pub classes: ClassCondition,
}

/// Grid search of alpha_C, alpha_dist and k_hidden (alpha_SPC stays 1: it only scales
/// k_hidden) by support accuracy with type on the validation frames; prints the table.
pub fn tune(a: &TuneArgs) -> Result<()> {
    let models = load_models(a.models.as_deref())?;
    let dataset = support_graph::open_dataset(&a.data)
        .with_context(|| format!("opening {}", a.data.display()))?;
    let indices: Vec<usize> = (0..dataset.len()).collect();
    let bar = progress_bar(indices.len(), "preparing");
    let frames = pipeline::prepare_all(
        dataset.as_ref(),
        &indices,
        &super::common::on_progress(&bar),
    )?;
    bar.finish_and_clear();
    let mut best: Option<(f64, SupportConfig)> = None;
    outln!(
        "support accuracy ({ACCURACY_DEFINITION}) on {} validation frames",
        frames.len()
    );
    outln!(
        "{:>8} {:>10} {:>9} {:>9} {:>9}",
        "alpha_C",
        "alpha_dist",
        "k_hidden",
        "accuracy",
        "with type"
    );
    for alpha_class in [0.5, 1.0, 2.0] {
        for alpha_dist in [0.0, 1.0, 4.0] {
            for k_hidden in [1.0, 2.0, 4.0] {
                let cfg = SupportConfig {
                    alpha_class,
                    alpha_dist,
                    k_hidden,
                    ..SupportConfig::default()
                };
                let scores = support_graph::util::parallel_map(frames.len(), 0, |k| {
                    let inf = pipeline::infer(&frames[k], &models, &cfg, Method::Full, a.classes);
                    let pred: Vec<_> = inf.regions.iter().map(|r| r.supporter).collect();
                    let classes: Vec<u16> = frames[k].regions.iter().map(|r| r.class).collect();
                    score_frame(&pred, &frames[k].supporters, &classes)
                });
                let mut s = SupportScore::default();
                for x in scores {
                    s.add(x);
                }
                outln!(
                    "{alpha_class:>8} {alpha_dist:>10} {k_hidden:>9} {:>9.4} {:>9.4}",
                    s.accuracy(),
                    s.accuracy_with_type()
                );
                if best.as_ref().is_none_or(|b| s.accuracy_with_type() > b.0) {
                    best = Some((s.accuracy_with_type(), cfg));
                }
            }
        }
    }
    let Some((acc, cfg)) = best else {
        bail!("nothing searched")
    };
    outln!(
        "chosen: alpha_C {}, alpha_dist {}, k_hidden {} (support accuracy with type {acc:.4}, {ACCURACY_DEFINITION})",
        cfg.alpha_class,
        cfg.alpha_dist,
        cfg.k_hidden
    );
    let mut inputs = Inputs::new();
    inputs.add_dataset(&a.data, dataset.sources());
    inputs.add([super::common::models_dir(a.models.as_deref())]);
    inputs.write(&a.out, serde_json::to_string_pretty(&cfg)?.as_bytes())?;
    outln!("wrote {}", a.out.display());
    Ok(())
}
