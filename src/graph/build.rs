//! Scene graph construction, the paper's Algorithm 1: the root is the scene type; the
//! structure layer (floor, walls, ceiling, and a hidden vertex when something needs it) hangs
//! from the root; breadth-first from the root, each vertex takes as children the objects it
//! supports; objects not reached go under the hidden vertex. Walls are supported by the floor
//! and the ceiling by a wall, by default. Then the relative positions among the objects.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::frame::classes::ClassList;
use crate::frame::support::SupportType;
use crate::geometry::Alignment;
use crate::regions::Region;
use crate::regions::truth::RegionSupporter;

use super::model::{FrameRef, Provenance, SceneGraph, SupportEdge, Vertex, VertexKind};
use super::relations::{ViewBox, relative_positions};

/// Settings of the construction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GraphConfig {
    /// Objects closer than this (box to box, metres) get relative positions even when they
    /// are not neighbours in the image.
    pub relation_distance: f64,
    /// Tolerance of the "above" rule for depth noise, metres.
    pub above_tolerance: f64,
}

impl Default for GraphConfig {
    fn default() -> Self {
        Self {
            relation_distance: 0.5,
            above_tolerance: 0.05,
        }
    }
}

/// What the construction needs of one region.
#[derive(Clone, Debug, PartialEq)]
pub struct GraphObject {
    pub region: usize,
    pub instance: Option<u16>,
    /// Working class id.
    pub class: u16,
    pub supporter: RegionSupporter,
    pub colour: Option<String>,
    pub bbox: Option<[f64; 4]>,
    pub z_range: Option<[f64; 2]>,
    pub box_min: Option<[f64; 3]>,
    pub box_max: Option<[f64; 3]>,
    /// The box in the viewer's frame, for relative positions.
    pub view: Option<ViewBox>,
    /// Regions adjacent in the image.
    pub neighbours: Vec<usize>,
}

/// The objects of a frame's regions with their classes, supporters and colours (all indexed
/// by region id). The viewer's frame turns room coordinates about the vertical so that z
/// points along the camera's view across the floor.
#[must_use]
pub fn objects_from_regions(
    regions: &[Region],
    classes: &[u16],
    supporters: &[RegionSupporter],
    colours: &[Option<String>],
    alignment: &Alignment,
) -> Vec<GraphObject> {
    let rot = alignment.rotation();
    let forward = rot * nalgebra::Vector3::new(0.0, 0.0, 1.0);
    let camera = alignment.to_room([0.0, 0.0, 0.0]);
    let (fx, fz) = {
        let n = forward.x.hypot(forward.z).max(1e-9);
        (forward.x / n, forward.z / n)
    };
    // The camera's own x axis, across the floor: the viewer's right.
    let right = rot * nalgebra::Vector3::new(1.0, 0.0, 0.0);
    let (rx, rz) = {
        let n = right.x.hypot(right.z).max(1e-9);
        (right.x / n, right.z / n)
    };
    regions
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let mut view = None;
            let mut z_range = None;
            if !r.points.is_empty() {
                let mut axes: [Vec<f64>; 3] = Default::default();
                let mut depth = Vec::new();
                for p in r.points.iter().step_by((r.points.len() / 2000).max(1)) {
                    let (x, y, z) = (
                        f64::from(p[0]) - camera[0],
                        f64::from(p[1]),
                        f64::from(p[2]) - camera[2],
                    );
                    axes[0].push(rx * x + rz * z);
                    axes[1].push(y);
                    axes[2].push(fx * x + fz * z);
                    let q = [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])];
                    depth.push(
                        ((q[0] - camera[0]).powi(2)
                            + (q[1] - camera[1]).powi(2)
                            + (q[2] - camera[2]).powi(2))
                        .sqrt(),
                    );
                }
                // The 2nd and 98th percentiles, by selection: the values a sort would put
                // at those places, without sorting.
                let pcts = |v: &mut Vec<f64>| {
                    let at = |q: f64| ((v.len() - 1) as f64 * q).round() as usize;
                    let (lo, hi) = (at(0.02), at(0.98));
                    let (_, low, above) = v.select_nth_unstable_by(lo, f64::total_cmp);
                    let low = *low;
                    let high = match hi.checked_sub(lo + 1) {
                        Some(k) => *above.select_nth_unstable_by(k, f64::total_cmp).1,
                        None => low,
                    };
                    (low, high)
                };
                let mut min = [0.0; 3];
                let mut max = [0.0; 3];
                for a in 0..3 {
                    (min[a], max[a]) = pcts(&mut axes[a]);
                }
                view = Some(ViewBox { min, max });
                let (near, far) = pcts(&mut depth);
                z_range = Some([near, far]);
            }
            let finite = |v: [f64; 3]| v.iter().all(|x| x.is_finite()).then_some(v);
            GraphObject {
                region: r.id,
                // Instance 0 is NYUv2's "unlabelled": a region made by the annotator (a
                // split piece, a drawn object) names no instance of the labels.
                instance: (r.source == crate::regions::RegionSource::Labels)
                    .then(|| u16::try_from(r.origin).ok())
                    .flatten()
                    .filter(|&i| i != 0),
                class: classes.get(k).copied().unwrap_or(r.class),
                supporter: supporters
                    .get(k)
                    .copied()
                    .unwrap_or(RegionSupporter::Unknown),
                colour: colours.get(k).cloned().flatten(),
                bbox: Some([r.bbox.x0, r.bbox.y0, r.bbox.x1, r.bbox.y1]),
                z_range,
                box_min: finite(r.min),
                box_max: finite(r.max),
                view,
                neighbours: r.neighbours.clone(),
            }
        })
        .collect()
}

