//! Training from an annotation folder (issue 19's annotation loop): the graphs authored in the
//! viewer (`NAME.annotation.json` beside `NAME.graph.json`, [`super::store`]) together
//! with whatever ground truth the dataset carries. An authored annotation overrides the
//! dataset's truth for its frame: its objects (merged, drawn, deleted), classes, colours,
//! supporters, support types and scene type are what the trainers read. Verified frames are
//! taken by default, edited ones too when asked; frames with neither an authored annotation
//! nor the dataset's truth are skipped and counted; a broken annotation file is named in a
//! warning and its frame falls back to the dataset's truth, never failing the whole training.
//!
//! Frames are read one at a time per core and reduced to their samples
//! ([`crate::learn::samples::FrameSamples`]) as `train all` does, so memory does not grow with
//! the folder; [`train_from_annotations`] reports progress and stops when asked.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::model::Annotation;
use super::store::{AnnotationFolder, read_annotation};
use crate::frame::Dataset;
use crate::frame::classes::ClassList;
use crate::regions::RegionSource;
use crate::util::progress::{OnProgress, Progress};

use crate::learn::samples::FrameSamples;
use crate::learn::training::{TrainConfig, TrainedModels, train_all};
use crate::learn::{AnnotationRecord, LearnError};
use crate::regions::PreparedFrame;

/// Which authored frames to take.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CollectOptions {
    /// Take frames edited but not marked verified too.
    pub include_edited: bool,
}

/// Where one training frame's truth came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TruthSource {
    /// An annotation marked verified.
    Verified,
    /// An annotation edited, not verified (taken with `include_edited`).
    Edited,
    /// The dataset's own ground truth (no authored annotation taken for the frame).
    Dataset,
}

/// An authored annotation found for a frame, before its pixels are read.
#[derive(Clone, Debug)]
pub struct Authored {
    pub annotation: Annotation,
    pub path: PathBuf,
    pub source: TruthSource,
}

/// What the annotation folder holds for each frame of a dataset: read from the annotation
/// files only (no frame is loaded).
#[derive(Clone, Debug, Default)]
pub struct AnnotationPlan {
    /// Per dataset frame (by index): the authored annotation that will override its truth.
    pub authored: Vec<Option<Authored>>,
    /// Frames with an annotation that is neither verified nor taken as edited.
    pub not_verified: Vec<usize>,
    /// Broken or mismatched annotation files, one message each naming the file.
    pub warnings: Vec<String>,
    /// Why the folder's `status.json` could not be read (naming it), if it could not:
    /// training from the folder then stops with this error ([`collect`]).
    pub status_error: Option<String>,
}

