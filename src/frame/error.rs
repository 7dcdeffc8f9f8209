use std::path::{Path, PathBuf};

/// Everything that can go wrong while reading or writing frames. Each variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a readable image: {source}")]
    Image {
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },
    #[error("{path}: invalid JSON: {source}")]
    Json {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error("{path}: {what} is {}x{} but the RGB image is {}x{}", found.0, found.1, expected.0, expected.1)]
    SizeMismatch {
        path: PathBuf,
        what: String,
        expected: (u32, u32),
        found: (u32, u32),
    },
    #[error("{path}: frame index {index} is out of range (the dataset has {len} frames)")]
    IndexOutOfRange {
        path: PathBuf,
        index: usize,
        len: usize,
    },
    #[error("{path}: label value {value} is outside the class list (1..={max}, 0 = unlabeled)")]
    LabelOutOfRange { path: PathBuf, value: u32, max: u32 },
}

impl FrameError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn format(path: &Path, message: impl Into<String>) -> Self {
        Self::Format {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    pub(crate) fn image(path: &Path, source: image::ImageError) -> Self {
        Self::Image {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn json(path: &Path, source: serde_json::Error) -> Self {
        Self::Json {
            path: path.to_path_buf(),
            source,
        }
    }
}
