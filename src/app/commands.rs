//! Every UI command with its shortcut, in one place: the menu, the keyboard, the help overlay
//! and the tests go through [`UiCommand`]. Edits of the annotation are commands too
//! ([`UiCommand::Edit`]), so that undo, redo and saving see every change the same way.

use egui::{Key, KeyboardShortcut, Modifiers};
use support_graph::annotate::Edit;

/// What the user can ask the viewer to do.
#[derive(Clone, Debug, PartialEq)]
pub enum UiCommand {
    NextFrame,
    PreviousFrame,
    ShowRgb,
    ShowDepth,
    ShowLabels,
    ToggleOutlines,
    ToggleBoxes,
    ToggleClassNames,
    ToggleSupportArrows,
    ResetView,
    TogglePointCloud,
    NextCloudColour,
    ToggleCompare,
    /// Focus mode of the graph view: the selected object and its neighbours only.
    ToggleGraphFocus,
    /// The three views at once (image, point cloud, graph), or image or cloud beside the
    /// graph.
    ToggleThreeViews,
    /// Inference again on this frame, the annotator's edits held fixed.
    Reinfer,
    /// Inference again after every edit, on or off.
    ToggleReinferOnEdit,
    /// Label regions' classes from the dataset's labels, or the class classifier's
    /// (inspecting it): inference runs again on the frames nobody has edited.
    ToggleClassesFromLabels,
    InferAllFrames,
    /// Leaves a picking mode, closes a dialog, or stops a run over all frames.
    Cancel,
    Undo,
    Redo,
    Save,
    ToggleVerified,
    FlipSupportType,
    MarkHidden,
    AcceptInferred,
    NextUnsupported,
    DeleteObject,
    /// Opens the class list with its search field, to set the selected object's class.
    PickClass,
    /// The next region or vertex clicked becomes the selected object's supporter.
    PickSupporter,
    /// The next region or vertex clicked is merged into the selected object.
    MergeWith,
    /// A box dragged on the image becomes a new object.
    DrawObject,
    /// A line drawn across the selected object splits it in two.
    SplitObject,
    /// Strokes on the image move the pixels under the brush to the selected object.
    Brush,
    OpenDataset,
    /// Asks for a detection file ([`UiCommand::LoadDetections`] with it).
    OpenDetections,
    /// Frames not yet annotated open with the regions of this detection file (detections
    /// plus superpixels, as `infer --detections` builds them).
    LoadDetections(std::path::PathBuf),
    ChooseAnnotationFolder,
    ExportAnnotations,
    Help,
    /// Trains a new model set from the annotation folder in the background.
    RetrainModels,
    /// The Models window: the set in use beside a new one, held-out accuracy of each.
    ShowModels,
    /// Switches to the new model set; inference runs again on frames not edited.
    SwitchModels,
    /// Loads a model set from a folder (`train all --out DIR`) as the new set.
    LoadModels,
    /// Confidence of each object's supporter in the image and graph views, on or off.
    ToggleConfidence,
    /// Selects the next least-confident object of the frame.
    NextLeastConfident,
    /// Orders the dataset panel by the model's doubt, least confident first.
    ToggleDoubtOrder,
    /// One change of the annotation.
    Edit(Edit),
    /// Opens this frame (the dataset panel).
    OpenFrame(usize),
    /// Selects this region, or nothing (the inspector's problem list).
    Select(Option<usize>),
    /// Takes back the unsaved edits a recovery file holds.
    RecoverEdits,
    /// Deletes the recovery file offered.
    DiscardRecovery,
}

