//! Authoring: edits on an annotation, the regions and graph it stands for, re-inference with
//! the annotator's edits held, and the annotation folder's files.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use support_graph::annotate::store::{AnnotationFolder, AtomicWriter, FileWriter, FrameStatus};
use support_graph::annotate::{Annotation, Edit, EditError};
use support_graph::frame::classes::ClassList;
use support_graph::frame::support::SupportType;
use support_graph::graph::build::GraphConfig;
use support_graph::regions::truth::RegionSupporter;
use support_graph::regions::{PreparedFrame, prepare_all};
use support_graph::support::cache::FeatureCache;
use support_graph::support::energy::{FrameInference, infer_cached, infer_with};
use support_graph::support::{InferenceInput, Method, Models, SupportConfig, infer};
use support_graph::synth::{SynthConfig, SynthDataset};

fn frame(seed: u64) -> PreparedFrame {
    let d = SynthDataset::new(seed, 1, SynthConfig::default());
    prepare_all(&d, &[0], &|_| {})
        .unwrap()
        .into_iter()
        .next()
        .unwrap()
}

fn inferred(f: &PreparedFrame, models: &Models) -> Annotation {
    let inf = infer(
        &InferenceInput {
            frame: &f.frame,
            analysis: &f.analysis,
            regions: &f.regions,
            scene: None,
            classes: support_graph::regions::ClassCondition::Given,
        },
        models,
        &SupportConfig::default(),
        Method::Full,
    );
    Annotation::from_inference(&f.frame, &f.regions, &inf)
}

/// The first object (not floor, wall or ceiling) supported by another object.
fn supported_object(a: &Annotation) -> (usize, usize) {
    let cl = ClassList::builtin();
    a.live_objects()
        .filter(|(_, o)| !["floor", "wall", "ceiling"].contains(&cl.working_name(o.class)))
        .find_map(|(k, o)| match o.supporter {
            RegionSupporter::Region { region, .. } => Some((k, region)),
            _ => None,
        })
        .unwrap()
}

#[test]
fn edits_change_the_graph_and_refuse_nonsense() {
    let models = Models::shipped().unwrap();
    let f = frame(6100);
    let mut a = inferred(&f, &models);
    assert!(!a.provenance.edited);
    let (obj, sup) = supported_object(&a);
    // A wall, which can hold anything up from behind.
    let wall = ClassList::builtin().working_id("wall").unwrap();
    let other = a
        .live_objects()
        .map(|(k, _)| k)
        .find(|&k| k != obj && k != sup && a.objects[k].class == wall)
        .unwrap();
    a.apply(&Edit::SetSupporter {
        object: obj,
        supporter: RegionSupporter::Region {
            region: other,
            support_type: SupportType::Behind,
        },
    })
    .unwrap();
    assert!(a.provenance.edited && a.objects[obj].supporter_held);
    let d = a.derive(&f.frame, &f.analysis, &f.regions);
    let g = a.graph(&f.analysis, &d, &GraphConfig::default());
    let v_obj = g
        .vertices
        .iter()
        .find(|v| v.region == d.region_of[obj])
        .unwrap()
        .id;
    let v_other = g
        .vertices
        .iter()
        .find(|v| v.region == d.region_of[other])
        .unwrap()
        .id;
    assert_eq!(g.adjacency()[v_obj][v_other], 1);
    let e = g.supporter_of(v_obj).unwrap();
    assert_eq!(e.support_type, SupportType::Behind);
    // Nonsense is refused and changes nothing.
    let before = a.clone();
    assert_eq!(
        a.apply(&Edit::SetSupporter {
            object: obj,
            supporter: RegionSupporter::Region {
                region: obj,
                support_type: SupportType::Below
            }
        }),
        Err(EditError::SelfSupport(obj))
    );
    assert_eq!(
        a.apply(&Edit::SetClass {
            object: obj,
            class: 999
        }),
        Err(EditError::UnknownClass(999))
    );
    assert_eq!(
        a.apply(&Edit::Delete { object: 10_000 }),
        Err(EditError::NoObject(10_000))
    );
    assert_eq!(a, before);
    // Flip twice is the identity on the supporter.
    a.apply(&Edit::FlipSupportType { object: obj }).unwrap();
    a.apply(&Edit::FlipSupportType { object: obj }).unwrap();
    assert_eq!(a.objects[obj].supporter, before.objects[obj].supporter);
}

