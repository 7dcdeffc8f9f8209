//! Opening a dataset by what its path holds: a NYUv2 labeled `.mat` (with Silberman et al.'s
//! support labels), the NYUv2 sample folder, a folder of frame folders or one frame folder.

use std::path::Path;

use super::dataset::Dataset;
use super::error::FrameError;

/// Opens a dataset with Silberman et al.'s `support_labels.mat`: `support` names it, or
/// (for a NYUv2 labeled `.mat` without it) a `support_labels.mat` beside the file is used
/// when there is one. Support labels go only with a NYUv2 labeled `.mat`.
pub fn open_dataset_with_support(
    path: &Path,
    support: Option<&Path>,
) -> Result<Box<dyn Dataset>, FrameError> {
    let is_mat = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mat"))
        && path.is_file();
    if !is_mat {
        return match support {
            Some(s) => Err(FrameError::format(
                s,
                format!(
                    "support labels go with a NYUv2 labeled .mat file, and {} is not one",
                    path.display()
                ),
            )),
            None => open_dataset(path),
        };
    }
    let d = super::nyuv2_mat::NyuMatDataset::open(path)?;
    let beside = path.with_file_name("support_labels.mat");
    let d = match support {
        Some(s) => d.with_support_labels(s)?,
        None if beside.is_file() => d.with_support_labels(&beside)?,
        None => d,
    };
    Ok(Box::new(d))
}

/// Opens whatever `path` holds: a NYUv2 labeled `.mat` (v7.3), the NYUv2 sample folder of
/// `../shared/nyuv2`, a folder of frame folders, or a single frame folder.
pub fn open_dataset(path: &Path) -> Result<Box<dyn Dataset>, FrameError> {
    let meta = std::fs::metadata(path).map_err(|e| FrameError::io(path, e))?;
    if meta.is_file() {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mat"))
        {
            return open_dataset_with_support(path, None);
        }
        return Err(FrameError::format(
            path,
            "not a dataset: expected a NYUv2 .mat file or a folder",
        ));
    }
    if super::samples::NyuSamples::looks_like(path) {
        return Ok(Box::new(super::samples::NyuSamples::open(path)?));
    }
    Ok(Box::new(super::folder::FolderDataset::open(path)?))
}
