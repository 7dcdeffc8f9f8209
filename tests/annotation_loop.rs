//! Issue 19's annotation loop: the model's confidence in each supporter and the frames' doubt
//! order, training from an annotation folder, annotation statistics.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use support_graph::eval::support::judge;
use support_graph::frame::Dataset;
use support_graph::regions::prepare_all;
use support_graph::support::doubt::{DoubtMeasure, FrameDoubt, doubt_order};
use support_graph::support::{InferenceInput, Method, Models, SupportConfig, infer};
use support_graph::synth::{SynthConfig, SynthDataset};

/// On generated rooms the shipped models never saw, every region of the full method has a
/// confidence in [0, 1], right supporters are surer than wrong ones on average, the nearest
/// baseline has none, and the doubt order is the same computed twice and from shuffled input.
#[test]
fn confidence_separates_right_from_wrong_supporters_and_the_doubt_order_is_deterministic() {
    let models = Models::shipped().unwrap();
    let cfg = SupportConfig::default();
    let d = SynthDataset::new(4250, 8, SynthConfig::default());
    let fs = prepare_all(&d, &(0..d.len()).collect::<Vec<_>>(), &|_| {}).unwrap();
    let (mut right, mut wrong) = (Vec::new(), Vec::new());
    let mut doubts = Vec::new();
    for f in &fs {
        let input = InferenceInput {
            scene: None,
            classes: support_graph::regions::ClassCondition::Given,
            frame: &f.frame,
            analysis: &f.analysis,
            regions: &f.regions,
        };
        let inf = infer(&input, &models, &cfg, Method::Full);
        for (r, truth) in inf.regions.iter().zip(&f.supporters) {
            let c = r.confidence.expect("every region of the full method");
            assert!((0.0..=1.0).contains(&c.probability), "{c:?}");
            if matches!(
                truth,
                support_graph::regions::truth::RegionSupporter::Region { .. }
                    | support_graph::regions::truth::RegionSupporter::Hidden { .. }
            ) {
                if judge(r.supporter, *truth).1 {
                    right.push(c.probability);
                } else {
                    wrong.push(c.probability);
                }
            }
        }
        doubts.push(FrameDoubt::of(f.index, &inf));
        let near = infer(&input, &models, &cfg, Method::Nearest);
        assert!(near.regions.iter().all(|r| r.confidence.is_none()));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    println!(
        "mean confidence: right supporter and type {:.3} ({}), wrong {:.3} ({})",
        mean(&right),
        right.len(),
        mean(&wrong),
        wrong.len()
    );
    assert!(!right.is_empty() && !wrong.is_empty());
    assert!(mean(&right) > mean(&wrong) + 0.1);
    for m in [
        DoubtMeasure::Lowest,
        DoubtMeasure::Mean,
        DoubtMeasure::ExpectedWrong,
    ] {
        let order = doubt_order(&doubts, m);
        let mut shuffled = doubts.clone();
        shuffled.rotate_left(3);
        shuffled.swap(0, 4);
        assert_eq!(doubt_order(&shuffled, m), order, "{m:?}");
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..fs.len()).collect::<Vec<_>>());
        // Least confident first.
        let key = |i: usize| doubts[i].confidence(m).unwrap();
        assert!(order.windows(2).all(|w| key(w[0]) <= key(w[1])), "{m:?}");
    }
}

mod from_annotations {
    use std::sync::atomic::AtomicBool;

    use support_graph::annotate::store::{AnnotationFolder, AtomicWriter};
    use support_graph::annotate::training::{
        CollectOptions, collect, plan, train_from_annotations,
    };
    use support_graph::annotate::{Annotation, Edit};
    use support_graph::features::{SupportContext, support_features};
    use support_graph::frame::support::{FrameAnnotation, SupportType};
    use support_graph::frame::{Dataset, Frame, FrameError, FrameInfo};
    use support_graph::graph::build::GraphConfig;
    use support_graph::learn::support::{BEHIND, NONE};
    use support_graph::learn::{ModelKind, TrainConfig};
    use support_graph::regions::PreparedFrame;
    use support_graph::regions::truth::RegionSupporter;
    use support_graph::synth::{SynthConfig, SynthDataset};
    use support_graph::util::progress::Progress;

