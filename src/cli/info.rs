//! `support-graph info` and `support-graph load`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use support_graph::frame::Dataset;
use support_graph::frame::classes::ClassList;
use support_graph::frame::matlab::{self, MatVersion};
use support_graph::open_dataset;

/// Summary of one frame.
#[derive(serde::Serialize)]
struct FrameSummary {
    index: usize,
    name: String,
    width: u32,
    height: u32,
    scene_type: Option<String>,
    missing_depth_share: f64,
    depth_range_m: Option<(f32, f32)>,
    labelled_share: Option<f64>,
    instances: Option<usize>,
    instances_derived: Option<bool>,
    classes: Vec<String>,
}

fn is_nyu_labeled(path: &Path) -> bool {
    matches!(matlab::detect_version(path), Ok(MatVersion::V73))
        && matlab::v73::MatFile73::open(path)
            .and_then(|f| f.variable_names())
            .is_ok_and(|v| v.iter().any(|n| n == "images"))
}

fn list_mat(path: &Path, json: bool) -> Result<()> {
    let vars: Vec<(String, matlab::MatValue)> = match matlab::detect_version(path)? {
        MatVersion::V5 => matlab::read_all(path)?,
        MatVersion::V73 => {
            // List what decodes; a variable of a kind this reader does not take (complex
            // numbers, objects) is shown as such instead of failing the whole listing.
            let file = matlab::v73::MatFile73::open(path)?;
            file.variable_names()?
                .into_iter()
                .map(|n| {
                    let v = file
                        .variable(&n)
                        .unwrap_or_else(|e| matlab::MatValue::Empty {
                            class: format!("unreadable: {e}"),
                        });
                    (n, v)
                })
                .collect()
        }
    };
    if json {
        let out: Vec<_> = vars
            .iter()
            .map(|(n, v)| serde_json::json!({"name": n, "class": v.class(), "size": v.dims()}))
            .collect();
        outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        outln!("{}: {} variables", path.display(), vars.len());
        for (name, v) in &vars {
            outln!("  {name:<24} {:<8} {:?}", v.class(), v.dims());
        }
    }
    Ok(())
}

/// Print what a dataset holds: frames, sizes, classes present, scene types, missing depth.
///
/// PATH is a NYUv2 labeled .mat file, the NYUv2 sample folder, a folder of frame folders or
/// one frame folder. Any other .mat file has its variables listed.
///
/// Example: support-graph info ../shared/nyuv2
#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// The dataset or .mat file.
    pub path: PathBuf,
    /// Only these frames (0-based positions, comma-separated); all by default.
    #[arg(long, value_delimiter = ',')]
    pub frames: Vec<usize>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Load one frame and report the time it took and the peak memory of this process.
///
/// Used by the loading benchmark; handy for checking a large file too.
///
/// Example: support-graph load nyu_depth_v2_labeled.mat --frame 0
#[derive(clap::Args, Debug)]
pub struct LoadArgs {
    pub path: PathBuf,
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
}

/// `support-graph info`.
pub fn info(a: &InfoArgs) -> Result<()> {
    run(&a.path, &a.frames, a.json)
        .with_context(|| format!("support-graph info {}", a.path.display()))
}

