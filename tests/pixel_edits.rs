//! Pixel edits of an annotation: splitting an object along a drawn cut and the brush that
//! moves pixels between objects, each keeping supporters consistent.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use support_graph::annotate::{
    Annotation, Derived, Edit, EditError, PixelEdit, from_runs, line_pixels, to_runs,
};
use support_graph::frame::classes::ClassList;
use support_graph::regions::truth::RegionSupporter;
use support_graph::regions::{PreparedFrame, prepare_all};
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

fn inferred(f: &PreparedFrame) -> Annotation {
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
    Annotation::from_inference(&f.frame, &f.regions, &inf)
}

/// An object (not floor, wall or ceiling) that supports another one: (supporter, supported).
fn supporting_object(a: &Annotation) -> (usize, usize) {
    let cl = ClassList::builtin();
    a.live_objects()
        .find_map(|(k, o)| match o.supporter {
            RegionSupporter::Region { region, .. }
                if !["floor", "wall", "ceiling"]
                    .contains(&cl.working_name(a.objects[region].class)) =>
            {
                Some((region, k))
            }
            _ => None,
        })
        .expect("a generated room has an object on another")
}

/// Every pixel in at most one derived region.
fn assert_disjoint(d: &Derived, n: usize) {
    let mut seen = vec![false; n];
    for r in &d.regions {
        for &p in &r.pixels {
            assert!(!seen[p as usize], "pixel {p} in two regions");
            seen[p as usize] = true;
        }
    }
}

#[test]
fn runs_and_lines() {
    let pixels = vec![3, 4, 5, 9, 11, 12];
    assert_eq!(to_runs(&pixels), vec![[3, 3], [9, 1], [11, 2]]);
    assert_eq!(from_runs(&to_runs(&pixels)), pixels);
    // A vertical cut through a 10 x 10 image is one pixel wide and ten high.
    let cut = line_pixels(&[[4.5, -1.0], [4.5, 11.0]], 0.0, 10, 10);
    assert_eq!(cut, (0..10).map(|y| y * 10 + 4).collect::<Vec<u32>>());
    // The brush: pixel centres within the radius.
    let disc = line_pixels(&[[5.0, 5.0]], 1.0, 10, 10);
    assert_eq!(disc, vec![44, 45, 54, 55]);
}

#[test]
fn a_cut_splits_an_object_and_supporters_stay_consistent() {
    let f = frame(6101);
    let mut a = inferred(&f);
    let (sup, on_it) = supporting_object(&a);
    let n = f.frame.depth.metres.len();
    let (w, h) = (f.frame.width(), f.frame.height());
    let before = a.clone();
    // A cut that misses the object divides nothing and changes nothing.
    let b = f.regions[sup].bbox;
    let miss = PixelEdit::Split {
        object: sup,
        cut: vec![[b.x0 - 3.0, -1.0], [b.x0 - 3.0, f64::from(h) + 1.0]],
    };
    assert_eq!(
        a.apply_pixel_edit(&miss, &f.regions, w, h),
        Err(EditError::CutDoesNotDivide(sup))
    );
    assert_eq!(a, before);
    // A vertical cut through the middle of its box.
    let cx = f64::midpoint(b.x0, b.x1);
    let cut = PixelEdit::Split {
        object: sup,
        cut: vec![[cx, b.y0 - 2.0], [cx, b.y1 + 2.0]],
    };
    let part = a.apply_pixel_edit(&cut, &f.regions, w, h).unwrap().unwrap();
    assert_eq!(part, a.objects.len() - 1);
    assert!(a.provenance.edited);
    // The new part inherits the class, colour and supporter; what the object supported
    // stays on the part keeping its id.
    assert_eq!(a.objects[part].class, a.objects[sup].class);
    assert_eq!(a.objects[part].colour, a.objects[sup].colour);
    assert_eq!(a.objects[part].supporter, a.objects[sup].supporter);
    assert!(matches!(
        a.objects[on_it].supporter,
        RegionSupporter::Region { region, .. } if region == sup
    ));
    let d = a.derive(&f.frame, &f.analysis, &f.regions);
    assert_disjoint(&d, n);
    let (kept, new) = (
        &d.regions[d.region_of[sup].unwrap()],
        &d.regions[d.region_of[part].unwrap()],
    );
    assert_eq!(
        kept.pixel_count + new.pixel_count,
        f.regions[sup].pixel_count
    );
    assert!(kept.pixel_count >= new.pixel_count);
    // The two sides of the cut: every pixel of the new part lies on one side of it.
    let side = |p: u32| f64::from(p % w) + 0.5 < cx;
    let left = side(new.pixels[0]);
    assert!(new.pixels.iter().all(|&p| side(p) == left));
    assert!(
        a.problems()
            .iter()
            .all(|p| !p.objects.contains(&part) || !p.message.contains("no supporter"))
    );
    // In the graph the new part names no instance of the labels (it was instance 0,
    // NYUv2's "unlabelled"; issue 37, 9).
    let g = a.graph(
        &f.analysis,
        &d,
        &support_graph::graph::build::GraphConfig::default(),
    );
    assert!(
        g.vertices.iter().all(|v| v.instance != Some(0)),
        "a vertex names instance 0"
    );
    // The annotation file keeps the pixels (runs) and reads back the same.
    let text = serde_json::to_string(&a).unwrap();
    let back: Annotation = serde_json::from_str(&text).unwrap();
    assert_eq!(back, a);
    // Untouched objects write no pixel fields, so their files stay as they were.
    let untouched = serde_json::to_string(&before.objects[0]).unwrap();
    assert!(!untouched.contains("added") && !untouched.contains("removed"));
    // Merged back, the object has all its pixels again.
    a.apply(&Edit::Merge {
        into: sup,
        from: part,
    })
    .unwrap();
    let d = a.derive(&f.frame, &f.analysis, &f.regions);
    assert_eq!(
        d.regions[d.region_of[sup].unwrap()].pixels,
        f.regions[sup].pixels
    );
}

