//! Hostile and careless input through the command line (issue 18): file names made from data
//! stay in their folder, outputs are atomic and never overwrite an input, declared sizes are
//! checked, special files are refused, frames without depth are flagged, and eval pairs
//! graphs by the frame each names.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The program under test: this build's, or `SUPPORT_GRAPH_BIN` (to check that the tests
/// fail on another build, such as one from before the fixes).
fn bin_path() -> String {
    std::env::var("SUPPORT_GRAPH_BIN")
        .unwrap_or_else(|_| env!("CARGO_BIN_EXE_support-graph").to_owned())
}

fn bin() -> Command {
    let mut c = Command::new(bin_path());
    c.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

/// Runs the command line, failing the test when it runs past `limit` (a hang).
fn run_within(args: &[&str], limit: Duration) -> Output {
    let mut child = bin().args(args).spawn().expect("spawn support-graph");
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("support-graph {args:?} ran past {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn run(args: &[&str]) -> Output {
    run_within(args, Duration::from_mins(5))
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(o.status.success(), "{args:?} failed: {}", text(&o));
    text(&o)
}

fn fails(args: &[&str]) -> String {
    let o = run(args);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{args:?} should fail with a message, not succeed or panic: {}",
        text(&o)
    );
    text(&o)
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// `count` generated frame folders under `dir/data`, in name order.
fn generated(dir: &Path, count: usize) -> (PathBuf, Vec<PathBuf>) {
    let data = dir.join("data");
    ok(&[
        "generate",
        "--count",
        &count.to_string(),
        "--seed",
        "5",
        s(&data),
    ]);
    let mut frames: Vec<PathBuf> = std::fs::read_dir(&data)
        .expect("read data")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.join("frame.json").is_file())
        .collect();
    frames.sort();
    assert_eq!(frames.len(), count);
    (data, frames)
}

/// Edits a frame folder's `frame.json`.
fn edit_meta(frame: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let p = frame.join("frame.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).expect("read")).expect("json");
    f(&mut v);
    std::fs::write(&p, serde_json::to_string_pretty(&v).expect("json")).expect("write");
}

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in rd {
        let p = e.expect("entry").path();
        if p.is_dir() {
            out.extend(files_under(&p));
        } else {
            out.push(p);
        }
    }
    out.sort();
    out
}

// 1 and 4: frame names that try to leave the output folder, and two frames of one name.
#[test]
fn frame_names_stay_in_the_output_folder_and_repeated_names_keep_both_results() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (data, frames) = generated(tmp.path(), 3);
    edit_meta(&frames[0], |v| v["source"]["name"] = "../../escaped".into());
    let abs = tmp.path().join("absolute");
    edit_meta(&frames[1], |v| v["source"]["name"] = s(&abs).into());
    edit_meta(&frames[2], |v| v["source"]["name"] = "../../escaped".into());
    let out = tmp.path().join("a/b/out");
    let truth = tmp.path().join("a/b/truth");
    let log = ok(&[
        "infer",
        s(&data),
        "--out",
        s(&out),
        "--truth-out",
        s(&truth),
    ]);
    assert!(log.contains("are both named"), "{log}");
    // Nothing was written outside the two output folders.
    let outside: Vec<PathBuf> = files_under(tmp.path())
        .into_iter()
        .filter(|p| !p.starts_with(&data) && !p.starts_with(&out) && !p.starts_with(&truth))
        .collect();
    assert!(outside.is_empty(), "written outside: {outside:?}");
    // Three frames, three graphs (the two alike-named ones apart), all plain names.
    let graphs: Vec<PathBuf> = files_under(&out)
        .into_iter()
        .filter(|p| s(p).ends_with(".graph.json"))
        .collect();
    assert_eq!(graphs.len(), 3, "{graphs:?}");
    for g in &graphs {
        let name = g.file_name().and_then(|n| n.to_str()).expect("name");
        assert!(
            !name.starts_with('.') && !name.contains(['/', '\\']),
            "{name}"
        );
        assert_eq!(g.parent(), Some(out.as_path()));
    }
    assert_eq!(files_under(&truth).len(), 3);
    // And eval tells the two frames of one name apart by their index.
    let report = ok(&["eval", "--pred", s(&out), "--gt", s(&truth)]);
    assert!(report.contains("3 frames compared, 0 skipped"), "{report}");
}

// 2: image outputs are written whole or not at all, in the format their name says.
#[cfg(unix)]
#[test]
fn image_outputs_are_atomic_and_checked_before_the_target_is_touched() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = tmp.path().join("snap");
    ok(&["snapshot", "builtin", "--frame", "0", "--out", s(&out)]);
    let png = out.join("synth-1-0000-rgb.png");
    let before = std::fs::read(&png).expect("png");
    assert!(before.len() > 4096);
    // A file-size limit of 2 KB kills the process mid-write: the old file stays whole.
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -f 2; exec '{}' snapshot builtin --frame 0 --out '{}'",
            bin_path(),
            s(&out)
        ))
        .output()
        .expect("sh");
    assert!(!o.status.success());
    assert_eq!(std::fs::read(&png).expect("png"), before);
    // An image output of an unknown format leaves the file alone.
    let tiff = tmp.path().join("plot.tiff");
    std::fs::write(&tiff, b"keep").expect("write");
    let ann = tmp.path().join("ann");
    let gt = tmp.path().join("gt");
    ok(&[
        "infer",
        "builtin",
        "--frames",
        "0",
        "--out",
        s(&ann),
        "--truth-out",
        s(&gt),
    ]);
    let plots = tmp.path().join("plots");
    ok(&[
        "eval",
        "--pred",
        s(&ann),
        "--gt",
        s(&gt),
        "--plots",
        s(&plots),
    ]);
    let p = plots.join("cheeger.png");
    let good = std::fs::read(&p).expect("plot");
    assert!(image::load_from_memory(&good).is_ok());
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -f 2; exec '{}' eval --pred '{}' --gt '{}' --plots '{}'",
            bin_path(),
            s(&ann),
            s(&gt),
            s(&plots)
        ))
        .output()
        .expect("sh");
    drop(o);
    let after = std::fs::read(&p).expect("plot");
    assert!(
        image::load_from_memory(&after).is_ok(),
        "a plot was left truncated"
    );
}

// 3: an output onto an input is refused and the input stays.
#[test]
fn outputs_onto_inputs_are_refused() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (data, frames) = generated(tmp.path(), 1);
    let meta = frames[0].join("frame.json");
    let before = std::fs::read(&meta).expect("meta");
    let msg = fails(&["graph", s(&frames[0]), "--out", s(&meta)]);
    assert!(msg.contains("is an input"), "{msg}");
    assert_eq!(std::fs::read(&meta).expect("meta"), before);
    let rgb = frames[0].join("rgb.png");
    let rgb_before = std::fs::read(&rgb).expect("rgb");
    let roundabout = data
        .join(".")
        .join(frames[0].file_name().expect("name"))
        .join("rgb.png");
    let msg = fails(&["render", s(&data), "--out", s(&roundabout)]);
    assert!(msg.contains("is an input"), "{msg}");
    assert_eq!(std::fs::read(&rgb).expect("rgb"), rgb_before);
    // eval --json onto a ground-truth graph.
    let pred = tmp.path().join("pred");
    let gt = tmp.path().join("gt");
    ok(&["infer", s(&data), "--out", s(&pred), "--truth-out", s(&gt)]);
    let gt_file = files_under(&gt).into_iter().next().expect("a gt graph");
    let gt_before = std::fs::read(&gt_file).expect("gt");
    let msg = fails(&[
        "eval",
        "--pred",
        s(&pred),
        "--gt",
        s(&gt),
        "--json",
        s(&gt_file),
    ]);
    assert!(msg.contains("is an input"), "{msg}");
    assert_eq!(std::fs::read(&gt_file).expect("gt"), gt_before);
}

/// Replaces every run of the little-endian u64s `from` in `bytes` by `to`.
fn patch_u64s(bytes: &mut [u8], from: &[u64], to: &[u64]) -> usize {
    let pat: Vec<u8> = from.iter().flat_map(|v| v.to_le_bytes()).collect();
    let rep: Vec<u8> = to.iter().flat_map(|v| v.to_le_bytes()).collect();
    let mut n = 0;
    let mut i = 0;
    while i + pat.len() <= bytes.len() {
        if bytes[i..i + pat.len()] == pat[..] {
            bytes[i..i + pat.len()].copy_from_slice(&rep);
            n += 1;
            i += pat.len();
        } else {
            i += 1;
        }
    }
    n
}

