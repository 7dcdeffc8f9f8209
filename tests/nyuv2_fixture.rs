//! The NYUv2 fixture (`tests/common/nyu_fixture.rs`): generated rooms written as the real
//! dataset's three files and as a folder dataset. These tests check that the files are in the
//! real layout, that they read back as the rooms they came from, and that every support row
//! names the object it is about.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::sync::OnceLock;

use common::nyu_fixture::{
    Fixture, toolbox_regions, write_fixture, write_shuffled, write_support_labels,
};
use support_graph::frame::Dataset;
use support_graph::frame::classes::{ClassList, StructureClass};
use support_graph::frame::matlab::{self, MatValue, v73::MatFile73};
use support_graph::frame::nyuv2_mat::NyuMatDataset;

const SEED: u64 = 20;
const COUNT: usize = 8;

/// One fixture for all tests of this binary (written once, kept until the process ends).
fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<(tempfile::TempDir, Fixture)> = OnceLock::new();
    &FIXTURE
        .get_or_init(|| {
            let dir = tempfile::tempdir().unwrap();
            let start = std::time::Instant::now();
            let f = write_fixture(dir.path(), SEED, COUNT);
            eprintln!(
                "fixture: {COUNT} frames written in {:.2} s ({:.0} ms a frame)",
                start.elapsed().as_secs_f64(),
                start.elapsed().as_secs_f64() * 1e3 / COUNT as f64
            );
            (dir, f)
        })
        .1
}

/// The raw `labels` and `instances` of frame `k` of the labeled file, row-major.
fn raw_maps(file: &MatFile73, f: &Fixture, k: usize) -> (Vec<u16>, Vec<u8>) {
    let (w, h) = (f.width, f.height);
    let to_row_major = |dims: &[usize]| {
        assert_eq!(dims, [h, w]);
        move |r: usize, c: usize| r + h * c
    };
    let (labels, dims) = file.read_last_dim_slice::<u16>("labels", k).unwrap();
    let at = to_row_major(&dims);
    let (instances, dims) = file.read_last_dim_slice::<u8>("instances", k).unwrap();
    assert_eq!(dims, [h, w]);
    let mut l = Vec::with_capacity(w * h);
    let mut i = Vec::with_capacity(w * h);
    for r in 0..h {
        for c in 0..w {
            l.push(labels[at(r, c)]);
            i.push(instances[at(r, c)]);
        }
    }
    (l, i)
}

