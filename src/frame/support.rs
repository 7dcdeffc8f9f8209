//! Support annotations of a frame in NYUv2's `support_labels` convention (Silberman et al.'s
//! toolbox): rows `[supported, supporting, type]` over region ids, type 1 = vertical (from
//! below), 2 = horizontal (from behind); supporting 0 with type 0 is the floor's own row; a
//! supporting value of 0 or less (the toolbox writes -1) with type 1 or 2 is a hidden supporter.
//! The toolbox's labelling code also knows type 3 (hanging), which its evaluation refuses, and
//! so do we. One region may have several rows (several supporters).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{FrameError, InstanceMap, LabelMap};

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

/// Reads one `support_labels` row; `None` for a row the toolbox would not write (see
/// [`check_row`] for why).
#[must_use]
pub fn parse_row(row: [i32; 3]) -> Option<(u16, Supporter)> {
    let supported = u16::try_from(row[0]).ok().filter(|&s| s > 0)?;
    let supporter = match (row[1], row[2]) {
        (0, 0) => Supporter::Floor,
        (s, t) if s <= 0 => Supporter::Hidden(SupportType::from_code(t)?),
        (s, t) => Supporter::Instance(u16::try_from(s).ok()?, SupportType::from_code(t)?),
    };
    Some((supported, supporter))
}

/// Why a `support_labels` row cannot be used, in words; `None` for a good row.
#[must_use]
pub fn check_row(row: [i32; 3]) -> Option<String> {
    let [supported, supporter, code] = row;
    if supported <= 0 || supported > i32::from(u16::MAX) {
        return Some(format!("supported region {supported} is not a region id"));
    }
    match code {
        0 if supporter != 0 => Some(format!(
            "type 0 (the floor's own row) with supporter {supporter}, expected 0"
        )),
        0..=2 => (supporter > i32::from(u16::MAX))
            .then(|| format!("supporter {supporter} is not a region id")),
        3 => Some(
            "type 3 (hanging support), which Silberman et al.'s evaluation refuses; \
             only 1 (from below) and 2 (from behind) are scored"
                .to_owned(),
        ),
        t => Some(format!(
            "unknown support type {t} (1 below, 2 behind, 0 the floor's row)"
        )),
    }
}

