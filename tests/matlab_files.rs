//! MAT files: v7.3 as MATLAB writes it, NYUv2's v5 metadata, and NYUv2-layout files.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::nyu_writer::{make_frame, write_nyu_layout};
use support_graph::frame::classes::ClassList;
use support_graph::frame::matlab::{self, MatValue, v73::MatFile73};
use support_graph::frame::nyuv2_mat::NyuMatDataset;
use support_graph::frame::{Dataset, open_dataset};

fn check_value(name: &str, got: &MatValue, want: &serde_json::Value) {
    let class = want["class"].as_str().expect("class");
    assert_eq!(got.class(), class, "{name}: class");
    let dims: Vec<usize> = want["matlab_size"]
        .as_array()
        .expect("size")
        .iter()
        .map(|d| d.as_u64().expect("dim") as usize)
        .collect();
    assert_eq!(got.dims(), dims, "{name}: size");
    match class {
        "char" => assert_eq!(got.text(), want["value"].as_str(), "{name}: text"),
        "cell" => {
            let items = got.items().expect("cell items");
            let want_items = want["value"].as_array().expect("cell values");
            assert_eq!(items.len(), want_items.len(), "{name}: cell length");
            for (i, (g, w)) in items.iter().zip(want_items).enumerate() {
                check_value(&format!("{name}{{{i}}}"), g, w);
            }
        }
        _ => {
            let values = got.numbers().expect("numbers");
            let want_values = want["column_major_values"].as_array().expect("values");
            assert_eq!(values.len(), want_values.len(), "{name}: count");
            for (g, w) in values.iter().zip(want_values) {
                if w.as_str() == Some("nan") {
                    assert!(g.is_nan(), "{name}: expected NaN, got {g}");
                } else {
                    let w = w.as_f64().expect("number");
                    assert!(
                        (g - w).abs() <= 1e-12 * w.abs().max(1.0),
                        "{name}: {g} != {w}"
                    );
                }
            }
        }
    }
}

#[test]
fn v73_reader_reproduces_matlab_written_testfile1() {
    let Some(shared) = common::shared_dir("v73_reader_reproduces_matlab_written_testfile1") else {
        return;
    };
    let dir = shared.join("matlab-v73");
    let expected: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("expected-testfile1.json")).expect("expected json"),
    )
    .expect("parse expected");
    let file = MatFile73::open(&dir.join("testfile1.mat")).expect("open testfile1");
    let vars = expected["testfile1.mat"].as_object().expect("object");
    assert_eq!(vars.len(), 12);
    for (name, want) in vars {
        let got = file
            .variable(name)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        check_value(name, &got, want);
    }
}

#[test]
fn every_matlab_written_file_opens_without_panic() {
    let Some(shared) = common::shared_dir("every_matlab_written_file_opens_without_panic") else {
        return;
    };
    let mut decoded = 0;
    for entry in std::fs::read_dir(shared.join("matlab-v73")).expect("dir") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "mat") {
            assert_eq!(
                matlab::detect_version(&path).expect("version"),
                matlab::MatVersion::V73
            );
            let file = MatFile73::open(&path).expect("open");
            for name in file.variable_names().expect("names") {
                // Complex numbers and objects are not supported: an error, never a panic.
                if file.variable(&name).is_ok() {
                    decoded += 1;
                }
            }
        }
    }
    assert!(decoded > 10, "only {decoded} variables decoded");
}

#[test]
fn splits_give_795_train_and_654_test_indices() {
    let Some(shared) = common::shared_dir("splits_give_795_train_and_654_test_indices") else {
        return;
    };
    let path = shared.join("nyuv2/h-0-0-nyuv2-meta-data/splits.mat");
    let train = matlab::read_variable(&path, "trainNdxs").expect("trainNdxs");
    let test = matlab::read_variable(&path, "testNdxs").expect("testNdxs");
    let (train, test) = (train.numbers().expect("n"), test.numbers().expect("n"));
    assert_eq!(train.len(), 795);
    assert_eq!(test.len(), 654);
    let mut all: Vec<u32> = train.iter().chain(test).map(|&v| v as u32).collect();
    all.sort_unstable();
    all.dedup();
    assert_eq!(
        all.len(),
        1449,
        "train and test are disjoint and cover 1..1449"
    );
    assert_eq!((all[0], all[1448]), (1, 1449));
    assert!(test.contains(&433.0) && test.contains(&464.0));
}

