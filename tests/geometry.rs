//! Room alignment: accuracy on generated rooms, agreement with the labelled floor of real
//! NYUv2 frames, and bad input.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use nalgebra::{Matrix3, Vector3};
use support_graph::frame::classes::ClassList;
use support_graph::frame::{DepthMap, Frame};
use support_graph::geometry::{AlignConfig, GeometryError, PointCloud, align_frame};
use support_graph::synth::{self, SynthConfig};

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.normalize()
        .dot(&b.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// Normal of a least-squares plane through the labelled floor's points (trimmed once at
/// 3 cm), oriented against gravity (towards -y of the camera).
fn floor_plane_normal(frame: &Frame) -> Vector3<f64> {
    let floor = ClassList::builtin().working_id("floor").unwrap();
    let labels = frame.labels.as_ref().unwrap();
    let cloud = PointCloud::from_depth(&frame.depth, &frame.intrinsics);
    let mut pts: Vec<Vector3<f64>> = labels
        .values
        .iter()
        .zip(&cloud.points)
        .filter(|(l, p)| **l == floor && p[2].is_finite())
        .map(|(_, p)| Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
        .collect();
    assert!(pts.len() > 5000, "{} floor points", pts.len());
    let fit = |pts: &[Vector3<f64>]| {
        let m = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
        let c: Matrix3<f64> = pts.iter().map(|p| (p - m) * (p - m).transpose()).sum();
        let e = nalgebra::SymmetricEigen::new(c);
        let i = (0..3)
            .min_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]))
            .unwrap();
        let mut n = e.eigenvectors.column(i).into_owned();
        if n.y > 0.0 {
            n = -n;
        }
        (n, m)
    };
    let (n, m) = fit(&pts);
    pts.retain(|p| (p - m).dot(&n).abs() < 0.03);
    fit(&pts).0
}

/// Row 2 of block `nyu_index` (1-based) of camera_rotations_NYU.txt: gravity in camera
/// coordinates, in that file's convention (see ../shared/nyuv2/README.md).
fn nyu_rotation_row2(path: &std::path::Path, nyu_index: usize) -> Vector3<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    let r = &rows[(nyu_index - 1) * 3 + 1];
    Vector3::new(r[0], r[1], r[2])
}

#[test]
fn real_frames_up_agrees_with_the_labelled_floor_plane() {
    let Some(shared) = common::shared_dir("real_frames_up_agrees_with_the_labelled_floor_plane")
    else {
        return;
    };
    let ds = support_graph::open_dataset(&shared.join("nyuv2")).unwrap();
    let rotations = shared.join("nyuv2/h-0-0-nyuv2-meta-data/camera_rotations_NYU.txt");
    for (index, nyu) in [(0, 433), (1, 464)] {
        let frame = ds.load(index).unwrap();
        let plane = floor_plane_normal(&frame);
        let row = nyu_rotation_row2(&rotations, nyu);
        // With the labels as the floor/wall cue (nearly circular: the reference plane is fitted
        // to the same labelled floor), and from depth and colour alone.
        let mut unlabelled = frame.clone();
        unlabelled.labels = None;
        for (cue, f) in [("label cue", &frame), ("no label cue", &unlabelled)] {
            let a = align_frame(f, &AlignConfig::default()).unwrap();
            let up = Vector3::from(a.up);
            let err = angle_deg(&up, &plane);
            // The file's second row is the gravity direction, in its shifted convention.
            let to_file = angle_deg(&up, &-row).min(angle_deg(&up, &row));
            println!(
                "NYU {nyu}, {cue}: up {:?}, floor plane {:?}: {err:.3} deg; to camera_rotations_NYU row 2: {to_file:.2} deg; camera height {:.3} m",
                a.up, plane, a.camera_height
            );
            assert!(
                err < 0.5,
                "NYU {nyu}, {cue}: up is {err:.3} degrees from the floor plane's normal"
            );
            assert!(
                (0.8..2.0).contains(&a.camera_height),
                "NYU {nyu}, {cue}: camera height {}",
                a.camera_height
            );
        }
    }
}

#[test]
fn generated_rooms_are_aligned_accurately() {
    let cfg = SynthConfig::default();
    let mut ups = Vec::new();
    let mut heights = Vec::new();
    for k in 0..16 {
        let f = synth::generate(2024, k, &cfg);
        let a = align_frame(&f.frame, &AlignConfig::default()).unwrap();
        let err = angle_deg(
            &Vector3::from(a.up),
            &Vector3::from(f.truth.camera.up_in_camera),
        );
        ups.push(err);
        heights.push((a.camera_height - f.truth.camera.height).abs());
        for r in a.room_from_camera {
            assert!(r.iter().all(|x| x.is_finite()));
        }
    }
    ups.sort_by(f64::total_cmp);
    heights.sort_by(f64::total_cmp);
    assert!(ups[8] < 0.5, "median up error {:.3} deg", ups[8]);
    assert!(
        heights[8] < 0.02,
        "median camera height error {:.3} m",
        heights[8]
    );
}

