//! The learned parts: shipped models, model files of another version or class list, empty
//! training sets, the real priors against the defaults, and inference on generated rooms.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use support_graph::eval::compare::{CompareConfig, compare};
use support_graph::eval::{SupportScore, score_frame};
use support_graph::frame::Dataset;
use support_graph::frame::classes::ClassList;
use support_graph::graph::build::{GraphConfig, from_inference, from_truth};
use support_graph::learn::logistic::FitConfig;
use support_graph::learn::priors::Priors;
use support_graph::learn::samples::FrameSamples;
use support_graph::learn::support::SupportClassifier;
use support_graph::learn::{LearnError, MODEL_VERSION, ModelFile, ModelKind};
use support_graph::regions::{PreparedFrame, prepare_all};
use support_graph::support::{InferenceInput, Method, Models, SupportConfig, infer};
use support_graph::synth::{SynthConfig, SynthDataset};

#[test]
fn every_shipped_model_loads_and_has_this_schema_version() {
    let dir = support_graph::support::models::assets_dir();
    for kind in [
        ModelKind::Support,
        ModelKind::Classes,
        ModelKind::Scenes,
        ModelKind::Priors,
        ModelKind::Colours,
    ] {
        let path = dir.join(kind.asset_file());
        let text = std::fs::read_to_string(&path).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["format"], "support-graph/model", "{}", path.display());
        assert_eq!(v["version"], MODEL_VERSION, "{}", path.display());
        assert_eq!(v["kind"], kind.name(), "{}", path.display());
    }
    Models::shipped().unwrap();
}

fn support_model_text() -> String {
    let dir = support_graph::support::models::assets_dir();
    std::fs::read_to_string(dir.join(ModelKind::Support.asset_file())).unwrap()
}

#[test]
fn a_model_of_another_version_kind_or_class_list_is_refused() {
    let path = std::path::Path::new("support-model.json");
    let mut v: serde_json::Value = serde_json::from_str(&support_model_text()).unwrap();
    v["version"] = serde_json::json!(MODEL_VERSION + 1);
    let e = ModelFile::<SupportClassifier>::parse(&v.to_string(), path, ModelKind::Support)
        .unwrap_err();
    assert!(
        e.to_string().contains("version") && e.to_string().contains("support-model.json"),
        "{e}"
    );
    let v: serde_json::Value = serde_json::from_str(&support_model_text()).unwrap();
    let e =
        ModelFile::<SupportClassifier>::parse(&v.to_string(), path, ModelKind::Scenes).unwrap_err();
    assert!(e.to_string().contains("expected a \"scenes\" model"), "{e}");
    let mut v: serde_json::Value = serde_json::from_str(&support_model_text()).unwrap();
    v["classes"][3] = serde_json::json!("spaceship");
    let e = ModelFile::<SupportClassifier>::parse(&v.to_string(), path, ModelKind::Support)
        .unwrap_err();
    assert!(e.to_string().contains("another class list"), "{e}");
    let e =
        ModelFile::<SupportClassifier>::parse("{ not json", path, ModelKind::Support).unwrap_err();
    assert!(e.to_string().contains("invalid JSON"), "{e}");
    // Weights of the wrong size are caught by the model's check.
    let mut m =
        ModelFile::<SupportClassifier>::parse(&support_model_text(), path, ModelKind::Support)
            .unwrap();
    m.model.model.weights[0].pop();
    assert!(m.model.check().is_err());
}

#[test]
fn an_empty_training_set_is_an_error() {
    let e = SupportClassifier::train::<FrameSamples>(&[], &FitConfig::default()).unwrap_err();
    assert!(matches!(e, LearnError::EmptyTrainingSet), "{e}");
}

fn frames(seed: u64, count: usize) -> Vec<PreparedFrame> {
    let d = SynthDataset::new(seed, count, SynthConfig::default());
    prepare_all(&d, &(0..d.len()).collect::<Vec<_>>(), &|_| {}).unwrap()
}

