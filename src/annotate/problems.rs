//! What an annotator must fix before an annotation is ground truth: objects without a supporter,
//! several objects on one region, support cycles of any length.

use crate::frame::classes::ClassList;
use crate::regions::truth::RegionSupporter;

use super::model::Annotation;

/// Something an annotator must fix, with the objects involved.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AnnotationProblem {
    pub message: String,
    pub objects: Vec<usize>,
}

impl Annotation {
    /// What an annotator must fix before the annotation is ground truth: objects whose
    /// supporter is unknown, support cycles, more than one floor, a floor that is supported
    /// or an object that claims to be the floor. Each problem names its objects.
    #[must_use]
    pub fn problems(&self) -> Vec<AnnotationProblem> {
        let cl = ClassList::builtin();
        let floor_class = cl.working_id("floor").unwrap_or(1);
        let name = |o: usize| {
            format!(
                "{} ({o})",
                self.objects
                    .get(o)
                    .map_or("?", |x| cl.working_name(x.class))
            )
        };
        let mut out = Vec::new();
        let floors: Vec<usize> = self
            .live_objects()
            .filter(|(_, o)| o.class == floor_class)
            .map(|(k, _)| k)
            .collect();
        if floors.len() > 1 {
            out.push(AnnotationProblem {
                message: format!("{} floors", floors.len()),
                objects: floors,
            });
        }
        for (k, o) in self.live_objects() {
            let problem = match (o.class == floor_class, o.supporter) {
                (false, RegionSupporter::Unknown) => Some(format!("{} has no supporter", name(k))),
                (false, RegionSupporter::Floor) => Some(format!(
                    "{} is marked as the floor but its class is not floor",
                    name(k)
                )),
                (true, RegionSupporter::Region { .. } | RegionSupporter::Hidden { .. }) => {
                    Some(format!("{} is the floor but has a supporter", name(k)))
                }
                _ => None,
            };
            if let Some(message) = problem {
                out.push(AnnotationProblem {
                    message,
                    objects: vec![k],
                });
            }
        }
        for cycle in self.support_cycles() {
            let names: Vec<String> = cycle.iter().map(|&c| name(c)).collect();
            out.push(AnnotationProblem {
                message: format!("support cycle: {}", names.join(" -> ")),
                objects: cycle,
            });
        }
        // Parts that cannot be meant: two objects made of one region, an object of nothing.
        let mut owner = std::collections::BTreeMap::new();
        for (k, o) in self.live_objects() {
            if o.parts.is_empty() && o.drawn_box.is_none() && o.added.is_empty() {
                out.push(AnnotationProblem {
                    message: format!("{} has no parts (no region, box or pixels)", name(k)),
                    objects: vec![k],
                });
            }
            for &r in &o.parts {
                if let Some(j) = owner.insert(r, k)
                    && j != k
                {
                    out.push(AnnotationProblem {
                        message: format!("{} and {} both claim region {r}", name(j), name(k)),
                        objects: vec![j, k],
                    });
                }
            }
        }
        out
    }

    /// Every cycle along "supported by" among the live objects (two objects that support each
    /// other, or a longer ring), each once, in the order the walk meets it.
    #[must_use]
    pub fn support_cycles(&self) -> Vec<Vec<usize>> {
        let next = |k: usize| match self.objects.get(k).map(|o| o.supporter) {
            Some(RegionSupporter::Region { region, .. })
                if self.objects.get(region).is_some_and(|o| !o.deleted) =>
            {
                Some(region)
            }
            _ => None,
        };
        let mut out = Vec::new();
        let mut state = vec![0u8; self.objects.len()];
        for (start, _) in self.live_objects() {
            let mut path = Vec::new();
            let mut v = start;
            // The vertex the walk came back to, if it did.
            let mut back_at = None;
            while state[v] == 0 {
                state[v] = 1;
                path.push(v);
                match next(v) {
                    Some(s) if state[s] == 1 => {
                        back_at = Some(s);
                        break;
                    }
                    Some(s) => v = s,
                    None => break,
                }
            }
            if let Some(v) = back_at
                && let Some(from) = path.iter().position(|&x| x == v)
            {
                out.push(path[from..].to_vec());
            }
            for x in path {
                state[x] = 2;
            }
        }
        out
    }
}
