//! NYUv2 as distributed: `nyu_depth_v2_labeled.mat` (MATLAB v7.3). Variables: `images`
//! 480x640x3xN uint8, `depths` and `rawDepths` 480x640xN single (metres), `labels` 480x640xN
//! uint16 (894 classes, 0 = unlabeled), `instances` 480x640xN uint8, `names` 894x1 cell of
//! char, `sceneTypes` and `scenes` Nx1 cells of char. Each frame is read as one hyperslab of
//! each stack, so loading frame k reads only that frame's chunks.

use std::path::{Path, PathBuf};

use super::classes::ClassList;
use super::dataset::check_index;
use super::matlab::MatError;
use super::matlab::v73::MatFile73;
use super::{
    CropOffset, Dataset, DepthMap, Frame, FrameError, FrameInfo, FrameSource, InstanceMap,
    Intrinsics, LabelMap,
};

/// Which depth stack to load.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DepthSource {
    /// `rawDepths`: the sensor's depth, with holes (NaN). The default.
    #[default]
    Raw,
    /// `depths`: NYU's in-painted depth, no holes.
    Filled,
}

/// The labeled NYUv2 file as a dataset.
pub struct NyuMatDataset {
    path: PathBuf,
    file: MatFile73,
    /// The frame list, built on the first [`Dataset::frames`] call (loading one frame of a
    /// large file never lists them all).
    frames: std::sync::OnceLock<Vec<FrameInfo>>,
    count: usize,
    /// Scene type of each frame (empty where the file has none).
    scene_types: Vec<usize>,
    height: usize,
    width: usize,
    depth_source: DepthSource,
    has_labels: bool,
    has_instances: bool,
    /// Working class of each 894-class id (index = id - 1); `None` where the file's name is
    /// not in the class list.
    label_map: Vec<Option<u16>>,
    /// Silberman et al.'s `support_labels.mat` and its rows per frame, where given.
    support: Option<(PathBuf, Vec<Vec<[i32; 3]>>)>,
}

fn mat_err(e: MatError) -> FrameError {
    match e {
        MatError::Io { path, source } => FrameError::Io { path, source },
        MatError::Format { path, message } => FrameError::Format { path, message },
        MatError::MissingVariable { path, name } => FrameError::Format {
            path,
            message: format!("no variable '{name}'"),
        },
    }
}

/// The most a deflate stream shrinks its data (about 1032:1): declared stacks larger than
/// this times the file's size cannot be in the file.
const MAX_DEFLATE_RATIO: u64 = 1032;

/// Checks the declared frame size and count against the limits and the file's size, before
/// anything is allocated for them: `bytes_per_pixel` is what the stacks counted (`arrays`)
/// hold for each pixel of a frame.
fn check_declared_size(
    path: &Path,
    width: usize,
    height: usize,
    count: usize,
    bytes_per_pixel: u64,
    arrays: &str,
) -> Result<(), FrameError> {
    super::check_frame_size(path, width as u64, height as u64)?;
    if count > super::MAX_FRAMES {
        return Err(FrameError::format(
            path,
            format!(
                "declares {count} frames, more than the {} this program reads",
                super::MAX_FRAMES
            ),
        ));
    }
    let file_len = std::fs::metadata(path)
        .map_err(|e| FrameError::io(path, e))?
        .len();
    let declared = (width as u64)
        .saturating_mul(height as u64)
        .saturating_mul(bytes_per_pixel)
        .saturating_mul(count as u64);
    if declared > file_len.saturating_mul(MAX_DEFLATE_RATIO) {
        return Err(FrameError::format(
            path,
            format!(
                "declares {count} frames of {width}x{height} ({declared} bytes of {arrays}), \
                 more than a {file_len}-byte file can hold"
            ),
        ));
    }
    Ok(())
}

impl NyuMatDataset {
    /// Opens the file and reads its small variables (names, scene types).
    pub fn open(path: &Path) -> Result<Self, FrameError> {
        Self::open_with(path, DepthSource::Raw)
    }