#[test]
fn inference_beats_both_baselines_on_generated_rooms() {
    // Seeds disjoint from the shipped models' training seed (7).
    let models = Models::shipped().unwrap();
    let cfg = SupportConfig::default();
    let fs = frames(4242, 12);
    let gcfg = GraphConfig::default();
    let mut scores = [SupportScore::default(); 3];
    for f in &fs {
        let input = InferenceInput {
            scene: None,
            classes: support_graph::regions::ClassCondition::Given,
            frame: &f.frame,
            analysis: &f.analysis,
            regions: &f.regions,
        };
        for (k, m) in [Method::Full, Method::Structure, Method::Nearest]
            .into_iter()
            .enumerate()
        {
            let inf = infer(&input, &models, &cfg, m);
            assert_eq!(inf.regions.len(), f.regions.len());
            assert!(
                inf.flags.iter().all(|x| !x.contains("LP failed")),
                "{:?}",
                inf.flags
            );
            let pred: Vec<_> = inf.regions.iter().map(|r| r.supporter).collect();
            let classes: Vec<u16> = f.regions.iter().map(|r| r.class).collect();
            let s = score_frame(&pred, &f.supporters, &classes);
            // One accuracy definition: the benchmark's, over the graphs' object vertices.
            let graph = from_inference(&f.frame, &f.analysis, &f.regions, &inf, &gcfg);
            let c = compare(&graph, &from_truth(f, &gcfg), &CompareConfig::default());
            assert_eq!(s, c.support, "frame {} method {k}", f.index);
            scores[k].add(s);
        }
    }
    let [full, structure, nearest] = scores.map(|s| s.accuracy());
    println!("support accuracy: full {full:.3}, structure {structure:.3}, nearest {nearest:.3}");
    assert!(full > 0.85, "{full}");
    assert!(
        full > structure && full > nearest,
        "{full} {structure} {nearest}"
    );
}

#[test]
fn no_regions_and_one_region_get_a_defined_answer() {
    let models = Models::shipped().unwrap();
    let mut fs = frames(77, 1);
    let f = &mut fs[0];
    let input = InferenceInput {
        scene: None,
        classes: support_graph::regions::ClassCondition::Given,
        frame: &f.frame,
        analysis: &f.analysis,
        regions: &[],
    };
    let inf = infer(&input, &models, &SupportConfig::default(), Method::Full);
    assert!(inf.regions.is_empty() && inf.flags.iter().any(|x| x == "no regions"));
    // One region that is not the floor: supported by something hidden.
    let one: Vec<_> = f
        .regions
        .iter()
        .filter(|r| r.class != 2)
        .take(1)
        .cloned()
        .map(|mut r| {
            r.id = 0;
            r.neighbours.clear();
            r
        })
        .collect();
    let input = InferenceInput {
        scene: None,
        classes: support_graph::regions::ClassCondition::Given,
        frame: &f.frame,
        analysis: &f.analysis,
        regions: &one,
    };
    let inf = infer(&input, &models, &SupportConfig::default(), Method::Full);
    assert_eq!(inf.regions.len(), 1);
    assert!(
        matches!(
            inf.regions[0].supporter,
            support_graph::regions::truth::RegionSupporter::Hidden { .. }
                | support_graph::regions::truth::RegionSupporter::Floor
        ),
        "{:?}",
        inf.regions[0]
    );
    assert!(
        inf.flags
            .iter()
            .any(|x| x.contains("no region can be the floor"))
            || inf.regions[0].class_name == "floor"
    );
}

#[test]
fn real_priors_against_the_defaults() {
    let Some(shared) = common::shared_dir("real_priors_against_the_defaults") else {
        return;
    };
    let nyu = shared.join("nyuv2");
    let mut real = Priors::empty(1.0);
    let n = real
        .add_nyu_test_labels(
            &nyu.join("h-0-0-nyuv2-meta-data/test_labels_40/nyuv2_test_class40.tgz"),
            &nyu.join("cleinc-bts/train_test_inputs/nyudepthv2_test_files_with_gt.txt"),
        )
        .unwrap();
    assert_eq!(n, 654);
    let rows = real
        .add_coca_bedrooms(
            &nyu.join("maandaan-COCA_GI16/data/training/SUNRGBD/bedroom_support_labels_v2.mat"),
        )
        .unwrap();
    assert!(rows > 4000, "{rows}");
    let defaults = Models::shipped().unwrap().priors;
    let cl = ClassList::builtin();
    let name = |c: Option<u16>| c.map_or("hidden".to_owned(), |c| cl.working_name(c).to_owned());
    let (mut agree, mut compared) = (0, 0);
    for c in &cl.working {
        if real.support_count(c.id) < 20.0 || defaults.support_count(c.id) < 20.0 {
            continue;
        }
        compared += 1;
        let r = real.top_supporters(c.id, 1)[0];
        let d = defaults.top_supporters(c.id, 1)[0];
        if (r.0, r.1) == (d.0, d.1) {
            agree += 1;
        } else {
            println!(
                "{}: real top supporter {} ({}), default {} ({})",
                c.name,
                name(r.0),
                r.1.name(),
                name(d.0),
                d.1.name()
            );
        }
    }
    println!("top supporter agrees for {agree} of {compared} classes");
    assert!(compared >= 5, "{compared}");
    // Class presence per scene type: the bedroom prior of a bed is high in both.
    let bed = cl.working_id("bed").unwrap();
    let bedroom = cl.scene_type_index("bedroom").unwrap();
    let (r, d) = (
        real.class_given_scene(bed, bedroom),
        defaults.class_given_scene(bed, bedroom),
    );
    println!("P(bed | bedroom): real {r:.3}, default {d:.3}");
    assert!(r > 0.5 && d > 0.5, "{r} {d}");
}