    /// A dataset whose frames carry no ground truth of their own (as real frames nobody
    /// has annotated).
    struct NoTruth(SynthDataset);

    impl Dataset for NoTruth {
        fn describe(&self) -> String {
            format!("{} without its truth", self.0.describe())
        }
        fn frames(&self) -> &[FrameInfo] {
            self.0.frames()
        }
        fn load(&self, index: usize) -> Result<Frame, FrameError> {
            self.0.load(index)
        }
    }

    fn prepared(d: &dyn Dataset, index: usize) -> (PreparedFrame, Option<FrameAnnotation>) {
        let (frame, truth) = d.load_annotated(index).unwrap();
        (PreparedFrame::prepare(index, frame, truth.as_ref()), truth)
    }

    /// The frame's annotation from its truth with one supporter changed: object `k` (a
    /// region supported from below by another region) now hangs from behind on region `m`.
    fn edited(f: &PreparedFrame) -> (Annotation, usize, usize) {
        let cl = support_graph::frame::classes::ClassList::builtin();
        let colours: Vec<Option<String>> = f
            .colours
            .iter()
            .map(|c| c.and_then(|c| cl.colours.get(c).cloned()))
            .collect();
        let mut a = Annotation::from_regions(&f.frame, &f.regions, &f.supporters, &colours);
        let (k, j) = f
            .supporters
            .iter()
            .enumerate()
            .find_map(|(k, s)| match s {
                RegionSupporter::Region {
                    region,
                    support_type: SupportType::Below,
                } => Some((k, *region)),
                _ => None,
            })
            .expect("a region supported from below");
        let m = (0..f.regions.len()).find(|&m| m != k && m != j).unwrap();
        a.apply(&Edit::SetSupporter {
            object: k,
            supporter: RegionSupporter::Region {
                region: m,
                support_type: SupportType::Behind,
            },
        })
        .unwrap();
        (a, k, m)
    }

    fn save(folder: &AnnotationFolder, f: &PreparedFrame, a: &Annotation) {
        let d = a.derive(&f.frame, &f.analysis, &f.regions);
        let g = a.graph(&f.analysis, &d, &GraphConfig::default());
        folder.save(a, &g, &AtomicWriter).unwrap();
    }

