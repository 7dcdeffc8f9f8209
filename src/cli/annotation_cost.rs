//! `support-graph annotation-cost`: the corrections an annotator makes on each frame, from
//! the frame as the viewer opens it to its ground truth (the simulated annotator of
//! [`support_graph::annotate::simulated::simulate_annotator`]: every wrong class, supporter and
//! support type set right), with label regions' classes from the labels (what the viewer
//! starts from) and with the classifier's classes, side by side in one run.

use std::path::PathBuf;

use anyhow::{Context, Result};
use support_graph::annotate::simulated::simulate_annotator;
use support_graph::annotate::store::AnnotationStats;
use support_graph::pipeline::{PreparedFrame, infer};
use support_graph::regions::ClassCondition;
use support_graph::support::{Method, SupportConfig};

/// Corrections per frame from the viewer's starting point to the frame's ground truth.
///
/// For each frame with labels: the annotation the viewer opens (inference over the label
/// regions), then the corrections a simulated annotator makes to reach the ground truth:
/// classes, and where the frame has support ground truth (NYUv2 support labels, generated
/// rooms' truth) supporters and support types. Two starting points are measured in one run: classes from the labels
/// (the viewer's default) and the class classifier's (`gui --classes inferred`). Frames
/// without usable depth are listed but not inferred (the viewer opens them from their labels
/// and the dataset's supporters).
///
/// Example: support-graph annotation-cost ../shared/nyuv2
#[derive(clap::Args, Debug)]
pub struct AnnotationCostArgs {
    /// A dataset with labels and support ground truth.
    pub path: PathBuf,
    /// Only these frames (default: all).
    #[arg(long, value_delimiter = ',')]
    pub frames: Vec<usize>,
    /// The folder of the five models (default: the shipped `assets/`).
    #[arg(long)]
    pub models: Option<PathBuf>,
}

/// "class / supporter / type = all" of one frame's or all frames' corrections.
fn cell(t: &AnnotationStats) -> String {
    format!(
        "{} / {} / {} = {}",
        t.class_corrections,
        t.supporter_corrections,
        t.type_corrections,
        t.class_corrections + t.supporter_corrections + t.type_corrections
    )
}

pub fn run(a: &AnnotationCostArgs) -> Result<()> {
    let dataset = support_graph::open_dataset(&a.path)
        .with_context(|| format!("opening {}", a.path.display()))?;
    let models = super::common::load_models(a.models.as_deref())?;
    let indices = super::frame_list(&a.frames, dataset.len())?;
    let conditions = [ClassCondition::Given, ClassCondition::Inferred];
    outln!(
        "corrections from the frame as the viewer opens it to its ground truth on {} (class / supporter / type, of the objects)",
        a.path.display()
    );
    outln!(
        "{:<12} {:>8} {:>30} {:>30}",
        "frame",
        "objects",
        "classes from the labels",
        "classes from the classifier"
    );
    let mut totals = [AnnotationStats::default(), AnnotationStats::default()];
    let mut counted = 0usize;
    let mut with_supports = 0usize;
    let mut skipped = Vec::new();
    for &i in &indices {
        let (frame, annotation) = dataset.load_annotated(i)?;
        let name = frame.source.name.clone();
        if frame.labels.is_none() {
            skipped.push(format!("{name} (no labels)"));
            continue;
        }
        // Without support ground truth only the classes can be counted (the labels').
        let supports = annotation.is_some();
        if 1.0 - frame.depth.missing_share() < support_graph::frame::MIN_DEPTH_SHARE {
            skipped.push(format!(
                "{name} (no usable depth: the viewer does not infer it)"
            ));
            continue;
        }
        let f = PreparedFrame::prepare(i, frame, annotation.as_ref());
        let mut cells = Vec::new();
        let mut objects = 0;
        for (k, &c) in conditions.iter().enumerate() {
            let inf = infer(&f, &models, &SupportConfig::default(), Method::Full, c);
            let (_, s) = simulate_annotator(&f, &inf)
                .map_err(|e| anyhow::anyhow!("{name}: the simulated annotator: {e}"))?;
            objects = s.objects;
            cells.push(if supports {
                cell(&s)
            } else {
                format!("{} / - / -", s.class_corrections)
            });
            let t = &mut totals[k];
            t.class_corrections += s.class_corrections;
            t.objects += s.objects;
            if supports {
                t.supporter_corrections += s.supporter_corrections;
                t.type_corrections += s.type_corrections;
            }
        }
        counted += 1;
        with_supports += usize::from(supports);
        outln!("{name:<12} {objects:>8} {:>30} {:>30}", cells[0], cells[1]);
    }
    if counted == 0 {
        anyhow::bail!(
            "{}: no frame with labels and usable depth among those asked for ({})",
            a.path.display(),
            skipped.join(", ")
        );
    }
    outln!(
        "{:<12} {:>8} {:>30} {:>30}",
        "all",
        totals[0].objects,
        cell(&totals[0]),
        cell(&totals[1])
    );
    if with_supports < counted {
        outln!(
            "  {} of the {counted} frames have no support ground truth: their classes only (\"-\"), and the sums count their classes only",
            counted - with_supports
        );
    }
    for s in &skipped {
        outln!("  left out: {s}");
    }
    Ok(())
}
