//! The central area: the image (or point cloud) beside the scene graph, or the three views at
//! once (image above point cloud, beside the graph), linked (select in one, see it in all),
//! and what a click or drag there asks for.

use egui::Color32;
use support_graph::annotate::Edit;
use support_graph::frame::classes::ClassList;
use support_graph::frame::support::SupportType;
use support_graph::graph::VertexKind;
use support_graph::regions::truth::RegionSupporter;

use super::cloud_view::{self, CloudData, Orbit};
use super::{
    GraphSource, Mode, UiCommand, ViewLayout, ViewerApp, compare, confidence_view, graph_view,
    image_view, labels, render,
};

/// In the three-views layout, the most of the image column's height the image takes; the
/// point cloud has the rest.
const IMAGE_SHARE: f32 = 0.62;

impl ViewerApp {
    // Long: the views' layout in one immediate-mode pass (cloud buffers, the columns, the
    // image or cloud, the graph, the rings over them), each step borrowing several of the
    // open frame's and the view state's fields at once.
    #[allow(clippy::too_many_lines)]
    pub(super) fn views(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        let (Some(r), Some(tex)) = (&self.open.current, &self.open.textures) else {
            ui.centered_and_justified(|ui| ui.label("loading..."));
            return;
        };
        let generation = self.open.editor.as_ref().map_or(0, |e| e.generation);
        let confidence = if self.settings.show_confidence {
            self.shown_confidence()
        } else {
            Vec::new()
        };
        let three = self.view.solo.is_none() && self.settings.layout == ViewLayout::ThreeViews;
        // The point cloud's vertices are rebuilt only when frame, colouring, selection or
        // the annotation change.
        if self.settings.point_cloud || three {
            let key = (
                r.index,
                self.settings.cloud_colour,
                self.view.selected,
                generation,
            );
            if self.view.cloud_key != Some(key) {
                if self.view.cloud_key.is_none_or(|k| k.0 != r.index) {
                    let pts: Vec<[f32; 3]> = r
                        .room_points
                        .iter()
                        .step_by(50)
                        .filter(|p| p[0].is_finite())
                        .copied()
                        .collect();
                    self.view.orbit = Orbit::framing(&pts, r.camera);
                }
                self.view.cloud_generation += 1;
                self.view.cloud = Some(CloudData::new(
                    r,
                    self.settings.cloud_colour,
                    self.view.selected,
                    self.view.cloud_generation,
                ));
                self.view.cloud_key = Some(key);
            }
        }
        let mut image_out = image_view::ImageOutput::default();
        let mut graph_out = graph_view::GraphOutput::default();
        let mut shown_graph = None;
        let reference = self.open.reference.as_ref().or(r.truth_graph.as_ref());
        let key = (r.index, self.open.reference.is_some());
        let (compare, judged) = match (self.settings.compare, r.inferred_graph.as_ref(), reference)
        {
            (true, Some(p), Some(g)) => {
                let (c, j) = self.compare.figures(key, p, g);
                (Some((p, c)), Some(j))
            }
            _ => (None, None),
        };
        // Which column shows the image (or cloud) and which the graph; one alone when
        // rendering a single view.
        let (image_col, graph_col, n_cols) = match self.view.solo {
            None => (Some(0), Some(1), 2),
            Some(render::RenderView::Graph) => (None, Some(0), 1),
            Some(_) => (Some(0), None, 1),
        };
        // The cut and the brush draw lines on the image.
        self.view.drag.stroke_tool = match self.view.mode {
            Mode::Cut => Some(0.0),
            Mode::Brush => Some(super::BRUSH_RADIUS),
            _ => None,
        };
        ui.columns(n_cols, |cols| {
            if let Some(ic) = image_col {
                cols[ic].horizontal(|ui| {
                    if three {
                        ui.label("image and point cloud");
                    } else {
                        ui.selectable_value(&mut self.settings.point_cloud, false, "image");
                        ui.selectable_value(&mut self.settings.point_cloud, true, "point cloud");
                    }
                    let mode = match self.view.mode {
                        Mode::Normal => "",
                        Mode::PickSupporter => "picking a supporter: click it",
                        Mode::Merge => "merging: click the other object",
                        Mode::Draw => "drawing: drag a box",
                        Mode::Cut => "splitting: draw the cut",
                        Mode::Brush => "brush: drag over the pixels",
                    };
                    ui.colored_label(Color32::YELLOW, mode);
                });
                if three {
                    // The image as wide as its column (its own aspect), the cloud below.
                    let ui = &mut cols[ic];
                    let w = ui.available_width();
                    let aspect = r.frame.height() as f32 / (r.frame.width() as f32).max(1.0);
                    let h = (w * aspect).min(ui.available_height() * IMAGE_SHARE);
                    image_out = ui
                        .allocate_ui(egui::vec2(w, h), |ui| {
                            let area = ui.available_rect_before_wrap();
                            let out = image_view::show(
                                ui,
                                r,
                                tex,
                                self.settings.channel,
                                self.settings.overlays,
                                &mut self.view.transform,
                                self.view.selected,
                                &mut self.view.drag,
                                self.view.mode == Mode::Draw,
                            );
                            let painter = ui.painter_at(area);
                            if let (true, Some(screen)) =
                                (self.settings.show_confidence, self.view.transform.screen)
                            {
                                confidence_view::image_rings(&painter, r, screen, &confidence);
                            }
                            // The class names over the rings.
                            labels::paint(&painter, &out.labels);
                            out
                        })
                        .inner;
                    if let Some(data) = &self.view.cloud {
                        cloud_view::show(ui, data, &mut self.view.orbit);
                    }
                } else if let (Some(data), true) = (&self.view.cloud, self.settings.point_cloud) {
                    cloud_view::show(&mut cols[ic], data, &mut self.view.orbit);
                } else {
                    let area = cols[ic].available_rect_before_wrap();
                    image_out = image_view::show(
                        &mut cols[ic],
                        r,
                        tex,
                        self.settings.channel,
                        self.settings.overlays,
                        &mut self.view.transform,
                        self.view.selected,
                        &mut self.view.drag,
                        self.view.mode == Mode::Draw,
                    );
                    let painter = cols[ic].painter_at(area);
                    if let (true, Some(screen)) =
                        (self.settings.show_confidence, self.view.transform.screen)
                    {
                        confidence_view::image_rings(&painter, r, screen, &confidence);
                    }
                    // The class names over the rings.
                    labels::paint(&painter, &image_out.labels);
                }
            }
            let Some(gc) = graph_col else { return };
            // Wrapped: in a narrow column the buttons take two rows instead of widening it.
            cols[gc].horizontal_wrapped(|ui| {
                ui.label("scene graph:");
                ui.selectable_value(
                    &mut self.settings.graph_source,
                    GraphSource::Annotation,
                    "annotation",
                );
                ui.selectable_value(
                    &mut self.settings.graph_source,
                    GraphSource::Inferred,
                    "inferred",
                );
                ui.selectable_value(
                    &mut self.settings.graph_source,
                    GraphSource::Truth,
                    "ground truth",
                );
                ui.checkbox(&mut self.settings.compare, "compare");
            });
            let g = match (&compare, self.settings.graph_source) {
                (Some((p, _)), _) => Some(*p),
                (None, GraphSource::Annotation) => r.graph.as_ref(),
                (None, GraphSource::Inferred) => r.inferred_graph.as_ref(),
                (None, GraphSource::Truth) => reference,
            };
            match g {
                Some(g) => {
                    shown_graph = Some(g);
                    let rect = cols[gc].available_rect_before_wrap();
                    graph_out = graph_view::show(
                        &mut cols[gc],
                        g,
                        self.view.selected,
                        &mut self.view.graph,
                        judged,
                        self.settings.graph_focus,
                    );
                    if self.settings.show_confidence {
                        // Vertices of the annotation's graph name shown regions; the others
                        // name the regions as loaded.
                        let own = compare.is_none()
                            && self.settings.graph_source == GraphSource::Annotation;
                        let ed = self.open.editor.as_ref();
                        let painter = cols[gc].painter_at(rect);
                        confidence_view::graph_rings(&painter, g, &self.view.graph.drawn, |v| {
                            let k = if own {
                                v
                            } else {
                                let ed = ed?;
                                ed.region_of(ed.object_of_base(v)?)?
                            };
                            confidence.get(k).copied().flatten()
                        });
                    }
                    if let Some((_, c)) = &compare {
                        compare::overlay(&cols[gc], rect, c);
                    }
                }
                None => {
                    cols[gc].label(if self.settings.compare {
                        "compare needs an inferred and a ground-truth graph"
                    } else {
                        "no graph for this frame"
                    });
                }
            }
        });
        self.view.hovered = image_out.hovered;
        // Vertices stand for regions of the graph shown: the annotation's regions when it
        // is the annotation's graph, the loaded regions otherwise.
        let is_annotation =
            compare.is_none() && self.settings.graph_source == GraphSource::Annotation;
        let vertex_region = |v: usize| -> Option<usize> {
            let g = shown_graph?;
            let region = g.vertices.get(v)?.region?;
            if is_annotation {
                Some(region)
            } else {
                let ed = self.open.editor.as_ref()?;
                ed.region_of(ed.object_of_base(region)?)
            }
        };
        let vertex_is_hidden = |v: usize| {
            shown_graph
                .and_then(|g| g.vertices.get(v))
                .is_some_and(|x| x.kind == VertexKind::Hidden)
        };
        let clicked = image_out
            .clicked
            .or_else(|| graph_out.clicked.and_then(vertex_region));
        let clicked_hidden = graph_out.clicked.is_some_and(vertex_is_hidden);
        let mut commands = Vec::new();
        if let Some(ed) = &self.open.editor {
            let to_obj = |region: usize| ed.object_of(region);
            let support = |from: usize, to: usize| {
                let support_type = ed.annotation.objects[from]
                    .supporter
                    .support_type()
                    .unwrap_or(SupportType::Below);
                UiCommand::Edit(Edit::SetSupporter {
                    object: from,
                    supporter: RegionSupporter::Region {
                        region: to,
                        support_type,
                    },
                })
            };
            if let Some((a, b)) = image_out.support_drag
                && let (Some(a), Some(b)) = (to_obj(a), to_obj(b))
            {
                commands.push(support(a, b));
            }
            if let Some((a, b)) = graph_out.support_drag
                && let Some(a) = vertex_region(a).and_then(to_obj)
            {
                if vertex_is_hidden(b) {
                    commands.push(UiCommand::Edit(Edit::MarkHidden { object: a }));
                } else if let Some(b) = vertex_region(b).and_then(to_obj) {
                    commands.push(support(a, b));
                }
            }
            if let Some(b) = image_out.drawn_box {
                let class = cl_default_class();
                commands.push(UiCommand::Edit(Edit::AddObject {
                    drawn_box: b,
                    class,
                }));
            }
            let selected_obj = self.view.selected.and_then(to_obj);
            match (self.view.mode, selected_obj) {
                (Mode::PickSupporter, Some(a)) if clicked_hidden => {
                    commands.push(UiCommand::Edit(Edit::MarkHidden { object: a }));
                }
                (Mode::PickSupporter, Some(a)) => {
                    if let Some(b) = clicked.and_then(to_obj) {
                        commands.push(support(a, b));
                    }
                }
                (Mode::Merge, Some(a)) => {
                    if let Some(b) = clicked.and_then(to_obj) {
                        commands.push(UiCommand::Edit(Edit::Merge { into: a, from: b }));
                    }
                }
                _ => {}
            }
        }
        let picking = matches!(self.view.mode, Mode::PickSupporter | Mode::Merge);
        if picking && (clicked.is_some() || clicked_hidden) {
            self.view.mode = Mode::Normal;
        } else if clicked.is_some() {
            self.view.selected = clicked;
        }
        if image_out.drawn_box.is_some() {
            self.view.mode = Mode::Normal;
        }
        let drew = image_out.drawn_box.is_some();
        self.run_all(&ctx, commands);
        if let Some(stroke) = image_out.stroke {
            self.stroke(&ctx, stroke);
        }
        if drew {
            self.windows.class_search = Some(String::new());
        }
    }
}

/// The class a drawn object starts with, until the annotator types one.
fn cl_default_class() -> u16 {
    let cl = ClassList::builtin();
    cl.working_id("box")
        .or_else(|| cl.working_id("object"))
        .unwrap_or(1)
}