    /// A supporter edited and verified in the viewer is exactly what training reads: the
    /// (object, new supporter) pair is among the training pairs labelled "behind", the old
    /// pair is labelled "none", and P_SP's sample holds the new supporter. An edited frame
    /// that is not verified is not read unless asked; a broken annotation file is named and
    /// skipped; frames with neither an annotation nor truth are skipped and counted.
    #[test]
    fn training_reads_exactly_the_authored_supporters() {
        let dir = tempfile::tempdir().unwrap();
        let folder = AnnotationFolder::new(dir.path());
        let d = NoTruth(SynthDataset::new(4260, 4, SynthConfig::default()));
        let truth = SynthDataset::new(4260, 4, SynthConfig::default());
        // Frame 0: edited and verified. Frame 1: edited, not verified. Frame 2: a broken
        // annotation file. Frame 3: nothing.
        let (f0, _) = prepared(&truth, 0);
        let (mut a0, k, m) = edited(&f0);
        a0.apply(&Edit::SetVerified { verified: true }).unwrap();
        save(&folder, &f0, &a0);
        let (f1, _) = prepared(&truth, 1);
        let (a1, k1, m1) = edited(&f1);
        save(&folder, &f1, &a1);
        let broken = folder.annotation_path(&d.frames()[2].name);
        std::fs::write(
            &broken,
            "{ \"format\": \"support-graph/annotation\", \"version\": 1, ",
        )
        .unwrap();

        let never = AtomicBool::new(false);
        let p = plan(&d, &folder, CollectOptions::default());
        assert_eq!(p.not_verified, vec![1]);
        assert_eq!(p.warnings.len(), 1, "{:?}", p.warnings);
        assert!(
            p.warnings[0].contains(&broken.display().to_string()),
            "{:?}",
            p.warnings
        );
        let (samples, report) = collect(&d, &p, &|_| {}, &never).unwrap();
        assert_eq!(report.verified, vec![0]);
        assert!(report.edited.is_empty() && report.dataset.is_empty());
        assert_eq!(report.skipped, vec![1, 2, 3]);
        assert_eq!(samples.len(), 1);
        let s = &samples[0];
        assert_eq!(s.index, 0);
        let want = RegionSupporter::Region {
            region: m,
            support_type: SupportType::Behind,
        };
        assert_eq!(s.regions[k].supporter, want);
        let ctx = SupportContext::new(&f0.regions, f0.analysis.camera());
        let same = |a: &[f64; 20], b: &[f64; 20]| {
            a.iter()
                .zip(b)
                .all(|(x, y)| x == y || (x.is_nan() && y.is_nan()))
        };
        let new_pair = support_features(&ctx, &f0.regions[k], &f0.regions[m]);
        let labels: Vec<usize> = s
            .support_pairs
            .iter()
            .filter(|(x, _)| same(x, &new_pair))
            .map(|p| p.1)
            .collect();
        assert_eq!(labels, vec![BEHIND], "the authored pair, labelled behind");
        let RegionSupporter::Region { region: j, .. } = f0.supporters[k] else {
            unreachable!()
        };
        let old_pair = support_features(&ctx, &f0.regions[k], &f0.regions[j]);
        assert!(
            s.support_pairs
                .iter()
                .filter(|(x, _)| same(x, &old_pair))
                .all(|p| p.1 == NONE)
        );

        // With the edited frames asked for, frame 1's edit is read too.
        let p = plan(
            &d,
            &folder,
            CollectOptions {
                include_edited: true,
            },
        );
        let (samples, report) = collect(&d, &p, &|_| {}, &never).unwrap();
        assert_eq!(
            (report.verified.clone(), report.edited.clone()),
            (vec![0], vec![1])
        );
        assert_eq!(
            samples[1].regions[k1].supporter,
            RegionSupporter::Region {
                region: m1,
                support_type: SupportType::Behind,
            }
        );

        // Over the dataset's own truth: the authored frame overrides it, the others keep it.
        let p = plan(&truth, &folder, CollectOptions::default());
        let (samples, report) = collect(&truth, &p, &|_| {}, &never).unwrap();
        assert_eq!(report.verified, vec![0]);
        assert_eq!(report.dataset, vec![1, 2, 3]);
        assert_eq!(samples[0].regions[k].supporter, want);
        assert_eq!(samples[1].regions[k1].supporter, f1.supporters[k1]);

        // Cancelled: no models.
        let cancel = AtomicBool::new(true);
        let cfg = TrainConfig::new("t".into(), vec![ModelKind::Support]);
        assert!(matches!(
            train_from_annotations(
                &truth,
                &folder,
                CollectOptions::default(),
                &cfg,
                &|_| {},
                &cancel
            ),
            Err(support_graph::learn::LearnError::Cancelled)
        ));
    }

