//! Per-frame cost of the stages built so far, on generated 640x480 frames, one core:
//! generating a room, and the geometry steps (point cloud, normals, lines, alignment).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use support_graph::geometry::align::SurfaceCue;
use support_graph::geometry::{AlignConfig, PointCloud, align, align_frame, lines, normals};
use support_graph::synth::{self, SynthConfig};

fn bench(c: &mut Criterion) {
    let cfg = SynthConfig::default();
    let mut g = c.benchmark_group("synth");
    let mut k = 0;
    g.bench_function("generate_frame_640x480", |b| {
        b.iter(|| {
            k += 1;
            synth::generate(1, k % 50, &cfg)
        });
    });
    g.finish();

    let frame = synth::generate(1, 3, &cfg).frame;
    let acfg = AlignConfig::default();
    let cloud = PointCloud::from_depth(&frame.depth, &frame.intrinsics);
    let normals = normals::estimate(&cloud, acfg.normal_radius, acfg.edge_threshold);
    let segments = lines::detect(&frame.rgb, &cloud, &acfg.lines);
    let cue = SurfaceCue::from_labels(&frame);
    let mut g = c.benchmark_group("geometry");
    g.bench_function("point_cloud", |b| {
        b.iter(|| PointCloud::from_depth(&frame.depth, &frame.intrinsics));
    });
    g.bench_function("normals", |b| {
        b.iter(|| normals::estimate(&cloud, acfg.normal_radius, acfg.edge_threshold));
    });
    g.bench_function("lines", |b| {
        b.iter(|| lines::detect(&frame.rgb, &cloud, &acfg.lines));
    });
    g.bench_function("directions_and_floor", |b| {
        b.iter(|| align::align("bench", &cloud, &normals, &segments, cue.as_ref(), &acfg).unwrap());
    });
    g.bench_function("whole_alignment", |b| {
        b.iter(|| align_frame(&frame, &acfg).unwrap());
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
