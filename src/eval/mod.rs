//! Evaluation: support accuracy against ground truth (Silberman et al.'s measure, as the
//! paper counts it).

pub mod compare;
pub mod domain_gap;
pub mod judged;
pub mod measures;
pub mod plots;
pub mod support;

pub use support::{SupportScore, score_frame};