    /// An annotation goes onto the regions it was made on or not at all: one made on another
    /// frame's regions (same name) is a warning and the frame keeps the dataset's truth; an
    /// annotation file naming no frame of the dataset is a warning; pixel runs past the image
    /// neither panic nor allocate without bound.
    #[test]
    fn annotations_that_do_not_fit_are_told_and_the_truth_is_kept() {
        let dir = tempfile::tempdir().unwrap();
        let folder = AnnotationFolder::new(dir.path());
        let truth = SynthDataset::new(4261, 2, SynthConfig::default());
        let (f0, _) = prepared(&truth, 0);
        let (f1, _) = prepared(&truth, 1);
        // Frame 1's annotation, renamed to frame 0: its regions are frame 1's.
        let (mut a1, _, _) = edited(&f1);
        a1.apply(&Edit::SetVerified { verified: true }).unwrap();
        a1.frame.index = f0.frame.source.index;
        a1.frame.name = f0.frame.source.name.clone();
        save(&folder, &f1, &a1);
        // An annotation of a frame the dataset does not have.
        let (mut stray, _, _) = edited(&f0);
        stray.frame.name = "kitchen-0099".into();
        save(&folder, &f0, &stray);
        let never = AtomicBool::new(false);
        let p = plan(&truth, &folder, CollectOptions::default());
        assert!(
            p.warnings
                .iter()
                .any(|w| w.contains("kitchen-0099") && w.contains("matches no frame")),
            "{:?}",
            p.warnings
        );
        let (_, report) = collect(&truth, &p, &|_| {}, &never).unwrap();
        assert!(report.verified.is_empty(), "{report:?}");
        assert_eq!(report.dataset, vec![0, 1]);
        assert!(
            report
                .warnings
                .iter()
                .any(|w| w.contains("it was made on") && w.contains("not taken")),
            "{:?}",
            report.warnings
        );
        // Runs past the image: clamped when derived, refused when beyond any frame.
        let (mut a0, _, _) = edited(&f0);
        a0.objects[0].added = vec![[400_000, 50]];
        let d = a0.derive(&f0.frame, &f0.analysis, &f0.regions);
        let n = f0.frame.depth.metres.len() as u32;
        assert!(d.regions.iter().all(|r| r.pixels.iter().all(|&p| p < n)));
        a0.objects[0].added = vec![[0, u32::MAX]];
        let d = a0.derive(&f0.frame, &f0.analysis, &f0.regions);
        assert!(d.regions.iter().all(|r| r.pixels.len() <= n as usize));
        let path = folder.annotation_path(&f0.frame.source.name);
        std::fs::write(&path, support_graph::annotate::store::annotation_json(&a0)).unwrap();
        let e = support_graph::annotate::store::read_annotation(&path).unwrap_err();
        assert!(e.to_string().contains("objects[0].added"), "{e}");
        // Overlapping runs (a file the viewer never writes) are refused too.
        a0.objects[0].added = vec![[10, 5], [12, 3]];
        std::fs::write(&path, support_graph::annotate::store::annotation_json(&a0)).unwrap();
        let e = support_graph::annotate::store::read_annotation(&path).unwrap_err();
        assert!(e.to_string().contains("overlaps"), "{e}");
    }

    /// Every model trained from an annotation folder records the folder and the frames in
    /// its file; progress reaches the end.
    #[test]
    fn models_trained_from_annotations_record_what_they_were_trained_on() {
        let dir = tempfile::tempdir().unwrap();
        let folder = AnnotationFolder::new(dir.path().join("ann"));
        let truth = SynthDataset::new(4270, 6, SynthConfig::default());
        let (f0, _) = prepared(&truth, 0);
        let (mut a0, _, _) = edited(&f0);
        a0.apply(&Edit::SetVerified { verified: true }).unwrap();
        save(&folder, &f0, &a0);
        let seen = std::sync::Mutex::new(Vec::new());
        let t = train_from_annotations(
            &truth,
            &folder,
            CollectOptions::default(),
            &TrainConfig::all("synth:4270:6".into()),
            &|p| seen.lock().unwrap().push(p),
            &AtomicBool::new(false),
        )
        .unwrap();
        let seen = seen.into_inner().unwrap();
        assert_eq!(seen.last(), Some(&Progress::Done));
        assert!(seen.contains(&Progress::Frames { done: 6, total: 6 }));
        let out = dir.path().join("models");
        let written = t.save_all(&out).unwrap();
        assert_eq!(written.len(), 5);
        for p in &written {
            let v: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
            let a = &v["training"]["annotations"];
            assert_eq!(
                a["folder"],
                folder.dir.display().to_string(),
                "{}",
                p.display()
            );
            assert_eq!(a["verified"][0], truth.frames()[0].name);
            assert_eq!(a["dataset_frames"], 5);
            assert_eq!(v["training"]["dataset"], "synth:4270:6");
        }
        let m = support_graph::support::Models::load(&out).unwrap();
        // The held-out frames' samples measure the new set as its files record, so the set
        // in use measured on them (the Models window) is measured alike.
        assert!(!t.held_out.is_empty());
        assert!(
            t.held_out
                .iter()
                .all(|s| support_graph::learn::is_held_out(s.index))
        );
        let on_same = support_graph::annotate::training::held_out_accuracy(&m, &t.held_out);
        let recorded = |e: Option<&support_graph::learn::Evaluation>| e.unwrap().accuracy();
        assert_eq!(
            on_same[0],
            (
                ModelKind::Support,
                recorded(t.models.support.as_ref().unwrap().held_out.as_ref())
            )
        );
        assert_eq!(
            on_same[1],
            (
                ModelKind::Classes,
                recorded(t.models.classes.as_ref().unwrap().held_out.as_ref())
            )
        );
    }
}

