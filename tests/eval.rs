//! Evaluation: the paper's supplementary example, and the graph measures against an
//! independent implementation (numpy, by tests/measures_check.py).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::graph_object as object;
use support_graph::eval::compare::{CompareConfig, compare};
use support_graph::eval::measures::{cheeger, naive, spectral, undirected};
use support_graph::frame::support::SupportType;
use support_graph::graph::SceneGraph;
use support_graph::graph::build::{GraphConfig, build_graph};
use support_graph::graph::model::FrameRef;
use support_graph::regions::truth::RegionSupporter;
use support_graph::synth::rng::Rng;

fn kitchen(table_on_wall: bool) -> SceneGraph {
    let below = |r| RegionSupporter::Region {
        region: r,
        support_type: SupportType::Below,
    };
    let behind = |r| RegionSupporter::Region {
        region: r,
        support_type: SupportType::Behind,
    };
    let objects = vec![
        object(0, "floor", RegionSupporter::Floor),
        object(1, "wall", RegionSupporter::Unknown),
        object(2, "table", if table_on_wall { behind(1) } else { below(0) }),
        object(3, "chair", below(0)),
        object(4, "picture", behind(1)),
        object(5, "other prop", below(2)),
        object(6, "books", below(2)),
    ];
    build_graph(
        FrameRef::default(),
        "kitchen",
        &objects,
        &GraphConfig::default(),
    )
}

#[test]
fn the_papers_example_measures() {
    let (gt, err) = (kitchen(false), kitchen(true));
    let c = compare(&err, &gt, &CompareConfig::default());
    assert!((c.naive - 0.2).abs() < 1e-12, "naive {}", c.naive);
    assert!(c.cheeger.abs() < 1e-9, "cheeger {}", c.cheeger);
    assert!((c.spectral - 0.47).abs() < 0.01, "spectral {}", c.spectral);
    assert_eq!((c.support.objects, c.support.correct), (5, 4));
    assert_eq!(c.edit_distance, 2);
    let same = compare(&gt, &gt, &CompareConfig::default());
    assert!(
        same.cheeger == 0.0
            && same.spectral.abs() < 1e-9
            && same.naive == 0.0
            && same.edit_distance == 0
    );
    assert_eq!(same.support.accuracy(), 1.0);
}

fn random_matrix(rng: &mut Rng, n: usize, p: f64) -> Vec<Vec<u8>> {
    (0..n)
        .map(|i| (0..n).map(|j| u8::from(i != j && rng.chance(p))).collect())
        .collect()
}

/// 100 random graph pairs measured here and by numpy; they agree to 1e-9.
#[test]
fn measures_agree_with_an_independent_implementation() {
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let numpy = std::process::Command::new(&python)
        .args(["-c", "import numpy"])
        .status();
    if !numpy.is_ok_and(|s| s.success()) {
        assert!(
            std::env::var_os("CI").is_none(),
            "needs {python} with numpy (Debian: python3-numpy); CI is set, so this is a failure"
        );
        eprintln!(
            "measures_agree_with_an_independent_implementation: SKIPPED: no {python} with numpy"
        );
        return;
    }
    let mut rng = Rng::new(11);
    let mut cases = Vec::new();
    for k in 0..100 {
        let n = 1 + k % 12;
        let (g, h) = (
            random_matrix(&mut rng, n, 0.25),
            random_matrix(&mut rng, n, 0.25),
        );
        let (ug, uh) = (undirected(&g), undirected(&h));
        cases.push(serde_json::json!({
            "g": g, "h": h,
            "cheeger": cheeger(&ug, &uh), "spectral": spectral(&ug, &uh), "naive": naive(&g, &h),
        }));
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cases.json");
    std::fs::write(&path, serde_json::to_string(&cases).unwrap()).unwrap();
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/measures_check.py");
    let out = std::process::Command::new(&python)
        .arg(&script)
        .arg(&path)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("100 cases agree"), "{text}");
}

#[test]
fn empty_and_one_vertex_graphs_compare_without_nan() {
    let root_only = build_graph(FrameRef::default(), "kitchen", &[], &GraphConfig::default());
    let c = compare(&root_only, &root_only, &CompareConfig::default());
    assert!(c.cheeger.is_finite() && c.spectral.is_finite() && c.naive.is_finite());
    assert_eq!(c.support.objects, 0);
    assert_eq!(c.support.accuracy(), 0.0);
    let c = compare(&root_only, &kitchen(false), &CompareConfig::default());
    assert!(c.cheeger.is_finite() && c.spectral.is_finite() && c.naive.is_finite());
    // Every ground-truth object is unmatched, so wrong.
    assert_eq!((c.support.objects, c.support.correct), (5, 0));
    assert!(c.edit_distance > 0);
}

