//! The real NYUv2 samples of `../shared/nyuv2` (see its README): frames 433 and 464 with raw
//! depth (uint16, 1/5000 m) and 40-class labels, five RGB-only crops (625x468 at rows
//! 6..473, columns 7..631) with 40-class labels, and frame 551 (a JPEG with raw depth in
//! millimetres and 40-class labels), listed last so that the others keep their indices.
//! Scene types come from the BTS test list.
//! Without instance maps, instances are derived from the labels
//! ([`super::instances::derive_instances`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::classes::ClassList;
use super::dataset::check_index;
use super::{
    CropOffset, Dataset, DepthMap, Frame, FrameError, FrameInfo, FrameSource, Intrinsics, LabelMap,
};

/// Metres per unit of the DrSleep depth PNGs.
pub const SAMPLE_DEPTH_SCALE: f32 = 1.0 / 5000.0;

/// Metres per unit of the depth_any_camera depth PNG (`nyu_sample.json`: depth_scale 1000).
pub const MILLIMETRE_DEPTH_SCALE: f32 = 1.0 / 1000.0;

/// Crop of the light-weight-refinenet RGB frames against the full 640x480 frame.
pub const LWRN_CROP: CropOffset = CropOffset { x: 7, y: 6 };

#[derive(Clone, Debug)]
struct Sample {
    nyu_index: u32,
    rgb: PathBuf,
    depth: Option<PathBuf>,
    /// Metres per unit of the depth PNG.
    depth_scale: f32,
    /// Label PNG and how its values encode the 40 classes.
    labels: Option<(PathBuf, LabelEncoding)>,
    crop: CropOffset,
}

#[derive(Clone, Copy, Debug)]
enum LabelEncoding {
    /// 0 = unlabeled, 1..40 = 40-class id (h-0-0 `new_nyu_class40_NNNN.png`).
    Class40,
    /// 40-class id minus 1, 255 = unlabeled (DrSleep masks).
    Class40Minus1,
}

/// The sample folder as a dataset.
/// The BTS file list that names each test frame's scene type, under the samples' root.
const BTS_SCENE_LIST: &str = "cleinc-bts/train_test_inputs/nyudepthv2_test_files_with_gt.txt";

pub struct NyuSamples {
    root: PathBuf,
    samples: Vec<Sample>,
    frames: Vec<FrameInfo>,
}

impl NyuSamples {
    /// Whether `path` looks like the shared NYUv2 sample folder.
    #[must_use]
    pub fn looks_like(path: &Path) -> bool {
        path.join("h-0-0-nyuv2-meta-data").is_dir()
            || path.join("DrSleep-multi-task-refinenet").is_dir()
    }

    pub fn open(root: &Path) -> Result<Self, FrameError> {
        let meta = root.join("h-0-0-nyuv2-meta-data");
        let mtr = root.join("DrSleep-multi-task-refinenet/examples");
        let lwrn = root.join("DrSleep-light-weight-refinenet/examples/imgs/NYU");
        let class40 = |i: u32| {
            meta.join(format!(
                "test_labels_40_selected/new_nyu_class40_{i:04}.png"
            ))
        };
        let mut samples = Vec::new();
        for (i, sub) in [(433_u32, "ExpNYUD_three"), (464, "ExpNYUD_joint")] {
            let rgb = mtr.join(sub).join(format!("{i:06}.png"));
            if !rgb.is_file() {
                continue;
            }
            let labels = if class40(i).is_file() {
                Some((class40(i), LabelEncoding::Class40))
            } else {
                let p = mtr.join(sub).join(format!("segm_gt_{i:06}.png"));
                p.is_file().then_some((p, LabelEncoding::Class40Minus1))
            };
            samples.push(Sample {
                nyu_index: i,
                depth: Some(mtr.join(sub).join(format!("depth_gt_{i:06}.png"))),
                depth_scale: SAMPLE_DEPTH_SCALE,
                rgb,
                labels,
                crop: CropOffset::default(),
            });
        }
        for i in [834_u32, 972, 1096, 1299, 1391] {
            let rgb = lwrn.join(format!("{i:06}.png"));
            if !rgb.is_file() {
                continue;
            }
            // The crops' own masks are palette PNGs; the full-frame 40-class maps of the
            // official test labels hold the same values and are cropped here instead.
            samples.push(Sample {
                nyu_index: i,
                rgb,
                depth: None,
                depth_scale: SAMPLE_DEPTH_SCALE,
                labels: class40(i)
                    .is_file()
                    .then(|| (class40(i), LabelEncoding::Class40)),
                crop: LWRN_CROP,
            });
        }
        // NYU 551 (dining room): the full 640x480 frame as a JPEG, raw depth in millimetres.
        let dac = root.join("yuliangguo-depth_any_camera/demo/input");
        if dac.join("nyu_rgb.jpg").is_file() {
            samples.push(Sample {
                nyu_index: 551,
                rgb: dac.join("nyu_rgb.jpg"),
                depth: Some(dac.join("nyu_depth.png")).filter(|p| p.is_file()),
                depth_scale: MILLIMETRE_DEPTH_SCALE,
                labels: class40(551)
                    .is_file()
                    .then(|| (class40(551), LabelEncoding::Class40)),
                crop: CropOffset::default(),
            });
        }
        if samples.is_empty() {
            return Err(FrameError::format(
                root,
                "no NYUv2 sample frames found (expected DrSleep-multi-task-refinenet/examples/...)",
            ));
        }
        let scene_types = read_bts_scene_types(&root.join(BTS_SCENE_LIST));
        let classes = ClassList::builtin();
        let frames = samples
            .iter()
            .enumerate()
            .map(|(index, s)| FrameInfo {
                index,
                name: format!("nyu-{:04}", s.nyu_index),
                scene_type: scene_types
                    .get(&s.nyu_index)
                    .map(|n| classes.scene_type_of_nyu(n)),
            })
            .collect();
        Ok(Self {
            root: root.to_path_buf(),
            samples,
            frames,
        })
    }

