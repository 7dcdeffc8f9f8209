//! The JSON Schema of `*.graph.json` (draft 2020-12), written to `assets/graph.schema.json`
//! by `support-graph assets graph-schema`.

use serde_json::{Value, json};

use crate::frame::classes::ClassList;

use super::model::{GRAPH_FORMAT, GRAPH_VERSION};

/// The schema, with the class list's names, scene types and colours as enumerations.
#[must_use]
pub fn graph_schema() -> Value {
    let cl = ClassList::builtin();
    let mut classes: Vec<String> = cl.working.iter().map(|c| c.name.clone()).collect();
    classes.push("hidden".into());
    classes.extend(cl.scene_types.iter().cloned());
    let support_edge = json!({
        "type": "object",
        "additionalProperties": false,
        "required": ["supporter", "supported", "type"],
        "properties": {
            "supporter": {"type": "integer", "minimum": 0},
            "supported": {"type": "integer", "minimum": 0},
            "type": {"enum": ["below", "behind"]},
            "structural": {"type": "boolean"}
        }
    });
    let vec3 = json!({"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3});
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://support-graph/assets/graph.schema.json",
        "title": "support-graph scene graph",
        "type": "object",
        "required": ["format", "version", "frame", "scene_type", "vertices", "supports", "adjacency"],
        "additionalProperties": false,
        "properties": {
            "format": {"const": GRAPH_FORMAT},
            "version": {"const": GRAPH_VERSION},
            "frame": {
                "type": "object",
                "additionalProperties": false,
                "required": ["dataset", "index", "name"],
                "properties": {
                    "dataset": {"type": "string"},
                    "index": {"type": "integer", "minimum": 0},
                    "name": {"type": "string"}
                }
            },
            "scene_type": {"enum": cl.scene_types},
            "vertices": {
                "type": "array",
                "description": "Vertex k has id k: the scene root first, then the structure layer, then the objects.",
                "items": {
                    "type": "object",
                    "additionalProperties": false,
                    "required": ["id", "kind", "class"],
                    "properties": {
                        "id": {"type": "integer", "minimum": 0},
                        "kind": {"enum": ["root", "floor", "wall", "ceiling", "hidden", "object"]},
                        "class": {"enum": classes},
                        "colour": {"enum": cl.colours},
                        "region": {"type": "integer", "minimum": 0},
                        "instance": {"type": "integer", "minimum": 1, "maximum": 65535},
                        "bbox": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4},
                        "z_range": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
                        "box_min": vec3,
                        "box_max": vec3,
                        "neighbours": {"type": "array", "items": {"type": "integer", "minimum": 0}}
                    }
                }
            },
            "supports": {
                "type": "array",
                "items": support_edge
            },
            "other_supports": {
                "type": "array",
                "description": "Ground truth only: further supporters of objects with several (NYUv2 support_labels rows beyond an object's first); a prediction naming any of them is right.",
                "items": support_edge
            },
            "relations": {
                "type": "array",
                "items": {
                    "type": "object",
                    "additionalProperties": false,
                    "required": ["subject", "relation", "object"],
                    "properties": {
                        "subject": {"type": "integer", "minimum": 0},
                        "relation": {"enum": ["above", "under", "behind", "in_front_of", "left_of", "right_of"]},
                        "object": {"type": "integer", "minimum": 0}
                    }
                }
            },
            "provenance": {
                "type": "object",
                "additionalProperties": false,
                "properties": {
                    "inferred_by": {"type": "string"},
                    "configuration": {},
                    "models": {"type": "string"},
                    "oracle": {"type": "string"},
                    "edited": {"type": "boolean"},
                    "verified": {"type": "boolean"},
                    "annotator": {"type": "string"},
                    "modified": {"type": "string"}
                }
            },
            "adjacency": {
                "type": "object",
                "additionalProperties": false,
                "required": ["labels", "rows"],
                "description": "Rows supported, columns supporting, the scene root first; root and structure layer joined both ways.",
                "properties": {
                    "labels": {"type": "array", "items": {"type": "string"}},
                    "rows": {"type": "array", "items": {"type": "array", "items": {"enum": [0, 1]}}}
                }
            }
        }
    })
}
