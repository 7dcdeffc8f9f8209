//! `support-graph annotation-curve`: the annotation loop's experiment (issue 19). A simulated
//! annotator fixes every wrong supporter, support type and class of frames of another
//! generator style; after every batch the models are retrained on the default-style
//! training data plus the annotated frames, and support accuracy is measured on held-out
//! frames of the other style. Frames are taken in the model's doubt order (least confident
//! first, [`support_graph::support::confidence`]) against a random order.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use support_graph::annotate::simulated::simulate_annotator;
use support_graph::annotate::training::authored_samples;
use support_graph::eval::SupportScore;
use support_graph::eval::support::ACCURACY_DEFINITION;
use support_graph::frame::Dataset;
use support_graph::learn::samples::{FrameSamples, load_samples};
use support_graph::learn::{TrainConfig, TrainedModels, is_held_out, train_all};
use support_graph::pipeline::{FrameOptions, PreparedFrame, RegionChoice, load_and_infer};
use support_graph::regions::ClassCondition;
use support_graph::support::doubt::{DoubtMeasure, FrameDoubt, doubt_order};
use support_graph::support::energy::FrameInference;
use support_graph::support::{Method, Models, SupportConfig};
use support_graph::util::parallel_map;

/// Simulate an annotator on frames of another style: support accuracy after retraining on
/// 0, 5, 10, 20 and 50 annotated frames, taken in doubt order and in random order.
///
/// Example: support-graph annotation-curve --plot screenshots/annotation-curve.png
#[derive(clap::Args, Debug)]
pub struct AnnotationCurveArgs {
    /// The default-style training data (the shipped models' generator and reading, on half
    /// as many frames, so that the ten retrainings stay quick).
    #[arg(long, default_value = "synth:7:400:derived=0.3")]
    pub train: PathBuf,
    /// Frames the annotator may annotate (another style).
    #[arg(long, default_value = "synth:8100:60:style=b")]
    pub pool: PathBuf,
    /// Held-out frames of the other style, never annotated.
    #[arg(long, default_value = "synth:8200:30:style=b")]
    pub test: PathBuf,
    /// Annotated frame counts to measure at (ascending; 0 is the default-style models).
    #[arg(long, value_delimiter = ',', default_value = "0,5,10,20,50")]
    pub steps: Vec<usize>,
    /// How a frame's doubt sums up its objects' confidences.
    #[arg(long, value_enum, default_value_t = DoubtMeasure::Lowest)]
    pub doubt: DoubtMeasure,
    /// Seed of the random order.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Keep the training data's samples here (read back on the next run).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Draw both curves here (PNG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write every figure here (JSON).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// One measured point of a curve.
#[derive(Clone, Debug, serde::Serialize)]
struct Point {
    annotated: usize,
    /// On the held-out frames of the other style.
    support_accuracy: f64,
    support_accuracy_with_type: f64,
    objects: usize,
    /// Corrections per held-out frame the models at this point would need (supporter,
    /// type, class).
    test_corrections_per_frame: [f64; 3],
    /// Corrections per frame the annotator made on the batch that led here (supporter,
    /// type, class), with the models of the point before.
    batch_corrections_per_frame: Option<[f64; 3]>,
    batch_frames: Vec<usize>,
    /// Seconds: preparing the batch's samples, fitting every model.
    batch_samples_seconds: f64,
    fit_seconds: f64,
}

fn models_of(t: TrainedModels) -> Result<Models> {
    match (t.support, t.classes, t.scenes, t.priors, t.colours) {
        (Some(s), Some(c), Some(sc), Some(p), Some(co)) => Ok(Models {
            support: s.model,
            classes: c.model,
            scenes: sc.model,
            priors: p.model,
            colours: co.model,
        }),
        _ => bail!("training left a model out"),
    }
}

/// Per region of a prepared frame: whether the inference needs a supporter, type or class
/// correction against the truth (regions with a true supporter only for the first two).
fn corrections(f: &PreparedFrame, inf: &FrameInference) -> [usize; 3] {
    let mut c = [0usize; 3];
    for (k, r) in f.regions.iter().enumerate() {
        let Some(ri) = inf.regions.get(k) else {
            continue;
        };
        let truth = f.supporters[k];
        if truth != support_graph::regions::truth::RegionSupporter::Unknown {
            if !ri.supporter.same_target(&truth) {
                c[0] += 1;
            } else if ri.supporter.support_type() != truth.support_type() {
                c[1] += 1;
            }
        }
        c[2] += usize::from(r.class != 0 && ri.class != r.class);
    }
    c
}

fn per_frame(sum: [usize; 3], frames: usize) -> [f64; 3] {
    let n = frames.max(1) as f64;
    [sum[0] as f64 / n, sum[1] as f64 / n, sum[2] as f64 / n]
}

fn open(p: &std::path::Path) -> Result<Box<dyn Dataset>> {
    support_graph::open_dataset(p).with_context(|| format!("opening {}", p.display()))
}

/// How every frame is inferred here: the full method, classes inferred, on label regions.
fn options() -> FrameOptions {
    FrameOptions {
        method: Method::Full,
        classes: ClassCondition::Inferred,
        regions: RegionChoice::Labels,
        truth_graph: false,
    }
}

/// Support accuracy and corrections per frame of `models` on the test frames.
fn evaluate(test: &dyn Dataset, models: &Models) -> Result<(SupportScore, [f64; 3])> {
    let cfg = SupportConfig::default();
    let results = parallel_map(test.len(), 0, |k| {
        load_and_infer(test, k, models, &cfg, options()).map(|run| {
            (
                run.score.unwrap_or_default(),
                corrections(&run.prepared, &run.inference),
            )
        })
    });
    let mut score = SupportScore::default();
    let mut sum = [0usize; 3];
    for r in results {
        let (s, c) = r.context("a test frame")?;
        score.add(s);
        for k in 0..3 {
            sum[k] += c[k];
        }
    }
    Ok((score, per_frame(sum, test.len())))
}

/// The order in which frames `remaining` of the pool are taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Order {
    Doubt,
    Random,
}