fn plain_frame(depth: Vec<f32>) -> Frame {
    let mut f = synth::generate(5, 0, &SynthConfig::default()).frame;
    f.depth = DepthMap {
        width: f.width(),
        height: f.height(),
        metres: depth,
    };
    f
}

#[test]
fn all_missing_depth_is_an_error_naming_the_frame() {
    let f = plain_frame(vec![f32::NAN; 640 * 480]);
    let err = align_frame(&f, &AlignConfig::default()).unwrap_err();
    assert!(matches!(err, GeometryError::NoDepth { .. }));
    assert!(err.to_string().contains(&f.source.name), "{err}");
    let f = plain_frame(vec![-1.0; 640 * 480]);
    assert!(matches!(
        align_frame(&f, &AlignConfig::default()),
        Err(GeometryError::NoDepth { .. })
    ));
}

#[test]
fn nan_and_negative_depth_never_give_a_nan_rotation() {
    let mut f = synth::generate(5, 1, &SynthConfig::default()).frame;
    for (i, d) in f.depth.metres.iter_mut().enumerate() {
        match i % 10 {
            0 => *d = f32::NAN,
            1 => *d = -2.0,
            2 => *d = f32::INFINITY,
            _ => {}
        }
    }
    let a = align_frame(&f, &AlignConfig::default()).unwrap();
    assert!(a.room_from_camera.iter().flatten().all(|x| x.is_finite()));
    assert!(a.floor_height.is_finite() && a.confidence.is_finite());
}

#[test]
fn no_floor_in_view_gives_a_low_confidence_with_the_reason() {
    let mut f = synth::generate(5, 2, &SynthConfig::default()).frame;
    let classes = ClassList::builtin();
    let floor = classes.working_id("floor").unwrap();
    let labels = f.labels.as_mut().unwrap();
    for (l, d) in labels.values.iter_mut().zip(f.depth.metres.iter_mut()) {
        if *l == floor {
            *l = 0;
            *d = f32::NAN;
        }
    }
    // Also everything low: only what is above 1 m below the camera's height remains.
    let cloud = PointCloud::from_depth(&f.depth, &f.intrinsics);
    let truth_up = Vector3::from(
        synth::generate(5, 2, &SynthConfig::default())
            .truth
            .camera
            .up_in_camera,
    );
    for (p, d) in cloud.points.iter().zip(f.depth.metres.iter_mut()) {
        let h = Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])).dot(&truth_up);
        if h < -0.5 {
            *d = f32::NAN;
        }
    }
    let a = align_frame(&f, &AlignConfig::default()).unwrap();
    assert!(
        a.warnings.iter().any(|w| w.contains("no floor")),
        "{:?}",
        a.warnings
    );
    assert!(a.confidence < 0.3, "confidence {}", a.confidence);
}

#[test]
fn a_camera_looking_straight_down_is_flagged() {
    // The floor fills the view: depth of the plane z = 1.5 m in front of the camera.
    let mut f = plain_frame(vec![1.5; 640 * 480]);
    f.labels = None;
    let a = align_frame(&f, &AlignConfig::default()).unwrap();
    assert!(
        !a.warnings.is_empty(),
        "no warning for a camera looking straight down"
    );
    assert!(a.confidence < 0.5, "confidence {}", a.confidence);
    assert!(a.room_from_camera.iter().flatten().all(|x| x.is_finite()));
}

#[test]
fn up_follows_the_floor_plane_when_the_normals_are_biased() {
    // The normals of a generated room all turned by 1.5 degrees about the camera's x axis,
    // as a bias of the normal estimate would turn them; the points stay where they are.
    // A room whose floor fills a good part of the view.
    let f = (0..40)
        .map(|k| synth::generate(2024, k, &SynthConfig::default()))
        .find(|f| {
            let floor: usize = f
                .truth
                .objects
                .iter()
                .filter(|o| o.class == "floor")
                .map(|o| o.pixels)
                .sum();
            floor > 60_000
        })
        .unwrap();
    let cfg = AlignConfig::default();
    let cloud = PointCloud::from_depth(&f.frame.depth, &f.frame.intrinsics);
    let mut normals =
        support_graph::geometry::normals::estimate(&cloud, cfg.normal_radius, cfg.edge_threshold);
    let turn = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), 1.5_f64.to_radians());
    for n in &mut normals.normals {
        let v = turn * Vector3::new(f64::from(n[0]), f64::from(n[1]), f64::from(n[2]));
        *n = [v.x as f32, v.y as f32, v.z as f32];
    }
    let truth = Vector3::from(f.truth.camera.up_in_camera);
    let up_error = |floor_plane: bool| {
        let cfg = AlignConfig {
            floor_plane,
            ..AlignConfig::default()
        };
        let a = support_graph::geometry::align::align("biased", &cloud, &normals, &[], None, &cfg)
            .unwrap();
        angle_deg(&Vector3::from(a.up), &truth)
    };
    let (with, without) = (up_error(true), up_error(false));
    assert!(
        without > 1.0,
        "the bias shows without the floor plane: {without:.3} deg"
    );
    assert!(with < 0.3, "up from the floor plane is {with:.3} deg off");
}