/// Recomputes the checksum of every HDF5 v2 object header ("OHDR" chunk 0) in `bytes`,
/// after a patch of the dimensions inside one.
fn fix_object_header_checksums(bytes: &mut [u8]) {
    let mut i = 0;
    while i + 8 < bytes.len() {
        if &bytes[i..i + 4] != b"OHDR" || bytes[i + 4] != 2 {
            i += 1;
            continue;
        }
        let flags = bytes[i + 5];
        let mut at = i + 6;
        if flags & 0x20 != 0 {
            at += 16;
        }
        if flags & 0x10 != 0 {
            at += 4;
        }
        let width = 1usize << (flags & 0x03);
        let mut size = 0usize;
        for k in 0..width {
            size |= usize::from(bytes[at + k]) << (8 * k);
        }
        let end = at + width + size;
        if end + 4 <= bytes.len() {
            let sum = hdf5_reader::checksum::jenkins_lookup3(&bytes[i..end]);
            bytes[end..end + 4].copy_from_slice(&sum.to_le_bytes());
        }
        i += 4;
    }
}

// 6: declared sizes are checked against limits and the file's size before allocating.
#[test]
fn declared_sizes_are_checked_before_anything_is_allocated() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (w, h) = (8, 6);
    let frames: Vec<_> = (0..2)
        .map(|k| common::nyu_writer::make_frame(k, w, h, 3))
        .collect();
    let names: Vec<String> = ["bed", "chair", "table"]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
    let good = tmp.path().join("good.mat");
    common::nyu_writer::write_nyu_layout(&good, &frames, w, h, &names);
    let bytes = std::fs::read(&good).expect("read");
    // `images` is stored as [N, 3, W, H] (MATLAB's dimensions reversed).
    for (n, what) in [(1u64 << 40, "frames"), (900_000, "can hold")] {
        let mut b = bytes.clone();
        assert!(
            patch_u64s(
                &mut b,
                &[2, 3, w as u64, h as u64],
                &[n, 3, w as u64, h as u64]
            ) > 0
        );
        // The other stacks, [N, W, H], too, so that the file is consistent.
        patch_u64s(&mut b, &[2, w as u64, h as u64], &[n, w as u64, h as u64]);
        fix_object_header_checksums(&mut b);
        let p = tmp.path().join(format!("n{n}.mat"));
        std::fs::write(&p, &b).expect("write");
        let msg = fails(&["load", s(&p), "--frame", "0"]);
        assert!(msg.contains(what), "{msg}");
    }
    let mut b = bytes.clone();
    assert!(
        patch_u64s(
            &mut b,
            &[2, 3, w as u64, h as u64],
            &[2, 3, 20_000, h as u64]
        ) > 0
    );
    fix_object_header_checksums(&mut b);
    let p = tmp.path().join("wide.mat");
    std::fs::write(&p, &b).expect("write");
    let msg = fails(&["load", s(&p), "--frame", "0"]);
    assert!(msg.contains("--max-frame-side"), "{msg}");
    // Generated datasets of absurd counts.
    for spec in ["synth:1:1000000000", "synth:1:18446744073709551615"] {
        let msg = fails(&["load", spec, "--frame", "0"]);
        assert!(msg.contains("at most"), "{msg}");
    }
    // A frame folder declaring 12000x12000 is refused before its PNGs are decoded.
    let (data, folders) = generated(tmp.path(), 1);
    edit_meta(&folders[0], |v| {
        v["width"] = 12_000.into();
        v["height"] = 12_000.into();
    });
    let msg = fails(&["align", s(&data)]);
    assert!(msg.contains("--max-frame-side"), "{msg}");
}

// 8: a FIFO where a file is expected is refused, not waited on.
#[cfg(unix)]
#[test]
fn special_files_are_refused_not_waited_on() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (data, frames) = generated(tmp.path(), 1);
    let rgb = frames[0].join("rgb.png");
    std::fs::remove_file(&rgb).expect("rm");
    let made = Command::new("mkfifo").arg(&rgb).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("SKIPPED: no mkfifo");
        return;
    }
    let o = run_within(&["info", s(&data)], Duration::from_mins(1));
    assert!(!o.status.success());
    assert!(text(&o).contains("not a regular file"), "{}", text(&o));
    let gt = tmp.path().join("gt");
    std::fs::create_dir_all(&gt).expect("mkdir");
    let fifo = gt.join("x.graph.json");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .is_ok_and(|s| s.success())
    );
    let o = run_within(
        &["eval", "--pred", s(&gt), "--gt", s(&gt)],
        Duration::from_mins(1),
    );
    assert!(!o.status.success());
}

// 11: intrinsics are validated; frames without usable depth are flagged in every command.
#[test]
fn bad_intrinsics_are_refused_and_frames_without_depth_are_flagged() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (data, frames) = generated(tmp.path(), 1);
    for fx in [0.0, -500.0, 1e300] {
        edit_meta(&frames[0], |v| v["intrinsics"]["fx"] = fx.into());
        let msg = fails(&["align", s(&data)]);
        assert!(
            msg.contains("intrinsics.fx") && msg.contains("frame.json"),
            "{msg}"
        );
    }
    edit_meta(&frames[0], |v| v["intrinsics"]["fx"] = 525.0.into());
    // All-zero depth: a 16-bit depth.png of zeros.
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(frames[0].join("frame.json")).expect("read"))
            .expect("json");
    let (w, h) = (
        meta["width"].as_u64().expect("w") as u32,
        meta["height"].as_u64().expect("h") as u32,
    );
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(w, h)
        .save(frames[0].join("depth.png"))
        .expect("depth");
    for args in [
        vec!["infer", s(&data)],
        vec!["graph", s(&data)],
        vec!["align", s(&data)],
    ] {
        let o = run(&args);
        assert!(
            text(&o).contains("no usable depth"),
            "{args:?}: {}",
            text(&o)
        );
    }
    let out = tmp.path().join("out");
    ok(&["infer", s(&data), "--out", s(&out)]);
    let support = files_under(&out)
        .into_iter()
        .find(|p| s(p).ends_with(".support.json"))
        .expect("support file");
    assert!(
        std::fs::read_to_string(support)
            .expect("read")
            .contains("no usable depth")
    );
    // A depth saturated at the PNG's largest value (65.535 m) is told as beyond a sensor's
    // range.
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_pixel(w, h, image::Luma([u16::MAX]))
        .save(frames[0].join("depth.png"))
        .expect("depth");
    let o = run(&["align", s(&data)]);
    assert!(text(&o).contains("beyond 10 m"), "{}", text(&o));
}

// Issue 36, 11: a prediction naming the ground truth's frame under another index (here
// 2^64-1) is compared by name, with a warning that names both indices.
#[test]
fn eval_warns_of_a_conflicting_frame_index() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let pred = tmp.path().join("pred");
    let gt = tmp.path().join("gt");
    ok(&[
        "infer",
        "builtin",
        "--frames",
        "0",
        "--out",
        s(&pred),
        "--truth-out",
        s(&gt),
    ]);
    let file = pred.join("synth-1-0000.graph.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).expect("read")).expect("json");
    v["frame"]["index"] = u64::MAX.into();
    std::fs::write(&file, v.to_string()).expect("write");
    let o = run(&["eval", "--pred", s(&pred), "--gt", s(&gt)]);
    let all = text(&o);
    assert!(o.status.success(), "{all}");
    assert!(
        all.contains("frame index 18446744073709551615") && all.contains("frame index 0"),
        "{all}"
    );
}

// 12: eval pairs files by the frame each names and fails when nothing is compared.
#[test]
fn eval_pairs_by_frame_and_fails_when_nothing_compares() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let pred = tmp.path().join("pred");
    let gt = tmp.path().join("gt");
    ok(&[
        "infer",
        "builtin",
        "--frames",
        "0,1",
        "--out",
        s(&pred),
        "--truth-out",
        s(&gt),
    ]);
    let straight = ok(&["eval", "--pred", s(&pred), "--gt", s(&gt)]);
    // Swap the two predictions' file names: the same report.
    let a = pred.join("synth-1-0000.graph.json");
    let b = pred.join("synth-1-0001.graph.json");
    let t = pred.join("t");
    std::fs::rename(&a, &t).expect("mv");
    std::fs::rename(&b, &a).expect("mv");
    std::fs::rename(&t, &b).expect("mv");
    let swapped = ok(&["eval", "--pred", s(&pred), "--gt", s(&gt)]);
    let accuracy = |r: &str| {
        r.lines()
            .find(|l| l.starts_with("support accuracy "))
            .map(str::to_owned)
            .expect("accuracy line")
    };
    assert_eq!(accuracy(&straight), accuracy(&swapped));
    // No common frame: a failure, not 0.000.
    let other = tmp.path().join("other");
    ok(&["infer", "builtin", "--frames", "2", "--out", s(&other)]);
    let msg = fails(&["eval", "--pred", s(&other), "--gt", s(&gt)]);
    assert!(msg.contains("no frame compared"), "{msg}");
    // Ground truth with a self-support is refused (here: the only frame, so a failure).
    let one = tmp.path().join("one");
    std::fs::create_dir_all(&one).expect("mkdir");
    let mut g: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(gt.join("synth-1-0000.graph.json")).expect("read"),
    )
    .expect("json");
    let edges = g["supports"].as_array_mut().expect("supports");
    let e = edges
        .iter_mut()
        .find(|e| e.get("structural").is_none())
        .expect("an object edge");
    let old = e["supporter"].as_u64().expect("id") as usize;
    e["supporter"] = e["supported"].clone();
    let v = e["supported"].as_u64().expect("id") as usize;
    g["adjacency"]["rows"][v][old] = 0.into();
    g["adjacency"]["rows"][v][v] = 1.into();
    std::fs::write(one.join("synth-1-0000.graph.json"), g.to_string()).expect("write");
    let msg = fails(&["eval", "--pred", s(&pred), "--gt", s(&one)]);
    assert!(msg.contains("supports itself"), "{msg}");
}

