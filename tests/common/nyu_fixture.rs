//! A NYUv2 fixture of generated rooms: the three files a user of the real dataset holds
//! (`nyu_depth_v2_labeled.mat`, Silberman et al.'s `support_labels.mat`, `splits.mat`), in the
//! real files' layout, plus the same rooms as a folder dataset with the same ground truth, so
//! that the `.mat` route and the folder route can be compared frame by frame.
//!
//! - The labeled file: `images` uint8 H x W x 3 x N, `depths` single (holes filled),
//!   `rawDepths` single (holes 0), `labels` uint16 894-class ids (each working class written as
//!   one 894-class name of that class, by its position in `names`), `instances` uint8 numbered
//!   within each 894-class label, 1..k, in a seeded random order (so that numbering by first
//!   appearance differs from the toolbox's sorted order), `names` 894 x 1, `sceneTypes` and
//!   `scenes` N x 1 cells of char.
//! - `support_labels.mat`: MATLAB v5 (compressed, as MATLAB saves it), `supportLabels` an
//!   N x 1 cell of K x 3 double matrices, rows `[supported, supporter, type]` over the
//!   toolbox's region numbers (the distinct `(label, instance)` pairs of the frame without
//!   `(0, 0)`, sorted ascending, label first; region k is the k-th pair). Floor rows
//!   `[floor, 0, 0]`, hidden supporters `-1`, and for a few regions a second row naming a
//!   second supporter (a prop standing on furniture near a wall also leans on that wall:
//!   `[prop, wall, 2]`, right after its first row).
//! - `splits.mat`: `trainNdxs` and `testNdxs`, column vectors of 1-based indices, class double
//!   stored as uint16 and compressed, as in the real file. Frame k (1-based) is in the test
//!   split when k % 3 == 2 (8 frames: 5 train, 3 test).
//! - `folder/NNNN/`: each room as `support-graph generate --seed SEED --count COUNT` writes it
//!   (folder NNNN is 0-based frame NNNN), with the same second rows added to `truth.json` over
//!   the folder's instance ids; `folder-train/` and `folder-test/` hold the frames of each split
//!   (hard links where the file system allows).

#![allow(
    dead_code,
    clippy::missing_panics_doc,
    clippy::expect_used,
    clippy::unwrap_used
)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use support_graph::frame::classes::{ClassList, StructureClass};
use support_graph::synth::rng::Rng;
use support_graph::synth::{self, GroundTruth, SynthConfig};

use super::mat_v5::{Storage, V5Value, v5_file};
use super::nyu_writer::{TestFrame, write_nyu_layout};

/// One region of a fixture frame, in the toolbox's numbering.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FixtureRegion {
    /// The toolbox's region number (1-based).
    pub region: u16,
    /// Working class name.
    pub class: String,
    /// Instance id in the folder dataset (`instances.png`, `truth.json`).
    pub instance: u16,
    /// 894-class id in the labeled file (position in `names`, 1-based).
    pub label: u16,
    /// Instance number within that label in the labeled file.
    pub label_instance: u8,
}

/// What one frame of the fixture holds.
#[derive(Clone, Debug)]
pub struct FixtureFrame {
    /// Folder name in the folder dataset (`0000`, ...).
    pub folder: String,
    /// Program scene type name.
    pub scene_type: String,
    /// The NYUv2 scene type written to `sceneTypes`.
    pub nyu_scene_type: String,
    /// The frame's regions, by region number: `regions[k - 1].region == k`.
    pub regions: Vec<FixtureRegion>,
    /// `supportLabels{k}`: rows over region numbers, in file order.
    pub support_rows: Vec<[i32; 3]>,
    /// `truth.json`'s `support_labels`: the same rows over the folder's instance ids.
    pub truth_rows: Vec<[i32; 3]>,
    /// The regions given a second row (a second supporter), by region number.
    pub second_supporters: Vec<u16>,
    /// The frame's ground truth as written to `truth.json`.
    pub truth: GroundTruth,
}

impl FixtureFrame {
    /// The region with toolbox number `region`.
    #[must_use]
    pub fn region(&self, region: i32) -> Option<&FixtureRegion> {
        let k = usize::try_from(region).ok()?.checked_sub(1)?;
        self.regions.get(k)
    }

