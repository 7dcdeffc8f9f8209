//! Validation of a scene graph: what an annotator must fix before a graph is ground truth.

use serde::{Deserialize, Serialize};

use super::model::{SceneGraph, VertexKind};

/// One problem, with the vertices involved (the GUI selects them).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Problem {
    pub message: String,
    pub vertices: Vec<usize>,
}

/// Every problem of a graph: support cycles, objects without a supporter or with several, a
/// supporter or supported vertex that does not exist, self-support, two floors, a root that
/// is not vertex 0.
#[must_use]
pub fn validate(g: &SceneGraph) -> Vec<Problem> {
    let mut out = Vec::new();
    let n = g.vertices.len();
    let p = |message: String, vertices: Vec<usize>| Problem { message, vertices };
    if g.vertices
        .first()
        .is_none_or(|v| v.kind != VertexKind::Root)
    {
        out.push(p("vertex 0 is not the scene root".into(), vec![]));
    }
    for (k, v) in g.vertices.iter().enumerate() {
        if v.id != k {
            out.push(p(
                format!("vertex at position {k} has id {}", v.id),
                vec![k],
            ));
        }
    }
    let floors: Vec<usize> = g
        .vertices
        .iter()
        .filter(|v| v.kind == VertexKind::Floor)
        .map(|v| v.id)
        .collect();
    if floors.len() > 1 {
        out.push(p(format!("{} floors", floors.len()), floors));
    }
    let mut supporters: Vec<Vec<usize>> = vec![Vec::new(); n];
    for e in &g.supports {
        if e.supporter >= n || e.supported >= n {
            out.push(p(
                format!(
                    "support {} -> {} names a vertex that does not exist ({n} vertices)",
                    e.supporter, e.supported
                ),
                vec![],
            ));
            continue;
        }
        if e.supporter == e.supported {
            out.push(p(
                format!("{} supports itself", g.vertices[e.supported].class),
                vec![e.supported],
            ));
            continue;
        }
        if g.vertices[e.supporter].kind == VertexKind::Root
            || g.vertices[e.supported].kind == VertexKind::Root
        {
            out.push(p(
                "the scene root takes part in a support edge".into(),
                vec![0],
            ));
            continue;
        }
        if !e.structural {
            supporters[e.supported].push(e.supporter);
        }
    }
    for v in &g.vertices {
        if v.kind != VertexKind::Object {
            continue;
        }
        match supporters[v.id].len() {
            0 => out.push(p(
                format!("{} ({}) has no supporter", v.class, v.id),
                vec![v.id],
            )),
            1 => {}
            k => out.push(p(
                format!("{} ({}) has {k} supporters", v.class, v.id),
                vec![v.id],
            )),
        }
    }
    // Cycles along "supported by".
    let mut state = vec![0u8; n];
    for start in 0..n {
        if state[start] != 0 {
            continue;
        }
        let mut path = Vec::new();
        let mut v = start;
        loop {
            if state[v] == 2 {
                break;
            }
            if state[v] == 1 {
                let from = path.iter().position(|&x| x == v).unwrap_or(0);
                let cycle: Vec<usize> = path[from..].to_vec();
                let names: Vec<&str> = cycle
                    .iter()
                    .map(|&c| g.vertices[c].class.as_str())
                    .collect();
                out.push(p(format!("support cycle: {}", names.join(" -> ")), cycle));
                break;
            }
            state[v] = 1;
            path.push(v);
            match supporters[v].first() {
                Some(&s) => v = s,
                None => break,
            }
        }
        for x in path {
            state[x] = 2;
        }
    }
    out
}