#[test]
fn the_labeled_file_has_the_real_layout() {
    let f = fixture();
    let file = MatFile73::open(&f.labeled).unwrap();
    let mut vars = file.variable_names().unwrap();
    vars.sort();
    for v in [
        "depths",
        "images",
        "instances",
        "labels",
        "names",
        "rawDepths",
        "sceneTypes",
        "scenes",
    ] {
        assert!(vars.iter().any(|x| x == v), "no '{v}' in {vars:?}");
    }
    let (h, w, n) = (f.height, f.width, COUNT);
    assert_eq!((h, w), (480, 640));
    assert_eq!(file.dims("images").unwrap(), [h, w, 3, n]);
    for v in ["depths", "rawDepths", "labels", "instances"] {
        assert_eq!(file.dims(v).unwrap(), [h, w, n], "{v}");
    }
    let classes = ClassList::builtin();
    let names = file.variable("names").unwrap();
    assert_eq!(names.dims(), [894, 1]);
    let names = names.cell_texts().unwrap();
    let expected: Vec<&str> = classes.nyu894.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, expected);
    let scene_types = file.variable("sceneTypes").unwrap();
    assert_eq!(scene_types.dims(), [n, 1]);
    let scenes = file.variable("scenes").unwrap().cell_texts().unwrap();
    for (k, (st, scene)) in scene_types
        .cell_texts()
        .unwrap()
        .iter()
        .zip(&scenes)
        .enumerate()
    {
        let frame = &f.frames[k];
        assert_eq!(*st, frame.nyu_scene_type);
        // The NYUv2 name maps back to the room's scene type.
        assert_eq!(
            classes.scene_types[classes.scene_type_of_nyu(st)],
            frame.scene_type
        );
        assert!(scene.starts_with(&format!("{st}_")), "{scene}");
    }
    let mut numbering_differs = 0;
    for k in 0..n {
        let (labels, instances) = raw_maps(&file, f, k);
        // Labels are 894-class ids whose working class is the pixel's class in the folder;
        // unlabelled pixels have no instance, as in NYUv2.
        let folder =
            support_graph::frame::folder::read_frame(&f.folder.join(&f.frames[k].folder)).unwrap();
        let folder_labels = &folder.labels.as_ref().unwrap().values;
        let folder_instances = &folder.instances.as_ref().unwrap().map.values;
        for p in 0..labels.len() {
            assert_eq!(
                classes.working_of_nyu894(labels[p]),
                Some(folder_labels[p]),
                "frame {k} pixel {p}"
            );
            assert_eq!(labels[p] == 0, instances[p] == 0);
        }
        // Instances count 1..m within each 894-class label.
        let mut per_label: std::collections::BTreeMap<u16, std::collections::BTreeSet<u8>> =
            std::collections::BTreeMap::new();
        for (&l, &i) in labels.iter().zip(&instances) {
            if l != 0 {
                per_label.entry(l).or_default().insert(i);
            }
        }
        for (l, ids) in &per_label {
            let m = ids.len() as u8;
            assert_eq!(
                ids.iter().copied().collect::<Vec<_>>(),
                (1..=m).collect::<Vec<_>>(),
                "frame {k} label {l}"
            );
        }
        // The toolbox's regions, computed here, are the folder's objects under the fixture's
        // table: region k's pixels are exactly its object's pixels.
        let regions = toolbox_regions(&labels, &instances);
        let frame = &f.frames[k];
        assert_eq!(
            regions.iter().copied().max().unwrap_or(0) as usize,
            frame.regions.len()
        );
        for (p, (&r, &i)) in regions.iter().zip(folder_instances).enumerate() {
            let expected = if i == 0 {
                0
            } else {
                frame.region_of_instance(i).unwrap()
            };
            assert_eq!(r, expected, "frame {k} pixel {p}");
        }
        for r in &frame.regions {
            assert_eq!(
                classes.working_name(classes.working_of_nyu894(r.label).unwrap()),
                r.class
            );
        }
        // Numbering by first appearance in row-major order is not the toolbox's order.
        let mut first = Vec::new();
        for &r in &regions {
            if r != 0 && !first.contains(&r) {
                first.push(r);
            }
        }
        if first.iter().zip(1_u16..).any(|(&a, b)| a != b) {
            numbering_differs += 1;
        }
    }
    assert_eq!(
        numbering_differs, n,
        "first-appearance numbering equals the toolbox's"
    );
}

#[test]
fn the_labeled_file_reads_back_as_the_folder_rooms() {
    let f = fixture();
    let mat = NyuMatDataset::open(&f.labeled).unwrap();
    let folder = support_graph::open_dataset(&f.folder).unwrap();
    assert_eq!(mat.len(), COUNT);
    assert_eq!(folder.len(), COUNT);
    let classes = ClassList::builtin();
    for k in 0..COUNT {
        let a = mat.load(k).unwrap();
        let b = folder.load(k).unwrap();
        assert_eq!((a.width(), a.height()), (640, 480));
        assert_eq!(a.rgb, b.rgb, "frame {k}");
        // Raw depth, holes and all, to the bit.
        assert_eq!(a.depth.metres.len(), b.depth.metres.len());
        for (p, (x, y)) in a.depth.metres.iter().zip(&b.depth.metres).enumerate() {
            assert!(
                x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()),
                "frame {k} pixel {p}: {x} vs {y}"
            );
        }
        assert!(a.depth.metres.iter().any(|d| d.is_nan()), "no holes");
        assert_eq!(a.labels, b.labels, "frame {k}");
        assert_eq!(a.scene_type, b.scene_type, "frame {k}");
        assert_eq!(
            a.scene_type.map(|s| classes.scene_types[s].clone()),
            Some(f.frames[k].scene_type.clone())
        );
        // Instances are the toolbox's region numbers: each folder object's pixels carry the
        // number of its (label, instance) pair in sorted order.
        let ia = &a.instances.as_ref().unwrap().map.values;
        let ib = &b.instances.as_ref().unwrap().map.values;
        for (p, (&x, &y)) in ia.iter().zip(ib).enumerate() {
            let expected = if y == 0 {
                0
            } else {
                f.frames[k].region_of_instance(y).unwrap()
            };
            assert_eq!(x, expected, "frame {k} pixel {p}");
        }
    }
    // The filled depth has no holes and agrees with the raw depth where that has a value.
    let filled = NyuMatDataset::open_with(
        &f.labeled,
        support_graph::frame::nyuv2_mat::DepthSource::Filled,
    )
    .unwrap();
    let (a, b) = (filled.load(0).unwrap(), mat.load(0).unwrap());
    assert!(a.depth.metres.iter().all(|d| d.is_finite() && *d > 0.0));
    for (x, y) in a.depth.metres.iter().zip(&b.depth.metres) {
        assert!(y.is_nan() || x == y);
    }
}