/// Reads the annotation folder for `dataset`'s frames. An annotation file that does not
/// read, names another frame, or refers to regions or classes that do not exist is a
/// warning and is not taken. A graph file without its annotation file is a warning too: the
/// annotation holds the regions the graph was made from. Whether a frame is verified is
/// what `status.json` says (an annotation without an entry there is edited, with a warning);
/// a `status.json` that does not read stops the training ([`AnnotationPlan::status_error`]).
#[must_use]
pub fn plan(
    dataset: &dyn Dataset,
    folder: &AnnotationFolder,
    opts: CollectOptions,
) -> AnnotationPlan {
    let mut out = AnnotationPlan {
        authored: vec![None; dataset.len()],
        ..AnnotationPlan::default()
    };
    // `status.json` says which frames are verified, for training as for the campaign's
    // figures (`support-graph annotations`): one rule for both.
    let records = match folder.records() {
        Ok(r) => r,
        Err(e) => {
            out.status_error = Some(e.to_string());
            std::collections::BTreeMap::new()
        }
    };
    let mut claimed = BTreeSet::new();
    // A name two frames share names one file: whose it is cannot be told (the viewer refuses
    // to save such frames).
    let mut seen = BTreeSet::new();
    let shared: BTreeSet<&str> = dataset
        .frames()
        .iter()
        .filter(|f| !seen.insert(f.name.as_str()))
        .map(|f| f.name.as_str())
        .collect();
    for info in dataset.frames() {
        let path = folder.annotation_path(&info.name);
        claimed.insert(path.clone());
        if shared.contains(info.name.as_str()) {
            if path.is_file() {
                out.warnings.push(format!(
                    "{}: more than one frame of the dataset is named {:?}, so the file cannot be told to be frame {}'s: not read for it",
                    path.display(),
                    info.name,
                    info.index
                ));
            }
            continue;
        }
        let annotation = match read_annotation(&path) {
            Ok(Some(a)) => a,
            Ok(None) => {
                let gp = folder.graph_path(&info.name);
                if gp.is_file() {
                    out.warnings.push(format!(
                        "{}: a graph without its annotation file {}: not read for training (the annotation holds the frame's objects)",
                        gp.display(),
                        path.display()
                    ));
                }
                continue;
            }
            Err(e) => {
                out.warnings.push(format!("{e}: skipped"));
                continue;
            }
        };
        if annotation.frame.name != info.name {
            out.warnings.push(format!(
                "{}: the annotation of frame {:?}, but the dataset's frame {} is {:?}: skipped",
                path.display(),
                annotation.frame.name,
                info.index,
                info.name
            ));
            continue;
        }
        if let Some(problem) = check(&annotation) {
            out.warnings
                .push(format!("{}: {problem}: skipped", path.display()));
            continue;
        }
        let status = records.get(&info.name).map(|r| r.status);
        if status.is_none() && out.status_error.is_none() {
            out.warnings.push(format!(
                "{}: frame {:?} has no entry in {}: taken as edited, not verified",
                path.display(),
                info.name,
                folder.status_path().display()
            ));
        }
        let source = if status == Some(super::store::FrameStatus::Verified) {
            TruthSource::Verified
        } else if opts.include_edited {
            TruthSource::Edited
        } else {
            out.not_verified.push(info.index);
            continue;
        };
        if let Some(slot) = out.authored.get_mut(info.index) {
            *slot = Some(Authored {
                annotation,
                path,
                source,
            });
        }
    }
    // Authored work that matches no frame (a frame renamed or removed, a folder of another
    // dataset) is not silently left out.
    let mut orphans: Vec<PathBuf> = std::fs::read_dir(&folder.dir)
        .map(|rd| {
            rd.filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.ends_with(".annotation.json"))
                        && !claimed.contains(p)
                })
                .collect()
        })
        .unwrap_or_default();
    orphans.sort();
    for p in orphans {
        out.warnings.push(format!(
            "{}: matches no frame of {} (renamed or removed, or another dataset's): not read",
            p.display(),
            dataset.describe()
        ));
    }
    out
}

/// What makes an annotation unusable for training, checked without the frame: classes,
/// colours and scene types outside the class list, supporters naming no object.
fn check(a: &Annotation) -> Option<String> {
    let cl = ClassList::builtin();
    if !cl.scene_types.contains(&a.scene_type) {
        return Some(format!("unknown scene type {:?}", a.scene_type));
    }
    for (k, o) in a.live_objects() {
        if usize::from(o.class) == 0 || usize::from(o.class) > cl.working.len() {
            return Some(format!("object {k}: unknown class id {}", o.class));
        }
        if let Some(c) = &o.colour
            && !cl.colours.contains(c)
        {
            return Some(format!("object {k}: unknown colour {c:?}"));
        }
        if let crate::regions::truth::RegionSupporter::Region { region, .. } = o.supporter
            && (region >= a.objects.len() || region == k)
        {
            return Some(format!(
                "object {k}: supporter {region} is not another object"
            ));
        }
    }
    // Truth that cannot be meant: objects that support one another in a cycle, two objects
    // made of one region, an object of nothing (no region, box or pixels).
    if let Some(cycle) = a.support_cycles().first() {
        let ring: Vec<String> = cycle.iter().map(ToString::to_string).collect();
        return Some(if let [k, j] = cycle[..] {
            format!("objects {k} and {j} support each other")
        } else {
            format!(
                "objects {} support one another in a cycle",
                ring.join(" -> ")
            )
        });
    }
    let mut owner = std::collections::BTreeMap::new();
    for (k, o) in a.live_objects() {
        if o.parts.is_empty() && o.drawn_box.is_none() && o.added.is_empty() {
            return Some(format!(
                "object {k} has no parts (no region, box or pixels)"
            ));
        }
        for &r in &o.parts {
            if let Some(j) = owner.insert(r, k)
                && j != k
            {
                return Some(format!("objects {j} and {k} both claim region {r}"));
            }
        }
    }
    None
}

