//! `support-graph benchmark`: the paper's Tables 2 and 3 on a dataset with support ground
//! truth. On NYUv2 (`--data nyu_depth_v2_labeled.mat --support support_labels.mat --splits
//! splits.mat`) every learned part is trained on the train split and every method runs on the
//! test split; elsewhere the given (or shipped) models run on every frame. Per-frame results
//! are kept in `--out DIR/frames/`, so an interrupted run resumes where it stopped.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use support_graph::eval::compare::{CompareConfig, Comparison, compare};
use support_graph::eval::measures::MEASURES_DEFINITION;
use support_graph::eval::{SupportScore, plots};
use support_graph::frame::Dataset;
use support_graph::frame::support::read_splits;
use support_graph::graph::build::GraphConfig;
use support_graph::pipeline::{self, PreparedFrame, RegionChoice};
use support_graph::regions::ClassCondition;
use support_graph::regions::simulate::{PRESETS, SimulatedDetector};
use support_graph::support::{Method, Models, SupportConfig};

use super::common::load_models;
use super::eval::mean_var;

#[derive(clap::Args, Debug)]
pub struct BenchmarkArgs {
    /// A dataset with support ground truth: a NYUv2 labeled .mat (with its support labels),
    /// `synth:SEED:COUNT`, or folders with truth.json.
    #[arg(long)]
    pub data: PathBuf,
    /// NYUv2: Silberman et al.'s support_labels.mat (default: one beside the .mat file).
    #[arg(long)]
    pub support: Option<PathBuf>,
    /// NYUv2: splits.mat. Every learned part is trained on `trainNdxs` (the models are saved
    /// in `--out DIR/models/`) and every method runs on `testNdxs`. Without it the models of
    /// `--models` (default: the shipped ones) run on every frame.
    #[arg(long)]
    pub splits: Option<PathBuf>,
    /// Test these models instead of the shipped ones (or, with --splits, instead of training).
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Results: `models/`, `frames/` (one result per frame, reused when a run is resumed),
    /// `cache/train/` (the train split's training samples, read back when resumed),
    /// `benchmark.json`, `table2.csv`, `table3.csv`, `frames.csv` and `plots/`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Only the first N frames of each split (or of the dataset), for a quick look.
    #[arg(long)]
    pub limit: Option<usize>,
    /// Seed of the simulated detector for the detected-regions columns.
    #[arg(long, default_value_t = 1)]
    pub detector_seed: u64,
    /// Setting of the simulated detector for the detected-regions columns.
    #[arg(long, default_value = "default", value_parser = clap::builder::PossibleValuesParser::new(PRESETS))]
    pub detector: String,
    /// Test frames run in parallel on this many threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

const METHODS: [Method; 3] = [Method::Full, Method::Structure, Method::Nearest];
const METHOD_NAMES: [&str; 3] = [
    "this method (the paper's energy)",
    "Silberman-style (structure classes)",
    "nearest supporting surface",
];
/// Per-frame results of an older layout, or of older measures (2: Cheeger and Spectral on
/// each graph's own vertices, the tight LP; 3: the automatic regions' column), are computed
/// again, never misread; 4: each result carries a checksum of its contents).
const RESULT_VERSION: u32 = 4;
const STAGES: [&str; 7] = [
    "load",
    "geometry + label regions",
    "detection regions (SLIC)",
    "features + problem",
    "LP",
    "graph",
    "geometry + automatic regions",
];

/// One test frame's results: per method, ground-truth regions with classes inferred and
/// given, and detected regions.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct FrameResult {
    version: u32,
    /// What produced the result (models and detector); a resumed run reuses it only when
    /// this matches.
    key: String,
    name: String,
    index: usize,
    scene_type: String,
    inferred: [Comparison; 3],
    given: [Comparison; 3],
    detected: [Comparison; 3],
    /// The automatic class-agnostic segmentation (Table 2's "initial segmentation").
    automatic: [Comparison; 3],
    /// This method with classes inferred: whether the LP optimum was integral, and the
    /// rounded energy's gap above the LP bound.
    lp_integral: bool,
    lp_gap: f64,
    /// Milliseconds per stage ([`STAGES`]), classes inferred.
    times: [f64; 7],
    /// Support rows left out of this frame (they cannot be right for it).
    problems: Vec<String>,
    /// Why the frame's depth is not usable (none, or mostly beyond a sensor's range), if so:
    /// the frame is scored all the same, and counted in the tables' headers.
    #[serde(default)]
    depth_warning: Option<String>,
    /// A checksum of everything above (with this field empty), so that a result edited or
    /// copied by hand is noticed when a run resumes.
    #[serde(default)]
    check: String,
}