#[test]
fn coca_support_lists_decode_as_structs_of_char() {
    let Some(shared) = common::shared_dir("coca_support_lists_decode_as_structs_of_char") else {
        return;
    };
    let path =
        shared.join("nyuv2/maandaan-COCA_GI16/data/training/SUNRGBD/bedroom_support_labels_v2.mat");
    let v = matlab::read_variable(&path, "semantic_support_labels").expect("read");
    assert_eq!(v.len(), 383);
    let mut rows = 0;
    let mut below = 0;
    for k in 0..v.len() {
        let rel = v.field(k, "support_rel").expect("support_rel");
        for r in 0..rel.len() {
            if let (Some(t), Some(_s)) = (rel.field(r, "type"), rel.field(r, "supporting")) {
                rows += 1;
                if t.numbers().is_some_and(|n| n.first() == Some(&1.0)) {
                    below += 1;
                }
            }
        }
    }
    assert!(rows >= 5800, "{rows} rows");
    assert_eq!(below, 5057);
}

fn names() -> Vec<String> {
    // The first five of NYUv2's 894 names, as the class list has them.
    ClassList::builtin()
        .nyu894
        .iter()
        .take(5)
        .map(|c| c.name.clone())
        .collect()
}

#[test]
fn nyu_layout_file_round_trips_frame_by_frame() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("nyu_small.mat");
    let (w, h) = (40, 30);
    let names = names();
    assert_eq!(names.len(), 5, "class list lacks the 894 names");
    let frames: Vec<_> = (0..3).map(|k| make_frame(k, w, h, names.len())).collect();
    write_nyu_layout(&path, &frames, w, h, &names);

    let file = MatFile73::open(&path).expect("open written file");
    assert_eq!(file.dims("images").expect("dims"), vec![h, w, 3, 3]);
    assert_eq!(
        file.variable("names").expect("names").cell_texts(),
        Some(names.clone())
    );

    let ds = open_dataset(&path).expect("open dataset");
    assert_eq!(ds.len(), 3);
    let classes = ClassList::builtin();
    for (k, want) in frames.iter().enumerate() {
        let f = ds.load(k).expect("load");
        assert_eq!((f.width(), f.height()), (w as u32, h as u32));
        assert_eq!(f.rgb.as_raw(), &want.rgb, "frame {k}: rgb");
        for (i, (&got, &raw)) in f.depth.metres.iter().zip(&want.raw_depth).enumerate() {
            if raw == 0.0 {
                assert!(
                    got.is_nan(),
                    "frame {k} pixel {i}: missing depth must be NaN"
                );
            } else {
                assert_eq!(got, raw, "frame {k} pixel {i}: depth");
            }
        }
        let labels = f.labels.as_ref().expect("labels");
        for (&got, &l894) in labels.values.iter().zip(&want.labels) {
            assert_eq!(Some(got), classes.working_of_nyu894(l894));
        }
        let inst = f.instances.as_ref().expect("instances");
        assert!(!inst.derived);
        assert_eq!(
            inst.map.values.iter().filter(|&&v| v == 0).count(),
            want.instances.iter().filter(|&&v| v == 0).count()
        );
        let scene = classes.scene_types[f.scene_type.expect("scene type")].clone();
        let want_scene = if want.scene_type == "playroom" {
            "other"
        } else {
            &want.scene_type
        };
        assert_eq!(scene, want_scene);
    }
    let filled =
        NyuMatDataset::open_with(&path, support_graph::frame::nyuv2_mat::DepthSource::Filled)
            .expect("open filled");
    assert_eq!(filled.load(1).expect("load").depth.metres, frames[1].depth);
}

