//! Training from frames' samples: the samples hold exactly what the trainers used to read of
//! the frames, and models trained from samples cached on disk are the same, bit for bit, as
//! those trained from samples in memory.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeSet;

use support_graph::features::colour::colour_features;
use support_graph::features::region::region_features;
use support_graph::features::scene::dense_descriptors;
use support_graph::frame::Dataset;
use support_graph::learn::samples::{
    FrameSamples, SAMPLES_VERSION, cache_file, load_samples, samples_of,
};
use support_graph::learn::support::frame_pairs;
use support_graph::learn::{
    ModelKind, TrainConfig, Trained, TrainedModels, is_held_out, train_all,
};
use support_graph::regions::ClassCondition;
use support_graph::regions::{PreparedFrame, prepare_all};
use support_graph::support::Models;
use support_graph::synth::{SynthConfig, SynthDataset};

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// The samples of every region, pair and descriptor equal what the trainers computed from
/// the frame itself (bit for bit, NaN included), and P_C of a region's samples equals P_C of
/// the region, with and without its own class scores.
#[test]
fn samples_hold_what_the_frames_give() {
    let d = SynthDataset::new(31, 3, SynthConfig::default());
    let mut frames: Vec<PreparedFrame> =
        prepare_all(&d, &(0..d.len()).collect::<Vec<_>>(), &|_| {}).unwrap();
    // One region without class scores in each frame: P_C reads its features.
    for f in &mut frames {
        let r = f.regions.iter_mut().find(|r| r.class > 2).unwrap();
        r.class_probs.iter_mut().for_each(|p| *p = 0.0);
    }
    let classes = Models::shipped().unwrap().classes;
    for f in &frames {
        let s = FrameSamples::new(f);
        assert_eq!(s.version, SAMPLES_VERSION);
        assert_eq!((s.index, s.scene_type), (f.index, f.frame.scene_type));
        let labels: BTreeSet<u16> = f
            .frame
            .labels
            .as_ref()
            .unwrap()
            .values
            .iter()
            .copied()
            .collect();
        let want: Vec<u16> = labels.into_iter().filter(|&c| c > 0).collect();
        assert_eq!(s.label_classes.as_deref(), Some(&want[..]));
        let pairs = frame_pairs(f);
        assert!(!pairs.is_empty());
        assert_eq!(s.support_pairs.len(), pairs.len());
        for (a, b) in s.support_pairs.iter().zip(&pairs) {
            assert_eq!((bits(&a.0), a.1), (bits(&b.0), b.1));
        }
        assert_eq!(s.regions.len(), f.regions.len());
        let mut without_scores = 0;
        for (k, (rs, r)) in s.regions.iter().zip(&f.regions).enumerate() {
            assert_eq!(rs.class, r.class);
            assert_eq!(rs.supporter, f.supporters[k]);
            assert_eq!(rs.colour, f.colours[k]);
            let features = region_features(
                &f.frame,
                &f.analysis.normals,
                &f.analysis.alignment,
                &f.analysis.room,
                r,
            );
            assert_eq!(bits(&rs.features), bits(&features), "region {k}");
            assert_eq!(
                bits(&rs.colour_features),
                bits(&colour_features(&f.frame, &r.pixels))
            );
            assert_eq!(rs.class_scores.is_some(), r.has_class_scores());
            without_scores += usize::from(rs.class_scores.is_none());
            assert_eq!(
                bits(&classes.probabilities_of_samples(rs)),
                bits(&classes.region_probabilities(
                    &f.frame,
                    &f.analysis,
                    r,
                    ClassCondition::Given
                )),
                "P_C of region {k}"
            );
        }
        assert_eq!(without_scores, 1);
        let dense = dense_descriptors(&f.frame, &f.analysis);
        assert_eq!(s.descriptors.len(), dense.len());
        for (a, b) in s.descriptors.iter().zip(&dense) {
            assert_eq!(
                (a.x.to_bits(), a.y.to_bits()),
                (b.x.to_bits(), b.y.to_bits())
            );
            assert!(
                a.values
                    .iter()
                    .zip(&b.values)
                    .all(|(p, q)| p.to_bits() == q.to_bits())
            );
        }
    }
}

/// A trained model as JSON, with its held-out confusion table and frame counts.
fn text<T: serde::Serialize>(t: &Trained<T>) -> String {
    format!(
        "{}\n{:?}\n{} {}",
        serde_json::to_string(&t.model).unwrap(),
        t.held_out.as_ref().map(|e| &e.confusion),
        t.frames,
        t.held_out_frames
    )
}

/// Each trained model as [`text`].
fn model_texts(t: &TrainedModels) -> Vec<String> {
    vec![
        text(t.support.as_ref().unwrap()),
        text(t.classes.as_ref().unwrap()),
        text(t.scenes.as_ref().unwrap()),
        text(t.colours.as_ref().unwrap()),
        text(t.priors.as_ref().unwrap()),
    ]
}

