//! The annotation folder: per frame, the ground-truth graph `NAME.graph.json` (what the
//! evaluation reads), the editable annotation `NAME.annotation.json` (what the GUI reopens),
//! an autosaved recovery file under `.recovery/`, and `status.json` with each frame's status.
//! Every file is written atomically through a [`FileWriter`], so that a failing disk leaves
//! the previous file as it was.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::graph::file::{GraphError, to_json};
use crate::graph::model::SceneGraph;

use super::model::{ANNOTATION_FORMAT, ANNOTATION_VERSION, Annotation};

/// Writes a whole file (the store's only way to write).
pub trait FileWriter: Send + Sync {
    /// Replaces `path` with `bytes`, all or nothing.
    fn write(&self, path: &Path, bytes: &[u8]) -> std::io::Result<()>;
}

/// The real writer: a temporary file beside the target, then rename.
#[derive(Clone, Copy, Debug, Default)]
pub struct AtomicWriter;

impl FileWriter for AtomicWriter {
    fn write(&self, path: &Path, bytes: &[u8]) -> std::io::Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            crate::util::create_dir_below(dir)?;
        }
        crate::util::write_atomic(path, bytes)
    }
}

/// A frame's annotation status.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameStatus {
    Edited,
    Verified,
}

/// What the annotator did to a frame, kept in `status.json` beside its status (issue 19's
/// annotation statistics).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AnnotationStats {
    /// Objects whose supporter the annotator changed from what inference said (another
    /// region, hidden, or the floor), whose support type only they changed, and whose class.
    pub supporter_corrections: usize,
    pub type_corrections: usize,
    pub class_corrections: usize,
    /// Objects the annotator drew and objects they deleted.
    pub objects_added: usize,
    pub objects_deleted: usize,
    /// Objects of the frame when it was saved (live ones).
    pub objects: usize,
    /// Seconds from opening the frame to marking it verified (over every session it was
    /// open, where the viewer adds them up); `None` while not verified.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seconds_to_verified: Option<f64>,
}

impl AnnotationStats {
    /// The corrections that turn `inferred` (the annotation as inference left it) into
    /// `authored`: per object present in both, a changed supporter (its target), else a
    /// changed support type; a changed class; objects drawn and deleted. The time is not
    /// known here and is left `None`.
    #[must_use]
    pub fn corrections(inferred: &Annotation, authored: &Annotation) -> Self {
        let mut s = Self::default();
        for (k, o) in authored.objects.iter().enumerate() {
            let Some(before) = inferred.objects.get(k).filter(|b| !b.deleted) else {
                s.objects_added += usize::from(!o.deleted);
                continue;
            };
            if o.deleted {
                s.objects_deleted += 1;
                continue;
            }
            s.objects += 1;
            if !o.supporter.same_target(&before.supporter) {
                s.supporter_corrections += 1;
            } else if o.supporter.support_type() != before.supporter.support_type() {
                s.type_corrections += 1;
            }
            s.class_corrections += usize::from(o.class != before.class);
        }
        s.objects += s.objects_added;
        s
    }

    /// Supporter, type and class corrections together.
    #[must_use]
    pub fn total_corrections(&self) -> usize {
        self.supporter_corrections + self.type_corrections + self.class_corrections
    }
}

/// One frame's entry in `status.json`: its status and, where the viewer recorded them, its
/// annotation statistics. Files written before the statistics hold the status alone
/// (`"NAME": "verified"`), which still reads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "StatusEntry")]
pub struct FrameRecord {
    pub status: FrameStatus,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stats: Option<AnnotationStats>,
}

/// The two forms an entry of `status.json` takes.
#[derive(Deserialize)]
#[serde(untagged)]
enum StatusEntry {
    Plain(FrameStatus),
    Full {
        status: FrameStatus,
        #[serde(default)]
        stats: Option<AnnotationStats>,
    },
}

impl From<StatusEntry> for FrameRecord {
    fn from(e: StatusEntry) -> Self {
        match e {
            StatusEntry::Plain(status) => Self {
                status,
                stats: None,
            },
            StatusEntry::Full { status, stats } => Self { status, stats },
        }
    }
}

/// An annotation folder.
#[derive(Clone, Debug)]
pub struct AnnotationFolder {
    pub dir: PathBuf,
}