#[test]
fn the_folder_holds_the_generated_rooms_with_the_second_rows() {
    let f = fixture();
    let synth = support_graph::synth::SynthDataset::new(
        SEED,
        COUNT,
        support_graph::synth::SynthConfig::default(),
    );
    let folder = support_graph::open_dataset(&f.folder).unwrap();
    let mut second = 0;
    for k in 0..COUNT {
        let g = synth.generate(k).unwrap();
        let (frame, annotation) = folder.load_annotated(k).unwrap();
        assert_eq!(frame.rgb, g.frame.rgb, "frame {k}");
        assert_eq!(frame.labels, g.frame.labels, "frame {k}");
        assert_eq!(frame.instances.unwrap().map, g.frame.instances.unwrap().map);
        let rows = annotation.unwrap().support_labels;
        assert_eq!(rows, f.frames[k].truth_rows);
        // The generator's rows plus the second rows, each right after its object's first row.
        let plain: Vec<[i32; 3]> = rows
            .iter()
            .enumerate()
            .filter(|(j, r)| *j == 0 || rows[j - 1][0] != r[0])
            .map(|(_, r)| *r)
            .collect();
        assert_eq!(plain, g.truth.support_labels, "frame {k}");
        second += rows.len() - plain.len();
        assert_eq!(
            rows.len() - plain.len(),
            f.frames[k].second_supporters.len()
        );
    }
    assert!(second > 0, "no region has a second supporter");
    // The split folders hold the frames of each split.
    let train = support_graph::open_dataset(&f.folder_train).unwrap();
    let test = support_graph::open_dataset(&f.folder_test).unwrap();
    let names = |d: &dyn Dataset| {
        d.frames()
            .iter()
            .map(|i| i.name.clone())
            .collect::<Vec<_>>()
    };
    // Frames are named by their frame.json (the generated rooms' names), not their folders.
    let expect = |ks: &[usize]| {
        ks.iter()
            .map(|&k| format!("synth-{}-{k:04}", f.seed))
            .collect::<Vec<_>>()
    };
    assert_eq!(names(train.as_ref()), expect(&f.train));
    assert_eq!(names(test.as_ref()), expect(&f.test));
}

