//! The scene graph: the paper's example matrix, round trips through every file format,
//! validation, and bad graph files.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::graph_object as object;
use common::mat_v5::v5_cell_of_matrices;
use support_graph::frame::classes::ClassList;
use support_graph::frame::support::SupportType;
use support_graph::graph::build::{GraphConfig, build_graph};
use support_graph::graph::export::{
    apply_support_labels, read_bundle, to_support_labels, write_bundle,
};
use support_graph::graph::file::{self, GraphError};
use support_graph::graph::model::FrameRef;
use support_graph::graph::relations::ViewBox;
use support_graph::graph::{SceneGraph, validate};
use support_graph::regions::truth::RegionSupporter;
use support_graph::synth::rng::Rng;

fn on(region: usize) -> RegionSupporter {
    RegionSupporter::Region {
        region,
        support_type: SupportType::Below,
    }
}

fn hung(region: usize) -> RegionSupporter {
    RegionSupporter::Region {
        region,
        support_type: SupportType::Behind,
    }
}

#[test]
fn the_papers_kitchen_example_builds_to_its_table() {
    // Regions: floor, wall, table, chair, picture, cup, book.
    let objects = vec![
        object(0, "floor", RegionSupporter::Floor),
        object(1, "wall", RegionSupporter::Unknown),
        object(2, "table", on(0)),
        object(3, "chair", on(0)),
        object(4, "picture", hung(1)),
        object(5, "other prop", on(2)),
        object(6, "books", on(2)),
    ];
    let g = build_graph(
        FrameRef::default(),
        "kitchen",
        &objects,
        &GraphConfig::default(),
    );
    let want: [[u8; 8]; 8] = [
        [0, 1, 1, 0, 0, 0, 0, 0],
        [1, 0, 0, 0, 0, 0, 0, 0],
        [1, 0, 0, 0, 0, 0, 0, 0],
        [0, 1, 0, 0, 0, 0, 0, 0],
        [0, 1, 0, 0, 0, 0, 0, 0],
        [0, 0, 1, 0, 0, 0, 0, 0],
        [0, 0, 0, 1, 0, 0, 0, 0],
        [0, 0, 0, 1, 0, 0, 0, 0],
    ];
    assert_eq!(
        g.adjacency(),
        want.iter().map(|r| r.to_vec()).collect::<Vec<_>>()
    );
    assert_eq!(
        g.labels(),
        [
            "kitchen",
            "floor",
            "wall",
            "table",
            "chair",
            "picture",
            "other prop",
            "books"
        ]
    );
    assert!(validate(&g).is_empty(), "{:?}", validate(&g));
}

/// A random graph: structure, objects on random earlier objects, some hidden, some in
/// a cycle, random boxes.
fn random_graph(rng: &mut Rng, index: usize) -> SceneGraph {
    let cl = ClassList::builtin();
    let objects_classes: Vec<&str> = [
        "table", "chair", "books", "picture", "lamp", "box", "bed", "pillow", "cabinet",
    ]
    .to_vec();
    let mut objects = vec![object(0, "floor", RegionSupporter::Floor)];
    let walls = rng.int(0, 3);
    for w in 0..walls {
        objects.push(object(1 + w, "wall", RegionSupporter::Unknown));
    }
    let n = rng.int(0, 12);
    for k in 0..n {
        let region = objects.len();
        let t = if rng.chance(0.3) {
            SupportType::Behind
        } else {
            SupportType::Below
        };
        let supporter = match rng.int(0, 9) {
            0 => RegionSupporter::Hidden { support_type: t },
            1 => RegionSupporter::Unknown,
            _ => RegionSupporter::Region {
                region: rng.int(0, region - 1),
                support_type: t,
            },
        };
        let class = *rng.pick(&objects_classes).unwrap();
        let mut o = object(region, class, supporter);
        o.colour = Some(cl.colours[k % 8].clone());
        let (x, y, z) = (
            rng.range(-2.0, 2.0),
            rng.range(0.0, 2.0),
            rng.range(1.0, 5.0),
        );
        o.view = Some(ViewBox {
            min: [x, y, z],
            max: [
                x + rng.range(0.1, 1.0),
                y + rng.range(0.1, 1.0),
                z + rng.range(0.1, 1.0),
            ],
        });
        o.bbox = Some([1.0, 2.0, 30.0, 40.0]);
        o.box_min = Some([x, y, z]);
        o.box_max = Some([x + 0.5, y + 0.5, z + 0.5]);
        objects.push(o);
    }
    let scene = cl.scene_types[index % cl.scene_types.len()].clone();
    let mut g = build_graph(
        FrameRef {
            dataset: "synth".into(),
            index,
            name: format!("f{index}"),
        },
        &scene,
        &objects,
        &GraphConfig::default(),
    );
    g.provenance.edited = rng.chance(0.5);
    g.provenance.annotator = Some("tester".into());
    g
}

