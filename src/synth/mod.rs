//! Synthetic RGB-D rooms with full ground truth: the built-in sample, training data for the
//! learned parts and the oracle for every stage's tests.
//!
//! A room of one of the ten scene types is laid out from that type's class table
//! ([`layout::SCENE_TABLES`], the generator's P(class | scene)), seen by a pinhole camera with
//! NYUv2's intrinsics at 1.0-1.8 m, pitched down 0-30 degrees, rolled up to 5 degrees, any yaw,
//! and ray cast at 640x480 with Kinect-like depth errors. Ground truth: labels, instances,
//! support triples in the NYUv2 `support_labels` convention, the camera's rotation and height,
//! and every object's 3D box and colour name.

pub mod derived;
pub mod layout;
pub mod material;
pub mod render;
pub mod rng;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::frame::classes::ClassList;
use crate::frame::{
    CropOffset, Dataset, DepthMap, Frame, FrameError, FrameInfo, FrameSource, InstanceMap,
    Intrinsics, LabelMap,
};
use layout::{Room, Structure, SupportType};
use render::{Camera, DepthNoise};
use rng::Rng;

/// Objects with fewer visible pixels get no label and no instance, as in NYUv2's regions.
pub const MIN_VISIBLE_PIXELS: usize = 10;

/// Difficulty knobs. The defaults resemble NYUv2: 10-40 labelled objects a frame and
/// 10-20% of depth missing.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SynthConfig {
    pub width: u32,
    pub height: u32,
    /// Scales the number of objects of each class (1 = the tables' counts).
    pub clutter: f64,
    /// Scales the depth noise (1 = Kinect v1).
    pub noise: f64,
    /// Probability that a pixel at a depth edge is missing.
    pub edge_dropout: f64,
    /// Probability of each of two foreground objects (a chair, box or other furniture) standing
    /// 1-2.2 m in front of the camera, hiding part of the room.
    pub occlusion: f64,
    /// Forces a scene type (program index) instead of drawing one.
    pub scene_type: Option<usize>,
    /// Class statistics, colours and placements ([`layout::Style`]).
    pub style: layout::Style,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            clutter: 1.0,
            noise: 1.0,
            edge_dropout: 0.8,
            occlusion: 0.3,
            scene_type: None,
            style: layout::Style::Default,
        }
    }
}

/// A generated frame's name: `synth-SEED-INDEX`, `synth-b-SEED-INDEX` in style B.
#[must_use]
pub fn frame_name(seed: u64, index: usize, style: layout::Style) -> String {
    match style {
        layout::Style::Default => format!("synth-{seed}-{index:04}"),
        layout::Style::B => format!("synth-b-{seed}-{index:04}"),
    }
}

/// The camera of a generated frame, as stored in the ground truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraTruth {
    /// Position in room coordinates (y up, floor at 0).
    pub position: [f64; 3],
    /// Rows of the rotation from room to camera coordinates (x right, y down, z forward).
    pub camera_from_room: [[f64; 3]; 3],
    /// The room's up direction in camera coordinates (the gravity direction is its negative).
    pub up_in_camera: [f64; 3],
    pub height: f64,
    pub pitch_deg: f64,
    pub roll_deg: f64,
    pub yaw_deg: f64,
}

/// One labelled object of a generated frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectTruth {
    /// Instance id in `instances.png`.
    pub instance: u16,
    pub class: String,
    pub colour: String,
    /// 3D box in room coordinates (the whole object, seen or not).
    pub box_min: [f64; 3],
    pub box_max: [f64; 3],
    /// Heights of the surfaces other objects can rest on (tops of its shelves, seat, top).
    pub support_surfaces: Vec<f64>,
    /// Visible pixels.
    pub pixels: usize,
    /// Instance id of the supporter; 0 when the supporter is hidden or this is the floor.
    pub supporter: u16,
    /// "below", "behind", or null for the floor.
    pub support_type: Option<SupportType>,
}

pub use crate::frame::support::{TRUTH_FORMAT, TRUTH_VERSION};

