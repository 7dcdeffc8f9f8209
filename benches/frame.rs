//! The whole pipeline on one 640x480 frame, one core (issue 21's per-frame figure in one
//! command): `frame_label_regions` is geometry (with the labels as the floor/wall cue), label
//! regions, features and support problem, LP and graph; `frame_detection_regions` takes the
//! simulated detector's boxes as given and runs superpixels, the detections' floor/wall cue,
//! geometry, detection regions, inference and graph. Both on a generated room and, where
//! `../shared` holds them, on the real NYUv2 frames 433 and 464. The `steps` groups break the
//! frame into its stages, so that where the time goes is one command too.
//!
//! Run with `taskset -c 0 cargo bench --bench frame` for one-core figures. The times are the
//! benchmark thread's CPU time (`/proc/thread-self/schedstat`, nanoseconds on the CPU), not
//! wall time: on a machine shared with other work a frame's wall time counts the waits for
//! the core too, while its CPU time stays put (the pipeline runs on one thread). Where the
//! file cannot be read (not Linux), wall time stands in.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use support_graph::frame::Frame;
use support_graph::geometry::{AlignConfig, SurfaceCue, analyse, lines, normals};
use support_graph::graph::build::{GraphConfig, from_inference};
use support_graph::regions::detections::{
    DetectionConfig, FrameDetections, detection_masks, regions_from_masks, surface_cue_of,
};
use support_graph::regions::simulate::SimulatedDetector;
use support_graph::regions::slic::{SlicConfig, slic};
use support_graph::regions::{ClassCondition, FrameGeometry, RegionConfig};
use support_graph::support::{InferenceInput, Method, Models, SupportConfig, infer};
use support_graph::synth::{self, SynthConfig};

/// Nanoseconds this thread has run on a CPU, or since the first call where the kernel does
/// not tell.
fn thread_cpu_ns() -> u64 {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|t| t.split_whitespace().next()?.parse().ok())
        .unwrap_or_else(|| {
            START
                .get_or_init(std::time::Instant::now)
                .elapsed()
                .as_nanos() as u64
        })
}

/// Criterion measurement of the thread's CPU time.
struct CpuTime;

impl Measurement for CpuTime {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, i: u64) -> u64 {
        thread_cpu_ns().saturating_sub(i)
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &Nanoseconds
    }
}

/// Formats nanoseconds as criterion's wall-time formatter does.
struct Nanoseconds;

impl ValueFormatter for Nanoseconds {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (factor, unit) = if typical < 1e3 {
            (1.0, "ns")
        } else if typical < 1e6 {
            (1e-3, "µs")
        } else if typical < 1e9 {
            (1e-6, "ms")
        } else {
            (1e-9, "s")
        };
        for v in values.iter_mut() {
            *v *= factor;
        }
        unit
    }
    fn scale_throughputs(&self, _: f64, _: &Throughput, values: &mut [f64]) -> &'static str {
        self.scale_values(1.0, values)
    }
    fn scale_for_machines(&self, _: &mut [f64]) -> &'static str {
        "ns"
    }
}

/// Label mode: everything from depth and labels to the graph.
fn label_frame(frame: &Frame, models: &Models) -> usize {
    let cue = SurfaceCue::from_labels(frame);
    let analysis = analyse(frame, cue.as_ref(), &AlignConfig::default());
    let geo = FrameGeometry {
        cloud: &analysis.cloud,
        normals: &analysis.normals,
        alignment: &analysis.alignment,
    };
    let regions = support_graph::regions::from_labels(frame, &geo, &RegionConfig::default());
    let inf = infer(
        &InferenceInput {
            scene: None,
            classes: ClassCondition::Inferred,
            frame,
            analysis: &analysis,
            regions: &regions,
        },
        models,
        &SupportConfig::default(),
        Method::Full,
    );
    let g = from_inference(frame, &analysis, &regions, &inf, &GraphConfig::default());
    g.vertices.len()
}

/// Detection mode: the boxes given, everything else ours.
fn detection_frame(frame: &Frame, dets: &FrameDetections, models: &Models) -> usize {
    let dcfg = DetectionConfig::default();
    let sp = slic(&frame.rgb, &frame.depth, &SlicConfig::default());
    let masks = detection_masks(frame, dets, &sp, &dcfg);
    let cue = surface_cue_of(frame, &masks);
    let analysis = analyse(frame, Some(&cue), &AlignConfig::default());
    let geo = FrameGeometry {
        cloud: &analysis.cloud,
        normals: &analysis.normals,
        alignment: &analysis.alignment,
    };
    let (regions, _) = regions_from_masks(frame, &geo, masks, &dcfg, &RegionConfig::default());
    let inf = infer(
        &InferenceInput {
            scene: None,
            classes: ClassCondition::Inferred,
            frame,
            analysis: &analysis,
            regions: &regions,
        },
        models,
        &SupportConfig::default(),
        Method::Full,
    );
    let g = from_inference(frame, &analysis, &regions, &inf, &GraphConfig::default());
    g.vertices.len()
}