    /// The 1-based NYU index of frame `index`.
    #[must_use]
    pub fn nyu_index(&self, index: usize) -> Option<u32> {
        self.samples.get(index).map(|s| s.nyu_index)
    }
}

/// Scene type names by 1-based NYU index from the BTS test list (lines
/// `<sceneType>/rgb_<i:05d>.jpg ...` with i = NYU index - 1). A missing file gives none.
#[must_use]
pub fn read_bts_scene_types(path: &Path) -> HashMap<u32, String> {
    let mut out = HashMap::new();
    let Ok(text) = std::fs::read_to_string(path) else {
        return out;
    };
    for line in text.lines() {
        let Some(first) = line.split_whitespace().next() else {
            continue;
        };
        let Some((scene, file)) = first.rsplit_once('/') else {
            continue;
        };
        let digits = file.trim_start_matches("rgb_").trim_end_matches(".jpg");
        if let Ok(i) = digits.parse::<u32>() {
            out.insert(i + 1, scene.to_owned());
        }
    }
    out
}

fn decode(path: &Path) -> Result<image::DynamicImage, FrameError> {
    crate::util::output::check_regular(path).map_err(|e| FrameError::io(path, e))?;
    let mut reader = image::ImageReader::open(path)
        .map_err(|e| FrameError::io(path, e))?
        .with_guessed_format()
        .map_err(|e| FrameError::io(path, e))?;
    reader.limits(super::image_limits());
    reader.decode().map_err(|e| FrameError::image(path, e))
}

fn read_labels(
    path: &Path,
    encoding: LabelEncoding,
    size: (u32, u32),
    crop: CropOffset,
) -> Result<LabelMap, FrameError> {
    let img = decode(path)?;
    let image::DynamicImage::ImageLuma8(mut gray) = img else {
        return Err(FrameError::format(
            path,
            "expected an 8-bit grayscale label PNG",
        ));
    };
    if (crop.x, crop.y) != (0, 0)
        && gray.width() >= crop.x + size.0
        && gray.height() >= crop.y + size.1
    {
        gray = image::imageops::crop_imm(&gray, crop.x, crop.y, size.0, size.1).to_image();
    }
    if gray.dimensions() != size {
        return Err(FrameError::SizeMismatch {
            path: path.to_path_buf(),
            what: "labels".into(),
            expected: size,
            found: gray.dimensions(),
        });
    }
    let classes = ClassList::builtin();
    let mut values = Vec::with_capacity(gray.len());
    for &v in gray.as_raw() {
        let nyu40 = match encoding {
            LabelEncoding::Class40 => u16::from(v),
            LabelEncoding::Class40Minus1 => {
                if v == 255 {
                    0
                } else {
                    u16::from(v) + 1
                }
            }
        };
        let working =
            classes
                .working_of_nyu40(nyu40)
                .ok_or_else(|| FrameError::LabelOutOfRange {
                    path: path.to_path_buf(),
                    value: u32::from(nyu40),
                    max: 40,
                })?;
        values.push(working);
    }
    Ok(LabelMap {
        width: size.0,
        height: size.1,
        values,
    })
}

impl Dataset for NyuSamples {
    fn describe(&self) -> String {
        format!("NYUv2 sample frames at {}", self.root.display())
    }

    fn sources(&self) -> Vec<PathBuf> {
        self.samples
            .iter()
            .flat_map(|s| {
                std::iter::once(s.rgb.clone())
                    .chain(s.depth.clone())
                    .chain(s.labels.as_ref().map(|l| l.0.clone()))
            })
            .chain(std::iter::once(self.root.join(BTS_SCENE_LIST)))
            .collect()
    }

    fn frames(&self) -> &[FrameInfo] {
        &self.frames
    }

    fn load(&self, index: usize) -> Result<Frame, FrameError> {
        check_index(&self.root, index, self.samples.len())?;
        let s = &self.samples[index];
        let rgb = decode(&s.rgb)?.into_rgb8();
        let size = rgb.dimensions();
        let depth = match &s.depth {
            Some(path) => {
                let img = decode(path)?;
                let image::DynamicImage::ImageLuma16(raw) = img else {
                    return Err(FrameError::format(path, "expected a 16-bit depth PNG"));
                };
                if raw.dimensions() != size {
                    return Err(FrameError::SizeMismatch {
                        path: path.clone(),
                        what: "depth".into(),
                        expected: size,
                        found: raw.dimensions(),
                    });
                }
                DepthMap {
                    width: size.0,
                    height: size.1,
                    metres: raw
                        .as_raw()
                        .iter()
                        .map(|&v| {
                            if v == 0 {
                                f32::NAN
                            } else {
                                f32::from(v) * s.depth_scale
                            }
                        })
                        .collect(),
                }
            }
            None => DepthMap::missing(size.0, size.1),
        };
        let labels = match &s.labels {
            Some((path, enc)) => Some(read_labels(path, *enc, size, s.crop)?),
            None => None,
        };
        let instances = labels.as_ref().map(super::instances::derive_instances);
        let frame = Frame {
            rgb,
            depth,
            labels,
            instances,
            intrinsics: Intrinsics::NYUV2.cropped(s.crop),
            crop: s.crop,
            scene_type: self.frames[index].scene_type,
            source: FrameSource {
                dataset: self.root.display().to_string(),
                index,
                name: self.frames[index].name.clone(),
            },
        };
        frame.validate(&s.rgb)?;
        Ok(frame)
    }
}
