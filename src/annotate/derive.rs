//! An annotation from an inference and back: an annotation started from the inferred
//! supporters, classes and colours, the regions and held supports it stands for, the inference
//! taken in again, and its scene graph.

use crate::frame::Frame;
use crate::frame::classes::ClassList;
use crate::geometry::FrameAnalysis;
use crate::graph::build::{GraphConfig, build_graph, objects_from_regions, other_supports};
use crate::graph::model::{Provenance, RelationEdge, SceneGraph};
use crate::regions::truth::RegionSupporter;
use crate::regions::{FrameGeometry, Region, RegionConfig, RegionSource, build_region, finish};
use crate::support::energy::{FrameInference, HeldSupport};

use super::model::{AnnotatedObject, Annotation, RegionBasis};
use super::pixels::pixels_of;

/// The regions an annotation stands for and which object each came from.
#[derive(Clone, Debug, Default)]
pub struct Derived {
    pub regions: Vec<Region>,
    /// `object_of[k]`: the object of region `k`.
    pub object_of: Vec<usize>,
    /// `region_of[o]`: the region of object `o` (none when deleted or empty).
    pub region_of: Vec<Option<usize>>,
    /// Objects that have no pixels left (a box over other objects only).
    pub empty: Vec<usize>,
}

impl Annotation {
    /// An annotation that starts from an inference over `regions`.
    #[must_use]
    pub fn from_inference(frame: &Frame, regions: &[Region], inference: &FrameInference) -> Self {
        let cl = ClassList::builtin();
        let objects = regions
            .iter()
            .map(|r| {
                let ri = inference.regions.get(r.id);
                AnnotatedObject {
                    parts: vec![r.id],
                    drawn_box: None,
                    class: ri.map_or(r.class, |x| x.class),
                    colour: ri.map(|x| x.colour.clone()).filter(|c| !c.is_empty()),
                    supporter: ri.map_or(RegionSupporter::Unknown, |x| x.supporter),
                    other_supporters: Vec::new(),
                    class_held: false,
                    supporter_held: false,
                    deleted: false,
                    added: Vec::new(),
                    removed: Vec::new(),
                }
            })
            .collect();
        // The dataset's scene type where it has one (NYUv2's sceneTypes, a folder's
        // frame.json), else the scene classifier's.
        Self::new(
            frame,
            RegionBasis::guess(regions, frame.width(), frame.height()),
            frame
                .scene_type
                .and_then(|s| cl.scene_types.get(s))
                .or_else(|| cl.scene_types.get(inference.scene_type))
                .cloned(),
            objects,
            Provenance {
                inferred_by: Some(format!(
                    "support-graph {} ({:?})",
                    env!("CARGO_PKG_VERSION"),
                    inference.method
                )),
                ..Provenance::default()
            },
        )
    }

    /// An annotation that starts from the regions' own classes and the given supporters
    /// (ground truth, or unknown for a frame nobody has annotated).
    #[must_use]
    pub fn from_regions(
        frame: &Frame,
        regions: &[Region],
        supporters: &[RegionSupporter],
        colours: &[Option<String>],
    ) -> Self {
        let cl = ClassList::builtin();
        let objects = regions
            .iter()
            .map(|r| AnnotatedObject {
                parts: vec![r.id],
                drawn_box: None,
                class: r.class,
                colour: colours.get(r.id).cloned().flatten(),
                supporter: supporters
                    .get(r.id)
                    .copied()
                    .unwrap_or(RegionSupporter::Unknown),
                other_supporters: Vec::new(),
                class_held: false,
                supporter_held: false,
                deleted: false,
                added: Vec::new(),
                removed: Vec::new(),
            })
            .collect();
        Self::new(
            frame,
            RegionBasis::guess(regions, frame.width(), frame.height()),
            frame
                .scene_type
                .and_then(|s| cl.scene_types.get(s).cloned()),
            objects,
            Provenance::default(),
        )
    }

    /// The annotation with the dataset's further supporters of its regions (NYUv2's second
    /// supporters, [`crate::regions::PreparedFrame::alternatives`]: (region, supporter) over
    /// the regions it started from, one object per region), each object's own supporter left
    /// out.
    #[must_use]
    pub fn with_other_supporters(mut self, alternatives: &[(usize, RegionSupporter)]) -> Self {
        for &(region, s) in alternatives {
            let Some(o) = self.objects.get_mut(region) else {
                continue;
            };
            if o.parts != [region] || o.supporter.same_target(&s) {
                continue;
            }
            if !o.other_supporters.iter().any(|x| x.same_target(&s)) {
                o.other_supporters.push(s);
            }
        }
        self
    }

    /// The regions the objects stand for: an object of one region keeps it as it is; merged,
    /// drawn, cut and painted objects are rebuilt from their pixels. Region ids are
    /// renumbered in object order; supporters map through [`Derived::region_of`].
    #[must_use]
    pub fn derive(&self, frame: &Frame, analysis: &FrameAnalysis, base: &[Region]) -> Derived {
        let w = frame.width() as usize;
        let n_pixels = frame.depth.metres.len();
        let n_classes = ClassList::builtin().working.len();
        let taken = self.parts_taken(base, n_pixels);
        let geo = FrameGeometry {
            cloud: &analysis.cloud,
            normals: &analysis.normals,
            alignment: &analysis.alignment,
        };
        let mut out = Derived {
            region_of: vec![None; self.objects.len()],
            ..Derived::default()
        };
        for (k, o) in self.live_objects() {
            let one_hot = || {
                let mut p = vec![0.0f32; n_classes];
                if let Some(x) = p.get_mut(usize::from(o.class).saturating_sub(1)) {
                    *x = 1.0;
                }
                p
            };
            let unchanged = o.added.is_empty() && o.removed.is_empty();
            let region = if let ([r], None, true) = (o.parts.as_slice(), o.drawn_box, unchanged) {
                base.get(*r).cloned().map(|mut reg| {
                    if o.class_held {
                        reg.class_probs = one_hot();
                    }
                    reg
                })
            } else {
                let pixels = pixels_of(o, base, &taken, w);
                build_region(
                    frame,
                    &geo,
                    RegionSource::Labels,
                    o.parts
                        .first()
                        .map_or(0, |&r| base.get(r).map_or(0, |b| b.origin)),
                    pixels,
                    one_hot(),
                    &RegionConfig::default(),
                )
            };
            match region {
                Some(mut r) => {
                    r.class = o.class;
                    out.region_of[k] = Some(out.regions.len());
                    out.object_of.push(k);
                    out.regions.push(r);
                }
                None => out.empty.push(k),
            }
        }
        finish(&mut out.regions, frame.width(), frame.height());
        out
    }