/// The frames measured: a generated room and the real ones that `../shared` holds.
fn frames() -> Vec<(String, Frame)> {
    let mut out = vec![(
        "generated".to_owned(),
        synth::generate(1, 3, &SynthConfig::default()).frame,
    )];
    let shared = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/nyuv2");
    if shared.join("README.md").is_file() {
        let ds = support_graph::open_dataset(&shared).unwrap();
        for (index, nyu) in [(0, 433), (1, 464)] {
            out.push((format!("nyu{nyu}"), ds.load(index).unwrap()));
        }
    } else {
        eprintln!("frame bench: no ../shared/nyuv2, so the real frames are left out");
    }
    out
}

fn bench(c: &mut Criterion<CpuTime>) {
    let models = Models::shipped().unwrap();
    let detector = SimulatedDetector::default();
    let acfg = AlignConfig::default();
    for (name, frame) in frames() {
        let dets = detector.detect(&frame);
        let mut g = c.benchmark_group(format!("frame_{name}"));
        g.bench_function("frame_label_regions", |b| {
            b.iter(|| label_frame(&frame, &models));
        });
        g.bench_function("frame_detection_regions", |b| {
            b.iter(|| detection_frame(&frame, &dets, &models));
        });
        g.finish();

        // The stages, each on the previous stages' outputs.
        let cue = SurfaceCue::from_labels(&frame);
        let analysis = analyse(&frame, cue.as_ref(), &acfg);
        let geo = FrameGeometry {
            cloud: &analysis.cloud,
            normals: &analysis.normals,
            alignment: &analysis.alignment,
        };
        let regions = support_graph::regions::from_labels(&frame, &geo, &RegionConfig::default());
        let dcfg = DetectionConfig::default();
        let sp = slic(&frame.rgb, &frame.depth, &SlicConfig::default());
        let mut g = c.benchmark_group(format!("steps_{name}"));
        g.bench_function("point_cloud", |b| {
            b.iter(|| {
                support_graph::geometry::PointCloud::from_depth(&frame.depth, &frame.intrinsics)
            });
        });
        g.bench_function("normals", |b| {
            b.iter(|| normals::estimate(&analysis.cloud, acfg.normal_radius, acfg.edge_threshold));
        });
        g.bench_function("lines", |b| {
            b.iter(|| lines::detect(&frame.rgb, &analysis.cloud, &acfg.lines));
        });
        let segments = lines::detect(&frame.rgb, &analysis.cloud, &acfg.lines);
        g.bench_function("directions_and_floor", |b| {
            b.iter(|| {
                support_graph::geometry::align::align(
                    "bench",
                    &analysis.cloud,
                    &analysis.normals,
                    &segments,
                    cue.as_ref(),
                    &acfg,
                )
                .unwrap()
            });
        });
        g.bench_function("geometry", |b| {
            b.iter(|| analyse(&frame, cue.as_ref(), &acfg));
        });
        g.bench_function("label_regions", |b| {
            b.iter(|| support_graph::regions::from_labels(&frame, &geo, &RegionConfig::default()));
        });
        g.bench_function("inference", |b| {
            b.iter(|| {
                infer(
                    &InferenceInput {
                        scene: None,
                        classes: ClassCondition::Inferred,
                        frame: &frame,
                        analysis: &analysis,
                        regions: &regions,
                    },
                    &models,
                    &SupportConfig::default(),
                    Method::Full,
                )
            });
        });
        let inf = infer(
            &InferenceInput {
                scene: None,
                classes: ClassCondition::Inferred,
                frame: &frame,
                analysis: &analysis,
                regions: &regions,
            },
            &models,
            &SupportConfig::default(),
            Method::Full,
        );
        g.bench_function("graph", |b| {
            b.iter(|| from_inference(&frame, &analysis, &regions, &inf, &GraphConfig::default()));
        });
        g.bench_function("slic", |b| {
            b.iter(|| slic(&frame.rgb, &frame.depth, &SlicConfig::default()));
        });
        // The detections cleaned, suppressed and segmented, then the cue; the regions from
        // those masks (a copy of them each time, as the pipeline hands its own over).
        g.bench_function("detection_cue", |b| {
            b.iter(|| surface_cue_of(&frame, &detection_masks(&frame, &dets, &sp, &dcfg)));
        });
        let masks = detection_masks(&frame, &dets, &sp, &dcfg);
        g.bench_function("detection_regions", |b| {
            b.iter(|| {
                regions_from_masks(&frame, &geo, masks.clone(), &dcfg, &RegionConfig::default())
            });
        });
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(CpuTime).sample_size(10).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