/// The samples of a frame under an authored annotation: its objects over the frame's label
/// regions ([`Annotation::derive`], as the viewer derives them), with the annotation's
/// classes, colours, supporters, support types and scene type. `base` is the frame as the
/// viewer prepared it; an object naming a region the frame does not have is an error.
pub fn authored_samples(base: PreparedFrame, a: &Annotation) -> Result<FrameSamples, String> {
    let cl = ClassList::builtin();
    if let Some((k, r)) = a
        .live_objects()
        .flat_map(|(k, o)| o.parts.iter().map(move |&r| (k, r)))
        .find(|&(_, r)| r >= base.regions.len())
    {
        return Err(format!(
            "object {k} is made of region {r}, but the frame has {} label regions",
            base.regions.len()
        ));
    }
    let d = a.derive(&base.frame, &base.analysis, &base.regions);
    let supporters = a.region_supporters(&d);
    let colours = d
        .object_of
        .iter()
        .map(|&o| {
            a.objects[o]
                .colour
                .as_ref()
                .and_then(|c| cl.colours.iter().position(|n| n == c))
        })
        .collect();
    let mut regions = d.regions;
    let n_classes = cl.working.len();
    for r in &mut regions {
        // Label regions carry their class as scores: the annotated class replaces it.
        if r.source == RegionSource::Labels && r.has_class_scores() {
            r.class_probs = vec![0.0; n_classes];
            if let Some(p) = r.class_probs.get_mut(usize::from(r.class).wrapping_sub(1)) {
                *p = 1.0;
            }
        }
    }
    let label_classes: BTreeSet<u16> = regions.iter().map(|r| r.class).collect();
    let mut frame = base.frame;
    frame.scene_type = cl.scene_type_index(&a.scene_type);
    let f = PreparedFrame {
        index: base.index,
        frame,
        analysis: base.analysis,
        regions,
        supporters,
        alternatives: Vec::new(),
        colours,
    };
    let mut s = FrameSamples::new(&f);
    s.label_classes = Some(label_classes.into_iter().collect());
    Ok(s)
}

/// What [`collect`] took, frame by frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CollectReport {
    /// Frames trained on, by truth source (dataset indices, ascending).
    pub verified: Vec<usize>,
    pub edited: Vec<usize>,
    pub dataset: Vec<usize>,
    /// Frames with neither an authored annotation taken nor the dataset's truth.
    pub skipped: Vec<usize>,
    /// Frames with an annotation neither verified nor taken as edited (they count under
    /// `dataset` or `skipped` by what the dataset holds).
    pub not_verified: Vec<usize>,
    /// Broken annotation files and frames that failed, one message each naming the file.
    pub warnings: Vec<String>,
}

impl CollectReport {
    /// Frames trained on.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.verified.len() + self.edited.len() + self.dataset.len()
    }
}

/// Warnings told in an error, one indented line each; past ten, a count.
fn warning_lines(warnings: &[String]) -> String {
    use std::fmt::Write as _;
    const SHOWN: usize = 10;
    let mut s = String::new();
    for w in warnings.iter().take(SHOWN) {
        s.push_str("\n  ");
        s.push_str(w);
    }
    if warnings.len() > SHOWN {
        let _ = write!(s, "\n  and {} more like these", warnings.len() - SHOWN);
    }
    s
}

/// The samples of every frame of `dataset` with truth: the authored annotation of `plan`
/// where there is one, the dataset's own truth otherwise. One frame at a time per core; a
/// frame that fails to load or whose annotation does not fit the frame is a warning. Stops
/// with [`LearnError::Cancelled`] once `cancel` is set.
pub fn collect(
    dataset: &dyn Dataset,
    plan: &AnnotationPlan,
    progress: OnProgress<'_>,
    cancel: &AtomicBool,
) -> Result<(Vec<FrameSamples>, CollectReport), LearnError> {
    if let Some(e) = &plan.status_error {
        return Err(LearnError::Invalid(e.clone()));
    }
    let n = dataset.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = crate::util::parallel_map(n, 0, |index| {
        if cancel.load(Ordering::Relaxed) {
            return Err(None);
        }
        let r = collect_one(
            dataset,
            index,
            plan.authored.get(index).and_then(Option::as_ref),
        );
        let k = done.fetch_add(1, Ordering::Relaxed) + 1;
        progress(Progress::Frames { done: k, total: n });
        r.map_err(Some)
    });
    if cancel.load(Ordering::Relaxed) {
        return Err(LearnError::Cancelled);
    }
    if results.len() != n {
        return Err(LearnError::Invalid(
            "a worker thread panicked while preparing frames".into(),
        ));
    }
    let mut report = CollectReport {
        not_verified: plan.not_verified.clone(),
        warnings: plan.warnings.clone(),
        ..CollectReport::default()
    };
    let mut samples = Vec::new();
    for (index, r) in results.into_iter().enumerate() {
        let r = r.map(|(samples, warning)| {
            report.warnings.extend(warning);
            samples
        });
        match r {
            Ok(Some((s, source))) => {
                match source {
                    TruthSource::Verified => report.verified.push(index),
                    TruthSource::Edited => report.edited.push(index),
                    TruthSource::Dataset => report.dataset.push(index),
                }
                samples.push(s);
            }
            Ok(None) => report.skipped.push(index),
            Err(Some(message)) => {
                report.warnings.push(message);
                report.skipped.push(index);
            }
            Err(None) => return Err(LearnError::Cancelled),
        }
    }
    Ok((samples, report))
}