/// Checks a frame's support rows against its regions: each row must be one the toolbox
/// writes ([`check_row`]), name regions the frame has, and make sense for the regions'
/// structure classes (nothing supports the floor; a prop supports no floor or wall). Returns
/// each bad row's position with a message naming the row (1-based) and its values. Rows of
/// support labels that belong to another frame fail these checks in numbers.
#[must_use]
pub fn check_rows(
    rows: &[[i32; 3]],
    labels: &LabelMap,
    instances: &InstanceMap,
) -> Vec<(usize, String)> {
    use super::classes::{ClassList, StructureClass};
    let classes = ClassList::builtin();
    // Each region's class: the most frequent label under it.
    // Counted a run of one (region, label) pair at a time: neighbouring pixels mostly share
    // both.
    let mut votes: BTreeMap<u16, BTreeMap<u16, usize>> = BTreeMap::new();
    let mut pairs = instances.map.values.iter().zip(&labels.values).peekable();
    while let Some((&i, &c)) = pairs.next() {
        let mut n = 1;
        while pairs.next_if(|&(&j, &d)| (j, d) == (i, c)).is_some() {
            n += 1;
        }
        if i != 0 {
            *votes.entry(i).or_default().entry(c).or_insert(0) += n;
        }
    }
    let count = votes.keys().next_back().copied().unwrap_or(0);
    let class_of = |r: i32| {
        u16::try_from(r)
            .ok()
            .and_then(|r| votes.get(&r))
            .and_then(|v| v.iter().max_by_key(|(c, n)| (**n, std::cmp::Reverse(**c))))
            .map(|(c, _)| *c)
    };
    let name = |c: u16| {
        if c == 0 {
            "unlabeled".to_owned()
        } else {
            classes.working_name(c).to_owned()
        }
    };
    let mut problems = Vec::new();
    for (k, &row) in rows.iter().enumerate() {
        let say = |m: String| (k, format!("row {} {row:?}: {m}", k + 1));
        if let Some(m) = check_row(row) {
            problems.push(say(m));
            continue;
        }
        let [a, b, t] = row;
        let beyond = |r: i32| r > i32::from(count);
        if beyond(a) || beyond(b) {
            problems.push(say(format!(
                "names region {} but the frame has {count} regions",
                if beyond(a) { a } else { b }
            )));
            continue;
        }
        let (Some(ca), cb) = (class_of(a), if b > 0 { class_of(b) } else { None }) else {
            problems.push(say(format!("region {a} has no pixels in the frame")));
            continue;
        };
        let sa = classes.structure_of(ca);
        if t == 0 && sa != StructureClass::Floor {
            problems.push(say(format!("a floor row for {}", with_article(&name(ca)))));
        } else if t != 0 && sa == StructureClass::Floor {
            problems.push(say(format!(
                "a floor supported by {}",
                cb.map_or("a hidden supporter".to_owned(), |c| with_article(&name(c)))
            )));
        } else if let Some(cb) = cb
            && classes.structure_of(cb) == StructureClass::Prop
            && matches!(sa, StructureClass::Structure)
        {
            problems.push(say(format!(
                "{} supported by {}",
                with_article(&name(ca)),
                with_article(&name(cb))
            )));
        }
    }
    // Regions that support one another in a cycle (two that support each other, or a
    // longer ring): the row that closes the cycle, the latest in the file, cannot be meant.
    // A region's first row is its supporter, as for training.
    let bad: std::collections::BTreeSet<usize> = problems.iter().map(|(k, _)| *k).collect();
    let mut first: BTreeMap<i32, (i32, usize)> = BTreeMap::new();
    for (k, &[a, b, _]) in rows.iter().enumerate() {
        if !bad.contains(&k) && b > 0 {
            first.entry(a).or_insert((b, k));
        }
    }
    while let Some(cycle) = first_support_cycle(&first) {
        let Some((last, region)) = cycle
            .iter()
            .filter_map(|r| first.get(r).map(|&(_, k)| (k, *r)))
            .max()
        else {
            break;
        };
        let others: Vec<String> = cycle
            .iter()
            .filter(|&&r| r != region)
            .filter_map(|r| first.get(r).map(|&(_, k)| (k + 1).to_string()))
            .collect();
        let message = if cycle.len() == 2 {
            format!(
                "row {} {:?}: regions {} and {} support each other (row {})",
                last + 1,
                rows[last],
                cycle[0],
                cycle[1],
                others.join(", ")
            )
        } else {
            let ring: Vec<String> = cycle.iter().map(ToString::to_string).collect();
            format!(
                "row {} {:?}: regions {} support one another in a cycle (rows {})",
                last + 1,
                rows[last],
                ring.join(" -> "),
                others.join(", ")
            )
        };
        problems.push((last, message));
        first.remove(&region);
    }
    problems.sort_by_key(|(k, _)| *k);
    problems
}

/// The first cycle along "supported by" in `first` (region -> its supporter and row), its
/// regions in order from the smallest id; none when the supports form a forest.
fn first_support_cycle(first: &BTreeMap<i32, (i32, usize)>) -> Option<Vec<i32>> {
    // 1 on the current walk, 2 done.
    let mut state: BTreeMap<i32, u8> = BTreeMap::new();
    for &start in first.keys() {
        let mut path = Vec::new();
        let mut v = start;
        while !state.contains_key(&v) {
            state.insert(v, 1);
            path.push(v);
            match first.get(&v) {
                Some(&(s, _)) => v = s,
                None => break,
            }
        }
        if state.get(&v) == Some(&1)
            && first.contains_key(&v)
            && let Some(from) = path.iter().position(|&x| x == v)
        {
            let mut cycle = path[from..].to_vec();
            let low = cycle
                .iter()
                .enumerate()
                .min_by_key(|(_, r)| **r)
                .map_or(0, |(i, _)| i);
            cycle.rotate_left(low);
            return Some(cycle);
        }
        for x in path {
            state.insert(x, 2);
        }
    }
    None
}

/// The annotations a dataset may hold for a frame beyond its labels: support rows and each
/// instance's colour name.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameAnnotation {
    /// Rows in file order; a region with several supporters has several rows, the first of
    /// which is its supporter for training.
    pub support_labels: Vec<[i32; 3]>,
    /// Colour name per instance id (empty where unknown).
    #[serde(default)]
    pub colours: std::collections::BTreeMap<u16, String>,
    /// Rows that cannot be right for this frame ([`check_rows`]), one message each; they are
    /// left out of training and scoring.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub problems: Vec<String>,
}

impl FrameAnnotation {
    /// The annotation with the rows that cannot be right for the frame left out
    /// ([`check_rows`]), each with its reason in [`Self::problems`].
    #[must_use]
    pub fn checked(mut self, labels: &LabelMap, instances: &InstanceMap) -> Self {
        let bad = check_rows(&self.support_labels, labels, instances);
        let left_out: std::collections::BTreeSet<usize> = bad.iter().map(|(k, _)| *k).collect();
        self.problems.extend(bad.into_iter().map(|(_, m)| m));
        let mut k = 0;
        self.support_labels.retain(|_| {
            k += 1;
            !left_out.contains(&(k - 1))
        });
        self
    }
}