    /// The supporter of each derived region, in region ids.
    #[must_use]
    pub fn region_supporters(&self, d: &Derived) -> Vec<RegionSupporter> {
        d.object_of
            .iter()
            .map(|&o| match self.objects[o].supporter {
                RegionSupporter::Region {
                    region,
                    support_type,
                } => match d.region_of.get(region).copied().flatten() {
                    Some(r) => RegionSupporter::Region {
                        region: r,
                        support_type,
                    },
                    None => RegionSupporter::Unknown,
                },
                s => s,
            })
            .collect()
    }

    /// The supporters the annotator set, as constraints for inference over the derived
    /// regions.
    #[must_use]
    pub fn held(&self, d: &Derived) -> Vec<HeldSupport> {
        let sup = self.region_supporters(d);
        d.object_of
            .iter()
            .enumerate()
            .filter(|(_, o)| self.objects[**o].supporter_held)
            .map(|(r, _)| HeldSupport {
                region: r,
                supporter: sup[r],
            })
            .collect()
    }

    /// Takes what an inference over the derived regions found for every class and supporter
    /// the annotator has not set, and its scene type where the dataset has none for the
    /// frame (`dataset_scene_type`) and the annotator has not edited.
    pub fn update_from_inference(
        &mut self,
        d: &Derived,
        inference: &FrameInference,
        dataset_scene_type: Option<usize>,
    ) {
        let cl = ClassList::builtin();
        for ri in &inference.regions {
            let Some(&o) = d.object_of.get(ri.region) else {
                continue;
            };
            let obj = &mut self.objects[o];
            if !obj.class_held {
                obj.class = ri.class;
            }
            if obj.colour.is_none() && !ri.colour.is_empty() {
                obj.colour = Some(ri.colour.clone());
            }
            if !obj.supporter_held {
                obj.supporter = match ri.supporter {
                    RegionSupporter::Region {
                        region,
                        support_type,
                    } => match d.object_of.get(region) {
                        Some(&s) => RegionSupporter::Region {
                            region: s,
                            support_type,
                        },
                        None => RegionSupporter::Unknown,
                    },
                    s => s,
                };
            }
        }
        if !self.provenance.edited
            && dataset_scene_type.is_none()
            && let Some(s) = cl.scene_types.get(inference.scene_type)
        {
            self.scene_type.clone_from(s);
        }
    }

    /// The scene graph of the annotation (Algorithm 1 over the derived regions, then the
    /// annotator's relative positions), with the annotation's provenance.
    #[must_use]
    pub fn graph(&self, analysis: &FrameAnalysis, d: &Derived, cfg: &GraphConfig) -> SceneGraph {
        let classes: Vec<u16> = d.object_of.iter().map(|&o| self.objects[o].class).collect();
        let colours: Vec<Option<String>> = d
            .object_of
            .iter()
            .map(|&o| self.objects[o].colour.clone())
            .collect();
        let supporters = self.region_supporters(d);
        let objects = objects_from_regions(
            &d.regions,
            &classes,
            &supporters,
            &colours,
            &analysis.alignment,
        );
        let mut g = build_graph(self.frame.clone(), &self.scene_type, &objects, cfg);
        // The further supporters, over the derived regions as the supporters are.
        let alternatives: Vec<(usize, RegionSupporter)> = self
            .live_objects()
            .filter_map(|(k, o)| Some((d.region_of.get(k).copied().flatten()?, o)))
            .flat_map(|(r, o)| {
                o.other_supporters.iter().filter_map(move |s| {
                    let s = match *s {
                        RegionSupporter::Region {
                            region,
                            support_type,
                        } => RegionSupporter::Region {
                            region: d.region_of.get(region).copied().flatten()?,
                            support_type,
                        },
                        s => s,
                    };
                    Some((r, s))
                })
            })
            .collect();
        g.other_supports = other_supports(&g, &alternatives);
        let vertex_of_object = |o: usize| {
            let r = d.region_of.get(o).copied().flatten()?;
            g.vertices
                .iter()
                .find(|v| v.region == Some(r))
                .map(|v| v.id)
        };
        let mut relations = g.relations.clone();
        for ov in &self.relations {
            let (Some(a), Some(b)) = (vertex_of_object(ov.subject), vertex_of_object(ov.object))
            else {
                continue;
            };
            relations.retain(|e| {
                !((e.subject == a && e.object == b) || (e.subject == b && e.object == a))
            });
            if let Some(rel) = ov.relation {
                relations.push(RelationEdge {
                    subject: a,
                    relation: rel,
                    object: b,
                });
                relations.push(RelationEdge {
                    subject: b,
                    relation: rel.mirror(),
                    object: a,
                });
            }
        }
        relations.sort_unstable();
        relations.dedup();
        g.relations = relations;
        g.provenance = self.provenance.clone();
        g
    }
}