#[test]
fn delete_merge_and_a_drawn_object_keep_supporters_consistent() {
    let models = Models::shipped().unwrap();
    let f = frame(6101);
    let mut a = inferred(&f, &models);
    let n_regions = f.regions.len();
    let (obj, sup) = supported_object(&a);
    // Merging the supporter into another object: whatever it held up now rests on that one.
    let other = a
        .live_objects()
        .map(|(k, _)| k)
        .find(|&k| k != obj && k != sup)
        .unwrap();
    a.apply(&Edit::Merge {
        into: other,
        from: sup,
    })
    .unwrap();
    assert!(a.objects[sup].deleted);
    assert!(matches!(
        a.objects[obj].supporter,
        RegionSupporter::Region { region, .. } if region == other
    ));
    let d = a.derive(&f.frame, &f.analysis, &f.regions);
    assert_eq!(d.regions.len(), n_regions - 1);
    let merged = &d.regions[d.region_of[other].unwrap()];
    assert_eq!(
        merged.pixel_count,
        f.regions[other].pixel_count + f.regions[sup].pixel_count
    );
    // Deleting it leaves what it supported unknown, and validation says so.
    a.apply(&Edit::Delete { object: other }).unwrap();
    assert_eq!(a.objects[obj].supporter, RegionSupporter::Unknown);
    assert_eq!(a.next_unsupported(obj.checked_sub(1)), Some(obj));
    // A drawn object takes the free pixels of its box.
    let cl = ClassList::builtin();
    let cup = cl
        .working_id("cup")
        .or_else(|| cl.working_id("box"))
        .unwrap();
    let w = f64::from(f.frame.width());
    let h = f64::from(f.frame.height());
    a.apply(&Edit::AddObject {
        drawn_box: [0.0, 0.0, w, h],
        class: cup,
    })
    .unwrap();
    let d = a.derive(&f.frame, &f.analysis, &f.regions);
    let drawn = a.objects.len() - 1;
    let r = &d.regions[d.region_of[drawn].unwrap()];
    assert_eq!(r.class, cup);
    let owned: usize = d
        .regions
        .iter()
        .filter(|x| x.id != r.id)
        .map(|x| x.pixel_count)
        .sum();
    assert!(r.pixel_count + owned <= f.frame.depth.metres.len());
    assert!(r.pixel_count > 0);
    let problems = a.problems();
    assert!(
        problems
            .iter()
            .any(|p| p.objects == vec![obj] && p.message.contains("no supporter")),
        "{problems:?}"
    );
    // A cycle is found and names its objects.
    let x = a
        .live_objects()
        .map(|(k, _)| k)
        .find(|&k| k != obj && a.objects[k].class != 1)
        .unwrap();
    for (s, t) in [(obj, x), (x, obj)] {
        a.apply(&Edit::SetSupporter {
            object: s,
            supporter: RegionSupporter::Region {
                region: t,
                support_type: SupportType::Below,
            },
        })
        .unwrap();
    }
    let problems = a.problems();
    assert!(
        problems
            .iter()
            .any(|p| p.message.starts_with("support cycle") && p.objects.len() == 2),
        "{problems:?}"
    );
    // Parts that cannot be meant (issue 36, 7), as the file may hold them: two objects of
    // one region, an object of nothing.
    let mut b = a.clone();
    let y = b
        .live_objects()
        .map(|(k, _)| k)
        .find(|&k| k != x && !b.objects[k].parts.is_empty() && b.objects[k].drawn_box.is_none())
        .unwrap();
    b.objects[x].parts = b.objects[y].parts.clone();
    let problems = b.problems();
    assert!(
        problems
            .iter()
            .any(|p| p.message.contains("both claim region") && p.objects.contains(&y)),
        "{problems:?}"
    );
    b.objects[x].parts.clear();
    b.objects[x].added.clear();
    b.objects[x].drawn_box = None;
    let problems = b.problems();
    assert!(
        problems
            .iter()
            .any(|p| p.message.contains("has no parts") && p.objects == vec![x]),
        "{problems:?}"
    );
}

