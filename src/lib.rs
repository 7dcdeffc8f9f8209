//! support-graph: support relations and semantic scene graphs from RGB-D images.
//!
//! The library is the pipeline and knows nothing of the GUI. Data flows one way:
//! frame -> geometry -> regions -> features -> support inference -> scene graph -> evaluation.
//! Each stage has its own module, and each stage's types live in that stage.

pub mod frame;
pub mod synth;
pub mod util;
