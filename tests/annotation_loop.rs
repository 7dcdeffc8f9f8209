//! Issue 19's annotation loop: the model's confidence in each supporter and the frames' doubt
//! order, training from an annotation folder, annotation statistics.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use support_graph::eval::support::judge;
use support_graph::frame::Dataset;
use support_graph::learn::data::load_annotated;
use support_graph::support::confidence::{DoubtMeasure, FrameDoubt, doubt_order};
use support_graph::support::{InferenceInput, Method, Models, SupportConfig, infer};
use support_graph::synth::{SynthConfig, SynthDataset};

/// On generated rooms the shipped models never saw, every region of the full method has a
/// confidence in [0, 1], right supporters are surer than wrong ones on average, the nearest
/// baseline has none, and the doubt order is the same computed twice and from shuffled input.
#[test]
fn confidence_separates_right_from_wrong_supporters_and_the_doubt_order_is_deterministic() {
    let models = Models::shipped().unwrap();
    let cfg = SupportConfig::default();
    let d = SynthDataset::new(4250, 8, SynthConfig::default());
    let fs = load_annotated(&d, &(0..d.len()).collect::<Vec<_>>(), &|| {}).unwrap();
    let (mut right, mut wrong) = (Vec::new(), Vec::new());
    let mut doubts = Vec::new();
    for f in &fs {
        let input = InferenceInput {
            scene: None,
            frame: &f.frame,
            analysis: &f.analysis,
            regions: &f.regions,
        };
        let inf = infer(&input, &models, &cfg, Method::Full);
        for (r, truth) in inf.regions.iter().zip(&f.supporters) {
            let c = r.confidence.expect("every region of the full method");
            assert!((0.0..=1.0).contains(&c.probability), "{c:?}");
            if matches!(
                truth,
                support_graph::regions::truth::RegionSupporter::Region { .. }
                    | support_graph::regions::truth::RegionSupporter::Hidden { .. }
            ) {
                if judge(r.supporter, *truth).1 {
                    right.push(c.probability);
                } else {
                    wrong.push(c.probability);
                }
            }
        }
        doubts.push(FrameDoubt::of(f.index, &inf));
        let near = infer(&input, &models, &cfg, Method::Nearest);
        assert!(near.regions.iter().all(|r| r.confidence.is_none()));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    println!(
        "mean confidence: right supporter and type {:.3} ({}), wrong {:.3} ({})",
        mean(&right),
        right.len(),
        mean(&wrong),
        wrong.len()
    );
    assert!(!right.is_empty() && !wrong.is_empty());
    assert!(mean(&right) > mean(&wrong) + 0.1);
    for m in [
        DoubtMeasure::Lowest,
        DoubtMeasure::Mean,
        DoubtMeasure::ExpectedWrong,
    ] {
        let order = doubt_order(&doubts, m);
        let mut shuffled = doubts.clone();
        shuffled.rotate_left(3);
        shuffled.swap(0, 4);
        assert_eq!(doubt_order(&shuffled, m), order, "{m:?}");
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..fs.len()).collect::<Vec<_>>());
        // Least confident first.
        let key = |i: usize| doubts[i].confidence(m).unwrap();
        assert!(order.windows(2).all(|w| key(w[0]) <= key(w[1])), "{m:?}");
    }
}
