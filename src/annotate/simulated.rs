//! The simulated annotator of the annotation loop's experiments (`annotation-curve`,
//! `annotation-cost`): the viewer's edits that take an inferred annotation to a frame's ground
//! truth.

use crate::frame::classes::ClassList;
use crate::regions::PreparedFrame;

use super::edit::{Edit, EditError};
use super::model::Annotation;
use super::store::AnnotationStats;

/// A simulated annotator for the annotation loop's experiment: starting from the annotation
/// inference gives a frame ([`Annotation::from_inference`]), it fixes every wrong supporter,
/// support type and class (and the scene type) to the frame's ground truth, through the
/// viewer's edits, and marks the frame verified. Returns the annotation and the corrections
/// it took ([`AnnotationStats::corrections`]). Regions without a true supporter keep theirs.
pub fn simulate_annotator(
    f: &PreparedFrame,
    inference: &crate::support::energy::FrameInference,
) -> Result<(Annotation, AnnotationStats), EditError> {
    use crate::regions::truth::RegionSupporter;
    let cl = ClassList::builtin();
    let inferred = Annotation::from_inference(&f.frame, &f.regions, inference);
    let mut a = inferred.clone();
    for (k, r) in f.regions.iter().enumerate() {
        let Some(o) = a.objects.get(k) else { continue };
        let truth = f
            .supporters
            .get(k)
            .copied()
            .unwrap_or(RegionSupporter::Unknown);
        if truth != RegionSupporter::Unknown && o.supporter != truth {
            a.apply(&Edit::SetSupporter {
                object: k,
                supporter: truth,
            })?;
        }
        if r.class != 0 && a.objects[k].class != r.class {
            a.apply(&Edit::SetClass {
                object: k,
                class: r.class,
            })?;
        }
    }
    if let Some(s) = f.frame.scene_type.and_then(|s| cl.scene_types.get(s))
        && a.scene_type != *s
    {
        a.apply(&Edit::SetSceneType {
            scene_type: s.clone(),
        })?;
    }
    a.apply(&Edit::SetVerified { verified: true })?;
    let stats = AnnotationStats::corrections(&inferred, &a);
    Ok((a, stats))
}