    /// The toolbox's region number of folder instance `instance`.
    #[must_use]
    pub fn region_of_instance(&self, instance: u16) -> Option<u16> {
        self.regions
            .iter()
            .find(|r| r.instance == instance)
            .map(|r| r.region)
    }
}

/// The files of a fixture and what they hold.
#[derive(Clone, Debug)]
pub struct Fixture {
    pub dir: PathBuf,
    /// `nyu_depth_v2_labeled.mat`.
    pub labeled: PathBuf,
    /// `support_labels.mat`.
    pub support: PathBuf,
    /// `splits.mat`.
    pub splits: PathBuf,
    /// The folder dataset of all frames (`folder/NNNN`).
    pub folder: PathBuf,
    /// The folder datasets of the train and the test split.
    pub folder_train: PathBuf,
    pub folder_test: PathBuf,
    pub seed: u64,
    pub width: usize,
    pub height: usize,
    pub frames: Vec<FixtureFrame>,
    /// 0-based frame positions of each split, ascending.
    pub train: Vec<usize>,
    pub test: Vec<usize>,
    /// How many frames the support rows are rotated by against the frames (0: they match;
    /// `k`: `supportLabels{i}` holds the rows of frame `i + k`, modulo the count).
    pub support_rotation: usize,
}

/// The 894-class id written for each working class: one of the 894 names of the working
/// class's own 40 class (the 40 class of the same name, spaces aside, else the first it
/// merges), the one of the working class's name where there is one, else the first.
#[must_use]
pub fn nyu894_of_working(classes: &ClassList) -> BTreeMap<u16, u16> {
    let squash = |n: &str| n.replace(' ', "");
    let mut out = BTreeMap::new();
    for w in &classes.working {
        let mut nyu40: Vec<&support_graph::frame::classes::Nyu40Class> =
            classes.nyu40.iter().filter(|c| c.working == w.id).collect();
        nyu40.sort_by_key(|c| (squash(&c.name) != squash(&w.name), c.id));
        let pick = nyu40.iter().find_map(|c40| {
            let names: Vec<_> = classes
                .nyu894
                .iter()
                .filter(|c| c.nyu40 == c40.id)
                .collect();
            names
                .iter()
                .find(|c| c.name == w.name)
                .or(names.first())
                .map(|c| c.id)
        });
        if let Some(id) = pick {
            out.insert(w.id, id);
        }
    }
    out
}

/// The NYUv2 scene type name written for a program scene type: the same name where NYUv2 has
/// it, else the first NYUv2 scene type that maps to it.
#[must_use]
pub fn nyu_scene_type_of(classes: &ClassList, scene_type: &str) -> String {
    let index = classes
        .scene_type_index(scene_type)
        .unwrap_or(classes.scene_types.len() - 1);
    classes
        .nyu_scene_types
        .iter()
        .find(|s| s.name == scene_type && s.scene_type == index)
        .or_else(|| {
            classes
                .nyu_scene_types
                .iter()
                .find(|s| s.scene_type == index)
        })
        .map_or_else(|| "other".to_owned(), |s| s.name.clone())
}

/// The toolbox's region numbering, computed here independently of the library: the distinct
/// `(label, instance)` pairs without `(0, 0)`, sorted ascending; region k is the k-th pair.
/// Returns the region number of each pixel (0 for `(0, 0)`).
#[must_use]
pub fn toolbox_regions(labels: &[u16], instances: &[u8]) -> Vec<u16> {
    let pairs: std::collections::BTreeSet<(u16, u8)> = labels
        .iter()
        .zip(instances)
        .map(|(&l, &i)| (l, i))
        .filter(|&p| p != (0, 0))
        .collect();
    let number: BTreeMap<(u16, u8), u16> = pairs.into_iter().zip(1..).collect();
    labels
        .iter()
        .zip(instances)
        .map(|(&l, &i)| number.get(&(l, i)).copied().unwrap_or(0))
        .collect()
}

/// Smallest distance between two boxes (0 where they touch or overlap).
fn box_gap(a: ([f64; 3], [f64; 3]), b: ([f64; 3], [f64; 3])) -> f64 {
    (0..3)
        .map(|k| (a.0[k] - b.1[k]).max(b.0[k] - a.1[k]).max(0.0))
        .fold(0.0_f64, f64::hypot)
}

