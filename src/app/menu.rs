//! The menu bar: File, Edit, View, Inference, Models and Help, every entry a [`UiCommand`] from
//! [`UiCommand::ALL`] with its first shortcut; toggles and channels show whether they are on.

use super::image_view::Channel;
use super::{Settings, UiCommand, ViewLayout};

/// The menus; returns the command chosen.
pub fn ui(
    ui: &mut egui::Ui,
    settings: &Settings,
    classes: support_graph::regions::ClassCondition,
) -> Vec<UiCommand> {
    let ctx = ui.ctx().clone();
    let mut chosen = Vec::new();
    egui::MenuBar::new().ui(ui, |ui| {
        for menu in ["File", "Edit", "View", "Inference", "Models", "Help"] {
            ui.menu_button(menu, |ui| {
                for cmd in UiCommand::ALL.into_iter().filter(|c| c.menu() == menu) {
                    let text = format!(
                        "{}    {}",
                        cmd.label(),
                        cmd.shortcuts()
                            .first()
                            .map_or_else(String::new, |s| ctx.format_shortcut(s))
                    );
                    let on = if cmd == UiCommand::ToggleClassesFromLabels {
                        Some(classes == support_graph::regions::ClassCondition::Given)
                    } else {
                        is_on(settings, &cmd)
                    };
                    let button = egui::Button::new(text).selected(on == Some(true));
                    if ui.add(button).clicked() {
                        chosen.push(cmd);
                        ui.close();
                    }
                }
            });
        }
    });
    chosen
}

/// Whether a toggle's setting is on, or a channel the one shown (`None` for commands with
/// no state), for the menu to show.
fn is_on(settings: &Settings, cmd: &UiCommand) -> Option<bool> {
    let o = &settings.overlays;
    Some(match cmd {
        UiCommand::ToggleOutlines => o.outlines,
        UiCommand::ToggleBoxes => o.boxes,
        UiCommand::ToggleClassNames => o.class_names,
        UiCommand::ToggleSupportArrows => o.arrows,
        UiCommand::TogglePointCloud => settings.point_cloud,
        UiCommand::ToggleCompare => settings.compare,
        UiCommand::ToggleGraphFocus => settings.graph_focus,
        UiCommand::ToggleThreeViews => settings.layout == ViewLayout::ThreeViews,
        UiCommand::ToggleReinferOnEdit => settings.reinfer_on_edit,
        UiCommand::ToggleConfidence => settings.show_confidence,
        UiCommand::ToggleDoubtOrder => settings.doubt_order,
        UiCommand::ShowRgb => settings.channel == Channel::Rgb,
        UiCommand::ShowDepth => settings.channel == Channel::Depth,
        UiCommand::ShowLabels => settings.channel == Channel::Labels,
        _ => return None,
    })
}