#[test]
fn json_round_trip_is_lossless() {
    let mut rng = Rng::new(3);
    for k in 0..200 {
        let g = random_graph(&mut rng, k);
        let text = file::to_json(&g);
        let back = file::parse(&text, std::path::Path::new("x.graph.json")).unwrap();
        assert_eq!(back, g, "graph {k}");
        // Objects with a supporter chain are all supported: no object is left without one.
        assert!(
            validate(&g)
                .iter()
                .all(|p| !p.message.contains("no supporter")),
            "{:?}",
            validate(&g)
        );
    }
}

#[test]
fn nyu_triples_round_trip_is_lossless() {
    let mut rng = Rng::new(4);
    for k in 0..200 {
        let g = random_graph(&mut rng, k);
        let rows = to_support_labels(&g);
        let mut back = g.clone();
        back.supports.clear();
        let problems = apply_support_labels(&mut back, &rows);
        assert!(problems.is_empty(), "{problems:?}");
        assert_eq!(back.supports, g.supports, "graph {k}: rows {rows:?}");
    }
}

#[test]
fn bundle_round_trip_is_lossless() {
    let mut rng = Rng::new(5);
    let graphs: Vec<SceneGraph> = (0..30).map(|k| random_graph(&mut rng, k)).collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bundle.json");
    write_bundle("synth", &graphs, &path).unwrap();
    assert_eq!(read_bundle(&path).unwrap(), graphs);
}

#[test]
fn validation_finds_cycles_unsupported_objects_and_two_floors() {
    let objects = vec![
        object(0, "floor", RegionSupporter::Floor),
        object(1, "floor", RegionSupporter::Floor),
        object(2, "table", on(0)),
    ];
    let mut g = build_graph(
        FrameRef::default(),
        "kitchen",
        &objects,
        &GraphConfig::default(),
    );
    let problems = validate(&g);
    assert!(
        problems
            .iter()
            .any(|p| p.message == "2 floors" && p.vertices == [1, 2]),
        "{problems:?}"
    );
    // Make the table support itself through a second object: a cycle.
    let table = g.vertices.iter().position(|v| v.class == "table").unwrap();
    g.vertices.push(support_graph::graph::Vertex {
        id: g.vertices.len(),
        class: "books".into(),
        ..g.vertices[table].clone()
    });
    let books = g.vertices.len() - 1;
    g.supports.retain(|e| e.supported != table);
    g.supports.push(support_graph::graph::SupportEdge {
        supporter: books,
        supported: table,
        support_type: SupportType::Below,
        structural: false,
    });
    g.supports.push(support_graph::graph::SupportEdge {
        supporter: table,
        supported: books,
        support_type: SupportType::Below,
        structural: false,
    });
    let problems = validate(&g);
    assert!(
        problems
            .iter()
            .any(|p| p.message.starts_with("support cycle")),
        "{problems:?}"
    );
    g.supports.retain(|e| e.supported != books);
    let problems = validate(&g);
    assert!(
        problems
            .iter()
            .any(|p| p.message.contains("has no supporter") && p.vertices == [books]),
        "{problems:?}"
    );
}

fn bad(edit: impl Fn(&mut serde_json::Value)) -> String {
    let mut rng = Rng::new(9);
    let mut g = random_graph(&mut rng, 1);
    while g.vertices.len() < 6 {
        g = random_graph(&mut rng, 1);
    }
    let mut v: serde_json::Value = serde_json::from_str(&file::to_json(&g)).unwrap();
    edit(&mut v);
    match file::parse(&v.to_string(), std::path::Path::new("frame.graph.json")) {
        Ok(_) => panic!("accepted a bad graph"),
        Err(e) => {
            let s = e.to_string();
            assert!(s.contains("frame.graph.json"), "{s}");
            s
        }
    }
}