mod statistics {
    use support_graph::annotate::store::{
        AnnotationFolder, AnnotationStats, AtomicWriter, FrameStatus,
    };
    use support_graph::annotate::{Annotation, Edit};
    use support_graph::frame::support::SupportType;
    use support_graph::graph::build::GraphConfig;
    use support_graph::regions::prepare_all;
    use support_graph::regions::truth::RegionSupporter;
    use support_graph::support::{InferenceInput, Method, Models, SupportConfig, infer};
    use support_graph::synth::{SynthConfig, SynthDataset};

    /// Corrections are counted against the inferred annotation, kept in status.json by the
    /// store, kept when a later save gives none, and a status.json of statuses alone (as
    /// earlier builds wrote) still reads.
    #[test]
    fn statistics_are_counted_saved_and_old_status_files_still_read() {
        let d = SynthDataset::new(4280, 1, SynthConfig::default());
        let f = prepare_all(&d, &[0], &|_| {}).unwrap().remove(0);
        let models = Models::shipped().unwrap();
        let inf = infer(
            &InferenceInput {
                frame: &f.frame,
                analysis: &f.analysis,
                regions: &f.regions,
                scene: None,
                classes: support_graph::regions::ClassCondition::Given,
            },
            &models,
            &SupportConfig::default(),
            Method::Full,
        );
        let inferred = Annotation::from_inference(&f.frame, &f.regions, &inf);
        let mut a = inferred.clone();
        let (k, _) = a
            .live_objects()
            .find(|(_, o)| matches!(o.supporter, RegionSupporter::Region { .. }))
            .unwrap();
        let other = a.live_objects().map(|(j, _)| j).find(|&j| j != k).unwrap();
        // One supporter changed, one type flipped (a third object), one class changed.
        let flip = a
            .live_objects()
            .find(|(j, o)| *j != k && o.supporter.support_type().is_some())
            .map(|(j, _)| j)
            .unwrap();
        a.apply(&Edit::FlipSupportType { object: flip }).unwrap();
        a.apply(&Edit::SetSupporter {
            object: k,
            supporter: RegionSupporter::Hidden {
                support_type: SupportType::Below,
            },
        })
        .unwrap();
        let class = if a.objects[other].class == 5 { 6 } else { 5 };
        a.apply(&Edit::SetClass {
            object: other,
            class,
        })
        .unwrap();
        a.apply(&Edit::SetVerified { verified: true }).unwrap();
        let mut stats = AnnotationStats::corrections(&inferred, &a);
        assert_eq!(
            (
                stats.supporter_corrections,
                stats.type_corrections,
                stats.class_corrections
            ),
            (1, 1, 1),
            "{stats:?}"
        );
        assert_eq!(stats.objects, f.regions.len());
        stats.seconds_to_verified = Some(42.5);

        let dir = tempfile::tempdir().unwrap();
        let folder = AnnotationFolder::new(dir.path());
        let dd = a.derive(&f.frame, &f.analysis, &f.regions);
        let g = a.graph(&f.analysis, &dd, &GraphConfig::default());
        folder
            .save_with_stats(&a, &g, Some(&stats), &AtomicWriter)
            .unwrap();
        let name = a.frame.name.clone();
        let r = folder.records().unwrap();
        assert_eq!(r[&name].status, FrameStatus::Verified);
        assert_eq!(r[&name].stats.as_ref(), Some(&stats));
        // A save without statistics keeps them.
        folder.save(&a, &g, &AtomicWriter).unwrap();
        assert_eq!(
            folder.records().unwrap()[&name].stats.as_ref(),
            Some(&stats)
        );

        // An old status file: statuses only.
        std::fs::write(
            folder.status_path(),
            format!("{{\n  \"{name}\": \"edited\",\n  \"other-frame\": \"verified\"\n}}"),
        )
        .unwrap();
        let r = folder.records().unwrap();
        assert_eq!(r[&name].status, FrameStatus::Edited);
        assert!(r[&name].stats.is_none());
        assert_eq!(
            folder.statuses().unwrap()["other-frame"],
            FrameStatus::Verified
        );
        // Saving over it upgrades the file and keeps the other frame.
        folder
            .save_with_stats(&a, &g, Some(&stats), &AtomicWriter)
            .unwrap();
        let r = folder.records().unwrap();
        assert_eq!(r["other-frame"].status, FrameStatus::Verified);
        assert_eq!(r[&name].stats.as_ref(), Some(&stats));
    }
}

