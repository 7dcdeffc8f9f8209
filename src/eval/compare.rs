//! Comparing a predicted scene graph with the ground truth: vertex matching, support
//! accuracy, the paper's graph measures, triplet precision and recall, and graph edit
//! distance.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::frame::support::SupportType;
use crate::graph::{SceneGraph, SupportEdge, VertexKind};

use super::measures;
use super::support::SupportScore;

/// Options of the comparison.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CompareConfig {
    /// Vertices without a shared instance id match by 2D box IoU at least this.
    pub iou_threshold: f64,
    /// The paper's corner rule: an object hung on a wall is right with any wall.
    pub either_wall: bool,
    /// The paper's rule for objects with no neighbour in the image: they count as supported
    /// by a hidden surface, so a hidden supporter is right for them too.
    pub lonely_hidden: bool,
}

impl Default for CompareConfig {
    fn default() -> Self {
        Self {
            iou_threshold: 0.5,
            either_wall: false,
            lonely_hidden: false,
        }
    }
}

/// The union vertex set: each entry is (prediction vertex, ground-truth vertex), either
/// missing where a vertex has no partner (the other graph has no vertex there).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VertexMatch {
    pub pairs: Vec<(Option<usize>, Option<usize>)>,
}

fn iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = w * h;
    let union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
    if union > 0.0 { inter / union } else { 0.0 }
}

/// Matches vertices: the roots; the hidden vertices; vertices with the same instance id
/// (both graphs built on label regions); then the rest by box IoU, best first, above the
/// threshold; an unseen floor (no region) matches an unseen floor.
#[must_use]
pub fn match_vertices(pred: &SceneGraph, gt: &SceneGraph, cfg: &CompareConfig) -> VertexMatch {
    let mut used_p = vec![false; pred.vertices.len()];
    let mut used_g = vec![false; gt.vertices.len()];
    let mut pairs = Vec::new();
    let pair = |p: usize,
                g: usize,
                pairs: &mut Vec<(Option<usize>, Option<usize>)>,
                up: &mut [bool],
                ug: &mut [bool]| {
        up[p] = true;
        ug[g] = true;
        pairs.push((Some(p), Some(g)));
    };
    for (g, gv) in gt.vertices.iter().enumerate() {
        let found = pred.vertices.iter().enumerate().find(|(p, pv)| {
            !used_p[*p]
                && match gv.kind {
                    VertexKind::Root => pv.kind == VertexKind::Root,
                    VertexKind::Hidden => pv.kind == VertexKind::Hidden,
                    VertexKind::Floor if gv.region.is_none() => {
                        pv.kind == VertexKind::Floor && pv.region.is_none()
                    }
                    _ => gv.instance.is_some() && pv.instance == gv.instance,
                }
        });
        if let Some((p, _)) = found {
            pair(p, g, &mut pairs, &mut used_p, &mut used_g);
        }
    }
    let mut candidates: Vec<(f64, usize, usize)> = Vec::new();
    for (g, gv) in gt.vertices.iter().enumerate().filter(|(g, _)| !used_g[*g]) {
        for (p, pv) in pred
            .vertices
            .iter()
            .enumerate()
            .filter(|(p, _)| !used_p[*p])
        {
            if let (Some(a), Some(b)) = (gv.bbox, pv.bbox) {
                let v = iou(a, b);
                if v >= cfg.iou_threshold {
                    candidates.push((v, p, g));
                }
            }
        }
    }
    candidates.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    for (_, p, g) in candidates {
        if !used_p[p] && !used_g[g] {
            pair(p, g, &mut pairs, &mut used_p, &mut used_g);
        }
    }
    pairs.sort_by_key(|(p, g)| (g.unwrap_or(usize::MAX), p.unwrap_or(usize::MAX)));
    for (p, used) in used_p.iter().enumerate() {
        if !used {
            pairs.push((Some(p), None));
        }
    }
    for (g, used) in used_g.iter().enumerate() {
        if !used {
            pairs.push((None, Some(g)));
        }
    }
    VertexMatch { pairs }
}

