//! `support-graph graph` (one frame's scene graph and its exports) and `support-graph export`
//! (every frame's graph in one bundle).

use std::path::PathBuf;

use anyhow::{Context, Result};
use support_graph::graph::build::GraphConfig;
use support_graph::graph::{SceneGraph, export, file, validate};
use support_graph::pipeline::{self, PreparedFrame};
use support_graph::regions::ClassCondition;
use support_graph::support::{Method, Models, SupportConfig};
use support_graph::util::output::Inputs;

use super::common::load_models;

#[derive(clap::Args, Debug)]
pub struct GraphArgs {
    /// A frame folder or any dataset.
    pub path: PathBuf,
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// The ground-truth graph (from the frame's annotation) instead of the inferred one.
    #[arg(long)]
    pub truth: bool,
    #[arg(long, value_enum, default_value_t = Method::Full)]
    pub method: Method,
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Label regions' classes inferred (the paper's protocol) or given (an oracle).
    #[arg(long, value_enum, default_value_t = ClassCondition::Inferred)]
    pub classes: ClassCondition,
    /// NYUv2: Silberman et al.'s support_labels.mat (default: one beside the .mat file).
    #[arg(long)]
    pub support: Option<PathBuf>,
    /// Write the graph (`*.graph.json`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write Graphviz DOT.
    #[arg(long)]
    pub dot: Option<PathBuf>,
    /// Write the adjacency matrix as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write Visual Genome-style JSON.
    #[arg(long)]
    pub vg: Option<PathBuf>,
}

fn frame_graph(
    f: &PreparedFrame,
    truth: bool,
    models: Option<&Models>,
    method: Method,
    classes: ClassCondition,
) -> SceneGraph {
    let cfg = GraphConfig::default();
    match (truth, models) {
        (false, Some(m)) => {
            let inf = pipeline::infer(f, m, &SupportConfig::default(), method, classes);
            pipeline::inferred_graph(f, &inf, &cfg)
        }
        _ => pipeline::truth_graph(f, &cfg),
    }
}

fn write(inputs: &Inputs, path: &std::path::Path, text: &str) -> Result<()> {
    inputs.write(path, text.as_bytes())?;
    outln!("wrote {}", path.display());
    Ok(())
}

pub fn run(a: &GraphArgs) -> Result<()> {
    support_graph::util::output::distinct_outputs(
        [
            ("--out", &a.out),
            ("--dot", &a.dot),
            ("--csv", &a.csv),
            ("--vg", &a.vg),
        ]
        .into_iter()
        .filter_map(|(flag, p)| Some((flag, p.as_deref()?))),
    )?;
    let dataset = support_graph::open_dataset_with_support(&a.path, a.support.as_deref())
        .with_context(|| format!("opening {}", a.path.display()))?;
    let (frame, annotation) = dataset
        .load_annotated(a.frame)
        .with_context(|| format!("loading frame {}", a.frame))?;
    if a.truth && annotation.is_none() {
        anyhow::bail!(
            "{}: frame {} has no support annotation for a ground-truth graph",
            a.path.display(),
            a.frame
        );
    }
    if let Some(w) = frame.depth_warning() {
        errln!("warning: {w}");
    }
    let f = PreparedFrame::prepare(a.frame, frame, annotation.as_ref());
    let models = if a.truth {
        None
    } else {
        Some(load_models(a.models.as_deref())?)
    };
    if let Some(a) = &annotation {
        for p in &a.problems {
            errln!("warning: support labels: {p} (left out)");
        }
    }
    let g = frame_graph(&f, a.truth, models.as_ref(), a.method, a.classes);
    out!("{}", export::adjacency_csv(&g));
    for r in &g.relations {
        outln!(
            "{} ({}) {} {} ({})",
            g.vertices[r.subject].class,
            r.subject,
            r.relation.words(),
            g.vertices[r.object].class,
            r.object
        );
    }
    for p in validate(&g) {
        outln!("problem: {} {:?}", p.message, p.vertices);
    }
    let mut inputs = Inputs::new();
    inputs.add_dataset(&a.path, dataset.sources());
    inputs.add([super::common::models_dir(a.models.as_deref())]);
    if let Some(p) = &a.out {
        write(&inputs, p, &file::to_json(&g))?;
    }
    if let Some(p) = &a.dot {
        write(&inputs, p, &export::dot(&g))?;
    }
    if let Some(p) = &a.csv {
        write(&inputs, p, &export::adjacency_csv(&g))?;
    }
    if let Some(p) = &a.vg {
        write(
            &inputs,
            p,
            &serde_json::to_string_pretty(&export::visual_genome(&g))?,
        )?;
    }
    Ok(())
}

#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    pub path: PathBuf,
    /// The bundle file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Ground-truth graphs (from the annotations) instead of inferred ones: only frames
    /// with a support annotation, as `graph --truth` takes them.
    #[arg(long)]
    pub truth: bool,
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Label regions' classes inferred (the paper's protocol) or given (an oracle).
    #[arg(long, value_enum, default_value_t = ClassCondition::Inferred)]
    pub classes: ClassCondition,
    /// NYUv2: Silberman et al.'s support_labels.mat (default: one beside the .mat file).
    #[arg(long)]
    pub support: Option<PathBuf>,
}

pub fn export(a: &ExportArgs) -> Result<()> {
    let dataset = support_graph::open_dataset_with_support(&a.path, a.support.as_deref())
        .with_context(|| format!("opening {}", a.path.display()))?;
    let mut inputs = Inputs::new();
    inputs.add_dataset(&a.path, dataset.sources());
    inputs.add([super::common::models_dir(a.models.as_deref())]);
    inputs.check(&a.out)?;
    let models = if a.truth {
        None
    } else {
        Some(load_models(a.models.as_deref())?)
    };
    let graphs =
        support_graph::util::parallel_map(dataset.len(), 0, |k| -> Result<Option<SceneGraph>> {
            let (frame, annotation) = dataset
                .load_annotated(k)
                .with_context(|| format!("loading frame {k}"))?;
            // One rule for ground truth: a frame has it when its dataset gives a support
            // annotation (what `graph --truth` asks for).
            if a.truth && annotation.is_none() {
                return Ok(None);
            }
            let f = PreparedFrame::prepare(k, frame, annotation.as_ref());
            Ok(Some(frame_graph(
                &f,
                a.truth,
                models.as_ref(),
                Method::Full,
                a.classes,
            )))
        });
    let all: Vec<Option<SceneGraph>> = graphs.into_iter().collect::<Result<_>>()?;
    let skipped = all.iter().filter(|g| g.is_none()).count();
    let graphs: Vec<SceneGraph> = all.into_iter().flatten().collect();
    if a.truth && graphs.is_empty() {
        anyhow::bail!(
            "{}: no frame has a support annotation, so there is no ground truth to export",
            a.path.display()
        );
    }
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    export::write_bundle(&dataset.describe(), &graphs, &a.out)?;
    outln!("wrote {} graphs to {}", graphs.len(), a.out.display());
    if skipped > 0 {
        outln!("{skipped} frames without a support annotation were left out");
    }
    Ok(())
}