// 14: careless values get a clear message naming the file and the value.
#[test]
fn careless_values_are_told() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (data, frames) = generated(tmp.path(), 1);
    // --frames naming a frame twice.
    let msg = fails(&["info", s(&data), "--frames", "0,0,0"]);
    assert!(msg.contains("more than once"), "{msg}");
    // An 8-bit depth.png.
    let depth = frames[0].join("depth.png");
    let d16 = image::open(&depth).expect("depth");
    image::DynamicImage::ImageLuma8(d16.to_luma8())
        .save(&depth)
        .expect("write");
    let msg = fails(&["info", s(&data)]);
    assert!(msg.contains("depth.png") && msg.contains("16-bit"), "{msg}");
    // Knobs out of range, and an instance map of another size, named as such.
    let msg = fails(&[
        "regions",
        "builtin",
        "--source",
        "detections",
        "--jitter",
        "NaN",
        "--out",
        s(tmp.path()),
    ]);
    assert!(msg.contains("--jitter"), "{msg}");
    let msg = fails(&[
        "regions",
        "builtin",
        "--source",
        "detections",
        "--superpixel-step",
        "0",
        "--out",
        s(tmp.path()),
    ]);
    assert!(msg.contains("--superpixel-step"), "{msg}");
    let (_, frames) = generated(&tmp.path().join("second"), 1);
    image::DynamicImage::ImageLuma16(image::ImageBuffer::new(10, 10))
        .save(frames[0].join("instances.png"))
        .expect("write");
    let msg = fails(&["info", s(&frames[0])]);
    assert!(msg.contains("instances.png"), "{msg}");
}

/// A small kitchen: floor, wall, a table on the floor, books on the table.
fn kitchen() -> support_graph::graph::SceneGraph {
    use support_graph::frame::support::SupportType;
    use support_graph::regions::truth::RegionSupporter;
    let below = |r| RegionSupporter::Region {
        region: r,
        support_type: SupportType::Below,
    };
    let objects = vec![
        common::graph_object(0, "floor", RegionSupporter::Floor),
        common::graph_object(1, "wall", RegionSupporter::Unknown),
        common::graph_object(2, "table", below(0)),
        common::graph_object(3, "books", below(2)),
        common::graph_object(4, "chair", below(0)),
    ];
    support_graph::graph::build::build_graph(
        support_graph::graph::model::FrameRef::default(),
        "kitchen",
        &objects,
        &support_graph::graph::build::GraphConfig::default(),
    )
}

fn vertex_of(g: &support_graph::graph::SceneGraph, class: &str) -> usize {
    g.vertices
        .iter()
        .find(|v| v.class == class)
        .map(|v| v.id)
        .expect("vertex")
}

// 12: a prediction listing one object under several supporters is not right; ground truth
// with a self-support, two supporters or a cycle is not usable.
#[test]
fn several_supporters_never_score_and_bad_truth_is_named() {
    use support_graph::eval::compare::{CompareConfig, compare, ground_truth_problems};
    let gt = kitchen();
    assert!(ground_truth_problems(&gt).is_empty());
    let cfg = CompareConfig::default();
    let right = compare(&gt, &gt, &cfg).support;
    assert_eq!(right.correct, right.objects);
    let books = vertex_of(&gt, "books");
    let chair = vertex_of(&gt, "chair");
    let table = vertex_of(&gt, "table");
    let mut pred = gt.clone();
    let mut extra = *pred.supporter_of(books).expect("edge");
    extra.supporter = chair;
    pred.supports.push(extra);
    let c = compare(&pred, &gt, &cfg).support;
    assert_eq!(
        c.correct,
        right.correct - 1,
        "an object under two supporters scored right"
    );
    // The same edits as ground truth are refused.
    let problems = ground_truth_problems(&pred).join("; ");
    assert!(problems.contains("2 supporters"), "{problems}");
    let mut selfish = gt.clone();
    for e in &mut selfish.supports {
        if e.supported == books && !e.structural {
            e.supporter = books;
        }
    }
    assert!(
        ground_truth_problems(&selfish)
            .join("; ")
            .contains("supports itself")
    );
    let mut cycle = gt.clone();
    for e in &mut cycle.supports {
        if e.supported == table && !e.structural {
            e.supporter = books;
        }
    }
    let problems = ground_truth_problems(&cycle).join("; ");
    assert!(problems.contains("support cycle"), "{problems}");
    // The scene root in a support relation, and a second root.
    let root = vertex_of(&gt, "kitchen");
    let mut on_root = gt.clone();
    for e in &mut on_root.supports {
        if e.supported == books && !e.structural {
            e.supporter = root;
        }
    }
    let problems = ground_truth_problems(&on_root).join("; ");
    assert!(problems.contains("the scene root"), "{problems}");
    let mut two_roots = gt.clone();
    two_roots.vertices[chair].kind = support_graph::graph::VertexKind::Root;
    let problems = ground_truth_problems(&two_roots).join("; ");
    assert!(problems.contains("2 scene roots"), "{problems}");
}

// 5: a broken status file stops a save before anything is written.
#[test]
fn a_broken_status_file_stops_the_save_before_anything_is_written() {
    use support_graph::annotate::store::{AnnotationFolder, AtomicWriter};
    use support_graph::regions::prepare_all;
    use support_graph::synth::{SynthConfig, SynthDataset};
    let d = SynthDataset::new(7, 1, SynthConfig::default());
    let f = prepare_all(&d, &[0], &|_| {})
        .expect("frame")
        .into_iter()
        .next()
        .expect("one");
    let a = support_graph::annotate::Annotation::from_regions(
        &f.frame,
        &f.regions,
        &f.supporters,
        &vec![None; f.regions.len()],
    );
    let g = kitchen();
    let tmp = tempfile::tempdir().expect("tempdir");
    let folder = AnnotationFolder::new(tmp.path());
    std::fs::write(folder.status_path(), "{ broken").expect("write");
    let e = folder
        .save(&a, &g, &AtomicWriter)
        .expect_err("a broken status file");
    assert!(e.to_string().contains("status.json"), "{e}");
    assert!(!folder.graph_path(&a.frame.name).exists());
    assert!(!folder.annotation_path(&a.frame.name).exists());
}

// 14: detection values out of range, inverted boxes, negative COCO sizes and detections
// made for another image size.
#[test]
fn careless_detections_are_told() {
    use support_graph::regions::detections::{Detection, DetectionFile, FrameDetections, clean};
    let det = |bbox, sb| Detection {
        bbox,
        sb,
        sc: [("chair".to_owned(), 1.5)].into_iter().collect(),
    };
    let frame = FrameDetections {
        frame: "f".into(),
        width: 64,
        height: 48,
        detections: vec![
            det([10.0, 10.0, 30.0, 30.0], 1.7),
            det([30.0, 30.0, 10.0, 10.0], 0.5),
        ],
    };
    let (kept, warnings) = clean(&frame, 64, 48);
    let all = warnings.join("\n");
    assert!(all.contains("sb 1.7"), "{all}");
    assert!(all.contains("score 1.5"), "{all}");
    assert!(all.contains("inverted"), "{all}");
    assert!(kept.iter().all(|d| (0.0..=1.0).contains(&d.sb)));
    let p = Path::new("dets.json");
    let e = frame.check_size(p, 640, 480).expect_err("another size");
    assert!(
        e.to_string().contains("64x48") && e.to_string().contains("dets.json"),
        "{e}"
    );
    assert!(frame.check_size(p, 64, 48).is_ok());
    let tmp = tempfile::tempdir().expect("tempdir");
    let coco = tmp.path().join("coco.json");
    std::fs::write(
        &coco,
        r#"[{"image_id": 0, "category_id": 5, "bbox": [10, 10, -20, 30], "score": 0.9}]"#,
    )
    .expect("write");
    let e = DetectionFile::read(&coco, None).expect_err("negative width");
    assert!(
        e.to_string().contains("-20") && e.to_string().contains("coco.json"),
        "{e}"
    );
}

