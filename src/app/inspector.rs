//! The inspector panel: what the frame, its annotation and the selected region are, and the
//! controls that edit the selected object (class, colour, supporter, support type,
//! relative positions).

use std::path::Path;

use egui::{Color32, RichText};
use support_graph::annotate::Edit;
use support_graph::frame::classes::ClassList;
use support_graph::frame::support::SupportType;
use support_graph::graph::Relation;
use support_graph::regions::truth::RegionSupporter;

use super::editor::Editor;
use super::worker::FrameResult;
use super::{UiCommand, fonts};

/// What the inspector shows, borrowed from the app for one frame.
pub struct Inspector<'a> {
    /// The open frame's load error.
    pub error: Option<&'a str>,
    pub current: Option<&'a FrameResult>,
    pub editor: Option<&'a Editor>,
    /// The annotation folder.
    pub folder: &'a Path,
    /// The annotator's name, edited here.
    pub annotator: &'a mut String,
    /// How long the last re-inference took, milliseconds.
    pub reinfer_ms: Option<f64>,
    pub selected: Option<usize>,
    pub hovered: Option<usize>,
}

/// The inspector: the frame, the annotation with its problems, and the selected (or hovered)
/// region with its supporter, inferred energies and the editing of its object. Returns the
/// commands its buttons and lists asked for.
pub fn ui(ui: &mut egui::Ui, v: Inspector<'_>) -> Vec<UiCommand> {
    let cl = ClassList::builtin();
    let Inspector {
        error,
        current,
        editor,
        folder,
        annotator,
        reinfer_ms,
        mut selected,
        hovered,
    } = v;
    ui.heading("Inspector");
    if let Some(e) = error {
        ui.colored_label(Color32::RED, fonts::shown(e));
    }
    let Some(r) = current else {
        ui.label("no frame yet");
        return Vec::new();
    };
    frame_lines(ui, r, cl);
    let mut commands: Vec<UiCommand> = Vec::new();
    if let Some(ed) = editor {
        annotation_lines(
            ui,
            ed,
            (folder, annotator, reinfer_ms),
            &mut selected,
            &mut commands,
        );
    }
    ui.separator();
    let Some(id) = selected.or(hovered) else {
        ui.label("hover or click a region");
        return commands;
    };
    let Some(reg) = r.regions.get(id) else {
        return commands;
    };
    region_lines(ui, r, editor, id, reg, cl);
    // Editing the selected object.
    if let (Some(ed), Some(sel)) = (editor, selected)
        && let Some(object) = ed.object_of(sel)
    {
        object_editor(ui, ed, sel, object, cl, &mut commands);
    }
    commands
}

/// The frame: its depth, its regions, the dataset's rows left out, the inference's figures.
fn frame_lines(ui: &mut egui::Ui, r: &FrameResult, cl: &ClassList) {
    if let Some(w) = r.frame.depth_warning() {
        ui.colored_label(Color32::YELLOW, fonts::shown(&w));
        if r.inference.is_none() {
            ui.label("not inferred: annotate from the labels (or by hand)");
        }
    }
    ui.label(format!(
        "{}: {} regions, camera {:.2} m above the floor",
        fonts::shown(&r.frame.source.name),
        r.regions.len(),
        r.camera_height
    ));
    ui.label(format!("loaded in {:.0} ms", r.load_ms));
    if !r.truth_problems.is_empty() {
        ui.colored_label(
            Color32::YELLOW,
            format!(
                "{} support row(s) of the dataset left out of its truth:",
                r.truth_problems.len()
            ),
        );
        for p in &r.truth_problems {
            ui.colored_label(Color32::YELLOW, p);
        }
    }
    if let Some(inf) = &r.inference {
        ui.label(format!(
            "inferred scene: {}; energy {:.2} (LP bound {:.2}, {:?}); build {:.1} ms, LP {:.1} ms",
            cl.scene_types
                .get(inf.scene_type)
                .map_or("?", String::as_str),
            inf.energy,
            inf.lp_bound,
            inf.optimality,
            inf.build_ms,
            inf.solve_ms
        ));
        for f in &inf.flags {
            ui.colored_label(Color32::YELLOW, f);
        }
    }
}