#[test]
fn support_rows_land_on_the_objects_they_name() {
    let f = fixture();
    let classes = ClassList::builtin();
    let structure = |class: &str| classes.structure_of(classes.working_id(class).unwrap());
    let (mut floors, mut hidden, mut below, mut behind, mut second) = (0, 0, 0, 0, 0);
    for (k, frame) in f.frames.iter().enumerate() {
        assert_eq!(frame.support_rows.len(), frame.truth_rows.len());
        let object = |instance: u16| {
            frame
                .truth
                .objects
                .iter()
                .find(|o| o.instance == instance)
                .unwrap()
        };
        for (j, (&[a, b, t], &[ia, ib, it])) in
            frame.support_rows.iter().zip(&frame.truth_rows).enumerate()
        {
            let ra = frame.region(a).unwrap();
            assert_eq!(i32::from(ra.instance), ia, "frame {k} row {j}");
            assert_eq!(t, it);
            let o = object(ra.instance);
            assert_eq!(o.class, ra.class, "frame {k} row {j}");
            match (b, t) {
                (0, 0) => {
                    assert_eq!(ib, 0);
                    assert_eq!(ra.class, "floor", "frame {k} row {j}: a floor row");
                    floors += 1;
                }
                (-1, 1 | 2) => {
                    assert_eq!(ib, 0);
                    hidden += 1;
                }
                (b, 1 | 2) if b > 0 => {
                    let rb = frame.region(b).unwrap();
                    assert_eq!(i32::from(rb.instance), ib, "frame {k} row {j}");
                    let s = object(rb.instance);
                    assert_eq!(s.class, rb.class);
                    let is_second = j > 0 && frame.support_rows[j - 1][0] == a;
                    if is_second {
                        // The second supporter: a wall right behind a prop standing on
                        // furniture.
                        assert_eq!((rb.class.as_str(), t), ("wall", 2), "frame {k} row {j}");
                        assert_eq!(structure(&ra.class), StructureClass::Prop);
                        let first = frame.support_rows[j - 1];
                        assert_eq!(first[2], 1);
                        let under = frame.region(first[1]).unwrap();
                        assert_eq!(structure(&under.class), StructureClass::Furniture);
                        let gap = (0..3)
                            .map(|x| {
                                (o.box_min[x] - s.box_max[x])
                                    .max(s.box_min[x] - o.box_max[x])
                                    .max(0.0)
                            })
                            .fold(0.0_f64, f64::hypot);
                        assert!(gap < 0.3, "frame {k} row {j}: {gap} m from the wall");
                        assert!(frame.second_supporters.contains(&ra.region));
                        second += 1;
                    } else if t == 1 {
                        // From below: the object rests on one of its supporter's surfaces,
                        // and lies within the supporter's footprint.
                        let rests = s
                            .support_surfaces
                            .iter()
                            .any(|&y| (o.box_min[1] - y).abs() < 0.02);
                        assert!(
                            rests,
                            "frame {k} row {j}: a {} at {:.3} m on a {} with surfaces {:?}",
                            o.class, o.box_min[1], s.class, s.support_surfaces
                        );
                        if s.class != "floor" {
                            for x in [0, 2] {
                                let c = 0.5 * (o.box_min[x] + o.box_max[x]);
                                assert!(c >= s.box_min[x] - 0.01 && c <= s.box_max[x] + 0.01);
                            }
                        }
                        below += 1;
                    } else {
                        behind += 1;
                    }
                }
                _ => panic!("frame {k} row {j}: {:?} is not a toolbox row", [a, b, t]),
            }
        }
        // Every region has a row, and only second supporters have two.
        for r in &frame.regions {
            let n = frame
                .support_rows
                .iter()
                .filter(|row| row[0] == i32::from(r.region))
                .count();
            let expected = 1 + usize::from(frame.second_supporters.contains(&r.region));
            assert_eq!(n, expected, "frame {k} region {} ({})", r.region, r.class);
        }
    }
    eprintln!(
        "rows: {floors} floor, {hidden} hidden, {below} below, {behind} behind, {second} second"
    );
    assert!(floors >= COUNT - 1 && hidden > 0 && below > 0 && behind > 0 && second > 0);
}

/// The rows of `supportLabels` as the library's reader returns them.
fn read_support(path: &std::path::Path) -> Vec<Vec<[i32; 3]>> {
    support_graph::frame::support::read_support_labels_mat(path).unwrap()
}

#[test]
fn the_support_file_is_silbermans_format() {
    let f = fixture();
    assert_eq!(
        matlab::detect_version(&f.support).unwrap(),
        matlab::MatVersion::V5
    );
    let v = matlab::read_variable(&f.support, "supportLabels").unwrap();
    assert_eq!(v.dims(), [COUNT, 1]);
    for (k, item) in v.items().unwrap().iter().enumerate() {
        assert_eq!(item.class(), "double");
        assert_eq!(item.dims(), [f.frames[k].support_rows.len(), 3]);
    }
    let rows = read_support(&f.support);
    let expected: Vec<Vec<[i32; 3]>> = f.frames.iter().map(|x| x.support_rows.clone()).collect();
    assert_eq!(rows, expected);
    // Attached to the labeled file, each frame's rows come with it, all of them good.
    let mat = NyuMatDataset::open(&f.labeled)
        .unwrap()
        .with_support_labels(&f.support)
        .unwrap();
    let beside = support_graph::open_dataset(&f.labeled).unwrap();
    let named = support_graph::open_dataset_with_support(&f.labeled, Some(&f.support)).unwrap();
    for k in 0..COUNT {
        for d in [&mat as &dyn Dataset, beside.as_ref(), named.as_ref()] {
            let (_, annotation) = d.load_annotated(k).unwrap();
            let annotation = annotation.unwrap();
            assert_eq!(annotation.support_labels, f.frames[k].support_rows);
            assert!(
                annotation.problems.is_empty(),
                "frame {k}: {:?}",
                annotation.problems
            );
        }
    }
}

