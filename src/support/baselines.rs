//! Baselines for the comparison rows: the nearest supporting surface, below or behind, with
//! no learning. (The Silberman-style baseline is [`super::Method::Structure`] of the energy.)

use crate::frame::classes::ClassList;
use crate::frame::support::SupportType;
use crate::regions::hull;
use crate::regions::truth::RegionSupporter;

use super::Method;
use super::inference::{FrameInference, InferenceInput, RegionInference, support_cycles};
use super::lp::{LpStats, Optimality};
use super::models::Models;

/// Distances of the nearest-surface rule, metres.
const BELOW_GAP: f64 = 0.3;
const TOLERANCE: f64 = 0.1;
const BEHIND_DISTANCE: f64 = 0.2;

/// Each region on the nearest surface: the region whose top is closest under its bottom with
/// overlapping floor projections (from below); else the nearest mostly vertical region within
/// 20 cm (from behind); else the floor region when it stands near the floor; else hidden.
#[must_use]
pub fn nearest_surface(input: &InferenceInput<'_>, models: &Models) -> FrameInference {
    let cl = ClassList::builtin();
    let floor_class = cl.working_id("floor").unwrap_or(1);
    let regions = input.regions;
    // Each region's class (the detector's where it has scores) and colour statistics, the
    // latter computed once for the class classifier and the colour attribute.
    let (classes, colour_features): (Vec<u16>, Vec<[f64; 17]>) = regions
        .iter()
        .map(|r| {
            let (p, colour) = models.classes.region_probabilities_and_colour(
                input.frame,
                input.analysis,
                r,
                input.classes,
            );
            let class = if r.class_scores_under(input.classes) {
                r.class
            } else {
                crate::learn::logistic::argmax(&p) as u16 + 1
            };
            (class, colour)
        })
        .unzip();
    // The answer must not depend on how regions are numbered (NYUv2's toolbox and a frame
    // folder number the same objects differently): the largest floor region, and ties
    // between supporters broken by each region's first pixel.
    let first_pixel = |j: usize| regions[j].pixels.iter().min().copied().unwrap_or(u32::MAX);
    let floor = (0..regions.len())
        .filter(|&i| classes[i] == floor_class)
        .max_by_key(|&i| (regions[i].pixel_count, std::cmp::Reverse(first_pixel(i))));
    let mut out = Vec::with_capacity(regions.len());
    for (i, r) in regions.iter().enumerate() {
        let supporter = if Some(i) == floor {
            RegionSupporter::Floor
        } else {
            let below = regions
                .iter()
                .enumerate()
                .filter(|(j, s)| {
                    *j != i
                        && s.top <= r.bottom + TOLERANCE
                        && s.top >= r.bottom - BELOW_GAP
                        && hull::distance(&r.floor_hull, &s.floor_hull) <= 0.0
                })
                .min_by(|a, b| {
                    (r.bottom - a.1.top)
                        .abs()
                        .total_cmp(&(r.bottom - b.1.top).abs())
                        .then(first_pixel(a.0).cmp(&first_pixel(b.0)))
                })
                .map(|(j, _)| j);
            let behind = || {
                regions
                    .iter()
                    .enumerate()
                    .filter(|(j, s)| {
                        *j != i
                            && s.vertical_pixels * 2 > s.pixel_count
                            && hull::distance(&r.floor_hull, &s.floor_hull) <= BEHIND_DISTANCE
                    })
                    .min_by(|a, b| {
                        hull::distance(&r.floor_hull, &a.1.floor_hull)
                            .total_cmp(&hull::distance(&r.floor_hull, &b.1.floor_hull))
                            .then(first_pixel(a.0).cmp(&first_pixel(b.0)))
                    })
                    .map(|(j, _)| j)
            };
            match (below, floor) {
                (Some(j), _) => RegionSupporter::Region {
                    region: j,
                    support_type: SupportType::Below,
                },
                (None, f) => match (behind(), f) {
                    (Some(j), _) => RegionSupporter::Region {
                        region: j,
                        support_type: SupportType::Behind,
                    },
                    (None, Some(f)) if r.bottom < BELOW_GAP => RegionSupporter::Region {
                        region: f,
                        support_type: SupportType::Below,
                    },
                    _ => RegionSupporter::Hidden {
                        support_type: SupportType::Below,
                    },
                },
            }
        };
        let (colour, colour_probability) = models.colours.classify_features(&colour_features[i]);
        out.push(RegionInference {
            region: i,
            class: classes[i],
            class_name: cl.working_name(classes[i]).to_owned(),
            supporter,
            e_sp: 0.0,
            e_c: 0.0,
            c_class_pair: 0.0,
            c_dist: 0.0,
            hidden: matches!(supporter, RegionSupporter::Hidden { .. }),
            colour: cl.colours.get(colour).cloned().unwrap_or_default(),
            colour_probability,
            confidence: None,
        });
    }
    let flags = support_cycles(&out);
    FrameInference {
        frame: input.frame.source.name.clone(),
        index: input.frame.source.index,
        method: Method::Nearest,
        classes: input.classes,
        scene_type: 0,
        scene_probabilities: Vec::new(),
        regions: out,
        energy: 0.0,
        lp_bound: 0.0,
        optimality: Optimality::Integral,
        lp: LpStats::default(),
        solves: 0,
        build_ms: 0.0,
        scene_ms: 0.0,
        solve_ms: 0.0,
        flags,
    }
}
