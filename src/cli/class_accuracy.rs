//! `support-graph class-accuracy`: how right the inferred classes and scene types are on
//! ground-truth regions, with no truth in the input but the segmentation.

use std::path::PathBuf;

use anyhow::{Context, Result};
use serde::Serialize;
use support_graph::eval::judged::{JudgedColours, JudgedSupports, score_judged};
use support_graph::eval::score_frame;
use support_graph::frame::classes::ClassList;
use support_graph::pipeline::{PreparedFrame, infer};
use support_graph::regions::ClassCondition;
use support_graph::regions::truth::RegionSupporter;
use support_graph::support::{Method, SupportConfig};

/// Class, structure-class and scene-type accuracy with classes inferred on label regions.
///
/// Regions are the frame's label regions (the ground-truth segmentation, as the paper's
/// protocol has them); no class of the labels enters the input: the room is aligned without
/// the labels' floor/wall cue and every class comes from the class classifier and the energy.
/// Reported: accuracy over the 35 working classes, over Silberman et al.'s four structure
/// classes (floor / structure / furniture / prop), floors, walls and ceilings right, the
/// scene type (also with the labels' classes given, an oracle), and support accuracy where the
/// frame has support labels or supports judged by hand (`--supports`), with classes inferred
/// and, as an oracle, given.
///
/// Example: support-graph class-accuracy ../shared/nyuv2 --frames 0,1,7 --supports
/// tests/data/nyu-judged-supports.csv
#[derive(clap::Args, Debug)]
pub struct ClassAccuracyArgs {
    /// Any dataset with labels (a NYUv2 .mat, the NYUv2 samples, `synth:SEED:COUNT`, folders).
    pub path: PathBuf,
    /// Only these frames (default: all).
    #[arg(long, value_delimiter = ',')]
    pub frames: Vec<usize>,
    /// The folder of the five models (default: the shipped `assets/`).
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Also write the figures as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Print every region: its true and inferred class and the geometric evidence of the
    /// structure classes (the first stage of P_C).
    #[arg(long)]
    pub regions: bool,
    /// Supports judged by hand, for frames without support labels: a CSV of
    /// `frame,region,class,supporter,type` (region ids as `--regions` prints them; supporter a
    /// region id, several joined by `|` where any is right, or `hidden`; type `below` or
    /// `behind`; `#` lines are comments; e.g. the repository's
    /// `tests/data/nyu-judged-supports.csv`). Support accuracy is counted over the objects it
    /// names; frames with support labels use those.
    #[arg(long)]
    pub supports: Option<PathBuf>,
    /// Colours judged by hand: a CSV of `frame,region,class,colour` (colour one of red, green,
    /// blue, yellow, brown, black, white, gray; e.g. the repository's
    /// `tests/data/nyu-judged-colours.csv`). The colour attribute's accuracy is counted over the
    /// objects it names.
    #[arg(long)]
    pub colours: Option<PathBuf>,
}

/// Right and counted.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Count {
    pub right: usize,
    pub of: usize,
}

impl Count {
    fn add(&mut self, right: bool) {
        self.of += 1;
        self.right += usize::from(right);
    }

    fn merge(&mut self, o: Count) {
        self.right += o.right;
        self.of += o.of;
    }

    fn show(self) -> String {
        if self.of == 0 {
            "n/a".into()
        } else {
            format!(
                "{:.3} ({}/{})",
                self.right as f64 / self.of as f64,
                self.right,
                self.of
            )
        }
    }
}

/// One frame's figures, or their totals.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ClassFigures {
    pub frame: String,
    /// Labelled regions whose inferred working class is their true one.
    pub classes: Count,
    /// ... whose inferred class has their true class's structure class.
    pub structure_classes: Count,
    /// True floors, walls and ceilings inferred as such.
    pub floor_wall_ceiling: Count,
    /// Frames whose inferred scene type is their true one.
    pub scene_type: Count,
    /// Support accuracy (objects with a supporter right), where support labels or judged
    /// supports exist.
    pub support: Count,
    /// The same with the labels' classes given (an oracle).
    pub support_classes_given: Count,
    /// Objects whose colour attribute is the judged one, where judged colours exist.
    pub colour: Count,
    /// Whether the frame's support labels scored its supports.
    pub support_labels: bool,
    pub inferred_scene: Option<String>,
    pub true_scene: Option<String>,
    /// Frames whose scene type D_SC names right with the labels' classes given (an oracle).
    pub scene_type_classes_given: Count,
    pub scene_classes_given: Option<String>,
}

