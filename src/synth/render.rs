//! Ray casting of a room at the camera's resolution: nearest part per pixel (a z-buffer over
//! each part's screen rectangle, with exact ray-box intersection), shading with a window
//! light, a ceiling lamp and a side lamp with cast shadows, patterned and textured materials
//! ([`super::material`]) and a camera's exposure, white balance, vignetting and sensor noise,
//! and depth with Kinect-like errors: axial noise growing with the square of
//! distance (Nguyen et al. 2012), disparity quantisation, and holes at depth edges, on dark and
//! glancing surfaces and beyond 10 m.

use nalgebra::{Matrix3, Vector3};

use super::layout::{Aabb, Room};
use super::material::{Pattern, albedo_at, pattern_of, smooth_noise};
use super::rng::{Rng, hash3};
use crate::frame::Intrinsics;

/// The camera: position in room coordinates and the rotation from room to camera coordinates
/// (camera x right, y down, z forward).
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    pub position: Vector3<f64>,
    pub camera_from_room: Matrix3<f64>,
    pub intrinsics: Intrinsics,
    pub width: u32,
    pub height: u32,
}

/// Kinect-like depth error settings.
#[derive(Clone, Copy, Debug)]
pub struct DepthNoise {
    /// Scales the axial noise (1 = Kinect v1).
    pub noise: f64,
    /// Probability that a pixel at a depth edge is missing.
    pub edge_dropout: f64,
}

/// What one pixel sees.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Object index, or `usize::MAX` for nothing.
    pub object: usize,
    /// Depth along the camera's z axis, metres.
    pub z: f64,
    /// Surface normal in room coordinates (axis-aligned).
    pub normal: [f64; 3],
    pub point: [f64; 3],
}

/// Intersects the ray `o + t d` with a box; returns entry t and the entry face's axis/sign.
fn ray_box(o: &[f64; 3], inv: &[f64; 3], b: &Aabb) -> Option<(f64, usize, f64)> {
    let mut t0 = 0.0_f64;
    let mut t1 = f64::INFINITY;
    let mut axis = 0;
    let mut sign = 1.0;
    for a in 0..3 {
        let ta = (b.min[a] - o[a]) * inv[a];
        let tb = (b.max[a] - o[a]) * inv[a];
        let (lo, hi, s) = if ta < tb {
            (ta, tb, -1.0)
        } else {
            (tb, ta, 1.0)
        };
        if lo > t0 {
            t0 = lo;
            axis = a;
            sign = s;
        }
        t1 = t1.min(hi);
        if t0 > t1 {
            return None;
        }
    }
    (t0 > 1e-6).then_some((t0, axis, sign))
}