/// The annotation: its state, annotator, scene type, the undo/save/verify buttons and its
/// problems (a click on one selects its object).
fn annotation_lines(
    ui: &mut egui::Ui,
    ed: &Editor,
    (folder, annotator, reinfer_ms): (&Path, &mut String, Option<f64>),
    selected: &mut Option<usize>,
    commands: &mut Vec<UiCommand>,
) {
    let cl = ClassList::builtin();
    ui.separator();
    let p = &ed.annotation.provenance;
    ui.label(
        RichText::new(format!(
            "Annotation{}{}",
            if ed.dirty { " (unsaved)" } else { "" },
            if p.verified { ", verified" } else { "" }
        ))
        .strong(),
    );
    ui.label(format!("saved to {}", folder.display()));
    if let (Some(who), Some(when)) = (&p.annotator, &p.modified) {
        ui.label(format!("last saved by {who} at {when}"));
    }
    ui.horizontal(|ui| {
        let label = ui.label("annotator:");
        ui.text_edit_singleline(annotator).labelled_by(label.id);
    });
    ui.horizontal(|ui| {
        egui::ComboBox::from_label("scene type ")
            .selected_text(ed.annotation.scene_type.as_str())
            .show_ui(ui, |ui| {
                for s in &cl.scene_types {
                    if ui
                        .selectable_label(*s == ed.annotation.scene_type, s)
                        .clicked()
                    {
                        commands.push(UiCommand::Edit(Edit::SetSceneType {
                            scene_type: s.clone(),
                        }));
                    }
                }
            });
    });
    ui.horizontal(|ui| {
        for c in [
            UiCommand::Undo,
            UiCommand::Redo,
            UiCommand::Save,
            UiCommand::Reinfer,
            UiCommand::ToggleVerified,
        ] {
            let enabled = match c {
                UiCommand::Undo => ed.can_undo(),
                UiCommand::Redo => ed.can_redo(),
                _ => true,
            };
            let label = match c {
                UiCommand::Undo => "undo",
                UiCommand::Redo => "redo",
                UiCommand::Save => "save",
                UiCommand::Reinfer => "infer again",
                _ if p.verified => "unverify",
                _ => "verify",
            };
            if ui.add_enabled(enabled, egui::Button::new(label)).clicked() {
                commands.push(c);
            }
        }
    });
    if let Some(ms) = reinfer_ms {
        ui.label(format!(
            "last edit shown in {:.1} ms, last re-inference {ms:.0} ms",
            ed.edit_ms
        ));
    }
    if ed.problems.is_empty() {
        ui.colored_label(Color32::from_rgb(90, 200, 90), "no problems");
    } else {
        ui.label(format!("{} problem(s):", ed.problems.len()));
        for p in &ed.problems {
            if ui
                .link(RichText::new(&p.message).color(Color32::from_rgb(255, 160, 60)))
                .clicked()
                && let Some(&o) = p.objects.first()
            {
                *selected = ed.region_of(o);
                commands.push(UiCommand::Select(*selected));
            }
        }
    }
}

