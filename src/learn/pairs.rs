//! The support pairs the support classifier reads: every (region, candidate supporter) pair
//! of a frame, its 20 support features and, where the frame is annotated, its label (below,
//! behind, none).

use crate::features::{SupportContext, support_features, support_features_hidden};
use crate::frame::support::SupportType;
use crate::regions::PreparedFrame;
use crate::regions::truth::RegionSupporter;

/// The labels, in the model's order.
pub const SUPPORT_LABELS: [&str; 3] = ["below", "behind", "none"];
pub const BELOW: usize = 0;
pub const BEHIND: usize = 1;
pub const NONE: usize = 2;

/// The candidate supporter of a pair: a region id, or the hidden supporter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Candidate {
    Region(usize),
    Hidden,
}

/// The label of pair (i, candidate) under the ground truth; `None` where region i's support
/// is unknown or i is the floor (the floor is supported by nothing).
fn pair_label(truth: RegionSupporter, c: Candidate) -> Option<usize> {
    let hit = |t: SupportType| match t {
        SupportType::Below => BELOW,
        SupportType::Behind => BEHIND,
    };
    match (truth, c) {
        (RegionSupporter::Floor | RegionSupporter::Unknown, _) => None,
        (
            RegionSupporter::Region {
                region,
                support_type,
            },
            Candidate::Region(j),
        ) if region == j => Some(hit(support_type)),
        (RegionSupporter::Hidden { support_type }, Candidate::Hidden) => Some(hit(support_type)),
        _ => Some(NONE),
    }
}

/// Every labelled pair of a frame: features and label.
#[must_use]
pub fn frame_pairs(f: &PreparedFrame) -> Vec<([f64; 20], usize)> {
    let ctx = SupportContext::new(&f.regions, f.analysis.camera());
    let mut out = Vec::new();
    for (i, r) in f.regions.iter().enumerate() {
        let truth = f.supporters[i];
        if let Some(l) = pair_label(truth, Candidate::Hidden) {
            out.push((support_features_hidden(r), l));
        }
        for (j, s) in f.regions.iter().enumerate() {
            if i == j {
                continue;
            }
            if let Some(l) = pair_label(truth, Candidate::Region(j)) {
                out.push((support_features(&ctx, r, s), l));
            }
        }
    }
    out
}

/// The features of every ordered (region, candidate supporter) pair of a frame, labelled or
/// not, as inference reads them (the domain-gap report compares these).
#[must_use]
pub fn all_pairs(f: &PreparedFrame) -> Vec<[f64; 20]> {
    let ctx = SupportContext::new(&f.regions, f.analysis.camera());
    let mut out = Vec::new();
    for (i, r) in f.regions.iter().enumerate() {
        for (j, s) in f.regions.iter().enumerate() {
            if i != j {
                out.push(support_features(&ctx, r, s));
            }
        }
    }
    out
}
