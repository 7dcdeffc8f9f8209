//! Timing the real window (`support-graph gui PATH --time-window`): once the frame is open,
//! the interval between frames while repainting continuously, then one edit, its
//! re-inference, and (with inference after every edit turned on) one more edit with its
//! inference, each until the frame that shows it has been presented (the next frame
//! begins), printed; then the window closes. Offscreen timing (`render --edit`) includes the
//! read-back of every frame, which a window does not do.

use std::time::{Duration, Instant};

use support_graph::annotate::Edit;
use support_graph::frame::support::SupportType;
use support_graph::regions::truth::RegionSupporter;

use super::ViewerApp;
use super::commands::UiCommand;

/// Frames timed while repainting, after the frame loaded and a few warm-up frames.
const FRAMES: usize = 30;
const WARM_UP: usize = 5;

/// The edit both timings make: the first object resting on another now rests on a hidden
/// supporter (an annotator's correction), and how many regions the frame shows.
pub fn edit_to_time(app: &ViewerApp) -> Option<(UiCommand, usize)> {
    let ed = app.open.editor.as_ref()?;
    let object = ed
        .annotation
        .live_objects()
        .find(|(_, o)| matches!(o.supporter, RegionSupporter::Region { .. }))
        .map(|(k, _)| k)?;
    Some((
        UiCommand::Edit(Edit::SetSupporter {
            object,
            supporter: RegionSupporter::Hidden {
                support_type: SupportType::Below,
            },
        }),
        ed.derived.regions.len(),
    ))
}

#[derive(Debug)]
enum Stage {
    Loading,
    WarmUp(usize),
    Frames {
        last: Instant,
        intervals: Vec<f64>,
    },
    /// The edit was applied at this instant; the next frame start ends it.
    EditShown(Instant),
    /// Re-inference was asked for at this instant; waiting for the frame after the one
    /// that took its answer.
    Reinferring(Instant),
    /// Inference after every edit is being turned on.
    TurningOnReinferOnEdit,
    /// An edit was applied with inference after every edit on; waiting for the frame
    /// after the one that took inference's answer.
    EditAndInference(Instant),
    Done,
}

/// The state of a window timing run.
#[derive(Debug)]
pub struct WindowTiming {
    stage: Stage,
    regions: usize,
    frame_ms: f64,
    edit_ms: f64,
    reinfer_ms: f64,
    reinfer_worker_ms: f64,
    /// The user's "inference after every edit", put back when the timing ends.
    user_reinfer_on_edit: bool,
    started: Instant,
}

impl WindowTiming {
    /// A timing run; the app must start with inference after every edit off, and
    /// `user_reinfer_on_edit` is the user's setting, put back at the end.
    pub fn new(user_reinfer_on_edit: bool) -> Self {
        Self {
            user_reinfer_on_edit,
            ..Self::default()
        }
    }
}

impl Default for WindowTiming {
    fn default() -> Self {
        Self {
            user_reinfer_on_edit: false,
            stage: Stage::Loading,
            regions: 0,
            frame_ms: 0.0,
            edit_ms: 0.0,
            reinfer_ms: 0.0,
            reinfer_worker_ms: 0.0,
            started: Instant::now(),
        }
    }
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1000.0
}

impl WindowTiming {
    /// Runs at the end of every frame: the frame that took inference's answer asks for the
    /// next, whose start says it was presented.
    pub fn after_frame(&self, app: &ViewerApp, ctx: &egui::Context) {
        if matches!(
            self.stage,
            Stage::Reinferring(_) | Stage::EditAndInference(_)
        ) && app.open.reinfer_ms.is_some()
        {
            ctx.request_repaint();
        }
    }

    /// Runs at the start of every frame, before the UI; returns a command to apply.
    pub fn step(&mut self, app: &ViewerApp, ctx: &egui::Context) -> Option<UiCommand> {
        // Repaint continuously, except while inference runs: then the window idles as it
        // does in use, and the worker's answer wakes it.
        if !matches!(
            self.stage,
            Stage::Reinferring(_) | Stage::EditAndInference(_)
        ) {
            ctx.request_repaint();
        }
        if self.started.elapsed() > Duration::from_mins(5) {
            eprintln!("support-graph: window timing gave up after 300 s");
            self.stage = Stage::Done;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        match &mut self.stage {
            Stage::Loading => {
                if app.open.current.is_some() && app.open.editor.is_some() {
                    self.stage = Stage::WarmUp(0);
                }
                None
            }
            Stage::WarmUp(n) => {
                *n += 1;
                if *n >= WARM_UP {
                    self.stage = Stage::Frames {
                        last: Instant::now(),
                        intervals: Vec::new(),
                    };
                }
                None
            }
            Stage::Frames { last, intervals } => {
                intervals.push(ms(*last));
                *last = Instant::now();
                if intervals.len() < FRAMES {
                    return None;
                }
                self.frame_ms = support_graph::util::median(intervals);
                if let Some((cmd, regions)) = edit_to_time(app) {
                    self.regions = regions;
                    self.stage = Stage::EditShown(Instant::now());
                    return Some(cmd);
                }
                println!(
                    "one frame {:.1} ms (median of {FRAMES}); no object rests on another: no edit timed",
                    self.frame_ms
                );
                self.stage = Stage::Done;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                None
            }
            Stage::EditShown(t) => {
                self.edit_ms = ms(*t);
                self.stage = Stage::Reinferring(Instant::now());
                Some(UiCommand::Reinfer)
            }
            Stage::Reinferring(t) => {
                // The answer was taken in the last frame, which has now been presented.
                self.reinfer_worker_ms = app.open.reinfer_ms?;
                self.reinfer_ms = ms(*t);
                self.stage = Stage::TurningOnReinferOnEdit;
                (!app.settings.reinfer_on_edit).then_some(UiCommand::ToggleReinferOnEdit)
            }
            Stage::TurningOnReinferOnEdit => {
                let (cmd, _) = edit_to_time(app)?;
                self.stage = Stage::EditAndInference(Instant::now());
                Some(cmd)
            }
            Stage::EditAndInference(t) => {
                let worker_ms = app.open.reinfer_ms?;
                println!(
                    "window, {} regions: one frame {:.1} ms (median of {FRAMES}, repainting continuously); edit shown {:.1} ms after the command; inference again shown {:.1} ms after its command ({:.1} ms of it on the worker); with inference after every edit, an edit and its inference shown {:.1} ms after the edit ({:.1} ms on the worker)",
                    self.regions,
                    self.frame_ms,
                    self.edit_ms,
                    self.reinfer_ms,
                    self.reinfer_worker_ms,
                    ms(*t),
                    worker_ms
                );
                self.stage = Stage::Done;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                (app.settings.reinfer_on_edit != self.user_reinfer_on_edit)
                    .then_some(UiCommand::ToggleReinferOnEdit)
            }
            Stage::Done => None,
        }
    }
}
