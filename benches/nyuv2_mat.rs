//! Loading one frame from NYUv2-layout v7.3 files of 2 and of 50 frames (640x480): the time
//! (criterion) and the peak memory of a process that opens the file and loads one frame
//! (`support-graph load`). Reading only the asked frame keeps both flat in the file's size.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "../tests/common/nyu_writer.rs"]
mod nyu_writer;

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use support_graph::frame::classes::ClassList;
use support_graph::frame::open_dataset;

const W: usize = 640;
const H: usize = 480;

fn write_file(path: &Path, count: usize) {
    let names: Vec<String> = ClassList::builtin()
        .nyu894
        .iter()
        .map(|c| c.name.clone())
        .collect();
    let frames: Vec<_> = (0..count)
        .map(|k| nyu_writer::make_frame(k, W, H, names.len()))
        .collect();
    nyu_writer::write_nyu_layout(path, &frames, W, H, &names);
}

fn peak_memory(path: &Path, frame: usize) -> (f64, f64) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_support-graph"))
        .args([
            "load",
            &path.display().to_string(),
            "--frame",
            &frame.to_string(),
        ])
        .output()
        .expect("run support-graph load");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    (
        v["peak_rss_kib"].as_f64().unwrap_or(0.0) / 1024.0,
        v["open_and_load_ms"].as_f64().unwrap_or(0.0),
    )
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let small = dir.path().join("nyu2.mat");
    let large = dir.path().join("nyu50.mat");
    write_file(&small, 2);
    write_file(&large, 50);
    let mb = |p: &Path| std::fs::metadata(p).map_or(0.0, |m| m.len() as f64 / 1e6);
    println!(
        "files: 2 frames {:.1} MB, 50 frames {:.1} MB",
        mb(&small),
        mb(&large)
    );
    let (mem_small, t_small) = peak_memory(&small, 1);
    let (mem_large, t_large) = peak_memory(&large, 37);
    println!(
        "peak memory of `support-graph load`: 2 frames {mem_small:.1} MiB, 50 frames \
         {mem_large:.1} MiB, ratio {:.2}; cold open+load {t_small:.1} ms vs {t_large:.1} ms",
        mem_large / mem_small
    );

    let mut group = c.benchmark_group("nyuv2_mat_load_frame");
    let ds_small = open_dataset(&small).expect("open");
    let ds_large = open_dataset(&large).expect("open");
    group.bench_function("2_frames/frame_1", |b| {
        b.iter(|| ds_small.load(1).expect("load"));
    });
    group.bench_function("50_frames/frame_37", |b| {
        b.iter(|| ds_large.load(37).expect("load"));
    });
    group.bench_function("50_frames/open_and_load_frame_37", |b| {
        b.iter(|| open_dataset(&large).expect("open").load(37).expect("load"));
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
