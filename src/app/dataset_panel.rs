//! The dataset panel: the frames with their status (not annotated, inferred, edited,
//! verified), filtered by scene type or to frames not verified; a click opens a frame.

use support_graph::annotate::store::{AnnotationFolder, FrameStatus};
use support_graph::frame::classes::ClassList;
use support_graph::frame::{Dataset, FrameInfo};
use support_graph::graph::file::GraphError;

use super::{Settings, UiCommand, fonts};

/// Per-frame status in the dataset panel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    NotAnnotated,
    Inferred,
    Edited,
    Verified,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::NotAnnotated => "not annotated",
            Status::Inferred => "inferred",
            Status::Edited => "edited",
            Status::Verified => "verified",
        }
    }
}

/// The dataset panel's state: each frame's status.
#[derive(Default)]
pub struct DatasetPanel {
    /// By frame index.
    pub status: Vec<Status>,
}

impl DatasetPanel {
    /// Every frame not annotated, then the saved ones as the annotation folder has them.
    pub fn read_statuses(
        &mut self,
        dataset: &dyn Dataset,
        folder: &AnnotationFolder,
    ) -> Result<(), GraphError> {
        self.status = vec![Status::NotAnnotated; dataset.len()];
        let saved = folder.statuses()?;
        for f in dataset.frames() {
            if let (Some(s), Some(slot)) = (saved.get(&f.name), self.status.get_mut(f.index)) {
                *slot = match s {
                    FrameStatus::Edited => Status::Edited,
                    FrameStatus::Verified => Status::Verified,
                };
            }
        }
        Ok(())
    }

    /// Marks a frame inferred unless it is annotated already.
    pub fn inferred(&mut self, index: usize) {
        if let Some(s) = self.status.get_mut(index)
            && *s == Status::NotAnnotated
        {
            *s = Status::Inferred;
        }
    }

    /// The panel over `frames` in the order given; `unsaved(index)` is the status a frame's
    /// unsaved edits will be saved with (shown with a `*`), `doubt(index)` the confidence
    /// shown beside it (in doubt order). Returns the frame clicked, to open.
    pub fn ui(
        &self,
        ui: &mut egui::Ui,
        settings: &mut Settings,
        frames: &[FrameInfo],
        unsaved: impl Fn(usize) -> Option<Status>,
        doubt: impl Fn(usize) -> Option<f64>,
    ) -> Option<UiCommand> {
        let cl = ClassList::builtin();
        ui.heading("Frames");
        let count = |s: Status| self.status.iter().filter(|x| **x == s).count();
        ui.label(format!(
            "{} frames: {} inferred, {} edited, {} verified",
            self.status.len(),
            count(Status::Inferred),
            count(Status::Edited),
            count(Status::Verified)
        ));
        egui::ComboBox::from_label("scene type")
            .selected_text(
                settings
                    .scene_filter
                    .and_then(|s| cl.scene_types.get(s))
                    .map_or("all", String::as_str),
            )
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut settings.scene_filter, None, "all");
                for (k, s) in cl.scene_types.iter().enumerate() {
                    ui.selectable_value(&mut settings.scene_filter, Some(k), s);
                }
            });
        ui.checkbox(&mut settings.only_not_done, "only frames not verified");
        ui.checkbox(
            &mut settings.doubt_order,
            "order by doubt (least confident first)",
        );
        let mut pick = None;
        egui::ScrollArea::vertical().show(ui, |ui| {
            for f in frames {
                if settings.scene_filter.is_some() && f.scene_type != settings.scene_filter {
                    continue;
                }
                let status = self
                    .status
                    .get(f.index)
                    .copied()
                    .unwrap_or(Status::NotAnnotated);
                if settings.only_not_done && status == Status::Verified {
                    continue;
                }
                let scene = f
                    .scene_type
                    .and_then(|s| cl.scene_types.get(s))
                    .map_or("-", String::as_str);
                // Verified or edited and not saved yet: what it will be, marked unsaved.
                let (status, mark) = match unsaved(f.index) {
                    Some(s) => (s, " *"),
                    None => (status, ""),
                };
                let doubt = doubt(f.index).map_or_else(String::new, |c| {
                    format!("  {}", super::confidence_view::percent(c))
                });
                let text = format!(
                    "{:>3} {}  {scene}  ({}){mark}{doubt}",
                    f.index,
                    fonts::shown(&f.name),
                    status.name()
                );
                if ui
                    .selectable_label(f.index == settings.frame, text)
                    .clicked()
                {
                    pick = Some(f.index);
                }
            }
        });
        pick.map(UiCommand::OpenFrame)
    }
}