impl UiCommand {
    /// The commands with a shortcut and a menu entry, in menu order.
    pub const ALL: [UiCommand; 47] = [
        UiCommand::OpenDataset,
        UiCommand::OpenDetections,
        UiCommand::ChooseAnnotationFolder,
        UiCommand::Save,
        UiCommand::ExportAnnotations,
        UiCommand::NextFrame,
        UiCommand::PreviousFrame,
        UiCommand::ShowRgb,
        UiCommand::ShowDepth,
        UiCommand::ShowLabels,
        UiCommand::ToggleOutlines,
        UiCommand::ToggleBoxes,
        UiCommand::ToggleClassNames,
        UiCommand::ToggleSupportArrows,
        UiCommand::ResetView,
        UiCommand::TogglePointCloud,
        UiCommand::NextCloudColour,
        UiCommand::ToggleCompare,
        UiCommand::ToggleGraphFocus,
        UiCommand::ToggleThreeViews,
        UiCommand::Reinfer,
        UiCommand::ToggleReinferOnEdit,
        UiCommand::ToggleClassesFromLabels,
        UiCommand::InferAllFrames,
        UiCommand::Cancel,
        UiCommand::Undo,
        UiCommand::Redo,
        UiCommand::ToggleVerified,
        UiCommand::FlipSupportType,
        UiCommand::MarkHidden,
        UiCommand::AcceptInferred,
        UiCommand::NextUnsupported,
        UiCommand::DeleteObject,
        UiCommand::PickClass,
        UiCommand::PickSupporter,
        UiCommand::MergeWith,
        UiCommand::DrawObject,
        UiCommand::NextLeastConfident,
        UiCommand::ToggleConfidence,
        UiCommand::ToggleDoubtOrder,
        UiCommand::RetrainModels,
        UiCommand::ShowModels,
        UiCommand::SwitchModels,
        UiCommand::LoadModels,
        UiCommand::SplitObject,
        UiCommand::Brush,
        UiCommand::Help,
    ];