// 10: no graphics adapter is an error, not a panic (DirectX 12 does not exist on Linux).
#[cfg(target_os = "linux")]
#[test]
fn render_without_an_adapter_fails_cleanly() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = tmp.path().join("v.png");
    let o = bin()
        .env("WGPU_BACKEND", "dx12")
        .args(["render", "builtin", "--out", s(&out)])
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("no graphics adapter"), "{}", text(&o));
    assert!(!out.exists());
}

/// `gui --detections` with a file that is missing or not detections: a message naming the
/// file before any window opens.
#[test]
fn gui_with_a_bad_detection_file_names_it() {
    let dir = std::env::temp_dir().join(format!("sg-gui-dets-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let missing = dir.join("missing-dets.json");
    let out = fails(&["gui", "builtin", "--detections", s(&missing)]);
    assert!(out.contains("missing-dets.json"), "{out}");
    let bad = dir.join("not-dets.json");
    std::fs::write(&bad, r#"{"format": "something else"}"#).unwrap();
    let out = fails(&["gui", "builtin", "--detections", s(&bad)]);
    assert!(out.contains("not-dets.json"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The stem of each file of a folder, sorted.
fn names_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

// Each option does what it says: automatic regions are the automatic segmentation (not the
// label regions under another name), oracles are named as such in the output and in the
// files, so that `eval` names them too.
#[test]
fn region_sources_and_oracles_are_what_the_output_says() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let labels = tmp.path().join("labels");
    let auto = tmp.path().join("auto");
    let truth = tmp.path().join("truth");
    let said = ok(&[
        "infer",
        "builtin",
        "--frames",
        "0",
        "--out",
        s(&labels),
        "--truth-out",
        s(&truth),
    ]);
    assert!(said.contains("support accuracy"), "{said}");
    let said = ok(&[
        "infer",
        "builtin",
        "--frames",
        "0",
        "--regions",
        "automatic",
        "--out",
        s(&auto),
    ]);
    assert!(said.contains("automatic regions"), "{said}");
    assert!(
        !said.contains("support accuracy"),
        "automatic regions scored as label regions: {said}"
    );
    let graph =
        |dir: &Path| std::fs::read_to_string(dir.join("synth-1-0000.graph.json")).expect("graph");
    assert_ne!(
        graph(&labels),
        graph(&auto),
        "--regions automatic gave the label regions' graph"
    );
    let auto_support: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(auto.join("synth-1-0000.support.json")).expect("support"),
    )
    .expect("json");
    let label_support: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(labels.join("synth-1-0000.support.json")).expect("support"),
    )
    .expect("json");
    assert_ne!(auto_support["regions"], label_support["regions"]);
    // The simulated detector is an oracle: said on the command's output and in the graph.
    let sim = tmp.path().join("sim");
    let said = ok(&[
        "infer",
        "builtin",
        "--frames",
        "0",
        "--regions",
        "detections",
        "--out",
        s(&sim),
    ]);
    assert!(said.contains("oracle-derived"), "{said}");
    let g: serde_json::Value = serde_json::from_str(&graph(&sim)).expect("json");
    assert!(g["provenance"]["oracle"].is_string(), "{}", g["provenance"]);
    // Classes given: the graph records it and eval names the figure an oracle.
    let given = tmp.path().join("given");
    ok(&[
        "infer",
        "builtin",
        "--frames",
        "0",
        "--classes",
        "given",
        "--out",
        s(&given),
    ]);
    let report = ok(&["eval", "--pred", s(&given), "--gt", s(&truth)]);
    assert!(
        report.contains("ORACLE") && report.contains("classes given"),
        "{report}"
    );
    let report = ok(&["eval", "--pred", s(&labels), "--gt", s(&truth)]);
    assert!(!report.contains("ORACLE"), "{report}");
    let g: serde_json::Value = serde_json::from_str(&graph(&labels)).expect("json");
    assert!(
        g["provenance"].get("oracle").is_none(),
        "{}",
        g["provenance"]
    );
    let msg = fails(&[
        "infer",
        "builtin",
        "--frames",
        "0",
        "--regions",
        "automatic",
        "--classes",
        "given",
    ]);
    assert!(msg.contains("--classes given"), "{msg}");
}

// Two outputs of one path, or the predictions scored against themselves, are refused before
// anything is written.
#[test]
fn outputs_that_would_replace_each_other_are_refused() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let both = tmp.path().join("both");
    let msg = fails(&[
        "infer",
        "builtin",
        "--frames",
        "0",
        "--out",
        s(&both),
        "--truth-out",
        s(&both),
    ]);
    assert!(msg.contains("--out and --truth-out both name"), "{msg}");
    assert!(
        names_in(&both).is_empty(),
        "files written: {:?}",
        names_in(&both)
    );
    let f = tmp.path().join("g.json");
    let msg = fails(&["graph", "builtin", "--out", s(&f), "--csv", s(&f)]);
    assert!(msg.contains("--out and --csv both name"), "{msg}");
    assert!(!f.exists());
    let pred = tmp.path().join("pred");
    ok(&["infer", "builtin", "--frames", "0", "--out", s(&pred)]);
    let msg = fails(&["eval", "--pred", s(&pred), "--gt", s(&pred.join("."))]);
    assert!(msg.contains("one folder"), "{msg}");
    let msg = fails(&["eval", "--pred", s(&pred), "--gt", s(&pred), "--iou", "NaN"]);
    assert!(msg.contains("--iou"), "{msg}");
    // Generating over frames already there would mix two seeds in one dataset.
    let data = tmp.path().join("data");
    ok(&["generate", "--count", "1", "--seed", "3", s(&data)]);
    let msg = fails(&["generate", "--count", "2", "--seed", "4", s(&data)]);
    assert!(msg.contains("0000") && msg.contains("--force"), "{msg}");
    ok(&[
        "generate",
        "--count",
        "1",
        "--seed",
        "4",
        "--first",
        "1",
        s(&data),
    ]);
    ok(&[
        "generate",
        "--count",
        "1",
        "--seed",
        "4",
        "--force",
        s(&data),
    ]);
}

// One unreadable frame stops neither the other frames nor the writing of their files; the
// run still fails, naming it. A configuration with an unknown field or a negative weight is
// refused, naming the file.
#[test]
fn a_bad_frame_loses_no_other_frame_and_bad_configurations_are_named() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (data, frames) = generated(tmp.path(), 3);
    let depth = frames[1].join("depth.png");
    let bytes = std::fs::read(&depth).expect("read");
    std::fs::write(&depth, &bytes[..bytes.len() / 2]).expect("write");
    let out = tmp.path().join("out");
    let msg = fails(&["infer", s(&data), "--out", s(&out)]);
    assert!(
        msg.contains("depth.png") && msg.contains("1 of 3 frames failed"),
        "{msg}"
    );
    let written = names_in(&out);
    assert_eq!(written.len(), 4, "{written:?}");
    let cfg = tmp.path().join("cfg.json");
    std::fs::write(&cfg, r#"{"alpha_clas": 100}"#).expect("write");
    let msg = fails(&["infer", "builtin", "--frames", "0", "--config", s(&cfg)]);
    assert!(
        msg.contains("cfg.json") && msg.contains("alpha_clas"),
        "{msg}"
    );
    std::fs::write(&cfg, r#"{"k_hidden": -50}"#).expect("write");
    let msg = fails(&["infer", "builtin", "--frames", "0", "--config", s(&cfg)]);
    assert!(
        msg.contains("cfg.json") && msg.contains("k_hidden"),
        "{msg}"
    );
}

// Shards of one run writing to one folder name the frames alike: two frames of one name in
// different shards keep a file each.
#[test]
fn shards_sharing_an_output_folder_keep_namesakes_apart() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (data, frames) = generated(tmp.path(), 2);
    for f in &frames {
        edit_meta(f, |v| v["source"]["name"] = "twin".into());
    }
    let out = tmp.path().join("out");
    for shard in ["1/2", "2/2"] {
        ok(&["infer", s(&data), "--shard", shard, "--out", s(&out)]);
    }
    let graphs: Vec<String> = names_in(&out)
        .into_iter()
        .filter(|n| n.ends_with(".graph.json"))
        .collect();
    assert_eq!(graphs.len(), 2, "{graphs:?}");
}

// Issue 36, 1: `train` and `assets` refuse an output that is one of their inputs, also
// reached through a link or a hard link, before any work.
#[cfg(unix)]
#[test]
fn train_and_assets_never_write_over_their_inputs() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (data, frames) = generated(tmp.path(), 2);
    let truth = frames[0].join("truth.json");
    let meta = frames[1].join("frame.json");
    let (truth_before, meta_before) = (
        std::fs::read(&truth).expect("truth"),
        std::fs::read(&meta).expect("meta"),
    );
    let link = tmp.path().join("model.json");
    std::os::unix::fs::symlink(&meta, &link).expect("symlink");
    let hard = tmp.path().join("hard.json");
    std::fs::hard_link(&truth, &hard).expect("hard link");
    for out in [&truth, &link, &hard] {
        let msg = fails(&["train", "priors", "--data", s(&data), "--out", s(out)]);
        assert!(msg.contains("is an input"), "{msg}");
    }
    let msg = fails(&["train", "support", "--data", s(&data), "--out", s(&meta)]);
    assert!(msg.contains("is an input"), "{msg}");
    assert_eq!(std::fs::read(&truth).expect("truth"), truth_before);
    assert_eq!(std::fs::read(&meta).expect("meta"), meta_before);
    // A .mat dataset, its support labels and splits: the check comes before they are read.
    let mat = tmp.path().join("nyu.mat");
    let splits = tmp.path().join("splits.mat");
    let support = tmp.path().join("support_labels.mat");
    for p in [&mat, &splits, &support] {
        std::fs::write(p, b"precious").expect("write");
    }
    for (extra, out) in [
        (vec![], &mat),
        (vec!["--splits", s(&splits)], &splits),
        (vec!["--support", s(&support)], &support),
        (vec![], &support),
    ] {
        let mut args = vec!["train", "priors", "--data", s(&mat), "--out", s(out)];
        args.extend(extra);
        let msg = fails(&args);
        assert!(msg.contains("is an input"), "{args:?}: {msg}");
        assert_eq!(std::fs::read(out).expect("read"), b"precious");
    }
    // `assets classes` onto the mapping it reads.
    let nyu = tmp.path().join("nyu");
    let map40 = nyu.join("h-0-0-nyuv2-meta-data/classMapping40.mat");
    std::fs::create_dir_all(map40.parent().expect("dir")).expect("mkdir");
    std::fs::write(&map40, b"precious").expect("write");
    let msg = fails(&["assets", "classes", "--nyu", s(&nyu), "--out", s(&map40)]);
    assert!(msg.contains("is an input"), "{msg}");
    assert_eq!(std::fs::read(&map40).expect("read"), b"precious");
}

// Issue 36, 2: inside a folder the program fills, a planted link to a file is replaced, not
// followed, and a planted link to a folder is refused, naming it; `--out` itself given as a
// link is written through, and said so.
#[cfg(unix)]
#[test]
fn links_planted_in_output_folders_are_not_followed() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let victim = tmp.path().join("victim");
    std::fs::create_dir_all(&victim).expect("mkdir");
    let precious = victim.join("precious.txt");
    std::fs::write(&precious, b"precious").expect("write");
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).expect("mkdir");
    let planted = out.join("synth-1-0000.graph.json");
    std::os::unix::fs::symlink(&precious, &planted).expect("symlink");
    ok(&["infer", "builtin", "--frames", "0", "--out", s(&out)]);
    assert_eq!(std::fs::read(&precious).expect("read"), b"precious");
    let meta = std::fs::symlink_metadata(&planted).expect("graph");
    assert!(meta.is_file(), "the planted link is still there");
    // benchmark: a planted result link, and a planted folder link.
    let bench = tmp.path().join("bench");
    std::fs::create_dir_all(bench.join("frames")).expect("mkdir");
    let result = bench.join("frames/synth-1-0000.json");
    std::os::unix::fs::symlink(&precious, &result).expect("symlink");
    ok(&[
        "benchmark",
        "--data",
        "synth:1:1",
        "--out",
        s(&bench),
        "--threads",
        "1",
    ]);
    assert_eq!(std::fs::read(&precious).expect("read"), b"precious");
    assert!(
        std::fs::symlink_metadata(&result)
            .expect("result")
            .is_file()
    );
    let bench2 = tmp.path().join("bench2");
    std::fs::create_dir_all(&bench2).expect("mkdir");
    std::os::unix::fs::symlink(&victim, bench2.join("frames")).expect("symlink");
    let msg = fails(&["benchmark", "--data", "synth:1:1", "--out", s(&bench2)]);
    assert!(
        msg.contains("is a link inside the output folder") && msg.contains("frames"),
        "{msg}"
    );
    assert_eq!(names_in(&victim), vec!["precious.txt".to_owned()]);
    // --out given as a link to a folder: written there, and said so.
    let real = tmp.path().join("real");
    std::fs::create_dir_all(&real).expect("mkdir");
    let dirlink = tmp.path().join("dirlink");
    std::os::unix::fs::symlink(&real, &dirlink).expect("symlink");
    let log = ok(&["infer", "builtin", "--frames", "0", "--out", s(&dirlink)]);
    assert!(log.contains("is a link to"), "{log}");
    assert!(real.join("synth-1-0000.graph.json").is_file());
}