#[test]
fn a_held_supporter_is_kept_by_inference() {
    use support_graph::frame::support::SupportType;
    use support_graph::regions::truth::RegionSupporter;
    use support_graph::support::energy::{HeldSupport, infer_with};
    let models = Models::shipped().unwrap();
    let fs = frames(4243, 1);
    let f = &fs[0];
    let input = InferenceInput {
        scene: None,
        classes: support_graph::regions::ClassCondition::Given,
        frame: &f.frame,
        analysis: &f.analysis,
        regions: &f.regions,
    };
    let free = infer(&input, &models, &SupportConfig::default(), Method::Full);
    // Hold the first region that is not on a hidden supporter on a hidden one from behind.
    let i = free
        .regions
        .iter()
        .position(|r| matches!(r.supporter, RegionSupporter::Region { .. }))
        .unwrap();
    let held = HeldSupport {
        region: i,
        supporter: RegionSupporter::Hidden {
            support_type: SupportType::Behind,
        },
    };
    let inf = infer_with(
        &input,
        &models,
        &SupportConfig::default(),
        Method::Full,
        &[held],
    );
    assert_eq!(inf.regions[i].supporter, held.supporter);
    assert!(
        inf.energy >= free.energy - 1e-6,
        "{} < {}",
        inf.energy,
        free.energy
    );
}

/// Per class, how many generated objects are supported from below and from behind, over
/// `rooms` rooms of every scene type.
fn generated_type_counts(rooms: usize) -> std::collections::BTreeMap<&'static str, (usize, usize)> {
    use support_graph::frame::support::SupportType;
    let mut counts = std::collections::BTreeMap::new();
    let mut rng = support_graph::synth::rng::Rng::new(2024);
    for k in 0..rooms {
        let room = support_graph::synth::layout::build_room(k % 10, 1.0, &mut rng);
        for o in room.objects.iter().filter(|o| o.structure.is_none()) {
            let e = counts.entry(o.class).or_insert((0, 0));
            match o.support_type {
                SupportType::Below => e.0 += 1,
                SupportType::Behind => e.1 += 1,
            }
        }
    }
    counts
}

/// Generated rooms hold objects of one class both ways, so that the support type is not
/// fixed by the class: pictures and mirrors hung and standing, towels on counters and on
/// rails, bags on the floor and on hooks, televisions on cabinets and on walls, props on
/// surfaces and on walls.
#[test]
fn generated_rooms_hold_objects_of_one_class_both_ways() {
    let counts = generated_type_counts(400);
    let mut both = Vec::new();
    for (class, (below, behind)) in &counts {
        let n = below + behind;
        if n >= 30 && *below * 20 >= n && *behind * 20 >= n {
            both.push(*class);
        }
    }
    println!("held both ways (at least 5% each): {both:?}");
    for c in [
        "picture",
        "mirror",
        "towel",
        "bag",
        "television",
        "other prop",
    ] {
        assert!(both.contains(&c), "{c}: {:?}", counts.get(c));
    }
}

/// The generator's share of support from behind per class against COCA's real NYUv2
/// support lists (bedrooms), for the classes it holds both ways (doors, which COCA mostly
/// has standing on the floor, stay hung on their wall here).
#[test]
fn generated_support_types_follow_the_real_rates() {
    let Some(shared) = common::shared_dir("generated_support_types_follow_the_real_rates") else {
        return;
    };
    let mut real = Priors::empty(1.0);
    real.add_coca_bedrooms(
        &shared
            .join("nyuv2/maandaan-COCA_GI16/data/training/SUNRGBD/bedroom_support_labels_v2.mat"),
    )
    .unwrap();
    let cl = ClassList::builtin();
    let generated = generated_type_counts(400);
    let (mut compared, mut off) = (0, Vec::new());
    for c in &cl.working {
        let (below, behind) = real.type_counts(c.id);
        if below + behind < 20.0 {
            continue;
        }
        let real_share = behind / (below + behind);
        let Some(&(gb, gh)) = generated.get(c.name.as_str()) else {
            continue;
        };
        let gen_share = gh as f64 / (gb + gh).max(1) as f64;
        println!(
            "{:<14} COCA {:>4} supports, {:.2} from behind; generated {:>5}, {:.2}",
            c.name,
            below + behind,
            real_share,
            gb + gh,
            gen_share
        );
        // Classes the generator holds both ways are near the real share.
        if gb * 20 >= gb + gh && gh * 20 >= gb + gh && gb + gh >= 30 {
            compared += 1;
            if (gen_share - real_share).abs() > 0.15 {
                off.push(format!(
                    "{}: generated {gen_share:.2} from behind, COCA {real_share:.2}",
                    c.name
                ));
            }
        }
    }
    assert!(off.is_empty(), "{off:?}");
    assert!(compared >= 3, "{compared} classes compared");
}
