//! `support-graph gui` (and no subcommand) and `support-graph render`: the viewer.

#[cfg(feature = "gui")]
use std::path::Path;
use std::path::PathBuf;

use anyhow::{Context, Result};
use support_graph::regions::ClassCondition;

#[cfg(feature = "gui")]
use crate::app;

/// Open the viewer on a dataset (what `support-graph` with no arguments does on `builtin`).
///
/// Annotations are saved to --annotations, by default a folder beside the dataset
/// (`DATASET-annotations`; `support-graph-annotations` here for generated datasets).
#[derive(clap::Args, Debug)]
pub struct GuiArgs {
    #[arg(default_value = "builtin")]
    pub path: PathBuf,
    /// The annotation folder (created on the first save).
    #[arg(long)]
    pub annotations: Option<PathBuf>,
    /// Time the window: frames while repainting, then an edit, its re-inference, and an
    /// edit with inference after every edit, each until shown; print the figures and close.
    #[arg(long)]
    pub time_window: bool,
    /// Label regions' classes given from the dataset's labels (the default: what an
    /// annotator starts from) or inferred by the class classifier (the paper's protocol,
    /// for inspecting it); classes the annotator sets are always held. View > Classes from
    /// the labels (Ctrl+L) switches in the window.
    #[arg(long, value_enum, default_value_t = ClassCondition::Given)]
    pub classes: ClassCondition,
    /// NYUv2: Silberman et al.'s support_labels.mat, the "ground truth" graph source
    /// (default: one beside the .mat file).
    #[arg(long)]
    pub support: Option<PathBuf>,
    /// A detection file (or COCO results) for the dataset: frames not yet annotated open
    /// with its regions (detections plus superpixels, as `infer --detections` builds them);
    /// annotated frames keep the regions their annotation was made on. The viewer's File >
    /// Open detections... does the same.
    #[arg(long)]
    pub detections: Option<PathBuf>,
}

impl Default for GuiArgs {
    /// What `support-graph` with no subcommand opens: the built-in sample.
    fn default() -> Self {
        Self {
            path: PathBuf::from("builtin"),
            annotations: None,
            time_window: false,
            classes: ClassCondition::Given,
            support: None,
            detections: None,
        }
    }
}

/// Render the viewer offscreen (wgpu; software Vulkan works) on one frame to a PNG.
///
/// Example: support-graph render builtin --frame 3 --view all --out screenshots/viewer.png
#[cfg(feature = "gui")]
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    pub path: PathBuf,
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, value_enum, default_value = "all")]
    pub view: app::render::RenderView,
    /// Window size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1400x820")]
    pub size: String,
    /// Compare mode: the inferred graph over the ground truth.
    #[arg(long)]
    pub compare: bool,
    /// In the whole-window view, the point cloud in place of the image.
    #[arg(long)]
    pub point_cloud: bool,
    /// After the picture, time an edit and its re-inference through the UI (a supporter
    /// set by hand, then inference again with it held), each until its frame is rendered.
    #[arg(long)]
    pub edit: bool,
    /// Each object's supporter confidence as rings (red unsure to green sure), the least
    /// confident object selected.
    #[arg(long)]
    pub confidence: bool,
    /// The Models window open (the model set in use, held-out accuracy).
    #[arg(long)]
    pub models_window: bool,
    /// A model set (`train all --out DIR`) shown in the Models window as the new one.
    #[arg(long, value_name = "DIR")]
    pub new_models: Option<PathBuf>,
    /// How the whole-window view shows the views: image or point cloud beside the graph, or
    /// all three at once.
    #[arg(long, value_enum, default_value = "side-by-side")]
    pub layout: app::ViewLayout,
    /// Select this region (its id in the frame's regions, as `regions` lists them).
    #[arg(long)]
    pub select: Option<usize>,
    /// The graph view in focus mode: the selected object with its supporter, what it
    /// supports and its relations only.
    #[arg(long, requires = "select")]
    pub focus: bool,
}

