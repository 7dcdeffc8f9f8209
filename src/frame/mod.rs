//! RGB-D frames and the datasets they come from.
//!
//! A [`Frame`] is one RGB image with its registered depth map, optional per-pixel labels
//! (in the working class set of [`classes`]) and instance ids, the camera intrinsics, the crop
//! offset against the full sensor frame, the scene type if known, and its provenance.

pub mod classes;
pub mod colour;
pub mod dataset;
mod error;
pub mod folder;
pub mod instances;
pub mod matlab;
pub mod nyuv2_mat;
mod open;
pub mod samples;
pub mod support;

pub use dataset::{Dataset, FrameInfo};
pub use error::FrameError;
pub use open::{open_dataset, open_dataset_with_support};

use serde::{Deserialize, Serialize};

/// The least share of pixels with a valid depth for a frame's geometry to mean anything
/// (NYUv2's raw depth has about 10 to 20% holes).
pub const MIN_DEPTH_SHARE: f64 = 0.1;

/// Metres past an indoor RGB-D sensor's range: [`Frame::depth_warning`] warns where most
/// depths are beyond it.
pub const FAR_DEPTH_M: f32 = 10.0;

/// The most frames a dataset may list (NYUv2 has 1449): a larger declared count is refused
/// before anything is allocated for it.
pub const MAX_FRAMES: usize = 1_000_000;

/// The longest frame side read by default, in pixels (NYUv2 frames are 640x480).
pub const DEFAULT_MAX_FRAME_SIDE: u32 = 4096;

static MAX_FRAME_SIDE: std::sync::atomic::AtomicU32 =
    std::sync::atomic::AtomicU32::new(DEFAULT_MAX_FRAME_SIDE);

/// The longest frame side readers accept (width or height, pixels); a larger declared or
/// decoded size is refused before its pixels are read.
#[must_use]
pub fn max_frame_side() -> u32 {
    MAX_FRAME_SIDE.load(std::sync::atomic::Ordering::Relaxed)
}

/// Sets [`max_frame_side`] for this process (the command line's `--max-frame-side`).
pub fn set_max_frame_side(side: u32) {
    MAX_FRAME_SIDE.store(side.max(1), std::sync::atomic::Ordering::Relaxed);
}

/// An error unless a declared `width` x `height` is within [`max_frame_side`] and not empty.
pub fn check_frame_size(path: &std::path::Path, width: u64, height: u64) -> Result<(), FrameError> {
    let max = u64::from(max_frame_side());
    if width == 0 || height == 0 {
        return Err(FrameError::format(
            path,
            format!("declares an empty {width}x{height} frame"),
        ));
    }
    if width > max || height > max {
        return Err(FrameError::format(
            path,
            format!(
                "declares a {width}x{height} frame, larger than {max} pixels a side \
                 (pass --max-frame-side to read it)"
            ),
        ));
    }
    Ok(())
}

/// The decoder limits for a frame image: [`max_frame_side`] a side.
#[must_use]
pub fn image_limits() -> image::Limits {
    let mut l = image::Limits::default();
    l.max_image_width = Some(max_frame_side());
    l.max_image_height = Some(max_frame_side());
    l
}

/// The largest focal length (and principal point offset) accepted, in pixels.
pub const MAX_FOCAL: f64 = 1e6;

