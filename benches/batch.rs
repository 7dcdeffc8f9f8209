//! Batch throughput (issue 21's frames per second on every core): writes generated rooms as
//! a frame-folder dataset and as NYUv2's three files (the test fixture's writer, 640 x 480),
//! then runs the user's command, `support-graph infer PATH --threads T` (load, geometry, label
//! regions, inference with classes inferred, graph), on each with one thread and with one per
//! core, and prints its throughput lines: frames a second, milliseconds a frame and what
//! NYUv2's 1449 frames take at that rate. Then `support-graph benchmark --data FILE` on the
//! NYUv2-layout file (every frame loaded, then inferred by three methods under four region
//! conditions), the same two ways.
//!
//! `cargo bench --bench batch` (release). `BATCH_FRAMES` sets the number of rooms (default
//! 24); `BATCH_DIR` keeps the files in that folder (default: a temporary one). Wall time: run
//! it on an otherwise idle machine.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::path::Path;
use std::process::Command;

/// Runs the binary and returns its throughput line.
fn throughput(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_support-graph"))
        .args(args)
        .output()
        .expect("run support-graph");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "support-graph {}: {}\n{}",
        args.join(" "),
        stdout,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
        .lines()
        .find(|l| l.starts_with("throughput:"))
        .unwrap_or("no throughput line")
        .to_string()
}

fn main() {
    // Criterion's harness passes `--bench`; nothing here takes arguments.
    let count: usize = std::env::var("BATCH_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(24);
    let temporary = tempfile::tempdir().expect("tempdir");
    let dir =
        std::env::var_os("BATCH_DIR").map_or_else(|| temporary.path().to_path_buf(), Into::into);
    let started = std::time::Instant::now();
    let fixture = common::nyu_fixture::write_fixture(&dir, 21, count);
    println!(
        "{count} generated rooms (seed 21) written as folders and as NYUv2's files in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let path = |p: &Path| p.display().to_string();
    let (folder, labeled) = (path(&fixture.folder), path(&fixture.labeled));
    for (what, data) in [("frame folders", &folder), ("NYUv2-layout file", &labeled)] {
        for threads in [1, cores] {
            let t = threads.to_string();
            println!(
                "infer, {what}, {threads} thread(s): {}",
                throughput(&["infer", data, "--threads", &t])
            );
        }
    }
    let support = path(&fixture.support);
    for threads in [1, cores] {
        let t = threads.to_string();
        println!(
            "benchmark, NYUv2-layout file, {threads} thread(s): {}",
            throughput(&[
                "benchmark",
                "--data",
                &labeled,
                "--support",
                &support,
                "--threads",
                &t
            ])
        );
    }
}
