//! Exports of a scene graph: the adjacency matrix as CSV, Graphviz DOT, Visual Genome-style
//! JSON, a whole-dataset bundle, and NYUv2 `support_labels` triples (both ways).

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::frame::support::{SupportType, Supporter};

use super::file::{GraphError, GraphFile};
use super::model::{SceneGraph, SupportEdge, Vertex, VertexKind};

/// The adjacency matrix as CSV: a header of labels, then one labelled row per vertex.
#[must_use]
pub fn adjacency_csv(g: &SceneGraph) -> String {
    let quote = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
    let labels = g.labels();
    let mut s = String::from("supported\\supporting");
    for l in &labels {
        let _ = write!(s, ",{}", quote(l));
    }
    s.push('\n');
    for (l, row) in labels.iter().zip(g.adjacency()) {
        s.push_str(&quote(l));
        for v in row {
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    s
}

/// Graphviz DOT, layered as the paper draws it (root, structure, objects); support edges
/// green (dashed from behind), relative positions blue.
#[must_use]
pub fn dot(g: &SceneGraph) -> String {
    let mut s = String::from(
        "digraph scene {\n  rankdir=TB;\n  node [shape=box, style=rounded, fontname=\"Helvetica\"];\n",
    );
    let label = |v: &Vertex| match &v.colour {
        Some(c) if v.kind == VertexKind::Object => format!("{}\\n({c})", v.class),
        _ => v.class.clone(),
    };
    let _ = writeln!(
        s,
        "  {{ rank=source; v0 [label=\"{}\", shape=ellipse, style=filled, fillcolor=\"#dddddd\"]; }}",
        g.vertices.first().map_or("scene", |v| v.class.as_str())
    );
    s.push_str("  { rank=same;");
    for v in g.vertices.iter().filter(|v| v.kind.is_structure()) {
        let _ = write!(
            s,
            " v{} [label=\"{}\", style=filled, fillcolor=\"#eeeeff\"];",
            v.id,
            label(v)
        );
    }
    s.push_str(" }\n");
    for v in g.vertices.iter().filter(|v| v.kind == VertexKind::Object) {
        let _ = writeln!(s, "  v{} [label=\"{}\"];", v.id, label(v));
    }
    for v in g.vertices.iter().filter(|v| v.kind.is_structure()) {
        let _ = writeln!(s, "  v0 -> v{} [arrowhead=none, color=gray];", v.id);
    }
    for e in &g.supports {
        let style = match (e.structural, e.support_type) {
            (true, _) => "color=gray, style=dotted",
            (false, SupportType::Below) => "color=\"#1a9e1a\", penwidth=2",
            (false, SupportType::Behind) => "color=\"#1a9e1a\", penwidth=2, style=dashed",
        };
        let _ = writeln!(s, "  v{} -> v{} [{style}];", e.supporter, e.supported);
    }
    for r in &g.relations {
        let _ = writeln!(
            s,
            "  v{} -> v{} [color=\"#2060d0\", fontcolor=\"#2060d0\", label=\"{}\", constraint=false, fontsize=9];",
            r.subject,
            r.object,
            r.relation.words()
        );
    }
    s.push_str("}\n");
    s
}

/// One object of the Visual Genome-style export.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VgObject {
    pub object_id: usize,
    pub names: Vec<String>,
    pub attributes: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VgRelationship {
    pub subject_id: usize,
    pub predicate: String,
    pub object_id: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VgScene {
    pub image_id: String,
    pub scene_type: String,
    pub objects: Vec<VgObject>,
    pub relationships: Vec<VgRelationship>,
}

/// The graph as Visual Genome-style objects and relationships: support from below is "on",
/// from behind "hanging on", a hidden supporter "supported by" the hidden vertex; relative
/// positions keep their words.
#[must_use]
pub fn visual_genome(g: &SceneGraph) -> VgScene {
    let objects = g
        .vertices
        .iter()
        .filter(|v| v.kind != VertexKind::Root)
        .map(|v| VgObject {
            object_id: v.id,
            names: vec![v.class.clone()],
            attributes: v.colour.iter().cloned().collect(),
        })
        .collect();
    let mut relationships: Vec<VgRelationship> = g
        .supports
        .iter()
        .filter(|e| !e.structural)
        .map(|e| {
            let hidden = g
                .vertices
                .get(e.supporter)
                .is_some_and(|v| v.kind == VertexKind::Hidden);
            let predicate = match (hidden, e.support_type) {
                (true, _) => "supported by",
                (false, SupportType::Below) => "on",
                (false, SupportType::Behind) => "hanging on",
            };
            VgRelationship {
                subject_id: e.supported,
                predicate: predicate.into(),
                object_id: e.supporter,
            }
        })
        .collect();
    relationships.extend(g.relations.iter().map(|r| VgRelationship {
        subject_id: r.subject,
        predicate: r.relation.words().into(),
        object_id: r.object,
    }));
    VgScene {
        image_id: g.frame.name.clone(),
        scene_type: g.scene_type.clone(),
        objects,
        relationships,
    }
}

/// Format name of a bundle.
pub const BUNDLE_FORMAT: &str = "support-graph/graph-bundle";

/// Every frame's graph in one file (the ground-truth graph release for a dataset).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bundle {
    pub format: String,
    pub version: u32,
    pub dataset: String,
    pub graphs: Vec<GraphFile>,
}

/// Writes a bundle atomically; graphs are sorted by frame index.
pub fn write_bundle(dataset: &str, graphs: &[SceneGraph], path: &Path) -> Result<(), GraphError> {
    let mut files: Vec<GraphFile> = graphs.iter().map(GraphFile::of).collect();
    files.sort_by(|a, b| {
        a.frame
            .index
            .cmp(&b.frame.index)
            .then(a.frame.name.cmp(&b.frame.name))
    });
    let b = Bundle {
        format: BUNDLE_FORMAT.into(),
        version: super::model::GRAPH_VERSION,
        dataset: dataset.into(),
        graphs: files,
    };
    let text = serde_json::to_string(&b).map_err(|e| GraphError::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    crate::util::write_atomic(path, text.as_bytes()).map_err(|e| GraphError::Io {
        path: path.to_path_buf(),
        source: e,
    })
}

/// Reads a bundle back, checking every graph as the graph loader does.
pub fn read_bundle(path: &Path) -> Result<Vec<SceneGraph>, GraphError> {
    let text = std::fs::read_to_string(path).map_err(|e| GraphError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    let err = |m: String| GraphError::Format {
        path: path.to_path_buf(),
        message: m,
    };
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| err(format!("invalid JSON: {e}")))?;
    if v.get("format").and_then(|f| f.as_str()) != Some(BUNDLE_FORMAT) {
        return Err(err(format!("format: expected {BUNDLE_FORMAT:?}")));
    }
    let graphs = v
        .get("graphs")
        .and_then(|g| g.as_array())
        .ok_or_else(|| err("graphs: missing".into()))?;
    graphs
        .iter()
        .enumerate()
        .map(|(k, g)| {
            super::file::parse(&g.to_string(), path).map_err(|e| match e {
                GraphError::Format { path, message } => GraphError::Format {
                    path,
                    message: format!("graphs[{k}]: {message}"),
                },
                GraphError::Invalid { path, problems } => GraphError::Invalid {
                    path,
                    problems: problems
                        .into_iter()
                        .map(|p| format!("graphs[{k}].{p}"))
                        .collect(),
                },
                other @ GraphError::Io { .. } => other,
            })
        })
        .collect()
}

/// The graph as NYUv2 `support_labels` rows `[supported, supporting, type]` over instance
/// ids: the floor's own row `[floor, 0, 0]`, a hidden supporter as supporting 0. Vertices
/// without an instance id (unseen floor, added objects) are left out. Sorted.
#[must_use]
pub fn to_support_labels(g: &SceneGraph) -> Vec<[i32; 3]> {
    let inst = |v: usize| g.vertices.get(v).and_then(|x| x.instance).map(i32::from);
    let mut rows = Vec::new();
    for v in &g.vertices {
        let Some(i) = v.instance.map(i32::from) else {
            continue;
        };
        match v.kind {
            VertexKind::Floor => rows.push([i, 0, 0]),
            VertexKind::Root | VertexKind::Hidden => {}
            _ => {
                let e = g.supports.iter().find(|e| {
                    e.supported == v.id && (!e.structural || v.kind != VertexKind::Object)
                });
                if let Some(e) = e {
                    let hidden = g
                        .vertices
                        .get(e.supporter)
                        .is_some_and(|s| s.kind == VertexKind::Hidden);
                    let s = if hidden { Some(0) } else { inst(e.supporter) };
                    if let Some(s) = s {
                        rows.push([i, s, e.support_type.code()]);
                    }
                }
            }
        }
    }
    rows.sort_unstable();
    rows
}

/// Replaces a graph's support edges by NYUv2 `support_labels` rows over its vertices'
/// instance ids (structural defaults kept for walls and ceilings without a row). Rows naming
/// an instance no vertex has are returned as problems.
pub fn apply_support_labels(g: &mut SceneGraph, rows: &[[i32; 3]]) -> Vec<String> {
    let mut problems = Vec::new();
    let vertex_of = |i: i32| {
        g.vertices
            .iter()
            .find(|v| v.instance.map(i32::from) == Some(i))
            .map(|v| v.id)
    };
    let hidden = g
        .vertices
        .iter()
        .find(|v| v.kind == VertexKind::Hidden)
        .map(|v| v.id);
    let mut edges: Vec<SupportEdge> = Vec::new();
    for row in rows {
        let Some((supported, supporter)) = crate::frame::support::parse_row(*row) else {
            problems.push(format!("row {row:?}: not a support_labels row"));
            continue;
        };
        let Some(a) = vertex_of(i32::from(supported)) else {
            problems.push(format!("row {row:?}: no vertex with instance {supported}"));
            continue;
        };
        let structural = g.vertices[a].kind != VertexKind::Object;
        match supporter {
            Supporter::Floor => {}
            Supporter::Hidden(t) => match hidden {
                Some(h) => edges.push(SupportEdge {
                    supporter: h,
                    supported: a,
                    support_type: t,
                    structural,
                }),
                None => problems.push(format!(
                    "row {row:?}: hidden supporter but the graph has no hidden vertex"
                )),
            },
            Supporter::Instance(s, t) => match vertex_of(i32::from(s)) {
                Some(b) => edges.push(SupportEdge {
                    supporter: b,
                    supported: a,
                    support_type: t,
                    structural,
                }),
                None => problems.push(format!("row {row:?}: no vertex with instance {s}")),
            },
        }
    }
    // Keep structural defaults of structure vertices that no row mentions.
    for e in &g.supports {
        if e.structural && !edges.iter().any(|x| x.supported == e.supported) {
            edges.push(*e);
        }
    }
    edges.sort_by_key(|e| (e.supported, e.supporter));
    g.supports = edges;
    problems
}

pub use crate::frame::support::read_support_labels_mat;
