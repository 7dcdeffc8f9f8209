//! Authoring ground-truth scene graphs, above the pipeline: the annotation of one frame
//! ([`Annotation`]: its objects' classes, colours, supporters and support types, the regions
//! they are made of), the edits an annotator makes ([`Edit`], [`PixelEdit`]), what must be
//! fixed before it is ground truth ([`AnnotationProblem`]), deriving it from an inference
//! and its scene graph, the folder it is saved in ([`store`]), a campaign's statistics
//! ([`campaign`]), training from annotations ([`training`]) and the simulated annotator
//! ([`simulated`]). Nothing below this module imports it.

pub mod campaign;
mod derive;
mod edit;
mod model;
mod pixels;
mod problems;
pub mod simulated;
pub mod store;
pub mod training;

pub use derive::Derived;
pub use edit::{Edit, EditError};
pub use model::{
    ANNOTATION_FORMAT, ANNOTATION_VERSION, AnnotatedObject, Annotation, RegionBasis,
    RegionMismatch, RegionOrigin, RelationOverride, from_runs, region_fingerprint, to_runs,
};
pub use pixels::{PixelEdit, line_pixels};
pub use problems::AnnotationProblem;