pub fn run(a: &AnnotationCurveArgs) -> Result<()> {
    let mut steps = a.steps.clone();
    steps.sort_unstable();
    steps.dedup();
    let train = open(&a.train)?;
    let pool = open(&a.pool)?;
    let test = open(&a.test)?;
    let mut inputs = support_graph::util::output::Inputs::new();
    for (path, d) in [(&a.train, &train), (&a.pool, &pool), (&a.test, &test)] {
        inputs.add_dataset(path, d.sources());
    }
    support_graph::util::output::distinct_outputs(
        [("--plot", &a.plot), ("--json", &a.json)]
            .into_iter()
            .filter_map(|(f, p)| p.as_deref().map(|p| (f, p))),
    )?;
    inputs.check_all(a.plot.iter().chain(&a.json).map(PathBuf::as_path))?;
    if let Some(cache) = &a.cache {
        super::output_folder("--cache", cache)?;
    }
    if steps.last().copied().unwrap_or(0) > pool.len() {
        bail!(
            "--steps goes to {} annotated frames, but the pool {} has {}",
            steps.last().copied().unwrap_or(0),
            a.pool.display(),
            pool.len()
        );
    }
    let t = Instant::now();
    let base = load_samples(
        train.as_ref(),
        &(0..train.len()).collect::<Vec<_>>(),
        a.cache.as_deref(),
        &|_| {},
    )
    .context("the training data's samples")?;
    errln!(
        "{}: {} frames' samples in {:.1} s",
        a.train.display(),
        base.len(),
        t.elapsed().as_secs_f64()
    );
    let cfg = TrainConfig::all(a.train.display().to_string());
    // Annotated frames are numbered after the training data's and never held out.
    let offset = 1_000_000;
    let fit = |annotated: &[FrameSamples]| -> Result<(Models, f64)> {
        let t = Instant::now();
        let mut all = base.clone();
        all.extend(annotated.iter().cloned());
        let m = train_all(&all, |i| i < offset && is_held_out(i), &cfg).context("training")?;
        Ok((models_of(m)?, t.elapsed().as_secs_f64()))
    };
    let (base_models, base_fit) = fit(&[])?;
    let (base_score, base_corr) = evaluate(test.as_ref(), &base_models)?;
    errln!(
        "0 annotated: support accuracy {:.3} (fit {base_fit:.1} s)",
        base_score.accuracy()
    );
    let start = Point {
        annotated: 0,
        support_accuracy: base_score.accuracy(),
        support_accuracy_with_type: base_score.accuracy_with_type(),
        objects: base_score.objects,
        test_corrections_per_frame: base_corr,
        batch_corrections_per_frame: None,
        batch_frames: Vec::new(),
        batch_samples_seconds: 0.0,
        fit_seconds: base_fit,
    };
    // A random order of the pool (Fisher-Yates).
    let mut random: Vec<usize> = (0..pool.len()).collect();
    let mut rng = support_graph::synth::rng::Rng::new(a.seed);
    for k in (1..random.len()).rev() {
        random.swap(k, rng.int(0, k));
    }
    let scfg = SupportConfig::default();
    let mut curves = Vec::new();
    for order in [Order::Doubt, Order::Random] {
        let mut points = vec![start.clone()];
        let mut models = base_models.clone();
        let mut annotated: Vec<FrameSamples> = Vec::new();
        let mut taken: Vec<usize> = Vec::new();
        for &step in steps.iter().filter(|&&s| s > 0) {
            let need = step - taken.len();
            let remaining: Vec<usize> = (0..pool.len()).filter(|i| !taken.contains(i)).collect();
            let batch: Vec<usize> = match order {
                Order::Random => random
                    .iter()
                    .copied()
                    .filter(|i| !taken.contains(i))
                    .take(need)
                    .collect(),
                Order::Doubt => {
                    let doubts = parallel_map(remaining.len(), 0, |k| {
                        load_and_infer(pool.as_ref(), remaining[k], &models, &scfg, options())
                            .map(|run| FrameDoubt::of(remaining[k], &run.inference))
                    });
                    let doubts: Vec<FrameDoubt> = doubts
                        .into_iter()
                        .collect::<Result<_, _>>()
                        .context("a pool frame")?;
                    doubt_order(&doubts, a.doubt)
                        .into_iter()
                        .take(need)
                        .collect()
                }
            };
            let t = Instant::now();
            let done = parallel_map(batch.len(), 0, |k| -> Result<(FrameSamples, [usize; 3])> {
                let run = load_and_infer(pool.as_ref(), batch[k], &models, &scfg, options())?;
                let (ann, stats) = simulate_annotator(&run.prepared, &run.inference)?;
                let mut s = authored_samples(run.prepared, &ann).map_err(anyhow::Error::msg)?;
                s.index = offset + batch[k];
                Ok((
                    s,
                    [
                        stats.supporter_corrections,
                        stats.type_corrections,
                        stats.class_corrections,
                    ],
                ))
            });
            let samples_seconds = t.elapsed().as_secs_f64();
            let mut sum = [0usize; 3];
            for r in done {
                let (s, c) = r.context("annotating a pool frame")?;
                annotated.push(s);
                for k in 0..3 {
                    sum[k] += c[k];
                }
            }
            taken.extend(&batch);
            let (m, fit_seconds) = fit(&annotated)?;
            models = m;
            let (score, corr) = evaluate(test.as_ref(), &models)?;
            errln!(
                "{order:?} order, {step} annotated: support accuracy {:.3} (batch {:?}; fit {fit_seconds:.1} s)",
                score.accuracy(),
                batch
            );
            points.push(Point {
                annotated: step,
                support_accuracy: score.accuracy(),
                support_accuracy_with_type: score.accuracy_with_type(),
                objects: score.objects,
                test_corrections_per_frame: corr,
                batch_corrections_per_frame: Some(per_frame(sum, batch.len())),
                batch_frames: batch,
                batch_samples_seconds: samples_seconds,
                fit_seconds,
            });
        }
        curves.push((order, points));
    }
    outln!(
        "support accuracy on {} ({} frames, classes inferred; {ACCURACY_DEFINITION}), models retrained on {} plus annotated frames of {}:",
        a.test.display(),
        test.len(),
        a.train.display(),
        a.pool.display()
    );
    outln!(
        "order   annotated  accuracy  with type  test corrections/frame (sup+type+class)  batch corrections/frame  fit s"
    );
    for (order, points) in &curves {
        for p in points {
            let tc = p.test_corrections_per_frame;
            let bc = p.batch_corrections_per_frame.map_or_else(
                || "-".to_owned(),
                |b| {
                    format!(
                        "{:.1} ({:.1}+{:.1}+{:.1})",
                        b[0] + b[1] + b[2],
                        b[0],
                        b[1],
                        b[2]
                    )
                },
            );
            outln!(
                "{:<7} {:>9}  {:>8.3}  {:>9.3}  {:>6.1} ({:.1}+{:.1}+{:.1})  {:>30}  {:>5.1}",
                format!("{order:?}").to_lowercase(),
                p.annotated,
                p.support_accuracy,
                p.support_accuracy_with_type,
                tc[0] + tc[1] + tc[2],
                tc[0],
                tc[1],
                tc[2],
                bc,
                p.fit_seconds
            );
        }
    }
    if let Some(path) = &a.plot {
        let series: Vec<(String, Vec<(f64, f64)>)> = curves
            .iter()
            .map(|(o, pts)| {
                (
                    match o {
                        Order::Doubt => format!("doubt order ({:?})", a.doubt).to_lowercase(),
                        Order::Random => "random order".to_owned(),
                    },
                    pts.iter()
                        .map(|p| (p.annotated as f64, p.support_accuracy))
                        .collect(),
                )
            })
            .collect();
        support_graph::eval::plots::curves(
            path,
            "Support accuracy on held-out style-b rooms",
            "annotated style-b frames",
            "support accuracy",
            &series,
        )
        .with_context(|| format!("writing {}", path.display()))?;
        outln!("wrote {}", path.display());
    }
    if let Some(path) = &a.json {
        let value = serde_json::json!({
            "train": a.train.display().to_string(),
            "pool": a.pool.display().to_string(),
            "test": a.test.display().to_string(),
            "doubt": a.doubt,
            "accuracy_definition": ACCURACY_DEFINITION,
            "doubt_order": curves[0].1,
            "random_order": curves[1].1,
        });
        let text = serde_json::to_string_pretty(&value)?;
        support_graph::util::write_atomic(path, text.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        outln!("wrote {}", path.display());
    }
    Ok(())
}