/// Opens the viewer on a dataset; without the `gui` feature, or without a display, says so
/// and lists the dataset instead.
pub fn gui(a: GuiArgs) -> Result<()> {
    let GuiArgs {
        path,
        annotations,
        time_window,
        classes,
        support,
        detections,
    } = a;
    let dataset = support_graph::open_dataset_with_support(&path, support.as_deref())
        .with_context(|| format!("opening {}", path.display()))?;
    let detections = match detections {
        Some(p) => {
            let file = support_graph::regions::detections::DetectionFile::read(&p, None)
                .with_context(|| format!("reading {}", p.display()))?;
            Some((p, file))
        }
        None => None,
    };
    #[cfg(feature = "gui")]
    {
        let models = support_graph::support::Models::shipped().map_err(|e| e.to_string());
        let dir = annotations.unwrap_or_else(|| default_annotation_dir(&path));
        if let Some(target) = support_graph::util::fill_folder(&dir) {
            errln!(
                "note: the annotation folder {} is a link to {}: saving there",
                dir.display(),
                target.display()
            );
        }
        let folder = support_graph::annotate::store::AnnotationFolder::new(dir);
        if let Err(e) = app::run(dataset, models, folder, time_window, classes, detections) {
            errln!("support-graph: could not open a window ({e}); listing the dataset instead");
            super::default_action()?;
        }
        Ok(())
    }
    #[cfg(not(feature = "gui"))]
    {
        drop((dataset, annotations, time_window, classes, detections));
        errln!("support-graph: built without the `gui` feature; listing the dataset instead");
        super::default_action()?;
        Ok(())
    }
}

/// The default annotation folder: `DATASET-annotations` beside a dataset on disk, or
/// `support-graph-annotations` in the working folder for generated datasets.
#[cfg(feature = "gui")]
fn default_annotation_dir(path: &Path) -> PathBuf {
    if path.exists()
        && let Some(name) = path.file_name()
    {
        let mut n = name.to_os_string();
        n.push("-annotations");
        return path.with_file_name(n);
    }
    PathBuf::from("support-graph-annotations")
}

/// `support-graph render`.
#[cfg(feature = "gui")]
pub fn render(a: &RenderArgs) -> Result<()> {
    let (path, frame, out): (&Path, usize, &Path) = (&a.path, a.frame, &a.out);
    let parse = || -> Option<[f32; 2]> {
        let (w, h) = a.size.split_once('x')?;
        Some([w.trim().parse().ok()?, h.trim().parse().ok()?])
    };
    let size = parse()
        .filter(|s| s[0] >= 100.0 && s[1] >= 100.0 && s[0] <= 8192.0 && s[1] <= 8192.0)
        .with_context(|| {
            format!(
                "--size {:?}: expected WIDTHxHEIGHT, 100 to 8192 each",
                a.size
            )
        })?;
    let dataset =
        support_graph::open_dataset(path).with_context(|| format!("opening {}", path.display()))?;
    // Check the output before the work: its format, and that it is not an input.
    support_graph::util::output::ImageKind::of(out)?;
    let mut inputs = support_graph::util::output::Inputs::new();
    inputs.add_dataset(path, dataset.sources());
    inputs.check(out)?;
    let models = support_graph::support::Models::shipped().map_err(|e| e.to_string());
    let options = app::render::RenderOptions {
        compare: a.compare,
        point_cloud: a.point_cloud,
        edit: a.edit,
        layout: a.layout,
        select: a.select,
        focus: a.focus,
        confidence: a.confidence,
        models_window: a.models_window,
        new_models: a.new_models.clone(),
    };
    let stats = app::render::render(dataset, models, frame, a.view, size, &options, out)
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("rendering frame {frame} of {}", path.display()))?;
    outln!(
        "wrote {} ({}x{}): frame loaded in {:.0} ms; one UI frame {:.1} ms (median of {}: UI {:.1} ms, render and read-back {:.1} ms, software or GPU renderer as wgpu chose){}",
        out.display(),
        size[0],
        size[1],
        stats.load_ms,
        stats.frame_ms,
        stats.frames,
        stats.ui_ms,
        stats.draw_ms,
        if stats.points > 0 {
            format!(", {} points", stats.points)
        } else {
            String::new()
        }
    );
    if let Some(e) = stats.edit {
        outln!(
            "edit on {} regions: shown {:.1} ms after the command; inference again shown {:.1} ms after its command ({:.1} ms of it on the worker)",
            e.regions,
            e.edit_shown_ms,
            e.reinference_shown_ms,
            e.reinference_ms
        );
    }
    Ok(())
}