/// One frame's samples and where its truth came from (`None` without any truth), and a
/// warning where its annotation was not taken.
type FrameOutcome = (Option<(FrameSamples, TruthSource)>, Option<String>);

/// One frame's samples and where its truth came from; `None` without any truth.
fn collect_one(
    dataset: &dyn Dataset,
    index: usize,
    authored: Option<&Authored>,
) -> Result<FrameOutcome, String> {
    let name = || {
        dataset
            .frames()
            .get(index)
            .map_or_else(|| format!("frame {index}"), |f| f.name.clone())
    };
    let (frame, truth) = dataset.load_annotated(index).map_err(|e| {
        format!(
            "{}: frame {index} ({}): {e}: skipped",
            dataset.describe(),
            name()
        )
    })?;
    let mut f = PreparedFrame::prepare(index, frame, truth.as_ref());
    let mut warning = None;
    if let Some(a) = authored {
        // The annotation goes onto the regions it was made on, or not at all: then the frame
        // falls back to the dataset's truth, with a warning.
        match onto_recorded_regions(&mut f, &a.annotation) {
            Ok(()) => {
                return match authored_samples(f, &a.annotation) {
                    Ok(s) => Ok((Some((s, a.source)), None)),
                    Err(e) => Err(format!("{}: {e}: skipped", a.path.display())),
                };
            }
            Err(e) => {
                warning = Some(format!(
                    "{}: {e}: not taken; the frame's own truth, if any, is used",
                    a.path.display()
                ));
            }
        }
    }
    let s = FrameSamples::new(&f);
    Ok((
        s.has_support_annotation()
            .then_some((s, TruthSource::Dataset)),
        warning,
    ))
}

/// Gives `f` the regions `a` was made on where training can rebuild them (label regions
/// as prepared; the automatic segmentation with the recorded settings, the room aligned
/// without the labels' cue, as the viewer opens a frame without labels), checked as the
/// viewer checks them ([`Annotation::check_regions`]: origin, count and fingerprint). `f` is
/// left as it was on an error.
fn onto_recorded_regions(f: &mut PreparedFrame, a: &Annotation) -> Result<(), String> {
    use super::{RegionBasis, RegionOrigin};
    let (w, h) = (f.frame.width(), f.frame.height());
    match &a.regions.origin {
        RegionOrigin::Labels => {
            let basis = RegionBasis::of(RegionOrigin::Labels, &f.regions, w, h);
            a.check_regions(&basis).map_err(|e| e.to_string())
        }
        RegionOrigin::Automatic { settings } => {
            let automatic = f.automatic_regions(settings);
            let basis = RegionBasis::of(a.regions.origin.clone(), &automatic.regions, w, h);
            a.check_regions(&basis).map_err(|e| e.to_string())?;
            f.use_detected(automatic);
            Ok(())
        }
        RegionOrigin::Detections { .. } => Err(format!(
            "it was made on {}, which training does not rebuild (label and automatic regions only)",
            a.regions.origin
        )),
    }
}

/// A model set trained from an annotation folder and its dataset.
#[derive(Clone, Debug)]
pub struct AnnotationTraining {
    pub models: TrainedModels,
    /// The samples of the frames held out ([`crate::learn::is_held_out`]): what the models'
    /// held-out figures are measured on, and another set can be measured on
    /// ([`held_out_accuracy`]).
    pub held_out: Vec<FrameSamples>,
    pub report: CollectReport,
    /// Seconds reading frames into samples, and fitting.
    pub samples_seconds: f64,
    pub fit_seconds: f64,
}

