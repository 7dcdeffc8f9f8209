//! The `support-graph` command line: a thin layer over the library (and, later, the GUI).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

#[cfg(feature = "gui")]
mod app;
mod cli;

/// Support relations and semantic scene graphs from RGB-D images of indoor rooms.
///
/// With no subcommand, opens the viewer on the built-in sample.
#[derive(Parser, Debug)]
#[command(name = "support-graph", version, about, long_about = None)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    /// The longest frame side (pixels) readers accept; larger declared sizes are refused
    /// before their pixels are read.
    #[arg(long, global = true, default_value_t = support_graph::frame::DEFAULT_MAX_FRAME_SIDE)]
    max_frame_side: u32,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print what a dataset holds: frames, sizes, classes present, scene types, missing depth.
    ///
    /// PATH is a NYUv2 labeled .mat file, the NYUv2 sample folder, a folder of frame folders or
    /// one frame folder. Any other .mat file has its variables listed.
    ///
    /// Example: support-graph info ../shared/nyuv2
    Info {
        /// The dataset or .mat file.
        path: PathBuf,
        /// Only these frames (0-based positions, comma-separated); all by default.
        #[arg(long, value_delimiter = ',')]
        frames: Vec<usize>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Rebuild the files shipped in assets/.
    ///
    /// Example: support-graph assets classes --nyu ../shared/nyuv2 --out assets/classes.json
    Assets {
        #[command(subcommand)]
        what: cli::assets::AssetsCommand,
    },
    /// Generate synthetic RGB-D rooms with full ground truth, in the folder format.
    ///
    /// Each frame folder gets rgb.png, depth.png, labels.png, instances.png, frame.json and
    /// truth.json (support triples, camera, 3D boxes, colours). The same seed gives the same
    /// bytes.
    ///
    /// Example: support-graph generate --count 3 --seed 1 out/
    Generate {
        /// Output folder (one sub-folder per frame).
        out: PathBuf,
        #[arg(long, default_value_t = 10)]
        count: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Only rooms of this scene type (bedroom, kitchen, living_room, bathroom, dining_room,
        /// office, home_office, classroom, bookstore, other).
        #[arg(long)]
        scene_type: Option<String>,
        /// Scales the number of objects (1 = NYUv2-like).
        #[arg(long, default_value_t = 1.0)]
        clutter: f64,
        /// Scales the depth noise (1 = Kinect v1).
        #[arg(long, default_value_t = 1.0)]
        noise: f64,
        /// Probability of each of two foreground objects in front of the camera.
        #[arg(long, default_value_t = 0.3)]
        occlusion: f64,
        /// Index of the first frame (to extend a set, or to split one across machines).
        #[arg(long, default_value_t = 0)]
        first: usize,
    },
    /// Write a frame's RGB, colour-mapped depth and labels as PNGs (for looking at a frame).
    ///
    /// Example: support-graph snapshot builtin --frame 0 --out screenshots/
    Snapshot {
        path: PathBuf,
        #[arg(long, default_value_t = 0)]
        frame: usize,
        #[arg(long)]
        out: PathBuf,
    },
    /// Align a frame to its room: up and wall directions, rotation, floor and camera height.
    ///
    /// Example: support-graph align ../shared/nyuv2 --frame 0
    Align {
        path: PathBuf,
        #[arg(long, default_value_t = 0)]
        frame: usize,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Measure the alignment's accuracy on generated rooms (known camera): up error, wall
    /// rotation error (modulo 90 degrees), camera height error, and the time of each step.
    ///
    /// Example: support-graph align-accuracy --count 200 --seed 1000
    AlignAccuracy {
        #[arg(long, default_value_t = 200)]
        count: usize,
        #[arg(long, default_value_t = 1000)]
        seed: u64,
        /// Drop the labels, so that normals and lines alone decide (no floor/wall cue).
        #[arg(long)]
        without_labels: bool,
    },
    /// Find a frame's regions (from its labels, from detections plus superpixels, or the
    /// automatic class-agnostic segmentation) and write an overlay PNG and a JSON summary.
    ///
    /// Without --detections, detection mode uses the simulated detector on the frame's ground
    /// truth (real detections come from an external detector, through a detection file).
    ///
    /// Example: support-graph regions builtin --frame 3 --source detections --out out/
    Regions {
        path: PathBuf,
        #[arg(long, default_value_t = 0)]
        frame: usize,
        #[arg(long, value_enum, default_value_t = cli::regions::Source::Labels)]
        source: cli::regions::Source,
        /// A detection file (support-graph/detections JSON) or COCO-style results.
        #[arg(long)]
        detections: Option<PathBuf>,
        /// For COCO results: the categories list naming their category ids.
        #[arg(long)]
        coco_categories: Option<PathBuf>,
        #[command(flatten)]
        sim: cli::regions::SimArgs,
        /// SLIC grid step (superpixel size) in pixels.
        #[arg(long, default_value_t = 12)]
        superpixel_step: usize,
        /// SLIC compactness (weight of distance against colour).
        #[arg(long, default_value_t = 5.0)]
        compactness: f64,
        #[arg(long)]
        out: PathBuf,
    },
    /// Measure regions on generated rooms against their true objects: objects with a region at
    /// IoU 0.5, mean IoU of each true object with its best region, and the time of
    /// superpixels plus segmentation.
    ///
    /// Example: support-graph regions-accuracy --count 100 --seed 2000 --source automatic
    RegionsAccuracy {
        #[arg(long, default_value_t = 100)]
        count: usize,
        #[arg(long, default_value_t = 2000)]
        seed: u64,
        /// detections (the simulated detector) or automatic (the class-agnostic segmentation).
        #[arg(long, value_enum, default_value_t = cli::regions::Source::Detections)]
        source: cli::regions::Source,
        #[command(flatten)]
        sim: cli::regions::SimArgs,
    },
    /// Compare predicted scene graphs with ground-truth ones (folders of *.graph.json).
    Eval(cli::eval::EvalArgs),
    /// The paper's Tables 2 and 3 and the time per stage on a dataset with support ground truth.
    Benchmark(cli::benchmark::BenchmarkArgs),
    /// One frame's scene graph: print its adjacency matrix, write JSON, DOT, CSV, VG JSON.
    Graph(cli::graph::GraphArgs),
    /// Every frame's scene graph in one bundle file.
    Export(cli::graph::ExportArgs),
    /// Open the viewer on a dataset (what `support-graph` with no arguments does on `builtin`).
    ///
    /// Annotations are saved to --annotations, by default a folder beside the dataset
    /// (`DATASET-annotations`; `support-graph-annotations` here for generated datasets).
    Gui {
        #[arg(default_value = "builtin")]
        path: PathBuf,
        /// The annotation folder (created on the first save).
        #[arg(long)]
        annotations: Option<PathBuf>,
        /// Time the window: frames while repainting, then an edit, its re-inference, and an
        /// edit with inference after every edit, each until shown; print the figures and close.
        #[arg(long)]
        time_window: bool,
        /// Label regions' classes inferred by the class classifier (the paper's protocol) or
        /// given from the labels (an oracle; classes the annotator sets are always held).
        #[arg(long, value_enum, default_value_t = support_graph::regions::ClassCondition::Inferred)]
        classes: support_graph::regions::ClassCondition,
        /// NYUv2: Silberman et al.'s support_labels.mat, the "ground truth" graph source
        /// (default: one beside the .mat file).
        #[arg(long)]
        support: Option<PathBuf>,
    },
    /// Render the viewer offscreen (wgpu; software Vulkan works) on one frame to a PNG.
    ///
    /// Example: support-graph render builtin --frame 3 --view all --out screenshots/viewer.png
    #[cfg(feature = "gui")]
    Render {
        path: PathBuf,
        #[arg(long, default_value_t = 0)]
        frame: usize,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, value_enum, default_value = "all")]
        view: app::render::RenderView,
        /// Window size, WIDTHxHEIGHT.
        #[arg(long, default_value = "1400x820")]
        size: String,
        /// Compare mode: the inferred graph over the ground truth.
        #[arg(long)]
        compare: bool,
        /// In the whole-window view, the point cloud in place of the image.
        #[arg(long)]
        point_cloud: bool,
        /// After the picture, time an edit and its re-inference through the UI (a supporter
        /// set by hand, then inference again with it held), each until its frame is rendered.
        #[arg(long)]
        edit: bool,
    },
    /// Time an annotator's wait: one edit shown, then inference again with the edit held.
    ///
    /// Example: support-graph edit-bench synth:5000:40
    EditBench(cli::annotate::EditBenchArgs),
    /// Infer supporters, support types and classes of every region (the paper's energy).
    Infer(cli::infer::InferArgs),
    /// Search the energy's weights on validation frames and write the chosen configuration.
    Tune(cli::infer::TuneArgs),
    /// Train a learned part on annotated frames (held-out split: every fifth frame).
    Train(cli::train::TrainArgs),
    /// Load one frame and report the time it took and the peak memory of this process.
    ///
    /// Used by the loading benchmark; handy for checking a large file too.
    ///
    /// Example: support-graph load nyu_depth_v2_labeled.mat --frame 0
    Load {
        path: PathBuf,
        #[arg(long, default_value_t = 0)]
        frame: usize,
    },
}