/// The selected (or hovered) region: its class and where the class comes from, its
/// supporter in the annotation, the inference and the dataset.
fn region_lines(
    ui: &mut egui::Ui,
    r: &FrameResult,
    editor: Option<&Editor>,
    id: usize,
    reg: &support_graph::regions::Region,
    cl: &ClassList,
) {
    ui.label(RichText::new(format!("region {id}: {}", cl.working_name(reg.class))).strong());
    ui.label(format!(
        "{} pixels; heights {:.2} to {:.2} m",
        reg.pixel_count, reg.bottom, reg.top
    ));
    let describe = |s: RegionSupporter, regions: &[support_graph::regions::Region]| match s {
        RegionSupporter::Floor => "is the floor".to_owned(),
        RegionSupporter::Region {
            region,
            support_type,
        } => format!(
            "supported from {} by region {region} ({})",
            support_type.name(),
            regions
                .get(region)
                .map_or("?", |x| cl.working_name(x.class))
        ),
        RegionSupporter::Hidden { support_type } => {
            format!("supported from {} by something hidden", support_type.name())
        }
        RegionSupporter::Unknown => "supporter unknown".to_owned(),
    };
    if let Some(s) = r.supporters.get(id) {
        ui.label(format!("annotation: {}", describe(*s, &r.regions)));
    }
    let base = editor
        .and_then(|e| e.object_of(id).map(|o| &e.annotation.objects[o]))
        .and_then(|o| match (o.parts.as_slice(), o.drawn_box) {
            ([b], None) => Some(*b),
            _ => None,
        });
    if let Some(ri) = base.and_then(|b| r.inference.as_ref().and_then(|i| i.regions.get(b))) {
        ui.label(format!(
            "inferred: {} (regions as loaded)",
            describe(ri.supporter, &r.base_regions)
        ));
        ui.label(format!(
            "E_SP {:.3}, E_C {:.3}, C_C {:.3}, C_dist {:.3}",
            ri.e_sp, ri.e_c, ri.c_class_pair, ri.c_dist
        ));
        if let Some(c) = ri.confidence {
            ui.colored_label(
                super::confidence_view::colour(c.probability),
                format!(
                    "supporter confidence {} (energy margin {:.2})",
                    super::confidence_view::percent(c.probability),
                    c.margin
                ),
            );
        }
    }
    // Where the class comes from: the labels, the annotator, or the classifier's guess,
    // with the classifier's guess beside a class from the labels.
    if let Some(b) = base {
        let held = editor
            .and_then(|e| e.object_of(id).map(|o| e.annotation.objects[o].class_held))
            .unwrap_or(false);
        let from_labels = r
            .base_regions
            .get(b)
            .is_some_and(|x| x.source == support_graph::regions::RegionSource::Labels)
            && r.inference
                .as_ref()
                .is_none_or(|i| i.classes == support_graph::regions::ClassCondition::Given);
        let guess = r.class_guesses.get(b);
        let origin = if held {
            "class set by the annotator".to_owned()
        } else if from_labels {
            "class from the dataset's labels".to_owned()
        } else {
            match guess.filter(|g| g.0 == reg.class) {
                Some(&(_, p)) => format!(
                    "class: the classifier's guess ({})",
                    super::confidence_view::percent(p)
                ),
                None => "class: the classifier's guess".to_owned(),
            }
        };
        ui.label(origin);
        if (held || from_labels)
            && let Some(&(c, p)) = guess
        {
            ui.label(format!(
                "classifier: {} ({})",
                cl.working_name(c),
                super::confidence_view::percent(p)
            ));
        }
    }
    if let Some(t) = base.and_then(|b| r.truth.get(b))
        && *t != RegionSupporter::Unknown
    {
        ui.label(format!("dataset: {}", describe(*t, &r.base_regions)));
    }
}