/// The `support accuracy` lines of a benchmark's Table 2 and its reuse count.
fn benchmark_table(log: &str) -> String {
    log.lines()
        .filter(|l| l.starts_with("this method") || l.starts_with("Table 2"))
        .collect::<Vec<_>>()
        .join("\n")
}

// Issue 36, 3: a resumed benchmark checks each stored result against its frame: a result
// copied over another frame's, or edited, is computed again, with a warning.
#[test]
fn resumed_benchmark_results_are_checked_against_their_frames() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = tmp.path().join("bench");
    let args = [
        "benchmark",
        "--data",
        "synth:1:2",
        "--out",
        s(&out),
        "--threads",
        "1",
    ];
    let first = ok(&args);
    let again = ok(&args);
    assert!(again.contains("2 results reused"), "{again}");
    assert_eq!(benchmark_table(&first), benchmark_table(&again));
    let a = out.join("frames/synth-1-0000.json");
    let b = out.join("frames/synth-1-0001.json");
    std::fs::copy(&a, &b).expect("copy");
    let log = ok(&args);
    assert!(
        log.contains("1 results reused") && log.contains("synth-1-0001.json"),
        "{log}"
    );
    assert_eq!(benchmark_table(&first), benchmark_table(&log));
    // An edited count.
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&a).expect("read")).expect("json");
    v["inferred"][0]["support"]["correct"] = 1000.into();
    v["inferred"][0]["support"]["objects"] = 5.into();
    std::fs::write(&a, v.to_string()).expect("write");
    let log = ok(&args);
    assert!(
        log.contains("1 results reused") && log.contains("synth-1-0000.json"),
        "{log}"
    );
    assert_eq!(benchmark_table(&first), benchmark_table(&log));
}

// Issue 36, 9: a closed pipe ends the program quietly; a full disk is an error naming the
// stream, never a panic.
#[cfg(unix)]
#[test]
fn closed_and_full_stdout_are_no_panic() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let pred = tmp.path().join("pred");
    let gt = tmp.path().join("gt");
    ok(&[
        "infer",
        "builtin",
        "--frames",
        "0,1",
        "--out",
        s(&pred),
        "--truth-out",
        s(&gt),
    ]);
    let sh = |script: &str| {
        let o = Command::new("sh")
            .arg("-c")
            .arg(script)
            .output()
            .expect("sh");
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let bin = bin_path();
    if std::path::Path::new("/dev/full").exists() {
        for args in ["info builtin", "graph builtin --frame 0"] {
            let (code, err) = sh(&format!("'{bin}' {args} > /dev/full"));
            assert_eq!(code, Some(1), "{args}: {err}");
            assert!(
                err.contains("standard output") && !err.contains("panicked"),
                "{args}: {err}"
            );
        }
    }
    // The reader is gone before the program starts (`true` reads nothing; `sleep` lets it
    // end first): every write meets a closed pipe.
    for args in [
        "info builtin".to_owned(),
        "export builtin --out /dev/stdout".to_owned(),
        format!(
            "eval --pred '{}' --gt '{}' --json /dev/stdout",
            s(&pred),
            s(&gt)
        ),
    ] {
        let (_, err) = sh(&format!(
            "(sleep 0.5; '{bin}' {args}; echo \"status $?\" >&2) | true"
        ));
        assert!(
            !err.contains("panicked") && !err.contains("Error") && err.contains("status 0"),
            "{args}: {err}"
        );
    }
    // A closed or full standard error (`2>&-`, `2>/dev/full`): the error and the warnings
    // are dropped, never a panic (exit 101 before); the exit status still says what happened.
    for args in [
        "info /nonexistent/dataset",
        "generate --count 1 --seed 1 --first 0 /dev/null/x",
    ] {
        for redirect in ["2>&-", "2>/dev/full"] {
            if redirect.contains("/dev/full") && !std::path::Path::new("/dev/full").exists() {
                continue;
            }
            let o = Command::new("sh")
                .arg("-c")
                .arg(format!("'{bin}' {args} {redirect}; echo $?"))
                .output()
                .expect("sh");
            let status = String::from_utf8_lossy(&o.stdout).trim().to_owned();
            assert_eq!(status, "1", "{args} {redirect}: exit status {status}");
        }
    }
}