#[test]
fn the_papers_two_special_rules_are_options() {
    let below = |r| RegionSupporter::Region {
        region: r,
        support_type: SupportType::Below,
    };
    let behind = |r| RegionSupporter::Region {
        region: r,
        support_type: SupportType::Behind,
    };
    let scene = |picture: RegionSupporter, lonely_cup: bool| {
        let mut objects = vec![
            object(0, "floor", RegionSupporter::Floor),
            object(1, "wall", RegionSupporter::Unknown),
            object(2, "wall", RegionSupporter::Unknown),
            object(3, "table", below(0)),
            object(4, "picture", picture),
            object(5, "other prop", below(3)),
        ];
        for o in &mut objects {
            o.neighbours = vec![0];
        }
        if lonely_cup {
            objects[5].neighbours.clear();
        }
        build_graph(
            FrameRef::default(),
            "kitchen",
            &objects,
            &GraphConfig::default(),
        )
    };
    // A picture hung in the corner: right with either wall only under the corner rule.
    let (gt, pred) = (scene(behind(1), false), scene(behind(2), false));
    let plain = compare(&pred, &gt, &CompareConfig::default());
    let corner = compare(
        &pred,
        &gt,
        &CompareConfig {
            either_wall: true,
            ..CompareConfig::default()
        },
    );
    assert_eq!((plain.support.correct, corner.support.correct), (2, 3));
    // A cup with no neighbour predicted on something hidden: right only under the rule.
    let gt = scene(behind(1), true);
    let mut pred = gt.clone();
    let cup = pred
        .vertices
        .iter()
        .position(|v| v.class == "other prop")
        .unwrap();
    let hidden = pred.vertices.len();
    pred.vertices.push(support_graph::graph::Vertex {
        id: hidden,
        kind: support_graph::graph::VertexKind::Hidden,
        class: "hidden".into(),
        colour: None,
        region: None,
        instance: None,
        bbox: None,
        z_range: None,
        box_min: None,
        box_max: None,
        neighbours: Vec::new(),
    });
    for e in &mut pred.supports {
        if e.supported == cup {
            e.supporter = hidden;
        }
    }
    let plain = compare(&pred, &gt, &CompareConfig::default());
    let lonely = compare(
        &pred,
        &gt,
        &CompareConfig {
            lonely_hidden: true,
            ..CompareConfig::default()
        },
    );
    assert_eq!((plain.support.correct, lonely.support.correct), (2, 3));
}

/// NYUv2 gives some objects several supporters: a prediction naming any of them is right,
/// with the type of the first row that matches (Silberman et al.'s
/// evaluate_support_predictions), and the further supporters survive a file round trip.
#[test]
fn any_of_several_ground_truth_supporters_is_right() {
    use support_graph::graph::SupportEdge;
    let mut gt = kitchen(false);
    let vertex =
        |g: &SceneGraph, class: &str| g.vertices.iter().position(|v| v.class == class).unwrap();
    let (table, wall) = (vertex(&gt, "table"), vertex(&gt, "wall"));
    gt.other_supports.push(SupportEdge {
        supporter: wall,
        supported: table,
        support_type: SupportType::Behind,
        structural: false,
    });
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gt.graph.json");
    support_graph::graph::file::save(&gt, &path).unwrap();
    let back = support_graph::graph::file::load(&path).unwrap();
    assert_eq!(back.other_supports, gt.other_supports);
    assert_eq!(back, gt);
    let cfg = CompareConfig::default();
    // On the wall from behind: the second row, type and all.
    let c = compare(&kitchen(true), &back, &cfg);
    assert_eq!(
        (
            c.support.objects,
            c.support.correct,
            c.support.correct_with_type
        ),
        (5, 5, 5)
    );
    // On the wall from below: the right supporter, the second row's type is behind.
    let mut below = kitchen(true);
    let table_there = vertex(&below, "table");
    for e in &mut below.supports {
        if e.supported == table_there {
            e.support_type = SupportType::Below;
        }
    }
    let c = compare(&below, &back, &cfg);
    assert_eq!((c.support.correct, c.support.correct_with_type), (5, 4));
    // On the floor: the first row.
    let c = compare(&kitchen(false), &back, &cfg);
    assert_eq!((c.support.correct, c.support.correct_with_type), (5, 5));
    // Without the second row the wall is wrong.
    let c = compare(&kitchen(true), &kitchen(false), &cfg);
    assert_eq!(c.support.correct, 4);
}
