//! `support-graph edit-bench`: how long an annotator waits after an edit. Per frame: the
//! annotation from inference, one edit (a supporter set by hand), the regions and graph it
//! stands for, and inference again with the edit held (the scene probabilities and the
//! regions' features kept from the first inference, as the GUI keeps them). Times per frame,
//! by region count.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use support_graph::annotate::{Annotation, Edit};
use support_graph::frame::support::SupportType;
use support_graph::graph::build::GraphConfig;
use support_graph::pipeline;
use support_graph::regions::ClassCondition;
use support_graph::regions::truth::RegionSupporter;
use support_graph::support::cache::FeatureCache;
use support_graph::support::energy::infer_cached;
use support_graph::support::{InferenceInput, Method, Models, SupportConfig};

#[derive(clap::Args, Debug)]
pub struct EditBenchArgs {
    /// A dataset (`synth:SEED:COUNT`, a NYUv2 folder or .mat, ...).
    pub path: PathBuf,
    /// Repeats of the edit per frame (the median is kept).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
}

pub fn run(args: &EditBenchArgs) -> Result<()> {
    if args.repeats == 0 {
        bail!("--repeats 0: at least one repeat is timed");
    }
    let dataset = support_graph::open_dataset(&args.path)
        .with_context(|| format!("opening {}", args.path.display()))?;
    let models = Models::shipped().context("loading the shipped models")?;
    let frames = pipeline::prepare_all(
        dataset.as_ref(),
        &(0..dataset.len()).collect::<Vec<_>>(),
        &|_| {},
    )?;
    let cfg = SupportConfig::default();
    // (regions, derive+graph ms, re-inference ms)
    let mut rows: Vec<(usize, f64, f64)> = Vec::new();
    for f in &frames {
        // The regions' features kept from the first inference, as the GUI keeps them; the
        // label regions as they are (their classes given).
        let mut cache = FeatureCache::new();
        let inf = pipeline::infer_cached(
            f,
            &models,
            &cfg,
            Method::Full,
            ClassCondition::Given,
            &[],
            Some(&mut cache),
        );
        let mut a = Annotation::from_inference(&f.frame, &f.regions, &inf);
        let Some(object) = a
            .live_objects()
            .find(|(_, o)| matches!(o.supporter, RegionSupporter::Region { .. }))
            .map(|(k, _)| k)
        else {
            continue;
        };
        a.apply(&Edit::SetSupporter {
            object,
            supporter: RegionSupporter::Hidden {
                support_type: SupportType::Below,
            },
        })?;
        let mut shown = Vec::new();
        let mut again = Vec::new();
        for _ in 0..args.repeats {
            let t = Instant::now();
            let d = a.derive(&f.frame, &f.analysis, &f.regions);
            let _graph = a.graph(&f.analysis, &d, &GraphConfig::default());
            let _problems = a.problems();
            shown.push(t.elapsed().as_secs_f64() * 1000.0);
            let t = Instant::now();
            let held = a.held(&d);
            let _ = infer_cached(
                &InferenceInput {
                    frame: &f.frame,
                    analysis: &f.analysis,
                    regions: &d.regions,
                    scene: Some(&inf.scene_probabilities),
                    classes: support_graph::regions::ClassCondition::Given,
                },
                &models,
                &cfg,
                Method::Full,
                &held,
                Some(&mut cache),
            );
            again.push(t.elapsed().as_secs_f64() * 1000.0);
        }
        let median = support_graph::util::median;
        rows.push((f.regions.len(), median(&mut shown), median(&mut again)));
    }
    rows.sort_by_key(|r| r.0);
    outln!("regions  edit shown ms  re-inference ms  total ms");
    for (n, s, i) in &rows {
        outln!("{n:>7}  {s:>13.1}  {i:>15.1}  {:>8.1}", s + i);
    }
    for (lo, hi) in [(0, 25), (25, 35), (35, 1000)] {
        let sel: Vec<&(usize, f64, f64)> = rows.iter().filter(|r| r.0 >= lo && r.0 < hi).collect();
        if sel.is_empty() {
            continue;
        }
        let n = sel.len() as f64;
        let mean =
            |f: &dyn Fn(&(usize, f64, f64)) -> f64| sel.iter().map(|r| f(r)).sum::<f64>() / n;
        outln!(
            "{lo}-{} regions ({} frames): edit shown {:.1} ms + re-inference {:.1} ms = {:.1} ms (mean)",
            hi - 1,
            sel.len(),
            mean(&|r| r.1),
            mean(&|r| r.2),
            mean(&|r| r.1 + r.2)
        );
    }
    Ok(())
}
