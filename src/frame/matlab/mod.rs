//! MATLAB `.mat` files: v5 (through `matrw`) and v7.3 = HDF5 (through `hdf5-reader`), decoded
//! into one small value model. Large numeric stacks of v7.3 files are read slice by slice with
//! [`v73::MatFile73::read_slice`], never whole.

pub mod v5;
pub mod v73;

use std::path::Path;

/// A decoded MATLAB value. Numbers are kept as f64 in MATLAB's column-major order.
#[derive(Clone, Debug, PartialEq)]
pub enum MatValue {
    /// A numeric or logical array; `class` is MATLAB's class name (`double`, `uint8`, `logical`...).
    Numeric {
        class: String,
        dims: Vec<usize>,
        values: Vec<f64>,
    },
    /// A char array; rows of a multi-row array are joined with newlines.
    Char { dims: Vec<usize>, text: String },
    /// A cell array, elements in column-major order.
    Cell {
        dims: Vec<usize>,
        items: Vec<MatValue>,
    },
    /// A struct array: `elements[k]` holds the values of `fields` for element k (column-major).
    Struct {
        dims: Vec<usize>,
        fields: Vec<String>,
        elements: Vec<Vec<MatValue>>,
    },
    /// An empty value of the given class.
    Empty { class: String },
}

/// Which kind of MAT file a path holds, from its header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MatVersion {
    V5,
    V73,
}

impl MatValue {
    /// MATLAB's size of the value.
    #[must_use]
    pub fn dims(&self) -> Vec<usize> {
        match self {
            MatValue::Numeric { dims, .. }
            | MatValue::Char { dims, .. }
            | MatValue::Cell { dims, .. }
            | MatValue::Struct { dims, .. } => dims.clone(),
            MatValue::Empty { .. } => vec![0, 0],
        }
    }

    /// MATLAB's class name of the value.
    #[must_use]
    pub fn class(&self) -> &str {
        match self {
            MatValue::Numeric { class, .. } | MatValue::Empty { class } => class,
            MatValue::Char { .. } => "char",
            MatValue::Cell { .. } => "cell",
            MatValue::Struct { .. } => "struct",
        }
    }

    /// The numbers of a numeric array (column-major), or `None` for other classes.
    #[must_use]
    pub fn numbers(&self) -> Option<&[f64]> {
        match self {
            MatValue::Numeric { values, .. } => Some(values),
            MatValue::Empty { .. } => Some(&[]),
            _ => None,
        }
    }

    /// The text of a char array.
    #[must_use]
    pub fn text(&self) -> Option<&str> {
        match self {
            MatValue::Char { text, .. } => Some(text),
            MatValue::Empty { class } if class == "char" => Some(""),
            _ => None,
        }
    }

    /// The elements of a cell array.
    #[must_use]
    pub fn items(&self) -> Option<&[MatValue]> {
        match self {
            MatValue::Cell { items, .. } => Some(items),
            _ => None,
        }
    }

    /// Each element of a cell array of char, as text.
    #[must_use]
    pub fn cell_texts(&self) -> Option<Vec<String>> {
        self.items()?
            .iter()
            .map(|item| item.text().map(str::to_owned))
            .collect()
    }

    /// Field `name` of struct element `k`.
    #[must_use]
    pub fn field(&self, k: usize, name: &str) -> Option<&MatValue> {
        match self {
            MatValue::Struct {
                fields, elements, ..
            } => {
                let f = fields.iter().position(|x| x == name)?;
                elements.get(k)?.get(f)
            }
            _ => None,
        }
    }

    /// Number of elements of a struct array (1 for a scalar struct), cell or numeric array.
    #[must_use]
    pub fn len(&self) -> usize {
        match self {
            MatValue::Numeric { values, .. } => values.len(),
            MatValue::Char { text, .. } => text.chars().count(),
            MatValue::Cell { items, .. } => items.len(),
            MatValue::Struct { elements, .. } => elements.len(),
            MatValue::Empty { .. } => 0,
        }
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Errors from MAT files; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum MatError {
    #[error("{path}: {source}")]
    Io {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Format {
        path: std::path::PathBuf,
        message: String,
    },
    #[error("{path}: no variable '{name}'")]
    MissingVariable {
        path: std::path::PathBuf,
        name: String,
    },
}

impl MatError {
    pub(crate) fn format(path: &Path, message: impl Into<String>) -> Self {
        Self::Format {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// Reads the 128-byte header and tells the version. v7.3 files say `MATLAB 7.3` in their text
/// and carry an HDF5 superblock at byte 512.
pub fn detect_version(path: &Path) -> Result<MatVersion, MatError> {
    use std::io::Read;
    crate::util::output::check_regular(path).map_err(|source| MatError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut file = std::fs::File::open(path).map_err(|source| MatError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut head = vec![0_u8; 520];
    let mut filled = 0;
    while filled < head.len() {
        match file.read(&mut head[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(source) => {
                return Err(MatError::Io {
                    path: path.to_path_buf(),
                    source,
                });
            }
        }
    }
    head.truncate(filled);
    if head.starts_with(b"\x89HDF\r\n\x1a\n") || head.get(512..520) == Some(b"\x89HDF\r\n\x1a\n") {
        return Ok(MatVersion::V73);
    }
    if head.len() >= 128 && head.starts_with(b"MATLAB") {
        return Ok(MatVersion::V5);
    }
    Err(MatError::format(
        path,
        "not a MAT file (no MATLAB header and no HDF5 signature)",
    ))
}

/// Reads every variable of a small MAT file of either version.
pub fn read_all(path: &Path) -> Result<Vec<(String, MatValue)>, MatError> {
    match detect_version(path)? {
        MatVersion::V5 => v5::read_file(path),
        MatVersion::V73 => v73::MatFile73::open(path)?.read_all(),
    }
}

/// Reads one variable of a MAT file of either version.
pub fn read_variable(path: &Path, name: &str) -> Result<MatValue, MatError> {
    match detect_version(path)? {
        MatVersion::V5 => v5::read_file(path)?
            .into_iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v)
            .ok_or_else(|| MatError::MissingVariable {
                path: path.to_path_buf(),
                name: name.to_owned(),
            }),
        MatVersion::V73 => v73::MatFile73::open(path)?.variable(name),
    }
}
