//! `support-graph eval`: predicted graphs against ground-truth graphs, from folders.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use support_graph::eval::compare::{
    CompareConfig, Comparison, compare, ground_truth_problems, precision_recall_f1,
};
use support_graph::eval::measures::MEASURES_DEFINITION;
use support_graph::eval::support::ACCURACY_DEFINITION;
use support_graph::eval::{SupportScore, plots};
use support_graph::graph::{SceneGraph, file};
use support_graph::util::output::Inputs;

/// A CSV field: quoted (quotes doubled) when it holds a comma, quote or line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// Folder of predicted `*.graph.json`.
    #[arg(long)]
    pub pred: PathBuf,
    /// Folder of ground-truth `*.graph.json` (matched by the frame each file names).
    #[arg(long)]
    pub gt: PathBuf,
    /// Box IoU for matching vertices without a shared instance id.
    #[arg(long, default_value_t = 0.5)]
    pub iou: f64,
    /// The paper's corner rule: an object hung on a wall is right with any wall.
    #[arg(long)]
    pub either_wall: bool,
    /// The paper's rule: an object with no image neighbour is also right with a hidden supporter.
    #[arg(long)]
    pub lonely_hidden: bool,
    /// Write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write one CSV row per frame here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Draw PNG plots here: a histogram of each measure, support accuracy per class.
    #[arg(long)]
    pub plots: Option<PathBuf>,
}

/// Mean and (population) variance.
/// Mean and variance (0, 0 for no values).
pub(super) fn mean_var(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (0.0, 0.0);
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n)
}

/// A dataset's comparisons summed up.
#[derive(Default, serde::Serialize)]
struct Report {
    frames: usize,
    skipped: Vec<String>,
    support: SupportScore,
    type_confusion: [[usize; 2]; 2],
    per_class: BTreeMap<String, (usize, usize)>,
    per_scene: BTreeMap<String, SupportScore>,
    cheeger: (f64, f64),
    spectral: (f64, f64),
    naive: (f64, f64),
    edit_distance: (f64, f64),
    class_triplets: (f64, f64, f64),
    vertex_triplets: (f64, f64, f64),
    per_predicate_recall: BTreeMap<String, (usize, f64)>,
    /// The ground truth some predictions had in their input (an oracle), if any.
    oracle: Vec<String>,
}

fn summarise(items: &[(String, Comparison)], skipped: Vec<String>) -> Report {
    let mut r = Report {
        frames: items.len(),
        skipped,
        ..Report::default()
    };
    let (mut ch, mut sp, mut nv, mut ged) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut ct, mut vt) = ([0usize; 3], [0usize; 3]);
    let mut pp: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for (scene, c) in items {
        r.support.add(c.support);
        r.per_scene.entry(scene.clone()).or_default().add(c.support);
        for a in 0..2 {
            for b in 0..2 {
                r.type_confusion[a][b] += c.type_confusion[a][b];
            }
        }
        for (k, v) in &c.per_class {
            let e = r.per_class.entry(k.clone()).or_insert((0, 0));
            e.0 += v.0;
            e.1 += v.1;
        }
        ch.push(c.cheeger);
        sp.push(c.spectral);
        nv.push(c.naive);
        ged.push(c.edit_distance as f64);
        for k in 0..3 {
            ct[k] += c.class_triplets[k];
            vt[k] += c.vertex_triplets[k];
        }
        for (k, v) in &c.per_predicate {
            let e = pp.entry(k.clone()).or_insert((0, 0));
            e.0 += v.0;
            e.1 += v.1;
        }
    }
    r.cheeger = mean_var(&ch);
    r.spectral = mean_var(&sp);
    r.naive = mean_var(&nv);
    r.edit_distance = mean_var(&ged);
    r.class_triplets = precision_recall_f1(ct);
    r.vertex_triplets = precision_recall_f1(vt);
    r.per_predicate_recall = pp
        .into_iter()
        .map(|(k, (n, hit))| (k, (n, if n > 0 { hit as f64 / n as f64 } else { 0.0 })))
        .collect();
    r
}

