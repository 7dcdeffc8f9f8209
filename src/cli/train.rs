//! `support-graph train {support|classes|scenes|priors|colours|all}`: trains the learned parts
//! on annotated frames with a held-out split (every fifth frame), prints held-out accuracy and
//! a confusion table, and saves versioned JSON models.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use support_graph::learn::classes::ClassFit;
use support_graph::learn::forest::ForestConfig;
use support_graph::learn::logistic::FitConfig;
use support_graph::learn::samples::{FrameSamples, load_samples};
use support_graph::learn::scenes::SceneConfig;
use support_graph::learn::{ModelKind, TrainConfig, Trained, is_held_out, train_all};

/// What to train.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TrainWhat {
    Support,
    Classes,
    Scenes,
    Priors,
    Colours,
    /// All five, from one preparation of the frames; `--out` is a folder.
    All,
}

#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    #[arg(value_enum)]
    pub what: TrainWhat,
    /// Annotated frames: `synth:SEED:COUNT`, a folder of frame folders with truth.json, or a
    /// NYUv2 labeled .mat with its support labels.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// NYUv2: Silberman et al.'s support_labels.mat (default: one beside the .mat file).
    #[arg(long)]
    pub support: Option<PathBuf>,
    /// NYUv2: splits.mat: train on the frames of `trainNdxs` only (every fifth of them held
    /// out for the figures).
    #[arg(long, conflicts_with = "annotations")]
    pub splits: Option<PathBuf>,
    /// An annotation folder written by the viewer (`gui --annotations DIR`): its verified
    /// frames' authored graphs (supporters, types, classes, colours, scene type) override
    /// the dataset's own truth for their frames; frames with neither are skipped and counted.
    #[arg(long)]
    pub annotations: Option<PathBuf>,
    /// With `--annotations`: take frames edited but not marked verified too.
    #[arg(long, requires = "annotations")]
    pub include_edited: bool,
    /// The model file (or, with `all`, the folder for the five).
    #[arg(long)]
    pub out: PathBuf,
    /// L2 penalty of the logistic regressions.
    #[arg(long, default_value_t = 1e-3)]
    pub l2: f64,
    /// Balance the labels (inverse-frequency sample weights) instead of weighting samples
    /// equally. Equal weights are the default: on generated rooms they give the better
    /// support inference (see the README).
    #[arg(long)]
    pub balanced: bool,
    /// The class classifier P_C's model: a random forest (the shipped one), or a multinomial
    /// logistic regression (with `--l2` and `--balanced`).
    #[arg(long, value_enum, default_value_t = ClassModelKind::Forest)]
    pub class_model: ClassModelKind,
    /// With `--class-model forest`: trees in the forest.
    #[arg(long, default_value_t = ForestConfig::default().trees)]
    pub trees: usize,
    /// With `--class-model forest`: the depth at most of a tree (up to 64).
    #[arg(long, default_value_t = ForestConfig::default().max_depth)]
    pub max_depth: usize,
    /// With `--class-model forest`: training regions at least in a leaf.
    #[arg(long, default_value_t = ForestConfig::default().min_leaf)]
    pub min_leaf: usize,
    /// With `--class-model forest`: features tried at each split (default: the square root
    /// of the features).
    #[arg(long)]
    pub features_per_split: Option<usize>,
    /// L2 penalty of the scene classifier (many more features than frames).
    #[arg(long, default_value_t = 1.0)]
    pub scene_l2: f64,
    /// Scene classifier: visual words (1 to 4096).
    #[arg(long, default_value_t = 128)]
    pub words: usize,
    /// Scene classifier: the spatial pyramids only, without the object presence.
    #[arg(long)]
    pub no_object_presence: bool,
    /// Priors: Laplace smoothing.
    #[arg(long, default_value_t = 1.0)]
    pub smoothing: f64,
    /// Priors: NYUv2's 40-class test labels (nyuv2_test_class40.tgz), for class presence.
    #[arg(long)]
    pub nyu_test_labels: Option<PathBuf>,
    /// Priors: the BTS test list with scene types (nyudepthv2_test_files_with_gt.txt).
    #[arg(long)]
    pub bts_list: Option<PathBuf>,
    /// Priors: COCA's bedroom_support_labels_v2.mat, for support counts.
    #[arg(long)]
    pub coca: Option<PathBuf>,
}