#[test]
fn bad_mat_files_give_errors_that_name_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h) = (16, 12);
    let names = names();
    let frames: Vec<_> = (0..2).map(|k| make_frame(k, w, h, names.len())).collect();
    let good = dir.path().join("good.mat");
    write_nyu_layout(&good, &frames, w, h, &names);
    let bytes = std::fs::read(&good).expect("read");

    // Truncated at several places, and corrupted in the middle.
    for cut in [10, 200, 600, bytes.len() / 2, bytes.len() - 10] {
        let p = dir.path().join(format!("cut{cut}.mat"));
        std::fs::write(&p, &bytes[..cut]).expect("write");
        let result = open_dataset(&p).and_then(|d| d.load(1).map(|_| ()));
        let err = result.expect_err("truncated file must fail").to_string();
        assert!(
            err.contains(&format!("cut{cut}.mat")),
            "error names the file: {err}"
        );
    }
    let mut corrupt = bytes.clone();
    for b in corrupt.iter_mut().skip(bytes.len() / 3).take(400) {
        *b ^= 0x5a;
    }
    let p = dir.path().join("corrupt.mat");
    std::fs::write(&p, &corrupt).expect("write");
    if let Err(e) = open_dataset(&p).and_then(|d| d.load(0).map(|_| ()).and(d.load(1).map(|_| ())))
    {
        assert!(e.to_string().contains("corrupt.mat"), "{e}");
    }
    // Out of range.
    let ds = open_dataset(&good).expect("open");
    let err = ds.load(2).expect_err("index 2 of 2").to_string();
    assert!(
        err.contains("out of range") && err.contains("good.mat"),
        "{err}"
    );
    // Missing.
    let err = open_dataset(&dir.path().join("missing.mat"))
        .err()
        .expect("missing file")
        .to_string();
    assert!(err.contains("missing.mat"), "{err}");
    // Not a MAT file at all.
    let p = dir.path().join("text.mat");
    std::fs::write(&p, b"hello, this is not MATLAB").expect("write");
    let err = open_dataset(&p).err().expect("text").to_string();
    assert!(err.contains("text.mat"), "{err}");
    // A v5 truncated file.
    if let Some(shared) = common::shared_dir("bad_mat_files (v5 part)") {
        let src =
            std::fs::read(shared.join("nyuv2/h-0-0-nyuv2-meta-data/splits.mat")).expect("splits");
        for cut in [100, 130, 500, src.len() - 1] {
            let p = dir.path().join(format!("splits{cut}.mat"));
            std::fs::write(&p, &src[..cut]).expect("write");
            let err = matlab::read_all(&p).expect_err("truncated v5").to_string();
            assert!(err.contains(&format!("splits{cut}.mat")), "{err}");
        }
    }
}

/// A deflate bomb (256 MiB and one byte of zeros in a compressed element of a quarter of a
/// MiB) is refused with its size, not inflated into memory without bound.
#[test]
fn a_compressed_element_that_inflates_past_the_bound_is_refused() {
    use std::io::Write;
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    let zeros = vec![0_u8; 1 << 20];
    for _ in 0..256 {
        z.write_all(&zeros).expect("deflate");
    }
    z.write_all(&[0]).expect("deflate");
    let data = z.finish().expect("deflate");
    let mut bytes = vec![b' '; 116];
    bytes[..10].copy_from_slice(b"MATLAB 5.0");
    bytes.extend([0_u8; 8]);
    bytes.extend(0x0100_u16.to_le_bytes());
    bytes.extend(b"IM");
    bytes.extend(15_u32.to_le_bytes());
    bytes.extend(u32::try_from(data.len()).expect("size").to_le_bytes());
    bytes.extend(&data);
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("bomb.mat");
    std::fs::write(&p, &bytes).expect("write");
    let e = matlab::read_variable(&p, "trainNdxs").expect_err("a bomb must fail");
    let msg = e.to_string();
    assert!(msg.contains("bomb.mat") && msg.contains("256 MiB"), "{msg}");
}
