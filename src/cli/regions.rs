//! `support-graph regions` and `support-graph regions-accuracy`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use support_graph::frame::Frame;
use support_graph::frame::classes::ClassList;
use support_graph::frame::colour;
use support_graph::geometry::{AlignConfig, Alignment, Normals, PointCloud, SurfaceCue, analyse};
use support_graph::pipeline::{self, PreparedFrame, RegionChoice};
use support_graph::regions::detections::{DetectionConfig, DetectionFile, regions_from_detections};
use support_graph::regions::segment::{SegmentConfig, automatic_regions};
use support_graph::regions::simulate::{PRESETS, SimulatedDetector};
use support_graph::regions::slic::{SlicConfig, slic};
use support_graph::regions::{FrameGeometry, Region, RegionConfig, from_labels};
use support_graph::synth::{self, SynthConfig};
use support_graph::util::names::file_stem;
use support_graph::util::output::Inputs;

pub use super::common::Source;
use super::common::load_models;

/// The simulated detector: a named setting, and any knob overridden.
#[derive(clap::Args, Debug, Clone)]
pub struct SimArgs {
    /// Simulated detector setting: default (after Gupta et al. 2014's RGB-D R-CNN), good, poor.
    #[arg(long, default_value = "default", value_parser = clap::builder::PossibleValuesParser::new(PRESETS))]
    pub detector: String,
    /// Simulated detector: box jitter (share of the box size), overriding the setting's.
    #[arg(long)]
    pub jitter: Option<f64>,
    /// Simulated detector: confusion rate for a class of quality 0 (times 1 - quality).
    #[arg(long)]
    pub confusion: Option<f64>,
    /// Simulated detector: multiplies every class's recall.
    #[arg(long)]
    pub recall_scale: Option<f64>,
    /// Simulated detector: expected false positives per frame (on clutter).
    #[arg(long)]
    pub false_positives: Option<f64>,
    /// Simulated detector: box the floor, walls and ceiling too (object detectors do not).
    #[arg(long)]
    pub box_structure: bool,
    /// Simulated detector: seed.
    #[arg(long, default_value_t = 1)]
    pub detector_seed: u64,
}

impl SimArgs {
    /// The detector, each knob given checked: a share, a rate or a count, finite and not
    /// negative (the confusion a probability).
    pub fn detector(&self) -> Result<SimulatedDetector> {
        for (flag, v, most) in [
            ("--jitter", self.jitter, f64::INFINITY),
            ("--confusion", self.confusion, 1.0),
            ("--recall-scale", self.recall_scale, f64::INFINITY),
            ("--false-positives", self.false_positives, f64::INFINITY),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && (0.0..=most).contains(&v))
            {
                bail!("{flag} {v}: must be a finite number from 0 to {most}");
            }
        }
        let d = SimulatedDetector::preset(&self.detector).unwrap_or_default();
        Ok(SimulatedDetector {
            seed: self.detector_seed,
            jitter: self.jitter.unwrap_or(d.jitter),
            confusion: self.confusion.unwrap_or(d.confusion),
            recall_scale: self.recall_scale.unwrap_or(d.recall_scale),
            false_positives: self.false_positives.unwrap_or(d.false_positives),
            box_structure: self.box_structure || d.box_structure,
            ..d
        })
    }
}

/// Find a frame's regions (from its labels, from detections plus superpixels, or the
/// automatic class-agnostic segmentation) and write an overlay PNG and a JSON summary.
///
/// Without --detections, detection mode uses the simulated detector on the frame's ground
/// truth (real detections come from an external detector, through a detection file).
///
/// Example: support-graph regions builtin --frame 3 --source detections --out out/
#[derive(clap::Args, Debug)]
pub struct RegionsArgs {
    pub path: PathBuf,
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    #[arg(long, value_enum, default_value_t = Source::Labels)]
    pub source: Source,
    /// A detection file (support-graph/detections JSON) or COCO-style results.
    #[arg(long)]
    pub detections: Option<PathBuf>,
    /// For COCO results: the categories list naming their category ids.
    #[arg(long)]
    pub coco_categories: Option<PathBuf>,
    #[command(flatten)]
    pub sim: SimArgs,
    /// SLIC grid step (superpixel size) in pixels, 2 to 4096.
    #[arg(long, default_value_t = 12)]
    pub superpixel_step: usize,
    /// SLIC compactness (weight of distance against colour).
    #[arg(long, default_value_t = 5.0)]
    pub compactness: f64,
    #[arg(long)]
    pub out: PathBuf,
}

