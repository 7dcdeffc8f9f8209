//! An annotation campaign's progress (frames edited and verified, corrections per frame, time
//! per frame, from `status.json`'s annotation statistics) and the agreement between two
//! annotation folders of the same frames (support accuracy and the graph measures of one
//! against the other), for `support-graph annotations`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::eval::SupportScore;
use crate::eval::compare::{CompareConfig, compare, ground_truth_problems};

use crate::graph::file::GraphError;
use crate::graph::model::SceneGraph;

use super::store::{AnnotationFolder, FrameStatus};

/// A folder's campaign so far.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Campaign {
    /// Frames with a status: edited (not verified) and verified.
    pub edited: usize,
    pub verified: usize,
    /// Frames with annotation statistics recorded.
    pub with_stats: usize,
    /// Mean supporter, type and class corrections per frame with statistics, and all three.
    pub supporter_corrections: f64,
    pub type_corrections: f64,
    pub class_corrections: f64,
    pub corrections: f64,
    /// Mean objects per frame with statistics.
    pub objects: f64,
    /// Seconds from opening to verified, over the verified frames that recorded it: count,
    /// median and mean.
    pub timed: usize,
    pub median_seconds: Option<f64>,
    pub mean_seconds: Option<f64>,
}

impl Campaign {
    /// The campaign of an annotation folder (its `status.json`; none yet: all zero).
    pub fn of(folder: &AnnotationFolder) -> Result<Self, GraphError> {
        Ok(Self::of_frames(folder, None)?.0)
    }

    /// [`Self::of`] over the status entries of the frames `names` only (a dataset's), with
    /// the names of the entries left out (frames renamed or removed, another dataset's).
    pub fn of_frames(
        folder: &AnnotationFolder,
        names: Option<&std::collections::BTreeSet<String>>,
    ) -> Result<(Self, Vec<String>), GraphError> {
        let mut records = folder.records()?;
        let mut left_out = Vec::new();
        if let Some(names) = names {
            records.retain(|k, _| {
                let keep = names.contains(k);
                if !keep {
                    left_out.push(k.clone());
                }
                keep
            });
        }
        let mut c = Self::default();
        let mut times = Vec::new();
        let (mut sup, mut typ, mut cls, mut obj) = (0usize, 0usize, 0usize, 0usize);
        for r in records.values() {
            match r.status {
                FrameStatus::Edited => c.edited += 1,
                FrameStatus::Verified => c.verified += 1,
            }
            let Some(s) = &r.stats else { continue };
            c.with_stats += 1;
            // Saturating: the counts come from a file, which may hold any number.
            sup = sup.saturating_add(s.supporter_corrections);
            typ = typ.saturating_add(s.type_corrections);
            cls = cls.saturating_add(s.class_corrections);
            obj = obj.saturating_add(s.objects);
            if r.status == FrameStatus::Verified
                && let Some(t) = s.seconds_to_verified.filter(|t| t.is_finite() && *t >= 0.0)
            {
                times.push(t);
            }
        }
        let n = c.with_stats.max(1) as f64;
        c.supporter_corrections = sup as f64 / n;
        c.type_corrections = typ as f64 / n;
        c.class_corrections = cls as f64 / n;
        c.corrections = (sup as f64 + typ as f64 + cls as f64) / n;
        c.objects = obj as f64 / n;
        c.timed = times.len();
        if !times.is_empty() {
            c.mean_seconds = Some(times.iter().sum::<f64>() / times.len() as f64);
            c.median_seconds = Some(crate::util::median(&mut times));
        }
        left_out.sort();
        Ok((c, left_out))
    }
}

