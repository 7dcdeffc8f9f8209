//! The generator's ground truth is consistent: supports are physical, there are no cycles,
//! and depth re-projected with the stored camera lands in the stored 3D boxes.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::{Matrix3, Vector3};
use support_graph::frame::classes::ClassList;
use support_graph::synth::layout::SupportType;
use support_graph::synth::{self, SynthConfig, SynthFrame};

fn frames_of_every_scene_type(per_type: usize) -> Vec<SynthFrame> {
    let mut out = Vec::new();
    for scene in 0..10 {
        let cfg = SynthConfig {
            scene_type: Some(scene),
            ..SynthConfig::default()
        };
        for k in 0..per_type {
            out.push(synth::generate(7, scene * 100 + k, &cfg));
        }
    }
    out
}

fn check_supports(f: &SynthFrame) {
    let t = &f.truth;
    let name = &f.frame.source.name;
    // The checks real support labels get leave every generated row in (a folder of
    // generated frames is read through them).
    let (labels, instances) = (
        f.frame.labels.as_ref().expect("labels"),
        f.frame.instances.as_ref().expect("instances"),
    );
    let left_out = support_graph::frame::support::check_rows(&t.support_labels, labels, instances);
    assert!(left_out.is_empty(), "{name}: {left_out:?}");
    let by_inst = |i: u16| t.objects.iter().find(|o| o.instance == i);
    // Exactly one row per labelled object.
    assert_eq!(t.support_labels.len(), t.objects.len(), "{name}");
    let floors: Vec<_> = t.objects.iter().filter(|o| o.class == "floor").collect();
    assert!(floors.len() <= 1, "{name}: one floor at most");
    for o in &t.objects {
        let rows: Vec<_> = t
            .support_labels
            .iter()
            .filter(|r| r[0] == i32::from(o.instance))
            .collect();
        assert_eq!(rows.len(), 1, "{name}: {} has one row", o.class);
        let row = rows[0];
        assert_eq!(row[1], i32::from(o.supporter));
        if o.class == "floor" {
            assert_eq!(row[1..], [0, 0], "{name}: the floor's own row");
            assert!(o.support_type.is_none());
            continue;
        }
        let st = o
            .support_type
            .expect("every object but the floor is supported");
        assert_eq!(row[2], if st == SupportType::Below { 1 } else { 2 });
        if o.supporter == 0 {
            continue; // hidden supporter
        }
        let s = by_inst(o.supporter).expect("supporter is a labelled object");
        match st {
            SupportType::Below => {
                let bottom = o.box_min[1];
                assert!(
                    s.support_surfaces
                        .iter()
                        .any(|&y| (y - bottom).abs() <= 0.01),
                    "{name}: {} (bottom {bottom:.3}) rests on a surface of {} {:?}",
                    o.class,
                    s.class,
                    s.support_surfaces
                );
                for a in [0, 2] {
                    assert!(
                        o.box_min[a] < s.box_max[a] + 0.01 && s.box_min[a] < o.box_max[a] + 0.01,
                        "{name}: {} lies over {}",
                        o.class,
                        s.class
                    );
                }
            }
            SupportType::Behind => {
                // In contact: the gap between the boxes is at most 1 cm on every axis.
                for a in 0..3 {
                    let gap = (o.box_min[a] - s.box_max[a]).max(s.box_min[a] - o.box_max[a]);
                    assert!(
                        gap <= 0.01,
                        "{name}: {} touches {} (gap {gap})",
                        o.class,
                        s.class
                    );
                }
            }
        }
    }
    // No cycles: every chain ends at the floor or a hidden supporter.
    for o in &t.objects {
        let mut cur = o.instance;
        for _ in 0..=t.objects.len() {
            let next = by_inst(cur).expect("object").supporter;
            if next == 0 {
                break;
            }
            cur = next;
        }
        assert_eq!(
            by_inst(cur).map(|x| x.supporter),
            Some(0),
            "{name}: cycle from {}",
            o.class
        );
    }
}