#[test]
fn the_splits_file_is_the_real_layout() {
    let f = fixture();
    assert_eq!(f.train, [0, 2, 3, 5, 6]);
    assert_eq!(f.test, [1, 4, 7]);
    for (name, ks) in [("trainNdxs", &f.train), ("testNdxs", &f.test)] {
        let v = matlab::read_variable(&f.splits, name).unwrap();
        let MatValue::Numeric {
            class,
            dims,
            values,
        } = &v
        else {
            panic!("{name} is {v:?}");
        };
        // As in the real file: a double column vector.
        assert_eq!(
            (class.as_str(), dims.as_slice()),
            ("double", [ks.len(), 1].as_slice())
        );
        let one_based: Vec<f64> = ks.iter().map(|&k| (k + 1) as f64).collect();
        assert_eq!(values, &one_based);
    }
    let splits = support_graph::frame::support::read_splits(&f.splits, COUNT).unwrap();
    assert_eq!(
        (splits.train, splits.test),
        (f.train.clone(), f.test.clone())
    );
}

/// A frame listed twice in a split would count twice in every figure, and an empty split
/// would measure nothing: both refused, naming the list.
#[test]
fn a_split_that_lists_a_frame_twice_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("splits.mat");
    common::nyu_fixture::splits_file(&p, &[0, 2], &[1, 3, 1]);
    let e = support_graph::frame::support::read_splits(&p, 4).unwrap_err();
    assert!(
        e.to_string()
            .contains("'testNdxs' lists frame 2 more than once"),
        "{e}"
    );
    common::nyu_fixture::splits_file(&p, &[0, 2], &[1, 3]);
    assert!(support_graph::frame::support::read_splits(&p, 4).is_ok());
    // A split that lists no frame would give a run of nothing.
    common::nyu_fixture::splits_file(&p, &[0, 2], &[]);
    let e = support_graph::frame::support::read_splits(&p, 4).unwrap_err();
    assert!(e.to_string().contains("'testNdxs' lists no frame"), "{e}");
}

#[test]
fn the_shuffled_support_file_is_rotated_by_one_frame_and_most_frames_show_it() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let s = write_shuffled(f, dir.path());
    assert_eq!(s.support_rotation, 1);
    assert_eq!(
        std::fs::read(&s.labeled).unwrap(),
        std::fs::read(&f.labeled).unwrap()
    );
    let rows = read_support(&s.support);
    assert_eq!(rows.len(), COUNT);
    let mut looks_wrong = 0;
    for (k, rows) in rows.iter().enumerate() {
        assert_eq!(*rows, f.frames[(k + 1) % COUNT].support_rows);
        // Against frame k's own regions, the rotated rows name a region it lacks or a class
        // pairing no toolbox row has: a floor row for another class, or a floor supported by
        // something.
        let frame = &f.frames[k];
        let wrong = rows.iter().any(|&[a, b, t]| {
            let class = |r: i32| frame.region(r).map(|x| x.class.as_str());
            match (class(a), b, t) {
                (None | Some("floor"), _, _) => !(class(a) == Some("floor") && (b, t) == (0, 0)),
                (Some(c), 0, 0) => c != "floor",
                (Some(_), b, _) if b > 0 => class(b).is_none(),
                _ => false,
            }
        });
        looks_wrong += usize::from(wrong);
    }
    // Most frames, by far more than the quarter at which `benchmark` refuses the file.
    assert!(
        looks_wrong * 4 > COUNT * 3,
        "{looks_wrong} of {COUNT} frames look wrong"
    );
    // The library finds problems in the rotated rows of most frames (rows that happen to fit
    // a frame of the same make-up can pass its checks).
    let mat = NyuMatDataset::open(&s.labeled)
        .unwrap()
        .with_support_labels(&s.support)
        .unwrap();
    let mut with_problems = 0;
    for k in 0..COUNT {
        let (_, annotation) = mat.load_annotated(k).unwrap();
        let problems = annotation.unwrap().problems;
        eprintln!(
            "frame {k}: {} problems {:?}",
            problems.len(),
            problems.first()
        );
        with_problems += usize::from(!problems.is_empty());
    }
    assert!(
        with_problems * 4 > COUNT * 3,
        "{with_problems} of {COUNT} frames have problems"
    );
}