fn main() -> Result<()> {
    let args = Args::parse();
    support_graph::frame::set_max_frame_side(args.max_frame_side);
    match args.command {
        None => gui(
            std::path::Path::new("builtin"),
            None,
            None,
            false,
            support_graph::regions::ClassCondition::default(),
        ),
        Some(Command::Gui {
            path,
            annotations,
            time_window,
            classes,
            support,
        }) => gui(&path, support.as_deref(), annotations, time_window, classes),
        #[cfg(feature = "gui")]
        Some(Command::Render {
            path,
            frame,
            out,
            view,
            size,
            compare,
            point_cloud,
            edit,
        }) => render(
            &path,
            frame,
            &out,
            view,
            &size,
            [compare, point_cloud, edit],
        ),
        Some(Command::Info { path, frames, json }) => cli::info::run(&path, &frames, json)
            .with_context(|| format!("support-graph info {}", path.display())),
        Some(Command::Assets { what }) => cli::assets::run(what),
        Some(Command::Eval(a)) => cli::eval::eval(&a),
        Some(Command::Benchmark(a)) => cli::benchmark::benchmark(&a),
        Some(Command::Graph(a)) => cli::graph::run(&a),
        Some(Command::Export(a)) => cli::graph::export(&a),
        Some(Command::Infer(a)) => cli::infer::run(&a),
        Some(Command::EditBench(a)) => cli::annotate::run(&a),
        Some(Command::Tune(a)) => cli::infer::tune(&a),
        Some(Command::Train(a)) => cli::train::run(&a),
        Some(Command::Load { path, frame }) => cli::info::load_stats(&path, frame),
        Some(Command::Generate {
            out,
            count,
            seed,
            scene_type,
            clutter,
            noise,
            occlusion,
            first,
        }) => cli::generate::run(&cli::generate::GenerateArgs {
            out,
            count,
            seed,
            scene_type,
            clutter,
            noise,
            occlusion,
            first,
        }),
        Some(Command::Snapshot { path, frame, out }) => cli::snapshot::run(&path, frame, &out),
        Some(Command::Align { path, frame, json }) => cli::align::run(&path, frame, json),
        Some(Command::Regions {
            path,
            frame,
            source,
            detections,
            coco_categories,
            sim,
            superpixel_step,
            compactness,
            out,
        }) => cli::regions::run(&cli::regions::RegionsArgs {
            path,
            frame,
            source,
            detections,
            coco_categories,
            sim,
            superpixel_step,
            compactness,
            out,
        }),
        Some(Command::RegionsAccuracy {
            count,
            seed,
            source,
            sim,
        }) => cli::regions::accuracy(count, seed, source, &sim),
        Some(Command::AlignAccuracy {
            count,
            seed,
            without_labels,
        }) => cli::align::accuracy(count, seed, without_labels),
    }
}

