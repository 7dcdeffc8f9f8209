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
}

/// The supporter of each label region (by instance id, its `origin`), from `support_labels`
/// rows. A supporter instance without a region (too small, not labelled) counts as hidden.
#[must_use]
pub fn region_supporters(regions: &[Region], support_labels: &[[i32; 3]]) -> Vec<RegionSupporter> {
    let region_of = |instance: u16| {
        regions
            .iter()
            .find(|r| r.source == RegionSource::Labels && r.origin == usize::from(instance))
            .map(|r| r.id)
    };
    let mut out = vec![RegionSupporter::Unknown; regions.len()];
    for row in support_labels {
        let Some((supported, supporter)) = parse_row(*row) else {
            continue;
        };
        let Some(i) = region_of(supported) else {
            continue;
        };
        out[i] = match supporter {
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
    }
    out
}