// Issue 36, 4: benchmark warns of frames without usable depth (all zero or no depth.png),
// counts them and says so in the tables' headers.
#[test]
fn benchmark_counts_frames_without_depth() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (data, frames) = generated(tmp.path(), 3);
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(frames[0].join("frame.json")).expect("read"))
            .expect("json");
    let (w, h) = (
        meta["width"].as_u64().expect("w") as u32,
        meta["height"].as_u64().expect("h") as u32,
    );
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(w, h)
        .save(frames[0].join("depth.png"))
        .expect("depth");
    std::fs::remove_file(frames[1].join("depth.png")).expect("rm");
    let out = tmp.path().join("bench");
    let log = ok(&[
        "benchmark",
        "--data",
        s(&data),
        "--out",
        s(&out),
        "--threads",
        "1",
    ]);
    assert!(log.contains("no usable depth"), "{log}");
    let header = log
        .lines()
        .find(|l| l.starts_with("Table 2"))
        .expect("Table 2");
    assert!(
        header.contains("2 of 3 frames without usable depth"),
        "{header}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("benchmark.json")).expect("read"))
            .expect("json");
    assert_eq!(summary["frames_without_usable_depth"], 2);
}

/// An annotation folder with frame 0 of `synth:4270:6` annotated from its truth and marked
/// verified, saved as the viewer saves it.
fn annotation_folder(dir: &Path) -> PathBuf {
    use support_graph::annotate::{Annotation, Edit};
    use support_graph::frame::Dataset;
    let truth = support_graph::synth::SynthDataset::new(
        4270,
        6,
        support_graph::synth::SynthConfig::default(),
    );
    let (frame, ann) = truth.load_annotated(0).expect("frame");
    let f = support_graph::regions::PreparedFrame::prepare(0, frame, ann.as_ref());
    let cl = support_graph::frame::classes::ClassList::builtin();
    let colours: Vec<Option<String>> = f
        .colours
        .iter()
        .map(|c| c.and_then(|c| cl.colours.get(c).cloned()))
        .collect();
    let mut a = Annotation::from_regions(&f.frame, &f.regions, &f.supporters, &colours);
    a.apply(&Edit::SetVerified { verified: true })
        .expect("verify");
    let d = a.derive(&f.frame, &f.analysis, &f.regions);
    let g = a.graph(
        &f.analysis,
        &d,
        &support_graph::graph::build::GraphConfig::default(),
    );
    let ann_dir = dir.join("ann");
    support_graph::annotate::store::AnnotationFolder::new(&ann_dir)
        .save(&a, &g, &support_graph::annotate::store::AtomicWriter)
        .expect("save");
    ann_dir
}

// Issue 36, 5: `train --annotations` takes a frame as verified only when status.json says
// so (as `annotations` counts it), and a broken status.json is an error naming it.
#[cfg(unix)]
#[test]
fn train_reads_the_status_file_as_annotations_does() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let ann = annotation_folder(tmp.path());
    let status = ann.join("status.json");
    let model = tmp.path().join("support.json");
    let train = || {
        run(&[
            "train",
            "support",
            "--data",
            "synth:4270:6",
            "--annotations",
            s(&ann),
            "--out",
            s(&model),
        ])
    };
    let o = train();
    assert!(
        o.status.success() && text(&o).contains("1 annotated and verified"),
        "{}",
        text(&o)
    );
    // The status calls it edited: not verified, for training as for `annotations`.
    let edited = std::fs::read_to_string(&status)
        .expect("status")
        .replace("verified", "edited");
    std::fs::write(&status, &edited).expect("write");
    let o = train();
    assert!(
        o.status.success() && text(&o).contains("0 annotated and verified"),
        "{}",
        text(&o)
    );
    let counted = ok(&["annotations", s(&ann)]);
    assert!(counted.contains("frames verified 0"), "{counted}");
    // A truncated status, an array, a folder, a FIFO: each an error naming status.json.
    let whole = std::fs::read_to_string(&status).expect("status");
    for bad in ["truncated", "array", "folder", "fifo"] {
        let _ = std::fs::remove_file(&status);
        let _ = std::fs::remove_dir(&status);
        match bad {
            "truncated" => std::fs::write(&status, &whole[..whole.len() / 2]).expect("write"),
            "array" => std::fs::write(&status, "[1, 2]").expect("write"),
            "folder" => std::fs::create_dir(&status).expect("mkdir"),
            _ => {
                if !Command::new("mkfifo")
                    .arg(&status)
                    .status()
                    .is_ok_and(|s| s.success())
                {
                    continue;
                }
            }
        }
        let o = run_within(
            &[
                "train",
                "support",
                "--data",
                "synth:4270:6",
                "--annotations",
                s(&ann),
                "--out",
                s(&model),
            ],
            Duration::from_mins(2),
        );
        assert_eq!(o.status.code(), Some(1), "{bad}: {}", text(&o));
        assert!(text(&o).contains("status.json"), "{bad}: {}", text(&o));
    }
}

// Issue 36, 6: `annotations --against` leaves out graphs of one name but another frame
// index, and fails (saying so) when no frame is in both folders.
#[test]
fn annotation_agreement_needs_a_frame_in_both() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let ann = annotation_folder(tmp.path());
    let copy = tmp.path().join("copy");
    std::fs::create_dir_all(&copy).expect("mkdir");
    for p in files_under(&ann) {
        std::fs::copy(&p, copy.join(p.file_name().expect("name"))).expect("copy");
    }
    let same = ok(&["annotations", s(&ann), "--against", s(&copy)]);
    assert!(same.contains("support accuracy 1.000"), "{same}");
    let graph = files_under(&copy)
        .into_iter()
        .find(|p| s(p).ends_with(".graph.json"))
        .expect("a graph");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&graph).expect("read")).expect("json");
    let index = v["frame"]["index"].clone();
    v["frame"]["index"] = 3.into();
    std::fs::write(&graph, v.to_string()).expect("write");
    let msg = fails(&["annotations", s(&ann), "--against", s(&copy)]);
    assert!(
        msg.contains("not compared") && msg.contains("no frame to compare"),
        "{msg}"
    );
    let msg = fails(&["annotations", s(&ann), "--against", "/"]);
    assert!(msg.contains("no frame to compare"), "{msg}");
    // A graph whose supports run in a cycle is no ground truth for either side (issue 36,
    // 7): left out with its problem, as `eval` leaves it out.
    v["frame"]["index"] = index;
    let supports = v["supports"].as_array_mut().expect("supports");
    let object_edge = |e: &serde_json::Value| e["structural"] != true;
    let (a, b) = supports
        .iter()
        .filter(|e| object_edge(e))
        .find(|e| {
            supports
                .iter()
                .any(|u| object_edge(u) && u["supported"] == e["supporter"])
        })
        .map(|e| (e["supporter"].clone(), e["supported"].clone()))
        .expect("an object on another object");
    let under_a = supports
        .iter_mut()
        .find(|e| object_edge(e) && e["supported"] == a)
        .expect("a's supporter");
    let old = under_a["supporter"].as_u64().expect("index") as usize;
    under_a["supporter"] = b.clone();
    // The adjacency matrix says the same (rows: supported, columns: supporter).
    let (a, b) = (
        a.as_u64().expect("index") as usize,
        b.as_u64().expect("index") as usize,
    );
    v["adjacency"]["rows"][a][old] = 0.into();
    v["adjacency"]["rows"][a][b] = 1.into();
    std::fs::write(&graph, v.to_string()).expect("write");
    let msg = fails(&["annotations", s(&ann), "--against", s(&copy)]);
    assert!(
        msg.contains("not usable ground truth") && msg.contains("support cycle"),
        "{msg}"
    );
}

// Issue 36, 10: the temporary files a killed run left in an output folder are removed when
// the folder is next written; those of a running process stay.
#[cfg(target_os = "linux")]
#[test]
fn temporary_files_of_killed_runs_are_removed() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).expect("mkdir");
    let mut gone = Command::new("true").spawn().expect("spawn");
    let dead = gone.id();
    gone.wait().expect("wait");
    let stale = out.join(format!(".synth-1-0000.graph.json.tmp-{dead}-0"));
    let live = out.join(format!(".other.json.tmp-{}-0", std::process::id()));
    let mine = out.join("notes.tmp-1-0");
    for p in [&stale, &live, &mine] {
        std::fs::write(p, b"x").expect("write");
    }
    ok(&["infer", "builtin", "--frames", "0", "--out", s(&out)]);
    assert!(
        !stale.exists(),
        "a killed run's temporary file is still there"
    );
    assert!(live.exists() && mine.exists());
}