#[test]
fn inference_again_keeps_what_the_annotator_set() {
    let models = Models::shipped().unwrap();
    let f = frame(6102);
    let mut a = inferred(&f, &models);
    let (obj, _) = supported_object(&a);
    let cl = ClassList::builtin();
    let chair = cl.working_id("chair").unwrap();
    a.apply(&Edit::MarkHidden { object: obj }).unwrap();
    let target = a
        .live_objects()
        .map(|(k, _)| k)
        .find(|&k| k != obj && a.objects[k].class != chair)
        .unwrap();
    a.apply(&Edit::SetClass {
        object: target,
        class: chair,
    })
    .unwrap();
    let d = a.derive(&f.frame, &f.analysis, &f.regions);
    let held = a.held(&d);
    let inf = infer_with(
        &InferenceInput {
            frame: &f.frame,
            analysis: &f.analysis,
            regions: &d.regions,
            scene: None,
            classes: support_graph::regions::ClassCondition::Given,
        },
        &models,
        &SupportConfig::default(),
        Method::Full,
        &held,
    );
    let before = a.clone();
    a.update_from_inference(&d, &inf, f.frame.scene_type);
    assert_eq!(a.objects[obj].supporter, before.objects[obj].supporter);
    assert!(matches!(
        a.objects[obj].supporter,
        RegionSupporter::Hidden { .. }
    ));
    assert_eq!(a.objects[target].class, chair);
    let r = d.region_of[target].unwrap();
    assert_eq!(
        inf.regions[r].class, chair,
        "the held class is a constraint"
    );
}

/// A writer that always fails, like a full disk.
struct FullDisk;

impl FileWriter for FullDisk {
    fn write(&self, _: &Path, _: &[u8]) -> std::io::Result<()> {
        Err(std::io::Error::other("No space left on device"))
    }
}