/// Pinhole camera intrinsics in pixels, for 0-based pixel centres of the (possibly cropped)
/// image the frame holds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// The NYUv2 RGB camera (NYU toolbox `camera_params.m`), full 640x480 frame.
    pub const NYUV2: Intrinsics = Intrinsics {
        fx: 518.857_901_174_501_9,
        fy: 519.469_611_121_274_9,
        cx: 325.582_449_411_190_3,
        cy: 253.736_166_334_004_6,
    };

    /// An error naming `path` unless these intrinsics can project a `width` x `height`
    /// image: focal lengths finite, at least 0.05 times the longer image side (a field of
    /// view under about 170 degrees) and at most [`MAX_FOCAL`]; the principal point finite
    /// and within [`MAX_FOCAL`] pixels of the image.
    pub fn check(&self, path: &std::path::Path, width: u32, height: u32) -> Result<(), FrameError> {
        let least = 0.05 * f64::from(width.max(height).max(1));
        for (name, f) in [("fx", self.fx), ("fy", self.fy)] {
            if !(f.is_finite() && f >= least && f <= MAX_FOCAL) {
                return Err(FrameError::format(
                    path,
                    format!(
                        "intrinsics.{name} is {f}: a focal length must be finite and between \
                         {least} and {MAX_FOCAL} pixels for a {width}x{height} image"
                    ),
                ));
            }
        }
        for (name, c) in [("cx", self.cx), ("cy", self.cy)] {
            if !(c.is_finite() && c.abs() <= MAX_FOCAL) {
                return Err(FrameError::format(
                    path,
                    format!(
                        "intrinsics.{name} is {c}: the principal point must be finite and within {MAX_FOCAL} pixels"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// These intrinsics for an image cropped at `crop` from the full frame.
    #[must_use]
    pub fn cropped(self, crop: CropOffset) -> Intrinsics {
        Intrinsics {
            cx: self.cx - f64::from(crop.x),
            cy: self.cy - f64::from(crop.y),
            ..self
        }
    }
}

/// Where the frame's top-left pixel lies in the full sensor frame (0-based columns and rows).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CropOffset {
    pub x: u32,
    pub y: u32,
}

/// Where a frame came from.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameSource {
    /// The dataset's name or path as the user gave it.
    pub dataset: String,
    /// The frame's index in its dataset (0-based position in the listing).
    pub index: usize,
    /// The frame's own name, such as `nyu-0433` (NYU index 433, 1-based) or a folder name.
    pub name: String,
}

/// Depth in metres, row-major, NaN where the sensor gave no value.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthMap {
    pub width: u32,
    pub height: u32,
    pub metres: Vec<f32>,
}

impl DepthMap {
    /// A depth map with every value missing.
    #[must_use]
    pub fn missing(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            metres: vec![f32::NAN; width as usize * height as usize],
        }
    }

    /// Depth at column `x`, row `y`, or NaN when missing or outside.
    #[must_use]
    pub fn at(&self, x: u32, y: u32) -> f32 {
        if x >= self.width || y >= self.height {
            return f32::NAN;
        }
        self.metres[y as usize * self.width as usize + x as usize]
    }

    /// Share of pixels without a valid (finite, positive) depth.
    #[must_use]
    pub fn missing_share(&self) -> f64 {
        if self.metres.is_empty() {
            return 1.0;
        }
        count_missing(&self.metres) as f64 / self.metres.len() as f64
    }

    /// Smallest and largest valid depth, if any.
    #[must_use]
    pub fn range(&self) -> Option<(f32, f32)> {
        let mut out: Option<(f32, f32)> = None;
        for &d in &self.metres {
            if d.is_finite() && d > 0.0 {
                out = Some(match out {
                    None => (d, d),
                    Some((lo, hi)) => (lo.min(d), hi.max(d)),
                });
            }
        }
        out
    }
}

/// A per-pixel map of small integers (class ids or instance ids), row-major, 0 = none.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LabelMap {
    pub width: u32,
    pub height: u32,
    pub values: Vec<u16>,
}

impl LabelMap {
    /// Value at column `x`, row `y` (0 outside the map).
    #[must_use]
    pub fn at(&self, x: u32, y: u32) -> u16 {
        if x >= self.width || y >= self.height {
            return 0;
        }
        self.values[y as usize * self.width as usize + x as usize]
    }
}

/// Instance ids per pixel, and whether they were derived (connected components of the class
/// labels) rather than annotated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InstanceMap {
    pub map: LabelMap,
    pub derived: bool,
}

/// One RGB-D frame.
#[derive(Clone, Debug)]
pub struct Frame {
    pub rgb: image::RgbImage,
    pub depth: DepthMap,
    /// Class per pixel in the working class set ([`classes::ClassList`]), 0 = unlabeled.
    pub labels: Option<LabelMap>,
    pub instances: Option<InstanceMap>,
    pub intrinsics: Intrinsics,
    pub crop: CropOffset,
    /// Index into [`classes::ClassList::scene_types`], if known.
    pub scene_type: Option<usize>,
    pub source: FrameSource,
}

impl Frame {
    #[must_use]
    pub fn width(&self) -> u32 {
        self.rgb.width()
    }

    #[must_use]
    pub fn height(&self) -> u32 {
        self.rgb.height()
    }

    /// A warning when the frame's depth cannot support geometry (fewer than
    /// [`MIN_DEPTH_SHARE`] of its pixels have a valid depth: none at all, all zero or NaN):
    /// alignment, 3D positions and the support energy's geometric terms then mean nothing.
    /// The image and labels can still be looked at and annotated.
    #[must_use]
    pub fn depth_warning(&self) -> Option<String> {
        let valid = 1.0 - self.depth.missing_share();
        if valid < MIN_DEPTH_SHARE {
            return Some(format!(
                "{}: no usable depth ({:.1}% of pixels have a depth, at least {:.0}% needed); \
                 geometry, 3D positions and support are not meaningful for this frame",
                self.source.name,
                valid * 100.0,
                MIN_DEPTH_SHARE * 100.0
            ));
        }
        // Indoor RGB-D sensors see to about 10 m (NYUv2's Kinect): a frame mostly beyond it
        // is saturated or in another unit.
        let (far, seen) = count_far(&self.depth.metres);
        (far * 2 > seen).then(|| {
            format!(
                "{}: {:.0}% of the depths are beyond {FAR_DEPTH_M} m, past an indoor sensor's range \
                 (saturated, or depth.png not in millimetres?); geometry and support are doubtful",
                self.source.name,
                far as f64 * 100.0 / seen.max(1) as f64
            )
        })
    }

