//! The frame open in the viewer: what the worker loaded, its textures, its editor and what
//! was inferred from it. Part of [`super::ViewerApp`]'s session state.

use std::time::Instant;

use support_graph::graph::SceneGraph;

use super::editor::Editor;
use super::image_view::FrameTextures;
use super::worker::FrameResult;

/// The open frame.
#[derive(Default)]
pub(super) struct OpenFrame {
    /// The frame as the worker loaded (and inferred) it.
    pub current: Option<FrameResult>,
    /// Its image and overlays on the GPU.
    pub textures: Option<FrameTextures>,
    /// The frame being loaded, while the worker loads it.
    pub loading: Option<usize>,
    /// Why the last frame asked for did not load.
    pub error: Option<String>,
    /// The annotation being edited, with its undo history.
    pub editor: Option<Editor>,
    /// A graph file dropped on the window: the ground truth to compare with.
    pub reference: Option<SceneGraph>,
    /// How long the last re-inference took, milliseconds.
    pub reinfer_ms: Option<f64>,
    /// When inference again was asked for in this frame (the frame waits a little for it).
    pub reinfer_asked: Option<Instant>,
    /// The editor generation whose inference again (after an edit, with
    /// `reinfer_on_edit`) joins the edit's undo step.
    pub reinfer_joins: Option<u64>,
}