/// Everything measured on one frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    pub support: SupportScore,
    /// Support type confusion among matched objects with a right supporter: [truth][pred],
    /// 0 below, 1 behind.
    pub type_confusion: [[usize; 2]; 2],
    /// Per ground-truth class: (objects, right supporter).
    pub per_class: BTreeMap<String, (usize, usize)>,
    pub cheeger: f64,
    pub spectral: f64,
    pub naive: f64,
    /// Unit-cost graph edit distance: unmatched vertices, relabelled vertices, and support
    /// edges in one graph only (the XOR count on shared vertices).
    pub edit_distance: usize,
    /// Triplets (subject class, predicate, object class): matched count, predicted, truth.
    pub class_triplets: [usize; 3],
    /// Triplets over matched vertex pairs.
    pub vertex_triplets: [usize; 3],
    /// Per predicate over matched vertex pairs: (truth count, recalled).
    pub per_predicate: BTreeMap<String, (usize, usize)>,
    pub vertices: usize,
}

fn predicate(t: SupportType) -> &'static str {
    match t {
        SupportType::Below => "supported from below",
        SupportType::Behind => "supported from behind",
    }
}

/// Triplets of a graph, with vertex ids mapped by `index`.
fn triplets(
    g: &SceneGraph,
    index: &BTreeMap<usize, usize>,
) -> Vec<(String, String, String, usize, usize)> {
    let class = |v: usize| g.vertices.get(v).map_or(String::new(), |x| x.class.clone());
    let mut out: Vec<_> = g
        .supports
        .iter()
        .filter(|e| !e.structural)
        .map(|e| {
            (
                class(e.supported),
                predicate(e.support_type).to_owned(),
                class(e.supporter),
                index[&e.supported],
                index[&e.supporter],
            )
        })
        .collect();
    out.extend(g.relations.iter().map(|r| {
        (
            class(r.subject),
            r.relation.words().to_owned(),
            class(r.object),
            index[&r.subject],
            index[&r.object],
        )
    }));
    out
}

/// Size of the multiset intersection.
fn common<T: Ord + Clone>(mut a: Vec<T>, mut b: Vec<T>) -> usize {
    a.sort();
    b.sort();
    let (mut i, mut j, mut n) = (0, 0, 0);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Equal => {
                n += 1;
                i += 1;
                j += 1;
            }
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
        }
    }
    n
}

/// The one (non-structural) supporter edge of `v`; none when it has none or several.
fn sole_supporter(g: &SceneGraph, v: usize) -> Option<&SupportEdge> {
    let mut it = g
        .supports
        .iter()
        .filter(|e| e.supported == v && !e.structural);
    let first = it.next()?;
    it.next().is_none().then_some(first)
}

/// Why a graph cannot serve as ground truth for scoring: a vertex supporting itself, a
/// vertex with several supporters, or a support cycle (each makes "the" supporter of an
/// object undefined). Empty when it can.
#[must_use]
pub fn ground_truth_problems(g: &SceneGraph) -> Vec<String> {
    let n = g.vertices.len();
    let name = |v: usize| {
        g.vertices
            .get(v)
            .map_or_else(|| format!("vertex {v}"), |x| format!("{} ({v})", x.class))
    };
    let mut out = Vec::new();
    let kind = |v: usize| g.vertices.get(v).map(|x| x.kind);
    let roots = (0..n)
        .filter(|&v| kind(v) == Some(VertexKind::Root))
        .count();
    if roots != 1 {
        out.push(format!("{roots} scene roots (a graph has one)"));
    }
    let mut supporter: Vec<Option<usize>> = vec![None; n];
    let mut count = vec![0usize; n];
    for e in g.supports.iter().filter(|e| !e.structural) {
        if e.supported >= n {
            continue;
        }
        // The root and the hidden vertex hold the structure layer and hidden support by
        // structural edges; as one end of a support relation they are a broken file.
        if kind(e.supporter) == Some(VertexKind::Root)
            || kind(e.supported) == Some(VertexKind::Root)
        {
            out.push(format!(
                "{} is supported by {}: the scene root is in no support relation",
                name(e.supported),
                name(e.supporter)
            ));
            continue;
        }
        if e.supporter == e.supported {
            out.push(format!("{} supports itself", name(e.supported)));
            continue;
        }
        count[e.supported] += 1;
        supporter[e.supported] = Some(e.supporter);
    }
    for (v, &k) in count.iter().enumerate() {
        if k > 1 {
            out.push(format!("{} has {k} supporters", name(v)));
        }
    }
    // Cycles along "supported by": 0 unvisited, 1 on the current path, 2 done.
    let mut state = vec![0u8; n];
    for start in 0..n {
        let mut path = Vec::new();
        let mut v = start;
        while v < n && state[v] == 0 {
            state[v] = 1;
            path.push(v);
            match supporter[v] {
                Some(s) => v = s,
                None => break,
            }
        }
        if v < n && state[v] == 1 && supporter[v].is_some() {
            let from = path.iter().position(|&x| x == v).unwrap_or(0);
            let names: Vec<String> = path[from..].iter().map(|&c| name(c)).collect();
            out.push(format!("support cycle: {}", names.join(" -> ")));
        }
        for x in path {
            state[x] = 2;
        }
    }
    out
}