/// Format name of `truth.json`.
pub const TRUTH_FORMAT: &str = "support-graph/synth-truth";

/// The version of `truth.json` this program writes and reads.
pub const TRUTH_VERSION: u32 = 1;

/// The part of a generated frame's `truth.json` that a frame folder's annotation needs (a
/// file written by hand may leave out the format and version).
#[derive(Deserialize)]
struct TruthFile {
    #[serde(default)]
    format: Option<String>,
    #[serde(default)]
    version: Option<u32>,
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
    if let Some(f) = t.format.as_ref().filter(|f| *f != TRUTH_FORMAT) {
        return Err(super::FrameError::format(
            &path,
            format!("format is '{f}', expected '{TRUTH_FORMAT}'"),
        ));
    }
    if let Some(v) = t.version.filter(|&v| v > TRUTH_VERSION) {
        return Err(super::FrameError::format(
            &path,
            format!("format version {v} is newer than this program reads ({TRUTH_VERSION})"),
        ));
    }
    Ok(Some(FrameAnnotation {
        support_labels: t.support_labels,
        colours: t
            .objects
            .into_iter()
            .filter(|o| !o.colour.is_empty())
            .map(|o| (o.instance, o.colour))
            .collect(),
        problems: Vec::new(),
    }))
}

/// Reads NYUv2's `support_labels.mat` (Silberman et al.): the variable `supportLabels`, a
/// cell with one N x 3 matrix per image of rows `[supported, supporting, type]` over region
/// ids (MATLAB v5 or v7.3). Returns the rows of each image, in file order.
pub fn read_support_labels_mat(path: &Path) -> Result<Vec<Vec<[i32; 3]>>, FrameError> {
    use crate::frame::matlab::{MatValue, read_variable};
    let err = |m: String| FrameError::format(path, m);
    let v = read_variable(path, "supportLabels").map_err(|e| err(e.to_string()))?;
    let items = v
        .items()
        .ok_or_else(|| err(format!("supportLabels is a {}, expected a cell", v.class())))?;
    let mut out = Vec::with_capacity(items.len());
    for (k, item) in items.iter().enumerate() {
        if let MatValue::Empty { .. } = item {
            out.push(Vec::new());
            continue;
        }
        let dims = item.dims();
        let values = item.numbers().ok_or_else(|| {
            err(format!(
                "supportLabels{{{}}}: a {}, expected numbers",
                k + 1,
                item.class()
            ))
        })?;
        let rows = dims.first().copied().unwrap_or(0);
        if values.is_empty() {
            out.push(Vec::new());
            continue;
        }
        if dims.len() != 2 || dims[1] != 3 || rows * 3 != values.len() {
            return Err(err(format!(
                "supportLabels{{{}}}: {dims:?}, expected N x 3",
                k + 1
            )));
        }
        // Column-major: column c of row r is values[c * rows + r].
        let mut image = Vec::with_capacity(rows);
        for r in 0..rows {
            let get = |c: usize| values[c * rows + r];
            let row = [get(0), get(1), get(2)];
            if row
                .iter()
                .any(|x| !x.is_finite() || x.fract() != 0.0 || x.abs() > f64::from(i32::MAX))
            {
                return Err(err(format!(
                    "supportLabels{{{}}} row {}: {row:?} are not integers",
                    k + 1,
                    r + 1
                )));
            }
            image.push([row[0] as i32, row[1] as i32, row[2] as i32]);
        }
        out.push(image);
    }
    Ok(out)
}

/// "a table", "an other prop".
fn with_article(name: &str) -> String {
    let vowel = name.starts_with(['a', 'e', 'i', 'o', 'u']);
    format!("{} {name}", if vowel { "an" } else { "a" })
}

/// The official split of NYUv2's 1449 frames (`splits.mat`: `trainNdxs`, `testNdxs`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Splits {
    /// 0-based frame positions, in file order.
    pub train: Vec<usize>,
    pub test: Vec<usize>,
}

