//! The status bar beside the menus: the dataset, the frame loading, inference on all frames
//! (with its cancel button), missing models, and the last notice.

use std::sync::atomic::Ordering;

use egui::Color32;

use super::fonts;
use super::worker::BatchProgress;

/// A line for the user: what happened, or what went wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct Notice {
    pub text: String,
    pub error: bool,
}

/// What the status bar shows, borrowed from the app for one frame.
pub struct StatusBar<'a> {
    /// The dataset's description.
    pub dataset: &'a str,
    /// The frame being loaded.
    pub loading: Option<usize>,
    /// Inference on all frames, while it runs.
    pub batch: Option<&'a BatchProgress>,
    /// Why there is no inference (no models).
    pub models_error: Option<&'a str>,
    /// The model set inference uses and what its class model was trained on.
    pub models: Option<String>,
    pub notice: Option<&'a Notice>,
}

impl StatusBar<'_> {
    pub fn ui(self, ui: &mut egui::Ui) {
        ui.label(fonts::shown(self.dataset));
        if let Some(i) = self.loading {
            // A label, not a spinner: a spinner repaints without end, and the worker's message
            // repaints when the frame is there.
            ui.label(format!("loading frame {i}..."));
        }
        if let Some(b) = self.batch {
            let done = b.done.load(Ordering::Relaxed);
            ui.add(
                egui::ProgressBar::new(done as f32 / b.total.max(1) as f32)
                    .desired_width(160.0)
                    .text(format!("inference {done}/{}", b.total)),
            );
            if ui.button("cancel").clicked() {
                b.cancel.store(true, Ordering::Relaxed);
            }
        }
        if let Some(m) = &self.models {
            ui.separator();
            ui.label(m);
        }
        if let Some(e) = self.models_error {
            ui.colored_label(Color32::YELLOW, format!("no inference: {e}"));
        }
        if let Some(n) = self.notice {
            ui.separator();
            if n.error {
                ui.colored_label(Color32::from_rgb(255, 90, 90), &n.text);
            } else {
                ui.label(&n.text);
            }
        }
    }
}