impl ClassFigures {
    fn merge(&mut self, o: &ClassFigures) {
        self.classes.merge(o.classes);
        self.structure_classes.merge(o.structure_classes);
        self.floor_wall_ceiling.merge(o.floor_wall_ceiling);
        self.scene_type.merge(o.scene_type);
        self.scene_type_classes_given
            .merge(o.scene_type_classes_given);
        self.support.merge(o.support);
        self.support_classes_given.merge(o.support_classes_given);
        self.colour.merge(o.colour);
    }
}

/// One line per labelled region: its id (the region ids of `--supports` files), classes, box,
/// inferred supporter, and the structure gate's inputs and answer.
fn print_regions(
    f: &PreparedFrame,
    models: &support_graph::support::Models,
    inference: &support_graph::support::energy::FrameInference,
) -> Result<()> {
    let cl = ClassList::builtin();
    let names = support_graph::features::region::region_feature_names();
    let shown = [
        "bottom",
        "top",
        "horizontal_share",
        "vertical_share",
        "normal_up",
        "floor_plane_share",
        "ceiling_share",
        "beyond_plane_share",
        "plane_thickness",
        "boundary_share",
    ];
    outln!(
        "  {:>3} {:<16} {:<16} {:<19} {:<16} {}  gate floor/wall/ceiling (wall possible)",
        "id",
        "true",
        "inferred",
        "box x0,y0,x1,y1",
        "supporter",
        shown.join(" ")
    );
    for (i, (r, ri)) in f.regions.iter().zip(&inference.regions).enumerate() {
        if r.class == 0 {
            continue;
        }
        let features = support_graph::features::region::region_features(
            &f.frame,
            &f.analysis.normals,
            &f.analysis.alignment,
            &f.analysis.room,
            r,
        );
        let values: Vec<String> = shown
            .iter()
            .map(|n| {
                names
                    .iter()
                    .position(|m| m == n)
                    .and_then(|i| features.get(i))
                    .map_or("-".into(), |v| format!("{v:.2}"))
            })
            .collect();
        let gate = models.classes.gate(&features).map_or("-".into(), |g| {
            format!(
                "{:.2}/{:.2}/{:.2} ({:.2})",
                g.floor, g.wall, g.ceiling, g.wall_possible
            )
        });
        let b = &r.bbox;
        let bbox = format!("{:.0},{:.0},{:.0},{:.0}", b.x0, b.y0, b.x1, b.y1);
        let supporter = match ri.supporter {
            RegionSupporter::Region {
                region,
                support_type,
            } => format!("{region} {}", support_type.name()),
            RegionSupporter::Hidden { support_type } => format!("hidden {}", support_type.name()),
            RegionSupporter::Floor => "-".into(),
            RegionSupporter::Unknown => "?".into(),
        };
        outln!(
            "  {:>3} {:<16} {:<16} {bbox:<19} {supporter:<16} {}  {gate}",
            i,
            cl.working_name(r.class),
            cl.working_name(ri.class),
            values.join(" ")
        );
    }
    Ok(())
}