#[test]
fn a_hanging_support_row_is_reported_with_its_row() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let mut rows: Vec<Vec<[i32; 3]>> = f.frames.iter().map(|x| x.support_rows.clone()).collect();
    // Frame 3's fourth row becomes type 3 (hanging), which the toolbox's evaluation refuses.
    let row = &mut rows[2][3];
    assert!(row[1] > 0, "{row:?}");
    row[2] = 3;
    let bad = *row;
    let path = dir.path().join("support_labels.mat");
    write_support_labels(&path, &rows);
    let mat = NyuMatDataset::open(&f.labeled)
        .unwrap()
        .with_support_labels(&path)
        .unwrap();
    for k in 0..COUNT {
        let problems = mat.load_annotated(k).unwrap().1.unwrap().problems;
        if k == 2 {
            assert_eq!(problems.len(), 1, "{problems:?}");
            assert!(
                problems[0].contains("row 4")
                    && problems[0].contains(&format!("{bad:?}"))
                    && problems[0].contains("type 3"),
                "{}",
                problems[0]
            );
        } else {
            assert!(problems.is_empty(), "frame {k}: {problems:?}");
        }
    }
}

/// Support labels of nothing but type-3 rows (hanging, which the evaluation refuses): the
/// whole NYUv2 route refuses them saying so, not only that no train frame has support truth.
#[test]
fn support_labels_of_hanging_rows_only_are_refused_saying_why() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let rows: Vec<Vec<[i32; 3]>> = f
        .frames
        .iter()
        .map(|x| {
            x.support_rows
                .iter()
                .map(|&[a, b, t]| if b > 0 { [a, b, 3] } else { [a, b, t] })
                .collect()
        })
        .collect();
    let path = dir.path().join("support_labels.mat");
    write_support_labels(&path, &rows);
    let o = run_benchmark(&f.labeled, &[&path], &dir.path().join("out"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains("type 3") && err.contains("refused"), "{err}");
}

#[test]
fn each_working_class_is_written_as_an_894_name_of_its_own_40_class() {
    let classes = ClassList::builtin();
    let map = common::nyu_fixture::nyu894_of_working(classes);
    assert_eq!(map.len(), classes.working.len());
    let name = |id: u16| classes.nyu894[usize::from(id) - 1].name.as_str();
    let nyu40 = |id: u16| {
        classes.nyu40[usize::from(classes.nyu894[usize::from(id) - 1].nyu40) - 1]
            .name
            .as_str()
    };
    for w in &classes.working {
        let id = map[&w.id];
        assert_eq!(classes.working_of_nyu894(id), Some(w.id), "{}", w.name);
    }
    let of = |w: &str| map[&classes.working_id(w).unwrap()];
    assert_eq!((name(of("floor")), of("floor")), ("floor", 11));
    assert_eq!((name(of("wall")), of("wall")), ("wall", 21));
    // Generalised classes take a name of the general 40 class, never a merged one.
    assert_eq!(nyu40(of("other prop")), "otherprop");
    assert_eq!(nyu40(of("other furniture")), "otherfurniture");
    assert_eq!(nyu40(of("curtain")), "curtain");
    assert_eq!(nyu40(of("table")), "table");
}

fn run_benchmark(
    data: &std::path::Path,
    extra: &[&std::path::Path],
    out: &std::path::Path,
) -> std::process::Output {
    let f = fixture();
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_support-graph"));
    cmd.arg("benchmark").arg("--data").arg(data);
    for p in extra {
        cmd.arg("--support").arg(p);
    }
    cmd.arg("--splits").arg(&f.splits).arg("--out").arg(out);
    cmd.output().unwrap()
}