#[test]
fn the_folder_saves_recovers_and_survives_a_full_disk() {
    let models = Models::shipped().unwrap();
    let f = frame(6103);
    let dir = std::env::temp_dir().join(format!("sg-annotation-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let folder = AnnotationFolder::new(&dir);
    let mut a = inferred(&f, &models);
    let (obj, _) = supported_object(&a);
    a.apply(&Edit::FlipSupportType { object: obj }).unwrap();
    let d = a.derive(&f.frame, &f.analysis, &f.regions);
    let g = a.graph(&f.analysis, &d, &GraphConfig::default());
    folder.save(&a, &g, &AtomicWriter).unwrap();
    let loaded = support_graph::graph::file::load(&folder.graph_path(&a.frame.name)).unwrap();
    assert_eq!(loaded.adjacency(), g.adjacency());
    assert_eq!(
        folder.load_annotation(&a.frame.name).unwrap(),
        Some(a.clone())
    );
    assert_eq!(
        folder.statuses().unwrap().get(&a.frame.name),
        Some(&FrameStatus::Edited)
    );
    // Unsaved edits: the recovery file brings them back; an equal one is not offered.
    assert_eq!(folder.recovery(&a.frame.name).unwrap(), None);
    let mut b = a.clone();
    b.apply(&Edit::MarkHidden { object: obj }).unwrap();
    folder.autosave(&b, &AtomicWriter).unwrap();
    assert_eq!(folder.recovery(&a.frame.name).unwrap(), Some(b.clone()));
    // A full disk: an error naming the file, and the saved files as they were.
    let saved = std::fs::read(folder.graph_path(&a.frame.name)).unwrap();
    let gb = b.graph(
        &f.analysis,
        &b.derive(&f.frame, &f.analysis, &f.regions),
        &GraphConfig::default(),
    );
    let err = folder.save(&b, &gb, &FullDisk).unwrap_err().to_string();
    assert!(
        err.contains("graph.json") && err.contains("No space"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(folder.graph_path(&a.frame.name)).unwrap(),
        saved
    );
    // A hand-broken annotation file: a clear error with its path.
    std::fs::write(folder.annotation_path(&a.frame.name), "{ not json").unwrap();
    let err = folder
        .load_annotation(&a.frame.name)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("annotation.json") && err.contains("invalid JSON"),
        "{err}"
    );
    folder.discard_recovery(&a.frame.name).unwrap();
    assert_eq!(folder.recovery(&a.frame.name).unwrap(), None);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_inferred_annotation_of_a_generated_room_has_no_false_cycle() {
    let models = Models::shipped().unwrap();
    let f = frame(3);
    let a = inferred(&f, &models);
    let problems = a.problems();
    assert!(
        problems
            .iter()
            .all(|p| !p.message.starts_with("support cycle")),
        "{problems:?}"
    );
}

/// The inference without its timings.
fn untimed(mut i: FrameInference) -> FrameInference {
    i.build_ms = 0.0;
    i.scene_ms = 0.0;
    i.solve_ms = 0.0;
    i.lp.solve_ms = 0.0;
    i
}

/// Inference with the feature cache gives exactly what inference without it gives, through a
/// supporter set by hand, a class set by hand (its P_C one-hot), a merge (new regions,
/// renumbered) and a deletion, and the cache serves the regions an edit kept.
#[test]
fn cached_inference_equals_inference_through_edits() {
    let models = Models::shipped().unwrap();
    let f = frame(6102);
    let cfg = SupportConfig::default();
    let mut a = inferred(&f, &models);
    let mut cache = FeatureCache::new();
    let (obj, sup) = supported_object(&a);
    let wall = ClassList::builtin().working_id("wall").unwrap();
    let edits = [
        None,
        Some(Edit::SetSupporter {
            object: obj,
            supporter: RegionSupporter::Hidden {
                support_type: SupportType::Behind,
            },
        }),
        Some(Edit::SetClass {
            object: sup,
            class: wall,
        }),
        Some(Edit::Merge {
            into: sup,
            from: obj,
        }),
        Some(Edit::Delete { object: sup }),
    ];
    let mut scene = None;
    for (step, edit) in edits.iter().enumerate() {
        if let Some(e) = edit {
            a.apply(e).unwrap();
        }
        let d = a.derive(&f.frame, &f.analysis, &f.regions);
        let input = InferenceInput {
            frame: &f.frame,
            analysis: &f.analysis,
            regions: &d.regions,
            scene: scene.as_deref(),
            classes: support_graph::regions::ClassCondition::Given,
        };
        let held = a.held(&d);
        let before = cache.region_hits_and_misses();
        let cached = infer_cached(&input, &models, &cfg, Method::Full, &held, Some(&mut cache));
        let plain = infer_with(&input, &models, &cfg, Method::Full, &held);
        assert_eq!(untimed(cached.clone()), untimed(plain), "step {step}");
        let (hits, misses) = cache.region_hits_and_misses();
        let (hits, misses) = (hits - before.0, misses - before.1);
        match step {
            0 => assert_eq!((hits, misses), (0, d.regions.len())),
            // Edits that keep every region's pixels compute nothing again.
            1 | 2 => assert_eq!((hits, misses), (d.regions.len(), 0), "step {step}"),
            // A merge makes one new region; a deletion only drops one.
            3 => assert_eq!((hits, misses), (d.regions.len() - 1, 1)),
            _ => assert_eq!((hits, misses), (d.regions.len(), 0)),
        }
        scene = Some(cached.scene_probabilities);
    }
}

/// After a merge and a deletion renumber the regions, each derived region's neighbours are
/// its neighbours under the new numbering only, as if found afresh (regions kept from the
/// base numbering used to keep the old ids too).
#[test]
fn derived_regions_name_neighbours_by_the_new_ids() {
    let models = Models::shipped().unwrap();
    let f = frame(6103);
    let mut a = inferred(&f, &models);
    let (obj, sup) = supported_object(&a);
    a.apply(&Edit::Merge {
        into: sup,
        from: obj,
    })
    .unwrap();
    let first = a
        .live_objects()
        .map(|(k, _)| k)
        .find(|&k| k != sup)
        .unwrap();
    a.apply(&Edit::Delete { object: first }).unwrap();
    let d = a.derive(&f.frame, &f.analysis, &f.regions);
    assert!(d.regions.len() < f.regions.len());
    let mut afresh = d.regions.clone();
    for r in &mut afresh {
        r.neighbours.clear();
    }
    support_graph::regions::finish(&mut afresh, f.frame.width(), f.frame.height());
    for (got, want) in d.regions.iter().zip(&afresh) {
        assert_eq!(got.neighbours, want.neighbours, "region {}", got.id);
    }
}

/// The regions of `f` with the other regions' basis.
fn basis(
    origin: support_graph::annotate::RegionOrigin,
    regions: &[support_graph::regions::Region],
    f: &PreparedFrame,
) -> support_graph::annotate::RegionBasis {
    support_graph::annotate::RegionBasis::of(origin, regions, f.frame.width(), f.frame.height())
}

#[test]
fn an_annotation_file_records_its_regions_and_refuses_other_regions() {
    use support_graph::annotate::RegionOrigin;
    let models = Models::shipped().unwrap();
    let f = frame(6104);
    let a = inferred(&f, &models);
    let labels = basis(RegionOrigin::Labels, &f.regions, &f);
    assert_eq!(a.regions, labels);
    assert_eq!(a.regions.count, Some(f.regions.len()));
    assert!(a.check_regions(&labels).is_ok());
    // Saved and read back with its regions, as version 2.
    let dir = std::env::temp_dir().join(format!("sg-annotation-basis-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let folder = AnnotationFolder::new(&dir);
    let d = a.derive(&f.frame, &f.analysis, &f.regions);
    folder
        .save(
            &a,
            &a.graph(&f.analysis, &d, &GraphConfig::default()),
            &AtomicWriter,
        )
        .unwrap();
    let text = std::fs::read_to_string(folder.annotation_path(&a.frame.name)).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(json["version"], 2);
    assert_eq!(json["regions"]["origin"]["source"], "labels");
    assert_eq!(json["regions"]["count"], f.regions.len());
    assert!(
        json["regions"]["fingerprint"]
            .as_str()
            .unwrap()
            .starts_with("fnv1a64:")
    );
    let loaded = folder.load_annotation(&a.frame.name).unwrap().unwrap();
    assert_eq!(loaded, a);
    // Detection regions of the same frame: refused, naming both sources.
    let dets = support_graph::regions::simulate::SimulatedDetector::default().detect(&f.frame);
    let detected = support_graph::pipeline::prepare_detected(&f.frame, &dets);
    let on_detections = basis(
        RegionOrigin::Detections {
            file: "dets.json".into(),
        },
        &detected.regions,
        &f,
    );
    let err = loaded
        .check_regions(&on_detections)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("made on label regions") && err.contains("detections from dets.json"),
        "{err}"
    );
    // The same number of label regions with one pixel moved from one to another: refused.
    let mut moved = f.regions.clone();
    let p = moved[0].pixels.pop().unwrap();
    moved[1].pixels.push(p);
    moved[1].pixels.sort_unstable();
    let other = basis(RegionOrigin::Labels, &moved, &f);
    assert_eq!(other.count, labels.count);
    assert!(loaded.check_regions(&other).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn automatic_regions_of_other_settings_refuse_an_annotation_made_on_the_defaults() {
    use support_graph::annotate::RegionOrigin;
    use support_graph::regions::segment::{SegmentConfig, automatic_regions};
    use support_graph::regions::{FrameGeometry, RegionConfig};
    let f = frame(6105);
    let geo = FrameGeometry {
        cloud: &f.analysis.cloud,
        normals: &f.analysis.normals,
        alignment: &f.analysis.alignment,
    };
    let defaults = SegmentConfig::default();
    let regions = automatic_regions(&f.frame, &geo, &defaults, &RegionConfig::default());
    let a = Annotation::from_regions(&f.frame, &regions, &[], &[]);
    let made_on = basis(RegionOrigin::Automatic { settings: defaults }, &regions, &f);
    assert_eq!(a.regions, made_on);
    assert!(a.check_regions(&made_on).is_ok());
    let changed = SegmentConfig {
        scale: defaults.scale * 4.0,
        ..defaults
    };
    let others = automatic_regions(&f.frame, &geo, &changed, &RegionConfig::default());
    let err = a
        .check_regions(&basis(
            RegionOrigin::Automatic { settings: changed },
            &others,
            &f,
        ))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("automatic regions (default settings)")
            && err.contains("automatic regions (other settings)"),
        "{err}"
    );
}

#[test]
fn a_version_1_file_reads_as_label_regions_unfingerprinted() {
    use support_graph::annotate::{RegionBasis, RegionOrigin};
    let models = Models::shipped().unwrap();
    let f = frame(6106);
    let a = inferred(&f, &models);
    let mut json: serde_json::Value = serde_json::to_value(&a).unwrap();
    let obj = json.as_object_mut().unwrap();
    obj.remove("regions");
    obj.insert("version".into(), 1.into());
    let dir = std::env::temp_dir().join(format!("sg-annotation-v1-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("old.annotation.json");
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    let old = support_graph::annotate::store::read_annotation(&path)
        .unwrap()
        .unwrap();
    assert_eq!(old.regions, RegionBasis::default());
    assert_eq!(old.objects, a.objects);
    // On the frame's label regions it attaches; on detections, or on fewer regions than it
    // names, it does not.
    let labels = basis(RegionOrigin::Labels, &f.regions, &f);
    assert!(old.check_regions(&labels).is_ok());
    let dets = support_graph::regions::simulate::SimulatedDetector::default().detect(&f.frame);
    let detected = support_graph::pipeline::prepare_detected(&f.frame, &dets);
    let err = old
        .check_regions(&basis(
            RegionOrigin::Detections {
                file: "d.json".into(),
            },
            &detected.regions,
            &f,
        ))
        .unwrap_err()
        .to_string();
    assert!(err.contains("unfingerprinted"), "{err}");
    let fewer = basis(RegionOrigin::Labels, &f.regions[..2], &f);
    assert!(old.check_regions(&fewer).is_err());
    // A version this build does not know: a clear error naming the file.
    obj_version(&mut json, 3);
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    let err = support_graph::annotate::store::read_annotation(&path)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("old.annotation.json") && err.contains("version: 3"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn obj_version(json: &mut serde_json::Value, v: u32) {
    json["version"] = v.into();
}

/// NYUv2's second supporters (the graph's `other_supports`) stay through edits of the
/// object, follow merges, go with a deleted supporter, and are saved (issue 37, 9).
#[test]
fn further_supporters_are_kept_through_edits_and_saved() {
    let models = Models::shipped().unwrap();
    let f = frame(6101);
    let (obj, sup) = supported_object(&inferred(&f, &models));
    // A third object as the further supporter of `obj`, and the object's own supporter,
    // which is no further one.
    let third = (0..f.regions.len())
        .find(|&k| k != obj && k != sup)
        .unwrap();
    let further = RegionSupporter::Region {
        region: third,
        support_type: SupportType::Behind,
    };
    let mut a =
        inferred(&f, &models).with_other_supporters(&[(obj, further), (obj, a_supporter(sup))]);
    assert_eq!(a.objects[obj].other_supporters, vec![further]);
    let edge_count = |a: &Annotation| {
        let d = a.derive(&f.frame, &f.analysis, &f.regions);
        a.graph(&f.analysis, &d, &GraphConfig::default())
            .other_supports
            .len()
    };
    assert_eq!(edge_count(&a), 1);
    // Editing the object's class and colour keeps it; so does a save and a read.
    let cl = ClassList::builtin();
    a.apply(&Edit::SetClass {
        object: obj,
        class: cl.working_id("box").unwrap(),
    })
    .unwrap();
    let text = serde_json::to_string(&a).unwrap();
    assert!(text.contains("other_supporters"), "{text}");
    let read: Annotation = serde_json::from_str(&text).unwrap();
    assert_eq!(read.objects[obj].other_supporters, vec![further]);
    assert_eq!(edge_count(&read), 1);
    // Merged into another object, the further supporter is that object.
    let mut merged = read.clone();
    let into = (0..f.regions.len())
        .find(|&k| k != obj && k != sup && k != third)
        .unwrap();
    merged.apply(&Edit::Merge { into, from: third }).unwrap();
    assert_eq!(
        merged.objects[obj].other_supporters,
        vec![RegionSupporter::Region {
            region: into,
            support_type: SupportType::Behind
        }]
    );
    // Made the supporter, it is no longer a further one; deleted, it goes.
    let mut chosen = read.clone();
    chosen
        .apply(&Edit::SetSupporter {
            object: obj,
            supporter: further,
        })
        .unwrap();
    assert!(chosen.objects[obj].other_supporters.is_empty());
    let mut deleted = read;
    deleted.apply(&Edit::Delete { object: third }).unwrap();
    assert!(deleted.objects[obj].other_supporters.is_empty());
    assert_eq!(edge_count(&deleted), 0);
}

fn a_supporter(region: usize) -> RegionSupporter {
    RegionSupporter::Region {
        region,
        support_type: SupportType::Below,
    }
}
