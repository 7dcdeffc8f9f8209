//! Writes small MATLAB v5 MAT files as MATLAB saves them (the format of NYUv2's `splits.mat`
//! and Silberman et al.'s `support_labels.mat`): a 128-byte header, then one data element per
//! variable, each a `miMATRIX`, optionally wrapped in a zlib-compressed `miCOMPRESSED` element
//! (MATLAB's default since v7). Integer-valued doubles can be stored in a smaller integer type
//! with the class still double, as MATLAB does (the real `splits.mat` stores its double
//! indices as `miUINT16`).

#![allow(dead_code, clippy::missing_panics_doc, clippy::expect_used)]

use std::io::Write;

/// How the numbers of a double array are stored in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Storage {
    /// `miDOUBLE`: 8 bytes a value.
    Double,
    /// `miINT16`: for integer values in -32768..=32767.
    Int16,
    /// `miUINT16`: for integer values in 0..=65535.
    Uint16,
}

/// A variable's value.
#[derive(Clone, Debug)]
pub enum V5Value {
    /// A `rows x cols` double matrix, column-major.
    Double {
        rows: usize,
        cols: usize,
        values: Vec<f64>,
        storage: Storage,
    },
    /// A `rows x cols` cell, column-major.
    Cell {
        rows: usize,
        cols: usize,
        items: Vec<V5Value>,
    },
}

impl V5Value {
    /// A column vector of doubles.
    #[must_use]
    pub fn column(values: Vec<f64>, storage: Storage) -> Self {
        Self::Double {
            rows: values.len(),
            cols: 1,
            values,
            storage,
        }
    }
}

const MI_INT8: u32 = 1;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_DOUBLE: u32 = 9;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MX_CELL: u8 = 1;
const MX_DOUBLE: u8 = 6;

/// A tagged data element, padded to 8 bytes.
fn element(kind: u32, data: &[u8]) -> Vec<u8> {
    let mut v = Vec::with_capacity(8 + data.len() + 7);
    v.extend(kind.to_le_bytes());
    v.extend((data.len() as u32).to_le_bytes());
    v.extend(data);
    while v.len() % 8 != 0 {
        v.push(0);
    }
    v
}

fn matrix(value: &V5Value, name: &str) -> Vec<u8> {
    let (class, rows, cols) = match value {
        V5Value::Double { rows, cols, .. } => (MX_DOUBLE, *rows, *cols),
        V5Value::Cell { rows, cols, .. } => (MX_CELL, *rows, *cols),
    };
    let mut m = Vec::new();
    m.extend(element(MI_UINT32, &[class, 0, 0, 0, 0, 0, 0, 0]));
    let dims: Vec<u8> = [rows as i32, cols as i32]
        .iter()
        .flat_map(|d| d.to_le_bytes())
        .collect();
    m.extend(element(MI_INT32, &dims));
    m.extend(element(MI_INT8, name.as_bytes()));
    match value {
        V5Value::Double {
            values, storage, ..
        } => {
            assert_eq!(values.len(), rows * cols, "matrix size");
            let (kind, data): (u32, Vec<u8>) = match storage {
                Storage::Double => (
                    MI_DOUBLE,
                    values.iter().flat_map(|v| v.to_le_bytes()).collect(),
                ),
                Storage::Int16 => (
                    MI_INT16,
                    values
                        .iter()
                        .flat_map(|&v| {
                            assert!(v.fract() == 0.0 && (-32768.0..=32767.0).contains(&v));
                            (v as i16).to_le_bytes()
                        })
                        .collect(),
                ),
                Storage::Uint16 => (
                    MI_UINT16,
                    values
                        .iter()
                        .flat_map(|&v| {
                            assert!(v.fract() == 0.0 && (0.0..=65535.0).contains(&v));
                            (v as u16).to_le_bytes()
                        })
                        .collect(),
                ),
            };
            m.extend(element(kind, &data));
        }
        V5Value::Cell { items, .. } => {
            assert_eq!(items.len(), rows * cols, "cell size");
            for item in items {
                m.extend(matrix(item, ""));
            }
        }
    }
    element(MI_MATRIX, &m)
}

/// A MATLAB v5 file holding `vars`; each variable is zlib-compressed when `compressed`.
#[must_use]
pub fn v5_file(vars: &[(&str, V5Value)], compressed: bool) -> Vec<u8> {
    let mut head =
        b"MATLAB 5.0 MAT-file, Platform: GLNXA64, Created on: Tue Dec 15 00:00:00 2026".to_vec();
    head.resize(116, b' ');
    let mut file = head;
    file.extend([0u8; 8]);
    file.extend(0x0100u16.to_le_bytes());
    file.extend(b"IM");
    for (name, value) in vars {
        let m = matrix(value, name);
        if compressed {
            let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
            z.write_all(&m).expect("zlib");
            let z = z.finish().expect("zlib");
            // A compressed element is not padded.
            file.extend(MI_COMPRESSED.to_le_bytes());
            file.extend((z.len() as u32).to_le_bytes());
            file.extend(z);
        } else {
            file.extend(m);
        }
    }
    file
}

/// A MATLAB v5 file with one variable, a 1 x n cell of double matrices `(rows, cols,
/// column-major values)`, uncompressed.
#[must_use]
pub fn v5_cell_of_matrices(name: &str, cells: &[(usize, usize, Vec<f64>)]) -> Vec<u8> {
    let items = cells
        .iter()
        .map(|(rows, cols, values)| V5Value::Double {
            rows: *rows,
            cols: *cols,
            values: values.clone(),
            storage: Storage::Double,
        })
        .collect();
    v5_file(
        &[(
            name,
            V5Value::Cell {
                rows: 1,
                cols: cells.len(),
                items,
            },
        )],
        false,
    )
}
