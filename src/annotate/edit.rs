//! The edits an annotator makes ([`Edit`], [`Annotation::apply`]) and walking the live objects.

use crate::frame::classes::ClassList;
use crate::frame::support::SupportType;
use crate::graph::model::Relation;
use crate::regions::truth::RegionSupporter;

use super::model::{AnnotatedObject, Annotation, RelationOverride};
use super::model::{from_runs, to_runs};

/// One change an annotator makes. Objects are named by their index in
/// [`Annotation::objects`].
#[derive(Clone, Debug, PartialEq)]
pub enum Edit {
    SetClass {
        object: usize,
        class: u16,
    },
    SetColour {
        object: usize,
        colour: Option<String>,
    },
    /// Set the supporter (`Region { region }` names an object).
    SetSupporter {
        object: usize,
        supporter: RegionSupporter,
    },
    /// From below to from behind and back.
    FlipSupportType {
        object: usize,
    },
    /// Supported by something hidden, keeping the support type.
    MarkHidden {
        object: usize,
    },
    /// A new object for what the regions missed, from a box in pixels.
    AddObject {
        drawn_box: [f64; 4],
        class: u16,
    },
    Delete {
        object: usize,
    },
    /// `from` becomes part of `into`; whatever `from` supported, `into` supports.
    Merge {
        into: usize,
        from: usize,
    },
    SetRelation {
        subject: usize,
        object: usize,
        relation: Option<Relation>,
    },
    SetSceneType {
        scene_type: String,
    },
    SetVerified {
        verified: bool,
    },
}

/// Why an edit was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EditError {
    #[error("there is no object {0}")]
    NoObject(usize),
    #[error("object {0} cannot support itself")]
    SelfSupport(usize),
    #[error("object {0} has no support type to flip (it is the floor or its supporter is unknown)")]
    NoSupportType(usize),
    #[error("unknown class id {0}")]
    UnknownClass(u16),
    #[error("unknown colour {0:?}")]
    UnknownColour(String),
    #[error("unknown scene type {0:?}")]
    UnknownSceneType(String),
    #[error("an object cannot be merged with itself")]
    MergeSelf,
    #[error("the box {0:?} is empty")]
    EmptyBox([f64; 4]),
    #[error("the cut does not divide object {0} into two pieces")]
    CutDoesNotDivide(usize),
    #[error("the stroke covers no pixel of the image")]
    EmptyStroke,
}

impl Annotation {
    pub(super) fn live(&self, o: usize) -> Result<&AnnotatedObject, EditError> {
        self.objects
            .get(o)
            .filter(|x| !x.deleted)
            .ok_or(EditError::NoObject(o))
    }

    pub(super) fn live_mut(&mut self, o: usize) -> Result<&mut AnnotatedObject, EditError> {
        self.objects
            .get_mut(o)
            .filter(|x| !x.deleted)
            .ok_or(EditError::NoObject(o))
    }

