//! The `*.graph.json` file: format name and version, the frame, the scene type, vertices,
//! support edges with type, relative positions, provenance, and the adjacency matrix exactly
//! as the paper's tables draw it, with its labels. Loading checks everything and reports every
//! problem with its place in the file; saving is atomic.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::frame::classes::ClassList;

use super::model::{
    FrameRef, GRAPH_FORMAT, GRAPH_VERSION, Provenance, RelationEdge, SceneGraph, SupportEdge,
    Vertex, VertexKind,
};

/// Why a graph file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error("{path}: {} problem(s):\n  {}", problems.len(), problems.join("\n  "))]
    Invalid {
        path: PathBuf,
        problems: Vec<String>,
    },
}

/// The adjacency matrix as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdjacencyMatrix {
    /// Rows and columns: the vertices' classes, the root first.
    pub labels: Vec<String>,
    /// Rows supported, columns supporting.
    pub rows: Vec<Vec<u8>>,
}

/// The file's layout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphFile {
    pub format: String,
    pub version: u32,
    pub frame: FrameRef,
    pub scene_type: String,
    pub vertices: Vec<Vertex>,
    pub supports: Vec<SupportEdge>,
    /// Further ground-truth supporters ([`SceneGraph::other_supports`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub other_supports: Vec<SupportEdge>,
    #[serde(default)]
    pub relations: Vec<RelationEdge>,
    #[serde(default)]
    pub provenance: Provenance,
    pub adjacency: AdjacencyMatrix,
}

impl GraphFile {
    #[must_use]
    pub fn of(g: &SceneGraph) -> Self {
        Self {
            format: GRAPH_FORMAT.into(),
            version: GRAPH_VERSION,
            frame: g.frame.clone(),
            scene_type: g.scene_type.clone(),
            vertices: g.vertices.clone(),
            supports: g.supports.clone(),
            other_supports: g.other_supports.clone(),
            relations: g.relations.clone(),
            provenance: g.provenance.clone(),
            adjacency: AdjacencyMatrix {
                labels: g.labels(),
                rows: g.adjacency(),
            },
        }
    }
}

/// The graph as JSON text.
#[must_use]
pub fn to_json(g: &SceneGraph) -> String {
    serde_json::to_string_pretty(&GraphFile::of(g)).unwrap_or_default()
}

/// Writes a graph atomically (a temporary file, then rename): a good file is never left
/// half-written.
pub fn save(g: &SceneGraph, path: &Path) -> Result<(), GraphError> {
    crate::util::write_atomic(path, to_json(g).as_bytes()).map_err(|e| GraphError::Io {
        path: path.to_path_buf(),
        source: e,
    })
}