fn kind_of(class: &str) -> VertexKind {
    match class {
        "floor" => VertexKind::Floor,
        "wall" => VertexKind::Wall,
        "ceiling" => VertexKind::Ceiling,
        _ => VertexKind::Object,
    }
}

/// Builds the scene graph of a frame (Algorithm 1).
#[must_use]
pub fn build_graph(
    frame: FrameRef,
    scene_type: &str,
    objects: &[GraphObject],
    cfg: &GraphConfig,
) -> SceneGraph {
    let cl = ClassList::builtin();
    let name = |c: u16| cl.working_name(c).to_owned();
    let vertex = |id: usize, kind: VertexKind, o: Option<&GraphObject>, class: String| Vertex {
        id,
        kind,
        class,
        colour: o.and_then(|o| o.colour.clone()),
        region: o.map(|o| o.region),
        instance: o.and_then(|o| o.instance),
        bbox: o.and_then(|o| o.bbox),
        z_range: o.and_then(|o| o.z_range),
        box_min: o.and_then(|o| o.box_min),
        box_max: o.and_then(|o| o.box_max),
        neighbours: Vec::new(),
    };
    let mut vertices = vec![vertex(0, VertexKind::Root, None, scene_type.to_owned())];
    // The vertex of each region, once created.
    let mut of_region: std::collections::BTreeMap<usize, usize> = std::collections::BTreeMap::new();
    // Structure layer: floors, walls, ceilings in region order; a floor vertex even if none
    // is seen (everything stands on it).
    for kind in [VertexKind::Floor, VertexKind::Wall, VertexKind::Ceiling] {
        for o in objects
            .iter()
            .filter(|o| kind_of(cl.working_name(o.class)) == kind)
        {
            let id = vertices.len();
            vertices.push(vertex(id, kind, Some(o), name(o.class)));
            of_region.insert(o.region, id);
        }
        if kind == VertexKind::Floor && vertices.len() == 1 {
            vertices.push(vertex(1, VertexKind::Floor, None, "floor".into()));
        }
    }
    let floor = 1;
    let mut supports = Vec::new();
    let first_wall = vertices
        .iter()
        .find(|v| v.kind == VertexKind::Wall)
        .map(|v| v.id);
    for v in &vertices {
        match v.kind {
            VertexKind::Wall => supports.push(SupportEdge {
                supporter: floor,
                supported: v.id,
                support_type: SupportType::Below,
                structural: true,
            }),
            VertexKind::Ceiling => {
                if let Some(w) = first_wall {
                    supports.push(SupportEdge {
                        supporter: w,
                        supported: v.id,
                        support_type: SupportType::Behind,
                        structural: true,
                    });
                }
            }
            _ => {}
        }
    }
    // Breadth-first from the structure layer over "supported by".
    let by_region: std::collections::BTreeMap<usize, &GraphObject> =
        objects.iter().map(|o| (o.region, o)).collect();
    let is_object = |o: &GraphObject| kind_of(cl.working_name(o.class)) == VertexKind::Object;
    let mut queue: VecDeque<usize> = vertices.iter().skip(1).map(|v| v.id).collect();
    let mut region_of_vertex: std::collections::BTreeMap<usize, usize> =
        of_region.iter().map(|(r, v)| (*v, *r)).collect();
    let mut hidden_objects: Vec<(&GraphObject, SupportType)> = Vec::new();
    let mut pending: Vec<&GraphObject> = objects.iter().filter(|o| is_object(o)).collect();
    loop {
        while let Some(parent) = queue.pop_front() {
            let parent_region = region_of_vertex.get(&parent).copied();
            let (children, rest): (Vec<&GraphObject>, Vec<&GraphObject>) =
                pending.into_iter().partition(|o| match o.supporter {
                    RegionSupporter::Region { region, .. } => Some(region) == parent_region,
                    _ => false,
                });
            pending = rest;
            for o in children {
                let id = vertices.len();
                vertices.push(vertex(id, VertexKind::Object, Some(o), name(o.class)));
                of_region.insert(o.region, id);
                region_of_vertex.insert(id, o.region);
                let t = o.supporter.support_type().unwrap_or(SupportType::Below);
                supports.push(SupportEdge {
                    supporter: parent,
                    supported: id,
                    support_type: t,
                    structural: false,
                });
                queue.push_back(id);
            }
        }
        // Objects on a hidden supporter, or not reached (supporter unknown, not a region, or
        // in a cycle): one of them goes under the hidden vertex, and the search goes on from
        // it. The choice must not depend on how regions are numbered (NYUv2's toolbox and a
        // frame folder number the same objects differently): the lowest object in the room
        // (then the one lowest in the image, then leftmost).
        let unreached = |o: &GraphObject| !matches!(o.supporter, RegionSupporter::Region { region, .. } if by_region.contains_key(&region) && region != o.region);
        let lowest = |a: &&GraphObject, b: &&GraphObject| {
            let key = |o: &GraphObject| {
                let b = o.bbox.unwrap_or([0.0; 4]);
                [o.box_min.map_or(f64::INFINITY, |m| m[1]), -b[3], b[0], b[1]]
            };
            let (ka, kb) = (key(a), key(b));
            ka.iter()
                .zip(&kb)
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
                .then(a.region.cmp(&b.region))
        };
        let choose = |pool: &[&GraphObject]| {
            pool.iter()
                .enumerate()
                .min_by(|(_, a), (_, b)| lowest(a, b))
                .map(|(k, _)| k)
        };
        let without: Vec<usize> = (0..pending.len())
            .filter(|&k| unreached(pending[k]))
            .collect();
        let pos = if without.is_empty() {
            choose(&pending)
        } else {
            let pool: Vec<&GraphObject> = without.iter().map(|&k| pending[k]).collect();
            choose(&pool).map(|k| without[k])
        };
        let Some(pos) = pos else {
            break;
        };
        let o = pending.remove(pos);
        let t = o.supporter.support_type().unwrap_or(SupportType::Below);
        hidden_objects.push((o, t));
        let id = vertices.len();
        vertices.push(vertex(id, VertexKind::Object, Some(o), name(o.class)));
        of_region.insert(o.region, id);
        region_of_vertex.insert(id, o.region);
        queue.push_back(id);
    }
    // The hidden vertex joins the structure layer after the floor, walls and ceiling; ids
    // of the objects after it shift by one.
    if !hidden_objects.is_empty() {
        let at = vertices
            .iter()
            .position(|v| v.kind == VertexKind::Object)
            .unwrap_or(vertices.len());
        let shift = |v: usize| if v >= at { v + 1 } else { v };
        for e in &mut supports {
            e.supporter = shift(e.supporter);
            e.supported = shift(e.supported);
        }
        for v in &mut vertices {
            v.id = shift(v.id);
        }
        for id in of_region.values_mut() {
            *id = shift(*id);
        }
        vertices.insert(at, vertex(at, VertexKind::Hidden, None, "hidden".into()));
        for (o, t) in &hidden_objects {
            supports.push(SupportEdge {
                supporter: at,
                supported: of_region[&o.region],
                support_type: *t,
                structural: false,
            });
        }
    }
    supports.sort_by_key(|e| (e.supported, e.supporter));
    for o in objects {
        if let Some(&v) = of_region.get(&o.region) {
            let mut n: Vec<usize> = o
                .neighbours
                .iter()
                .filter_map(|r| of_region.get(r).copied())
                .collect();
            n.sort_unstable();
            n.dedup();
            vertices[v].neighbours = n;
        }
    }
    // Relative positions among the objects that are near each other.
    let boxes: Vec<(usize, ViewBox)> = objects
        .iter()
        .filter(|o| is_object(o))
        .filter_map(|o| Some((of_region[&o.region], o.view?)))
        .collect();
    let view_of: std::collections::BTreeMap<usize, (&GraphObject, ViewBox)> = objects
        .iter()
        .filter_map(|o| Some((of_region.get(&o.region).copied()?, (o, o.view?))))
        .collect();
    let near = |a: usize, b: usize| match (view_of.get(&a), view_of.get(&b)) {
        (Some((oa, ba)), Some((ob, bb))) => {
            oa.neighbours.contains(&ob.region) || ba.distance(bb) <= cfg.relation_distance
        }
        _ => false,
    };
    let relations = relative_positions(&boxes, &near, cfg.above_tolerance);
    SceneGraph {
        frame,
        scene_type: scene_type.to_owned(),
        vertices,
        supports,
        other_supports: Vec::new(),
        relations,
        provenance: Provenance::default(),
    }
}