/// A prop standing on visible furniture within this distance of a visible wall also leans
/// on the wall.
const LEANS_ON_WALL: f64 = 0.3;
/// At most this many second supporters a frame.
const SECOND_ROWS_PER_FRAME: usize = 2;

/// Second rows `[prop, wall, 2]` over instance ids for a frame's truth: props on visible
/// furniture (from below) closest to a visible wall, within [`LEANS_ON_WALL`].
fn second_rows(truth: &GroundTruth, classes: &ClassList) -> Vec<[i32; 3]> {
    let structure = |class: &str| classes.structure_of(classes.working_id(class).unwrap_or(0));
    let by_instance: BTreeMap<u16, &synth::ObjectTruth> =
        truth.objects.iter().map(|o| (o.instance, o)).collect();
    let walls: Vec<&synth::ObjectTruth> =
        truth.objects.iter().filter(|o| o.class == "wall").collect();
    let mut candidates = Vec::new();
    for o in &truth.objects {
        if structure(&o.class) != StructureClass::Prop
            || o.support_type != Some(synth::layout::SupportType::Below)
        {
            continue;
        }
        let Some(under) = by_instance.get(&o.supporter) else {
            continue;
        };
        if structure(&under.class) != StructureClass::Furniture {
            continue;
        }
        let nearest = walls
            .iter()
            .map(|w| {
                (
                    box_gap((o.box_min, o.box_max), (w.box_min, w.box_max)),
                    w.instance,
                )
            })
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((gap, wall)) = nearest
            && gap < LEANS_ON_WALL
        {
            candidates.push((gap, o.instance, wall));
        }
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    candidates
        .into_iter()
        .take(SECOND_ROWS_PER_FRAME)
        .map(|(_, o, w)| [i32::from(o), i32::from(w), 2])
        .collect()
}

/// `rows` with each of `extra` inserted right after the first row of its supported object.
fn with_second_rows(rows: &[[i32; 3]], extra: &[[i32; 3]]) -> Vec<[i32; 3]> {
    let mut out = Vec::with_capacity(rows.len() + extra.len());
    for row in rows {
        out.push(*row);
        out.extend(extra.iter().filter(|e| e[0] == row[0]));
    }
    out
}

/// NYU's in-painted depth stands in as the raw depth with each hole filled from the nearest
/// valid pixel of its row (rows with none take the nearest filled row).
fn fill_depth(raw: &[f32], w: usize, h: usize) -> Vec<f32> {
    let mut out = raw.to_vec();
    let mut filled_rows = vec![false; h];
    for y in 0..h {
        let row = &raw[y * w..(y + 1) * w];
        let valid: Vec<usize> = (0..w).filter(|&x| row[x] > 0.0).collect();
        if valid.is_empty() {
            continue;
        }
        filled_rows[y] = true;
        let mut next = 0;
        for x in 0..w {
            while next + 1 < valid.len() && valid[next + 1] <= x {
                next += 1;
            }
            let a = valid[next];
            let b = valid.get(next + 1).copied().unwrap_or(a);
            let src = if x.abs_diff(a) <= x.abs_diff(b) { a } else { b };
            out[y * w + x] = row[src];
        }
    }
    for y in 0..h {
        if filled_rows[y] {
            continue;
        }
        let src = (0..h)
            .filter(|&r| filled_rows[r])
            .min_by_key(|&r| r.abs_diff(y));
        for x in 0..w {
            out[y * w + x] = src.map_or(1.0, |r| out[r * w + x]);
        }
    }
    out
}

/// Frame k (0-based) is in the test split when (k + 1) % 3 == 2.
fn in_test(k: usize) -> bool {
    (k + 1) % 3 == 2
}

fn link_or_copy(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("split folder");
    for entry in std::fs::read_dir(from).expect("frame folder") {
        let entry = entry.expect("entry");
        let target = to.join(entry.file_name());
        if std::fs::hard_link(entry.path(), &target).is_err() {
            std::fs::copy(entry.path(), &target).expect("copy");
        }
    }
}

fn support_file(path: &Path, frames: &[FixtureFrame], rotation: usize) {
    let n = frames.len();
    let rows: Vec<Vec<[i32; 3]>> = (0..n)
        .map(|k| frames[(k + rotation) % n].support_rows.clone())
        .collect();
    write_support_labels(path, &rows);
}

/// Writes `support_labels.mat` in Silberman et al.'s format (as the fixture does) with the
/// given rows per frame: for variants of a fixture's support labels.
pub fn write_support_labels(path: &Path, frames: &[Vec<[i32; 3]>]) {
    let n = frames.len();
    let items = (0..n)
        .map(|k| {
            let rows = &frames[k];
            let mut values = Vec::with_capacity(rows.len() * 3);
            for c in 0..3 {
                values.extend(rows.iter().map(|r| f64::from(r[c])));
            }
            V5Value::Double {
                rows: rows.len(),
                cols: 3,
                values,
                storage: Storage::Int16,
            }
        })
        .collect();
    let bytes = v5_file(
        &[(
            "supportLabels",
            V5Value::Cell {
                rows: n,
                cols: 1,
                items,
            },
        )],
        true,
    );
    std::fs::write(path, bytes).expect("write support_labels.mat");
}

pub fn splits_file(path: &Path, train: &[usize], test: &[usize]) {
    let column = |ks: &[usize]| {
        V5Value::column(
            ks.iter().map(|&k| (k + 1) as f64).collect(),
            Storage::Uint16,
        )
    };
    let bytes = v5_file(
        &[("trainNdxs", column(train)), ("testNdxs", column(test))],
        true,
    );
    std::fs::write(path, bytes).expect("write splits.mat");
}

/// Generates `count` rooms of stream `seed` (the rooms of `synth:SEED:COUNT` and of
/// `support-graph generate --seed SEED --count COUNT`, at 640 x 480) and writes them to `dir`
/// as the three NYUv2 files and as a folder dataset (see the module's documentation).
#[must_use]
pub fn write_fixture(dir: &Path, seed: u64, count: usize) -> Fixture {
    let classes = ClassList::builtin();
    let cfg = SynthConfig::default();
    let (w, h) = (cfg.width as usize, cfg.height as usize);
    let label_of = nyu894_of_working(classes);
    let names: Vec<String> = classes.nyu894.iter().map(|c| c.name.clone()).collect();
    assert_eq!(names.len(), 894, "the class list lacks NYUv2's 894 names");
    let folder = dir.join("folder");
    let mut frames = Vec::with_capacity(count);
    let mut written = Vec::with_capacity(count);
    for k in 0..count {
        let mut generated = synth::generate(seed, k, &cfg);
        let extra = second_rows(&generated.truth, classes);
        generated.truth.support_labels = with_second_rows(&generated.truth.support_labels, &extra);
        let name = format!("{k:04}");
        let frame_dir = folder.join(&name);
        synth::write(&generated, &frame_dir).expect("write frame folder");
        // The labeled file holds exactly what the folder holds (depth in whole millimetres).
        let frame = support_graph::frame::folder::read_frame(&frame_dir).expect("read back");
        let labels = frame.labels.as_ref().expect("labels");
        let instances = &frame.instances.as_ref().expect("instances").map;

        // Each object's 894-class label, and its number within that label in a seeded
        // random order.
        let mut class_of_instance: BTreeMap<u16, u16> = BTreeMap::new();
        for (&i, &c) in instances.values.iter().zip(&labels.values) {
            assert_eq!(
                i == 0,
                c == 0,
                "frame {name}: a labelled pixel without instance"
            );
            if i != 0 {
                let before = class_of_instance.insert(i, c);
                assert!(
                    before.is_none_or(|b| b == c),
                    "instance {i} has two classes"
                );
            }
        }
        let mut by_label: BTreeMap<u16, Vec<u16>> = BTreeMap::new();
        for (&i, &c) in &class_of_instance {
            let label = *label_of.get(&c).expect("an 894-class name for each class");
            by_label.entry(label).or_default().push(i);
        }
        let mut rng = Rng::for_item(seed ^ 0x006e_7975_7632, k as u64);
        let mut pair_of: BTreeMap<u16, (u16, u8)> = BTreeMap::new();
        for (&label, insts) in &by_label {
            let mut order = insts.clone();
            for j in (1..order.len()).rev() {
                order.swap(j, rng.int(0, j));
            }
            for (n, &i) in order.iter().enumerate() {
                pair_of.insert(i, (label, u8::try_from(n + 1).expect("under 256 a label")));
            }
        }
        let mut sorted: Vec<(u16, u8, u16)> =
            pair_of.iter().map(|(&i, &(l, n))| (l, n, i)).collect();
        sorted.sort_unstable();
        let regions: Vec<FixtureRegion> = sorted
            .iter()
            .zip(1_u16..)
            .map(
                |(&(label, label_instance, instance), region)| FixtureRegion {
                    region,
                    class: classes
                        .working_name(class_of_instance[&instance])
                        .to_owned(),
                    instance,
                    label,
                    label_instance,
                },
            )
            .collect();
        let region_of: BTreeMap<u16, i32> = regions
            .iter()
            .map(|r| (r.instance, i32::from(r.region)))
            .collect();
        let truth_rows = generated.truth.support_labels.clone();
        let support_rows: Vec<[i32; 3]> = truth_rows
            .iter()
            .map(|&[a, b, t]| {
                let a = region_of[&u16::try_from(a).expect("instance id")];
                let b = match (b, t) {
                    (0, 0) => 0,
                    (0, _) => -1,
                    (b, _) => region_of[&u16::try_from(b).expect("instance id")],
                };
                [a, b, t]
            })
            .collect();
        let second_supporters = extra
            .iter()
            .map(|e| regions[region_of[&(e[0] as u16)] as usize - 1].region)
            .collect();

        let raw_depth: Vec<f32> = frame
            .depth
            .metres
            .iter()
            .map(|&m| if m.is_finite() && m > 0.0 { m } else { 0.0 })
            .collect();
        let scene_type = generated.truth.scene_type.clone();
        let nyu_scene_type = nyu_scene_type_of(classes, &scene_type);
        written.push(TestFrame {
            rgb: frame.rgb.as_raw().clone(),
            depth: fill_depth(&raw_depth, w, h),
            raw_depth,
            labels: instances
                .values
                .iter()
                .map(|&i| if i == 0 { 0 } else { pair_of[&i].0 })
                .collect(),
            instances: instances
                .values
                .iter()
                .map(|&i| if i == 0 { 0 } else { pair_of[&i].1 })
                .collect(),
            scene_type: nyu_scene_type.clone(),
            scene: format!("{nyu_scene_type}_{:04}", k + 1),
        });
        frames.push(FixtureFrame {
            folder: name,
            scene_type,
            nyu_scene_type,
            regions,
            support_rows,
            truth_rows,
            second_supporters,
            truth: generated.truth,
        });
    }
    let labeled = dir.join("nyu_depth_v2_labeled.mat");
    write_nyu_layout(&labeled, &written, w, h, &names);
    drop(written);
    let support = dir.join("support_labels.mat");
    support_file(&support, &frames, 0);
    let (test, train): (Vec<usize>, Vec<usize>) = (0..count).partition(|&k| in_test(k));
    let splits = dir.join("splits.mat");
    splits_file(&splits, &train, &test);
    let (folder_train, folder_test) = (dir.join("folder-train"), dir.join("folder-test"));
    for (split, ks) in [(&folder_train, &train), (&folder_test, &test)] {
        for &k in ks {
            let name = &frames[k].folder;
            link_or_copy(&folder.join(name), &split.join(name));
        }
    }
    Fixture {
        dir: dir.to_path_buf(),
        labeled,
        support,
        splits,
        folder,
        folder_train,
        folder_test,
        seed,
        width: w,
        height: h,
        frames,
        train,
        test,
        support_rotation: 0,
    }
}

/// The fixture's three NYUv2 files in `dir`, with the support labels rotated by one frame
/// against the frames: `supportLabels{i}` holds the rows of frame `i + 1` (the last holds the
/// first's), as a labeled file whose frames were shuffled against its support labels. The
/// labeled file and the splits are copies of `fixture`'s; the folder datasets are not copied
/// (the returned fixture names `fixture`'s).
#[must_use]
pub fn write_shuffled(fixture: &Fixture, dir: &Path) -> Fixture {
    std::fs::create_dir_all(dir).expect("shuffled dir");
    let labeled = dir.join("nyu_depth_v2_labeled.mat");
    let splits = dir.join("splits.mat");
    std::fs::copy(&fixture.labeled, &labeled).expect("copy labeled file");
    std::fs::copy(&fixture.splits, &splits).expect("copy splits");
    let support = dir.join("support_labels.mat");
    support_file(&support, &fixture.frames, 1);
    Fixture {
        dir: dir.to_path_buf(),
        labeled,
        support,
        splits,
        support_rotation: 1,
        ..fixture.clone()
    }
}
