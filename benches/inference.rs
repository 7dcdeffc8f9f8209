//! Support inference and evaluation on generated frames, one core: the scene classifier, the
//! support problem (features, classifiers, costs), the LP (clarabel, with rounding), the
//! whole inference, inference again with the scene kept, and inference after an edit as the
//! GUI runs it (the scene and the regions' features kept, one supporter held),
//! for a frame of exactly 20 regions and one of 40 to 44; and comparing an inferred graph
//! with the ground truth.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use support_graph::eval::compare::{CompareConfig, compare};
use support_graph::frame::support::SupportType;
use support_graph::graph::build::{GraphConfig, from_inference, from_truth};
use support_graph::regions::ClassCondition;
use support_graph::regions::PreparedFrame;
use support_graph::regions::truth::RegionSupporter;
use support_graph::support::cache::FeatureCache;
use support_graph::support::energy::{HeldSupport, infer_cached, support_problem};
use support_graph::support::lp::{Lp, solve_rounded};
use support_graph::support::{InferenceInput, Method, Models, SupportConfig, infer};
use support_graph::synth::{self, SynthConfig};

/// The first generated frame with `n` to `n + slack` regions.
fn frame_with(n: usize, slack: usize, clutter: f64) -> PreparedFrame {
    let cfg = SynthConfig {
        clutter,
        ..SynthConfig::default()
    };
    for k in 0..200 {
        let f = synth::generate(77, k, &cfg);
        let a = f.truth.annotation();
        let af = PreparedFrame::prepare(k, f.frame, Some(&a));
        if af.regions.len() >= n && af.regions.len() <= n + slack {
            return af;
        }
    }
    panic!("no frame with about {n} regions");
}

fn bench(c: &mut Criterion) {
    let models = Models::shipped().unwrap();
    let cfg = SupportConfig::default();
    // The speed aims are for 20 and 40 regions: exactly 20, and 40 to 44.
    for (n, slack, clutter) in [(20, 0, 1.0), (40, 4, 2.5)] {
        let f = frame_with(n, slack, clutter);
        let input = InferenceInput {
            scene: None,
            classes: support_graph::regions::ClassCondition::Given,
            frame: &f.frame,
            analysis: &f.analysis,
            regions: &f.regions,
        };
        let problem = support_problem(&input, &models, &cfg, Method::Full);
        let lp = Lp::new(&problem);
        println!(
            "{} regions: LP of {} variables, {} constraints",
            f.regions.len(),
            lp.variables(),
            lp.constraints()
        );
        let region_probs: Vec<Vec<f64>> = f
            .regions
            .iter()
            .map(|r| {
                models
                    .classes
                    .region_probabilities(&f.frame, &f.analysis, r, ClassCondition::Given)
            })
            .collect();
        let mut g = c.benchmark_group(format!("inference_{}_regions", f.regions.len()));
        g.bench_function("scene_classifier", |b| {
            b.iter(|| {
                models
                    .scenes
                    .probabilities(&f.frame, &f.analysis, &region_probs)
            });
        });
        g.bench_function("support_problem", |b| {
            b.iter(|| support_problem(&input, &models, &cfg, Method::Full));
        });
        g.bench_function("lp_build_and_solve", |b| {
            b.iter(|| solve_rounded(&problem, &Lp::new(&problem), &[]).unwrap());
        });
        g.bench_function("whole_inference", |b| {
            b.iter(|| infer(&input, &models, &cfg, Method::Full));
        });
        // Inference again after an edit, as the GUI runs it: the scene probabilities kept.
        let scene = infer(&input, &models, &cfg, Method::Full).scene_probabilities;
        let again = InferenceInput {
            scene: Some(&scene),
            classes: support_graph::regions::ClassCondition::Given,
            ..input
        };
        g.bench_function("whole_inference_scene_kept", |b| {
            b.iter(|| infer(&again, &models, &cfg, Method::Full));
        });
        // As the GUI runs it after an edit that keeps the regions: the scene and the
        // regions' features kept from the first inference, one supporter held.
        let mut cache = FeatureCache::new();
        let first = infer_cached(&input, &models, &cfg, Method::Full, &[], Some(&mut cache));
        let held = [HeldSupport {
            region: first.regions.len() - 1,
            supporter: RegionSupporter::Hidden {
                support_type: SupportType::Below,
            },
        }];
        g.bench_function("inference_after_edit_features_kept", |b| {
            b.iter(|| infer_cached(&again, &models, &cfg, Method::Full, &held, Some(&mut cache)));
        });
        g.finish();
        if n == 20 {
            let inf = infer(&input, &models, &cfg, Method::Full);
            let pred = from_inference(
                &f.frame,
                &f.analysis,
                &f.regions,
                &inf,
                &GraphConfig::default(),
            );
            let truth = from_truth(&f, &GraphConfig::default());
            let mut g = c.benchmark_group("eval");
            g.bench_function("compare_one_frame", |b| {
                b.iter(|| compare(&pred, &truth, &CompareConfig::default()));
            });
            g.finish();
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