/// Measure regions on generated rooms against their true objects: objects with a region at
/// IoU 0.5, mean IoU of each true object with its best region, and the time of superpixels
/// plus segmentation.
///
/// Example: support-graph regions-accuracy --count 100 --seed 2000 --source automatic
#[derive(clap::Args, Debug)]
pub struct RegionsAccuracyArgs {
    #[arg(long, default_value_t = 100)]
    pub count: usize,
    #[arg(long, default_value_t = 2000)]
    pub seed: u64,
    /// detections (the simulated detector) or automatic (the class-agnostic segmentation).
    #[arg(long, value_enum, default_value_t = Source::Detections)]
    pub source: Source,
    #[command(flatten)]
    pub sim: SimArgs,
}

/// `support-graph regions-accuracy`.
pub fn regions_accuracy(a: &RegionsAccuracyArgs) -> Result<()> {
    accuracy(a.count, a.seed, a.source, &a.sim)
}

/// The geometry of a frame; a frame that cannot be aligned gets the camera's axes, with the
/// reason among the warnings.
pub fn geometry(frame: &Frame, cue: Option<&SurfaceCue>) -> (PointCloud, Normals, Alignment) {
    let a = analyse(frame, cue, &AlignConfig::default());
    (a.cloud, a.normals, a.alignment)
}

fn overlay(frame: &Frame, regions: &[Region]) -> image::RgbImage {
    let mut img = frame.rgb.clone();
    let w = frame.width() as usize;
    let mut owner = vec![usize::MAX; w * frame.height() as usize];
    for r in regions {
        for &p in &r.pixels {
            owner[p as usize] = r.id;
        }
    }
    for (p, px) in img.pixels_mut().enumerate() {
        let o = owner[p];
        let Some(r) = regions.get(o) else {
            px.0 = [px.0[0] / 3, px.0[1] / 3, px.0[2] / 3];
            continue;
        };
        let c = colour::class_colour(r.class);
        let (x, y) = (p % w, p / w);
        let edge = [(1_i64, 0_i64), (-1, 0), (0, 1), (0, -1)]
            .iter()
            .any(|(dx, dy)| {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                nx < 0
                    || ny < 0
                    || nx >= w as i64
                    || ny >= frame.height() as i64
                    || owner[ny as usize * w + nx as usize] != o
            });
        px.0 = if edge {
            [255, 255, 255]
        } else {
            [
                u8::midpoint(px.0[0], c[0]),
                u8::midpoint(px.0[1], c[1]),
                u8::midpoint(px.0[2], c[2]),
            ]
        };
    }
    // Boxes.
    for r in regions {
        let c = image::Rgb(colour::class_colour(r.class));
        let (x0, y0) = (r.bbox.x0 as u32, r.bbox.y0 as u32);
        let (x1, y1) = (
            (r.bbox.x1 as u32).saturating_sub(1),
            (r.bbox.y1 as u32).saturating_sub(1),
        );
        for x in x0..=x1 {
            img.put_pixel(x, y0, c);
            img.put_pixel(x, y1, c);
        }
        for y in y0..=y1 {
            img.put_pixel(x0, y, c);
            img.put_pixel(x1, y, c);
        }
    }
    img
}

/// The largest superpixel step `--superpixel-step` takes, pixels: past the largest frame side
/// readers accept by default, one superpixel holds the whole frame.
const MAX_SUPERPIXEL_STEP: usize = 4096;