    pub fn open_with(path: &Path, depth_source: DepthSource) -> Result<Self, FrameError> {
        let file = MatFile73::open(path).map_err(mat_err)?;
        let vars = file.variable_names().map_err(mat_err)?;
        if !vars.iter().any(|v| v == "images") {
            return Err(FrameError::format(
                path,
                format!(
                    "not a NYUv2 labeled file: no 'images' variable (it has: {})",
                    vars.join(", ")
                ),
            ));
        }
        let dims = file.dims("images").map_err(mat_err)?;
        let [height, width, 3, count] = dims[..] else {
            return Err(FrameError::format(
                path,
                format!("'images' is {dims:?}, expected H x W x 3 x N"),
            ));
        };
        check_declared_size(path, width, height, count, 3, "images")?;
        let depth_var = match depth_source {
            DepthSource::Raw if vars.iter().any(|v| v == "rawDepths") => "rawDepths",
            _ => "depths",
        };
        let depth_source = if depth_var == "rawDepths" {
            DepthSource::Raw
        } else {
            DepthSource::Filled
        };
        // Every stack counts against the file's size, at the least its elements can take
        // (NYUv2's: depth single, labels 16-bit, instances 8-bit), so that a file of
        // unallocated chunks cannot declare frames it does not hold.
        let mut bytes_per_pixel = 3;
        for (var, bytes) in [(depth_var, 4), ("labels", 2), ("instances", 1)] {
            if vars.iter().any(|v| v == var) {
                bytes_per_pixel += bytes;
                let d = file.dims(var).map_err(mat_err)?;
                if d != [height, width, count] {
                    return Err(FrameError::format(
                        path,
                        format!("'{var}' is {d:?}, expected [{height}, {width}, {count}]"),
                    ));
                }
            } else if var == depth_var {
                return Err(FrameError::format(
                    path,
                    "no 'depths' or 'rawDepths' variable",
                ));
            }
        }
        check_declared_size(
            path,
            width,
            height,
            count,
            bytes_per_pixel,
            "images, depths, labels and instances",
        )?;
        let classes = ClassList::builtin();
        let scene_names = if vars.iter().any(|v| v == "sceneTypes") {
            let v = file.variable("sceneTypes").map_err(mat_err)?;
            v.cell_texts().ok_or_else(|| {
                FrameError::format(path, "'sceneTypes' is not a cell array of char")
            })?
        } else {
            Vec::new()
        };
        if !scene_names.is_empty() && scene_names.len() != count {
            return Err(FrameError::format(
                path,
                format!(
                    "'sceneTypes' has {} entries for {count} frames",
                    scene_names.len()
                ),
            ));
        }
        let has_labels = vars.iter().any(|v| v == "labels");
        let label_map = if has_labels && vars.iter().any(|v| v == "names") {
            let names = file
                .variable("names")
                .map_err(mat_err)?
                .cell_texts()
                .ok_or_else(|| FrameError::format(path, "'names' is not a cell array of char"))?;
            names
                .iter()
                .map(|n| {
                    classes
                        .nyu894
                        .iter()
                        .find(|c| c.name == *n)
                        .and_then(|c| classes.working_of_nyu40(c.nyu40))
                })
                .collect()
        } else {
            Vec::new()
        };
        let scene_types = scene_names
            .iter()
            .map(|s| classes.scene_type_of_nyu(s))
            .collect();
        Ok(Self {
            path: path.to_path_buf(),
            has_instances: vars.iter().any(|v| v == "instances"),
            file,
            frames: std::sync::OnceLock::new(),
            count,
            scene_types,
            height,
            width,
            depth_source,
            has_labels,
            label_map,
            support: None,
        })
    }

    /// Takes each frame's support rows from Silberman et al.'s `support_labels.mat`, whose
    /// cell must have one entry per frame of this file.
    pub fn with_support_labels(mut self, path: &Path) -> Result<Self, FrameError> {
        let rows = super::support::read_support_labels_mat(path)?;
        if rows.len() != self.count {
            return Err(FrameError::format(
                path,
                format!(
                    "supportLabels has {} entries but {} has {} frames: not the support labels \
                     of this file",
                    rows.len(),
                    self.path.display(),
                    self.count
                ),
            ));
        }
        self.support = Some((path.to_path_buf(), rows));
        Ok(self)
    }

    /// The support labels file, where one is attached.
    #[must_use]
    pub fn support_labels_path(&self) -> Option<&Path> {
        self.support.as_ref().map(|(p, _)| p.as_path())
    }

    /// What the listing says of frame `index`.
    fn info(&self, index: usize) -> FrameInfo {
        FrameInfo {
            index,
            name: format!("nyu-{:04}", index + 1),
            scene_type: self.scene_types.get(index).copied(),
        }
    }

    /// Which depth stack frames come from.
    #[must_use]
    pub fn depth_source(&self) -> DepthSource {
        self.depth_source
    }

    /// Column-major H x W (x C) to row-major, channel-interleaved.
    fn to_row_major<T: Copy>(&self, col_major: &[T], channels: usize) -> Vec<T> {
        row_major(col_major, self.height, self.width, channels)
    }

    fn check_len(&self, what: &str, len: usize, channels: usize) -> Result<(), FrameError> {
        if len == self.height * self.width * channels {
            Ok(())
        } else {
            Err(FrameError::format(
                &self.path,
                format!(
                    "'{what}' slice has {len} values, expected {}",
                    self.height * self.width * channels
                ),
            ))
        }
    }
}

