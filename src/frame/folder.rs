//! The plain folder format, which the program reads and writes: one folder a frame with
//! `rgb.png` (8-bit RGB), `depth.png` (16-bit millimetres, 0 = missing), optional `labels.png`
//! (16-bit working class ids, 0 = unlabeled) and `instances.png` (16-bit ids, 0 = none), and
//! `frame.json` (intrinsics, crop, scene type, class list version, source). A dataset is a
//! folder of such folders, listed in name order.

use std::path::{Path, PathBuf};

use image::{ImageBuffer, Luma};
use serde::{Deserialize, Serialize};

use super::classes::{CLASS_LIST_VERSION, ClassList};
use super::dataset::check_index;
use super::{
    CropOffset, Dataset, DepthMap, Frame, FrameError, FrameInfo, FrameSource, InstanceMap,
    Intrinsics, LabelMap,
};

/// The format name in `frame.json`.
pub const FRAME_FORMAT: &str = "support-graph/frame";
/// The version of `frame.json` this program writes and reads.
pub const FRAME_FORMAT_VERSION: u32 = 1;

/// The files of a frame folder that the program reads.
pub const FRAME_FILES: [&str; 6] = [
    "frame.json",
    "rgb.png",
    "depth.png",
    "labels.png",
    "instances.png",
    "truth.json",
];

/// The contents of `frame.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameMeta {
    pub format: String,
    pub version: u32,
    pub width: u32,
    pub height: u32,
    pub intrinsics: Intrinsics,
    #[serde(default)]
    pub crop: CropOffset,
    /// A scene type name of the class list, or null.
    #[serde(default)]
    pub scene_type: Option<String>,
    pub class_list_version: u32,
    #[serde(default)]
    pub source: FrameSource,
    /// Whether `instances.png` was derived from labels rather than annotated.
    #[serde(default)]
    pub instances_derived: bool,
}

fn read_png(path: &Path) -> Result<image::DynamicImage, FrameError> {
    crate::util::output::check_regular(path).map_err(|e| FrameError::io(path, e))?;
    let mut reader = image::ImageReader::open(path)
        .map_err(|e| FrameError::io(path, e))?
        .with_guessed_format()
        .map_err(|e| FrameError::io(path, e))?;
    reader.limits(super::image_limits());
    reader.decode().map_err(|e| FrameError::image(path, e))
}

fn read_u16_map(path: &Path) -> Result<LabelMap, FrameError> {
    let (width, height, values) = match read_png(path)? {
        image::DynamicImage::ImageLuma16(g) => (g.width(), g.height(), g.into_raw()),
        image::DynamicImage::ImageLuma8(g) => (
            g.width(),
            g.height(),
            g.into_raw().into_iter().map(u16::from).collect(),
        ),
        other => {
            return Err(FrameError::format(
                path,
                format!("expected a single-channel PNG, found {:?}", other.color()),
            ));
        }
    };
    Ok(LabelMap {
        width,
        height,
        values,
    })
}

