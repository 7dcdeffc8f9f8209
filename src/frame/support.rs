//! Support annotations of a frame in NYUv2's `support_labels` convention: rows
//! `[supported, supporting, type]` over instance ids, type 1 = from below, 2 = from behind;
//! supporting 0 with type 0 is the floor's own row, with type 1 or 2 a hidden supporter.

use serde::{Deserialize, Serialize};

/// How an object is held up: the paper's two support types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SupportType {
    Below,
    Behind,
}

impl SupportType {
    /// NYUv2's code: 1 below, 2 behind.
    #[must_use]
    pub fn code(self) -> i32 {
        match self {
            SupportType::Below => 1,
            SupportType::Behind => 2,
        }
    }

    #[must_use]
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            1 => Some(SupportType::Below),
            2 => Some(SupportType::Behind),
            _ => None,
        }
    }

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            SupportType::Below => "below",
            SupportType::Behind => "behind",
        }
    }
}

/// What supports one object, in terms of instance ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Supporter {
    /// The floor needs no support.
    Floor,
    /// Supported by another instance.
    Instance(u16, SupportType),
    /// Supported by something not visible.
    Hidden(SupportType),
}

/// Reads one `support_labels` row; `None` for a row NYUv2 would not write (negative ids,
/// unknown type codes).
#[must_use]
pub fn parse_row(row: [i32; 3]) -> Option<(u16, Supporter)> {
    let supported = u16::try_from(row[0]).ok().filter(|&s| s > 0)?;
    let supporter = match (row[1], row[2]) {
        (0, 0) => Supporter::Floor,
        (0, t) => Supporter::Hidden(SupportType::from_code(t)?),
        (s, t) => Supporter::Instance(u16::try_from(s).ok()?, SupportType::from_code(t)?),
    };
    Some((supported, supporter))
}

/// The annotations a dataset may hold for a frame beyond its labels: support rows and each
/// instance's colour name.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameAnnotation {
    pub support_labels: Vec<[i32; 3]>,
    /// Colour name per instance id (empty where unknown).
    #[serde(default)]
    pub colours: std::collections::BTreeMap<u16, String>,
}

/// The part of a generated frame's `truth.json` that a frame folder's annotation needs.
#[derive(Deserialize)]
struct TruthFile {
    support_labels: Vec<[i32; 3]>,
    #[serde(default)]
    objects: Vec<TruthObject>,
}

#[derive(Deserialize)]
struct TruthObject {
    instance: u16,
    #[serde(default)]
    colour: String,
}

/// Reads `truth.json` of a frame folder, if it has one.
pub fn read_folder_annotation(
    dir: &std::path::Path,
) -> Result<Option<FrameAnnotation>, super::FrameError> {
    let path = dir.join("truth.json");
    if !path.is_file() {
        return Ok(None);
    }
    let text = crate::util::output::read_regular_string(&path)
        .map_err(|e| super::FrameError::io(&path, e))?;
    let t: TruthFile =
        serde_json::from_str(&text).map_err(|e| super::FrameError::json(&path, e))?;
    Ok(Some(FrameAnnotation {
        support_labels: t.support_labels,
        colours: t
            .objects
            .into_iter()
            .filter(|o| !o.colour.is_empty())
            .map(|o| (o.instance, o.colour))
            .collect(),
    }))
}