impl Camera {
    /// The room-coordinate direction of pixel (u, v), scaled so that its camera z is 1.
    #[must_use]
    pub fn ray(&self, u: f64, v: f64) -> Vector3<f64> {
        let k = &self.intrinsics;
        let c = Vector3::new((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
        self.camera_from_room.transpose() * c
    }

    /// Projects a room point to (u, v, z); `None` behind the camera.
    #[must_use]
    pub fn project(&self, p: &Vector3<f64>) -> Option<(f64, f64, f64)> {
        let c = self.camera_from_room * (p - self.position);
        if c.z <= 0.05 {
            return None;
        }
        let k = &self.intrinsics;
        Some((k.fx * c.x / c.z + k.cx, k.fy * c.y / c.z + k.cy, c.z))
    }

    /// Pixel rectangle (inclusive) that box `b` can cover, or the whole image where a corner is
    /// behind the camera.
    fn screen_rect(&self, b: &Aabb) -> Option<(u32, u32, u32, u32)> {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for k in 0..8 {
            let p = Vector3::new(
                if k & 1 == 0 { b.min[0] } else { b.max[0] },
                if k & 2 == 0 { b.min[1] } else { b.max[1] },
                if k & 4 == 0 { b.min[2] } else { b.max[2] },
            );
            let Some((u, v, _)) = self.project(&p) else {
                return Some((0, 0, self.width - 1, self.height - 1));
            };
            lo = [lo[0].min(u), lo[1].min(v)];
            hi = [hi[0].max(u), hi[1].max(v)];
        }
        if hi[0] < -1.0 || hi[1] < -1.0 || lo[0] > w || lo[1] > h {
            return None;
        }
        let clamp = |x: f64, m: f64| x.floor().clamp(0.0, m - 1.0) as u32;
        Some((
            clamp(lo[0] - 1.0, w),
            clamp(lo[1] - 1.0, h),
            clamp(hi[0] + 1.0, w),
            clamp(hi[1] + 1.0, h),
        ))
    }
}

/// Casts every pixel's ray; returns what each pixel sees (row-major).
#[must_use]
pub fn cast(room: &Room, cam: &Camera) -> Vec<Hit> {
    let (w, h) = (cam.width as usize, cam.height as usize);
    let none = Hit {
        object: usize::MAX,
        z: f64::INFINITY,
        normal: [0.0; 3],
        point: [0.0; 3],
    };
    let mut hits = vec![none; w * h];
    // Ray directions once per pixel (pixel centres at integer coordinates, 0-based).
    let dirs: Vec<[f64; 3]> = (0..h)
        .flat_map(|v| (0..w).map(move |u| (u, v)))
        .map(|(u, v)| {
            let d = cam.ray(u as f64, v as f64);
            [d.x, d.y, d.z]
        })
        .collect();
    let invs: Vec<[f64; 3]> = dirs
        .iter()
        .map(|d| [1.0 / d[0], 1.0 / d[1], 1.0 / d[2]])
        .collect();
    let o = [cam.position.x, cam.position.y, cam.position.z];
    for (index, obj) in room.objects.iter().enumerate() {
        for part in &obj.parts {
            let Some((u0, v0, u1, v1)) = cam.screen_rect(part) else {
                continue;
            };
            for v in v0..=v1 {
                for u in u0..=u1 {
                    let p = v as usize * w + u as usize;
                    // With the camera z of the direction 1, t is the depth.
                    if let Some((t, axis, sign)) = ray_box(&o, &invs[p], part)
                        && t < hits[p].z
                    {
                        let mut normal = [0.0; 3];
                        normal[axis] = sign;
                        let d = &dirs[p];
                        hits[p] = Hit {
                            object: index,
                            z: t,
                            normal,
                            point: [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]],
                        };
                    }
                }
            }
        }
    }
    hits
}

/// Shades the hits as a camera sees a lit room, with domain randomisation where the real
/// value is unknown:
/// - light: ambient, a distant window light (Lambert; an area of sky about 17 degrees
///   across), a ceiling lamp and a table or floor lamp near a wall whose irradiance falls off
///   with the square of distance, so walls and floors carry gradients; every object but the
///   floor, walls and ceiling casts shadows from the three;
/// - light colour: the lamp warm (about 2700-3500 K), the window light cool (about
///   6500-9000 K), so a surface's tint follows the light that reaches it;
/// - materials: a pattern by class ([`super::material::pattern_of`]: tiles, planks with
///   grain, carpet, stripes, pictures with frames and content, book spines, paint), and over
///   it each object's texture contrast drawn from 5% to 60%, three octaves of smooth value
///   noise (2, 6 and 20 cm) in brightness and a weaker one (10 cm) in each channel;
/// - the camera: exposure, white balance (each channel's gain 0.9-1.1), vignetting (10-35% at
///   the corners) and sensor noise (1.5-4 sRGB levels per channel).
///
/// Every frame parameter comes from one draw of `rng` (a salt), so the depth drawn after it
/// is the same as without them. sRGB-encoded u8.
#[must_use]
pub fn shade(room: &Room, cam: &Camera, hits: &[Hit], rng: &mut Rng) -> Vec<u8> {
    let light = Vector3::new(rng.range(-0.4, 0.4), 1.0, rng.range(-0.4, 0.4)).normalize();
    let exposure = rng.range(0.85, 1.15);
    let salt = rng.next_u64();
    // Frame parameters, each from its own hash of the salt.
    let draw = |k: i64| hash3(k, -1, -1, salt);
    let lamp = Vector3::new(
        room.size[0] * (0.2 + 0.6 * draw(1)),
        room.size[1] - 0.05,
        room.size[2] * (0.2 + 0.6 * draw(2)),
    );
    let lamp_power = 0.25 + 0.35 * draw(3);
    // A second lamp, a table or floor lamp: 0.8-1.7 m high, 0.3-1.0 m out from one of the
    // walls, its irradiance falling off with the square of distance (softened within about
    // 40 cm, the size of a shade).
    let wall = (draw(13) * 4.0) as usize % 4;
    let (along, out, height) = (
        0.2 + 0.6 * draw(14),
        0.3 + 0.7 * draw(15),
        0.8 + 0.9 * draw(16),
    );
    let side_lamp = match wall {
        0 => Vector3::new(out, height, room.size[2] * along),
        1 => Vector3::new(room.size[0] - out, height, room.size[2] * along),
        2 => Vector3::new(room.size[0] * along, height, out),
        _ => Vector3::new(room.size[0] * along, height, room.size[2] - out),
    };
    let side_power = 0.08 + 0.22 * draw(17);
    let ambient = 0.25 + 0.15 * draw(4);
    let window = 0.25 + 0.25 * draw(5);
    let white = [
        0.9 + 0.2 * draw(6),
        0.9 + 0.2 * draw(7),
        0.9 + 0.2 * draw(8),
    ];
    let vignette = 0.10 + 0.25 * draw(9);
    let sensor_sigma = (1.5 + 2.5 * draw(10)) / 255.0;
    // Light colours (linear RGB, about unit luminance): a warm lamp (about 2700-3500 K), a
    // cool sky through the window (about 6500-9000 K), neutral ambient.
    let warmth = draw(11);
    let warm = [1.15 + 0.1 * warmth, 0.97, 0.70 - 0.1 * warmth];
    let coolness = draw(12);
    let sky = [0.88 - 0.05 * coolness, 1.0, 1.15 + 0.1 * coolness];
    let white_light = [1.0, 1.0, 1.0];
    let (cx, cy) = (f64::from(cam.width) / 2.0, f64::from(cam.height) / 2.0);
    let corner2 = cx * cx + cy * cy;
    // Everything but the floor, walls and ceiling casts shadows; the window light comes
    // from an area of the sky about 17 degrees across (four directions around its centre).
    let occluders = Occluders::of(room);
    let patterns: Vec<Pattern> = room
        .objects
        .iter()
        .enumerate()
        .map(|(k, o)| pattern_of(o.class, hash3(k as i64, -3, -3, salt)))
        .collect();
    let sky_directions: Vec<Vector3<f64>> = [[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]]
        .iter()
        .map(|[a, b]| (light + Vector3::new(0.075 * a, 0.0, 0.075 * b)).normalize())
        .collect();
    let mut out = Vec::with_capacity(hits.len() * 3);
    for (p, hit) in hits.iter().enumerate() {
        let Some(obj) = room.objects.get(hit.object) else {
            out.extend_from_slice(&[0, 0, 0]);
            continue;
        };
        let (u, v) = (
            (p % cam.width as usize) as f64,
            (p / cam.width as usize) as f64,
        );
        let n = Vector3::from(hit.normal);
        let view = -(cam.ray(u, v)).normalize();
        let point = Vector3::from(hit.point);
        let to_lamp = lamp - point;
        let d2 = to_lamp.norm_squared().max(0.05);
        let lamp_term = lamp_power * n.dot(&to_lamp.normalize()).max(0.0) * 4.0 / (1.0 + d2);
        let facing = n.dot(&view).max(0.0);
        // Cast shadows: what lies between the point and the lamp, or between the point and
        // the sky (the window light, an area source: the share of its directions blocked).
        let from = point + n * SHADOW_OFFSET;
        let lit_by_lamp = if occluded(&from, &to_lamp, 1.0, &occluders) {
            0.0
        } else {
            1.0
        };
        let to_side = side_lamp - point;
        let side_term = if occluded(&from, &to_side, 1.0, &occluders) {
            0.0
        } else {
            side_power * n.dot(&to_side.normalize()).max(0.0) / (0.15 + to_side.norm_squared())
        };
        let lamp_term = lamp_term * lit_by_lamp + side_term;
        let lit_by_sky = if n.dot(&light) > 0.0 {
            sky_directions
                .iter()
                .filter(|d| !occluded(&from, d, f64::INFINITY, &occluders))
                .count() as f64
                / sky_directions.len() as f64
        } else {
            0.0
        };
        let window_term = window * n.dot(&light).max(0.0) * lit_by_sky;
        let shade = ambient + window_term + lamp_term + 0.1 * facing;
        // Material texture: three octaves of smooth lattice noise in brightness, one in
        // each colour channel, at the object's own contrast.
        let object_salt = salt ^ (hit.object as u64).wrapping_mul(0x2545_f491_4f6c_dd1d);
        let contrast = 0.05 + 0.55 * hash3(hit.object as i64, -2, -2, salt).powf(1.5);
        let noise = |scale: f64, channel: u64| -> f64 {
            smooth_noise(
                hit.point,
                scale,
                object_salt ^ channel.wrapping_mul(0x9e37_79b9),
            )
        };
        let octaves = 0.25 * noise(0.02, 0) + 0.35 * noise(0.06, 0) + 0.40 * noise(0.20, 0);
        let texture = (1.0 + contrast * 2.2 * octaves).max(0.05);
        let axis = hit.normal.iter().position(|c| *c != 0.0).unwrap_or(1);
        let albedo = albedo_at(
            obj,
            patterns.get(hit.object).copied().unwrap_or(Pattern::Paint),
            hit.point,
            axis,
            object_salt,
        );
        let r2 = ((u - cx).powi(2) + (v - cy).powi(2)) / corner2;
        let lens = 1.0 - vignette * r2;
        for c in 0..3 {
            let chroma = 1.0 + contrast * 0.45 * noise(0.10, c as u64 + 1);
            // The warm lamp and the cool window light tint what each lights most.
            let light_colour =
                (ambient * white_light[c] + window_term * sky[c] + lamp_term * warm[c])
                    / (ambient + window_term + lamp_term).max(1e-9);
            let shade = shade * light_colour;
            let linear =
                (albedo[c] * shade * texture * chroma * exposure * white[c] * lens).clamp(0.0, 1.0);
            let srgb = if linear <= 0.003_130_8 {
                12.92 * linear
            } else {
                1.055 * linear.powf(1.0 / 2.4) - 0.055
            };
            // Sensor noise: the sum of two uniforms, about normal, of the frame's spread.
            let grain = (hash3(p as i64, c as i64, 0, salt) + hash3(p as i64, c as i64, 1, salt)
                - 1.0)
                * sensor_sigma
                * 2.45;
            out.push(((srgb + grain).clamp(0.0, 1.0) * 255.0).round() as u8);
        }
    }
    out
}

/// A shadow ray starts this far out of its surface, metres, so that it does not hit the
/// part it starts on.
const SHADOW_OFFSET: f64 = 1e-3;

/// The parts that cast shadows (those of every object but the floor, walls and ceiling),
/// with the room's box, which every shadow ray ends in.
struct Occluders {
    parts: Vec<Aabb>,
    room: [f64; 3],
}

impl Occluders {
    fn of(room: &Room) -> Self {
        let parts = room
            .objects
            .iter()
            .filter(|o| o.structure.is_none())
            .flat_map(|o| o.parts.iter().copied())
            .collect();
        Self {
            parts,
            room: room.size,
        }
    }
}

/// Whether any occluder lies on the ray `from + t d`, 0 < t < `t_max` (clipped to the room).
fn occluded(from: &Vector3<f64>, d: &Vector3<f64>, t_max: f64, occ: &Occluders) -> bool {
    let o = [from.x, from.y, from.z];
    let d = [d.x, d.y, d.z];
    let inv = [1.0 / d[0], 1.0 / d[1], 1.0 / d[2]];
    // The ray's end: at `t_max` or where it leaves the room's box.
    let mut t_end = t_max;
    for a in 0..3 {
        let exit = if d[a] > 0.0 {
            (occ.room[a] - o[a]) * inv[a]
        } else if d[a] < 0.0 {
            -o[a] * inv[a]
        } else {
            f64::INFINITY
        };
        t_end = t_end.min(exit.max(0.0));
    }
    let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
    for a in 0..3 {
        let end = o[a] + t_end * d[a];
        (lo[a], hi[a]) = (o[a].min(end), o[a].max(end));
    }
    occ.parts.iter().any(|b| {
        (0..3).all(|a| b.max[a] >= lo[a] && b.min[a] <= hi[a])
            && ray_box(&o, &inv, b).is_some_and(|(t, _, _)| t < t_end)
    })
}

/// Kinect v1's focal length times baseline (pixels times metres), for disparity quantisation.
const FOCAL_BASELINE: f64 = 580.0 * 0.075;

/// Depth in metres per pixel with Kinect-like errors; NaN where missing.
#[must_use]
pub fn sense_depth(
    room: &Room,
    cam: &Camera,
    hits: &[Hit],
    cfg: DepthNoise,
    rng: &mut Rng,
) -> Vec<f32> {
    let (w, h) = (cam.width as usize, cam.height as usize);
    let mut out = vec![f32::NAN; w * h];
    // The IR shadow: the projector sits beside the IR camera, so a band left of each near
    // object's left edge sees no pattern, as wide as the disparity step across the edge.
    let mut shadow = vec![false; w * h];
    for v in 0..h {
        for u in 1..w {
            let (zl, zr) = (hits[v * w + u - 1].z, hits[v * w + u].z);
            if zr < 0.92 * zl && zl.is_finite() {
                let width = (FOCAL_BASELINE * (1.0 / zr - 1.0 / zl.min(12.0))).round() as usize;
                for k in 0..width.min(u).min(40) {
                    let q = v * w + u - 1 - k;
                    if hits[q].z > 0.92 * zl.min(hits[q].z) && hits[q].z > zr * 1.05 {
                        shadow[q] = true;
                    }
                }
            }
        }
    }
    let salt = rng.next_u64();
    for v in 0..h {
        for u in 0..w {
            let p = v * w + u;
            let hit = &hits[p];
            let Some(obj) = room.objects.get(hit.object) else {
                continue;
            };
            let z = hit.z;
            if !(0.4..=10.0).contains(&z) || shadow[p] {
                continue;
            }
            // Specular and low-texture patches (about 2% of surfaces).
            let blob = hash3(
                (hit.point[0] / 0.15).floor() as i64,
                (hit.point[1] / 0.15).floor() as i64,
                (hit.point[2] / 0.15).floor() as i64,
                salt ^ hit.object as u64,
            );
            if blob > 0.96 {
                continue;
            }
            // Depth edges: a neighbour much nearer or farther; the IR shadow falls on the far
            // side of an edge.
            let mut edge = false;
            for (du, dv) in [
                (-1_i64, 0_i64),
                (1, 0),
                (0, -1),
                (0, 1),
                (-2, 0),
                (2, 0),
                (0, -2),
                (0, 2),
                (-3, 0),
                (3, 0),
            ] {
                let (nu, nv) = (u as i64 + du, v as i64 + dv);
                if nu < 0 || nv < 0 || nu >= w as i64 || nv >= h as i64 {
                    continue;
                }
                let nz = hits[nv as usize * w + nu as usize].z;
                if (nz - z).abs() > 0.04 * z {
                    edge = true;
                }
            }
            if edge && rng.chance(cfg.edge_dropout) {
                continue;
            }
            // Dark and glancing surfaces return too little light.
            let luminance =
                0.2126 * obj.albedo[0] + 0.7152 * obj.albedo[1] + 0.0722 * obj.albedo[2];
            if luminance < 0.05 && rng.chance(0.35) {
                continue;
            }
            let view = cam.ray(u as f64, v as f64).normalize();
            let cos = Vector3::from(hit.normal).dot(&view).abs();
            if cos < 0.12 && rng.chance(0.85) {
                continue;
            }
            let sigma = cfg.noise * (0.0012 + 0.0019 * (z - 0.4).powi(2));
            let noisy = (z + sigma * rng.normal()).max(0.3);
            let disparity = (FOCAL_BASELINE / noisy * 8.0).round() / 8.0;
            out[p] = (FOCAL_BASELINE / disparity) as f32;
        }
    }
    out
}