    /// Applies one edit; on an error nothing has changed. Every accepted edit marks the
    /// annotation edited (verification apart).
    pub fn apply(&mut self, edit: &Edit) -> Result<(), EditError> {
        let cl = ClassList::builtin();
        match edit {
            Edit::SetClass { object, class } => {
                if usize::from(*class) == 0 || usize::from(*class) > cl.working.len() {
                    return Err(EditError::UnknownClass(*class));
                }
                let o = self.live_mut(*object)?;
                o.class = *class;
                o.class_held = true;
            }
            Edit::SetColour { object, colour } => {
                if let Some(c) = colour
                    && !cl.colours.contains(c)
                {
                    return Err(EditError::UnknownColour(c.clone()));
                }
                self.live_mut(*object)?.colour.clone_from(colour);
            }
            Edit::SetSupporter { object, supporter } => {
                if let RegionSupporter::Region { region, .. } = supporter {
                    if region == object {
                        return Err(EditError::SelfSupport(*object));
                    }
                    self.live(*region)?;
                }
                let o = self.live_mut(*object)?;
                o.supporter = *supporter;
                o.supporter_held = true;
                // A further supporter made the supporter is no longer a further one.
                o.other_supporters.retain(|s| !s.same_target(supporter));
            }
            Edit::FlipSupportType { object } => {
                let o = self.live_mut(*object)?;
                let flip = |t: SupportType| match t {
                    SupportType::Below => SupportType::Behind,
                    SupportType::Behind => SupportType::Below,
                };
                o.supporter = match o.supporter {
                    RegionSupporter::Region {
                        region,
                        support_type,
                    } => RegionSupporter::Region {
                        region,
                        support_type: flip(support_type),
                    },
                    RegionSupporter::Hidden { support_type } => RegionSupporter::Hidden {
                        support_type: flip(support_type),
                    },
                    _ => return Err(EditError::NoSupportType(*object)),
                };
                o.supporter_held = true;
            }
            Edit::MarkHidden { object } => {
                let o = self.live_mut(*object)?;
                let support_type = o.supporter.support_type().unwrap_or(SupportType::Below);
                o.supporter = RegionSupporter::Hidden { support_type };
                o.supporter_held = true;
            }
            Edit::AddObject { drawn_box, class } => {
                let [x0, y0, x1, y1] = *drawn_box;
                if !(x1 - x0 >= 1.0 && y1 - y0 >= 1.0) {
                    return Err(EditError::EmptyBox(*drawn_box));
                }
                if usize::from(*class) == 0 || usize::from(*class) > cl.working.len() {
                    return Err(EditError::UnknownClass(*class));
                }
                self.objects.push(AnnotatedObject {
                    parts: Vec::new(),
                    drawn_box: Some(*drawn_box),
                    class: *class,
                    colour: None,
                    supporter: RegionSupporter::Unknown,
                    other_supporters: Vec::new(),
                    class_held: true,
                    supporter_held: false,
                    deleted: false,
                    added: Vec::new(),
                    removed: Vec::new(),
                });
            }
            Edit::Delete { object } => {
                self.live(*object)?;
                self.objects[*object].deleted = true;
                for o in &mut self.objects {
                    if matches!(o.supporter, RegionSupporter::Region { region, .. } if region == *object)
                    {
                        o.supporter = RegionSupporter::Unknown;
                    }
                    o.other_supporters.retain(
                        |s| !matches!(s, RegionSupporter::Region { region, .. } if region == object),
                    );
                }
                self.relations
                    .retain(|r| r.subject != *object && r.object != *object);
            }
            Edit::Merge { into, from } => {
                if into == from {
                    return Err(EditError::MergeSelf);
                }
                self.live(*into)?;
                let taken = self.live(*from)?.clone();
                let target = &mut self.objects[*into];
                target.parts.extend(taken.parts);
                target.parts.sort_unstable();
                target.parts.dedup();
                if target.drawn_box.is_none() {
                    target.drawn_box = taken.drawn_box;
                }
                target.other_supporters.extend(taken.other_supporters);
                // The parts of two objects never share a pixel, so the union of what each
                // took and gave away is what the merged object took and gave away.
                for (mine, theirs) in [
                    (&mut target.added, &taken.added),
                    (&mut target.removed, &taken.removed),
                ] {
                    let mut all = from_runs(mine);
                    all.extend(from_runs(theirs));
                    all.sort_unstable();
                    all.dedup();
                    *mine = to_runs(&all);
                }
                self.objects[*from].deleted = true;
                for (k, o) in self.objects.iter_mut().enumerate() {
                    if let RegionSupporter::Region {
                        region,
                        support_type,
                    } = o.supporter
                        && region == *from
                    {
                        o.supporter = if k == *into {
                            RegionSupporter::Unknown
                        } else {
                            RegionSupporter::Region {
                                region: *into,
                                support_type,
                            }
                        };
                    }
                    // Further supporters follow the merge too; none is the object itself,
                    // its own supporter or named twice.
                    let mut others: Vec<RegionSupporter> = Vec::new();
                    for s in std::mem::take(&mut o.other_supporters) {
                        let s = match s {
                            RegionSupporter::Region {
                                region,
                                support_type,
                            } if region == *from => RegionSupporter::Region {
                                region: *into,
                                support_type,
                            },
                            s => s,
                        };
                        let own =
                            matches!(s, RegionSupporter::Region { region, .. } if region == k);
                        if !own
                            && !o.supporter.same_target(&s)
                            && !others.iter().any(|x| x.same_target(&s))
                        {
                            others.push(s);
                        }
                    }
                    o.other_supporters = others;
                }
                self.relations
                    .retain(|r| r.subject != *from && r.object != *from);
            }
            Edit::SetRelation {
                subject,
                object,
                relation,
            } => {
                self.live(*subject)?;
                self.live(*object)?;
                if subject == object {
                    return Err(EditError::SelfSupport(*subject));
                }
                self.relations.retain(|r| {
                    !((r.subject == *subject && r.object == *object)
                        || (r.subject == *object && r.object == *subject))
                });
                self.relations.push(RelationOverride {
                    subject: *subject,
                    object: *object,
                    relation: *relation,
                });
            }
            Edit::SetSceneType { scene_type } => {
                if !cl.scene_types.contains(scene_type) {
                    return Err(EditError::UnknownSceneType(scene_type.clone()));
                }
                self.scene_type.clone_from(scene_type);
            }
            Edit::SetVerified { verified } => {
                self.provenance.verified = *verified;
                return Ok(());
            }
        }
        self.provenance.edited = true;
        Ok(())
    }

    /// The objects not deleted, in order.
    pub fn live_objects(&self) -> impl Iterator<Item = (usize, &AnnotatedObject)> {
        self.objects.iter().enumerate().filter(|(_, o)| !o.deleted)
    }

    /// The first live object (from `after`, wrapping) whose supporter is unknown.
    #[must_use]
    pub fn next_unsupported(&self, after: Option<usize>) -> Option<usize> {
        let n = self.objects.len();
        let start = after.map_or(0, |a| a + 1);
        (0..n).map(|k| (start + k) % n.max(1)).find(|&k| {
            self.objects
                .get(k)
                .is_some_and(|o| !o.deleted && o.supporter == RegionSupporter::Unknown)
        })
    }
}