fn print_report(r: &Report) -> anyhow::Result<()> {
    outln!("{} frames compared, {} skipped", r.frames, r.skipped.len());
    for s in &r.skipped {
        outln!("  skipped: {s}");
    }
    if r.support.objects == 0 {
        outln!("support accuracy n/a (no ground-truth objects; {ACCURACY_DEFINITION})");
    } else {
        outln!(
            "support accuracy {:.3}, with type {:.3} ({} objects; {ACCURACY_DEFINITION}){}",
            r.support.accuracy(),
            r.support.accuracy_with_type(),
            r.support.objects,
            if r.oracle.is_empty() {
                ""
            } else {
                ", an ORACLE (below)"
            }
        );
    }
    for o in &r.oracle {
        outln!("  oracle: predictions made with {o}");
    }
    outln!("support types of right supporters (rows truth, columns predicted):");
    outln!("          below  behind");
    outln!(
        "  below  {:>6}  {:>6}",
        r.type_confusion[0][0],
        r.type_confusion[0][1]
    );
    outln!(
        "  behind {:>6}  {:>6}",
        r.type_confusion[1][0],
        r.type_confusion[1][1]
    );
    outln!("measure     mean      variance   ({MEASURES_DEFINITION})");
    for (name, (m, v)) in [
        ("Cheeger", r.cheeger),
        ("Spectral", r.spectral),
        ("Naive", r.naive),
        ("edit dist", r.edit_distance),
    ] {
        outln!("{name:<10} {m:>8.4}  {v:>10.6}");
    }
    let (p, rc, f) = r.class_triplets;
    outln!("class triplets: precision {p:.3}, recall {rc:.3}, F1 {f:.3}");
    let (p, rc, f) = r.vertex_triplets;
    outln!("vertex-pair triplets: precision {p:.3}, recall {rc:.3}, F1 {f:.3}");
    for (k, (n, rec)) in &r.per_predicate_recall {
        outln!("  recall of {k:<22} {rec:.3} ({n})");
    }
    outln!("support accuracy per scene type:");
    for (k, s) in &r.per_scene {
        outln!("  {k:<12} {:.3} ({} objects)", s.accuracy(), s.objects);
    }
    outln!("support accuracy per class:");
    for (k, (n, right)) in &r.per_class {
        outln!("  {k:<16} {:.3} ({n})", *right as f64 / (*n).max(1) as f64);
    }
    Ok(())
}

/// The `*.graph.json` files of a folder, in file name order.
fn graph_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let p = e
            .with_context(|| format!("reading {}", dir.display()))?
            .path();
        if p.file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.ends_with(".graph.json"))
        {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

/// One folder's graphs by the frame each names (its `frame.name`; `NAME (frame INDEX)` for
/// a name that more than one file of either folder carries). Unreadable files are skipped
/// with the reason; two files naming the same frame are an error.
fn graphs_by_frame(
    files: Vec<(PathBuf, SceneGraph)>,
    repeated: &std::collections::BTreeSet<String>,
) -> Result<BTreeMap<String, (PathBuf, SceneGraph)>> {
    let mut out: BTreeMap<String, (PathBuf, SceneGraph)> = BTreeMap::new();
    for (p, g) in files {
        let key = if repeated.contains(&g.frame.name) {
            format!("{} (frame {})", g.frame.name, g.frame.index)
        } else {
            g.frame.name.clone()
        };
        if let Some((q, _)) = out.get(&key) {
            bail!(
                "{} and {} both hold the graph of frame {key:?}; keep one",
                q.display(),
                p.display()
            );
        }
        out.insert(key, (p, g));
    }
    Ok(out)
}

/// Loads every graph file of `dir`; the ones that do not load go to `skipped`.
fn load_graphs(dir: &Path, skipped: &mut Vec<String>) -> Result<Vec<(PathBuf, SceneGraph)>> {
    let mut out = Vec::new();
    for p in graph_files(dir)? {
        match file::load(&p) {
            Ok(g) => out.push((p, g)),
            Err(e) => skipped.push(e.to_string()),
        }
    }
    Ok(out)
}

/// Frame names that more than one file of a folder carries.
fn repeated_names<'a>(
    sides: impl IntoIterator<Item = &'a [(PathBuf, SceneGraph)]>,
) -> std::collections::BTreeSet<String> {
    let mut out = std::collections::BTreeSet::new();
    for side in sides {
        let mut seen = std::collections::BTreeSet::new();
        for (_, g) in side {
            if !seen.insert(g.frame.name.clone()) {
                out.insert(g.frame.name.clone());
            }
        }
    }
    out
}