/// Reads one frame folder.
pub fn read_frame(dir: &Path) -> Result<Frame, FrameError> {
    let meta_path = dir.join("frame.json");
    let text = crate::util::output::read_regular_string(&meta_path)
        .map_err(|e| FrameError::io(&meta_path, e))?;
    let meta: FrameMeta =
        serde_json::from_str(&text).map_err(|e| FrameError::json(&meta_path, e))?;
    if meta.format != FRAME_FORMAT {
        return Err(FrameError::format(
            &meta_path,
            format!("format is '{}', expected '{FRAME_FORMAT}'", meta.format),
        ));
    }
    if meta.version > FRAME_FORMAT_VERSION {
        return Err(FrameError::format(
            &meta_path,
            format!(
                "format version {} is newer than this program reads ({FRAME_FORMAT_VERSION})",
                meta.version
            ),
        ));
    }
    if meta.class_list_version != CLASS_LIST_VERSION {
        return Err(FrameError::format(
            &meta_path,
            format!(
                "labels use class list version {}, this program has {CLASS_LIST_VERSION}",
                meta.class_list_version
            ),
        ));
    }
    super::check_frame_size(&meta_path, meta.width.into(), meta.height.into())?;
    meta.intrinsics.check(&meta_path, meta.width, meta.height)?;
    let rgb_path = dir.join("rgb.png");
    let rgb = read_png(&rgb_path)?.into_rgb8();
    if rgb.dimensions() != (meta.width, meta.height) {
        return Err(FrameError::format(
            &rgb_path,
            format!(
                "image is {}x{} but frame.json says {}x{}",
                rgb.width(),
                rgb.height(),
                meta.width,
                meta.height
            ),
        ));
    }
    let depth_path = dir.join("depth.png");
    let depth = if present(&depth_path) {
        let raw = match read_png(&depth_path)? {
            image::DynamicImage::ImageLuma16(g) => LabelMap {
                width: g.width(),
                height: g.height(),
                values: g.into_raw(),
            },
            other => {
                return Err(FrameError::format(
                    &depth_path,
                    format!(
                        "depth must be a 16-bit single-channel PNG of millimetres, found {:?} \
                         (an 8-bit depth image cannot hold millimetres)",
                        other.color()
                    ),
                ));
            }
        };
        if (raw.width, raw.height) != rgb.dimensions() {
            return Err(FrameError::SizeMismatch {
                path: depth_path,
                what: "depth".into(),
                expected: rgb.dimensions(),
                found: (raw.width, raw.height),
            });
        }
        DepthMap {
            width: raw.width,
            height: raw.height,
            metres: raw
                .values
                .iter()
                .map(|&mm| {
                    if mm == 0 {
                        f32::NAN
                    } else {
                        f32::from(mm) / 1000.0
                    }
                })
                .collect(),
        }
    } else {
        DepthMap::missing(rgb.width(), rgb.height())
    };
    let labels_path = dir.join("labels.png");
    let labels = if present(&labels_path) {
        Some(read_u16_map(&labels_path)?)
    } else {
        None
    };
    let inst_path = dir.join("instances.png");
    let instances = if present(&inst_path) {
        let map = read_u16_map(&inst_path)?;
        if (map.width, map.height) != rgb.dimensions() {
            return Err(FrameError::SizeMismatch {
                path: inst_path,
                what: "instances".into(),
                expected: rgb.dimensions(),
                found: (map.width, map.height),
            });
        }
        Some(InstanceMap {
            map,
            derived: meta.instances_derived,
        })
    } else {
        labels.as_ref().map(super::instances::derive_instances)
    };
    let classes = ClassList::builtin();
    let scene_type = match &meta.scene_type {
        None => None,
        Some(name) => Some(classes.scene_type_index(name).ok_or_else(|| {
            FrameError::format(&meta_path, format!("unknown scene type '{name}'"))
        })?),
    };
    let frame = Frame {
        rgb,
        depth,
        labels,
        instances,
        intrinsics: meta.intrinsics,
        crop: meta.crop,
        scene_type,
        source: meta.source,
    };
    let origin = if frame.labels.is_some() {
        labels_path
    } else {
        dir.to_path_buf()
    };
    frame.validate(&origin)?;
    Ok(frame)
}

fn write_png<P: image::Pixel<Subpixel = S> + image::PixelWithColorType, S: image::Primitive>(
    path: &Path,
    img: &ImageBuffer<P, Vec<S>>,
) -> Result<(), FrameError>
where
    [S]: image::EncodableLayout,
{
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| FrameError::image(path, e))?;
    crate::util::write_atomic(path, &bytes).map_err(|e| FrameError::io(path, e))
}

/// Writes a frame as a frame folder (created if needed). Depth is rounded to millimetres;
/// values beyond 65.535 m or missing become 0.
pub fn write_frame(frame: &Frame, dir: &Path) -> Result<(), FrameError> {
    std::fs::create_dir_all(dir).map_err(|e| FrameError::io(dir, e))?;
    frame.validate(dir)?;
    let (w, h) = (frame.width(), frame.height());
    write_png(&dir.join("rgb.png"), &frame.rgb)?;
    let depth: Vec<u16> = frame
        .depth
        .metres
        .iter()
        .map(|&m| {
            if m.is_finite() && m > 0.0 {
                let mm = (m * 1000.0).round();
                if mm >= 1.0 && mm <= f32::from(u16::MAX) {
                    mm as u16
                } else {
                    0
                }
            } else {
                0
            }
        })
        .collect();
    let to_img = |values: Vec<u16>, path: &Path| {
        ImageBuffer::<Luma<u16>, Vec<u16>>::from_raw(w, h, values)
            .ok_or_else(|| FrameError::format(path, "buffer size differs from the image size"))
    };
    let depth_path = dir.join("depth.png");
    write_png(&depth_path, &to_img(depth, &depth_path)?)?;
    if let Some(labels) = &frame.labels {
        let p = dir.join("labels.png");
        write_png(&p, &to_img(labels.values.clone(), &p)?)?;
    }
    if let Some(inst) = &frame.instances {
        let p = dir.join("instances.png");
        write_png(&p, &to_img(inst.map.values.clone(), &p)?)?;
    }
    let classes = ClassList::builtin();
    let meta = FrameMeta {
        format: FRAME_FORMAT.into(),
        version: FRAME_FORMAT_VERSION,
        width: w,
        height: h,
        intrinsics: frame.intrinsics,
        crop: frame.crop,
        scene_type: frame
            .scene_type
            .and_then(|s| classes.scene_types.get(s).cloned()),
        class_list_version: CLASS_LIST_VERSION,
        source: frame.source.clone(),
        instances_derived: frame.instances.as_ref().is_some_and(|i| i.derived),
    };
    let meta_path = dir.join("frame.json");
    let text = serde_json::to_string_pretty(&meta).map_err(|e| FrameError::json(&meta_path, e))?;
    crate::util::write_atomic(&meta_path, text.as_bytes())
        .map_err(|e| FrameError::io(&meta_path, e))
}