/// Everything known about a generated frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    pub format: String,
    pub version: u32,
    pub seed: u64,
    pub index: usize,
    pub scene_type: String,
    pub room_size: [f64; 3],
    pub camera: CameraTruth,
    /// Rows `[supported, supporting, type]` over instance ids, as NYUv2's `support_labels`:
    /// type 1 = from below, 2 = from behind; supporting 0 = not a visible region: with type 0
    /// the row is the floor's own (it needs no support), with type 1 or 2 the supporter is
    /// hidden.
    pub support_labels: Vec<[i32; 3]>,
    pub objects: Vec<ObjectTruth>,
}

impl GroundTruth {
    /// The support rows and colours as a frame annotation.
    #[must_use]
    pub fn annotation(&self) -> crate::frame::support::FrameAnnotation {
        crate::frame::support::FrameAnnotation {
            support_labels: self.support_labels.clone(),
            colours: self
                .objects
                .iter()
                .map(|o| (o.instance, o.colour.clone()))
                .collect(),
            problems: Vec::new(),
        }
    }
}

/// A generated frame and its ground truth.
#[derive(Clone, Debug)]
pub struct SynthFrame {
    pub frame: Frame,
    pub truth: GroundTruth,
}

/// Camera position, yaw, pitch and roll (radians).
type Pose = ([f64; 3], f64, f64, f64);

fn place_camera(room: &Room, cfg: &SynthConfig, rng: &mut Rng) -> (Camera, CameraTruth) {
    let [sx, _, sz] = room.size;
    let mut best: Option<(Pose, usize)> = None;
    let mut tries = 0;
    for attempt in 0..300 {
        // Stand near one wall and look across the room, as NYUv2's operators did.
        let wall = rng.int(0, 3);
        let back = rng.range(0.3, 1.0);
        let (x, z, facing) = match wall {
            0 => (back, rng.range(0.4, sz - 0.4), std::f64::consts::FRAC_PI_2),
            1 => (
                sx - back,
                rng.range(0.4, sz - 0.4),
                -std::f64::consts::FRAC_PI_2,
            ),
            2 => (rng.range(0.4, sx - 0.4), back, 0.0),
            _ => (rng.range(0.4, sx - 0.4), sz - back, std::f64::consts::PI),
        };
        let height = rng.range(1.0, 1.8);
        let yaw = facing + rng.range(-0.6, 0.6);
        let pitch = rng.range(0.0, 30.0_f64).to_radians();
        let roll = rng.range(-5.0, 5.0_f64).to_radians();
        let p = [x, height, z];
        // The camera stands clear of furniture, and nothing tall blocks the first 1.5 m of
        // its view.
        let clear = room
            .objects
            .iter()
            .filter(|o| o.structure.is_none())
            .all(|o| {
                let mut b = o.bounds;
                for a in 0..3 {
                    b.min[a] -= 0.2;
                    b.max[a] += 0.2;
                }
                let ahead = (1..=5).all(|k| {
                    let t = 0.3 * f64::from(k);
                    let q = [
                        x + t * yaw.sin(),
                        height - 0.25 - t * pitch.tan(),
                        z + t * yaw.cos(),
                    ];
                    !b.contains(q, 0.0)
                });
                !b.contains(p, 0.05) && (ahead || attempt >= 250)
            });
        if !clear && best.is_some() {
            continue;
        }
        // Of the clear views, keep the one that sees the most objects (by their centres).
        let cam = camera_at(p, yaw, pitch, roll, cfg).0;
        let seen = room
            .objects
            .iter()
            .filter(|o| o.structure.is_none())
            .filter(|o| {
                let c = Vector3::new(
                    0.5 * (o.bounds.min[0] + o.bounds.max[0]),
                    0.5 * (o.bounds.min[1] + o.bounds.max[1]),
                    0.5 * (o.bounds.min[2] + o.bounds.max[2]),
                );
                cam.project(&c).is_some_and(|(u, v, _)| {
                    u >= 0.0 && v >= 0.0 && u < f64::from(cfg.width) && v < f64::from(cfg.height)
                })
            })
            .count()
            + usize::from(clear) * 1000;
        if best.as_ref().is_none_or(|(_, score)| seen > *score) {
            best = Some(((p, yaw, pitch, roll), seen));
        }
        if clear {
            tries += 1;
            if tries >= 24 {
                break;
            }
        }
    }
    let (p, yaw, pitch, roll) = best.map_or(([sx / 2.0, 1.4, 0.5], 0.0, 0.2, 0.0), |b| b.0);
    camera_at(p, yaw, pitch, roll, cfg)
}

