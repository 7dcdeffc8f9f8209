//! The priors of the energy, learned by counting with Laplace smoothing: P(class | scene type)
//! (share of frames of a scene type that contain the class) and P_SP(supporter class, type |
//! supported class), the class-pair prior of C_C.

use std::borrow::Borrow;
use std::collections::BTreeSet;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::frame::classes::ClassList;
use crate::frame::support::SupportType;
use crate::regions::truth::RegionSupporter;

use super::LearnError;
use super::samples::FrameSamples;

/// Counts and the smoothing they are read with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Priors {
    /// Laplace smoothing added to every count.
    pub smoothing: f64,
    /// Frames counted per scene type.
    pub frames_per_scene: Vec<f64>,
    /// `presence[scene][class - 1]`: frames of the scene type that contain the class.
    pub presence: Vec<Vec<f64>>,
    /// `support[supported - 1][supporter]`: counts of [below, behind]; supporter index
    /// `class - 1`, or the last index (= number of classes) for a hidden supporter.
    pub support: Vec<Vec<[f64; 2]>>,
    /// Where the counts came from.
    pub sources: Vec<String>,
}

fn type_index(t: SupportType) -> usize {
    match t {
        SupportType::Below => 0,
        SupportType::Behind => 1,
    }
}

impl Priors {
    /// No counts yet.
    #[must_use]
    pub fn empty(smoothing: f64) -> Self {
        let cl = ClassList::builtin();
        let (n, s) = (cl.working.len(), cl.scene_types.len());
        Self {
            smoothing,
            frames_per_scene: vec![0.0; s],
            presence: vec![vec![0.0; n]; s],
            support: vec![vec![[0.0; 2]; n + 1]; n],
            sources: Vec::new(),
        }
    }

    fn classes(&self) -> usize {
        self.support.len()
    }

    /// Counts one frame's class presence.
    pub fn add_presence(&mut self, scene: usize, classes: &BTreeSet<u16>) {
        if scene >= self.presence.len() {
            return;
        }
        self.frames_per_scene[scene] += 1.0;
        for &c in classes {
            if let Some(v) = self.presence[scene].get_mut(usize::from(c).wrapping_sub(1)) {
                *v += 1.0;
            }
        }
    }

    /// Counts one support: `supporter` None = hidden.
    pub fn add_support(&mut self, supported: u16, supporter: Option<u16>, t: SupportType) {
        let n = self.classes();
        let j = supporter.map_or(n, |c| usize::from(c).wrapping_sub(1));
        if let Some(row) = self.support.get_mut(usize::from(supported).wrapping_sub(1))
            && let Some(cell) = row.get_mut(j)
        {
            cell[type_index(t)] += 1.0;
        }
    }

    /// Counts the frames' samples: the classes of their labels and their regions' supports.
    pub fn add_frames<S: Borrow<FrameSamples>>(&mut self, frames: &[S]) {
        for f in frames {
            let f = f.borrow();
            if let (Some(scene), Some(classes)) = (f.scene_type, &f.label_classes) {
                let present: BTreeSet<u16> = classes.iter().copied().collect();
                self.add_presence(scene, &present);
            }
            for r in &f.regions {
                match r.supporter {
                    RegionSupporter::Region {
                        region,
                        support_type,
                    } => {
                        if let Some(s) = f.regions.get(region) {
                            self.add_support(r.class, Some(s.class), support_type);
                        }
                    }
                    RegionSupporter::Hidden { support_type } => {
                        self.add_support(r.class, None, support_type);
                    }
                    _ => {}
                }
            }
        }
    }

    /// P(class | scene): (frames with the class + s) / (frames + 2 s). A scene type never
    /// counted gives the prior over all scene types.
    #[must_use]
    pub fn class_given_scene(&self, class: u16, scene: usize) -> f64 {
        let c = usize::from(class).wrapping_sub(1);
        let s = self.smoothing;
        match (self.frames_per_scene.get(scene), self.presence.get(scene)) {
            (Some(&n), Some(row)) if n > 0.0 => {
                (row.get(c).copied().unwrap_or(0.0) + s) / (n + 2.0 * s)
            }
            _ => {
                let n: f64 = self.frames_per_scene.iter().sum();
                let k: f64 = self
                    .presence
                    .iter()
                    .map(|r| r.get(c).copied().unwrap_or(0.0))
                    .sum();
                (k + s) / (n + 2.0 * s)
            }
        }
    }