/// Compares a prediction with the ground truth.
#[must_use]
pub fn compare(pred: &SceneGraph, gt: &SceneGraph, cfg: &CompareConfig) -> Comparison {
    let m = match_vertices(pred, gt, cfg);
    let n = m.pairs.len();
    let mut pi = BTreeMap::new();
    let mut gi = BTreeMap::new();
    for (k, (p, g)) in m.pairs.iter().enumerate() {
        if let Some(p) = p {
            pi.insert(*p, k);
        }
        if let Some(g) = g {
            gi.insert(*g, k);
        }
    }
    let (own_p, own_g) = (pred.adjacency(), gt.adjacency());
    let mp = measures::union_matrix(&own_p, &m.pairs.iter().map(|x| x.0).collect::<Vec<_>>());
    let mg = measures::union_matrix(&own_g, &m.pairs.iter().map(|x| x.1).collect::<Vec<_>>());
    let gm = measures::measure(&own_p, &own_g, &m.pairs);
    let mut c = Comparison {
        cheeger: gm.cheeger,
        spectral: gm.spectral,
        naive: gm.naive,
        vertices: n,
        ..Comparison::default()
    };
    // Support accuracy over the ground truth's objects.
    for gv in gt.vertices.iter().filter(|v| v.kind == VertexKind::Object) {
        let Some(te) = gt.supporter_of(gv.id) else {
            continue;
        };
        c.support.objects += 1;
        let e = c.per_class.entry(gv.class.clone()).or_insert((0, 0));
        e.0 += 1;
        let k = gi[&gv.id];
        let Some(p) = m.pairs[k].0 else { continue };
        // An object listed under several supporters is wrong, whichever of them is right.
        let Some(pe) = sole_supporter(pred, p) else {
            continue;
        };
        let right = |te: &crate::graph::SupportEdge| {
            pi.get(&pe.supporter) == gi.get(&te.supporter)
                || (cfg.either_wall
                    && te.support_type == SupportType::Behind
                    && gt.vertices[te.supporter].kind == VertexKind::Wall
                    && pred
                        .vertices
                        .get(pe.supporter)
                        .is_some_and(|v| v.kind == VertexKind::Wall))
                || (cfg.lonely_hidden
                    && gv.neighbours.is_empty()
                    && gv.region.is_some()
                    && pred
                        .vertices
                        .get(pe.supporter)
                        .is_some_and(|v| v.kind == VertexKind::Hidden))
        };
        // Any of the object's ground-truth supporters counts, with the type of the first
        // that matches (Silberman et al.'s evaluate_support_predictions).
        let matched = std::iter::once(te)
            .chain(gt.other_supports.iter().filter(|e| e.supported == gv.id))
            .find(|t| right(t));
        if let Some(te) = matched {
            c.support.correct += 1;
            e.1 += 1;
            let t = |s: SupportType| usize::from(s == SupportType::Behind);
            c.type_confusion[t(te.support_type)][t(pe.support_type)] += 1;
            if pe.support_type == te.support_type {
                c.support.correct_with_type += 1;
            }
        }
    }
    // Edit distance.
    let unmatched = m
        .pairs
        .iter()
        .filter(|(p, g)| p.is_none() || g.is_none())
        .count();
    let relabelled = m
        .pairs
        .iter()
        .filter(|(p, g)| matches!((p, g), (Some(p), Some(g)) if pred.vertices[*p].class != gt.vertices[*g].class))
        .count();
    let xor: usize = mp
        .iter()
        .zip(&mg)
        .map(|(a, b)| a.iter().zip(b).filter(|(x, y)| x != y).count())
        .sum();
    c.edit_distance = unmatched + relabelled + xor;
    // Triplets.
    let tp = triplets(pred, &pi);
    let tg = triplets(gt, &gi);
    let classes = |t: &[(String, String, String, usize, usize)]| {
        t.iter()
            .map(|x| (x.0.clone(), x.1.clone(), x.2.clone()))
            .collect::<Vec<_>>()
    };
    let vertices = |t: &[(String, String, String, usize, usize)]| {
        t.iter()
            .map(|x| (x.3, x.1.clone(), x.4))
            .collect::<Vec<_>>()
    };
    c.class_triplets = [common(classes(&tp), classes(&tg)), tp.len(), tg.len()];
    c.vertex_triplets = [common(vertices(&tp), vertices(&tg)), tp.len(), tg.len()];
    let pv = vertices(&tp);
    for t in vertices(&tg) {
        let e = c.per_predicate.entry(t.1.clone()).or_insert((0, 0));
        e.0 += 1;
        if pv.contains(&t) {
            e.1 += 1;
        }
    }
    c
}