/// A folder of frame folders, or one frame folder.
pub struct FolderDataset {
    root: PathBuf,
    dirs: Vec<PathBuf>,
    frames: Vec<FrameInfo>,
}

fn read_meta(dir: &Path) -> Result<FrameMeta, FrameError> {
    let p = dir.join("frame.json");
    let text = crate::util::output::read_regular_string(&p).map_err(|e| FrameError::io(&p, e))?;
    serde_json::from_str(&text).map_err(|e| FrameError::json(&p, e))
}

impl FolderDataset {
    pub fn open(root: &Path) -> Result<Self, FrameError> {
        let mut dirs = Vec::new();
        if root.join("frame.json").is_file() {
            dirs.push(root.to_path_buf());
        } else {
            let entries = std::fs::read_dir(root).map_err(|e| FrameError::io(root, e))?;
            for entry in entries {
                let entry = entry.map_err(|e| FrameError::io(root, e))?;
                let p = entry.path();
                if p.join("frame.json").is_file() {
                    dirs.push(p);
                }
            }
            dirs.sort();
        }
        if dirs.is_empty() {
            return Err(FrameError::format(
                root,
                "no frames here: expected frame folders (each with frame.json), a NYUv2 .mat \
                 file or the NYUv2 sample folder",
            ));
        }
        let classes = ClassList::builtin();
        let mut frames = Vec::with_capacity(dirs.len());
        for (index, dir) in dirs.iter().enumerate() {
            let meta = read_meta(dir)?;
            // The frame's own name (what its graphs, annotations and outputs are named by),
            // the folder's where frame.json gives none.
            let folder = || {
                dir.file_name()
                    .map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into())
            };
            frames.push(FrameInfo {
                index,
                name: if meta.source.name.is_empty() {
                    folder()
                } else {
                    meta.source.name.clone()
                },
                scene_type: meta
                    .scene_type
                    .as_deref()
                    .and_then(|s| classes.scene_type_index(s)),
            });
        }
        Ok(Self {
            root: root.to_path_buf(),
            dirs,
            frames,
        })
    }
}

impl Dataset for FolderDataset {
    fn describe(&self) -> String {
        format!("frame folders at {}", self.root.display())
    }

    fn sources(&self) -> Vec<PathBuf> {
        self.dirs
            .iter()
            .flat_map(|d| FRAME_FILES.iter().map(move |f| d.join(f)))
            .collect()
    }

    fn frames(&self) -> &[FrameInfo] {
        &self.frames
    }

    fn load(&self, index: usize) -> Result<Frame, FrameError> {
        check_index(&self.root, index, self.dirs.len())?;
        let mut frame = read_frame(&self.dirs[index])?;
        frame.source.index = index;
        if frame.source.dataset.is_empty() {
            frame.source.dataset = self.root.display().to_string();
        }
        // A frame.json without a name: the listing's (the folder's), so that the frame's
        // files are named as the dataset lists it.
        if frame.source.name.is_empty()
            && let Some(info) = self.frames.get(index)
        {
            frame.source.name.clone_from(&info.name);
        }
        Ok(frame)
    }

    fn load_annotated(
        &self,
        index: usize,
    ) -> Result<(Frame, Option<super::support::FrameAnnotation>), FrameError> {
        let frame = self.load(index)?;
        // Rows that cannot be right are left out, each with its reason, as for a `.mat`.
        let annotation =
            super::support::read_folder_annotation(&self.dirs[index])?.map(|a| {
                match (&frame.labels, &frame.instances) {
                    (Some(l), Some(i)) => a.checked(l, i),
                    _ => a,
                }
            });
        Ok((frame, annotation))
    }
}

/// Whether a frame folder holds `path`: a link to a missing file counts, so that reading it
/// fails with the file named, rather than the frame losing its depth or labels unseen.
fn present(path: &Path) -> bool {
    path.symlink_metadata().is_ok()
}