pub use crate::util::names::file_stem;

fn io(path: &Path) -> impl Fn(std::io::Error) -> GraphError + '_ {
    move |source| GraphError::Io {
        path: path.to_path_buf(),
        source,
    }
}

impl AnnotationFolder {
    #[must_use]
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    #[must_use]
    pub fn graph_path(&self, frame_name: &str) -> PathBuf {
        self.dir
            .join(format!("{}.graph.json", file_stem(frame_name)))
    }

    #[must_use]
    pub fn annotation_path(&self, frame_name: &str) -> PathBuf {
        self.dir
            .join(format!("{}.annotation.json", file_stem(frame_name)))
    }

    #[must_use]
    pub fn recovery_path(&self, frame_name: &str) -> PathBuf {
        self.dir
            .join(".recovery")
            .join(format!("{}.annotation.json", file_stem(frame_name)))
    }

    #[must_use]
    pub fn status_path(&self) -> PathBuf {
        self.dir.join("status.json")
    }

    /// Saves the graph, then the annotation, then the status, each atomically. A status file
    /// that does not read stops the save before anything is written; on a write error the
    /// files already written stay (each is whole). The caller keeps the edits.
    pub fn save(
        &self,
        annotation: &Annotation,
        graph: &SceneGraph,
        writer: &dyn FileWriter,
    ) -> Result<Vec<PathBuf>, GraphError> {
        self.save_with_stats(annotation, graph, None, writer)
    }

    /// [`Self::save`] recording the frame's annotation statistics in `status.json`; with
    /// `None` the statistics already there for the frame are kept.
    pub fn save_with_stats(
        &self,
        annotation: &Annotation,
        graph: &SceneGraph,
        stats: Option<&AnnotationStats>,
        writer: &dyn FileWriter,
    ) -> Result<Vec<PathBuf>, GraphError> {
        let name = &annotation.frame.name;
        // The status file is read first: when it is broken nothing is written, so that the
        // graph, the annotation and the status never disagree.
        let mut all = self.records()?;
        let gp = self.graph_path(name);
        writer
            .write(&gp, to_json(graph).as_bytes())
            .map_err(io(&gp))?;
        let ap = self.annotation_path(name);
        writer
            .write(&ap, annotation_json(annotation).as_bytes())
            .map_err(io(&ap))?;
        let status = if annotation.provenance.verified {
            FrameStatus::Verified
        } else {
            FrameStatus::Edited
        };
        let stats = stats
            .cloned()
            .or_else(|| all.get(name).and_then(|r| r.stats.clone()));
        all.insert(name.clone(), FrameRecord { status, stats });
        let sp = self.status_path();
        let text = serde_json::to_string_pretty(&all).unwrap_or_default();
        writer.write(&sp, text.as_bytes()).map_err(io(&sp))?;
        Ok(vec![gp, ap, sp])
    }

    /// The saved annotation of a frame, if there is one.
    pub fn load_annotation(&self, frame_name: &str) -> Result<Option<Annotation>, GraphError> {
        read_annotation(&self.annotation_path(frame_name))
    }

    /// Writes the recovery file of unsaved edits.
    pub fn autosave(
        &self,
        annotation: &Annotation,
        writer: &dyn FileWriter,
    ) -> Result<PathBuf, GraphError> {
        let p = self.recovery_path(&annotation.frame.name);
        writer
            .write(&p, annotation_json(annotation).as_bytes())
            .map_err(io(&p))?;
        Ok(p)
    }

    /// Unsaved edits from a recovery file, when it is newer than the saved annotation and
    /// differs from it.
    pub fn recovery(&self, frame_name: &str) -> Result<Option<Annotation>, GraphError> {
        let rp = self.recovery_path(frame_name);
        let Some(recovered) = read_annotation(&rp)? else {
            return Ok(None);
        };
        let saved = self.load_annotation(frame_name).ok().flatten();
        let newer = match (
            std::fs::metadata(&rp).and_then(|m| m.modified()),
            std::fs::metadata(self.annotation_path(frame_name)).and_then(|m| m.modified()),
        ) {
            (Ok(r), Ok(s)) => r >= s,
            _ => true,
        };
        Ok((newer && saved.as_ref() != Some(&recovered)).then_some(recovered))
    }