fn figures(
    f: &PreparedFrame,
    models: &support_graph::support::Models,
    regions: bool,
    judged: Option<&JudgedSupports>,
    colours: Option<&JudgedColours>,
) -> Result<ClassFigures> {
    let cl = ClassList::builtin();
    let inference = infer(
        f,
        models,
        &SupportConfig::default(),
        Method::Full,
        ClassCondition::Inferred,
    );
    if regions {
        outln!("{}:", f.frame.source.name);
        print_regions(f, models, &inference)?;
    }
    let structure_ids: Vec<u16> = ["floor", "wall", "ceiling"]
        .iter()
        .filter_map(|n| cl.working_id(n))
        .collect();
    let mut out = ClassFigures {
        frame: f.frame.source.name.clone(),
        ..ClassFigures::default()
    };
    for (r, ri) in f.regions.iter().zip(&inference.regions) {
        if r.class == 0 {
            continue;
        }
        out.classes.add(ri.class == r.class);
        out.structure_classes
            .add(cl.structure_of(ri.class) == cl.structure_of(r.class));
        if structure_ids.contains(&r.class) {
            out.floor_wall_ceiling.add(ri.class == r.class);
        }
    }
    let given = infer(
        f,
        models,
        &SupportConfig::default(),
        Method::Full,
        ClassCondition::Given,
    );
    if let Some(t) = f.frame.scene_type {
        out.scene_type.add(inference.scene_type == t);
        out.scene_type_classes_given.add(given.scene_type == t);
        out.true_scene = cl.scene_types.get(t).cloned();
    }
    out.inferred_scene = cl.scene_types.get(inference.scene_type).cloned();
    out.scene_classes_given = cl.scene_types.get(given.scene_type).cloned();
    let names: Vec<&str> = f.regions.iter().map(|r| cl.working_name(r.class)).collect();
    let judged_objects = match judged {
        Some(j) => j.objects_of(&f.frame.source.name, &names)?,
        None => &[],
    };
    if let Some(c) = colours {
        for o in c.objects_of(&f.frame.source.name, &names)? {
            out.colour.add(
                inference
                    .regions
                    .get(o.region)
                    .is_some_and(|r| r.colour == o.colour),
            );
        }
    }
    let labelled = f.supporters.iter().any(|s| *s != RegionSupporter::Unknown);
    out.support_labels = labelled;
    if labelled || !judged_objects.is_empty() {
        let classes: Vec<u16> = f.regions.iter().map(|r| r.class).collect();
        let score = |inference: &support_graph::support::energy::FrameInference| {
            let pred: Vec<_> = inference.regions.iter().map(|r| r.supporter).collect();
            let s = if labelled {
                score_frame(&pred, &f.supporters, &classes)
            } else {
                score_judged(&pred, judged_objects)
            };
            Count {
                right: s.correct,
                of: s.objects,
            }
        };
        out.support = score(&inference);
        out.support_classes_given = score(&given);
    }
    Ok(out)
}