impl AnnotationTraining {
    /// Saves every model in `dir` (created if needed) as `KIND-model.json`, each recording
    /// the dataset, the frames, the annotation folder, the time and its held-out figures.
    pub fn save_all(&self, dir: &Path) -> Result<Vec<PathBuf>, LearnError> {
        self.models.save_all(dir)
    }
}

/// Trains every model of `cfg.kinds` from `dataset` with the annotation folder's authored
/// frames overriding the dataset's truth (the held-out split: [`crate::learn::is_held_out`] by frame
/// index). Safe to call off the UI thread: `progress` is called as frames are read and when
/// fitting starts and ends; once `cancel` is set it stops with [`LearnError::Cancelled`]
/// between frames or before the fit.
pub fn train_from_annotations(
    dataset: &dyn Dataset,
    folder: &AnnotationFolder,
    opts: CollectOptions,
    cfg: &TrainConfig,
    progress: OnProgress<'_>,
    cancel: &AtomicBool,
) -> Result<AnnotationTraining, LearnError> {
    let t = Instant::now();
    let p = plan(dataset, folder, opts);
    let (samples, report) = collect(dataset, &p, progress, cancel)?;
    let samples_seconds = t.elapsed().as_secs_f64();
    if samples.is_empty() {
        return Err(LearnError::Invalid(format!(
            "{}: no frame to train on: {} frames without an annotation taken or the dataset's truth{}{}",
            folder.dir.display(),
            report.skipped.len(),
            if report.not_verified.is_empty() {
                String::new()
            } else {
                format!(
                    ", {} annotated but not verified (take them with --include-edited)",
                    report.not_verified.len()
                )
            },
            warning_lines(&report.warnings)
        )));
    }
    if cancel.load(Ordering::Relaxed) {
        return Err(LearnError::Cancelled);
    }
    progress(Progress::Fitting);
    let t = Instant::now();
    // A fit that fails carries the folder's warnings: the run ends with the error, and a
    // stray or broken file may be why.
    let mut models = train_all(&samples, crate::learn::is_held_out, cfg).map_err(|e| {
        if report.warnings.is_empty() {
            e
        } else {
            LearnError::Invalid(format!(
                "{e}\n  reading {} gave {} warning(s):{}",
                folder.dir.display(),
                report.warnings.len(),
                warning_lines(&report.warnings)
            ))
        }
    })?;
    let fit_seconds = t.elapsed().as_secs_f64();
    if cancel.load(Ordering::Relaxed) {
        return Err(LearnError::Cancelled);
    }
    let names = |v: &[usize]| {
        v.iter()
            .map(|&i| {
                dataset
                    .frames()
                    .get(i)
                    .map_or_else(|| i.to_string(), |f| f.name.clone())
            })
            .collect()
    };
    models.annotations = Some(AnnotationRecord {
        folder: folder.dir.display().to_string(),
        include_edited: opts.include_edited,
        verified: names(&report.verified),
        edited: names(&report.edited),
        dataset_frames: report.dataset.len(),
        skipped_frames: report.skipped.len(),
        warnings: report.warnings.len(),
    });
    progress(Progress::Done);
    let held_out = samples
        .into_iter()
        .filter(|s| crate::learn::is_held_out(s.index))
        .collect();
    Ok(AnnotationTraining {
        models,
        held_out,
        report,
        samples_seconds,
        fit_seconds,
    })
}

/// The accuracy of each classifier of `models` on `samples` (a new set's held-out frames,
/// [`AnnotationTraining::held_out`]), as a set's own held-out figures are measured: so that
/// the set in use and a new one are compared on the same frames. The priors are counts and
/// have none.
#[must_use]
pub fn held_out_accuracy(
    models: &crate::support::Models,
    samples: &[FrameSamples],
) -> Vec<(crate::learn::ModelKind, f64)> {
    use crate::learn::ModelKind;
    vec![
        (
            ModelKind::Support,
            models.support.evaluate(samples).accuracy(),
        ),
        (
            ModelKind::Classes,
            models.classes.evaluate(samples).accuracy(),
        ),
        (
            ModelKind::Scenes,
            models.scenes.evaluate(samples, &models.classes).accuracy(),
        ),
        (
            ModelKind::Colours,
            models.colours.evaluate(samples).accuracy(),
        ),
    ]
}
