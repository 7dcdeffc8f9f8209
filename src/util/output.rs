//! Every output goes through here: written atomically (a temporary file beside the target,
//! then rename, by [`super::write_atomic`]), images encoded to memory first so that a wrong
//! format or a failed encoder never touches the target, and never onto a file the command
//! read. Inputs are read only from regular files, so a FIFO or a device cannot hang a run.

use std::path::{Path, PathBuf};

/// What can go wrong writing an output or opening an input. Each variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("writing {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error("{path}: is an input of this command ({input}); refusing to overwrite it")]
    IsInput { path: PathBuf, input: PathBuf },
    #[error("{first} and {second} both name {path}; give each output a path of its own")]
    SameOutput {
        path: PathBuf,
        first: String,
        second: String,
    },
}

/// The image formats outputs are written in, chosen by the file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageKind {
    Png,
    Jpeg,
}

impl ImageKind {
    /// The format `path`'s extension names (`.png`, `.jpg`, `.jpeg`), or an error naming it.
    pub fn of(path: &Path) -> Result<Self, OutputError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("png") => Ok(Self::Png),
            Some("jpg" | "jpeg") => Ok(Self::Jpeg),
            _ => Err(OutputError::Format {
                path: path.to_path_buf(),
                message: "an image output must end in .png, .jpg or .jpeg".into(),
            }),
        }
    }
}

/// Encodes `img` in memory in the format of `path`'s extension (JPEG drops the alpha
/// channel) and writes it atomically: the old file stays whole when anything fails.
pub fn write_image(path: &Path, img: &image::DynamicImage) -> Result<(), OutputError> {
    let kind = ImageKind::of(path)?;
    let mut bytes = Vec::new();
    let encoded = match kind {
        ImageKind::Png => img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        ),
        ImageKind::Jpeg => image::DynamicImage::ImageRgb8(img.to_rgb8()).write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Jpeg,
        ),
    };
    encoded.map_err(|e| OutputError::Format {
        path: path.to_path_buf(),
        message: format!("could not encode the image: {e}"),
    })?;
    write_bytes(path, &bytes)
}

/// Writes `bytes` to `path` atomically (creating its folder), the error naming the file.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let io = |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        super::create_dir_below(dir).map_err(io)?;
    }
    super::write_atomic(path, bytes).map_err(io)
}

/// The canonical form of a path that may not exist yet: its folder canonical, then its name.
fn canonical(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = std::fs::canonicalize(path) {
        return Some(p);
    }
    let name = path.file_name()?;
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    let dir = std::fs::canonicalize(dir.unwrap_or_else(|| Path::new("."))).ok()?;
    Some(dir.join(name))
}

/// An error when two of a command's outputs (named by their options, `--out`, `--dot`) are
/// the same file or folder, so that one would silently replace the other.
pub fn distinct_outputs<'a>(
    outputs: impl IntoIterator<Item = (&'a str, &'a Path)>,
) -> Result<(), OutputError> {
    let mut seen: Vec<(&str, PathBuf)> = Vec::new();
    for (flag, path) in outputs {
        let c = canonical(path).unwrap_or_else(|| path.to_path_buf());
        if let Some((first, _)) = seen.iter().find(|(_, q)| *q == c) {
            return Err(OutputError::SameOutput {
                path: path.to_path_buf(),
                first: (*first).to_owned(),
                second: flag.to_owned(),
            });
        }
        seen.push((flag, c));
    }
    Ok(())
}

/// The files a command reads; an output onto any of them is refused (compared by canonical
/// path, so `./a/../a/x` and links to it count too, and on Unix by device and inode, so a
/// hard link to an input counts as well).
#[derive(Clone, Debug, Default)]
pub struct Inputs {
    files: Vec<PathBuf>,
    ids: Vec<((u64, u64), PathBuf)>,
}

/// The most files a folder given as an input adds (a folder such as `/` is not walked whole).
const MAX_INPUT_FILES: usize = 200_000;

/// The device and inode of an existing file (Unix), the same for every name it has.
fn file_id(path: &Path) -> Option<(u64, u64)> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        None
    }
}

impl Inputs {
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds input files (or folders: then every regular file in them, one level deep).
    pub fn add<P: AsRef<Path>>(&mut self, paths: impl IntoIterator<Item = P>) {
        for p in paths {
            self.add_tree(p.as_ref(), 1);
        }
    }

    /// Adds the file `path`, or every regular file in the folder `path` down to `depth`
    /// levels (links to files followed, links to folders not walked).
    pub fn add_tree(&mut self, path: &Path, depth: usize) {
        if path.is_dir() {
            if depth == 0 || self.files.len() >= MAX_INPUT_FILES {
                return;
            }
            let Ok(rd) = std::fs::read_dir(path) else {
                return;
            };
            for e in rd.filter_map(Result::ok) {
                let Ok(kind) = e.file_type() else {
                    continue;
                };
                if kind.is_dir() {
                    self.add_tree(&e.path(), depth - 1);
                } else if e.path().is_file() {
                    self.add_file(&e.path());
                }
            }
        } else {
            self.add_file(path);
        }
    }