    /// Checks that depth, labels and instances have the RGB image's size, and that every label
    /// is a class of the working class set. `origin` names the file or dataset in errors.
    pub fn validate(&self, origin: &std::path::Path) -> Result<(), FrameError> {
        let (w, h) = (self.width(), self.height());
        let check = |what: &str, mw: u32, mh: u32| {
            if (mw, mh) == (w, h) {
                Ok(())
            } else {
                Err(FrameError::SizeMismatch {
                    path: origin.to_path_buf(),
                    what: what.to_owned(),
                    expected: (w, h),
                    found: (mw, mh),
                })
            }
        };
        self.intrinsics.check(origin, w, h)?;
        check("depth", self.depth.width, self.depth.height)?;
        if self.depth.metres.len() != w as usize * h as usize {
            return Err(FrameError::format(
                origin,
                "depth buffer length differs from its size",
            ));
        }
        if let Some(labels) = &self.labels {
            check("labels", labels.width, labels.height)?;
            let max = classes::ClassList::builtin().working.len();
            if let Some(&bad) = labels.values.iter().find(|&&v| usize::from(v) > max) {
                return Err(FrameError::LabelOutOfRange {
                    path: origin.to_path_buf(),
                    value: u32::from(bad),
                    max: max as u32,
                });
            }
        }
        if let Some(instances) = &self.instances {
            check("instances", instances.map.width, instances.map.height)?;
        }
        Ok(())
    }

    /// A frame from raw buffers (a program's own arrays): `rgb` row-major RGB bytes of a
    /// `width` x `height` image, `depth` in metres (NaN where missing), `labels` working class
    /// ids and `instances` instance ids (0 = none), both row-major. Instances are derived from
    /// the labels (connected components) where only labels are given. The frame is checked as
    /// [`Self::validate`] checks a loaded one; `source.name` names it in errors.
    #[allow(clippy::too_many_arguments)]
    pub fn from_buffers(
        width: u32,
        height: u32,
        rgb: Vec<u8>,
        depth: Vec<f32>,
        labels: Option<Vec<u16>>,
        instances: Option<Vec<u16>>,
        intrinsics: Intrinsics,
        source: FrameSource,
    ) -> Result<Frame, FrameError> {
        let origin = std::path::PathBuf::from(&source.name);
        let pixels = width as usize * height as usize;
        let length = |what: &str, len: usize, per: usize| {
            if len == pixels * per {
                Ok(())
            } else {
                Err(FrameError::format(
                    &origin,
                    format!(
                        "{what} has {len} values, expected {} for a {width}x{height} image",
                        pixels * per
                    ),
                ))
            }
        };
        length("rgb", rgb.len(), 3)?;
        length("depth", depth.len(), 1)?;
        let rgb = image::RgbImage::from_raw(width, height, rgb).ok_or_else(|| {
            FrameError::format(&origin, "rgb buffer length differs from its size")
        })?;
        let map = |values: Vec<u16>| LabelMap {
            width,
            height,
            values,
        };
        if let Some(l) = &labels {
            length("labels", l.len(), 1)?;
        }
        if let Some(i) = &instances {
            length("instances", i.len(), 1)?;
        }
        let labels = labels.map(map);
        let instances = match instances {
            Some(i) => Some(InstanceMap {
                map: map(i),
                derived: false,
            }),
            None => labels.as_ref().map(instances::derive_instances),
        };
        let frame = Frame {
            rgb,
            depth: DepthMap {
                width,
                height,
                metres: depth,
            },
            labels,
            instances,
            intrinsics,
            crop: CropOffset::default(),
            scene_type: None,
            source,
        };
        frame.validate(&origin)?;
        Ok(frame)
    }
}

/// The depths that are not valid (not finite, or not positive).
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
fn count_missing(metres: &[f32]) -> usize {
    let mut missing = 0_usize;
    for &d in metres {
        missing += usize::from(!(d.is_finite() && d > 0.0));
    }
    missing
}

/// Of the finite depths, those beyond [`FAR_DEPTH_M`], and all of them.
// Runs with AVX2 and FMA where the CPU has them (the same answers: no operation is fused).
#[multiversion::multiversion(targets(
    "x86_64+avx+avx2+fma+bmi1+bmi2+lzcnt+movbe+popcnt+sse3+ssse3+sse4.1+sse4.2+f16c"
))]
fn count_far(metres: &[f32]) -> (usize, usize) {
    let (mut far, mut seen) = (0_usize, 0_usize);
    for &d in metres {
        let finite = d.is_finite();
        seen += usize::from(finite);
        far += usize::from(finite && d > FAR_DEPTH_M);
    }
    (far, seen)
}
