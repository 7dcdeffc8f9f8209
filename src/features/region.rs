//! Region features for the class classifier of regions without detector scores: height above
//! the floor, 3D size, horizontal and vertical shares, mean normal, image position, the
//! structure classes' geometric evidence ([`super::structure`]) and colour.

use crate::frame::Frame;
use crate::geometry::{Alignment, Normals, RoomExtent};
use crate::regions::Region;

use super::colour::{COLOUR_FEATURE_NAMES, colour_features};
use super::structure::{STRUCTURE_FEATURE_NAMES, structure_features};

/// Names of the geometric part of [`region_features`]; the structure evidence follows with
/// [`STRUCTURE_FEATURE_NAMES`], then the colour part with [`COLOUR_FEATURE_NAMES`] prefixed
/// by `colour_`.
const GEOMETRY_NAMES: [&str; 17] = [
    "bottom",
    "top",
    "height",
    "size_x",
    "size_z",
    "footprint",
    "horizontal_share",
    "vertical_share",
    "normal_up",
    "normal_across",
    "centre_x",
    "centre_y",
    "box_width",
    "box_height",
    "log_pixels",
    "touches_border",
    "distance",
];

/// The names of [`region_features`], in order.
#[must_use]
pub fn region_feature_names() -> Vec<String> {
    GEOMETRY_NAMES
        .iter()
        .chain(STRUCTURE_FEATURE_NAMES.iter())
        .map(|s| (*s).to_owned())
        .chain(COLOUR_FEATURE_NAMES.iter().map(|s| format!("colour_{s}")))
        .collect()
}

/// The features of one region. The mean normal enters as its room-coordinate components
/// along up and (unsigned) across the floor plane; the image position as the box centre and
/// size over the image size; the distance is the median distance of the points to the camera.
#[must_use]
pub fn region_features(
    frame: &Frame,
    normals: &Normals,
    alignment: &Alignment,
    room: &RoomExtent,
    r: &Region,
) -> Vec<f64> {
    region_features_with_colour(
        frame,
        normals,
        alignment,
        room,
        r,
        &colour_features(frame, &r.pixels),
    )
}

/// [`region_features`] with the region's colour statistics ([`colour_features`]) already
/// computed, so that inference computes them once for P_C and the colour attribute.
#[must_use]
pub fn region_features_with_colour(
    frame: &Frame,
    normals: &Normals,
    alignment: &Alignment,
    room: &RoomExtent,
    r: &Region,
    colour: &[f64; 17],
) -> Vec<f64> {
    let rot = alignment.rotation();
    let mut sum = nalgebra::Vector3::zeros();
    let mut count = 0usize;
    for &p in r.pixels.iter().step_by((r.pixels.len() / 2000).max(1)) {
        let n = normals.normals[p as usize];
        if n[0].is_finite() {
            sum += rot * nalgebra::Vector3::new(f64::from(n[0]), f64::from(n[1]), f64::from(n[2]));
            count += 1;
        }
    }
    let mean = if count > 0 { sum / count as f64 } else { sum };
    let camera = alignment.to_room([0.0, 0.0, 0.0]);
    let mut d: Vec<f64> = r
        .points
        .iter()
        .step_by((r.points.len() / 500).max(1))
        .map(|p| {
            ((f64::from(p[0]) - camera[0]).powi(2)
                + (f64::from(p[1]) - camera[1]).powi(2)
                + (f64::from(p[2]) - camera[2]).powi(2))
            .sqrt()
        })
        .collect();
    // The median by selection, not a full sort.
    let mid = d.len() / 2;
    let median = if d.is_empty() {
        f64::NAN
    } else {
        *d.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    let (w, h) = (f64::from(frame.width()), f64::from(frame.height()));
    let n = r.pixel_count.max(1) as f64;
    let mut out = vec![
        r.bottom,
        r.top,
        r.top - r.bottom,
        r.max[0] - r.min[0],
        r.max[2] - r.min[2],
        polygon_area(&r.floor_hull),
        r.horizontal_pixels as f64 / n,
        r.vertical_pixels as f64 / n,
        mean.y,
        mean.x.hypot(mean.z),
        (r.bbox.x0 + r.bbox.x1) / (2.0 * w),
        (r.bbox.y0 + r.bbox.y1) / (2.0 * h),
        (r.bbox.x1 - r.bbox.x0) / w,
        (r.bbox.y1 - r.bbox.y0) / h,
        n.ln(),
        if r.touches_border { 1.0 } else { 0.0 },
        median,
    ];
    out.extend(structure_features(r, room));
    out.extend(colour);
    out
}

/// Area of a simple polygon (shoelace), square metres.
#[must_use]
pub fn polygon_area(p: &[[f64; 2]]) -> f64 {
    if p.len() < 3 {
        return 0.0;
    }
    let mut s = 0.0;
    for i in 0..p.len() {
        let (a, b) = (p[i], p[(i + 1) % p.len()]);
        s += a[0] * b[1] - b[0] * a[1];
    }
    (s / 2.0).abs()
}
