//! Annotated frames for training and evaluation: the frame, its geometry, its regions from
//! labels, and each region's supporter and colour from the annotation. They are prepared by
//! [`crate::pipeline`]; the names here are kept for the learning code and its callers.

use crate::frame::Dataset;
pub use crate::pipeline::{DetectedFrame, PreparedFrame as AnnotatedFrame, prepare_detected};

use super::LearnError;

/// Loads and prepares frames `indices` of a dataset on every core, in index order
/// ([`crate::pipeline::prepare_all`]). A frame that fails to load is an error naming it.
pub fn load_annotated(
    dataset: &dyn Dataset,
    indices: &[usize],
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<AnnotatedFrame>, LearnError> {
    crate::pipeline::prepare_all(dataset, indices, progress).map_err(|e| match e {
        crate::pipeline::PipelineError::Frame(e) => LearnError::Frame(e),
        e => LearnError::Invalid(e.to_string()),
    })
}
