//! Evaluation: the paper's supplementary example, and the graph measures against an
//! independent implementation (numpy, by tests/measures_check.py).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::graph_object as object;
use support_graph::eval::compare::{CompareConfig, compare};
use support_graph::eval::measures::{
    cheeger, cheeger_bounds, lambda2, measure, naive, spectral, undirected,
};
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

/// A random matching of `ng` and `nh` vertices: some pairs, the rest unmatched on either side,
/// in a shuffled order.
fn random_pairs(rng: &mut Rng, ng: usize, nh: usize) -> Vec<(Option<usize>, Option<usize>)> {
    let mut hs: Vec<usize> = (0..nh).collect();
    for k in (1..hs.len()).rev() {
        hs.swap(k, rng.int(0, k));
    }
    let mut pairs = Vec::new();
    let mut taken = vec![false; nh];
    for g in 0..ng {
        match hs.get(g) {
            Some(&h) if rng.chance(0.8) => {
                taken[h] = true;
                pairs.push((Some(g), Some(h)));
            }
            _ => pairs.push((Some(g), None)),
        }
    }
    for (h, t) in taken.iter().enumerate() {
        if !t {
            pairs.push((None, Some(h)));
        }
    }
    for k in (1..pairs.len()).rev() {
        pairs.swap(k, rng.int(0, k));
    }
    pairs
}