/// The samples of every frame of the training data, prepared one frame at a time on every
/// core (each frame is dropped once its samples are taken).
fn prepare(
    data: &Path,
    support: Option<&Path>,
    splits: Option<&Path>,
) -> Result<Vec<FrameSamples>> {
    let dataset = support_graph::open_dataset_with_support(data, support)
        .with_context(|| format!("opening training data {}", data.display()))?;
    let indices: Vec<usize> = match splits {
        Some(p) => support_graph::frame::support::read_splits(p, dataset.len())?.train,
        None => (0..dataset.len()).collect(),
    };
    let bar = super::common::progress_bar(indices.len(), "preparing frames");
    let samples = load_samples(
        dataset.as_ref(),
        &indices,
        None,
        &super::common::on_progress(&bar),
    )?;
    bar.finish_and_clear();
    let annotated = samples
        .iter()
        .filter(|f| f.has_support_annotation())
        .count();
    errln!(
        "{}: {} frames ({} with support annotations), {} regions",
        data.display(),
        samples.len(),
        annotated,
        samples.iter().map(|f| f.regions.len()).sum::<usize>()
    );
    let per_frame = |bytes: usize| bytes as f64 / samples.len().max(1) as f64 / 1024.0;
    errln!(
        "samples in memory: {:.0} KiB a frame, of which scene descriptors {:.0} KiB",
        per_frame(samples.iter().map(FrameSamples::memory_bytes).sum()),
        per_frame(samples.iter().map(FrameSamples::descriptors_bytes).sum())
    );
    if samples.iter().all(|s| is_held_out(s.index)) {
        bail!(
            "{}: no training frames (the held-out split keeps every fifth frame)",
            data.display()
        );
    }
    Ok(samples)
}

/// The warnings of an annotation folder printed one by one; past them, a count (2000 stray
/// files make no 2000 lines).
const SHOWN_WARNINGS: usize = 10;

/// Every model of `cfg` trained from an annotation folder over its dataset, with a progress
/// bar; prints what was taken and what was skipped.
fn from_annotations(
    data: &Path,
    support: Option<&Path>,
    dir: &Path,
    a: &TrainArgs,
    cfg: &TrainConfig,
) -> Result<support_graph::learn::TrainedModels> {
    use support_graph::annotate::store::AnnotationFolder;
    use support_graph::annotate::training::{CollectOptions, train_from_annotations};
    if !dir.is_dir() {
        bail!("--annotations {}: not a folder", dir.display());
    }
    let dataset = support_graph::open_dataset_with_support(data, support)
        .with_context(|| format!("opening training data {}", data.display()))?;
    let bar = super::common::progress_bar(dataset.len(), "preparing frames");
    let progress = super::common::on_progress(&bar);
    let never = std::sync::atomic::AtomicBool::new(false);
    let t = train_from_annotations(
        dataset.as_ref(),
        &AnnotationFolder::new(dir),
        CollectOptions {
            include_edited: a.include_edited,
        },
        cfg,
        &progress,
        &never,
    )
    .with_context(|| format!("training from {} and {}", dir.display(), data.display()))?;
    bar.finish_and_clear();
    let r = &t.report;
    for w in r.warnings.iter().take(SHOWN_WARNINGS) {
        errln!("warning: {w}");
    }
    if r.warnings.len() > SHOWN_WARNINGS {
        errln!(
            "warning: and {} more like these in {}",
            r.warnings.len() - SHOWN_WARNINGS,
            dir.display()
        );
    }
    errln!(
        "{}: {} frames trained on: {} annotated and verified, {} annotated and edited, {} with the dataset's own truth; {} skipped (no truth){}",
        dir.display(),
        r.frames(),
        r.verified.len(),
        r.edited.len(),
        r.dataset.len(),
        r.skipped.len(),
        if r.not_verified.is_empty() || a.include_edited {
            String::new()
        } else {
            format!(
                "; {} annotated frames not verified were not read (--include-edited takes them)",
                r.not_verified.len()
            )
        }
    );
    errln!(
        "time: {:.1} s reading frames into samples, {:.1} s fitting",
        t.samples_seconds,
        t.fit_seconds
    );
    Ok(t.models)
}

fn report<T>(name: &str, t: &Trained<T>, full_table: bool) -> anyhow::Result<()> {
    let Some(e) = t.held_out.as_ref().filter(|e| e.total() > 0) else {
        outln!("{name}: no held-out samples");
        return Ok(());
    };
    outln!(
        "{name}: held-out accuracy {:.3} over {} samples",
        e.accuracy(),
        e.total()
    );
    if let Some(r) = &e.reliability {
        out!("{}", r.table());
    }
    if let Some(w) = &e.without_depth {
        outln!(
            "  with depth withheld (the part for regions without depth): held-out accuracy {:.3}",
            w.accuracy()
        );
    }
    if full_table {
        out!("{}", e.table());
    } else {
        for (label, r, n) in e.recalls() {
            outln!("  {label:>20}: recall {r:.3} ({n})");
        }
    }
    Ok(())
}

/// The files `train` writes: the model file, or with `all` the five in the folder.
fn outputs(a: &TrainArgs) -> Vec<PathBuf> {
    if a.what == TrainWhat::All {
        TrainConfig::all(String::new())
            .kinds
            .iter()
            .map(|k| a.out.join(k.asset_file()))
            .collect()
    } else {
        vec![a.out.clone()]
    }
}