/// Reads `splits.mat`: its 1-based indices become 0-based positions. Every index must be
/// a positive integer, at most `frames`, in one split only and there once (a repeat would
/// count a frame twice in every figure).
pub fn read_splits(path: &Path, frames: usize) -> Result<Splits, FrameError> {
    let read = |name: &str| -> Result<Vec<usize>, FrameError> {
        let v = crate::frame::matlab::read_variable(path, name)
            .map_err(|e| FrameError::format(path, e.to_string()))?;
        let values = v.numbers().ok_or_else(|| {
            FrameError::format(
                path,
                format!("'{name}' is a {}, expected numbers", v.class()),
            )
        })?;
        values
            .iter()
            .map(|&x| {
                if x.fract() == 0.0 && x >= 1.0 && x <= frames as f64 {
                    Ok(x as usize - 1)
                } else {
                    Err(FrameError::format(
                        path,
                        format!("'{name}' holds {x}, not a frame index in 1..={frames}"),
                    ))
                }
            })
            .collect()
    };
    let splits = Splits {
        train: read("trainNdxs")?,
        test: read("testNdxs")?,
    };
    for (name, list) in [("trainNdxs", &splits.train), ("testNdxs", &splits.test)] {
        if list.is_empty() {
            return Err(FrameError::format(path, format!("'{name}' lists no frame")));
        }
        let mut seen = std::collections::BTreeSet::new();
        if let Some(k) = list.iter().find(|&&k| !seen.insert(k)) {
            return Err(FrameError::format(
                path,
                format!("'{name}' lists frame {} more than once", k + 1),
            ));
        }
    }
    let train: std::collections::BTreeSet<usize> = splits.train.iter().copied().collect();
    if let Some(both) = splits.test.iter().find(|k| train.contains(k)) {
        return Err(FrameError::format(
            path,
            format!("frame {} is in both trainNdxs and testNdxs", both + 1),
        ));
    }
    Ok(splits)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(values: Vec<u16>) -> LabelMap {
        LabelMap {
            width: values.len() as u32,
            height: 1,
            values,
        }
    }

    #[test]
    fn rows_follow_the_toolbox_conventions() {
        assert_eq!(parse_row([3, 0, 0]), Some((3, Supporter::Floor)));
        // The toolbox writes -1 for a hidden supporter; 0 with a type reads the same.
        for s in [-1, 0] {
            assert_eq!(
                parse_row([3, s, 2]),
                Some((3, Supporter::Hidden(SupportType::Behind)))
            );
        }
        assert_eq!(
            parse_row([3, 5, 1]),
            Some((3, Supporter::Instance(5, SupportType::Below)))
        );
        assert_eq!(parse_row([3, 5, 3]), None);
        assert!(check_row([3, 5, 3]).is_some_and(|m| m.contains("hanging")));
        assert!(check_row([3, 5, 0]).is_some());
        assert!(check_row([0, 5, 1]).is_some());
        assert_eq!(check_row([3, -1, 1]), None);
    }

    #[test]
    fn rows_that_make_no_sense_for_the_frame_are_named() {
        let cl = crate::frame::classes::ClassList::builtin();
        let id = |n: &str| cl.working_id(n).unwrap_or(0);
        // Regions 1 floor, 2 table, 3 picture.
        let labels = map(vec![id("floor"), id("table"), id("picture"), id("wall")]);
        let instances = InstanceMap {
            map: map(vec![1, 2, 3, 4]),
            derived: false,
        };
        let good = [[1, 0, 0], [2, 1, 1], [3, 4, 2], [3, -1, 1]];
        assert!(check_rows(&good, &labels, &instances).is_empty());
        let bad = [[1, 3, 1], [2, 9, 1], [2, 0, 0], [4, 3, 2], [7, 1, 1]];
        let problems = check_rows(&bad, &labels, &instances);
        let rows: Vec<usize> = problems.iter().map(|(k, _)| *k).collect();
        assert_eq!(rows, vec![0, 1, 2, 3, 4], "{problems:?}");
        assert!(problems[0].1.contains("a floor supported by a picture"));
        assert!(problems[1].1.contains("the frame has 4 regions"));
        // Two regions supporting each other (issue 36): the second row of the pair.
        let mutual = [[2, 3, 1], [3, 2, 1], [1, 0, 0]];
        let problems = check_rows(&mutual, &labels, &instances);
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert_eq!(problems[0].0, 1);
        assert!(problems[0].1.contains("support each other"), "{problems:?}");
        // A longer ring: the row that closes it, naming the regions in order; a chain into
        // the ring and second supporters are no cycle.
        let ring = [[2, 3, 1], [3, 4, 2], [4, 2, 1], [2, 1, 1], [1, 0, 0]];
        let problems = check_rows(&ring, &labels, &instances);
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert_eq!(problems[0].0, 2);
        assert!(
            problems[0]
                .1
                .contains("regions 2 -> 3 -> 4 support one another"),
            "{problems:?}"
        );
        let chain = [[2, 3, 1], [3, 4, 2], [2, 4, 1], [1, 0, 0]];
        assert!(check_rows(&chain, &labels, &instances).is_empty());
    }
}
