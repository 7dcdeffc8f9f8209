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
pub mod samples;
pub mod support;

pub use dataset::{Dataset, FrameInfo, open_dataset, open_dataset_with_support};
pub use error::FrameError;

use serde::{Deserialize, Serialize};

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
        let missing = self
            .metres
            .iter()
            .filter(|d| !(d.is_finite() && **d > 0.0))
            .count();
        missing as f64 / self.metres.len() as f64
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
}