    fn add_file(&mut self, path: &Path) {
        if let Ok(c) = std::fs::canonicalize(path) {
            if let Some(id) = file_id(&c) {
                self.ids.push((id, c.clone()));
            }
            self.files.push(c);
        }
    }

    /// Adds the files a dataset opened from `path` reads (`sources`: its
    /// `Dataset::sources`).
    pub fn add_dataset(&mut self, path: &Path, sources: Vec<PathBuf>) {
        if path.is_file() {
            self.add([path]);
        }
        self.add(sources);
    }

    /// An error when `out` is one of the inputs.
    pub fn check(&self, out: &Path) -> Result<(), OutputError> {
        let Some(c) = canonical(out) else {
            return Ok(());
        };
        let same_file = file_id(&c).and_then(|id| {
            self.ids
                .iter()
                .find(|(other, _)| *other == id)
                .map(|(_, p)| p)
        });
        match self.files.iter().find(|f| **f == c).or(same_file) {
            Some(input) => Err(OutputError::IsInput {
                path: out.to_path_buf(),
                input: input.clone(),
            }),
            None => Ok(()),
        }
    }

    /// [`Inputs::check`] of every path.
    pub fn check_all<'a>(
        &self,
        outs: impl IntoIterator<Item = &'a Path>,
    ) -> Result<(), OutputError> {
        outs.into_iter().try_for_each(|p| self.check(p))
    }

    /// [`write_bytes`] after [`Inputs::check`].
    pub fn write(&self, path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
        self.check(path)?;
        write_bytes(path, bytes)
    }

    /// [`write_image`] after [`Inputs::check`].
    pub fn write_image(&self, path: &Path, img: &image::DynamicImage) -> Result<(), OutputError> {
        self.check(path)?;
        write_image(path, img)
    }
}

/// An error unless `path` is a regular file (or a link to one): a FIFO, socket or device
/// where a file is expected would block or never end.
pub fn check_regular(path: &Path) -> std::io::Result<()> {
    let meta = std::fs::metadata(path)?;
    if meta.is_file() {
        Ok(())
    } else if meta.is_dir() {
        Err(std::io::Error::other("is a folder, expected a file"))
    } else {
        Err(std::io::Error::other(
            "is not a regular file (a pipe, socket or device); refusing to read it",
        ))
    }
}

/// Reads a regular file whole (see [`check_regular`]).
pub fn read_regular(path: &Path) -> std::io::Result<Vec<u8>> {
    check_regular(path)?;
    std::fs::read(path)
}

/// Reads a regular file whole as UTF-8 text (see [`check_regular`]).
pub fn read_regular_string(path: &Path) -> std::io::Result<String> {
    check_regular(path)?;
    std::fs::read_to_string(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wrong_image_format_leaves_the_target_alone() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let p = dir.path().join("out.tiff");
        std::fs::write(&p, b"old").unwrap_or_else(|e| panic!("{e}"));
        let img = image::DynamicImage::new_rgba8(4, 4);
        assert!(write_image(&p, &img).is_err());
        assert_eq!(std::fs::read(&p).unwrap_or_default(), b"old");
    }

    #[test]
    fn rgba_images_are_written_as_jpeg() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let p = dir.path().join("out.jpg");
        std::fs::write(&p, b"old").unwrap_or_else(|e| panic!("{e}"));
        write_image(&p, &image::DynamicImage::new_rgba8(8, 8)).unwrap_or_else(|e| panic!("{e}"));
        let back = image::open(&p).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((back.width(), back.height()), (8, 8));
    }

    #[test]
    fn outputs_onto_inputs_are_refused() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let input = dir.path().join("in.json");
        std::fs::write(&input, b"{}").unwrap_or_else(|e| panic!("{e}"));
        let mut inputs = Inputs::new();
        inputs.add([dir.path()]);
        let roundabout = dir.path().join(".").join("in.json");
        assert!(matches!(
            inputs.write(&roundabout, b"x"),
            Err(OutputError::IsInput { .. })
        ));
        assert_eq!(std::fs::read(&input).unwrap_or_default(), b"{}");
        assert!(inputs.write(&dir.path().join("new.json"), b"x").is_ok());
    }

    #[test]
    fn two_outputs_of_one_path_are_refused() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let a = dir.path().join("g.json");
        let same = dir.path().join(".").join("g.json");
        let b = dir.path().join("g.dot");
        assert!(distinct_outputs([("--out", a.as_path()), ("--dot", b.as_path())]).is_ok());
        let e = distinct_outputs([("--out", a.as_path()), ("--csv", same.as_path())]);
        assert!(
            matches!(&e, Err(OutputError::SameOutput { first, second, .. }) if first == "--out" && second == "--csv"),
            "{e:?}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn fifos_are_refused() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let p = dir.path().join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&p).status();
        if !made.is_ok_and(|s| s.success()) {
            eprintln!("skipped: mkfifo is not available");
            return;
        }
        assert!(read_regular(&p).is_err());
    }
}