/// The selected object's controls: class, colour, supporter, support type and the edits
/// of its relative positions.
fn object_editor(
    ui: &mut egui::Ui,
    ed: &Editor,
    sel: usize,
    object: usize,
    cl: &ClassList,
    commands: &mut Vec<UiCommand>,
) {
    let obj = &ed.annotation.objects[object];
    ui.separator();
    ui.label(RichText::new(format!("object {object}")).strong());
    ui.horizontal(|ui| {
        if ui
            .button(format!("class: {}", cl.working_name(obj.class)))
            .clicked()
        {
            commands.push(UiCommand::PickClass);
        }
        egui::ComboBox::new("colour", "colour")
            .selected_text(obj.colour.as_deref().unwrap_or("no colour"))
            .show_ui(ui, |ui| {
                if ui
                    .selectable_label(obj.colour.is_none(), "no colour")
                    .clicked()
                {
                    commands.push(UiCommand::Edit(Edit::SetColour {
                        object,
                        colour: None,
                    }));
                }
                for c in &cl.colours {
                    if ui
                        .selectable_label(obj.colour.as_ref() == Some(c), c)
                        .clicked()
                    {
                        commands.push(UiCommand::Edit(Edit::SetColour {
                            object,
                            colour: Some(c.clone()),
                        }));
                    }
                }
            });
    });
    let support_type = obj.supporter.support_type().unwrap_or(SupportType::Below);
    let supporter_text = match obj.supporter {
        RegionSupporter::Region { region, .. } => format!(
            "{} ({region})",
            ed.annotation
                .objects
                .get(region)
                .map_or("?", |o| cl.working_name(o.class))
        ),
        RegionSupporter::Hidden { .. } => "hidden".into(),
        RegionSupporter::Floor => "none: is the floor".into(),
        RegionSupporter::Unknown => "unknown".into(),
    };
    egui::ComboBox::from_label("supporter")
        .selected_text(supporter_text)
        .show_ui(ui, |ui| {
            let mut choose = |ui: &mut egui::Ui, text: String, s: RegionSupporter| {
                if ui.selectable_label(obj.supporter == s, text).clicked() {
                    commands.push(UiCommand::Edit(Edit::SetSupporter {
                        object,
                        supporter: s,
                    }));
                }
            };
            choose(
                ui,
                "hidden".into(),
                RegionSupporter::Hidden { support_type },
            );
            choose(ui, "none: is the floor".into(), RegionSupporter::Floor);
            for (k, o) in ed.annotation.live_objects().filter(|(k, _)| *k != object) {
                choose(
                    ui,
                    format!("{} ({k})", cl.working_name(o.class)),
                    RegionSupporter::Region {
                        region: k,
                        support_type,
                    },
                );
            }
        });
    ui.horizontal_wrapped(|ui| {
        for c in [
            UiCommand::FlipSupportType,
            UiCommand::MarkHidden,
            UiCommand::AcceptInferred,
            UiCommand::PickSupporter,
            UiCommand::MergeWith,
            UiCommand::DeleteObject,
        ] {
            if ui.button(c.label()).clicked() {
                commands.push(c);
            }
        }
    });
    relation_editor(ui, ed, sel, object, cl, commands);
}

/// Relative positions of the selected object, as the graph has them; each can be changed
/// or removed, and one added.
fn relation_editor(
    ui: &mut egui::Ui,
    ed: &Editor,
    sel: usize,
    object: usize,
    cl: &ClassList,
    commands: &mut Vec<UiCommand>,
) {
    // Relative positions of this object, as the graph has them; each can be changed
    // or removed, and one added.
    let vertex = ed
        .graph
        .vertices
        .iter()
        .find(|v| v.region == Some(sel))
        .map(|v| v.id);
    if let Some(v) = vertex {
        ui.label("relative positions:");
        let object_of_vertex = |w: usize| {
            ed.graph
                .vertices
                .get(w)
                .and_then(|x| x.region)
                .and_then(|r| ed.object_of(r))
        };
        // A pair can hold several relations (above and left of, say): each row's
        // id has its place in the list, not only the other vertex.
        let of_v = ed.graph.relations.iter().filter(|e| e.subject == v);
        for (k, e) in of_v.enumerate() {
            let Some(other) = object_of_vertex(e.object) else {
                continue;
            };
            ui.horizontal(|ui| {
                egui::ComboBox::new(
                    ("rel", e.object, k),
                    ed.graph.vertices[e.object].class.as_str(),
                )
                .selected_text(e.relation.words())
                .show_ui(ui, |ui| {
                    for rel in Relation::ALL {
                        if ui
                            .selectable_label(rel == e.relation, rel.words())
                            .clicked()
                        {
                            commands.push(UiCommand::Edit(Edit::SetRelation {
                                subject: object,
                                object: other,
                                relation: Some(rel),
                            }));
                        }
                    }
                });
                if ui.small_button("remove").clicked() {
                    commands.push(UiCommand::Edit(Edit::SetRelation {
                        subject: object,
                        object: other,
                        relation: None,
                    }));
                }
            });
        }
        egui::ComboBox::new("add-relation", "add a relation")
            .selected_text("left of ...")
            .show_ui(ui, |ui| {
                for (k, o) in ed.annotation.live_objects().filter(|(k, _)| *k != object) {
                    if ui
                        .selectable_label(false, format!("{} ({k})", cl.working_name(o.class)))
                        .clicked()
                    {
                        commands.push(UiCommand::Edit(Edit::SetRelation {
                            subject: object,
                            object: k,
                            relation: Some(Relation::LeftOf),
                        }));
                    }
                }
            });
    }
}