impl Dataset for NyuMatDataset {
    fn describe(&self) -> String {
        format!("NYUv2 labeled MAT file {}", self.path.display())
    }

    fn sources(&self) -> Vec<PathBuf> {
        std::iter::once(self.path.clone())
            .chain(self.support.as_ref().map(|(p, _)| p.clone()))
            .collect()
    }

    fn frames(&self) -> &[FrameInfo] {
        self.frames
            .get_or_init(|| (0..self.count).map(|k| self.info(k)).collect())
    }

    fn len(&self) -> usize {
        self.count
    }

    fn load_annotated(
        &self,
        index: usize,
    ) -> Result<(Frame, Option<super::support::FrameAnnotation>), FrameError> {
        let frame = self.load(index)?;
        let Some((_, all)) = &self.support else {
            return Ok((frame, None));
        };
        let rows = all.get(index).cloned().unwrap_or_default();
        if rows.is_empty() {
            return Ok((frame, None));
        }
        // Rows that cannot be right are left out, each with its reason.
        let (Some(l), Some(i)) = (&frame.labels, &frame.instances) else {
            return Err(FrameError::format(
                &self.path,
                format!(
                    "frame {} has support rows but no labels or instances",
                    index + 1
                ),
            ));
        };
        let annotation = super::support::FrameAnnotation {
            support_labels: rows,
            ..Default::default()
        }
        .checked(l, i);
        Ok((frame, Some(annotation)))
    }

    fn load(&self, index: usize) -> Result<Frame, FrameError> {
        check_index(&self.path, index, self.count)?;
        let (w, h) = (self.width as u32, self.height as u32);
        let (rgb, _) = self
            .file
            .read_last_dim_slice::<u8>("images", index)
            .map_err(mat_err)?;
        self.check_len("images", rgb.len(), 3)?;
        let rgb = image::RgbImage::from_raw(w, h, self.to_row_major(&rgb, 3))
            .ok_or_else(|| FrameError::format(&self.path, "image buffer size mismatch"))?;
        let depth_var = match self.depth_source {
            DepthSource::Raw => "rawDepths",
            DepthSource::Filled => "depths",
        };
        let (depth, _) = self
            .file
            .read_last_dim_slice::<f32>(depth_var, index)
            .map_err(mat_err)?;
        self.check_len(depth_var, depth.len(), 1)?;
        let depth = DepthMap {
            width: w,
            height: h,
            metres: self
                .to_row_major(&depth, 1)
                .into_iter()
                .map(|d| {
                    if d.is_finite() && d > 0.0 {
                        d
                    } else {
                        f32::NAN
                    }
                })
                .collect(),
        };
        // The 894-class labels in row-major order, read once for the labels and the regions'
        // numbering.
        let raw_labels = if self.has_labels {
            let (raw, _) = self
                .file
                .read_last_dim_slice::<u16>("labels", index)
                .map_err(mat_err)?;
            self.check_len("labels", raw.len(), 1)?;
            Some(self.to_row_major(&raw, 1))
        } else {
            None
        };
        let labels = if let Some(raw) = &raw_labels {
            let mut values = Vec::with_capacity(raw.len());
            for &v in raw {
                let working = if v == 0 {
                    0
                } else {
                    self.label_map
                        .get(usize::from(v) - 1)
                        .copied()
                        .flatten()
                        .ok_or_else(|| FrameError::LabelOutOfRange {
                            path: self.path.clone(),
                            value: u32::from(v),
                            max: self.label_map.len() as u32,
                        })?
                };
                values.push(working);
            }
            Some(LabelMap {
                width: w,
                height: h,
                values,
            })
        } else {
            None
        };
        let instances = if self.has_instances {
            let (raw, _) = self
                .file
                .read_last_dim_slice::<u8>("instances", index)
                .map_err(mat_err)?;
            self.check_len("instances", raw.len(), 1)?;
            let unlabelled;
            let labels_raw = if let Some(l) = &raw_labels {
                l
            } else {
                unlabelled = vec![0; raw.len()];
                &unlabelled
            };
            let values = region_numbering(labels_raw, &self.to_row_major(&raw, 1))
                .map_err(|m| FrameError::format(&self.path, format!("frame {}: {m}", index + 1)))?;
            Some(InstanceMap {
                map: LabelMap {
                    width: w,
                    height: h,
                    values,
                },
                derived: false,
            })
        } else {
            labels.as_ref().map(super::instances::derive_instances)
        };
        let frame = Frame {
            rgb,
            depth,
            labels,
            instances,
            intrinsics: Intrinsics::NYUV2,
            crop: CropOffset::default(),
            scene_type: self.info(index).scene_type,
            source: FrameSource {
                dataset: self.path.display().to_string(),
                index,
                name: self.info(index).name,
            },
        };
        frame.validate(&self.path)?;
        Ok(frame)
    }
}

