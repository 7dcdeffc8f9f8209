//! Writes small files in the layout of NYUv2's `nyu_depth_v2_labeled.mat` (MATLAB v7.3): a
//! 512-byte MATLAB header, then HDF5 with MATLAB's reversed dimensions, gzip-compressed
//! chunks (one per frame and channel), `MATLAB_class` attributes, and cells of char as object
//! references into `#refs#`. Used by tests and the loading benchmark.

#![allow(
    dead_code,
    clippy::missing_panics_doc,
    clippy::expect_used,
    clippy::unwrap_used
)]

use std::path::Path;

use hdf5_writer::{
    AttributeBuilder, DatasetBuilder, Datatype, FILTER_DEFLATE, FilterDescription, Hdf5Builder,
    Hdf5Writer, ReferenceType, WriteOptions,
};

/// One frame's content, row-major, as the test wants it back.
#[derive(Clone, Debug)]
pub struct TestFrame {
    pub rgb: Vec<u8>,
    pub depth: Vec<f32>,
    pub raw_depth: Vec<f32>,
    pub labels: Vec<u16>,
    pub instances: Vec<u8>,
    pub scene_type: String,
    /// The scene's name (`scenes`), such as `bedroom_0001`.
    pub scene: String,
}

/// A deterministic frame of `w x h` whose pixels depend on `k`.
pub fn make_frame(k: usize, w: usize, h: usize, n_names: usize) -> TestFrame {
    let mut f = TestFrame {
        rgb: Vec::with_capacity(w * h * 3),
        depth: Vec::with_capacity(w * h),
        raw_depth: Vec::with_capacity(w * h),
        labels: Vec::with_capacity(w * h),
        instances: Vec::with_capacity(w * h),
        scene_type: ["bedroom", "kitchen", "playroom"][k % 3].to_owned(),
        scene: String::new(),
    };
    f.scene = format!("{}_{:04}", f.scene_type, k + 1);
    // Sensor-like noise keeps the data from compressing to nothing, so that file sizes are
    // closer to the real file's.
    let mut state = 0x9e37_79b9_7f4a_7c15_u64 ^ (k as u64).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    let mut noise = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for y in 0..h {
        for x in 0..w {
            let r = noise();
            let v = ((x * 7 + y * 13 + k * 31) % 240 + (r % 16) as usize) % 256;
            f.rgb
                .extend_from_slice(&[v as u8, (v / 2) as u8, (255 - v) as u8]);
            let d = 1.0 + (x + y + k) as f32 / (w + h) as f32 + ((r >> 8) % 1000) as f32 * 1e-5;
            f.depth.push(d);
            f.raw_depth.push(if (x + 3 * y + k).is_multiple_of(5) {
                0.0
            } else {
                d
            });
            f.labels.push(if y < h / 4 {
                0
            } else {
                ((x / 8 + k) % n_names) as u16 + 1
            });
            f.instances
                .push(if y < h / 4 { 0 } else { (x / 16 % 3) as u8 + 1 });
        }
    }
    f
}

fn class_attr(class: &str) -> AttributeBuilder {
    AttributeBuilder::fixed_string("MATLAB_class", class)
}

fn deflate() -> FilterDescription {
    FilterDescription {
        id: FILTER_DEFLATE,
        name: None,
        client_data: vec![3],
    }
}

/// MATLAB order of an `h x w x c` frame stack: element (r, c, ch, k) at HDF5 index
/// [k][ch][c][r].
fn stack<T: Copy>(
    frames: &[TestFrame],
    w: usize,
    h: usize,
    ch: usize,
    get: impl Fn(&TestFrame) -> &[T],
) -> Vec<T> {
    let mut out = Vec::with_capacity(frames.len() * w * h * ch);
    for f in frames {
        let data = get(f);
        for c in 0..ch {
            for x in 0..w {
                for y in 0..h {
                    out.push(data[(y * w + x) * ch + c]);
                }
            }
        }
    }
    out
}

fn char_dataset(name: &str, text: &str) -> DatasetBuilder {
    let units: Vec<u16> = text.encode_utf16().collect();
    DatasetBuilder::typed_data(name, vec![units.len() as u64, 1], &units)
        .expect("char data")
        .attribute(class_attr("char"))
        .attribute(AttributeBuilder::scalar("MATLAB_int_decode", 2_i32).expect("attr"))
}

fn ref_dataset(name: &str, addresses: &[u64]) -> DatasetBuilder {
    let raw: Vec<u8> = addresses.iter().flat_map(|a| a.to_le_bytes()).collect();
    DatasetBuilder::new(
        name,
        Datatype::Reference {
            ref_type: ReferenceType::Object,
            size: 8,
        },
        vec![1, addresses.len() as u64],
    )
    .raw_data(raw)
    .attribute(class_attr("cell"))
}