/// Opens the viewer on a dataset; without the `gui` feature, or without a display, says so
/// and lists the dataset instead.
fn gui(
    path: &std::path::Path,
    support: Option<&std::path::Path>,
    annotations: Option<PathBuf>,
    time_window: bool,
    classes: support_graph::regions::ClassCondition,
) -> Result<()> {
    let dataset = support_graph::open_dataset_with_support(path, support)
        .with_context(|| format!("opening {}", path.display()))?;
    #[cfg(feature = "gui")]
    {
        let models = support_graph::support::Models::shipped().map_err(|e| e.to_string());
        let folder = support_graph::graph::store::AnnotationFolder::new(
            annotations.unwrap_or_else(|| default_annotation_dir(path)),
        );
        if let Err(e) = app::run(dataset, models, folder, time_window, classes) {
            eprintln!("support-graph: could not open a window ({e}); listing the dataset instead");
            cli::default_action();
        }
        Ok(())
    }
    #[cfg(not(feature = "gui"))]
    {
        drop((dataset, annotations, time_window, classes));
        eprintln!("support-graph: built without the `gui` feature; listing the dataset instead");
        cli::default_action();
        Ok(())
    }
}

/// The default annotation folder: `DATASET-annotations` beside a dataset on disk, or
/// `support-graph-annotations` in the working folder for generated datasets.
#[cfg(feature = "gui")]
fn default_annotation_dir(path: &std::path::Path) -> PathBuf {
    if path.exists()
        && let Some(name) = path.file_name()
    {
        let mut n = name.to_os_string();
        n.push("-annotations");
        return path.with_file_name(n);
    }
    PathBuf::from("support-graph-annotations")
}