/// Samples written to a cache folder and read back train the same five models as samples
/// in memory; a second run reads every frame from the cache; a cached file of another
/// version or a damaged one is computed again.
#[test]
fn models_from_cached_samples_are_identical() {
    let d = SynthDataset::new(32, 10, SynthConfig::default());
    let indices: Vec<usize> = (0..d.len()).collect();
    let frames = prepare_all(&d, &indices, &|_| {}).unwrap();
    let in_memory = samples_of(&frames);
    drop(frames);
    let cfg = TrainConfig::all("synth:32:10".into());
    let want = train_all(&in_memory, is_held_out, &cfg).unwrap();
    assert_eq!(
        (
            want.support.as_ref().unwrap().frames,
            want.support.as_ref().unwrap().held_out_frames
        ),
        (8, 2)
    );

    let dir = tempfile::tempdir().unwrap();
    // Every frame done is reported, the last as all of them.
    let seen = std::sync::Mutex::new(Vec::new());
    let progress = |p: support_graph::util::progress::Progress| seen.lock().unwrap().push(p);
    let first = load_samples(&d, &indices, Some(dir.path()), &progress).unwrap();
    let seen = seen.into_inner().unwrap();
    assert_eq!(seen.len(), indices.len());
    assert!(
        seen.contains(&support_graph::util::progress::Progress::Frames {
            done: indices.len(),
            total: indices.len()
        })
    );
    for &k in &indices {
        assert!(cache_file(dir.path(), k).is_file());
    }
    // Cached files are what is read the second time: a frame's file replaced by another
    // frame's samples with its index would be taken as it is.
    let mut swapped = FrameSamples::load(&cache_file(dir.path(), 1)).unwrap();
    swapped.index = 0;
    swapped.save(&cache_file(dir.path(), 0)).unwrap();
    let read = load_samples(&d, &indices, Some(dir.path()), &|_| {}).unwrap();
    assert_eq!(read[0].regions.len(), first[1].regions.len());
    // Put frame 0 back by damaging its file and giving another version to frame 2.
    std::fs::write(cache_file(dir.path(), 0), b"not samples").unwrap();
    let e = FrameSamples::load(&cache_file(dir.path(), 0)).unwrap_err();
    assert!(e.to_string().contains("frame-00000.samples"), "{e}");
    let mut old = FrameSamples::load(&cache_file(dir.path(), 2)).unwrap();
    old.version = SAMPLES_VERSION + 1;
    old.save(&cache_file(dir.path(), 2)).unwrap();
    let e = FrameSamples::load(&cache_file(dir.path(), 2)).unwrap_err();
    assert!(e.to_string().contains("version"), "{e}");
    let cached = load_samples(&d, &indices, Some(dir.path()), &|_| {}).unwrap();
    assert_eq!(
        FrameSamples::load(&cache_file(dir.path(), 2))
            .unwrap()
            .version,
        SAMPLES_VERSION
    );

    for (a, b) in cached.iter().zip(&in_memory) {
        assert_eq!(
            a.to_bytes().unwrap(),
            b.to_bytes().unwrap(),
            "frame {}",
            a.index
        );
    }
    let got = train_all(&cached, is_held_out, &cfg).unwrap();
    let (want, got) = (model_texts(&want), model_texts(&got));
    for (k, (a, b)) in want.iter().zip(&got).enumerate() {
        assert!(a == b, "model {k} differs");
    }
    // Another dataset in the same folder: its own frames' samples, never the cached ones of
    // the same index (the folder is emptied and claimed by the other dataset).
    let other = SynthDataset::new(33, 3, SynthConfig::default());
    // Files of the folder that are not the cache's own stay.
    std::fs::write(dir.path().join("notes.samples"), b"mine").unwrap();
    std::fs::write(dir.path().join("frame-x.samples"), b"mine").unwrap();
    let fresh: Vec<FrameSamples> = prepare_all(&other, &[0, 1, 2], &|_| {})
        .map(|f| samples_of(&f))
        .unwrap();
    let read = load_samples(&other, &[0, 1, 2], Some(dir.path()), &|_| {}).unwrap();
    for (a, b) in read.iter().zip(&fresh) {
        assert_eq!(
            a.to_bytes().unwrap(),
            b.to_bytes().unwrap(),
            "frame {}",
            a.index
        );
    }
    assert!(
        !cache_file(dir.path(), 5).exists(),
        "the other dataset's samples stayed"
    );
    assert!(
        dir.path().join("notes.samples").is_file() && dir.path().join("frame-x.samples").is_file()
    );
}

/// One model asked for is the only one trained; the scene classifier alone still gets its
/// class classifier for the object presence. Files record what they were trained on.
#[test]
fn train_all_trains_what_is_asked_and_records_it() {
    let d = SynthDataset::new(33, 6, SynthConfig::default());
    let samples = load_samples(&d, &(0..d.len()).collect::<Vec<_>>(), None, &|_| {}).unwrap();
    let cfg = TrainConfig::new("synth:33:6".into(), vec![ModelKind::Scenes]);
    let t = train_all(&samples, |_| false, &cfg).unwrap();
    assert!(
        t.support.is_none() && t.classes.is_none() && t.colours.is_none() && t.priors.is_none()
    );
    let scenes = t.scenes.as_ref().unwrap();
    assert!(scenes.model.presence.is_some());
    assert_eq!((scenes.frames, scenes.held_out_frames), (6, 0));
    assert_eq!(scenes.accuracy(), None);
    let dir = tempfile::tempdir().unwrap();
    let written = t.save_all(dir.path()).unwrap();
    assert_eq!(
        written,
        vec![dir.path().join(ModelKind::Scenes.asset_file())]
    );
    let file =
        support_graph::learn::ModelFile::<support_graph::learn::scenes::SceneClassifier>::load(
            &written[0],
            ModelKind::Scenes,
        )
        .unwrap();
    let record = file.training.unwrap();
    assert_eq!(
        (
            record.dataset.as_str(),
            record.frames,
            record.held_out_frames
        ),
        ("synth:33:6", 6, 0)
    );
    assert!(record.finished.ends_with('Z') && record.seconds > 0.0);
    assert_eq!(file.trained_on, "synth:33:6");
}