fn build(
    frames: &[TestFrame],
    w: usize,
    h: usize,
    names: &[String],
    addr: &dyn Fn(&str) -> u64,
) -> Vec<u8> {
    let n = frames.len() as u64;
    let (w64, h64) = (w as u64, h as u64);
    let mut b = Hdf5Builder::new();
    b = b.dataset(
        DatasetBuilder::typed_data(
            "images",
            vec![n, 3, w64, h64],
            &stack(frames, w, h, 3, |f| &f.rgb),
        )
        .expect("images")
        .chunked(vec![1, 1, w64, h64])
        .filter(deflate())
        .attribute(class_attr("uint8")),
    );
    for (var, raw) in [("depths", false), ("rawDepths", true)] {
        let data = stack(
            frames,
            w,
            h,
            1,
            |f| if raw { &f.raw_depth } else { &f.depth },
        );
        b = b.dataset(
            DatasetBuilder::typed_data(var, vec![n, w64, h64], &data)
                .expect("depths")
                .chunked(vec![1, w64, h64])
                .filter(deflate())
                .attribute(class_attr("single")),
        );
    }
    b = b.dataset(
        DatasetBuilder::typed_data(
            "labels",
            vec![n, w64, h64],
            &stack(frames, w, h, 1, |f| &f.labels),
        )
        .expect("labels")
        .chunked(vec![1, w64, h64])
        .filter(deflate())
        .attribute(class_attr("uint16")),
    );
    b = b.dataset(
        DatasetBuilder::typed_data(
            "instances",
            vec![n, w64, h64],
            &stack(frames, w, h, 1, |f| &f.instances),
        )
        .expect("instances")
        .chunked(vec![1, w64, h64])
        .filter(deflate())
        .attribute(class_attr("uint8")),
    );
    // `scenes` before the variables the reader opens first, so that a truncated file
    // cuts into those.
    let mut scene_name_refs = Vec::new();
    for (k, f) in frames.iter().enumerate() {
        let path = format!("#refs#/c{k}");
        b = b.dataset(char_dataset(&path, &f.scene));
        scene_name_refs.push(addr(&path));
    }
    b = b.dataset(ref_dataset("scenes", &scene_name_refs));
    let mut name_refs = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let path = format!("#refs#/n{i}");
        b = b.dataset(char_dataset(&path, name));
        name_refs.push(addr(&path));
    }
    b = b.dataset(ref_dataset("names", &name_refs));
    let mut scene_refs = Vec::new();
    for (k, f) in frames.iter().enumerate() {
        let path = format!("#refs#/s{k}");
        b = b.dataset(char_dataset(&path, &f.scene_type));
        scene_refs.push(addr(&path));
    }
    b = b.dataset(ref_dataset("sceneTypes", &scene_refs));
    let plan = b.into_plan().expect("plan");
    Hdf5Writer::new(std::io::Cursor::new(Vec::new()), WriteOptions::default())
        .finish(plan)
        .expect("encode")
        .into_inner()
}

/// The MATLAB v7.3 header: 116 bytes of text, 8 of subsystem offset, version and endian
/// marks, padded to the 512-byte user block.
fn matlab_header() -> Vec<u8> {
    let mut head = "MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Sat Dec 12 00:00:00 2026 HDF5 schema 1.00 .".as_bytes().to_vec();
    head.resize(116, b' ');
    head.extend_from_slice(&[0; 8]);
    head.extend_from_slice(&[0x00, 0x02]);
    head.extend_from_slice(b"IM");
    head.resize(512, 0);
    head
}

/// Writes `frames` (each `w x h`) with 894-class `names` to `path`.
pub fn write_nyu_layout(path: &Path, frames: &[TestFrame], w: usize, h: usize, names: &[String]) {
    // Object references hold addresses that are known only once the file is laid out; the
    // layout does not depend on their values, so lay it out once with zeros, look the
    // addresses up, and write it again.
    let first = build(frames, w, h, names, &|_| 0);
    let file = hdf5_reader::Hdf5File::from_bytes(&first).expect("reread");
    let refs = file.group("#refs#").expect("#refs#");
    let (_, datasets) = refs.members().expect("members");
    let table: std::collections::HashMap<String, u64> = datasets
        .iter()
        .map(|d| (format!("#refs#/{}", d.name()), d.address()))
        .collect();
    let second = build(frames, w, h, names, &|p| table[p]);
    assert_eq!(first.len(), second.len(), "layout changed between passes");
    let mut out = matlab_header();
    out.extend_from_slice(&second);
    std::fs::write(path, out).expect("write test file");
}