/// Reads a graph file.
pub fn load(path: &Path) -> Result<SceneGraph, GraphError> {
    let text = crate::util::output::read_regular_string(path).map_err(|e| GraphError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    parse(&text, path)
}

/// The most problems a file's error lists; past them, a count (a file of a million
/// repeated edges makes no million-line message).
const SHOWN_PROBLEMS: usize = 20;

/// Checks a parsed file: format, version, classes, vertex ids, edges, adjacency.
fn check(f: &SceneGraph, adjacency: &AdjacencyMatrix) -> Vec<String> {
    let cl = ClassList::builtin();
    let mut problems = Problems::default();
    if !cl.scene_types.contains(&f.scene_type) {
        problems.push(format!("scene_type: unknown scene type {:?}", f.scene_type));
    }
    let n = f.vertices.len();
    let mut seen = std::collections::BTreeSet::new();
    for (k, v) in f.vertices.iter().enumerate() {
        if !seen.insert(v.id) {
            problems.push(format!("vertices[{k}].id: duplicate vertex id {}", v.id));
        } else if v.id != k {
            problems.push(format!(
                "vertices[{k}].id: is {} but vertices are numbered by position",
                v.id
            ));
        }
        let known = match v.kind {
            VertexKind::Root => v.class == f.scene_type,
            VertexKind::Hidden => v.class == "hidden",
            _ => cl.working_id(&v.class).is_some(),
        };
        if !known {
            problems.push(format!(
                "vertices[{k}].class: unknown class {:?} for a {:?} vertex",
                v.class, v.kind
            ));
        }
        if let Some(c) = &v.colour
            && !cl.colours.contains(c)
        {
            problems.push(format!("vertices[{k}].colour: unknown colour {c:?}"));
        }
    }
    if f.vertices
        .first()
        .is_none_or(|v| v.kind != VertexKind::Root)
    {
        problems.push("vertices[0]: the first vertex must be the scene root".into());
    }
    for (k, v) in f.vertices.iter().enumerate() {
        for (j, &w) in v.neighbours.iter().enumerate() {
            if w >= n {
                problems.push(format!(
                    "vertices[{k}].neighbours[{j}]: no vertex {w} ({n} vertices)"
                ));
            }
        }
    }
    for (list, edges) in [
        ("supports", &f.supports),
        ("other_supports", &f.other_supports),
    ] {
        // One edge a pair of vertices: a repeat (or one of another type) cannot be meant.
        let mut first = std::collections::BTreeMap::new();
        for (k, e) in edges.iter().enumerate() {
            for (field, v) in [("supporter", e.supporter), ("supported", e.supported)] {
                if v >= n {
                    problems.push(format!("{list}[{k}].{field}: no vertex {v} ({n} vertices)"));
                }
            }
            if let Some(j) = first.insert((e.supporter, e.supported), k) {
                first.insert((e.supporter, e.supported), j);
                problems.push(format!(
                    "{list}[{k}]: a second edge from vertex {} to vertex {} ({list}[{j}])",
                    e.supporter, e.supported
                ));
            }
        }
    }
    let mut first = std::collections::BTreeMap::new();
    for (k, e) in f.relations.iter().enumerate() {
        for (field, v) in [("subject", e.subject), ("object", e.object)] {
            if v >= n {
                problems.push(format!(
                    "relations[{k}].{field}: no vertex {v} ({n} vertices)"
                ));
            }
        }
        if let Some(j) = first.insert(*e, k) {
            first.insert(*e, j);
            problems.push(format!("relations[{k}]: repeats relations[{j}]"));
        }
    }
    if problems.is_empty() {
        if adjacency.labels != f.labels() {
            problems.push("adjacency.labels: do not match the vertices' classes".into());
        }
        // The size first: the matrix the edges give is n x n.
        if adjacency.rows.len() != n || adjacency.rows.iter().any(|r| r.len() != n) {
            problems.push(format!("adjacency.rows: expected a {n} x {n} matrix"));
        } else {
            let m = f.adjacency();
            for (r, (a, b)) in adjacency.rows.iter().zip(&m).enumerate() {
                for (c, (x, y)) in a.iter().zip(b).enumerate() {
                    if x != y {
                        problems.push(format!(
                            "adjacency.rows[{r}][{c}]: is {x} but the support edges give {y}"
                        ));
                    }
                }
            }
        }
    }
    problems.into_list()
}

/// A file's problems: the first [`SHOWN_PROBLEMS`] kept, the rest counted.
#[derive(Default)]
struct Problems {
    shown: Vec<String>,
    more: usize,
}

impl Problems {
    fn push(&mut self, problem: String) {
        if self.shown.len() < SHOWN_PROBLEMS {
            self.shown.push(problem);
        } else {
            self.more += 1;
        }
    }

    fn is_empty(&self) -> bool {
        self.shown.is_empty()
    }

    fn into_list(mut self) -> Vec<String> {
        if self.more > 0 {
            self.shown.push(format!("and {} more problems", self.more));
        }
        self.shown
    }
}

/// The two fields read before the rest: every other field is skipped unread.
#[derive(Deserialize)]
struct Header {
    format: Option<serde_json::Value>,
    version: Option<serde_json::Value>,
}

/// Parses graph JSON; `path` names the file in errors.
pub fn parse(text: &str, path: &Path) -> Result<SceneGraph, GraphError> {
    let err = |message: String| GraphError::Format {
        path: path.to_path_buf(),
        message,
    };
    // A byte-order mark (some Windows editors write one) is not JSON, but harmless.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // Read in three passes that keep no tree of the document (a JSON value of a 50 MB file
    // takes over half a gigabyte): the syntax, the format and version, then the layout.
    serde_json::from_str::<serde::de::IgnoredAny>(text)
        .map_err(|e| err(format!("invalid JSON: {e}")))?;
    if !text.trim_start().starts_with('{') {
        return Err(err(format!(
            "is JSON {}, not a scene graph (an object with \"format\": {GRAPH_FORMAT:?})",
            match text.trim_start().as_bytes().first() {
                Some(b'n') => "null",
                Some(b'[') => "an array",
                _ => "a single value",
            }
        )));
    }
    let header: Header =
        serde_json::from_str(text).map_err(|e| err(format!("invalid JSON: {e}")))?;
    let format = header
        .format
        .as_ref()
        .and_then(serde_json::Value::as_str)
        .unwrap_or("");
    if format != GRAPH_FORMAT {
        return Err(err(format!(
            "format: {format:?}, expected {GRAPH_FORMAT:?}"
        )));
    }
    let version = header
        .version
        .as_ref()
        .and_then(serde_json::Value::as_u64)
        .unwrap_or(0);
    if version > u64::from(GRAPH_VERSION) {
        return Err(err(format!(
            "version: {version} is newer than this build reads ({GRAPH_VERSION}); update support-graph"
        )));
    }
    if version != u64::from(GRAPH_VERSION) {
        return Err(err(format!(
            "version: {version} is not a version this build reads ({GRAPH_VERSION})"
        )));
    }
    let f: GraphFile =
        serde_path_to_error::deserialize(&mut serde_json::Deserializer::from_str(text))
            .map_err(|e| err(format!("{}: {}", e.path(), e.inner())))?;
    let adjacency = f.adjacency;
    let g = SceneGraph {
        frame: f.frame,
        scene_type: f.scene_type,
        vertices: f.vertices,
        supports: f.supports,
        other_supports: f.other_supports,
        relations: f.relations,
        provenance: f.provenance,
    };
    let problems = check(&g, &adjacency);
    if !problems.is_empty() {
        return Err(GraphError::Invalid {
            path: path.to_path_buf(),
            problems,
        });
    }
    Ok(g)
}
