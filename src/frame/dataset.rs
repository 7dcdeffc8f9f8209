//! A dataset lists frames and loads one on demand, never the whole set.

use std::path::Path;

use super::{Frame, FrameError};

/// What a dataset knows of a frame without loading its pixels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameInfo {
    /// 0-based position in the dataset.
    pub index: usize,
    /// The frame's name, such as `nyu-0433` or a folder name.
    pub name: String,
    /// Index into the class list's scene types, if known.
    pub scene_type: Option<usize>,
}

/// A source of frames.
pub trait Dataset: Send + Sync {
    /// A short description: the kind and the path.
    fn describe(&self) -> String;

    /// The frames, in order.
    fn frames(&self) -> &[FrameInfo];

    /// Loads frame `index` (0-based position).
    fn load(&self, index: usize) -> Result<Frame, FrameError>;

    /// Loads frame `index` with its support annotation, where the dataset has one.
    fn load_annotated(
        &self,
        index: usize,
    ) -> Result<(Frame, Option<super::support::FrameAnnotation>), FrameError> {
        Ok((self.load(index)?, None))
    }

    /// The files the dataset reads its frames from (outputs onto them are refused).
    fn sources(&self) -> Vec<std::path::PathBuf> {
        Vec::new()
    }

    /// Number of frames.
    fn len(&self) -> usize {
        self.frames().len()
    }

    fn is_empty(&self) -> bool {
        self.frames().is_empty()
    }
}

/// A fingerprint of a dataset's frames as they are now: its description, its frame names
/// and each source file's path, size and modification time (FNV-1a, hex). Results cached
/// for one dataset are not taken for another, nor for frames edited since (a file
/// rewritten gets a new time). Generated rooms, which have no files, are named by their
/// seed, count and style, and by the program's version (the generator's code).
#[must_use]
pub fn fingerprint(d: &dyn Dataset) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes.iter().chain(&[0xff]) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    eat(env!("CARGO_PKG_VERSION").as_bytes());
    let sources = d.sources();
    // The description names the path as typed (`./x` or `x`): only a dataset without files
    // (generated rooms) is known by it; the others by their files, canonical.
    if sources.is_empty() {
        eat(d.describe().as_bytes());
    }
    for f in d.frames() {
        eat(f.name.as_bytes());
    }
    for p in sources {
        let p = std::fs::canonicalize(&p).unwrap_or(p);
        eat(p.to_string_lossy().as_bytes());
        let meta = std::fs::metadata(&p).ok();
        eat(&meta
            .as_ref()
            .map_or(0, std::fs::Metadata::len)
            .to_le_bytes());
        let modified = meta
            .and_then(|m| m.modified().ok())
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .map_or(0, |t| t.as_nanos());
        eat(&modified.to_le_bytes());
    }
    format!("{h:016x}")
}

pub(crate) fn check_index(path: &Path, index: usize, len: usize) -> Result<(), FrameError> {
    if index < len {
        Ok(())
    } else {
        Err(FrameError::IndexOutOfRange {
            path: path.to_path_buf(),
            index,
            len,
        })
    }
}