#[test]
fn the_brush_moves_pixels_and_an_emptied_object_is_deleted() {
    let f = frame(6102);
    let mut a = inferred(&f);
    let n = f.frame.depth.metres.len();
    let (w, h) = (f.frame.width(), f.frame.height());
    let (sup, on_it) = supporting_object(&a);
    // A stroke over a pixel of the supported object paints it into the supporter.
    let r = &f.regions[on_it];
    let p = r.pixels[r.pixels.len() / 2];
    let at = [f64::from(p % w) + 0.5, f64::from(p / w) + 0.5];
    let stroke = PixelEdit::Paint {
        object: sup,
        stroke: vec![at],
        radius: 3.0,
    };
    a.apply_pixel_edit(&stroke, &f.regions, w, h).unwrap();
    let d = a.derive(&f.frame, &f.analysis, &f.regions);
    assert_disjoint(&d, n);
    let painted = line_pixels(&[at], 3.0, w as usize, h as usize);
    let grown = &d.regions[d.region_of[sup].unwrap()];
    assert!(
        painted
            .iter()
            .all(|q| grown.pixels.binary_search(q).is_ok())
    );
    let shrunk = &d.regions[d.region_of[on_it].unwrap()];
    assert!(
        painted
            .iter()
            .all(|q| shrunk.pixels.binary_search(q).is_err())
    );
    let moved = painted
        .iter()
        .filter(|q| r.pixels.binary_search(q).is_ok())
        .count();
    assert!(moved > 0);
    assert_eq!(shrunk.pixel_count, r.pixel_count - moved);
    // Painting all of the supporter into another object deletes it; what it supported
    // becomes unknown.
    let other = a
        .live_objects()
        .map(|(k, _)| k)
        .find(|&k| k != sup && k != on_it)
        .unwrap();
    let all = a.object_pixels(&f.regions, w as usize, n)[sup].clone();
    let stroke: Vec<[f64; 2]> = all
        .iter()
        .map(|&q| [f64::from(q % w) + 0.5, f64::from(q / w) + 0.5])
        .collect();
    a.apply_pixel_edit(
        &PixelEdit::Paint {
            object: other,
            stroke,
            radius: 0.5,
        },
        &f.regions,
        w,
        h,
    )
    .unwrap();
    assert!(a.objects[sup].deleted);
    assert_eq!(a.objects[on_it].supporter, RegionSupporter::Unknown);
    let d = a.derive(&f.frame, &f.analysis, &f.regions);
    assert_disjoint(&d, n);
    let got = &d.regions[d.region_of[other].unwrap()];
    assert!(all.iter().all(|q| got.pixels.binary_search(q).is_ok()));
    // A stroke outside the image is refused.
    assert_eq!(
        a.apply_pixel_edit(
            &PixelEdit::Paint {
                object: other,
                stroke: vec![[-50.0, -50.0]],
                radius: 2.0,
            },
            &f.regions,
            w,
            h,
        ),
        Err(EditError::EmptyStroke)
    );
}