impl FrameResult {
    /// The checksum of the result's contents (FNV-1a over its JSON with `check` empty).
    fn checksum(&self) -> Result<String> {
        let text = serde_json::to_string(&Self {
            check: String::new(),
            ..self.clone()
        })?;
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in text.bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        Ok(format!("{h:016x}"))
    }

    /// Why the result cannot be frame `index` (named `name`) of this run, if it cannot: its
    /// frame, its checksum, or counts that cannot be (more right than objects, objects that
    /// differ between columns of one frame).
    fn mismatch(&self, index: usize, name: &str) -> Option<String> {
        if self.index != index || self.name != name {
            return Some(format!(
                "it is the result of frame {} ({:?}), not of frame {index} ({name:?})",
                self.index, self.name
            ));
        }
        if self.checksum().ok().as_deref() != Some(self.check.as_str()) {
            return Some("its checksum does not match its contents (edited?)".into());
        }
        let objects = self.inferred[0].support.objects;
        let all = [&self.inferred, &self.given, &self.detected, &self.automatic];
        for c in all.into_iter().flatten() {
            let s = c.support;
            if s.objects != objects || s.correct > s.objects || s.correct_with_type > s.correct {
                return Some(format!(
                    "its counts cannot be right ({} objects, {} right, {} right with type; \
                     {objects} objects in its first column)",
                    s.objects, s.correct, s.correct_with_type
                ));
            }
            if ![c.cheeger, c.spectral, c.naive]
                .iter()
                .all(|v| v.is_finite())
            {
                return Some("its graph measures are not finite".into());
            }
        }
        None
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1000.0
}

/// A short fingerprint of the models, so that results of other models are never reused.
fn fingerprint(models: &Models, detector: &SimulatedDetector) -> Result<String> {
    // FNV-1a over the models' JSON.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for text in [
        serde_json::to_string(&models.support)?,
        serde_json::to_string(&models.classes)?,
        serde_json::to_string(&models.scenes)?,
        serde_json::to_string(&models.priors)?,
        serde_json::to_string(&models.colours)?,
    ] {
        for b in text.bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    Ok(format!(
        "models {h:016x}, detector {}",
        serde_json::to_string(detector)?
    ))
}

/// Runs every method on one test frame.
fn run_frame(
    dataset: &dyn Dataset,
    index: usize,
    models: &Models,
    key: &str,
    detector: &SimulatedDetector,
) -> Result<Option<FrameResult>> {
    let scfg = SupportConfig::default();
    let gcfg = GraphConfig::default();
    let ccfg = CompareConfig::default();
    let t = Instant::now();
    let (frame, annotation) = dataset.load_annotated(index)?;
    let load = ms(t);
    let Some(annotation) = annotation else {
        return Ok(None);
    };
    let depth_warning = frame.depth_warning();
    let t = Instant::now();
    let mut f = PreparedFrame::prepare(index, frame, Some(&annotation));
    let prep = ms(t);
    let truth = pipeline::truth_graph(&f, &gcfg);
    let mut result = FrameResult {
        version: RESULT_VERSION,
        key: key.to_owned(),
        // The listing's name, which a resumed run checks the stored result against.
        name: dataset
            .frames()
            .get(index)
            .map_or_else(|| f.frame.source.name.clone(), |i| i.name.clone()),
        index,
        scene_type: truth.scene_type.clone(),
        inferred: Default::default(),
        given: Default::default(),
        detected: Default::default(),
        automatic: Default::default(),
        lp_integral: false,
        lp_gap: 0.0,
        times: [load, prep, 0.0, 0.0, 0.0, 0.0, 0.0],
        problems: annotation.problems.clone(),
        depth_warning,
        check: String::new(),
    };
    // Every condition takes the frame through the pipeline's one step, `infer_and_graph`;
    // the frame is prepared once and its regions replaced condition by condition.
    let labels = pipeline::use_regions(&mut f, RegionChoice::Labels)?;
    for condition in [ClassCondition::Inferred, ClassCondition::Given] {
        for (k, m) in METHODS.iter().enumerate() {
            let run = pipeline::infer_and_graph(&f, models, &scfg, *m, condition, &labels);
            let (inf, c) = (&run.inference, compare(&run.graph, &truth, &ccfg));
            if condition == ClassCondition::Inferred {
                if *m == Method::Full {
                    result.times[3] = inf.build_ms;
                    result.times[4] = inf.solve_ms;
                    result.times[5] = run.graph_ms;
                    result.lp_integral =
                        inf.optimality == support_graph::support::lp::Optimality::Integral;
                    result.lp_gap = (inf.energy - inf.lp_bound).max(0.0);
                }
                result.inferred[k] = c;
            } else {
                result.given[k] = c;
            }
        }
    }
    let t = Instant::now();
    let dets = detector.detect(&f.frame);
    // Detected regions keep their classifier's scores under either condition.
    let detected = pipeline::use_regions(&mut f, RegionChoice::detections(dets))?;
    result.times[2] = ms(t);
    for (k, m) in METHODS.iter().enumerate() {
        let run =
            pipeline::infer_and_graph(&f, models, &scfg, *m, ClassCondition::Inferred, &detected);
        result.detected[k] = compare(&run.graph, &truth, &ccfg);
    }
    // The initial segmentation: the frame as if it had no labels.
    let t = Instant::now();
    let automatic = pipeline::use_regions(&mut f, RegionChoice::automatic())?;
    result.times[6] = ms(t);
    for (k, m) in METHODS.iter().enumerate() {
        let run =
            pipeline::infer_and_graph(&f, models, &scfg, *m, ClassCondition::Inferred, &automatic);
        result.automatic[k] = compare(&run.graph, &truth, &ccfg);
    }
    result.check = result.checksum()?;
    Ok(Some(result))
}

/// What `frames/` holds for a frame.
enum Stored {
    /// A result of this run for this frame, checked.
    Reused(Box<FrameResult>),
    /// No result, or one of another build, dataset, models or detector: computed, quietly.
    Absent,
    /// A file that claims to be this run's result but is not this frame's, or not whole:
    /// computed again, with this warning.
    Rejected(String),
}

/// The stored result at `path` for frame `index` (named `name`), checked against the frame.
fn stored(path: &Path, key: &str, index: usize, name: &str) -> Stored {
    let Ok(text) = support_graph::util::output::read_regular_string(path) else {
        return Stored::Absent;
    };
    let head: Option<(u64, String)> = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| {
            Some((
                v.get("version")?.as_u64()?,
                v.get("key")?.as_str()?.to_owned(),
            ))
        });
    match head {
        Some((v, k)) if v == u64::from(RESULT_VERSION) && k == key => {}
        _ => return Stored::Absent,
    }
    let r: FrameResult = match serde_json::from_str(&text) {
        Ok(r) => r,
        Err(e) => return Stored::Rejected(format!("{}: not a whole result ({e})", path.display())),
    };
    match r.mismatch(index, name) {
        None => Stored::Reused(Box::new(r)),
        Some(why) => Stored::Rejected(format!("{}: {why}", path.display())),
    }
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Table 2's four region conditions.
const CONDITIONS: [&str; 4] = [
    "ground-truth regions, classes inferred",
    "ground-truth regions, classes given (oracle)",
    "detected regions (simulated detector: oracle-derived)",
    "automatic regions (initial segmentation)",
];

fn column(f: &FrameResult, c: usize) -> &[Comparison; 3] {
    match c {
        0 => &f.inferred,
        1 => &f.given,
        2 => &f.detected,
        _ => &f.automatic,
    }
}

/// Table 2: per method and condition, the support score summed over frames.
fn table2(frames: &[FrameResult]) -> [[SupportScore; 3]; 4] {
    let mut t = [[SupportScore::default(); 3]; 4];
    for f in frames {
        for (c, row) in t.iter_mut().enumerate() {
            for (m, s) in row.iter_mut().enumerate() {
                s.add(column(f, c)[m].support);
            }
        }
    }
    t
}

/// Table 3: this method's graph measures, mean and variance, per condition.
fn table3(frames: &[FrameResult]) -> [[(f64, f64); 3]; 4] {
    let mut t = [[(0.0, 0.0); 3]; 4];
    for (c, row) in t.iter_mut().enumerate() {
        let col = |sel: fn(&Comparison) -> f64| {
            mean_var(
                &frames
                    .iter()
                    .map(|f| sel(&column(f, c)[0]))
                    .collect::<Vec<_>>(),
            )
        };
        *row = [col(|x| x.cheeger), col(|x| x.spectral), col(|x| x.naive)];
    }
    t
}

#[derive(Serialize)]
struct Summary<'a> {
    dataset: String,
    models: String,
    trained_on: Option<String>,
    test_frames: usize,
    skipped_without_annotation: usize,
    frames_with_left_out_rows: usize,
    /// Frames scored although their depth is not usable (none, or beyond a sensor's range).
    frames_without_usable_depth: usize,
    accuracy_counts: &'static str,
    conditions: [&'static str; 4],
    methods: [&'static str; 3],
    /// [condition][method].
    table2: [[SupportScore; 3]; 4],
    /// [condition][Cheeger, Spectral, Naive] as (mean, variance).
    table3: [[(f64, f64); 3]; 4],
    lp_integral: usize,
    lp_gap_mean: f64,
    paper: &'a serde_json::Value,
}

pub fn benchmark(a: &BenchmarkArgs) -> Result<()> {
    let dataset = support_graph::open_dataset_with_support(&a.data, a.support.as_deref())
        .with_context(|| format!("opening {}", a.data.display()))?;
    let limit = |v: Vec<usize>| -> Vec<usize> {
        match a.limit {
            Some(n) => v.into_iter().take(n).collect(),
            None => v,
        }
    };
    let (train, test) = match &a.splits {
        Some(p) => {
            let s = read_splits(p, dataset.len())?;
            (Some(limit(s.train)), limit(s.test))
        }
        None => (None, limit((0..dataset.len()).collect())),
    };
    if let Some(out) = &a.out {
        super::output_folder("--out", out)?;
        let frames = out.join("frames");
        support_graph::util::create_dir_below(&frames)
            .with_context(|| format!("creating {}", frames.display()))?;
    }
    let (models, models_name, trained_on) = match (&train, &a.models) {
        (_, Some(dir)) => (load_models(Some(dir))?, dir.display().to_string(), None),
        (None, None) => (load_models(None)?, "shipped (assets/)".to_owned(), None),
        (Some(train), None) => {
            let Some(out) = &a.out else {
                bail!("--splits trains models on the train split: give --out DIR to keep them");
            };
            let dir = out.join("models");
            let trained = train_split(
                dataset.as_ref(),
                &a.data,
                train,
                &dir,
                &out.join("cache").join("train"),
            )?;
            (
                load_models(Some(&dir))?,
                dir.display().to_string(),
                Some(trained),
            )
        }
    };
    let detector = SimulatedDetector {
        seed: a.detector_seed,
        ..SimulatedDetector::preset(&a.detector).unwrap_or_default()
    };
    // Stored results are taken only for this dataset as it is now, these models and this
    // detector.
    let key = format!(
        "dataset {}, {}",
        support_graph::frame::dataset::fingerprint(dataset.as_ref()),
        fingerprint(&models, &detector)?
    );
    // One plain, unique file name per test frame (frame names come from data).
    let mut stems = support_graph::util::names::UniqueStems::new();
    let frame_paths: Vec<Option<PathBuf>> = test
        .iter()
        .map(|&k| {
            let name = dataset.frames().get(k).map_or("", |f| f.name.as_str());
            let (stem, _) = stems.claim(name);
            a.out
                .as_ref()
                .map(|o| o.join("frames").join(format!("{stem}.json")))
        })
        .collect();
    let progress = super::common::progress_bar(test.len(), "testing");
    let reused = std::sync::atomic::AtomicUsize::new(0);
    let rejected = std::sync::Mutex::new(Vec::new());
    let threads = super::thread_count(a.threads);
    let started = Instant::now();
    let results = support_graph::util::parallel_map(test.len(), threads, |k| {
        let index = test[k];
        let path = frame_paths[k].clone();
        let name = dataset.frames().get(index).map_or("", |f| f.name.as_str());
        match path.as_deref().map(|p| stored(p, &key, index, name)) {
            Some(Stored::Reused(r)) => {
                reused.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                progress.inc(1);
                return Ok(Some(*r));
            }
            Some(Stored::Rejected(why)) => rejected
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .push((k, why)),
            Some(Stored::Absent) | None => {}
        }
        let r =
            run_frame(dataset.as_ref(), index, &models, &key, &detector).with_context(|| {
                format!(
                    "frame {index} of {} (0-based, as --frames counts; {} in splits.mat)",
                    a.data.display(),
                    index + 1
                )
            })?;
        if let (Some(r), Some(p)) = (&r, &path) {
            support_graph::util::write_atomic(p, serde_json::to_string(r)?.as_bytes())
                .with_context(|| format!("writing {}", p.display()))?;
        }
        progress.inc(1);
        Ok::<_, anyhow::Error>(r)
    });
    let seconds = started.elapsed().as_secs_f64();
    progress.finish_and_clear();
    let mut rejected = rejected
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    rejected.sort();
    for (_, why) in &rejected {
        errln!("warning: {why}; computed again");
    }
    let mut frames = Vec::new();
    let mut skipped = 0;
    for r in results {
        match r? {
            Some(x) => frames.push(x),
            None => skipped += 1,
        }
    }
    if frames.is_empty() {
        bail!(
            "{}: none of the {} test frames has support ground truth",
            a.data.display(),
            test.len()
        );
    }
    let with_problems: Vec<&FrameResult> =
        frames.iter().filter(|f| !f.problems.is_empty()).collect();
    // Support labels of another file, or shuffled against the frames, fail the checks on
    // most frames: refuse to score them.
    if with_problems.len() * 4 > frames.len() {
        let mut m = String::new();
        for f in with_problems.iter().take(5) {
            let _ = writeln!(m, "  {}: {}", f.name, f.problems.join("; "));
        }
        bail!(
            "the support labels do not fit the frames: {} of {} frames have rows that cannot \
             be right (are the support labels for this file, in its frame order?)\n{m}",
            with_problems.len(),
            frames.len()
        );
    }
    let n_reused = reused.load(std::sync::atomic::Ordering::Relaxed);
    outln!(
        "{}: {} test frames with support ground truth ({skipped} without, skipped; {n_reused} \
         results reused from an earlier run)",
        dataset.describe(),
        frames.len()
    );
    outln!("models: {models_name}");
    outln!(
        "detected regions: the simulated detector, setting {} (seed {}; floor and walls from \
         geometry unless boxed)",
        a.detector,
        a.detector_seed
    );
    for f in &with_problems {
        for p in &f.problems {
            outln!("  warning: {}: support row left out: {p}", f.name);
        }
    }
    let bad_depth: Vec<&str> = frames
        .iter()
        .filter_map(|f| f.depth_warning.as_deref())
        .collect();
    for w in bad_depth.iter().take(5) {
        errln!("warning: {w}");
    }
    if bad_depth.len() > 5 {
        errln!(
            "warning: {} more frames without usable depth (frames.csv marks them)",
            bad_depth.len() - 5
        );
    }
    let t2 = table2(&frames);
    let t3 = table3(&frames);
    print_tables(&frames, &t2, &t3, threads)?;
    outln!(
        "{}",
        super::throughput_line(
            test.len() - n_reused,
            seconds,
            threads.min((test.len() - n_reused).max(1)),
            "computed (each loaded, then inferred by three methods under four region conditions)"
        )
    );
    if let Some(out) = &a.out {
        write_outputs(
            out,
            &frames,
            &t2,
            &t3,
            &Summary {
                dataset: dataset.describe(),
                models: models_name,
                trained_on,
                test_frames: frames.len(),
                skipped_without_annotation: skipped,
                frames_with_left_out_rows: with_problems.len(),
                frames_without_usable_depth: bad_depth.len(),
                accuracy_counts: "ground-truth objects with a supporter (floor, walls and \
                                  ceilings not counted); detected and automatic regions matched \
                                  by box IoU >= 0.5, unmatched objects wrong",
                conditions: CONDITIONS,
                methods: METHOD_NAMES,
                table2: t2,
                table3: t3,
                lp_integral: frames.iter().filter(|f| f.lp_integral).count(),
                lp_gap_mean: frames.iter().map(|f| f.lp_gap).sum::<f64>() / frames.len() as f64,
                paper: &paper_figures(),
            },
        )?;
        outln!("wrote {}", out.display());
    }
    Ok(())
}

/// The paper's Table 2 and 3 (NYUv2), for printing beside ours.
fn paper_figures() -> serde_json::Value {
    serde_json::json!({
        "table2": {
            "columns": ["ground truth", "initial segmentation", "object segmentation"],
            "liao_2017": {"no_type": [0.884, null, 0.657], "type": [0.821, null, 0.615]},
            "silberman_2012": {"no_type": [0.759, 0.541, 0.551], "type": [0.726, 0.535, 0.549]},
            "xue_2015": {"no_type": [0.774, 0.562, 0.586], "type": [0.745, 0.553, 0.560]}
        },
        "table3": {"mean": [0.19, 0.20, 0.41], "variance": [0.16, 0.07, 0.15]}
    })
}

fn print_tables(
    frames: &[FrameResult],
    t2: &[[SupportScore; 3]; 4],
    t3: &[[(f64, f64); 3]; 4],
    threads: usize,
) -> Result<()> {
    let bad_depth = frames.iter().filter(|f| f.depth_warning.is_some()).count();
    let depth_note = if bad_depth == 0 {
        String::new()
    } else {
        format!(
            "; {bad_depth} of {} frames without usable depth, scored all the same",
            frames.len()
        )
    };
    outln!();
    outln!(
        "Table 2: support accuracy over {} ground-truth objects (floor, walls and ceilings not \
         counted), without / with support type{depth_note}",
        t2[0][0].objects
    );
    outln!(
        "{:<38} {:>17} {:>17} {:>17} {:>17}",
        "",
        "GT regions,",
        "GT regions,",
        "detected regions",
        "automatic regions"
    );
    outln!(
        "{:<38} {:>17} {:>17} {:>17} {:>17}",
        "method",
        "classes inferred",
        "classes (oracle)",
        "(sim.: oracle)",
        "(initial seg.)"
    );
    for (m, name) in METHOD_NAMES.iter().enumerate() {
        let mut line = format!("{name:<38}");
        for c in t2 {
            let _ = write!(
                line,
                " {:>8.3} {:>8.3}",
                c[m].accuracy(),
                c[m].accuracy_with_type()
            );
        }
        outln!("{line}");
    }
    outln!(
        "{:<38} {:>8.3} {:>8.3} {:>17} {:>8.3} {:>8.3} {:>17}",
        "paper, NYUv2 (object seg. for detected)",
        0.884,
        0.821,
        "",
        0.657,
        0.615,
        "-"
    );
    outln!(
        "{:<38} {:>8.3} {:>8.3} {:>17} {:>8.3} {:>8.3} {:>8.3} {:>8.3}",
        "Silberman et al. 2012, NYUv2",
        0.759,
        0.726,
        "",
        0.551,
        0.549,
        0.541,
        0.535
    );
    outln!(
        "{:<38} {:>8.3} {:>8.3} {:>17} {:>8.3} {:>8.3} {:>8.3} {:>8.3}",
        "Xue et al. 2015, NYUv2",
        0.774,
        0.745,
        "",
        0.586,
        0.560,
        0.562,
        0.553
    );
    let integral = frames.iter().filter(|f| f.lp_integral).count();
    let gap = frames.iter().map(|f| f.lp_gap).sum::<f64>() / frames.len().max(1) as f64;
    outln!(
        "LP optimum integral in {integral} of {} frames with classes inferred (mean rounding \
         gap above the bound {gap:.4})",
        frames.len()
    );
    outln!();
    outln!(
        "Table 3: graph measures of this method's graphs, mean (variance); {MEASURES_DEFINITION}{depth_note}"
    );
    outln!(
        "{:<54} {:>17} {:>17} {:>17}",
        "regions",
        "Cheeger",
        "Spectral",
        "Naive"
    );
    for (c, row) in t3.iter().enumerate() {
        outln!(
            "{:<54} {:>8.4} ({:.4}) {:>8.4} ({:.4}) {:>8.4} ({:.4})",
            CONDITIONS[c],
            row[0].0,
            row[0].1,
            row[1].0,
            row[1].1,
            row[2].0,
            row[2].1
        );
    }
    outln!(
        "{:<54} {:>8.4} ({:.4}) {:>8.4} ({:.4}) {:>8.4} ({:.4})",
        "paper, NYUv2",
        0.19,
        0.16,
        0.20,
        0.07,
        0.41,
        0.15
    );
    outln!();
    outln!(
        "time per frame, ms (median, 95th percentile; {threads} thread{} over frames; the label-regions frame line adds up geometry + label regions, features + problem, LP and graph frame by frame)",
        if threads == 1 { "" } else { "s" }
    );
    for (s, name) in STAGES.iter().enumerate() {
        let mut v: Vec<f64> = frames.iter().map(|f| f.times[s]).collect();
        outln!(
            "  {name:<26} {:>8.1} {:>8.1}",
            percentile(&mut v, 0.5),
            percentile(&mut v, 0.95)
        );
    }
    // A frame with label regions, whole: its geometry and regions, features and problem, LP
    // and graph added up frame by frame (so its percentiles are of frames, not of stages).
    let mut whole: Vec<f64> = frames
        .iter()
        .map(|f| f.times[1] + f.times[3] + f.times[4] + f.times[5])
        .collect();
    outln!(
        "  {:<26} {:>8.1} {:>8.1}",
        "label-regions frame",
        percentile(&mut whole, 0.5),
        percentile(&mut whole, 0.95)
    );
    Ok(())
}

fn write_outputs(
    out: &Path,
    frames: &[FrameResult],
    t2: &[[SupportScore; 3]; 4],
    t3: &[[(f64, f64); 3]; 4],
    summary: &Summary<'_>,
) -> Result<()> {
    let write = |name: &str, text: &str| -> Result<()> {
        let p = out.join(name);
        support_graph::util::write_atomic(&p, text.as_bytes())
            .with_context(|| format!("writing {}", p.display()))
    };
    write("benchmark.json", &serde_json::to_string_pretty(summary)?)?;
    let mut csv = String::from(
        "method,condition,objects,correct,correct_with_type,accuracy,accuracy_with_type\n",
    );
    for (m, name) in METHOD_NAMES.iter().enumerate() {
        for (c, cond) in CONDITIONS.iter().enumerate() {
            let s = t2[c][m];
            let _ = writeln!(
                csv,
                "\"{name}\",\"{cond}\",{},{},{},{:.6},{:.6}",
                s.objects,
                s.correct,
                s.correct_with_type,
                s.accuracy(),
                s.accuracy_with_type()
            );
        }
    }
    write("table2.csv", &csv)?;
    let mut csv = String::from(
        "condition,cheeger_mean,cheeger_variance,spectral_mean,spectral_variance,naive_mean,naive_variance\n",
    );
    for (c, row) in t3.iter().enumerate() {
        let _ = writeln!(
            csv,
            "\"{}\",{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
            CONDITIONS[c], row[0].0, row[0].1, row[1].0, row[1].1, row[2].0, row[2].1
        );
    }
    write("table3.csv", &csv)?;
    let mut csv = String::from(
        "frame,index,scene_type,objects,correct_inferred,correct_with_type_inferred,correct_given,correct_with_type_given,correct_detected,correct_with_type_detected,correct_automatic,correct_with_type_automatic,cheeger,spectral,naive,lp_integral,usable_depth\n",
    );
    for f in frames {
        let (i, g, d, u) = (
            f.inferred[0].support,
            f.given[0].support,
            f.detected[0].support,
            f.automatic[0].support,
        );
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{:.6},{:.6},{:.6},{},{}",
            f.name,
            f.index,
            f.scene_type,
            i.objects,
            i.correct,
            i.correct_with_type,
            g.correct,
            g.correct_with_type,
            d.correct,
            d.correct_with_type,
            u.correct,
            u.correct_with_type,
            f.inferred[0].cheeger,
            f.inferred[0].spectral,
            f.inferred[0].naive,
            f.lp_integral,
            f.depth_warning.is_none()
        );
    }
    write("frames.csv", &csv)?;
    let dir = out.join("plots");
    support_graph::util::create_dir_below(&dir)
        .with_context(|| format!("creating {}", dir.display()))?;
    let col = |sel: fn(&Comparison) -> f64| {
        frames
            .iter()
            .map(|f| sel(&f.inferred[0]))
            .collect::<Vec<_>>()
    };
    for (name, values) in [
        ("cheeger", col(|c| c.cheeger)),
        ("spectral", col(|c| c.spectral)),
        ("naive", col(|c| c.naive)),
        ("support_accuracy", col(|c| c.support.accuracy())),
    ] {
        let path = dir.join(format!("{name}.png"));
        plots::histogram(
            &path,
            &format!("{name}, classes inferred, {} test frames", values.len()),
            &values,
            20,
        )
        .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// Why the train split gives little to learn from, where its support rows were refused (a
/// type-3 row, rows of another frame): the first frames with refused rows, or nothing.
fn refused_rows(dataset: &dyn Dataset, train: &[usize]) -> String {
    let mut why = String::new();
    let mut frames = 0;
    for &i in train {
        if let Ok((_, Some(a))) = dataset.load_annotated(i)
            && !a.problems.is_empty()
        {
            frames += 1;
            if frames <= 3 {
                let _ = write!(why, "\n  frame {i}: {}", a.problems.join("; "));
            }
        }
    }
    if frames == 0 {
        String::new()
    } else {
        format!(
            " (support rows of {frames} of its {} frames are refused{why})",
            train.len()
        )
    }
}

/// Trains every learned part on the train split's frames that have support ground truth
/// (every fifth of them held out for the figures each model records) and saves the five
/// models in `dir`; returns what they were trained on. Frames are read one at a time and
/// turned into training samples, cached in `cache` so that a resumed run reads them back.
fn train_split(
    dataset: &dyn Dataset,
    data: &Path,
    train: &[usize],
    dir: &Path,
    cache: &Path,
) -> Result<String> {
    use support_graph::learn::training::{TrainConfig, train_all};
    use support_graph::learn::{ModelFile, ModelKind, is_held_out, samples::load_samples};
    support_graph::util::create_dir_below(dir)
        .with_context(|| format!("creating {}", dir.display()))?;
    support_graph::util::create_dir_below(cache)
        .with_context(|| format!("creating {}", cache.display()))?;
    let progress = super::common::progress_bar(train.len(), "preparing the train split");
    let samples = load_samples(
        dataset,
        train,
        Some(cache),
        &super::common::on_progress(&progress),
    )?;
    progress.finish_and_clear();
    let annotated: Vec<_> = samples
        .into_iter()
        .filter(support_graph::learn::samples::FrameSamples::has_support_annotation)
        .collect();
    if annotated.is_empty() {
        bail!(
            "{}: no frame of the train split has support ground truth{}",
            data.display(),
            refused_rows(dataset, train)
        );
    }
    // Every fifth annotated frame of the split is held out for the models' own figures.
    let held: std::collections::BTreeSet<usize> = annotated
        .iter()
        .enumerate()
        .filter(|(k, _)| is_held_out(*k))
        .map(|(_, s)| s.index)
        .collect();
    let trained_on = format!(
        "{}, train split: {} frames with support ground truth ({} of them held out)",
        data.display(),
        annotated.len(),
        held.len()
    );
    // NYUv2 names no colours: without any, the shipped colour model is kept.
    let has_colours = annotated
        .iter()
        .any(|s| s.regions.iter().any(|r| r.colour.is_some()));
    let mut cfg = TrainConfig::all(trained_on.clone());
    if !has_colours {
        cfg.kinds.retain(|k| *k != ModelKind::Colours);
    }
    let step = super::common::progress_bar(1, "training");
    let models = train_all(&annotated, |i| held.contains(&i), &cfg).with_context(|| {
        format!(
            "training on the train split{}",
            refused_rows(dataset, train)
        )
    })?;
    step.finish_and_clear();
    models
        .save_all(dir)
        .with_context(|| format!("saving the models in {}", dir.display()))?;
    if !has_colours {
        let shipped = Models::shipped().context("loading the shipped colour model")?;
        ModelFile::new(
            ModelKind::Colours,
            "the shipped colour model (the train split names no colours)".to_owned(),
            None,
            shipped.colours,
        )
        .save(&dir.join(ModelKind::Colours.asset_file()))
        .with_context(|| format!("saving the colour model in {}", dir.display()))?;
        errln!("no colour names in the train split: the shipped colour model is kept");
    }
    Ok(trained_on)
}