mod command_line {
    use support_graph::annotate::store::{AnnotationFolder, AnnotationStats, AtomicWriter};
    use support_graph::annotate::{Annotation, Edit};
    use support_graph::frame::Dataset;
    use support_graph::frame::support::SupportType;
    use support_graph::graph::build::GraphConfig;
    use support_graph::regions::prepare_all;
    use support_graph::regions::truth::RegionSupporter;
    use support_graph::synth::{SynthConfig, SynthDataset};

    fn run(args: &[&str]) -> (bool, String) {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_support-graph"))
            .args(args)
            .output()
            .unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        (out.status.success(), text)
    }

    /// Two folders of the same two frames, the second with one supporter changed in its
    /// first frame; both verified with statistics.
    fn folders(root: &std::path::Path) -> (AnnotationFolder, AnnotationFolder) {
        let d = SynthDataset::new(4290, 6, SynthConfig::default());
        let fs = prepare_all(&d, &[0, 1], &|_| {}).unwrap();
        let cl = support_graph::frame::classes::ClassList::builtin();
        let (a, b) = (
            AnnotationFolder::new(root.join("a")),
            AnnotationFolder::new(root.join("b")),
        );
        for (k, f) in fs.iter().enumerate() {
            let colours: Vec<Option<String>> = f
                .colours
                .iter()
                .map(|c| c.and_then(|c| cl.colours.get(c).cloned()))
                .collect();
            let start = Annotation::from_regions(&f.frame, &f.regions, &f.supporters, &colours);
            let mut x = start.clone();
            x.apply(&Edit::SetVerified { verified: true }).unwrap();
            let mut y = x.clone();
            if k == 0 {
                let (o, _) = y
                    .live_objects()
                    .find(|(_, o)| {
                        matches!(o.supporter, RegionSupporter::Region { .. })
                            && support_graph::eval::support::counts_as_object(o.class)
                    })
                    .unwrap();
                y.apply(&Edit::SetSupporter {
                    object: o,
                    supporter: RegionSupporter::Hidden {
                        support_type: SupportType::Behind,
                    },
                })
                .unwrap();
            }
            for (folder, ann) in [(&a, &x), (&b, &y)] {
                let dd = ann.derive(&f.frame, &f.analysis, &f.regions);
                let g = ann.graph(&f.analysis, &dd, &GraphConfig::default());
                let mut stats = AnnotationStats::corrections(&start, ann);
                stats.seconds_to_verified = Some(30.0 + 10.0 * k as f64);
                folder
                    .save_with_stats(ann, &g, Some(&stats), &AtomicWriter)
                    .unwrap();
            }
        }
        assert_eq!(d.frames()[0].name, fs[0].frame.source.name);
        (a, b)
    }