#[cfg(feature = "gui")]
fn render(
    path: &std::path::Path,
    frame: usize,
    out: &std::path::Path,
    view: app::render::RenderView,
    size: &str,
    [compare, point_cloud, edit]: [bool; 3],
) -> Result<()> {
    let parse = || -> Option<[f32; 2]> {
        let (w, h) = size.split_once('x')?;
        Some([w.trim().parse().ok()?, h.trim().parse().ok()?])
    };
    let size = parse()
        .filter(|s| s[0] >= 100.0 && s[1] >= 100.0 && s[0] <= 8192.0 && s[1] <= 8192.0)
        .with_context(|| format!("--size {size:?}: expected WIDTHxHEIGHT, 100 to 8192 each"))?;
    let dataset =
        support_graph::open_dataset(path).with_context(|| format!("opening {}", path.display()))?;
    // Check the output before the work: its format, and that it is not an input.
    support_graph::util::output::ImageKind::of(out)?;
    let mut inputs = support_graph::util::output::Inputs::new();
    inputs.add_dataset(path, dataset.as_ref());
    inputs.check(out)?;
    let models = support_graph::support::Models::shipped().map_err(|e| e.to_string());
    let stats = app::render::render(
        dataset,
        models,
        frame,
        view,
        size,
        compare,
        point_cloud,
        edit,
        out,
    )
    .map_err(anyhow::Error::msg)
    .with_context(|| format!("rendering frame {frame} of {}", path.display()))?;
    println!(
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
        println!(
            "edit on {} regions: shown {:.1} ms after the command; inference again shown {:.1} ms after its command ({:.1} ms of it on the worker)",
            e.regions, e.edit_shown_ms, e.reinference_shown_ms, e.reinference_ms
        );
    }
    Ok(())
}