pub fn eval(a: &EvalArgs) -> Result<()> {
    let cfg = CompareConfig {
        iou_threshold: a.iou,
        either_wall: a.either_wall,
        lonely_hidden: a.lonely_hidden,
    };
    if !(a.iou > 0.0 && a.iou <= 1.0) {
        bail!("--iou {}: the box IoU threshold must be in (0, 1]", a.iou);
    }
    if let (Ok(p), Ok(g)) = (std::fs::canonicalize(&a.pred), std::fs::canonicalize(&a.gt))
        && p == g
    {
        bail!(
            "--pred {} and --gt {} are one folder: the predictions would be scored against themselves",
            a.pred.display(),
            a.gt.display()
        );
    }
    let started = Instant::now();
    let mut skipped = Vec::new();
    let pred_files = load_graphs(&a.pred, &mut skipped)?;
    let gt_files = load_graphs(&a.gt, &mut skipped)?;
    if gt_files.is_empty() && skipped.is_empty() {
        bail!("{}: no *.graph.json files", a.gt.display());
    }
    let mut inputs = Inputs::new();
    // Every file of both folders, the unreadable ones too.
    inputs.add([&a.pred, &a.gt]);
    let repeated = repeated_names([pred_files.as_slice(), gt_files.as_slice()]);
    // Predictions made with ground truth in their input, among those scored: the report
    // says so.
    let mut oracles: std::collections::BTreeSet<String> = std::collections::BTreeSet::new();
    let pred = graphs_by_frame(pred_files, &repeated)?;
    let gt = graphs_by_frame(gt_files, &repeated)?;
    let mut items = Vec::new();
    let mut rows = String::from(
        "frame,objects,correct,correct_with_type,cheeger,spectral,naive,edit_distance\n",
    );
    for (name, (pp, pg)) in &pred {
        let Some((gp, gg)) = gt.get(name) else {
            skipped.push(format!("{name}: no ground truth ({})", pp.display()));
            continue;
        };
        // One name, two indices: the files may come from two listings of one dataset (a
        // `.mat` and its frames exported as folders), so they are compared by name, but
        // the user is told.
        if pg.frame.index != gg.frame.index {
            errln!(
                "warning: {name}: {} names frame index {}, the ground truth {} frame index {}; compared by name",
                pp.display(),
                pg.frame.index,
                gp.display(),
                gg.frame.index
            );
        }
        let problems = ground_truth_problems(gg);
        if !problems.is_empty() {
            skipped.push(format!(
                "{name}: {} is not usable ground truth: {}",
                gp.display(),
                problems.join("; ")
            ));
            continue;
        }
        if gg.provenance.inferred_by.is_some() && !gg.provenance.edited && !gg.provenance.verified {
            errln!(
                "warning: {name}: the ground truth {} is an inference nobody edited or verified",
                gp.display()
            );
        }
        let c = compare(pg, gg, &cfg);
        oracles.extend(pg.provenance.oracle.clone());
        let _ = writeln!(
            rows,
            "{},{},{},{},{},{},{},{}",
            csv_field(name),
            c.support.objects,
            c.support.correct,
            c.support.correct_with_type,
            c.cheeger,
            c.spectral,
            c.naive,
            c.edit_distance
        );
        items.push((gg.scene_type.clone(), c));
    }
    for (name, (gp, _)) in gt.iter().filter(|(n, _)| !pred.contains_key(*n)) {
        skipped.push(format!("{name}: no prediction ({})", gp.display()));
    }
    if items.is_empty() {
        for s in &skipped {
            errln!("  skipped: {s}");
        }
        bail!(
            "no frame compared: no frame has both a prediction in {} and usable ground truth in {} ({} skipped)",
            a.pred.display(),
            a.gt.display(),
            skipped.len()
        );
    }
    let mut r = summarise(&items, skipped);
    r.oracle = oracles.into_iter().collect();
    print_report(&r)?;
    outln!(
        "loaded and compared {} frame pairs in {:.3} s ({:.2} ms a frame, one thread)",
        items.len(),
        started.elapsed().as_secs_f64(),
        started.elapsed().as_secs_f64() * 1000.0 / items.len().max(1) as f64
    );
    if let Some(p) = &a.json {
        inputs.write(p, serde_json::to_string_pretty(&r)?.as_bytes())?;
    }
    if let Some(p) = &a.csv {
        inputs.write(p, rows.as_bytes())?;
    }
    if let Some(dir) = &a.plots {
        super::output_folder("--plots", dir)?;
        let col = |f: fn(&Comparison) -> f64| items.iter().map(|(_, c)| f(c)).collect::<Vec<f64>>();
        for (name, values) in [
            ("cheeger", col(|c| c.cheeger)),
            ("spectral", col(|c| c.spectral)),
            ("naive", col(|c| c.naive)),
            ("edit_distance", col(|c| c.edit_distance as f64)),
            ("support_accuracy", col(|c| c.support.accuracy())),
        ] {
            let path = dir.join(format!("{name}.png"));
            inputs.check(&path)?;
            plots::histogram(
                &path,
                &format!("{name} over {} frames", values.len()),
                &values,
                20,
            )?;
        }
        let per_class: Vec<(String, f64)> = r
            .per_class
            .iter()
            .map(|(k, (n, right))| (format!("{k} ({n})"), *right as f64 / (*n).max(1) as f64))
            .collect();
        let path = dir.join("accuracy_per_class.png");
        inputs.check(&path)?;
        plots::bars(&path, "support accuracy per class", &per_class)?;
        outln!("wrote plots to {}", dir.display());
    }
    Ok(())
}