    /// Removes a frame's recovery file (after a save, or when the user declines it).
    pub fn discard_recovery(&self, frame_name: &str) -> Result<(), GraphError> {
        let p = self.recovery_path(frame_name);
        match std::fs::remove_file(&p) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(io(&p)(e)),
        }
    }

    /// Every frame's status (an absent file: none yet).
    pub fn statuses(&self) -> Result<BTreeMap<String, FrameStatus>, GraphError> {
        Ok(self
            .records()?
            .into_iter()
            .map(|(k, r)| (k, r.status))
            .collect())
    }

    /// Every frame's status with its annotation statistics (an absent file: none yet); a
    /// `status.json` of statuses alone reads too.
    pub fn records(&self) -> Result<BTreeMap<String, FrameRecord>, GraphError> {
        let p = self.status_path();
        match crate::util::output::read_regular_string(&p) {
            Ok(text) => serde_json::from_str(&text).map_err(|e| GraphError::Format {
                path: p.clone(),
                message: format!(
                    "invalid status file: {e} (each frame's entry is \"edited\", \"verified\" or {{\"status\": ..., \"stats\": ...}})"
                ),
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(BTreeMap::new()),
            Err(e) => Err(io(&p)(e)),
        }
    }

    /// The saved graphs of the folder, in file name order.
    pub fn graphs(&self) -> Result<Vec<SceneGraph>, GraphError> {
        let mut paths: Vec<PathBuf> = std::fs::read_dir(&self.dir)
            .map_err(io(&self.dir))?
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.ends_with(".graph.json"))
            })
            .collect();
        paths.sort();
        paths.iter().map(|p| crate::graph::file::load(p)).collect()
    }
}

/// The annotation as JSON text.
#[must_use]
pub fn annotation_json(a: &Annotation) -> String {
    serde_json::to_string_pretty(a).unwrap_or_default()
}

/// Reads an annotation file; `Ok(None)` when there is none.
pub fn read_annotation(path: &Path) -> Result<Option<Annotation>, GraphError> {
    let text = match crate::util::output::read_regular_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io(path)(e)),
    };
    // A byte-order mark (some Windows editors write one) is read past, as in graph files.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let err = |message: String| GraphError::Format {
        path: path.to_path_buf(),
        message,
    };
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| err(format!("invalid JSON: {e}")))?;
    let format = value.get("format").and_then(|v| v.as_str()).unwrap_or("");
    if format != ANNOTATION_FORMAT {
        return Err(err(format!(
            "format: {format:?}, expected {ANNOTATION_FORMAT:?}"
        )));
    }
    let version = value
        .get("version")
        .and_then(serde_json::Value::as_u64)
        .unwrap_or(0);
    if version == 0 || version > u64::from(ANNOTATION_VERSION) {
        return Err(err(format!(
            "version: {version} is not a version this build reads (1 to {ANNOTATION_VERSION})"
        )));
    }
    let a: Annotation = serde_path_to_error::deserialize(value)
        .map_err(|e| err(format!("{}: {}", e.path(), e.inner())))?;
    // No frame opened has more pixels than the largest side squared: a run past that is a
    // broken file (and a huge count would take gigabytes to expand).
    // Runs are ascending and disjoint (as the viewer writes them), and no object's pixels,
    // nor all objects' together (each pixel is one object's), outnumber a frame's.
    let most = u64::from(crate::frame::max_frame_side()).pow(2);
    let mut totals = [0_u64; 2];
    for (k, o) in a.objects.iter().enumerate() {
        for (t, (what, runs)) in [("added", &o.added), ("removed", &o.removed)]
            .into_iter()
            .enumerate()
        {
            let mut end = 0_u64;
            for &[first, count] in runs {
                let (first, count) = (u64::from(first), u64::from(count));
                if first < end || first + count > most {
                    return Err(err(format!(
                        "objects[{k}].{what}: the run [{first}, {count}] overlaps the one before or reaches past any frame ({most} pixels)"
                    )));
                }
                end = first + count;
                totals[t] += count;
            }
            if totals[t] > most {
                return Err(err(format!(
                    "objects[..].{what}: more pixels than any frame has ({most})"
                )));
            }
        }
    }
    Ok(Some(a))
}
