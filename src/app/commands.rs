//! Every UI command with its shortcut, in one place: the menu, the keyboard and the tests go
//! through [`UiCommand`].

use egui::{Key, KeyboardShortcut, Modifiers};

/// What the user can ask the viewer to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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
    Reinfer,
    TogglePointCloud,
    NextCloudColour,
}

impl UiCommand {
    pub const ALL: [UiCommand; 13] = [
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
        UiCommand::Reinfer,
        UiCommand::TogglePointCloud,
        UiCommand::NextCloudColour,
    ];

    /// The keyboard shortcut.
    pub fn shortcut(self) -> KeyboardShortcut {
        let key = |k| KeyboardShortcut::new(Modifiers::NONE, k);
        match self {
            UiCommand::NextFrame => key(Key::N),
            UiCommand::PreviousFrame => key(Key::P),
            UiCommand::ShowRgb => key(Key::Num1),
            UiCommand::ShowDepth => key(Key::Num2),
            UiCommand::ShowLabels => key(Key::Num3),
            UiCommand::ToggleOutlines => key(Key::O),
            UiCommand::ToggleBoxes => key(Key::B),
            UiCommand::ToggleClassNames => key(Key::L),
            UiCommand::ToggleSupportArrows => key(Key::A),
            UiCommand::ResetView => key(Key::R),
            UiCommand::Reinfer => KeyboardShortcut::new(Modifiers::COMMAND, Key::I),
            UiCommand::TogglePointCloud => key(Key::C),
            UiCommand::NextCloudColour => key(Key::K),
        }
    }

    /// The menu text.
    pub fn label(self) -> &'static str {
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
            UiCommand::ResetView => "Reset zoom and pan",
            UiCommand::Reinfer => "Run inference again",
            UiCommand::TogglePointCloud => "Image / point cloud",
            UiCommand::NextCloudColour => "Point colours: RGB, class, region, height",
        }
    }
}