fn table(out: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("benchmark.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// The whole NYUv2 route (`benchmark --data labeled.mat --support support_labels.mat --splits
/// splits.mat`: train on the train split, test on the test split) gives exactly what the
/// same rooms give as a folder dataset, for ground-truth regions under both class conditions;
/// a second run reuses every frame's result.
#[test]
fn the_nyuv2_route_scores_as_the_folder_route() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("mat"), dir.path().join("folder"));
    let ra = run_benchmark(&f.labeled, &[&f.support], &a);
    assert!(
        ra.status.success(),
        "{}",
        String::from_utf8_lossy(&ra.stderr)
    );
    // The timing lines: a label-regions frame, whole, is its stages added up frame by frame,
    // so its median and 95th percentile are at least its geometry and regions'.
    let stdout = String::from_utf8_lossy(&ra.stdout);
    let timing = |name: &str| -> [f64; 2] {
        let line = stdout
            .lines()
            .find(|l| l.trim_start().starts_with(name))
            .unwrap_or_else(|| panic!("no timing line {name:?} in\n{stdout}"));
        let v: Vec<f64> = line[line.find(name).unwrap() + name.len()..]
            .split_whitespace()
            .map(|t| t.parse().unwrap())
            .collect();
        [v[0], v[1]]
    };
    let (whole, geometry) = (
        timing("label-regions frame"),
        timing("geometry + label regions"),
    );
    assert!(
        whole[0] >= geometry[0] && whole[1] >= geometry[1] && whole[0] > 0.0,
        "{whole:?} against {geometry:?}"
    );
    let rb = run_benchmark(&f.folder, &[], &b);
    assert!(
        rb.status.success(),
        "{}",
        String::from_utf8_lossy(&rb.stderr)
    );
    let (ta, tb) = (table(&a), table(&b));
    assert_eq!(ta["test_frames"], f.test.len());
    assert_eq!(ta["test_frames"], tb["test_frames"]);
    // [condition][method]: conditions 0 and 1 are ground-truth regions.
    for c in 0..2 {
        assert_eq!(ta["table2"][c], tb["table2"][c], "condition {c}");
        for m in 0..3 {
            let (x, y) = (&ta["table3"][c][m], &tb["table3"][c][m]);
            for k in 0..2 {
                let (x, y) = (x[k].as_f64().unwrap(), y[k].as_f64().unwrap());
                assert!((x - y).abs() < 1e-9, "table 3 [{c}][{m}]: {x} against {y}");
            }
        }
    }
    let objects = ta["table2"][0][0]["objects"].as_u64().unwrap();
    assert!(objects > 20, "{objects} objects scored");
    // Table 2's initial-segmentation column: the automatic regions, scored over the same
    // objects, and right for some of them.
    assert!(
        ta["conditions"][3]
            .as_str()
            .is_some_and(|c| c.contains("automatic regions")),
        "{}",
        ta["conditions"]
    );
    for m in 0..3 {
        assert_eq!(ta["table2"][3][m]["objects"], objects, "method {m}");
    }
    let correct = ta["table2"][3][0]["correct"].as_u64().unwrap();
    assert!(
        correct > 0,
        "automatic regions: {correct} of {objects} right"
    );
    // The second rows are part of the ground truth both ways: scoring sees them.
    assert!(
        f.test
            .iter()
            .any(|&k| !f.frames[k].second_supporters.is_empty()),
        "the test split should hold an object with two supporters"
    );
    // Resumed: nothing is computed again.
    let again = run_benchmark(&f.labeled, &[&f.support], &a);
    let text = String::from_utf8_lossy(&again.stdout);
    assert!(
        text.contains(&format!("{} results reused", f.test.len())),
        "{text}"
    );
    assert_eq!(table(&a)["table2"], ta["table2"]);
}

/// Support labels rotated by one frame against the frames are refused, not scored.
#[test]
fn benchmark_refuses_support_labels_of_other_frames() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let shuffled = write_shuffled(f, &dir.path().join("shuffled"));
    let r = run_benchmark(
        &shuffled.labeled,
        &[&shuffled.support],
        &dir.path().join("out"),
    );
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("do not fit the frames"), "{err}");
}