    /// The keyboard shortcuts (the first is the one the menu shows).
    pub fn shortcuts(&self) -> Vec<KeyboardShortcut> {
        let key = |k| KeyboardShortcut::new(Modifiers::NONE, k);
        let cmd = |k| KeyboardShortcut::new(Modifiers::COMMAND, k);
        let cmd_shift = |k| KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, k);
        match self {
            UiCommand::NextFrame => vec![key(Key::N), key(Key::PageDown)],
            UiCommand::PreviousFrame => vec![key(Key::P), key(Key::PageUp)],
            UiCommand::ShowRgb => vec![key(Key::Num1)],
            UiCommand::ShowDepth => vec![key(Key::Num2)],
            UiCommand::ShowLabels => vec![key(Key::Num3)],
            UiCommand::ToggleOutlines => vec![key(Key::O)],
            UiCommand::ToggleBoxes => vec![key(Key::B)],
            UiCommand::ToggleClassNames => vec![key(Key::L)],
            UiCommand::ToggleSupportArrows => vec![key(Key::A)],
            UiCommand::ResetView => vec![key(Key::R)],
            UiCommand::TogglePointCloud => vec![key(Key::C)],
            UiCommand::NextCloudColour => vec![key(Key::K)],
            UiCommand::ToggleCompare => vec![key(Key::G)],
            UiCommand::ToggleGraphFocus => vec![key(Key::X)],
            UiCommand::ToggleThreeViews => vec![key(Key::W)],
            UiCommand::Reinfer => vec![cmd(Key::I)],
            UiCommand::ToggleReinferOnEdit => vec![KeyboardShortcut::new(Modifiers::ALT, Key::I)],
            UiCommand::InferAllFrames => vec![cmd_shift(Key::I)],
            UiCommand::ToggleClassesFromLabels => vec![cmd(Key::L)],
            UiCommand::Cancel => vec![key(Key::Escape)],
            UiCommand::Undo => vec![cmd(Key::Z)],
            UiCommand::Redo => vec![cmd_shift(Key::Z), cmd(Key::Y)],
            UiCommand::Save => vec![cmd(Key::S)],
            UiCommand::ToggleVerified => vec![key(Key::V)],
            UiCommand::FlipSupportType => vec![key(Key::F)],
            UiCommand::MarkHidden => vec![key(Key::H)],
            UiCommand::AcceptInferred => vec![key(Key::Y)],
            UiCommand::NextUnsupported => vec![key(Key::U)],
            UiCommand::DeleteObject => vec![key(Key::Delete)],
            UiCommand::PickClass => vec![key(Key::T)],
            UiCommand::PickSupporter => vec![key(Key::S)],
            UiCommand::MergeWith => vec![key(Key::M)],
            UiCommand::DrawObject => vec![key(Key::D)],
            UiCommand::SplitObject => vec![KeyboardShortcut::new(Modifiers::SHIFT, Key::S)],
            UiCommand::Brush => vec![KeyboardShortcut::new(Modifiers::SHIFT, Key::B)],
            UiCommand::OpenDataset => vec![cmd(Key::O)],
            UiCommand::OpenDetections => vec![cmd_shift(Key::D)],
            UiCommand::ChooseAnnotationFolder => vec![cmd_shift(Key::O)],
            UiCommand::ExportAnnotations => vec![cmd(Key::E)],
            UiCommand::Help => vec![key(Key::F1), key(Key::Questionmark)],
            UiCommand::RetrainModels => vec![cmd(Key::R)],
            UiCommand::ShowModels => vec![cmd(Key::M)],
            UiCommand::SwitchModels => vec![cmd_shift(Key::R)],
            UiCommand::LoadModels => vec![cmd_shift(Key::M)],
            UiCommand::ToggleConfidence => vec![key(Key::Q)],
            UiCommand::NextLeastConfident => vec![key(Key::J)],
            UiCommand::ToggleDoubtOrder => vec![cmd(Key::D)],
            UiCommand::Edit(_)
            | UiCommand::OpenFrame(_)
            | UiCommand::LoadDetections(_)
            | UiCommand::Select(_)
            | UiCommand::RecoverEdits
            | UiCommand::DiscardRecovery => Vec::new(),
        }
    }

    /// The menu and help text.
    pub fn label(&self) -> &'static str {
        match self {
            UiCommand::NextFrame => "Next frame",
            UiCommand::PreviousFrame => "Previous frame",
            UiCommand::ShowRgb => "Show RGB",
            UiCommand::ShowDepth => "Show depth",
            UiCommand::ShowLabels => "Show labels",
            UiCommand::ToggleOutlines => "Region outlines",
            UiCommand::ToggleBoxes => "Boxes",
            UiCommand::ToggleClassNames => "Class names",
            UiCommand::ToggleSupportArrows => "Support arrows",
            UiCommand::ResetView => "Reset zoom and pan (the graph fits its panel)",
            UiCommand::TogglePointCloud => "Image / point cloud",
            UiCommand::NextCloudColour => "Point colours: RGB, class, region, height",
            UiCommand::ToggleCompare => "Compare inferred with ground truth",
            UiCommand::ToggleGraphFocus => "Graph focus: the selected object and its neighbours",
            UiCommand::ToggleThreeViews => "Three views: image, point cloud and graph",
            UiCommand::Reinfer => "Run inference again, edits held",
            UiCommand::ToggleReinferOnEdit => "Inference again after every edit",
            UiCommand::InferAllFrames => "Run inference on all frames",
            UiCommand::ToggleClassesFromLabels => {
                "Classes from the labels (off: the classifier's guesses)"
            }
            UiCommand::Cancel => "Cancel (picking, dialog, run)",
            UiCommand::Undo => "Undo",
            UiCommand::Redo => "Redo",
            UiCommand::Save => "Save ground truth",
            UiCommand::ToggleVerified => "Mark verified / not verified",
            UiCommand::FlipSupportType => "Flip support type",
            UiCommand::MarkHidden => "Supported by something hidden",
            UiCommand::AcceptInferred => "Accept the inferred supporter",
            UiCommand::NextUnsupported => "Next object without supporter",
            UiCommand::DeleteObject => "Delete object",
            UiCommand::PickClass => "Set class by typing",
            UiCommand::PickSupporter => "Pick supporter (click it)",
            UiCommand::MergeWith => "Merge with (click it)",
            UiCommand::DrawObject => "Draw a missed object (drag a box)",
            UiCommand::SplitObject => "Split the object (draw a cut across it)",
            UiCommand::Brush => "Brush pixels into the object (drag; Esc ends)",
            UiCommand::OpenDataset => "Open dataset...",
            UiCommand::OpenDetections => "Open detections...",
            UiCommand::LoadDetections(_) => "Open detections",
            UiCommand::ChooseAnnotationFolder => "Annotation folder...",
            UiCommand::ExportAnnotations => "Export annotations (bundle and CSVs)",
            UiCommand::Help => "Keyboard shortcuts",
            UiCommand::RetrainModels => "Retrain from the annotation folder",
            UiCommand::ShowModels => "Models in use and new (held-out accuracy)",
            UiCommand::SwitchModels => "Switch to the new models",
            UiCommand::LoadModels => "Load models from a folder...",
            UiCommand::ToggleConfidence => "Supporter confidence",
            UiCommand::NextLeastConfident => "Next least-confident object",
            UiCommand::ToggleDoubtOrder => "Order frames by doubt (least confident first)",
            UiCommand::Edit(_) => "Edit",
            UiCommand::OpenFrame(_) => "Open frame",
            UiCommand::Select(_) => "Select",
            UiCommand::RecoverEdits => "Recover",
            UiCommand::DiscardRecovery => "Discard",
        }
    }

    /// The menu the command is listed in.
    pub fn menu(&self) -> &'static str {
        match self {
            UiCommand::OpenDataset
            | UiCommand::OpenDetections
            | UiCommand::LoadDetections(_)
            | UiCommand::ChooseAnnotationFolder
            | UiCommand::Save
            | UiCommand::ExportAnnotations => "File",
            UiCommand::Undo
            | UiCommand::Redo
            | UiCommand::ToggleVerified
            | UiCommand::FlipSupportType
            | UiCommand::MarkHidden
            | UiCommand::AcceptInferred
            | UiCommand::NextUnsupported
            | UiCommand::DeleteObject
            | UiCommand::PickClass
            | UiCommand::PickSupporter
            | UiCommand::MergeWith
            | UiCommand::DrawObject
            | UiCommand::NextLeastConfident
            | UiCommand::SplitObject
            | UiCommand::Brush
            | UiCommand::Edit(_) => "Edit",
            UiCommand::Reinfer
            | UiCommand::ToggleReinferOnEdit
            | UiCommand::ToggleClassesFromLabels
            | UiCommand::InferAllFrames
            | UiCommand::Cancel => "Inference",
            UiCommand::Help => "Help",
            UiCommand::RetrainModels
            | UiCommand::ShowModels
            | UiCommand::SwitchModels
            | UiCommand::LoadModels => "Models",
            _ => "View",
        }
    }
}