/// Precision, recall and F1 of [matched, predicted, truth] counts (0 where undefined).
#[must_use]
pub fn precision_recall_f1(t: [usize; 3]) -> (f64, f64, f64) {
    let p = if t[1] > 0 {
        t[0] as f64 / t[1] as f64
    } else {
        0.0
    };
    let r = if t[2] > 0 {
        t[0] as f64 / t[2] as f64
    } else {
        0.0
    };
    let f = if p + r > 0.0 {
        2.0 * p * r / (p + r)
    } else {
        0.0
    };
    (p, r, f)
}

/// Each support edge of a prediction judged against the ground truth, for drawing: the
/// prediction's edges that are right and wrong, and the ground truth's edges the prediction
/// misses, in the prediction's vertex ids (where both ends have a partner there).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct EdgeJudgements {
    /// (supporter, supported) pairs in the prediction.
    pub right: Vec<(usize, usize)>,
    pub wrong: Vec<(usize, usize)>,
    pub missing: Vec<(usize, usize)>,
}

/// Judges every non-structural support edge of `pred` against `gt`: an edge is right when
/// the supported vertex's partner in the ground truth has the supporter's partner as its
/// supporter (the type aside).
#[must_use]
pub fn judge_edges(pred: &SceneGraph, gt: &SceneGraph, cfg: &CompareConfig) -> EdgeJudgements {
    let m = match_vertices(pred, gt, cfg);
    let mut g_of_p = BTreeMap::new();
    let mut p_of_g = BTreeMap::new();
    for (p, g) in &m.pairs {
        if let (Some(p), Some(g)) = (p, g) {
            g_of_p.insert(*p, *g);
            p_of_g.insert(*g, *p);
        }
    }
    let mut out = EdgeJudgements::default();
    for e in pred.supports.iter().filter(|e| !e.structural) {
        let truth = g_of_p
            .get(&e.supported)
            .and_then(|g| gt.supporter_of(*g))
            .map(|t| t.supporter);
        let right = truth.is_some() && truth == g_of_p.get(&e.supporter).copied();
        if right {
            out.right.push((e.supporter, e.supported));
        } else {
            out.wrong.push((e.supporter, e.supported));
        }
    }
    for t in gt.supports.iter().filter(|e| !e.structural) {
        if let (Some(&s), Some(&d)) = (p_of_g.get(&t.supporter), p_of_g.get(&t.supported))
            && !out.right.contains(&(s, d))
        {
            out.missing.push((s, d));
        }
    }
    out
}