/// Refuses, before any work, an output that is one of the command's inputs: the dataset's
/// files (a .mat file and its support labels, or frame folders), the splits, the annotation
/// folder and the priors' sources, compared through links.
fn check_outputs(a: &TrainArgs) -> Result<()> {
    let mut inputs = support_graph::util::output::Inputs::new();
    if let Some(d) = &a.data {
        inputs.add_tree(d, 3);
        if d.is_file() {
            inputs.add([d.with_file_name("support_labels.mat")]);
        }
    }
    if let Some(dir) = &a.annotations {
        inputs.add_tree(dir, 2);
    }
    let files = [
        &a.support,
        &a.splits,
        &a.nyu_test_labels,
        &a.bts_list,
        &a.coca,
    ];
    inputs.add(files.into_iter().flatten());
    for out in outputs(a) {
        inputs.check(&out)?;
    }
    Ok(())
}

/// The model P_C fits (`train --class-model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ClassModelKind {
    Forest,
    Logistic,
}

pub fn run(a: &TrainArgs) -> Result<()> {
    if a.trees == 0 || a.min_leaf == 0 || a.features_per_split == Some(0) {
        bail!("--trees, --min-leaf and --features-per-split must be at least 1");
    }
    if a.max_depth > support_graph::learn::forest::MAX_DEPTH {
        bail!(
            "--max-depth {}: at most {}",
            a.max_depth,
            support_graph::learn::forest::MAX_DEPTH
        );
    }
    check_outputs(a)?;
    let fit = FitConfig {
        l2: a.l2,
        balanced: a.balanced,
        ..FitConfig::default()
    };
    let data_name = a
        .data
        .as_ref()
        .map(|d| d.display().to_string())
        .unwrap_or_default();
    let kinds = match a.what {
        TrainWhat::Support => vec![ModelKind::Support],
        TrainWhat::Classes => vec![ModelKind::Classes],
        TrainWhat::Scenes => vec![ModelKind::Scenes],
        TrainWhat::Priors => vec![ModelKind::Priors],
        TrainWhat::Colours => vec![ModelKind::Colours],
        TrainWhat::All => TrainConfig::all(String::new()).kinds,
    };
    let cfg = TrainConfig {
        dataset: data_name,
        kinds,
        fit,
        classes: match a.class_model {
            ClassModelKind::Forest => ClassFit::Forest(ForestConfig {
                trees: a.trees,
                max_depth: a.max_depth,
                min_leaf: a.min_leaf,
                features_per_split: a.features_per_split,
                ..ForestConfig::default()
            }),
            ClassModelKind::Logistic => ClassFit::Logistic(fit),
        },
        scene_fit: FitConfig {
            l2: a.scene_l2,
            ..fit
        },
        scene: SceneConfig {
            words: a.words,
            object_presence: !a.no_object_presence,
            ..SceneConfig::default()
        },
        smoothing: a.smoothing,
    };
    cfg.check()
        .context("--l2, --scene-l2, --smoothing or --words")?;
    let mut trained = match (&a.data, &a.annotations) {
        (Some(d), Some(dir)) => from_annotations(d, a.support.as_deref(), dir, a, &cfg)?,
        (None, Some(_)) => {
            bail!("--annotations needs --data: the dataset the annotated frames belong to")
        }
        (Some(d), None) => {
            let samples = prepare(d, a.support.as_deref(), a.splits.as_deref())?;
            train_all(&samples, is_held_out, &cfg).context("training")?
        }
        (None, None) if a.what == TrainWhat::Priors => {
            train_all(&[], is_held_out, &cfg).context("training")?
        }
        (None, None) => bail!("--data is needed to train {:?}", a.what),
    };
    if let Some(t) = &trained.support {
        report("support pairs", t, true)?;
    }
    if let Some(t) = &trained.classes {
        report("region classes", t, false)?;
    }
    if let Some(t) = &trained.scenes {
        report("scene types", t, true)?;
    }
    if let Some(t) = &trained.colours {
        report("colours", t, true)?;
    }
    if let Some(p) = trained.priors.as_mut().map(|t| &mut t.model) {
        match (&a.nyu_test_labels, &a.bts_list) {
            (Some(t), Some(b)) => {
                let n = p.add_nyu_test_labels(t, b)?;
                outln!("counted class presence in {n} NYUv2 test frames");
            }
            (None, None) => {}
            _ => bail!("--nyu-test-labels and --bts-list go together"),
        }
        if let Some(c) = &a.coca {
            let n = p.add_coca_bedrooms(c)?;
            outln!("counted {n} COCA bedroom supports");
        }
        if p.sources.is_empty() {
            bail!(
                "no source for the priors: give --data, --nyu-test-labels with --bts-list, or --coca"
            );
        }
    }
    if a.what == TrainWhat::All {
        super::output_folder("--out", &a.out)?;
        for path in trained.save_all(&a.out).context("saving the models")? {
            outln!("wrote {}", path.display());
        }
    } else {
        for &kind in &cfg.kinds {
            if trained
                .save(kind, &a.out)
                .with_context(|| format!("saving the {} model", kind.name()))?
            {
                outln!("wrote {}", a.out.display());
            }
        }
    }
    Ok(())
}
