//! `support-graph train {support|classes|scenes|priors|colours|all}`: trains the learned parts
//! on annotated frames with a held-out split (every fifth frame), prints held-out accuracy and
//! a confusion table, and saves versioned JSON models.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use support_graph::learn::classes::ClassClassifier;
use support_graph::learn::colours::ColourClassifier;
use support_graph::learn::data::{AnnotatedFrame, load_annotated};
use support_graph::learn::logistic::FitConfig;
use support_graph::learn::priors::Priors;
use support_graph::learn::scenes::{SceneClassifier, SceneConfig};
use support_graph::learn::support::SupportClassifier;
use support_graph::learn::{Evaluation, ModelFile, ModelKind, is_held_out};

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
    /// Annotated frames: `synth:SEED:COUNT`, or a folder of frame folders with truth.json.
    #[arg(long)]
    pub data: Option<PathBuf>,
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
    /// L2 penalty of the scene classifier (many more features than frames).
    #[arg(long, default_value_t = 1.0)]
    pub scene_l2: f64,
    /// Scene classifier: visual words.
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

fn prepare(data: &Path) -> Result<(Vec<AnnotatedFrame>, Vec<AnnotatedFrame>)> {
    let dataset = support_graph::open_dataset(data)
        .with_context(|| format!("opening training data {}", data.display()))?;
    let indices: Vec<usize> = (0..dataset.len()).collect();
    let bar = ProgressBar::new(indices.len() as u64).with_message("preparing frames");
    bar.set_style(
        ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let frames = load_annotated(dataset.as_ref(), &indices, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let annotated = frames
        .iter()
        .filter(|f| {
            f.supporters
                .iter()
                .any(|s| *s != support_graph::regions::truth::RegionSupporter::Unknown)
        })
        .count();
    eprintln!(
        "{}: {} frames ({} with support annotations), {} regions",
        data.display(),
        frames.len(),
        annotated,
        frames.iter().map(|f| f.regions.len()).sum::<usize>()
    );
    let (test, train): (Vec<_>, Vec<_>) = frames.into_iter().partition(|f| is_held_out(f.index));
    if train.is_empty() {
        bail!(
            "{}: no training frames (the held-out split keeps every fifth frame)",
            data.display()
        );
    }
    Ok((train, test))
}

fn report(name: &str, e: &Evaluation, full_table: bool) -> Option<f64> {
    if e.total() == 0 {
        println!("{name}: no held-out samples");
        return None;
    }
    println!(
        "{name}: held-out accuracy {:.3} over {} samples",
        e.accuracy(),
        e.total()
    );
    if full_table {
        print!("{}", e.table());
    } else {
        for (label, r, n) in e.recalls() {
            println!("  {label:>20}: recall {r:.3} ({n})");
        }
    }
    Some(e.accuracy())
}

fn save<T: serde::Serialize + serde::de::DeserializeOwned>(
    kind: ModelKind,
    data: &str,
    acc: Option<f64>,
    model: T,
    out: &Path,
) -> Result<()> {
    ModelFile::new(kind, data.to_owned(), acc, model)
        .save(out)
        .with_context(|| format!("saving the {} model", kind.name()))?;
    println!("wrote {}", out.display());
    Ok(())
}

pub fn run(a: &TrainArgs) -> Result<()> {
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
    let (train, test) = match &a.data {
        Some(d) => prepare(d)?,
        None if a.what == TrainWhat::Priors => (Vec::new(), Vec::new()),
        None => bail!("--data is needed to train {:?}", a.what),
    };
    let out_for = |kind: ModelKind| {
        if a.what == TrainWhat::All {
            a.out.join(kind.asset_file())
        } else {
            a.out.clone()
        }
    };
    if a.what == TrainWhat::All {
        std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    }
    let wants = |w: TrainWhat| a.what == w || a.what == TrainWhat::All;
    if wants(TrainWhat::Support) {
        let m =
            SupportClassifier::train(&train, &fit).context("training the support classifier")?;
        let acc = report("support pairs", &m.evaluate(&test), true);
        save(
            ModelKind::Support,
            &data_name,
            acc,
            m,
            &out_for(ModelKind::Support),
        )?;
    }
    let mut class_model = None;
    if wants(TrainWhat::Classes) {
        let m = ClassClassifier::train(&train, &fit).context("training the class classifier")?;
        let acc = report("region classes", &m.evaluate(&test), false);
        save(
            ModelKind::Classes,
            &data_name,
            acc,
            m.clone(),
            &out_for(ModelKind::Classes),
        )?;
        class_model = Some(m);
    }
    if wants(TrainWhat::Scenes) {
        let cfg = SceneConfig {
            words: a.words,
            object_presence: !a.no_object_presence,
            ..SceneConfig::default()
        };
        // The object presence reads P_C of the regions: from the class classifier of the
        // same training frames.
        let classes = match class_model {
            Some(m) => m,
            None => ClassClassifier::train(&train, &fit)
                .context("training the class classifier for the scene classifier")?,
        };
        let m = SceneClassifier::train(
            &train,
            &classes,
            &cfg,
            &FitConfig {
                l2: a.scene_l2,
                ..fit
            },
        )
        .context("training the scene classifier")?;
        let acc = report("scene types", &m.evaluate(&test, &classes), true);
        save(
            ModelKind::Scenes,
            &data_name,
            acc,
            m,
            &out_for(ModelKind::Scenes),
        )?;
    }
    if wants(TrainWhat::Colours) {
        let m = ColourClassifier::train(&train, &fit).context("training the colour classifier")?;
        let acc = report("colours", &m.evaluate(&test), true);
        save(
            ModelKind::Colours,
            &data_name,
            acc,
            m,
            &out_for(ModelKind::Colours),
        )?;
    }
    if wants(TrainWhat::Priors) {
        let mut p = Priors::empty(a.smoothing);
        if !train.is_empty() {
            // Priors are counts; every frame counts, held-out ones included.
            p.add_frames(&train);
            p.add_frames(&test);
            p.sources
                .push(format!("{data_name} ({} frames)", train.len() + test.len()));
        }
        match (&a.nyu_test_labels, &a.bts_list) {
            (Some(t), Some(b)) => {
                let n = p.add_nyu_test_labels(t, b)?;
                println!("counted class presence in {n} NYUv2 test frames");
            }
            (None, None) => {}
            _ => bail!("--nyu-test-labels and --bts-list go together"),
        }
        if let Some(c) = &a.coca {
            let n = p.add_coca_bedrooms(c)?;
            println!("counted {n} COCA bedroom supports");
        }
        if p.sources.is_empty() {
            bail!(
                "no source for the priors: give --data, --nyu-test-labels with --bts-list, or --coca"
            );
        }
        save(
            ModelKind::Priors,
            &p.sources.join("; "),
            None,
            p,
            &out_for(ModelKind::Priors),
        )?;
    }
    Ok(())
}