/// 150 random graph pairs measured here and by numpy (tests/measures_check.py); they agree to
/// 1e-9. The first 50 share one vertex set; the rest have vertex sets of their own sizes,
/// partly matched.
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
    for k in 0..150 {
        let (ng, nh) = if k < 50 {
            (1 + k % 12, 1 + k % 12)
        } else {
            (rng.int(0, 12), rng.int(0, 12))
        };
        let (g, h) = (
            random_matrix(&mut rng, ng, 0.25),
            random_matrix(&mut rng, nh, 0.25),
        );
        let pairs = if k < 50 {
            (0..ng).map(|i| (Some(i), Some(i))).collect()
        } else {
            random_pairs(&mut rng, ng, nh)
        };
        let m = measure(&g, &h, &pairs);
        if k < 50 {
            let (ug, uh) = (undirected(&g), undirected(&h));
            assert_eq!(m.cheeger, cheeger(&ug, &uh));
            assert!((m.spectral - spectral(&ug, &uh)).abs() < 1e-12);
            assert_eq!(m.naive, naive(&g, &h));
        }
        cases.push(serde_json::json!({
            "g": g, "h": h, "pairs": pairs,
            "cheeger": m.cheeger, "spectral": m.spectral, "naive": m.naive,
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
    assert!(text.contains("150 cases agree"), "{text}");
}

/// The kitchen with the books missed, an extra (false positive) lamp on the table, the table on
/// the wall instead of the floor and the prop on the chair: Cheeger and Spectral must see the
/// difference (padding both graphs to one vertex set gave Cheeger 0 whatever the structure, an
/// unmatched vertex on each side being isolated in the other graph). With the prop left on the
/// table the two trees would be isomorphic (floor and wall swapping roles), and Cheeger, which
/// sees only lambda_2, would rightly be 0.
#[test]
fn a_missed_object_a_false_positive_and_a_wrong_subtree_are_seen() {
    let gt = kitchen(false);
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
        object(2, "table", behind(1)),
        object(3, "chair", below(0)),
        object(4, "picture", behind(1)),
        object(5, "other prop", below(3)),
        // Not in the ground truth.
        object(9, "lamp", below(2)),
    ];
    let pred = build_graph(
        FrameRef::default(),
        "kitchen",
        &objects,
        &GraphConfig::default(),
    );
    let c = compare(&pred, &gt, &CompareConfig::default());
    let unmatched = c.vertices - gt.vertices.len();
    assert_eq!(unmatched, 1, "one false positive; the books are missed");
    assert!(c.cheeger > 1e-3, "cheeger {}", c.cheeger);
    assert!(c.spectral > 1e-3, "spectral {}", c.spectral);
    assert!(c.naive > 0.0);
    // Each graph's Cheeger bounds on its own vertices.
    let own = |g: &SceneGraph| {
        let (l, u) = cheeger_bounds(&undirected(&g.adjacency()));
        u - l
    };
    assert!((c.cheeger - (own(&pred) - own(&gt)).abs()).abs() < 1e-12);
    // Spectral is normalised by the ground truth's vertex count, not the union's.
    let pairs: Vec<(Option<usize>, Option<usize>)> =
        support_graph::eval::compare::match_vertices(&pred, &gt, &CompareConfig::default()).pairs;
    let m = measure(&pred.adjacency(), &gt.adjacency(), &pairs);
    assert!((m.spectral - c.spectral).abs() < 1e-12);
    let union_normalised =
        m.spectral * (gt.vertices.len() as f64).sqrt() / (c.vertices as f64).sqrt();
    assert!(union_normalised < c.spectral);
}

/// Random scene graphs over the kitchen's classes, two different supporter choices, and one
/// unmatched object added on each side: Spectral is never 0, and Cheeger is 0 only where the
/// two graphs' own lambda_2 agree (padding made it 0 always).
#[test]
fn an_unmatched_vertex_never_makes_two_different_graphs_identical() {
    let mut rng = Rng::new(5);
    let classes = ["table", "chair", "picture", "other prop", "books", "lamp"];
    let scene = |rng: &mut Rng, extra: usize| {
        let mut objects = vec![
            object(0, "floor", RegionSupporter::Floor),
            object(1, "wall", RegionSupporter::Unknown),
        ];
        for r in 2..8 {
            let s = rng.int(0, r - 1);
            objects.push(object(
                r,
                classes[r - 2],
                RegionSupporter::Region {
                    region: s,
                    support_type: SupportType::Below,
                },
            ));
        }
        objects.push(object(
            extra,
            "other prop",
            RegionSupporter::Region {
                region: rng.int(0, 7),
                support_type: SupportType::Below,
            },
        ));
        build_graph(
            FrameRef::default(),
            "kitchen",
            &objects,
            &GraphConfig::default(),
        )
    };
    let mut zero_cheeger = 0;
    for case in 0..60 {
        let (g, h) = (scene(&mut rng, 20), scene(&mut rng, 21));
        let c = compare(&g, &h, &CompareConfig::default());
        assert_eq!(c.vertices, g.vertices.len() + 1, "case {case}");
        assert!(c.spectral > 1e-6, "case {case}: spectral {}", c.spectral);
        let l2 = |x: &SceneGraph| lambda2(&undirected(&x.adjacency()));
        if (l2(&g) - l2(&h)).abs() > 1e-9 {
            assert!(c.cheeger > 1e-9, "case {case}: cheeger {}", c.cheeger);
        } else {
            zero_cheeger += 1;
        }
    }
    assert!(
        zero_cheeger < 30,
        "{zero_cheeger} of 60 pairs share lambda_2"
    );
}

/// Degenerate graphs: fewer than two vertices have lambda_2 = 1 (l = u = 0) and a zero
/// projector; an empty ground truth normalises Spectral by 1.
#[test]
fn graphs_of_fewer_than_two_vertices_have_defined_measures() {
    let none: Vec<Vec<u8>> = Vec::new();
    let one = vec![vec![0u8]];
    let edge = vec![vec![0u8, 1], vec![1, 0]];
    assert_eq!(cheeger_bounds(&undirected(&one)), (0.0, 0.0));
    assert_eq!(cheeger_bounds(&undirected(&none)), (0.0, 0.0));
    // Two joined vertices: lambda_2 = -1, l = 1, u = 2.
    let (l, u) = cheeger_bounds(&undirected(&edge));
    assert!((l - 1.0).abs() < 1e-12 && (u - 2.0).abs() < 1e-12);
    let m = measure(&one, &one, &[(Some(0), Some(0))]);
    assert_eq!((m.cheeger, m.spectral, m.naive), (0.0, 0.0, 0.0));
    let m = measure(&none, &none, &[]);
    assert_eq!((m.cheeger, m.spectral, m.naive), (0.0, 0.0, 0.0));
    // One vertex against an edge: Cheeger |0 - 1|; the edge's projector (the vector
    // (1, -1)/sqrt 2) against nothing, over sqrt(2).
    let m = measure(&one, &edge, &[(Some(0), Some(0)), (None, Some(1))]);
    assert!((m.cheeger - 1.0).abs() < 1e-12, "{}", m.cheeger);
    assert!(
        (m.spectral - 1.0 / 2f64.sqrt()).abs() < 1e-12,
        "{}",
        m.spectral
    );
    // An empty ground truth: the prediction's projector over 1.
    let m = measure(&edge, &none, &[(Some(0), None), (Some(1), None)]);
    assert!((m.spectral - 1.0).abs() < 1e-12, "{}", m.spectral);
    assert!(m.cheeger.is_finite() && m.naive == 1.0);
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
