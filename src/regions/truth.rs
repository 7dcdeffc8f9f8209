//! The ground truth of a frame's regions: which region supports which, translated from the
//! frame's instance-level support annotations.

use crate::frame::support::{SupportType, Supporter, parse_row};

use super::{Region, RegionSource};

/// The supporter of one region: what the support inference chooses as S_i and ST_i.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum RegionSupporter {
    /// The region is the floor and needs no support.
    Floor,
    /// Supported by region `region` (its id) with the support type.
    Region {
        region: usize,
        support_type: SupportType,
    },
    /// Supported by something not among the regions (hidden).
    Hidden { support_type: SupportType },
    /// The annotation says nothing about this region.
    Unknown,
}

impl RegionSupporter {
    #[must_use]
    pub fn support_type(self) -> Option<SupportType> {
        match self {
            RegionSupporter::Region { support_type, .. }
            | RegionSupporter::Hidden { support_type } => Some(support_type),
            _ => None,
        }
    }

    /// Whether two supporters name the same supporter (the same region, both hidden, both
    /// the floor, both unknown), whatever their support types.
    #[must_use]
    pub fn same_target(&self, other: &Self) -> bool {
        match (self, other) {
            (
                RegionSupporter::Region { region: a, .. },
                RegionSupporter::Region { region: b, .. },
            ) => a == b,
            (RegionSupporter::Hidden { .. }, RegionSupporter::Hidden { .. }) => true,
            (a, b) => a == b,
        }
    }
}

/// The supporter of each label region (by instance id, its `origin`), from `support_labels`
/// rows, and the other supporters of regions with several rows. A supporter instance without
/// a region (too small, not labelled) counts as hidden.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RegionTruth {
    /// Per region (by id): the supporter of its first row (what training learns).
    pub supporters: Vec<RegionSupporter>,
    /// (region, supporter) of every further row of a region, in row order: Silberman et al.'s
    /// evaluation counts a prediction right when it names any of a region's supporters, with
    /// the type of the first row that matches.
    pub alternatives: Vec<(usize, RegionSupporter)>,
}

/// [`RegionTruth`] of label regions from `support_labels` rows.
#[must_use]
pub fn region_truth(regions: &[Region], support_labels: &[[i32; 3]]) -> RegionTruth {
    let region_of = |instance: u16| {
        regions
            .iter()
            .find(|r| r.source == RegionSource::Labels && r.origin == usize::from(instance))
            .map(|r| r.id)
    };
    let mut out = RegionTruth {
        supporters: vec![RegionSupporter::Unknown; regions.len()],
        alternatives: Vec::new(),
    };
    for row in support_labels {
        let Some((supported, supporter)) = parse_row(*row) else {
            continue;
        };
        let Some(i) = region_of(supported) else {
            continue;
        };
        let s = match supporter {
            Supporter::Floor => RegionSupporter::Floor,
            Supporter::Hidden(t) => RegionSupporter::Hidden { support_type: t },
            Supporter::Instance(s, t) => match region_of(s) {
                Some(j) if j != i => RegionSupporter::Region {
                    region: j,
                    support_type: t,
                },
                _ => RegionSupporter::Hidden { support_type: t },
            },
        };
        if out.supporters[i] == RegionSupporter::Unknown {
            out.supporters[i] = s;
        } else if out.supporters[i] != s && !out.alternatives.contains(&(i, s)) {
            out.alternatives.push((i, s));
        }
    }
    out
}

/// The supporter of each label region: [`region_truth`]'s first rows.
#[must_use]
pub fn region_supporters(regions: &[Region], support_labels: &[[i32; 3]]) -> Vec<RegionSupporter> {
    region_truth(regions, support_labels).supporters
}