fn camera_at(
    p: [f64; 3],
    yaw: f64,
    pitch: f64,
    roll: f64,
    cfg: &SynthConfig,
) -> (Camera, CameraTruth) {
    let f = Vector3::new(
        yaw.sin() * pitch.cos(),
        -pitch.sin(),
        yaw.cos() * pitch.cos(),
    );
    let up = Vector3::new(0.0, 1.0, 0.0);
    let r = f.cross(&up).normalize();
    let d = f.cross(&r);
    let (r, d) = (
        r * roll.cos() + d * roll.sin(),
        d * roll.cos() - r * roll.sin(),
    );
    let rot = Matrix3::from_rows(&[r.transpose(), d.transpose(), f.transpose()]);
    let up_cam = rot * up;
    let cam = Camera {
        position: Vector3::from(p),
        camera_from_room: rot,
        intrinsics: Intrinsics::NYUV2,
        width: cfg.width,
        height: cfg.height,
    };
    let rows = [
        [rot[(0, 0)], rot[(0, 1)], rot[(0, 2)]],
        [rot[(1, 0)], rot[(1, 1)], rot[(1, 2)]],
        [rot[(2, 0)], rot[(2, 1)], rot[(2, 2)]],
    ];
    let truth = CameraTruth {
        position: p,
        camera_from_room: rows,
        up_in_camera: [up_cam.x, up_cam.y, up_cam.z],
        height: p[1],
        pitch_deg: pitch.to_degrees(),
        roll_deg: roll.to_degrees(),
        yaw_deg: yaw.to_degrees(),
    };
    (cam, truth)
}

