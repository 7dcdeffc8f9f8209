//! The scene graph model.

use serde::{Deserialize, Serialize};

use crate::frame::support::SupportType;

/// Format name of `*.graph.json`.
pub const GRAPH_FORMAT: &str = "support-graph/scene-graph";
/// The schema version this build reads and writes.
pub const GRAPH_VERSION: u32 = 1;

/// What a vertex is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VertexKind {
    /// The scene root; its class is the scene type.
    Root,
    /// The structure layer.
    Floor,
    Wall,
    Ceiling,
    /// The hidden supporter of objects whose supporter is not visible.
    Hidden,
    /// An object (furniture or prop, or structure that is not floor, wall or ceiling).
    Object,
}

impl VertexKind {
    /// Whether the vertex belongs to the structure layer.
    #[must_use]
    pub fn is_structure(self) -> bool {
        matches!(
            self,
            VertexKind::Floor | VertexKind::Wall | VertexKind::Ceiling | VertexKind::Hidden
        )
    }
}

/// One vertex.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vertex {
    pub id: usize,
    pub kind: VertexKind,
    /// A working class name (the scene type for the root).
    pub class: String,
    /// The colour attribute, one of the class list's colour names.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour: Option<String>,
    /// The region this vertex stands for (its id in the frame's regions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<usize>,
    /// The region's instance id in the frame's labels, where it came from labels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instance: Option<u16>,
    /// Position p_i: the 2D box [x0, y0, x1, y1] in pixels and the depth range z_min, z_max
    /// (metres from the camera).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bbox: Option<[f64; 4]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z_range: Option<[f64; 2]>,
    /// 3D box in room coordinates (y up, floor at 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub box_min: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub box_max: Option<[f64; 3]>,
    /// Vertices whose regions touch this one's in the image, ascending.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub neighbours: Vec<usize>,
}

/// A support edge: `supporter` holds up `supported`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupportEdge {
    pub supporter: usize,
    pub supported: usize,
    #[serde(rename = "type")]
    pub support_type: SupportType,
    /// A default of the structure layer (walls on the floor, the ceiling on a wall), not an
    /// inferred or annotated support.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub structural: bool,
}

/// A relative position: `subject` is `relation` `object` ("the cup is above the table").
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Relation {
    Above,
    Under,
    Behind,
    InFrontOf,
    LeftOf,
    RightOf,
}

impl Relation {
    pub const ALL: [Relation; 6] = [
        Relation::Above,
        Relation::Under,
        Relation::Behind,
        Relation::InFrontOf,
        Relation::LeftOf,
        Relation::RightOf,
    ];

    /// The relation seen from the other side.
    #[must_use]
    pub fn mirror(self) -> Relation {
        match self {
            Relation::Above => Relation::Under,
            Relation::Under => Relation::Above,
            Relation::Behind => Relation::InFrontOf,
            Relation::InFrontOf => Relation::Behind,
            Relation::LeftOf => Relation::RightOf,
            Relation::RightOf => Relation::LeftOf,
        }
    }

    /// The predicate in words.
    #[must_use]
    pub fn words(self) -> &'static str {
        match self {
            Relation::Above => "above",
            Relation::Under => "under",
            Relation::Behind => "behind",
            Relation::InFrontOf => "in front of",
            Relation::LeftOf => "left of",
            Relation::RightOf => "right of",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RelationEdge {
    pub subject: usize,
    pub relation: Relation,
    pub object: usize,
}

/// Which frame a graph belongs to.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRef {
    pub dataset: String,
    pub index: usize,
    pub name: String,
}

/// Where a graph came from and what happened to it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// "support-graph 0.1.0" and the method, where inferred.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inferred_by: Option<String>,
    /// The configuration inference ran with (JSON).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub configuration: Option<serde_json::Value>,
    /// The model set whose inference the graph started from: "shipped" or the folder of a
    /// set trained from annotations (the viewer's Models menu).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub models: Option<String>,
    /// Where the inference had ground truth in its input (the true classes given, regions
    /// from a detector simulated from the truth): its figures are an oracle's. `None` for a
    /// fair inference and for ground truth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub oracle: Option<String>,
    #[serde(default)]
    pub edited: bool,
    #[serde(default)]
    pub verified: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub annotator: Option<String>,
    /// RFC 3339 time of the last change, where known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modified: Option<String>,
}

/// A scene graph.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneGraph {
    pub frame: FrameRef,
    pub scene_type: String,
    /// Vertex `k` has id `k`: the root first, then the structure layer, then the objects.
    pub vertices: Vec<Vertex>,
    pub supports: Vec<SupportEdge>,
    /// Ground truth only: further supporters of objects that have several (NYUv2's
    /// `support_labels` may give one object several rows). `supports` holds each object's
    /// first; Silberman et al.'s evaluation counts a prediction right when it names any of
    /// them, with the type of the first that matches. Not part of the adjacency matrix.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub other_supports: Vec<SupportEdge>,
    pub relations: Vec<RelationEdge>,
    pub provenance: Provenance,
}

impl SceneGraph {
    /// The supporter edge of a vertex, if it has one (not counting structural defaults).
    #[must_use]
    pub fn supporter_of(&self, v: usize) -> Option<&SupportEdge> {
        self.supports
            .iter()
            .find(|e| e.supported == v && !e.structural)
    }

    /// The adjacency matrix exactly as the paper's tables draw it: rows are supported,
    /// columns supporting, the scene root first; the root and the structure layer are joined
    /// both ways, and every object row has a one under its supporter (NOTES 8).
    #[must_use]
    pub fn adjacency(&self) -> Vec<Vec<u8>> {
        let n = self.vertices.len();
        let mut m = vec![vec![0u8; n]; n];
        for v in &self.vertices {
            if v.kind.is_structure() && v.id < n {
                m[0][v.id] = 1;
                m[v.id][0] = 1;
            }
        }
        for e in &self.supports {
            if !e.structural && e.supported < n && e.supporter < n {
                m[e.supported][e.supporter] = 1;
            }
        }
        m
    }

    /// The labels of the adjacency matrix's rows and columns: each vertex's class.
    #[must_use]
    pub fn labels(&self) -> Vec<String> {
        self.vertices.iter().map(|v| v.class.clone()).collect()
    }
}