    /// P_SP(supporter class, type | supported class), Laplace-smoothed over every supporter
    /// class, the hidden supporter and both types; `supporter` None = hidden.
    #[must_use]
    pub fn support_given_supported(
        &self,
        supported: u16,
        supporter: Option<u16>,
        t: SupportType,
    ) -> f64 {
        let n = self.classes();
        let s = self.smoothing;
        let Some(row) = self.support.get(usize::from(supported).wrapping_sub(1)) else {
            return 1.0 / (2.0 * (n + 1) as f64);
        };
        let j = supporter.map_or(n, |c| usize::from(c).wrapping_sub(1));
        let total: f64 = row.iter().map(|c| c[0] + c[1]).sum();
        let count = row.get(j).map_or(0.0, |c| c[type_index(t)]);
        (count + s) / (total + s * 2.0 * (n + 1) as f64)
    }

    /// The most likely supporters of a supported class, best first: (class id or None for
    /// hidden, type, probability).
    #[must_use]
    pub fn top_supporters(&self, supported: u16, k: usize) -> Vec<(Option<u16>, SupportType, f64)> {
        let n = self.classes();
        let mut all = Vec::new();
        for j in 0..=n {
            let who = (j < n).then(|| j as u16 + 1);
            for t in [SupportType::Below, SupportType::Behind] {
                all.push((who, t, self.support_given_supported(supported, who, t)));
            }
        }
        all.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)).then(a.1.cmp(&b.1)));
        all.truncate(k);
        all
    }

    /// Support counts of a supported class by type, over every supporter: (from below, from
    /// behind).
    #[must_use]
    pub fn type_counts(&self, supported: u16) -> (f64, f64) {
        self.support
            .get(usize::from(supported).wrapping_sub(1))
            .map_or((0.0, 0.0), |r| {
                r.iter().fold((0.0, 0.0), |(b, h), c| (b + c[0], h + c[1]))
            })
    }

    /// Total support counts of a supported class.
    #[must_use]
    pub fn support_count(&self, supported: u16) -> f64 {
        self.support
            .get(usize::from(supported).wrapping_sub(1))
            .map_or(0.0, |r| r.iter().map(|c| c[0] + c[1]).sum())
    }

    /// Checks sizes against the class list (after loading a file).
    pub fn check(&self) -> Result<(), LearnError> {
        let cl = ClassList::builtin();
        let (n, s) = (cl.working.len(), cl.scene_types.len());
        let ok = self.frames_per_scene.len() == s
            && self.presence.len() == s
            && self.presence.iter().all(|r| r.len() == n)
            && self.support.len() == n
            && self.support.iter().all(|r| r.len() == n + 1)
            && self.smoothing > 0.0;
        if ok {
            Ok(())
        } else {
            Err(LearnError::Invalid(format!(
                "priors: tables do not match the class list ({n} classes, {s} scene types) or smoothing is not positive"
            )))
        }
    }

    /// Class presence per scene type from NYUv2's 654 40-class test label maps (h-0-0's
    /// `nyuv2_test_class40.tgz`, PNGs `new_nyu_class40_NNNN.png`) with scene types from the
    /// BTS test list. Returns the frames counted.
    pub fn add_nyu_test_labels(
        &mut self,
        tgz: &Path,
        bts_list: &Path,
    ) -> Result<usize, LearnError> {
        let cl = ClassList::builtin();
        let scenes = crate::frame::samples::read_bts_scene_types(bts_list);
        if scenes.is_empty() {
            return Err(LearnError::Model {
                path: bts_list.to_path_buf(),
                message:
                    "no scene types read (expected the BTS list nyudepthv2_test_files_with_gt.txt)"
                        .into(),
            });
        }
        let bad = |m: String| LearnError::Model {
            path: tgz.to_path_buf(),
            message: m,
        };
        let file = std::fs::File::open(tgz).map_err(|e| bad(e.to_string()))?;
        let mut archive = tar::Archive::new(flate2::read::GzDecoder::new(file));
        let mut counted = 0;
        for entry in archive.entries().map_err(|e| bad(e.to_string()))? {
            let mut entry = entry.map_err(|e| bad(e.to_string()))?;
            let name = entry
                .path()
                .map_err(|e| bad(e.to_string()))?
                .to_string_lossy()
                .into_owned();
            let Some(digits) = name
                .rsplit('/')
                .next()
                .and_then(|f| f.strip_prefix("new_nyu_class40_"))
                .and_then(|f| f.strip_suffix(".png"))
            else {
                continue;
            };
            let Ok(nyu_index) = digits.parse::<u32>() else {
                continue;
            };
            let Some(scene) = scenes.get(&nyu_index) else {
                continue;
            };
            let mut bytes = Vec::new();
            std::io::Read::read_to_end(&mut entry, &mut bytes)
                .map_err(|e| bad(format!("{name}: {e}")))?;
            let img = image::load_from_memory(&bytes)
                .map_err(|e| bad(format!("{name}: {e}")))?
                .to_luma8();
            let present: BTreeSet<u16> = img
                .as_raw()
                .iter()
                .filter_map(|&v| cl.working_of_nyu40(u16::from(v)))
                .filter(|&c| c > 0)
                .collect();
            self.add_presence(cl.scene_type_of_nyu(scene), &present);
            counted += 1;
        }
        if counted == 0 {
            return Err(bad(
                "no new_nyu_class40_NNNN.png with a known scene type in the archive".into(),
            ));
        }
        self.sources.push(format!(
            "NYUv2 test labels {} ({counted} frames)",
            tgz.display()
        ));
        Ok(counted)
    }

    /// Support counts from COCA's bedroom support lists (`bedroom_support_labels_v2.mat`:
    /// `semantic_support_labels(k).support_rel(m).{supported, supporting, type}` with 894-class
    /// names, from real NYUv2 support annotations). Rows whose names do not map to a working
    /// class are skipped. Returns the supports counted.
    pub fn add_coca_bedrooms(&mut self, mat: &Path) -> Result<usize, LearnError> {
        let cl = ClassList::builtin();
        let bad = |m: String| LearnError::Model {
            path: mat.to_path_buf(),
            message: m,
        };
        if cl.nyu894.is_empty() {
            return Err(bad(
                "the class list has no NYUv2 894-class names to map COCA's names with".into(),
            ));
        }
        let labels = crate::frame::matlab::read_variable(mat, "semantic_support_labels")
            .map_err(|e| bad(e.to_string()))?;
        let working_of = |name: &str| {
            cl.nyu894
                .iter()
                .find(|c| c.name.eq_ignore_ascii_case(name))
                .and_then(|c| cl.working_of_nyu894(c.id))
                .filter(|&w| w > 0)
        };
        let mut counted = 0;
        for k in 0..labels.len() {
            let Some(rel) = labels.field(k, "support_rel") else {
                continue;
            };
            for m in 0..rel.len() {
                // Names are char arrays, or 1 x 1 cells holding one.
                let text = |f: &str| {
                    rel.field(m, f).and_then(|v| {
                        v.text()
                            .or_else(|| v.items().and_then(|i| i.first()).and_then(|x| x.text()))
                            .map(str::to_owned)
                    })
                };
                let t = rel
                    .field(m, "type")
                    .and_then(|v| v.numbers())
                    .and_then(|n| n.first().copied())
                    .and_then(|v| SupportType::from_code(v as i32));
                let (Some(a), Some(b), Some(t)) = (text("supported"), text("supporting"), t) else {
                    continue;
                };
                if let (Some(a), Some(b)) = (working_of(&a), working_of(&b)) {
                    self.add_support(a, Some(b), t);
                    counted += 1;
                }
            }
        }
        if counted == 0 {
            return Err(bad("no support rows with known class names".into()));
        }
        self.sources.push(format!(
            "COCA bedroom supports {} ({counted} rows)",
            mat.display()
        ));
        Ok(counted)
    }
}