/// Generates frame `index` of stream `seed`. The same seed and index give the same frame.
#[must_use]
pub fn generate(seed: u64, index: usize, cfg: &SynthConfig) -> SynthFrame {
    let mut rng = Rng::for_item(seed, index as u64);
    let classes = ClassList::builtin();
    let scene = cfg
        .scene_type
        .unwrap_or_else(|| rng.int(0, classes.scene_types.len().saturating_sub(1)));
    let room = layout::build_room_styled(scene, cfg.clutter, cfg.style, &mut rng);
    let (cam, camera) = place_camera(&room, cfg, &mut rng);
    let mut room = room;
    layout::add_occluders(
        &mut room,
        camera.position,
        camera.yaw_deg.to_radians(),
        cfg.occlusion,
        cfg.style,
        &mut rng,
    );
    let hits = render::cast(&room, &cam);
    let rgb = render::shade(&room, &cam, &hits, &mut rng);
    let depth = render::sense_depth(
        &room,
        &cam,
        &hits,
        DepthNoise {
            noise: cfg.noise,
            edge_dropout: cfg.edge_dropout,
        },
        &mut rng,
    );

    // Visible objects get instance ids in object order.
    let mut pixels = vec![0_usize; room.objects.len()];
    for h in &hits {
        if let Some(c) = pixels.get_mut(h.object) {
            *c += 1;
        }
    }
    let mut instance = vec![0_u16; room.objects.len()];
    let mut next = 1_u16;
    for (i, &n) in pixels.iter().enumerate() {
        if n >= MIN_VISIBLE_PIXELS {
            instance[i] = next;
            next += 1;
        }
    }
    let class_id: Vec<u16> = room
        .objects
        .iter()
        .map(|o| classes.working_id(o.class).unwrap_or(0))
        .collect();
    let labels: Vec<u16> = hits
        .iter()
        .map(|h| match instance.get(h.object) {
            Some(&i) if i > 0 => class_id[h.object],
            _ => 0,
        })
        .collect();
    let instances: Vec<u16> = hits
        .iter()
        .map(|h| instance.get(h.object).copied().unwrap_or(0))
        .collect();

    // The ceiling hangs on the most visible wall.
    let best_wall = (1..=4).max_by_key(|&k| pixels[k]).unwrap_or(1);
    let mut support_labels = Vec::new();
    let mut objects = Vec::new();
    for (i, o) in room.objects.iter().enumerate() {
        if instance[i] == 0 {
            continue;
        }
        let supporter = match o.structure {
            Some(Structure::Ceiling) => Some(best_wall),
            _ => o.supporter,
        };
        let (sup_inst, st) = match supporter {
            None => (0, None),
            Some(s) => (instance[s], Some(o.support_type)),
        };
        let code = match st {
            None => 0,
            Some(SupportType::Below) => 1,
            Some(SupportType::Behind) => 2,
        };
        support_labels.push([i32::from(instance[i]), i32::from(sup_inst), code]);
        objects.push(ObjectTruth {
            instance: instance[i],
            class: o.class.to_owned(),
            colour: classes.colours.get(o.colour).cloned().unwrap_or_default(),
            box_min: o.bounds.min,
            box_max: o.bounds.max,
            support_surfaces: if o.structure == Some(Structure::Floor) {
                vec![0.0]
            } else {
                o.surfaces
                    .iter()
                    .map(|&(part, _)| o.parts[part].max[1])
                    .collect()
            },
            pixels: pixels[i],
            supporter: sup_inst,
            support_type: st,
        });
    }
    let (w, h) = (cfg.width, cfg.height);
    let name = frame_name(seed, index, cfg.style);
    let frame = Frame {
        rgb: image::RgbImage::from_raw(w, h, rgb).unwrap_or_else(|| image::RgbImage::new(w, h)),
        depth: DepthMap {
            width: w,
            height: h,
            metres: depth,
        },
        labels: Some(LabelMap {
            width: w,
            height: h,
            values: labels,
        }),
        instances: Some(InstanceMap {
            map: LabelMap {
                width: w,
                height: h,
                values: instances,
            },
            derived: false,
        }),
        intrinsics: Intrinsics::NYUV2,
        crop: CropOffset::default(),
        scene_type: Some(scene),
        source: FrameSource {
            dataset: match cfg.style {
                layout::Style::Default => format!("synthetic (seed {seed})"),
                layout::Style::B => format!("synthetic (seed {seed}, style b)"),
            },
            index,
            name,
        },
    };
    let truth = GroundTruth {
        format: TRUTH_FORMAT.to_owned(),
        version: TRUTH_VERSION,
        seed,
        index,
        scene_type: classes.scene_types.get(scene).cloned().unwrap_or_default(),
        room_size: room.size,
        camera,
        support_labels,
        objects,
    };
    SynthFrame { frame, truth }
}

/// Writes a generated frame as a frame folder plus `truth.json`.
pub fn write(frame: &SynthFrame, dir: &std::path::Path) -> Result<(), FrameError> {
    crate::frame::folder::write_frame(&frame.frame, dir)?;
    let path = dir.join("truth.json");
    let text = serde_json::to_string_pretty(&frame.truth).map_err(|e| FrameError::Json {
        path: path.clone(),
        source: e,
    })?;
    crate::util::write_atomic(&path, text.as_bytes())
        .map_err(|e| FrameError::Io { path, source: e })
}

/// Reads `truth.json` of a generated frame folder.
pub fn read_truth(dir: &std::path::Path) -> Result<GroundTruth, FrameError> {
    let path = dir.join("truth.json");
    let text = std::fs::read_to_string(&path).map_err(|e| FrameError::Io {
        path: path.clone(),
        source: e,
    })?;
    serde_json::from_str(&text).map_err(|e| FrameError::Json { path, source: e })
}

/// Generated frames as a dataset, made on demand: the built-in sample.
pub struct SynthDataset {
    seed: u64,
    config: SynthConfig,
    frames: Vec<FrameInfo>,
    /// The share of frames read with instances derived from their labels
    /// ([`Self::with_derived_instances`]).
    derived_share: f64,
}