/// How far two annotation folders of the same frames agree: one folder's graphs scored
/// against the other's (`against`) as predictions against ground truth.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Agreement {
    /// Frames in both folders, compared, and how many of them are verified in both.
    pub frames: usize,
    pub verified_both: usize,
    /// Frames of one name whose two graphs name other datasets (compared, with a warning:
    /// the dataset's path, and with it the frame index, depend on what was opened).
    pub other_dataset: Vec<String>,
    /// Frames of one name and one dataset whose two graphs name other frame indices: two
    /// frames, not compared.
    pub other_index: Vec<String>,
    /// Frames whose graph in either folder is no usable ground truth (a support cycle, a
    /// vertex with several supporters: [`ground_truth_problems`]), with the problems: not
    /// compared, as `eval` leaves them out.
    pub inconsistent: Vec<String>,
    /// Frame names in one folder only.
    pub only_first: Vec<String>,
    pub only_second: Vec<String>,
    /// Graph files that did not read, with the reason.
    pub unreadable: Vec<String>,
    /// Support accuracy of the first against the second ([`crate::eval::support`]'s one
    /// definition).
    pub support: SupportScore,
    /// Mean Cheeger, Spectral and Naive measures of the first against the second.
    pub cheeger: f64,
    pub spectral: f64,
    pub naive: f64,
}

/// The `*.graph.json` graphs of a folder by frame name, and the files that did not read.
fn graphs_by_name(dir: &Path) -> Result<(BTreeMap<String, SceneGraph>, Vec<String>), GraphError> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|source| GraphError::Io {
            path: dir.to_path_buf(),
            source,
        })?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.ends_with(".graph.json"))
        })
        .collect();
    paths.sort();
    let mut out = BTreeMap::new();
    let mut bad = Vec::new();
    for p in paths {
        match crate::graph::file::load(&p) {
            Ok(g) => {
                if out.contains_key(&g.frame.name) {
                    bad.push(format!(
                        "{}: a second graph of frame {:?}: left out",
                        p.display(),
                        g.frame.name
                    ));
                } else {
                    out.insert(g.frame.name.clone(), g);
                }
            }
            Err(e) => bad.push(e.to_string()),
        }
    }
    Ok((out, bad))
}

/// The agreement of folder `first` with folder `second` over the frames both hold, matched
/// by frame name.
pub fn agreement(
    first: &Path,
    second: &Path,
    cfg: &CompareConfig,
) -> Result<Agreement, GraphError> {
    let (a, mut bad) = graphs_by_name(first)?;
    let (b, bad_b) = graphs_by_name(second)?;
    bad.extend(bad_b);
    let mut out = Agreement {
        only_first: a.keys().filter(|k| !b.contains_key(*k)).cloned().collect(),
        only_second: b.keys().filter(|k| !a.contains_key(*k)).cloned().collect(),
        unreadable: bad,
        ..Agreement::default()
    };
    let (mut ch, mut sp, mut nv) = (0.0, 0.0, 0.0);
    for (name, ga) in &a {
        let Some(gb) = b.get(name) else { continue };
        // A frame's index and dataset path depend on what was opened (NYU 433 is frame 0
        // of the samples, 432 of the .mat): told, not left out. Within one dataset, another
        // index is another frame: left out.
        if ga.frame.dataset == gb.frame.dataset && ga.frame.index != gb.frame.index {
            out.other_index.push(format!(
                "{name}: frame {} in the first, frame {} in the second (of {}): two frames of one name, not compared",
                ga.frame.index, gb.frame.index, ga.frame.dataset
            ));
            continue;
        }
        if ga.frame.dataset != gb.frame.dataset {
            out.other_dataset.push(format!(
                "{name}: frame {} of {} in the first, frame {} of {} in the second",
                ga.frame.index, ga.frame.dataset, gb.frame.index, gb.frame.dataset
            ));
        }
        let problems: Vec<String> = [("first", ga), ("second", gb)]
            .iter()
            .flat_map(|(which, g)| {
                ground_truth_problems(g)
                    .into_iter()
                    .map(move |p| format!("{p} (in the {which})"))
            })
            .collect();
        if !problems.is_empty() {
            out.inconsistent.push(format!(
                "{name}: not usable ground truth, not compared: {}",
                problems.join("; ")
            ));
            continue;
        }
        let c = compare(ga, gb, cfg);
        out.frames += 1;
        out.verified_both += usize::from(ga.provenance.verified && gb.provenance.verified);
        out.support.add(c.support);
        ch += c.cheeger;
        sp += c.spectral;
        nv += c.naive;
    }
    let n = out.frames.max(1) as f64;
    out.cheeger = ch / n;
    out.spectral = sp / n;
    out.naive = nv / n;
    Ok(out)
}
