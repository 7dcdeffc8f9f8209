//! How the open frame is looked at: the image's zoom, the selection and hover, the point
//! cloud's orbit and buffers, the graph's layout, and what the next click means. Part of
//! [`super::ViewerApp`]'s session state; the options that persist are [`super::Settings`].

use super::cloud_view::{CloudColour, CloudData, Orbit};
use super::graph_view::GraphViewState;
use super::image_view::{DragState, ViewTransform};
use super::render::RenderView;

/// What the next click or drag in a view means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Mode {
    Normal,
    PickSupporter,
    Merge,
    Draw,
    /// A line drawn across the selected object splits it.
    Cut,
    /// Strokes move pixels to the selected object.
    Brush,
}

/// The view state of the open frame.
pub(super) struct ViewState {
    /// The image view's zoom and pan.
    pub transform: ViewTransform,
    /// The selected region.
    pub selected: Option<usize>,
    /// The object the last J (next least confident) selected: J goes on from it only.
    pub jumped_to: Option<usize>,
    pub hovered: Option<usize>,
    /// The point cloud's buffers, made for `cloud_key`.
    pub cloud: Option<CloudData>,
    pub cloud_key: Option<(usize, CloudColour, Option<usize>, u64)>,
    pub cloud_generation: u64,
    pub orbit: Orbit,
    /// A drag in the image view (a box, a cut, a brush stroke).
    pub drag: DragState,
    /// The graph view's layout and zoom.
    pub graph: GraphViewState,
    pub mode: Mode,
    /// Only this view, filling the window (headless rendering).
    pub solo: Option<RenderView>,
}

impl Default for ViewState {
    fn default() -> Self {
        Self {
            transform: ViewTransform::default(),
            selected: None,
            jumped_to: None,
            hovered: None,
            cloud: None,
            cloud_key: None,
            cloud_generation: 0,
            orbit: Orbit::default(),
            drag: DragState::default(),
            graph: GraphViewState::default(),
            mode: Mode::Normal,
            solo: None,
        }
    }
}
