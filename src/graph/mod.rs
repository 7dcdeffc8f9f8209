//! The semantic scene graph (the paper's Section 5): a root for the scene type, a structure
//! layer (floor, walls, ceiling, hidden), and the objects, with support edges, relative
//! positions and colour attributes; its construction (Algorithm 1), validation and files.

pub mod build;
pub mod export;
pub mod file;
pub mod model;
pub mod relations;
pub mod schema;
pub mod validate;

pub use build::{GraphConfig, build_graph};
pub use model::{Relation, RelationEdge, SceneGraph, SupportEdge, Vertex, VertexKind};
pub use validate::{Problem, validate};