pub fn run(args: &RegionsArgs) -> Result<()> {
    let dataset = support_graph::open_dataset(&args.path)?;
    let frame = dataset.load(args.frame)?;
    if !(2..=MAX_SUPERPIXEL_STEP).contains(&args.superpixel_step) {
        bail!(
            "--superpixel-step {}: from 2 to {MAX_SUPERPIXEL_STEP} pixels",
            args.superpixel_step
        );
    }
    if !(args.compactness.is_finite() && args.compactness > 0.0) {
        bail!(
            "--compactness {}: must be a positive number",
            args.compactness
        );
    }
    let superpixels = SlicConfig {
        step: args.superpixel_step,
        compactness: args.compactness,
        ..SlicConfig::default()
    };
    let choice = match args.source {
        Source::Labels => {
            if frame.labels.is_none() {
                bail!(
                    "{} has no labels; use --source detections",
                    frame.source.name
                );
            }
            RegionChoice::Labels
        }
        Source::Detections => {
            if let Some(p) = &args.detections {
                let file = DetectionFile::read(p, args.coco_categories.as_deref())?;
                let d = file.for_frame(p, &frame.source.name, args.frame)?;
                d.check_size(p, frame.width(), frame.height())?;
                RegionChoice::Detections {
                    detections: d.clone(),
                    superpixels,
                }
            } else {
                if frame.labels.is_none() {
                    bail!(
                        "{} has no ground truth for the simulated detector; pass --detections FILE",
                        frame.source.name
                    );
                }
                outln!("no --detections: using the simulated detector on the frame's ground truth");
                RegionChoice::Simulated {
                    detector: args.sim.detector()?,
                    superpixels,
                }
            }
        }
        // The frame's labels, if any, are not looked at: not for the alignment either.
        Source::Automatic => RegionChoice::Automatic(SegmentConfig {
            slic: superpixels,
            ..SegmentConfig::default()
        }),
    };
    // The frame through the pipeline's regions step, as `infer --regions` takes it.
    let mut f = PreparedFrame::prepare(args.frame, frame, None);
    let used = pipeline::use_regions(&mut f, choice)?;
    if args.source == Source::Automatic {
        let models = load_models(None)?;
        models
            .classes
            .name_regions(&f.frame, &f.analysis, &mut f.regions);
    }
    // The alignment's warnings, the segmentation's, then the depth's.
    let depth = f.frame.depth_warning();
    let mut warnings = f.analysis.alignment.warnings.clone();
    warnings.extend(
        used.warnings
            .into_iter()
            .filter(|w| Some(w) != depth.as_ref()),
    );
    warnings.extend(depth);
    for w in &warnings {
        errln!("warning: {w}");
    }
    let PreparedFrame { frame, regions, .. } = f;
    super::output_folder("--out", &args.out)?;
    let name = &frame.source.name;
    let stem = file_stem(name);
    let png = args.out.join(format!("{stem}-regions.png"));
    let json = args.out.join(format!("{stem}-regions.json"));
    let mut inputs = Inputs::new();
    inputs.add_dataset(&args.path, dataset.sources());
    inputs.add(args.detections.iter().chain(&args.coco_categories));
    inputs.check(&json)?;
    inputs.write_image(
        &png,
        &image::DynamicImage::ImageRgb8(overlay(&frame, &regions)),
    )?;
    let classes = ClassList::builtin();
    let summary = serde_json::json!({
        "frame": name,
        "source": format!("{:?}", args.source).to_lowercase(),
        "warnings": warnings,
        "regions": regions.iter().map(|r| serde_json::json!({
            "id": r.id,
            "origin": r.origin,
            "class": classes.working_name(r.class),
            "class_probability": r.class_probs.get(usize::from(r.class).saturating_sub(1)),
            "pixels": r.pixel_count,
            "bbox": [r.bbox.x0, r.bbox.y0, r.bbox.x1, r.bbox.y1],
            "bottom": r.bottom, "top": r.top, "min": r.min, "max": r.max,
            "horizontal_pixels": r.horizontal_pixels, "vertical_pixels": r.vertical_pixels,
            "floor_hull": r.floor_hull, "neighbours": r.neighbours, "touches_border": r.touches_border,
        })).collect::<Vec<_>>(),
    });
    inputs.write(&json, serde_json::to_string_pretty(&summary)?.as_bytes())?;
    outln!(
        "{} regions; wrote {} and {}",
        regions.len(),
        png.display(),
        json.display()
    );
    Ok(())
}

/// One frame's regions against its true objects.
struct FrameAccuracy {
    /// Per true object: whether it is floor, wall or ceiling, its best region IoU, and
    /// whether a detection box overlapped its box by IoU > 0.5 (detections only).
    objects: Vec<(bool, f64, bool)>,
    regions: usize,
    ms: f64,
}

/// Each true object's best pixel IoU with one of `regions`.
fn best_ious(truth: &[Region], regions: &[Region], pixels: usize) -> Vec<f64> {
    let mut owner = vec![u32::MAX; pixels];
    for (k, r) in regions.iter().enumerate() {
        for &p in &r.pixels {
            owner[p as usize] = k as u32;
        }
    }
    truth
        .iter()
        .map(|t| {
            let mut inter = std::collections::BTreeMap::<u32, usize>::new();
            for &p in &t.pixels {
                let o = owner[p as usize];
                if o != u32::MAX {
                    *inter.entry(o).or_insert(0) += 1;
                }
            }
            inter
                .iter()
                .map(|(&k, &i)| {
                    i as f64 / (t.pixels.len() + regions[k as usize].pixels.len() - i) as f64
                })
                .fold(0.0, f64::max)
        })
        .collect()
}

