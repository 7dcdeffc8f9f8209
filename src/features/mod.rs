//! Features of regions and region pairs, computed from the regions stage and shared by the
//! learned parts: the 20 support features F_SP(i, j) of the paper's supplementary table
//! ([`support`]), region features for the class classifier ([`region`]), colour statistics
//! ([`colour`]), geometric evidence for the structure classes ([`structure`]) and dense descriptors for the scene classifier ([`scene`]).

pub mod colour;
pub mod region;
pub mod scene;
pub mod structure;
pub mod support;

pub use support::{
    SUPPORT_FEATURE_NAMES, SupportContext, support_features, support_features_hidden,
};