/// The graph of an inference: classes, supporters and colours as inferred, with provenance.
#[must_use]
pub fn from_inference(
    frame: &crate::frame::Frame,
    analysis: &crate::geometry::FrameAnalysis,
    regions: &[Region],
    inference: &crate::support::energy::FrameInference,
    cfg: &GraphConfig,
) -> SceneGraph {
    let cl = ClassList::builtin();
    let classes: Vec<u16> = inference.regions.iter().map(|r| r.class).collect();
    let supporters: Vec<RegionSupporter> = inference.regions.iter().map(|r| r.supporter).collect();
    let colours: Vec<Option<String>> = inference
        .regions
        .iter()
        .map(|r| Some(r.colour.clone()).filter(|c| !c.is_empty()))
        .collect();
    let objects = objects_from_regions(
        regions,
        &classes,
        &supporters,
        &colours,
        &analysis.alignment,
    );
    let scene = cl
        .scene_types
        .get(inference.scene_type)
        .cloned()
        .unwrap_or_else(|| "other".into());
    let mut g = build_graph(frame_ref(frame), &scene, &objects, cfg);
    g.provenance.inferred_by = Some(format!(
        "support-graph {} ({:?})",
        env!("CARGO_PKG_VERSION"),
        inference.method
    ));
    g.provenance.oracle = inference.oracle();
    g
}