/// `support-graph class-accuracy`.
pub fn run(a: &ClassAccuracyArgs) -> Result<()> {
    let dataset = support_graph::open_dataset(&a.path)
        .with_context(|| format!("opening {}", a.path.display()))?;
    if let Some(json) = &a.json {
        let mut inputs = support_graph::util::output::Inputs::new();
        inputs.add_dataset(&a.path, dataset.sources());
        inputs.add([super::common::models_dir(a.models.as_deref())]);
        inputs.add(a.supports.iter());
        inputs.add(a.colours.iter());
        inputs.check(json)?;
    }
    let models = super::common::load_models(a.models.as_deref())?;
    let judged = a
        .supports
        .as_deref()
        .map(JudgedSupports::read)
        .transpose()?;
    let colours = a.colours.as_deref().map(JudgedColours::read).transpose()?;
    let indices = super::frame_list(&a.frames, dataset.len())?;
    let mut rows = Vec::new();
    let mut skipped = Vec::new();
    for &i in &indices {
        let (frame, annotation) = dataset.load_annotated(i)?;
        if frame.labels.is_none() {
            skipped.push(format!("{} (no labels)", frame.source.name));
            continue;
        }
        if frame.depth.missing_share() >= 1.0 {
            skipped.push(format!("{} (no depth)", frame.source.name));
            continue;
        }
        let f = PreparedFrame::prepare_without_label_cue(i, frame, annotation.as_ref());
        rows.push(figures(
            &f,
            &models,
            a.regions,
            judged.as_ref(),
            colours.as_ref(),
        )?);
    }
    if rows.is_empty() {
        anyhow::bail!(
            "{}: no frame with labels and depth among those asked for{}",
            a.path.display(),
            if skipped.is_empty() {
                String::new()
            } else {
                format!(" (left out: {})", skipped.join(", "))
            }
        );
    }
    outln!(
        "class accuracy on {} with classes inferred on label regions (the ground-truth segmentation; no class of the labels in the input)",
        a.path.display()
    );
    if let Some(j) = &judged {
        outln!(
            "support: over the objects judged by hand in {} ({})",
            j.path.display(),
            support_graph::eval::support::ACCURACY_DEFINITION
        );
    }
    outln!(
        "{:<12} {:>18} {:>18} {:>18} {:>28} {:>18} {:>18} {:>18}",
        "frame",
        "35 classes",
        "4 structure",
        "floor/wall/ceil",
        "scene (inferred / true)",
        "scene, given",
        "support",
        "support, given"
    );
    let mut total = ClassFigures {
        frame: "all".into(),
        ..ClassFigures::default()
    };
    for r in &rows {
        total.merge(r);
        let scene = format!(
            "{} / {}",
            r.inferred_scene.as_deref().unwrap_or("-"),
            r.true_scene.as_deref().unwrap_or("-")
        );
        let (support, given) = if r.support.of == 0 {
            ("n/a (no labels)".into(), "n/a".into())
        } else {
            (r.support.show(), r.support_classes_given.show())
        };
        outln!(
            "{:<12} {:>18} {:>18} {:>18} {:>28} {:>18} {:>18} {:>18}",
            r.frame,
            r.classes.show(),
            r.structure_classes.show(),
            r.floor_wall_ceiling.show(),
            scene,
            r.scene_classes_given.as_deref().unwrap_or("-"),
            support,
            given
        );
    }
    outln!(
        "{:<12} {:>18} {:>18} {:>18} {:>28} {:>18} {:>18} {:>18}",
        "all",
        total.classes.show(),
        total.structure_classes.show(),
        total.floor_wall_ceiling.show(),
        format!("{} right", total.scene_type.show()),
        format!("{} right", total.scene_type_classes_given.show()),
        total.support.show(),
        total.support_classes_given.show()
    );
    let labelled_frames: Vec<&str> = rows
        .iter()
        .filter(|r| r.support_labels)
        .map(|r| r.frame.as_str())
        .collect();
    // Judged frames this run did not score: a typo in a frame name, or frames not asked for.
    let run: std::collections::BTreeSet<&str> = rows.iter().map(|r| r.frame.as_str()).collect();
    let judged_frames = judged
        .iter()
        .map(|j| (&j.path, j.frames.keys().collect::<Vec<_>>()))
        .chain(
            colours
                .iter()
                .map(|c| (&c.path, c.frames.keys().collect::<Vec<_>>())),
        );
    for (path, names) in judged_frames {
        let missing: Vec<&str> = names
            .iter()
            .map(|n| n.as_str())
            .filter(|n| !run.contains(n))
            .collect();
        if !missing.is_empty() {
            errln!(
                "note: {} judges frames not among those scored here (not in the dataset, or not asked for): {}",
                path.display(),
                missing.join(", ")
            );
        }
    }
    if judged.is_some() && !labelled_frames.is_empty() {
        errln!(
            "note: support labels, not the judged supports, score {}",
            labelled_frames.join(", ")
        );
    }
    if let Some(c) = &colours {
        let per_frame: Vec<String> = rows
            .iter()
            .filter(|r| r.colour.of > 0)
            .map(|r| format!("{} {}", r.frame, r.colour.show()))
            .collect();
        if total.colour.of == 0 {
            outln!(
                "colour attribute: {} judges no object of the frames scored here",
                c.path.display()
            );
        } else {
            outln!(
                "colour attribute right over the objects judged by hand in {}: {} ({})",
                c.path.display(),
                total.colour.show(),
                per_frame.join(", ")
            );
        }
    }
    if !skipped.is_empty() {
        outln!("left out: {}", skipped.join(", "));
    }
    if let Some(path) = &a.json {
        #[derive(Serialize)]
        struct Out<'a> {
            frames: &'a [ClassFigures],
            total: &'a ClassFigures,
        }
        let json = serde_json::to_vec_pretty(&Out {
            frames: &rows,
            total: &total,
        })?;
        support_graph::util::output::write_bytes(path, &json)?;
    }
    Ok(())
}