#[test]
fn bad_graph_files_are_refused_with_the_place_named() {
    let e = file::parse("{\"format\": ", std::path::Path::new("a.graph.json")).unwrap_err();
    assert!(
        matches!(e, GraphError::Format { .. }) && e.to_string().contains("invalid JSON"),
        "{e}"
    );
    for (text, what) in [
        ("null", "null"),
        ("[]", "an array"),
        ("3", "a single value"),
    ] {
        let e = file::parse(text, std::path::Path::new("a.graph.json")).unwrap_err();
        assert!(
            e.to_string()
                .contains(&format!("is JSON {what}, not a scene graph")),
            "{e}"
        );
    }
    // A byte-order mark before a good file is read past.
    let mut rng = support_graph::synth::rng::Rng::new(4);
    let g = random_graph(&mut rng, 1);
    let text = format!("\u{feff}{}", file::to_json(&g));
    assert!(file::parse(&text, std::path::Path::new("a.graph.json")).is_ok());
    assert!(bad(|v| v["version"] = serde_json::json!(99)).contains("newer"));
    assert!(
        bad(|v| v["vertices"][3]["class"] = serde_json::json!("spaceship"))
            .contains("vertices[3].class")
    );
    assert!(
        bad(|v| v["vertices"][4]["id"] = serde_json::json!(3))
            .contains("vertices[4].id: duplicate")
    );
    assert!(
        bad(|v| v["supports"][0]["supporter"] = serde_json::json!(500))
            .contains("supports[0].supporter: no vertex 500")
    );
    assert!(
        bad(|v| v["adjacency"]["rows"][1][0] = serde_json::json!(0))
            .contains("adjacency.rows[1][0]")
    );
    assert!(
        bad(|v| v["vertices"][2]["kind"] = serde_json::json!("dragon"))
            .contains("vertices[2].kind")
    );
    // A failed load writes nothing: the good file stays as it was.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("g.graph.json");
    let mut rng = Rng::new(1);
    let g = random_graph(&mut rng, 0);
    file::save(&g, &path).unwrap();
    let before = std::fs::read(&path).unwrap();
    assert!(file::save(&g, &dir.path().join("missing/dir/g.graph.json")).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert_eq!(file::load(&path).unwrap(), g);
}

#[test]
fn the_shipped_schema_is_the_one_the_program_writes() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/graph.schema.json");
    let shipped: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(
        shipped,
        support_graph::graph::schema::graph_schema(),
        "rebuild it: support-graph assets graph-schema"
    );
}

#[test]
fn nyu_support_labels_mat_reads_into_a_graph() {
    // Two images: [[2, 1, 1], [3, 2, 1], [4, 0, 2]] and an empty one; column-major.
    let bytes = v5_cell_of_matrices(
        "supportLabels",
        &[
            (3, 3, vec![2.0, 3.0, 4.0, 1.0, 2.0, 0.0, 1.0, 1.0, 2.0]),
            (0, 3, vec![]),
        ],
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("support_labels.mat");
    std::fs::write(&path, bytes).unwrap();
    let rows = support_graph::graph::export::read_support_labels_mat(&path).unwrap();
    assert_eq!(rows, vec![vec![[2, 1, 1], [3, 2, 1], [4, 0, 2]], vec![]]);
    // Into a graph over instances 1 (floor), 2 (table), 3 (cup), 4 (picture).
    let objects = vec![
        object(0, "floor", RegionSupporter::Floor),
        object(1, "table", RegionSupporter::Unknown),
        object(2, "other prop", RegionSupporter::Unknown),
        object(
            3,
            "picture",
            RegionSupporter::Hidden {
                support_type: SupportType::Behind,
            },
        ),
    ];
    let mut g = build_graph(
        FrameRef::default(),
        "kitchen",
        &objects,
        &GraphConfig::default(),
    );
    let problems = apply_support_labels(&mut g, &rows[0]);
    assert!(problems.is_empty(), "{problems:?}");
    let table = g.vertices.iter().position(|v| v.class == "table").unwrap();
    let cup = g
        .vertices
        .iter()
        .position(|v| v.class == "other prop")
        .unwrap();
    assert_eq!(g.supporter_of(cup).unwrap().supporter, table);
    assert_eq!(g.supporter_of(table).unwrap().supporter, 1);
    // A file without the variable, or with rows of the wrong width, is an error naming it.
    let bad = v5_cell_of_matrices("supportLabels", &[(2, 2, vec![1.0, 2.0, 3.0, 4.0])]);
    std::fs::write(&path, bad).unwrap();
    let e = support_graph::graph::export::read_support_labels_mat(&path).unwrap_err();
    assert!(
        e.to_string().contains("support_labels.mat") && e.to_string().contains("N x 3"),
        "{e}"
    );
}

/// One rule for ground truth: a frame has it when its dataset gives a support annotation, so
/// `export --truth` on the NYUv2 samples (labels, no support rows) writes nothing and says why,
/// as `graph --truth` does; on generated rooms it exports every frame.
#[test]
fn export_truth_takes_only_annotated_frames() {
    let bin = env!("CARGO_BIN_EXE_support-graph");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bundle.json");
    let ok = std::process::Command::new(bin)
        .args(["export", "synth:3:2", "--truth", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert!(String::from_utf8_lossy(&ok.stdout).contains("wrote 2 graphs"));
    let Some(shared) = common::shared_dir("export_truth_takes_only_annotated_frames") else {
        return;
    };
    let samples = shared.join("nyuv2");
    let out = dir.path().join("samples.json");
    let r = std::process::Command::new(bin)
        .arg("export")
        .arg(&samples)
        .args(["--truth", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        !r.status.success(),
        "exported ground truth nobody annotated"
    );
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("no frame has a support annotation"),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(!out.exists());
    let g = std::process::Command::new(bin)
        .arg("graph")
        .arg(&samples)
        .args(["--frame", "0", "--truth"])
        .output()
        .unwrap();
    assert!(!g.status.success());
}