fn check_reprojection(f: &SynthFrame) {
    let t = &f.truth;
    let c = &t.camera;
    let rot = Matrix3::from_fn(|r, k| c.camera_from_room[r][k]);
    let pos = Vector3::from(c.position);
    let k = f.frame.intrinsics;
    let inst = f.frame.instances.as_ref().expect("instances");
    let (mut inside, mut total) = (0_usize, 0_usize);
    for v in (0..f.frame.height()).step_by(3) {
        for u in (0..f.frame.width()).step_by(3) {
            let id = inst.map.at(u, v);
            let z = f64::from(f.frame.depth.at(u, v));
            if id == 0 || !z.is_finite() {
                continue;
            }
            let o = t.objects.iter().find(|o| o.instance == id).expect("object");
            let cam = Vector3::new(
                (f64::from(u) - k.cx) / k.fx * z,
                (f64::from(v) - k.cy) / k.fy * z,
                z,
            );
            let p = rot.transpose() * cam + pos;
            // The noise: 4 sigma of the axial noise, the disparity step, and 1 cm.
            let margin = 4.0 * (0.0012 + 0.0019 * (z - 0.4).powi(2)) + z * z / (43.5 * 8.0) + 0.01;
            total += 1;
            if (0..3).all(|a| p[a] >= o.box_min[a] - margin && p[a] <= o.box_max[a] + margin) {
                inside += 1;
            }
        }
    }
    assert!(
        total > 1000,
        "{}: {total} valid labelled pixels",
        f.frame.source.name
    );
    let share = inside as f64 / total as f64;
    assert!(
        share > 0.995,
        "{}: only {share:.4} of re-projected pixels in their boxes",
        f.frame.source.name
    );
}

#[test]
fn ground_truth_is_consistent_for_every_scene_type() {
    let classes = ClassList::builtin();
    let frames = frames_of_every_scene_type(2);
    let mut hidden = 0;
    let mut behind = 0;
    for f in &frames {
        assert_eq!(
            classes.scene_types[f.frame.scene_type.expect("scene")],
            f.truth.scene_type
        );
        f.frame
            .validate(std::path::Path::new("generated"))
            .expect("valid frame");
        check_supports(f);
        check_reprojection(f);
        hidden += f
            .truth
            .objects
            .iter()
            .filter(|o| o.supporter == 0 && o.class != "floor")
            .count();
        behind += f
            .truth
            .objects
            .iter()
            .filter(|o| o.support_type == Some(SupportType::Behind))
            .count();
        // Camera as the design asks.
        let c = &f.truth.camera;
        assert!((1.0..=1.8).contains(&c.height));
        assert!((0.0..=30.0).contains(&c.pitch_deg) && c.roll_deg.abs() <= 5.0);
    }
    assert!(behind > 10, "support from behind occurs");
    // Hidden supporters are rare in open default views (a few per thousand objects): look for
    // them where foreground occluders and clutter block the view.
    for k in 0..20 {
        let f = synth::generate(
            7,
            k,
            &SynthConfig {
                occlusion: 1.0,
                clutter: 2.0,
                ..SynthConfig::default()
            },
        );
        check_supports(&f);
        hidden += f
            .truth
            .objects
            .iter()
            .filter(|o| o.supporter == 0 && o.class != "floor")
            .count();
    }
    assert!(hidden > 0, "some supporters are hidden");
}

#[test]
fn defaults_resemble_nyuv2() {
    let cfg = SynthConfig::default();
    let n = 30;
    let (mut objects, mut missing) = (0.0, 0.0);
    for k in 0..n {
        let f = synth::generate(11, k, &cfg);
        objects += f.truth.objects.len() as f64;
        missing += f.frame.depth.missing_share();
    }
    let (objects, missing) = (objects / n as f64, missing / n as f64);
    assert!(
        (10.0..=40.0).contains(&objects),
        "mean labelled objects {objects}"
    );
    assert!(
        (0.10..=0.20).contains(&missing),
        "mean missing depth {missing}"
    );
}

#[test]
fn same_seed_gives_the_same_bytes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cfg = SynthConfig::default();
    for run in ["a", "b"] {
        synth::write(&synth::generate(3, 5, &cfg), &dir.path().join(run)).expect("write");
    }
    for file in [
        "rgb.png",
        "depth.png",
        "labels.png",
        "instances.png",
        "frame.json",
        "truth.json",
    ] {
        let a = std::fs::read(dir.path().join("a").join(file)).expect("a");
        let b = std::fs::read(dir.path().join("b").join(file)).expect("b");
        assert!(a == b, "{file} differs between runs");
    }
    let other = synth::generate(4, 5, &cfg);
    assert_ne!(other.frame.rgb, synth::generate(3, 5, &cfg).frame.rgb);
    // The written frame reads back with its truth.
    let read = support_graph::frame::folder::read_frame(&dir.path().join("a")).expect("read");
    assert_eq!(read.labels, synth::generate(3, 5, &cfg).frame.labels);
    let truth = synth::read_truth(&dir.path().join("a")).expect("truth");
    assert_eq!(truth.seed, 3);
}