/// Mixed into the seed of the draw that chooses the frames read with derived instances.
const DERIVED_STREAM: u64 = 0x6465_7269_7665_6400;

/// Seed of the built-in sample.
pub const BUILTIN_SEED: u64 = 1;
/// Frames of the built-in sample.
pub const BUILTIN_FRAMES: usize = 12;

impl SynthDataset {
    #[must_use]
    pub fn new(seed: u64, count: usize, config: SynthConfig) -> Self {
        // Scene types are drawn inside `generate`; list them by drawing the same way.
        let frames = (0..count)
            .map(|index| {
                let mut rng = Rng::for_item(seed, index as u64);
                let scene = config.scene_type.unwrap_or_else(|| {
                    rng.int(0, ClassList::builtin().scene_types.len().saturating_sub(1))
                });
                FrameInfo {
                    index,
                    name: frame_name(seed, index, config.style),
                    scene_type: Some(scene),
                }
            })
            .collect();
        Self {
            seed,
            config,
            frames,
            derived_share: 0.0,
        }
    }

    /// The same rooms, a share of them (drawn per frame, `share` in [0, 1]) read as NYUv2's
    /// 40-class label maps are, which have no instance maps: with instances derived from the
    /// labels ([`crate::frame::instances::derive_instances`]: each class's connected pieces,
    /// so a wall that furniture hides is several regions, and two walls meeting in a corner
    /// one). Each piece stands for the object that holds most of it: its colour and its
    /// support rows, each supporter named by the piece of the supporting object that touches
    /// it most ([`derived::read_derived`]). The rooms themselves are unchanged.
    #[must_use]
    pub fn with_derived_instances(mut self, share: f64) -> Self {
        self.derived_share = if share.is_finite() {
            share.clamp(0.0, 1.0)
        } else {
            0.0
        };
        self
    }

    /// Whether frame `index` is read with derived instances: a draw of its own stream, apart
    /// from the one that makes the room.
    #[must_use]
    pub fn reads_derived(&self, index: usize) -> bool {
        self.derived_share > 0.0
            && Rng::for_item(self.seed ^ DERIVED_STREAM, index as u64).unit() < self.derived_share
    }

    /// The built-in sample: [`BUILTIN_FRAMES`] rooms of seed [`BUILTIN_SEED`].
    #[must_use]
    pub fn builtin() -> Self {
        Self::new(BUILTIN_SEED, BUILTIN_FRAMES, SynthConfig::default())
    }

    /// The frame and its ground truth.
    pub fn generate(&self, index: usize) -> Result<SynthFrame, FrameError> {
        if index >= self.frames.len() {
            return Err(FrameError::IndexOutOfRange {
                path: self.describe().into(),
                index,
                len: self.frames.len(),
            });
        }
        Ok(generate(self.seed, index, &self.config))
    }
}

impl Dataset for SynthDataset {
    fn describe(&self) -> String {
        let style = match self.config.style {
            layout::Style::Default => "",
            layout::Style::B => ", style b",
        };
        let derived = if self.derived_share > 0.0 {
            format!(", {} read with derived instances", self.derived_share)
        } else {
            String::new()
        };
        format!(
            "generated rooms (seed {}, {} frames{style}{derived})",
            self.seed,
            self.frames.len()
        )
    }

    fn frames(&self) -> &[FrameInfo] {
        &self.frames
    }

    fn load(&self, index: usize) -> Result<Frame, FrameError> {
        self.load_annotated(index).map(|(f, _)| f)
    }

    fn load_annotated(
        &self,
        index: usize,
    ) -> Result<(Frame, Option<crate::frame::support::FrameAnnotation>), FrameError> {
        let f = self.generate(index)?;
        let annotation = f.truth.annotation();
        if self.reads_derived(index) {
            let (frame, annotation) = derived::read_derived(f.frame, &annotation);
            return Ok((frame, Some(annotation)));
        }
        Ok((f.frame, Some(annotation)))
    }
}