fn accuracy(count: usize, seed: u64, source: Source, sim: &SimArgs) -> Result<()> {
    if source == Source::Labels {
        bail!("regions-accuracy measures --source detections or --source automatic");
    }
    let bar = super::common::progress_bar(count, "finding regions");
    let detector = sim.detector()?;
    let classes = ClassList::builtin();
    let rcfg = RegionConfig::default();
    let frames = support_graph::util::parallel_map(count, 0, |k| {
        let f = synth::generate(seed, k, &SynthConfig::default()).frame;
        let (cloud, normals, alignment) = geometry(&f, SurfaceCue::from_labels(&f).as_ref());
        let geo = FrameGeometry {
            cloud: &cloud,
            normals: &normals,
            alignment: &alignment,
        };
        let truth = from_labels(&f, &geo, &rcfg);
        let mut boxes = Vec::new();
        let t;
        let regions = if source == Source::Automatic {
            // Without the labels, as on a frame that has none: the alignment too.
            let (cloud, normals, alignment) = geometry(&f, None);
            let geo = FrameGeometry {
                cloud: &cloud,
                normals: &normals,
                alignment: &alignment,
            };
            t = Instant::now();
            automatic_regions(&f, &geo, &SegmentConfig::default(), &rcfg)
        } else {
            let dets = detector.detect(&f);
            boxes = dets
                .detections
                .iter()
                .map(|d| support_graph::regions::Box2 {
                    x0: d.bbox[0],
                    y0: d.bbox[1],
                    x1: d.bbox[2],
                    y1: d.bbox[3],
                })
                .collect();
            t = Instant::now();
            let sp = slic(&f.rgb, &f.depth, &SlicConfig::default());
            regions_from_detections(&f, &geo, &dets, &sp, &DetectionConfig::default(), &rcfg).0
        };
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let ious = best_ious(&truth, &regions, (f.width() * f.height()) as usize);
        bar.inc(1);
        FrameAccuracy {
            objects: truth
                .iter()
                .zip(ious)
                .map(|(t, iou)| {
                    let structure = support_graph::regions::planes::Surface::of_class(
                        classes.working_name(t.class),
                    )
                    .is_some();
                    (structure, iou, boxes.iter().any(|b| b.iou(&t.bbox) > 0.5))
                })
                .collect(),
            regions: regions.len(),
            ms,
        }
    });
    bar.finish_and_clear();
    let all: Vec<(bool, f64, bool)> = frames.iter().flat_map(|f| f.objects.clone()).collect();
    if all.is_empty() {
        bail!("the generated frames hold no labelled object");
    }
    let what = match source {
        Source::Automatic => "automatic regions (class-agnostic segmentation, no labels)",
        _ => "detection-mode regions (simulated detector: oracle-derived)",
    };
    outln!("{what} on {count} generated frames (seed {seed}):");
    let line = |name: &str, sel: &dyn Fn(&(bool, f64, bool)) -> bool| {
        let v: Vec<f64> = all.iter().filter(|o| sel(o)).map(|o| o.1).collect();
        let found = v.iter().filter(|&&x| x >= 0.5).count();
        outln!(
            "  {name:<26} {:>6}, with a region at IoU >= 0.5: {found} ({:.1}%), mean best IoU {:.3}",
            v.len(),
            100.0 * found as f64 / v.len().max(1) as f64,
            v.iter().sum::<f64>() / v.len().max(1) as f64
        );
        Ok::<_, anyhow::Error>(())
    };
    line("objects", &|_| true)?;
    line("  floor, walls, ceiling", &|o| o.0)?;
    line("  other objects", &|o| !o.0)?;
    let regions: usize = frames.iter().map(|f| f.regions).sum();
    outln!(
        "  regions per frame {:.1} (true objects per frame {:.1})",
        regions as f64 / count.max(1) as f64,
        all.len() as f64 / count.max(1) as f64
    );
    if source == Source::Detections {
        let found: Vec<f64> = all.iter().filter(|o| o.2).map(|o| o.1).collect();
        outln!(
            "  found by the simulated detector ({} setting; a box at IoU > 0.5): {} ({:.1}%), \
             their mean best IoU {:.3}",
            sim.detector,
            found.len(),
            100.0 * found.len() as f64 / all.len() as f64,
            found.iter().sum::<f64>() / found.len().max(1) as f64
        );
    }
    let mut times: Vec<f64> = frames.iter().map(|f| f.ms).collect();
    times.sort_by(f64::total_cmp);
    outln!(
        "  superpixels + segmentation per frame: median {:.1} ms, p95 {:.1} ms ({} threads)",
        times[times.len() / 2],
        times[(times.len() - 1) * 95 / 100],
        std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
    );
    Ok(())
}
