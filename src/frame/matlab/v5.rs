//! MATLAB v5 MAT files (the format of `splits.mat`, `classMapping40.mat`, `support_labels.mat`
//! and the COCA support lists), read with the `matrw` crate and converted to [`MatValue`].

use std::path::Path;

use matrw::{MatVariable, MatlabType};

use super::{MatError, MatValue};

/// Reads every variable of a v5 MAT file.
pub fn read_file(path: &Path) -> Result<Vec<(String, MatValue)>, MatError> {
    let bytes = std::fs::read(path).map_err(|source| MatError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    read_bytes(&bytes).map_err(|message| MatError::format(path, message))
}

/// Reads every variable of a v5 MAT file held in memory; the error is a plain message.
pub fn read_bytes(bytes: &[u8]) -> Result<Vec<(String, MatValue)>, String> {
    if bytes.len() < 128 {
        return Err(format!(
            "truncated MAT header ({} bytes, a v5 header has 128)",
            bytes.len()
        ));
    }
    check_elements(bytes)?;
    // `matrw` panics on some malformed input instead of returning an error; such a panic is
    // turned into an error here so that a corrupt file never takes the program down.
    let parsed = std::panic::catch_unwind(|| matrw::load_matfile_from_u8(bytes));
    let file = match parsed {
        Ok(Ok(file)) => file,
        Ok(Err(err)) => return Err(format!("not a readable v5 MAT file: {err}")),
        Err(_) => return Err("corrupt v5 MAT file (the decoder gave up)".to_owned()),
    };
    let mut out = Vec::new();
    for (name, var) in file.iter() {
        let value = std::panic::catch_unwind(|| convert(var))
            .map_err(|_| format!("corrupt variable '{name}'"))??;
        out.push((name.clone(), value));
    }
    Ok(out)
}

/// Walks the top-level data elements (tag: type and byte count, then the data, padded to 8
/// bytes except for compressed elements) and checks that they fill the file exactly, so that a
/// truncated file is reported as such rather than read as fewer variables.
fn check_elements(bytes: &[u8]) -> Result<(), String> {
    let little = match bytes.get(126..128) {
        Some(b"IM") => true,
        Some(b"MI") => false,
        _ => return Err("bad endian mark in the MAT header (expected 'IM' or 'MI')".into()),
    };
    let word = |at: usize| -> Option<u32> {
        let b: [u8; 4] = bytes.get(at..at + 4)?.try_into().ok()?;
        Some(if little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    };
    let mut offset = 128_usize;
    while offset < bytes.len() {
        let (Some(kind), Some(size)) = (word(offset), word(offset + 4)) else {
            return Err(format!("truncated data element tag at byte {offset}"));
        };
        let size = size as usize;
        let padded = if kind == 15 {
            size
        } else {
            size.div_ceil(8) * 8
        };
        let next = offset
            .checked_add(8)
            .and_then(|o| o.checked_add(padded))
            .ok_or_else(|| format!("data element at byte {offset} has an impossible size"))?;
        if next > bytes.len() {
            // The last element of a file need not be padded.
            if kind != 15 && offset + 8 + size == bytes.len() {
                return Ok(());
            }
            return Err(format!(
                "truncated: the data element at byte {offset} needs {} bytes, the file has {}",
                8 + padded,
                bytes.len() - offset
            ));
        }
        offset = next;
    }
    Ok(())
}

fn numbers(value: &MatlabType) -> (String, Vec<f64>) {
    fn cast<T: Copy + Into<f64>>(v: &[T]) -> Vec<f64> {
        v.iter().map(|&x| x.into()).collect()
    }
    match value {
        MatlabType::U8(v) => ("uint8".into(), cast(v)),
        MatlabType::I8(v) => ("int8".into(), cast(v)),
        MatlabType::U16(v) => ("uint16".into(), cast(v)),
        MatlabType::I16(v) => ("int16".into(), cast(v)),
        MatlabType::U32(v) => ("uint32".into(), cast(v)),
        MatlabType::I32(v) => ("int32".into(), cast(v)),
        MatlabType::U64(v) => ("uint64".into(), v.iter().map(|&x| x as f64).collect()),
        MatlabType::I64(v) => ("int64".into(), v.iter().map(|&x| x as f64).collect()),
        MatlabType::F32(v) => ("single".into(), cast(v)),
        MatlabType::F64(v) => ("double".into(), v.clone()),
        MatlabType::BOOL(v) => (
            "logical".into(),
            v.iter().map(|&b| if b { 1.0 } else { 0.0 }).collect(),
        ),
        MatlabType::UTF8(v) | MatlabType::UTF16(v) => (
            "char".into(),
            v.iter().map(|&c| f64::from(u32::from(c))).collect(),
        ),
    }
}

/// Column-major chars of a `rows x cols` array to text, rows joined by newlines.
pub(crate) fn chars_to_text(dims: &[usize], chars: &[char]) -> String {
    let rows = dims.first().copied().unwrap_or(1).max(1);
    if rows == 1 {
        return chars.iter().collect();
    }
    let cols = chars.len() / rows;
    let mut lines = Vec::with_capacity(rows);
    for r in 0..rows {
        let line: String = (0..cols).filter_map(|c| chars.get(c * rows + r)).collect();
        lines.push(line.trim_end().to_owned());
    }
    lines.join("\n")
}

fn convert(var: &MatVariable) -> Result<MatValue, String> {
    Ok(match var {
        MatVariable::NumericArray(array) => {
            let dims = array.dim.clone();
            match &array.value {
                MatlabType::UTF8(chars) | MatlabType::UTF16(chars) => MatValue::Char {
                    text: chars_to_text(&dims, chars),
                    dims,
                },
                other => {
                    let (class, values) = numbers(other);
                    if values.is_empty() {
                        MatValue::Empty { class }
                    } else {
                        MatValue::Numeric {
                            class,
                            dims,
                            values,
                        }
                    }
                }
            }
        }
        MatVariable::CellArray(cell) => MatValue::Cell {
            dims: cell.dim.clone(),
            items: cell.value.iter().map(convert).collect::<Result<_, _>>()?,
        },
        MatVariable::Structure(s) => MatValue::Struct {
            dims: vec![1, 1],
            fields: s.fieldnames(),
            elements: vec![s.value.values().map(convert).collect::<Result<_, _>>()?],
        },
        MatVariable::StructureArray(array) => {
            let fields = array.fieldnames();
            let mut elements = Vec::with_capacity(array.value.len());
            for element in &array.value {
                let MatVariable::Structure(s) = element else {
                    return Err("struct array element is not a struct".into());
                };
                let mut values = Vec::with_capacity(fields.len());
                for f in &fields {
                    let v = s
                        .get(f)
                        .ok_or_else(|| format!("struct element lacks field '{f}'"))?;
                    values.push(convert(v)?);
                }
                elements.push(values);
            }
            MatValue::Struct {
                dims: array.dim.clone(),
                fields,
                elements,
            }
        }
        MatVariable::SparseArray(_) => return Err("sparse arrays are not supported".into()),
        MatVariable::Compressed(_) => return Err("unexpected nested compressed element".into()),
        MatVariable::Null => MatValue::Empty {
            class: "double".into(),
        },
        MatVariable::Unsupported => return Err("unsupported MATLAB object".into()),
    })
}