/// The commands whose shortcuts were pressed in this frame, taken out of the input. More
/// modifiers first: Ctrl+Shift+Z must not run as Ctrl+Z.
pub fn pressed(ctx: &egui::Context) -> Vec<UiCommand> {
    let mut all: Vec<(usize, KeyboardShortcut, UiCommand)> = UiCommand::ALL
        .into_iter()
        .flat_map(|c| {
            c.shortcuts().into_iter().map(move |s| {
                let m = s.modifiers;
                (
                    usize::from(m.shift) + usize::from(m.command || m.ctrl) + usize::from(m.alt),
                    s,
                    c.clone(),
                )
            })
        })
        .collect();
    all.sort_by_key(|(n, _, _)| std::cmp::Reverse(*n));
    all.into_iter()
        .filter(|(_, s, _)| ctx.input_mut(|i| i.consume_shortcut(s)))
        .map(|(_, _, c)| c)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::UiCommand;

    #[test]
    fn no_two_commands_share_a_shortcut() {
        let mut seen = std::collections::BTreeMap::new();
        for c in UiCommand::ALL {
            for s in c.shortcuts() {
                let key = format!("{:?}+{:?}", s.modifiers, s.logical_key);
                assert!(
                    seen.insert(key.clone(), c.label()).is_none(),
                    "{key} is taken twice"
                );
            }
            assert!(!c.shortcuts().is_empty(), "{} has no shortcut", c.label());
        }
    }
}