    #[test]
    fn annotations_prints_progress_and_agreement_and_train_reads_the_folder() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = folders(dir.path());
        let (pa, pb) = (a.dir.display().to_string(), b.dir.display().to_string());
        let (ok, text) = run(&[
            "annotations",
            &pa,
            "--against",
            &pb,
            "--data",
            "synth:4290:6",
        ]);
        assert!(ok, "{text}");
        assert!(text.contains("frames verified 2 of 6"), "{text}");
        assert!(
            text.contains("corrections per frame (2 frames with statistics"),
            "{text}"
        );
        assert!(text.contains("mean 35 s (2 frames)"), "{text}");
        assert!(text.contains("2 frames in both"), "{text}");
        assert!(text.contains("objects only"), "{text}");
        assert!(!text.contains("support accuracy 1.000"), "{text}");
        // One folder against itself is refused; against a copy of itself it agrees fully.
        let (ok, refused) = run(&["annotations", &pa, "--against", &pa]);
        assert!(!ok && refused.contains("one folder"), "{refused}");
        let copy = dir.path().join("a-copy");
        std::fs::create_dir_all(&copy).unwrap();
        for e in std::fs::read_dir(&a.dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, copy.join(p.file_name().unwrap())).unwrap();
            }
        }
        let (ok, same) = run(&["annotations", &pa, "--against", copy.to_str().unwrap()]);
        assert!(ok, "{same}");
        assert!(
            same.contains("support accuracy 1.000, with type 1.000"),
            "{same}"
        );
        assert!(same.contains("Naive 0.0000"), "{same}");

        let out = dir.path().join("models");
        let (ok, text) = run(&[
            "train",
            "all",
            "--data",
            "synth:4290:6",
            "--annotations",
            &pb,
            "--out",
            &out.display().to_string(),
        ]);
        assert!(ok, "{text}");
        assert!(
            text.contains("6 frames trained on: 2 annotated and verified, 0 annotated and edited, 4 with the dataset's own truth; 0 skipped"),
            "{text}"
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("support-model.json")).unwrap())
                .unwrap();
        assert_eq!(v["training"]["annotations"]["folder"], pb);
        let (ok, text) = run(&["train", "all", "--annotations", &pb, "--out", "x"]);
        assert!(!ok && text.contains("--annotations needs --data"), "{text}");
    }
}

mod style {
    use support_graph::frame::support::SupportType;
    use support_graph::synth::layout::{Style, build_room, build_room_styled};
    use support_graph::synth::rng::Rng;
    use support_graph::synth::{SynthConfig, generate};