/// `synth:SEED:COUNT:derived=SHARE` reads that share of the rooms as NYUv2's 40-class label
/// maps are read: instances derived from the labels (each class's connected pieces), each
/// piece with the colour and the support rows of the generated object holding most of it
/// (each supporter a piece of the supporting object); the rooms themselves are those of the
/// plain reading.
#[test]
fn generated_rooms_read_with_derived_instances_are_the_same_rooms_cut_by_class() {
    let open = |spec: &str| support_graph::open_dataset(std::path::Path::new(spec)).unwrap();
    let plain = open("synth:7:10");
    let all = open("synth:7:10:derived=1");
    let some = open("synth:7:10:derived=0.3");
    assert!(all.describe().contains("derived"), "{}", all.describe());
    assert_ne!(
        support_graph::frame::dataset::fingerprint(plain.as_ref()),
        support_graph::frame::dataset::fingerprint(all.as_ref()),
        "a samples cache must not take one reading for the other"
    );
    let mut derived_in_some = 0;
    for i in 0..10 {
        let (p, pa) = plain.load_annotated(i).unwrap();
        let (d, da) = all.load_annotated(i).unwrap();
        let (pa, da) = (pa.unwrap(), da.unwrap());
        assert_eq!(p.rgb, d.rgb);
        assert_eq!(p.labels, d.labels);
        let (pi, di) = (p.instances.unwrap(), d.instances.unwrap());
        assert!(!pi.derived && di.derived);
        assert_eq!(
            di,
            support_graph::frame::instances::derive_instances(d.labels.as_ref().unwrap())
        );
        assert!(!pa.support_labels.is_empty() && !da.support_labels.is_empty());
        // Every derived piece has one class and the colour of the object that holds most of it.
        let pieces: std::collections::BTreeSet<u16> =
            di.map.values.iter().copied().filter(|&v| v > 0).collect();
        for (&piece, colour) in &da.colours {
            assert!(
                pieces.contains(&piece),
                "colour for a piece the frame lacks"
            );
            let mut held = std::collections::BTreeMap::<u16, usize>::default();
            for (&dv, &pv) in di.map.values.iter().zip(&pi.map.values) {
                if dv == piece && pv > 0 {
                    *held.entry(pv).or_default() += 1;
                }
            }
            let most = held
                .iter()
                .max_by_key(|&(k, n)| (*n, std::cmp::Reverse(*k)))
                .unwrap();
            assert_eq!(
                pa.colours.get(most.0),
                Some(colour),
                "piece {piece} of frame {i}"
            );
        }
        // Every derived row is a row of the object holding most of its piece, the supporter
        // a piece holding some of the supporting object (or hidden, or the floor's row).
        let held_by = |piece: i32| {
            let mut held = std::collections::BTreeMap::<u16, usize>::default();
            for (&dv, &pv) in di.map.values.iter().zip(&pi.map.values) {
                if i32::from(dv) == piece && pv > 0 {
                    *held.entry(pv).or_default() += 1;
                }
            }
            held
        };
        for row in &da.support_labels {
            let held = held_by(row[0]);
            let most = i32::from(
                *held
                    .iter()
                    .max_by_key(|&(k, n)| (*n, std::cmp::Reverse(*k)))
                    .unwrap()
                    .0,
            );
            let own_rows: Vec<&[i32; 3]> =
                pa.support_labels.iter().filter(|r| r[0] == most).collect();
            let matched = own_rows.iter().any(|r| {
                r[2] == row[2]
                    && match row[1] {
                        0 => r[1] == 0,
                        s if s < 0 => true,
                        s => u16::try_from(r[1]).is_ok_and(|o| held_by(s).contains_key(&o)),
                    }
            });
            assert!(
                matched,
                "frame {i}: derived row {row:?}, own rows {own_rows:?}"
            );
        }
        let (s, _) = some.load_annotated(i).unwrap();
        derived_in_some += usize::from(s.instances.unwrap().derived);
    }
    assert!(
        (1..10).contains(&derived_in_some),
        "{derived_in_some} of 10"
    );
    for bad in [
        "synth:7:10:derived=2",
        "synth:7:10:derived=x",
        "synth:7:10:derived=NaN",
    ] {
        let err = support_graph::open_dataset(std::path::Path::new(bad))
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("derived"), "{bad}: {err}");
    }
}
