//! MATLAB v7.3 MAT files, which are HDF5 files behind a 512-byte MATLAB header.
//!
//! MATLAB's layout: each variable is a dataset (or a group, for structs) of the root group with
//! a `MATLAB_class` attribute; HDF5 stores MATLAB's dimensions reversed, so a row-major walk of
//! the HDF5 data is MATLAB's column-major order; char arrays are uint16 code units; cell arrays
//! are datasets of object references into the `#refs#` group; empty values carry a
//! `MATLAB_empty` attribute and store their size as data.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use hdf5_reader::{Datatype, H5Type, Hdf5File, SliceInfo, SliceInfoElem};

use super::{MatError, MatValue};

/// An open v7.3 MAT file. Reads only what is asked for.
pub struct MatFile73 {
    path: PathBuf,
    file: Hdf5File,
    /// `#refs#` members by object address, built on the first cell read.
    refs: std::sync::OnceLock<HashMap<u64, String>>,
}

impl std::fmt::Debug for MatFile73 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MatFile73")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

/// Nested cells deeper than this are reported as corrupt (a reference loop in a bad file).
const MAX_DEPTH: usize = 16;

impl MatFile73 {
    pub fn open(path: &Path) -> Result<Self, MatError> {
        crate::util::output::check_regular(path).map_err(|source| MatError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file = Hdf5File::open(path).map_err(|e| {
            MatError::format(path, format!("not a readable MATLAB v7.3 (HDF5) file: {e}"))
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            file,
            refs: std::sync::OnceLock::new(),
        })
    }

    /// Opens a v7.3 file held in memory; `path` only names it in errors.
    pub fn from_bytes(path: &Path, bytes: Vec<u8>) -> Result<Self, MatError> {
        let file = Hdf5File::from_vec(bytes).map_err(|e| {
            MatError::format(path, format!("not a readable MATLAB v7.3 (HDF5) file: {e}"))
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            file,
            refs: std::sync::OnceLock::new(),
        })
    }

    fn err(&self, message: impl Into<String>) -> MatError {
        MatError::format(&self.path, message)
    }

    fn h5err(&self, what: &str, e: &hdf5_reader::error::Error) -> MatError {
        self.err(format!("{what}: {e}"))
    }

    /// Names of the file's variables (root members, without MATLAB's own `#refs#` and
    /// `#subsystem#`), sorted.
    pub fn variable_names(&self) -> Result<Vec<String>, MatError> {
        let root = self
            .file
            .root_group()
            .map_err(|e| self.h5err("root group", &e))?;
        let (groups, datasets) = root
            .member_names()
            .map_err(|e| self.h5err("listing variables", &e))?;
        let mut names: Vec<String> = groups
            .into_iter()
            .chain(datasets)
            .filter(|n| !n.starts_with('#'))
            .collect();
        names.sort();
        Ok(names)
    }

    /// Reads every variable (for small files).
    pub fn read_all(&self) -> Result<Vec<(String, MatValue)>, MatError> {
        self.variable_names()?
            .into_iter()
            .map(|n| self.variable(&n).map(|v| (n, v)))
            .collect()
    }

    /// MATLAB's size of a numeric variable, without reading its data.
    pub fn dims(&self, name: &str) -> Result<Vec<usize>, MatError> {
        let ds = self.dataset(name)?;
        Ok(ds.shape().iter().rev().map(|&d| d as usize).collect())
    }

    fn dataset(&self, name: &str) -> Result<hdf5_reader::Dataset, MatError> {
        self.file
            .dataset(name)
            .map_err(|_| MatError::MissingVariable {
                path: self.path.clone(),
                name: name.to_owned(),
            })
    }

    /// Reads one variable: a root member's name, or a path such as `data/arr_char`.
    pub fn variable(&self, name: &str) -> Result<MatValue, MatError> {
        if let Ok(ds) = self.file.dataset(name) {
            return self.decode_dataset(&ds, name, 0);
        }
        if let Ok(group) = self.file.group(name) {
            return self.decode_group(&group, name, 0);
        }
        Err(MatError::MissingVariable {
            path: self.path.clone(),
            name: name.to_owned(),
        })
    }

    /// Reads the slice at `index` of the last MATLAB dimension of a numeric variable (one frame
    /// of an `H x W x ... x N` stack), reading only the chunks that hold it. Returns the values
    /// in MATLAB's column-major order of the remaining dimensions, and those dimensions.
    pub fn read_last_dim_slice<T: H5Type>(
        &self,
        name: &str,
        index: usize,
    ) -> Result<(Vec<T>, Vec<usize>), MatError> {
        let ds = self.dataset(name)?;
        let shape = ds.shape().to_vec();
        let Some(&count) = shape.first() else {
            return Err(self.err(format!("'{name}' is a scalar, not a stack")));
        };
        if index as u64 >= count {
            return Err(self.err(format!(
                "'{name}' has {count} slices; index {index} is out of range"
            )));
        }
        let mut selections = vec![SliceInfoElem::Index(index as u64)];
        selections.extend(shape[1..].iter().map(|&d| SliceInfoElem::Slice {
            start: 0,
            end: d,
            step: 1,
        }));
        let array = ds
            .read_slice::<T>(&SliceInfo { selections })
            .map_err(|e| self.h5err(&format!("reading '{name}' slice {index}"), &e))?;
        let dims: Vec<usize> = shape[1..].iter().rev().map(|&d| d as usize).collect();
        let (values, _) = array.into_raw_vec_and_offset();
        Ok((values, dims))
    }

    fn matlab_class(attrs: &[hdf5_reader::Attribute]) -> Option<String> {
        attrs
            .iter()
            .find(|a| a.name == "MATLAB_class")
            .and_then(|a| a.read_string().ok())
    }

    fn ref_names(&self) -> Result<&HashMap<u64, String>, MatError> {
        if let Some(map) = self.refs.get() {
            return Ok(map);
        }
        let mut map = HashMap::new();
        if let Ok(group) = self.file.group("#refs#") {
            let (groups, datasets) = group
                .members()
                .map_err(|e| self.h5err("listing #refs#", &e))?;
            for g in groups {
                map.insert(g.address(), format!("#refs#/{}", g.name()));
            }
            for d in datasets {
                map.insert(d.address(), format!("#refs#/{}", d.name()));
            }
        }
        Ok(self.refs.get_or_init(|| map))
    }

    fn decode_group(
        &self,
        group: &hdf5_reader::group::Group,
        name: &str,
        depth: usize,
    ) -> Result<MatValue, MatError> {
        let (groups, datasets) = group
            .member_names()
            .map_err(|e| self.h5err(&format!("listing struct '{name}'"), &e))?;
        let mut fields: Vec<String> = groups.into_iter().chain(datasets).collect();
        fields.sort();
        let mut values = Vec::with_capacity(fields.len());
        for f in &fields {
            let path = format!("{name}/{f}");
            values.push(self.decode_path(&path, depth + 1)?);
        }
        Ok(MatValue::Struct {
            dims: vec![1, 1],
            fields,
            elements: vec![values],
        })
    }

    fn decode_path(&self, path: &str, depth: usize) -> Result<MatValue, MatError> {
        if depth > MAX_DEPTH {
            return Err(self.err(format!("'{path}' nests deeper than {MAX_DEPTH} levels")));
        }
        if let Ok(ds) = self.file.dataset(path) {
            return self.decode_dataset(&ds, path, depth);
        }
        if let Ok(group) = self.file.group(path) {
            return self.decode_group(&group, path, depth);
        }
        Err(self.err(format!("dangling reference to '{path}'")))
    }

    fn decode_dataset(
        &self,
        ds: &hdf5_reader::Dataset,
        name: &str,
        depth: usize,
    ) -> Result<MatValue, MatError> {
        let attrs = ds.attributes();
        let class = Self::matlab_class(&attrs).unwrap_or_else(|| "double".to_owned());
        let dims: Vec<usize> = ds.shape().iter().rev().map(|&d| d as usize).collect();
        if attrs.iter().any(|a| a.name == "MATLAB_empty") {
            return Ok(MatValue::Empty { class });
        }
        let n: usize = dims.iter().product();
        if n > 16 * 1024 * 1024 {
            return Err(self.err(format!(
                "'{name}' has {n} elements; read it slice by slice instead"
            )));
        }
        match class.as_str() {
            "cell" => {
                let raw = ds
                    .read_raw_bytes()
                    .map_err(|e| self.h5err(&format!("reading cell '{name}'"), &e))?;
                let offset_size = self.file.superblock().offset_size;
                let addresses = hdf5_reader::reference::read_object_references(&raw, offset_size)
                    .map_err(|e| self.h5err(&format!("references of '{name}'"), &e))?;
                let refs = self.ref_names()?;
                let mut items = Vec::with_capacity(addresses.len());
                for addr in addresses {
                    let target = refs.get(&addr).ok_or_else(|| {
                        self.err(format!(
                            "cell '{name}' refers to an object at {addr:#x} outside #refs#"
                        ))
                    })?;
                    items.push(self.decode_path(target, depth + 1)?);
                }
                Ok(MatValue::Cell { dims, items })
            }
            "char" => {
                let units: Vec<u16> = self.read_numbers::<u16>(ds, name)?;
                let text = String::from_utf16_lossy(&units);
                let chars: Vec<char> = text.chars().collect();
                Ok(MatValue::Char {
                    text: super::v5::chars_to_text(&dims, &chars),
                    dims,
                })
            }
            _ => {
                let values = self.read_as_f64(ds, name)?;
                Ok(MatValue::Numeric {
                    class,
                    dims,
                    values,
                })
            }
        }
    }

    fn read_numbers<T: H5Type>(
        &self,
        ds: &hdf5_reader::Dataset,
        name: &str,
    ) -> Result<Vec<T>, MatError> {
        let array = ds
            .read_array::<T>()
            .map_err(|e| self.h5err(&format!("reading '{name}'"), &e))?;
        Ok(array.into_raw_vec_and_offset().0)
    }

    fn read_as_f64(&self, ds: &hdf5_reader::Dataset, name: &str) -> Result<Vec<f64>, MatError> {
        fn cast<T: Copy + Into<f64>>(v: Vec<T>) -> Vec<f64> {
            v.into_iter().map(Into::into).collect()
        }
        match ds.dtype() {
            Datatype::FloatingPoint { size: 8, .. } => self.read_numbers::<f64>(ds, name),
            Datatype::FloatingPoint { size: 4, .. } => {
                Ok(cast(self.read_numbers::<f32>(ds, name)?))
            }
            Datatype::FixedPoint { size, signed, .. } => Ok(match (size, signed) {
                (1, false) => cast(self.read_numbers::<u8>(ds, name)?),
                (1, true) => cast(self.read_numbers::<i8>(ds, name)?),
                (2, false) => cast(self.read_numbers::<u16>(ds, name)?),
                (2, true) => cast(self.read_numbers::<i16>(ds, name)?),
                (4, false) => cast(self.read_numbers::<u32>(ds, name)?),
                (4, true) => cast(self.read_numbers::<i32>(ds, name)?),
                (8, false) => self
                    .read_numbers::<u64>(ds, name)?
                    .into_iter()
                    .map(|x| x as f64)
                    .collect(),
                (8, true) => self
                    .read_numbers::<i64>(ds, name)?
                    .into_iter()
                    .map(|x| x as f64)
                    .collect(),
                _ => return Err(self.err(format!("'{name}' has an unusual integer size {size}"))),
            }),
            other => Err(self.err(format!("'{name}' has an unsupported datatype {other:?}"))),
        }
    }
}