    /// FNV-1a (64 bits) of bytes.
    fn fnv(bytes: &[u8]) -> u64 {
        bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
        })
    }

    /// The default style is what it was before the style knob, byte for byte, but for the
    /// shading: the files `generate --count 4 --seed 1` writes (every file of each frame
    /// folder but `rgb.png`, in name order) hash to what the build before the knob wrote
    /// (the shading draws its frame parameters from one value of the generator's random
    /// stream, as before, so layout, depth, labels and truth are unchanged); `rgb.png` hashes
    /// to today's shading; and a room built through the styled builder in the default style
    /// is the plain builder's room.
    #[test]
    fn the_default_style_is_unchanged() {
        // FNV-1a of the concatenated files but rgb.png of frame folders 0000..0003, as the
        // build before the style knob wrote them (commit bc02170's generator), and of rgb.png
        // as the shading writes it with material patterns and cast shadows.
        let before = [
            0x4cdf_4f1d_9e6a_3ffe_u64,
            0x75cc_8436_8a52_5d15,
            0x1be4_a4f2_24f7_b868,
            0x754d_79b6_8a2a_05fc,
        ];
        let rgb = [
            0x5d5d_ced1_7c7c_5342_u64,
            0xf8e0_ac8d_9544_def9,
            0xba62_6492_02ba_32d5,
            0x2f4b_960b_d7c2_33e3,
        ];
        let dir = tempfile::tempdir().unwrap();
        for (k, (want, want_rgb)) in before.iter().zip(rgb).enumerate() {
            let out = dir.path().join(format!("{k:04}"));
            support_graph::synth::write(&generate(1, k, &SynthConfig::default()), &out).unwrap();
            let mut names: Vec<_> = std::fs::read_dir(&out)
                .unwrap()
                .map(|e| e.unwrap().path())
                .collect();
            names.sort();
            let bytes: Vec<u8> = names
                .iter()
                .filter(|p| !p.ends_with("rgb.png"))
                .flat_map(|p| std::fs::read(p).unwrap())
                .collect();
            assert_eq!(fnv(&bytes), *want, "frame {k}: {names:?}");
            assert_eq!(
                fnv(&std::fs::read(out.join("rgb.png")).unwrap()),
                want_rgb,
                "frame {k}: rgb.png"
            );
        }
        for k in 0..20 {
            let a = build_room(k % 10, 1.0, &mut Rng::new(77 + k as u64));
            let b = build_room_styled(k % 10, 1.0, Style::Default, &mut Rng::new(77 + k as u64));
            assert_eq!(format!("{:?}", a.objects), format!("{:?}", b.objects));
        }
    }

    /// Style B has other class-support statistics (pictures mostly standing, televisions
    /// mostly hung), other colours (walls mostly not white) and its own frame names; its
    /// spec is `synth:SEED:COUNT:style=b`.
    #[test]
    fn style_b_has_other_statistics_colours_and_names() {
        let share = |style: Style| {
            let (mut pictures, mut standing, mut tvs, mut hung, mut white_walls, mut walls) =
                (0, 0, 0, 0, 0, 0);
            for k in 0..300 {
                let room = build_room_styled(k % 10, 1.0, style, &mut Rng::new(5000 + k as u64));
                for o in &room.objects {
                    match (o.class, o.support_type) {
                        ("picture", t) => {
                            pictures += 1;
                            standing += usize::from(t == SupportType::Below);
                        }
                        ("television", t) => {
                            tvs += 1;
                            hung += usize::from(t == SupportType::Behind);
                        }
                        ("wall", _) => {
                            walls += 1;
                            white_walls += usize::from(o.colour == 6);
                        }
                        _ => {}
                    }
                }
            }
            (
                standing as f64 / pictures as f64,
                hung as f64 / tvs as f64,
                white_walls as f64 / walls as f64,
            )
        };
        let (a, b) = (share(Style::Default), share(Style::B));
        println!("pictures standing, televisions hung, white walls: default {a:?}, b {b:?}");
        assert!(a.0 < 0.5 && b.0 > 0.6, "{a:?} {b:?}");
        assert!(a.1 < 0.3 && b.1 > 0.45, "{a:?} {b:?}");
        assert!(a.2 > 0.5 && b.2 < 0.3, "{a:?} {b:?}");
        let d = support_graph::open_dataset(std::path::Path::new("synth:3:2:style=b")).unwrap();
        assert_eq!(d.frames()[1].name, "synth-b-3-0001");
        assert!(d.describe().contains("style b"));
        let err = support_graph::open_dataset(std::path::Path::new("synth:3:2:style=z"))
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("style=b"), "{err}");
    }
}

/// `annotation-cost` (issue 37): the corrections from the frame as the viewer opens it to its
/// truth, with classes from the labels and from the classifier; from the labels no class
/// needs correcting, and the classifier's start needs at least as many corrections.
#[test]
fn annotation_cost_counts_corrections_from_both_starting_points() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_support-graph"))
        .args(["annotation-cost", "synth:5000:3"])
        .output()
        .expect("run support-graph");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("synth-5000-"))
        .collect();
    assert_eq!(rows.len(), 3, "{text}");
    let all = text
        .lines()
        .find(|l| l.starts_with("all "))
        .expect("a total row");
    // "all  OBJECTS  c / s / t = N  c / s / t = M"
    let sums: Vec<usize> = all
        .split('=')
        .skip(1)
        .filter_map(|x| x.split_whitespace().next()?.parse().ok())
        .collect();
    assert_eq!(sums.len(), 2, "{all}");
    assert!(sums[0] <= sums[1], "{all}");
    let labels_classes: usize = all
        .split_whitespace()
        .nth(2)
        .and_then(|x| x.parse().ok())
        .expect("class corrections");
    assert_eq!(labels_classes, 0, "{all}");
}
