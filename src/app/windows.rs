//! The viewer's windows over the views: the class list with its search field, the keyboard
//! shortcuts, and the offer of unsaved edits found in a recovery file.

use support_graph::annotate::{Annotation, Edit};
use support_graph::frame::classes::ClassList;

use super::{UiCommand, fonts};

/// The shortcuts window's id.
pub const SHORTCUTS_WINDOW: &str = "shortcuts-window";

/// Which windows are open, with their state.
#[derive(Default)]
pub struct Windows {
    /// The class search field, while the class list is open.
    pub class_search: Option<String>,
    pub help_open: bool,
    /// Unsaved edits found in a recovery file, offered back.
    pub recovery_offer: Option<Annotation>,
}

impl Windows {
    /// The class list, the help overlay and the recovery offer; `selected_object` is the object
    /// a class chosen is for. Returns the commands chosen.
    pub fn ui(&mut self, ctx: &egui::Context, selected_object: Option<usize>) -> Vec<UiCommand> {
        let cl = ClassList::builtin();
        let mut commands = Vec::new();
        if let Some(mut search) = self.class_search.take() {
            let mut open = true;
            let mut chosen = None;
            egui::Window::new("Class")
                .open(&mut open)
                .collapsible(false)
                .show(ctx, |ui| {
                    let label = ui.label("type to search:");
                    let field = ui.text_edit_singleline(&mut search).labelled_by(label.id);
                    field.request_focus();
                    let needle = search.to_lowercase();
                    let matches: Vec<&support_graph::frame::classes::WorkingClass> = cl
                        .working
                        .iter()
                        .filter(|c| c.name.to_lowercase().contains(&needle))
                        .collect();
                    if ui.input(|i| i.key_pressed(egui::Key::Enter))
                        && let Some(c) = matches.first()
                    {
                        chosen = Some(c.id);
                    }
                    egui::ScrollArea::vertical()
                        .max_height(300.0)
                        .show(ui, |ui| {
                            for c in &matches {
                                if ui.selectable_label(false, &c.name).clicked() {
                                    chosen = Some(c.id);
                                }
                            }
                        });
                });
            let escape = ctx.input(|i| i.key_pressed(egui::Key::Escape));
            match (chosen, selected_object) {
                (Some(class), Some(object)) => {
                    commands.push(UiCommand::Edit(Edit::SetClass { object, class }));
                }
                _ if open && !escape => self.class_search = Some(search),
                _ => {}
            }
        }
        if self.help_open {
            let mut open = true;
            // At most the window's height, the list scrolling within it (in a small window
            // its end was cut off).
            egui::Window::new("Keyboard shortcuts")
            .id(egui::Id::unique(SHORTCUTS_WINDOW))
            .open(&mut open)
            .max_height((ctx.content_rect().height() - 80.0).max(120.0))
            .show(ctx, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    egui::Grid::new("help").striped(true).show(ui, |ui| {
                        for c in UiCommand::ALL {
                            let keys: Vec<String> =
                                c.shortcuts().iter().map(|s| ctx.format_shortcut(s)).collect();
                            ui.label(keys.join(", "));
                            ui.label(c.label());
                            ui.end_row();
                        }
                    });
                    ui.label(
                        "Drag from a region (or Shift/right-drag from a vertex) onto its supporter.",
                    );
                });
            });
            self.help_open = open;
        }
        if let Some(a) = self.recovery_offer.clone() {
            let mut decision = None;
            egui::Window::new("Unsaved edits found")
                .collapsible(false)
                .show(ctx, |ui| {
                    ui.label(format!(
                        "{} has edits from an earlier session that were never saved.",
                        fonts::shown(&a.frame.name)
                    ));
                    ui.horizontal(|ui| {
                        if ui.button("Recover").clicked() {
                            decision = Some(true);
                        }
                        if ui.button("Discard").clicked() {
                            decision = Some(false);
                        }
                    });
                });
            match decision {
                Some(true) => commands.push(UiCommand::RecoverEdits),
                Some(false) => commands.push(UiCommand::DiscardRecovery),
                None => {}
            }
        }
        commands
    }
}