/// The ground-truth graph of an annotated frame: label classes, annotated supporters and
/// colours, the frame's own scene type.
#[must_use]
pub fn from_truth(f: &crate::regions::PreparedFrame, cfg: &GraphConfig) -> SceneGraph {
    let cl = ClassList::builtin();
    let classes: Vec<u16> = f.regions.iter().map(|r| r.class).collect();
    let colours: Vec<Option<String>> = f
        .colours
        .iter()
        .map(|c| c.and_then(|c| cl.colours.get(c).cloned()))
        .collect();
    let objects = objects_from_regions(
        &f.regions,
        &classes,
        &f.supporters,
        &colours,
        &f.analysis.alignment,
    );
    let scene = f
        .frame
        .scene_type
        .and_then(|s| cl.scene_types.get(s).cloned())
        .unwrap_or_else(|| "other".into());
    let mut g = build_graph(frame_ref(&f.frame), &scene, &objects, cfg);
    g.other_supports = other_supports(&g, &f.alternatives);
    g
}

/// The graph's edges for further ground-truth supporters of regions ([`SceneGraph::other_supports`]):
/// region ids become vertex ids; a supporter without a vertex is left out.
#[must_use]
pub fn other_supports(
    g: &SceneGraph,
    alternatives: &[(usize, RegionSupporter)],
) -> Vec<SupportEdge> {
    let vertex_of = |r: usize| {
        g.vertices
            .iter()
            .find(|v| v.region == Some(r))
            .map(|v| v.id)
    };
    let hidden = g
        .vertices
        .iter()
        .find(|v| v.kind == VertexKind::Hidden)
        .map(|v| v.id);
    alternatives
        .iter()
        .filter_map(|&(region, s)| {
            let supported = vertex_of(region)?;
            let (supporter, support_type) = match s {
                RegionSupporter::Region {
                    region,
                    support_type,
                } => (vertex_of(region)?, support_type),
                RegionSupporter::Hidden { support_type } => (hidden?, support_type),
                RegionSupporter::Floor | RegionSupporter::Unknown => return None,
            };
            Some(SupportEdge {
                supporter,
                supported,
                support_type,
                structural: false,
            })
        })
        .collect()
}

/// Which frame a graph of `frame` belongs to.
pub(crate) fn frame_ref(frame: &crate::frame::Frame) -> FrameRef {
    FrameRef {
        dataset: frame.source.dataset.clone(),
        index: frame.source.index,
        name: frame.source.name.clone(),
    }
}