// Issue 36, 10: SIGINT or SIGTERM during a run that writes a folder: the temporary files in
// flight are removed and the program ends with status 130 (before: killed by the signal, its
// temporary files left behind).
#[cfg(target_os = "linux")]
#[test]
fn a_run_ended_by_a_signal_removes_its_temporary_files() {
    for signal in ["INT", "TERM"] {
        let tmp = tempfile::tempdir().expect("tempdir");
        let out = tmp.path().join("bench");
        let mut child = Command::new(bin_path())
            .args(["benchmark", "--data", "synth:1:400", "--out", s(&out)])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawn");
        // Until it has written results (its temporary files come and go all the while).
        let t = std::time::Instant::now();
        while t.elapsed() < Duration::from_mins(2)
            && std::fs::read_dir(out.join("frames")).map_or(0, Iterator::count) < 2
        {
            std::thread::sleep(Duration::from_millis(50));
        }
        let sent = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .expect("kill");
        assert!(sent.success());
        let status = child.wait().expect("wait");
        assert_eq!(status.code(), Some(130), "SIG{signal}: {status:?}");
        let mut left = Vec::new();
        let mut stack = vec![out.clone()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
                let p = e.path();
                if p.is_dir() {
                    stack.push(p);
                } else if e.file_name().to_string_lossy().contains(".tmp-") {
                    left.push(p);
                }
            }
        }
        assert!(left.is_empty(), "SIG{signal}: left behind {left:?}");
    }
}

// Issue 36, 8: a v7.3 file's declared size counts every stack (depth, labels, instances
// too) against the file's size, not only the images.
#[test]
fn every_stack_of_a_mat_file_counts_against_its_size() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (w, h) = (8, 6);
    let frames: Vec<_> = (0..2)
        .map(|k| common::nyu_writer::make_frame(k, w, h, 3))
        .collect();
    let names: Vec<String> = ["bed", "chair", "table"]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
    let good = tmp.path().join("good.mat");
    common::nyu_writer::write_nyu_layout(&good, &frames, w, h, &names);
    let bytes = std::fs::read(&good).expect("read");
    // Frames whose images alone the file could hold (at deflate's best ratio, 1032:1), but
    // not with their depths, labels and instances: 4096 wide, as tall as that allows.
    let can_hold = bytes.len() as u64 * 1032;
    let (new_w, new_h) = (4096_u64, can_hold * 9 / 10 / 3 / 2 / 4096);
    assert!(new_h > 0 && new_h <= 4096, "{new_h}");
    let mut b = bytes.clone();
    assert!(patch_u64s(&mut b, &[2, 3, w as u64, h as u64], &[2, 3, new_w, new_h]) > 0);
    patch_u64s(&mut b, &[2, w as u64, h as u64], &[2, new_w, new_h]);
    fix_object_header_checksums(&mut b);
    let p = tmp.path().join("hollow.mat");
    std::fs::write(&p, &b).expect("write");
    let msg = fails(&["load", s(&p), "--frame", "0"]);
    assert!(msg.contains("can hold") && msg.contains("depths"), "{msg}");
}

// Issue 36, 11: messages that name what is wrong: `--max-frame-side 0`, a model with
// nothing to learn from; an annotation file with a byte-order mark reads as graph files do.
#[test]
fn careless_training_input_is_told_plainly() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let o = run(&["info", "builtin", "--max-frame-side", "0"]);
    assert!(
        !o.status.success()
            && text(&o).contains("--max-frame-side")
            && !text(&o).contains("larger than 1 pixels"),
        "{}",
        text(&o)
    );
    let (data, frames) = generated(tmp.path(), 2);
    for f in &frames {
        std::fs::remove_file(f.join("truth.json")).expect("rm");
    }
    let model = tmp.path().join("m.json");
    let msg = fails(&["train", "support", "--data", s(&data), "--out", s(&model)]);
    assert!(msg.contains("the support model"), "{msg}");
    let ann = annotation_folder(tmp.path());
    let file = files_under(&ann)
        .into_iter()
        .find(|p| s(p).ends_with(".annotation.json"))
        .expect("an annotation");
    let text_before = std::fs::read_to_string(&file).expect("read");
    std::fs::write(&file, format!("\u{feff}{text_before}")).expect("write");
    let log = ok(&[
        "train",
        "support",
        "--data",
        "synth:4270:6",
        "--annotations",
        s(&ann),
        "--out",
        s(&model),
    ]);
    assert!(log.contains("1 annotated and verified"), "{log}");
}

/// An edit of a JSON file's contents.
type JsonEdit = dyn Fn(&mut serde_json::Value);

// Issue 36, 7: annotations that cannot be meant (two objects supporting each other, two
// objects claiming one region, an object of nothing) are not trained on, with a warning.
#[test]
fn inconsistent_annotations_are_told_and_not_trained_on() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let ann = annotation_folder(tmp.path());
    let file = files_under(&ann)
        .into_iter()
        .find(|p| s(p).ends_with(".annotation.json"))
        .expect("an annotation");
    let whole: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).expect("read")).expect("json");
    let objects = whole["objects"].as_array().expect("objects").clone();
    let (a, j) = objects
        .iter()
        .enumerate()
        .find_map(|(a, o)| {
            (o["supporter"]["kind"] == "region").then(|| {
                (
                    a,
                    o["supporter"]["region"].as_u64().expect("region") as usize,
                )
            })
        })
        .expect("an object on another");
    let x = (0..objects.len())
        .find(|&x| x != a && x != j)
        .expect("a third object");
    let model = tmp.path().join("m.json");
    let edits: [(&str, Box<JsonEdit>); 4] = [
        (
            "support each other",
            Box::new(move |v| {
                let mut s = v["objects"][a]["supporter"].clone();
                s["region"] = a.into();
                v["objects"][j]["supporter"] = s;
            }),
        ),
        (
            "support one another in a cycle",
            Box::new(move |v| {
                let mut s = v["objects"][a]["supporter"].clone();
                s["region"] = x.into();
                v["objects"][j]["supporter"] = s.clone();
                s["region"] = a.into();
                v["objects"][x]["supporter"] = s;
            }),
        ),
        (
            "both claim region",
            Box::new(move |v| v["objects"][j]["parts"] = v["objects"][a]["parts"].clone()),
        ),
        (
            "has no parts",
            Box::new(move |v| v["objects"][a]["parts"] = serde_json::json!([])),
        ),
    ];
    for (what, edit) in edits {
        let mut v = whole.clone();
        edit(&mut v);
        std::fs::write(&file, v.to_string()).expect("write");
        let log = ok(&[
            "train",
            "support",
            "--data",
            "synth:4270:6",
            "--annotations",
            s(&ann),
            "--out",
            s(&model),
        ]);
        assert!(
            log.contains(what) && log.contains("0 annotated and verified"),
            "{what}: {log}"
        );
    }
}

// Issue 36, 11: the warnings of reading an annotation folder are printed also when training
// then fails (before: only the error, the stray and broken files unmentioned).
#[test]
fn warnings_are_told_when_training_then_fails() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let data = tmp.path().join("data");
    ok(&["generate", "--count", "2", "--seed", "4270", s(&data)]);
    for e in std::fs::read_dir(&data).expect("read data") {
        let truth = e.expect("entry").path().join("truth.json");
        if truth.is_file() {
            std::fs::remove_file(truth).expect("rm");
        }
    }
    let ann = annotation_folder(tmp.path());
    let file = files_under(&ann)
        .into_iter()
        .find(|p| s(p).ends_with(".annotation.json"))
        .expect("an annotation");
    // No object but the floor with a supporter: no pair to learn support from.
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).expect("read")).expect("json");
    for o in v["objects"].as_array_mut().expect("objects") {
        if o["supporter"]["kind"] != "floor" {
            o["supporter"] = serde_json::json!({"kind": "unknown"});
        }
    }
    std::fs::write(&file, v.to_string()).expect("write");
    std::fs::write(ann.join("stray.annotation.json"), b"{}").expect("write");
    let model = tmp.path().join("m.json");
    let msg = fails(&[
        "train",
        "support",
        "--data",
        s(&data),
        "--annotations",
        s(&ann),
        "--out",
        s(&model),
    ]);
    assert!(
        msg.contains("nothing to learn from") && msg.contains("stray.annotation.json"),
        "{msg}"
    );
}