/// MATLAB's column-major `h x w x channels` values (one frame's slice, `h * w * channels` of
/// them) in row-major order with the channels interleaved. By tiles of rows and columns, each
/// pixel's channels written together, so that the reads down the columns stay in cache while
/// the writes go along the rows.
fn row_major<T: Copy>(col_major: &[T], h: usize, w: usize, channels: usize) -> Vec<T> {
    const TILE: usize = 32;
    let plane_len = h * w;
    let (Some(&first), true) = (col_major.first(), col_major.len() >= plane_len * channels) else {
        return Vec::new();
    };
    let mut out = vec![first; plane_len * channels];
    for r0 in (0..h).step_by(TILE) {
        for c0 in (0..w).step_by(TILE) {
            let c1 = (c0 + TILE).min(w);
            for r in r0..(r0 + TILE).min(h) {
                let row = &mut out[(r * w + c0) * channels..(r * w + c1) * channels];
                for (c, pixel) in (c0..c1).zip(row.chunks_exact_mut(channels)) {
                    for (ch, v) in pixel.iter_mut().enumerate() {
                        *v = col_major[plane_len * ch + h * c + r];
                    }
                }
            }
        }
    }
    out
}

/// The region id of every pixel as Silberman et al.'s toolbox numbers a frame's regions
/// (`get_regions_from_labels` through `get_instance_masks`): the distinct `(label, instance)`
/// pairs of the frame's 894-class labels and per-class instance ids, without the pair `(0, 0)`,
/// sorted ascending (label first, then instance); region k (1-based) is the k-th pair. The
/// rows of `support_labels.mat` name regions by this number.
pub fn region_numbering(labels: &[u16], instances: &[u8]) -> Result<Vec<u16>, String> {
    let key = |l: u16, i: u8| (u32::from(l) << 8) | u32::from(i);
    // Neighbouring pixels mostly share a pair: look a pair up only when it changes.
    let mut pairs = std::collections::BTreeSet::new();
    let mut last = None;
    for (&l, &i) in labels.iter().zip(instances) {
        let k = key(l, i);
        if last != Some(k) {
            pairs.insert(k);
            last = Some(k);
        }
    }
    pairs.remove(&0);
    if pairs.len() > usize::from(u16::MAX) {
        return Err(format!(
            "{} (label, instance) pairs, at most {} are supported",
            pairs.len(),
            u16::MAX
        ));
    }
    // Ascending keys are the pairs in ascending order (label first, then instance).
    let id_of: std::collections::BTreeMap<u32, u16> = pairs.into_iter().zip(1_u16..).collect();
    let mut last = (u32::MAX, 0_u16);
    Ok(labels
        .iter()
        .zip(instances)
        .map(|(&l, &i)| {
            let k = key(l, i);
            if k != last.0 {
                last = (k, id_of.get(&k).copied().unwrap_or(0));
            }
            last.1
        })
        .collect())
}

#[cfg(test)]
mod tests {
    #[test]
    fn tiles_transpose_as_the_plain_loop() {
        for (h, w, channels) in [(1, 1, 1), (3, 70, 3), (33, 31, 1), (64, 65, 3), (97, 5, 2)] {
            let col: Vec<u32> = (0..(h * w * channels) as u32).collect();
            let mut plain = Vec::new();
            for r in 0..h {
                for c in 0..w {
                    for ch in 0..channels {
                        plain.push(col[r + h * c + h * w * ch]);
                    }
                }
            }
            assert_eq!(row_major(&col, h, w, channels), plain, "{h}x{w}x{channels}");
        }
        assert!(row_major::<u8>(&[], 4, 4, 1).is_empty());
        assert!(
            row_major(&[1_u8, 2, 3], 2, 2, 1).is_empty(),
            "too few values"
        );
    }

    use super::{region_numbering, row_major};

    #[test]
    fn regions_are_numbered_as_sorted_label_instance_pairs() {
        // Row-major pixels: (label, instance). First appearance order would give
        // (5,2)=1, (3,1)=2, (5,1)=3, (0,4)=4; the toolbox's order is sorted pairs.
        let labels = [5, 3, 0, 5, 0, 3, 7];
        let instances = [2, 1, 0, 1, 4, 1, 0];
        let ids = region_numbering(&labels, &instances).unwrap_or_default();
        // Sorted pairs without (0,0): (0,4)=1, (3,1)=2, (5,1)=3, (5,2)=4, (7,0)=5.
        assert_eq!(ids, vec![4, 2, 0, 3, 1, 2, 5]);
    }
}
