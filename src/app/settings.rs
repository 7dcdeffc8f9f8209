//! The viewer's options: what persists between runs (eframe storage), apart from the state
//! of a session ([`super::ViewerApp`]).

use std::path::PathBuf;

use super::cloud_view::CloudColour;
use super::image_view::{Channel, Overlays};

/// Which graph the graph view shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum GraphSource {
    /// The annotation being edited.
    Annotation,
    Inferred,
    /// The dataset's own ground truth (or a graph file dropped on the window).
    Truth,
}

/// Settings that persist between runs (eframe storage).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Settings {
    pub channel: Channel,
    pub overlays: Overlays,
    pub frame: usize,
    pub scene_filter: Option<usize>,
    pub graph_source: GraphSource,
    pub point_cloud: bool,
    pub cloud_colour: CloudColour,
    /// The status filter of the dataset panel.
    pub only_not_done: bool,
    /// Compare mode: the inferred graph over the ground truth.
    pub compare: bool,
    /// The annotator's name, recorded in every saved graph.
    pub annotator: String,
    /// The annotation folder chosen in the GUI, over the default.
    pub annotation_dir: Option<PathBuf>,
    /// Inference again after every edit, its answer part of the edit's undo step.
    pub reinfer_on_edit: bool,
    /// Each object's supporter confidence drawn in the image and graph views.
    pub show_confidence: bool,
    /// The dataset panel lists frames by the model's doubt, least confident first.
    pub doubt_order: bool,
    /// The graph view shows the selected object with its supporter, what it supports and
    /// its relations only.
    pub graph_focus: bool,
    /// How the central area shows the views.
    pub layout: ViewLayout,
    /// The model set last switched to (its folder); none for the shipped set. The viewer
    /// opens with it again.
    pub models_dir: Option<PathBuf>,
}

/// How the central area shows the image, the point cloud and the graph.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
pub enum ViewLayout {
    /// The image or the point cloud (one at a time) beside the graph.
    #[default]
    SideBySide,
    /// The image above the point cloud, beside the graph: all three at once.
    ThreeViews,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            channel: Channel::Rgb,
            overlays: Overlays::default(),
            frame: 0,
            scene_filter: None,
            graph_source: GraphSource::Annotation,
            point_cloud: false,
            cloud_colour: CloudColour::Rgb,
            only_not_done: false,
            compare: false,
            annotator: String::new(),
            annotation_dir: None,
            reinfer_on_edit: false,
            show_confidence: false,
            doubt_order: false,
            graph_focus: false,
            layout: ViewLayout::SideBySide,
            models_dir: None,
        }
    }
}