fn run(path: &Path, only: &[usize], json: bool) -> Result<()> {
    if path.is_file()
        && path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mat"))
        && !is_nyu_labeled(path)
    {
        return list_mat(path, json);
    }
    let dataset = open_dataset(path)?;
    let classes = ClassList::builtin();
    let indices = super::frame_list(only, dataset.len())?;
    let bar = super::common::progress_bar(indices.len(), "reading");
    if json || indices.len() < 10 {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let mut summaries = Vec::with_capacity(indices.len());
    for &i in &indices {
        let frame = dataset.load(i)?;
        let mut present = BTreeMap::new();
        let mut labelled = 0_usize;
        if let Some(l) = &frame.labels {
            for &v in &l.values {
                if v != 0 {
                    labelled += 1;
                    *present.entry(v).or_insert(0_usize) += 1;
                }
            }
        }
        let n = (frame.width() * frame.height()) as f64;
        summaries.push(FrameSummary {
            index: i,
            name: frame.source.name.clone(),
            width: frame.width(),
            height: frame.height(),
            scene_type: frame
                .scene_type
                .and_then(|s| classes.scene_types.get(s).cloned()),
            missing_depth_share: frame.depth.missing_share(),
            depth_range_m: frame.depth.range(),
            labelled_share: frame.labels.as_ref().map(|_| labelled as f64 / n),
            instances: frame
                .instances
                .as_ref()
                .map(|m| m.map.values.iter().copied().max().unwrap_or(0) as usize),
            instances_derived: frame.instances.as_ref().map(|m| m.derived),
            classes: present
                .keys()
                .map(|&c| classes.working_name(c).to_owned())
                .collect(),
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    if json {
        let out = serde_json::json!({
            "dataset": dataset.describe(),
            "frames": summaries,
        });
        outln!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    print_table(dataset.as_ref(), &summaries)?;
    Ok(())
}

fn print_table(dataset: &dyn Dataset, summaries: &[FrameSummary]) -> anyhow::Result<()> {
    outln!("{}: {} frames", dataset.describe(), dataset.len());
    outln!(
        "{:>5}  {:<12} {:>9}  {:<14} {:>8}  {:>11}  {:>9}  classes",
        "index",
        "name",
        "size",
        "scene type",
        "no depth",
        "depth (m)",
        "instances"
    );
    let mut all_classes = BTreeMap::new();
    let mut scene_counts = BTreeMap::new();
    for s in summaries {
        let range = s
            .depth_range_m
            .map_or_else(|| "-".to_owned(), |(lo, hi)| format!("{lo:.2}-{hi:.2}"));
        let inst = match (s.instances, s.instances_derived) {
            (Some(n), Some(true)) => format!("{n} (der.)"),
            (Some(n), _) => n.to_string(),
            _ => "-".into(),
        };
        outln!(
            "{:>5}  {:<12} {:>9}  {:<14} {:>7.1}%  {:>11}  {:>9}  {}",
            s.index,
            s.name,
            format!("{}x{}", s.width, s.height),
            s.scene_type.as_deref().unwrap_or("-"),
            100.0 * s.missing_depth_share,
            range,
            inst,
            s.classes.len()
        );
        for c in &s.classes {
            *all_classes.entry(c.clone()).or_insert(0_usize) += 1;
        }
        *scene_counts
            .entry(s.scene_type.clone().unwrap_or_else(|| "unknown".into()))
            .or_insert(0_usize) += 1;
    }
    let scenes: Vec<String> = scene_counts
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    outln!("scene types: {}", scenes.join(", "));
    let cls: Vec<String> = all_classes
        .iter()
        .map(|(k, v)| format!("{k} ({v})"))
        .collect();
    outln!("classes present (frames): {}", cls.join(", "));
    Ok(())
}

/// Peak resident memory of this process in KiB (Linux `VmHWM`), if known.
fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// `support-graph load`.
pub fn load(a: &LoadArgs) -> Result<()> {
    load_stats(&a.path, a.frame)
}

fn load_stats(path: &Path, frame: usize) -> Result<()> {
    let before = peak_rss_kib();
    let start = Instant::now();
    let dataset = open_dataset(path)?;
    let opened = start.elapsed();
    let f = dataset
        .load(frame)
        .with_context(|| format!("loading frame {frame} of {}", path.display()))?;
    let loaded = start.elapsed();
    let Some(peak) = peak_rss_kib() else {
        bail!("cannot read peak memory from /proc/self/status");
    };
    outln!(
        "{}",
        serde_json::json!({
            "frames": dataset.len(),
            "frame": frame,
            "width": f.width(),
            "height": f.height(),
            "open_ms": opened.as_secs_f64() * 1e3,
            "open_and_load_ms": loaded.as_secs_f64() * 1e3,
            "peak_rss_kib": peak,
            "peak_rss_before_kib": before,
        })
    );
    Ok(())
}
