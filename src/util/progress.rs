//! Progress of long work in the library (preparing training frames, training from
//! annotations), reported to the caller's callback: the command line's progress bar, the
//! viewer's status bar. The one type every such loop reports through.

/// How far long work has come.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// Frames done so far, of all.
    Frames { done: usize, total: usize },
    /// The models are being fitted (one step: a fit does not report its own progress).
    Fitting,
    /// The work is finished.
    Done,
}

/// The callback long work reports its [`Progress`] to; called from worker threads.
pub type OnProgress<'a> = &'a (dyn Fn(Progress) + Sync);