// Issue 36, 11: a prediction whose support edges repeat (a 35 MB file of one edge 700000
// times) is refused naming the repeat, in a bounded message and bounded memory (before:
// accepted, scored, 605 MB at the peak). Run under a 300 MB address-space limit.
#[cfg(target_os = "linux")]
#[test]
fn repeated_support_edges_are_refused_in_bounded_memory() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (pred, gt) = (tmp.path().join("pred"), tmp.path().join("gt"));
    ok(&["infer", "builtin", "--frames", "0", "--out", s(&gt)]);
    std::fs::create_dir_all(&pred).expect("mkdir");
    let graph = files_under(&gt)
        .into_iter()
        .find(|p| s(p).ends_with(".graph.json"))
        .expect("a graph");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&graph).expect("read")).expect("json");
    let supports = v["supports"].as_array_mut().expect("supports");
    let edge = supports
        .iter()
        .find(|e| e["structural"] != true)
        .cloned()
        .expect("an object's edge");
    supports.extend(std::iter::repeat_n(edge, 700_000));
    std::fs::write(
        pred.join(graph.file_name().expect("name")),
        v.to_string().as_bytes(),
    )
    .expect("write");
    let o = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 300000; exec \"$0\" eval --pred \"$1\" --gt \"$2\"")
        .args([bin_path().as_str(), s(&pred), s(&gt)])
        .output()
        .expect("sh");
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(1), "{msg}");
    assert!(
        msg.contains("a second edge from vertex") && msg.contains("more problems"),
        "{msg}"
    );
    assert!(msg.lines().count() < 60, "{msg}");
}

/// `class-accuracy --json` onto a model file it reads is refused, the shipped models' too
/// (no `--models`, their folder from `SUPPORT_GRAPH_ASSETS`), and leaves the file alone; a
/// judged file that is a pipe is refused at once rather than read forever.
#[test]
fn class_accuracy_never_overwrites_the_models_it_reads_nor_waits_on_a_pipe() {
    let dir = tempfile::tempdir().unwrap();
    let assets = dir.path().join("assets");
    std::fs::create_dir(&assets).unwrap();
    for kind in ["support", "classes", "scenes", "colours", "priors"] {
        let name = format!("{kind}-model.json");
        std::fs::copy(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("assets")
                .join(&name),
            assets.join(&name),
        )
        .unwrap();
    }
    let target = assets.join("colours-model.json");
    let before = std::fs::read(&target).unwrap();
    let o = bin()
        .env("SUPPORT_GRAPH_ASSETS", &assets)
        .args(["class-accuracy", "synth:3:1", "--json", s(&target)])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("refusing to overwrite"), "{}", text(&o));
    assert_eq!(std::fs::read(&target).unwrap(), before);
    let fifo = dir.path().join("judged.csv");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        let out = run_within(
            &["class-accuracy", "synth:3:1", "--supports", s(&fifo)],
            Duration::from_mins(1),
        );
        assert_eq!(out.status.code(), Some(1), "{}", text(&out));
        assert!(text(&out).contains("not a regular file"), "{}", text(&out));
    }
}

/// Numbers that would overflow, hang or write a model that cannot be read back are refused
/// with a message naming the option or the file: a superpixel step past the largest frame
/// side, a generated frame count past the largest dataset, a clutter of a billion, training
/// settings that are not numbers (a NaN penalty or smoothing, no visual words), a scene model
/// whose codebook range runs backwards, and correction counts at the largest integer in an
/// annotation folder's `status.json` (summed without overflowing); and a frame folder's
/// depth that links to a missing file is an error naming it, not a frame without depth; a
/// `truth.json` of another format or a later version is refused, and a support row in it
/// that names no region is said as it is left out.
#[test]
fn numbers_past_their_range_are_refused_or_saturate() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let msg = fails(&[
        "regions",
        "synth:1:1",
        "--source",
        "detections",
        "--superpixel-step",
        "4294967296",
        "--out",
        s(&out),
    ]);
    assert!(msg.contains("--superpixel-step 4294967296"), "{msg}");
    let folder = dir.path().join("gen");
    let msg = run_within(
        &["generate", "--count", "99999999999", s(&folder)],
        Duration::from_secs(30),
    );
    assert_eq!(msg.status.code(), Some(1), "{}", text(&msg));
    assert!(text(&msg).contains("--count 99999999999"), "{}", text(&msg));
    let msg = run_within(
        &["generate", "--count", "1", "--clutter", "1e9", s(&folder)],
        Duration::from_secs(30),
    );
    assert_eq!(msg.status.code(), Some(1), "{}", text(&msg));
    assert!(text(&msg).contains("--clutter"), "{}", text(&msg));
    for bad in [
        ["train", "support", "--l2=NaN"],
        ["train", "priors", "--smoothing=0"],
        ["train", "scenes", "--words=0"],
    ] {
        let model = dir.path().join("m.json");
        let mut args = bad.to_vec();
        args.extend(["--data", "synth:1:2", "--out", s(&model)]);
        let msg = fails(&args);
        assert!(
            msg.contains("--l2, --scene-l2, --smoothing or --words"),
            "{msg}"
        );
        assert!(!model.exists(), "{bad:?} wrote {}", model.display());
    }
    // A scene model whose first codebook's range runs backwards.
    let models = dir.path().join("models");
    std::fs::create_dir(&models).unwrap();
    for kind in ["support", "classes", "scenes", "colours", "priors"] {
        let name = format!("{kind}-model.json");
        std::fs::copy(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("assets")
                .join(&name),
            models.join(&name),
        )
        .unwrap();
    }
    let scenes = models.join("scenes-model.json");
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&scenes).unwrap()).unwrap();
    v["model"]["codebooks"][1]["start"] = serde_json::json!(50);
    v["model"]["codebooks"][1]["end"] = serde_json::json!(10);
    std::fs::write(&scenes, serde_json::to_vec(&v).unwrap()).unwrap();
    let msg = fails(&[
        "infer",
        "synth:1:1",
        "--models",
        s(&models),
        "--out",
        s(&out),
    ]);
    assert!(msg.contains("scene model"), "{msg}");
    // A frame folder's depth.png that links to a missing file.
    #[cfg(unix)]
    {
        let (_, frames) = generated(dir.path(), 1);
        let depth = frames[0].join("depth.png");
        std::fs::remove_file(&depth).unwrap();
        std::os::unix::fs::symlink(dir.path().join("missing.png"), &depth).unwrap();
        let msg = fails(&["info", s(&frames[0])]);
        assert!(msg.contains("depth.png"), "{msg}");
    }
    // A truth.json of another format or a later version is refused; a support row that
    // names no region is said and left out.
    let (_, frames) = generated(&dir.path().join("truth"), 1);
    let truth = frames[0].join("truth.json");
    let original: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&truth).unwrap()).unwrap();
    for (key, value) in [
        ("format", serde_json::json!("x")),
        ("version", serde_json::json!(9)),
    ] {
        let mut t = original.clone();
        t[key] = value;
        std::fs::write(&truth, serde_json::to_vec(&t).unwrap()).unwrap();
        let msg = fails(&["infer", s(&frames[0]), "--out", s(&out)]);
        assert!(msg.contains("truth.json"), "{key}: {msg}");
    }
    let mut t = original.clone();
    let first = t["support_labels"][0][0].clone();
    t["support_labels"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!([first, 9999, 1]));
    std::fs::write(&truth, serde_json::to_vec(&t).unwrap()).unwrap();
    let msg = ok(&["infer", s(&frames[0]), "--out", s(&out)]);
    assert!(msg.contains("9999") && msg.contains("left out"), "{msg}");
    // Correction counts at u64::MAX in status.json.
    let gt = dir.path().join("gt");
    ok(&[
        "infer",
        "synth:1:2",
        "--out",
        s(&out),
        "--truth-out",
        s(&gt),
    ]);
    let ann = dir.path().join("ann");
    std::fs::create_dir(&ann).unwrap();
    for e in std::fs::read_dir(&gt).unwrap() {
        let p = e.unwrap().path();
        if p.to_string_lossy().ends_with(".graph.json") {
            std::fs::copy(&p, ann.join(p.file_name().unwrap())).unwrap();
        }
    }
    let max = u64::MAX;
    std::fs::write(
        ann.join("status.json"),
        format!(
            r#"{{"synth-1-0000":{{"status":"verified","stats":{{"supporter_corrections":{max},"type_corrections":{max},"class_corrections":{max}}}}}}}"#
        ),
    )
    .unwrap();
    let o = run(&["annotations", s(&ann), "--data", "synth:1:2"]);
    assert!(
        !text(&o).contains("panicked"),
        "annotations panicked: {}",
        text(&o)
    );
}

/// Commands given nothing to do say so and fail, rather than print a figure of nothing:
/// `align-accuracy --count 0`, `edit-bench --repeats 0`, `domain-gap` against an empty
/// dataset.
#[test]
fn nothing_to_measure_is_an_error() {
    let msg = fails(&["align-accuracy", "--count", "0"]);
    assert!(msg.contains("--count 0"), "{msg}");
    let msg = fails(&["edit-bench", "synth:1:1", "--repeats", "0"]);
    assert!(msg.contains("--repeats 0"), "{msg}");
    let msg = fails(&["domain-gap", "synth:1:1", "--against", "synth:1:0"]);
    assert!(msg.contains("synth:1:0: no frame"), "{msg}");
}
