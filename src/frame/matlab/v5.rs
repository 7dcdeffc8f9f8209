//! MATLAB v5 MAT files (the format of `splits.mat`, `classMapping40.mat`, `support_labels.mat`
//! and the COCA support lists), converted to [`MatValue`].
//!
//! Our own reader: the `matrw` crate reads these files too, but fuzzing showed that it panics
//! on malformed input (`unimplemented!` in its element parser), and a corrupt file must give an
//! error, never a crash. The format (MathWorks, "MAT-File Format", 2024): a 128-byte header,
//! then tagged data elements (type, byte count, data padded to 8 bytes; small elements pack
//! both into 8 bytes), `miCOMPRESSED` elements holding a zlib stream of one element, and
//! `miMATRIX` elements holding array flags, dimensions, a name and the class's data.

use std::io::Read;
use std::path::Path;

use super::{MatError, MatValue};

/// Nested arrays deeper than this are reported as corrupt.
const MAX_DEPTH: usize = 32;
/// The largest decompressed element accepted (a deflate bomb of a few hundred KiB would
/// otherwise take gigabytes); `splits.mat` and `support_labels.mat` inflate to well under.
const MAX_INFLATED: u64 = 1 << 28;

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
    let little = match &bytes[126..128] {
        b"IM" => true,
        b"MI" => false,
        _ => return Err("bad endian mark in the MAT header (expected 'IM' or 'MI')".into()),
    };
    let mut out = Vec::new();
    let mut r = Reader {
        data: bytes,
        pos: 128,
        little,
    };
    // The bound holds over the whole file, not per element: many small bombs add up.
    let mut inflated_total = 0_u64;
    while r.pos < bytes.len() {
        let at = r.pos;
        let (kind, data) = r
            .element()
            .map_err(|e| format!("data element at byte {at}: {e}"))?;
        let (name, value) = match kind {
            MI_COMPRESSED => {
                let inflated = inflate(data, MAX_INFLATED - inflated_total)
                    .map_err(|e| format!("compressed element at byte {at}: {e}"))?;
                inflated_total += inflated.len() as u64;
                let mut inner = Reader {
                    data: &inflated,
                    pos: 0,
                    little,
                };
                let (k, d) = inner
                    .element()
                    .map_err(|e| format!("compressed element at byte {at}: {e}"))?;
                if k != MI_MATRIX {
                    return Err(format!(
                        "compressed element at byte {at} holds type {k}, not a matrix"
                    ));
                }
                matrix(d, little, 0).map_err(|e| format!("compressed element at byte {at}: {e}"))?
            }
            MI_MATRIX => {
                matrix(data, little, 0).map_err(|e| format!("matrix at byte {at}: {e}"))?
            }
            other => {
                return Err(format!(
                    "data element at byte {at} has type {other}, not a matrix"
                ));
            }
        };
        out.push((name, value));
    }
    Ok(out)
}

const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MI_UTF8: u32 = 16;
const MI_UTF16: u32 = 17;
const MI_UTF32: u32 = 18;

/// A zlib stream inflated, refused past `room` bytes (what is left of [`MAX_INFLATED`]).
fn inflate(data: &[u8], room: u64) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    flate2::read::ZlibDecoder::new(data)
        .take(room + 1)
        .read_to_end(&mut out)
        .map_err(|e| format!("bad zlib stream: {e}"))?;
    if out.len() as u64 > room {
        return Err(format!(
            "inflates the file to more than {} MiB; refusing (a v5 file of splits or support labels is a few MiB)",
            MAX_INFLATED >> 20
        ));
    }
    Ok(out)
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> Reader<'a> {
    fn u32_at(&self, at: usize) -> Result<u32, String> {
        let b: [u8; 4] = self
            .data
            .get(at..at + 4)
            .and_then(|s| s.try_into().ok())
            .ok_or_else(|| format!("truncated at byte {at}"))?;
        Ok(if self.little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    }

    /// The next element: its type and data; moves past its padding.
    fn element(&mut self) -> Result<(u32, &'a [u8]), String> {
        let first = self.u32_at(self.pos)?;
        if first >> 16 != 0 {
            // Small data element: byte count in the upper half, type in the lower, data in
            // the next 4 bytes.
            let n = (first >> 16) as usize;
            if n > 4 {
                return Err(format!("small element of {n} bytes (at most 4)"));
            }
            let start = self.pos + 4;
            let data = self
                .data
                .get(start..start + n)
                .ok_or_else(|| format!("truncated small element at byte {}", self.pos))?;
            self.pos += 8;
            return Ok((first & 0xffff, data));
        }
        let n = self.u32_at(self.pos + 4)? as usize;
        let start = self.pos + 8;
        let end = start
            .checked_add(n)
            .filter(|&e| e <= self.data.len())
            .ok_or_else(|| {
                format!(
                    "truncated: the element at byte {} needs {n} bytes, {} remain",
                    self.pos,
                    self.data.len().saturating_sub(start)
                )
            })?;
        let data = &self.data[start..end];
        self.pos = if first == MI_COMPRESSED {
            end
        } else {
            // Padding to 8 bytes; the file's last element may end unpadded.
            (start + n.div_ceil(8) * 8).min(self.data.len().max(end))
        };
        Ok((first, data))
    }
}

/// Numbers of a numeric element as f64.
fn numbers(kind: u32, data: &[u8], little: bool) -> Result<Vec<f64>, String> {
    macro_rules! conv {
        ($t:ty, $n:expr) => {{
            if data.len() % $n != 0 {
                return Err(format!(
                    "{} bytes is not a whole number of {}-byte values",
                    data.len(),
                    $n
                ));
            }
            data.chunks_exact($n)
                .map(|c| {
                    let mut b = [0_u8; $n];
                    b.copy_from_slice(c);
                    (if little {
                        <$t>::from_le_bytes(b)
                    } else {
                        <$t>::from_be_bytes(b)
                    }) as f64
                })
                .collect()
        }};
    }
    Ok(match kind {
        MI_INT8 => data.iter().map(|&b| f64::from(b as i8)).collect(),
        MI_UINT8 | MI_UTF8 => data.iter().map(|&b| f64::from(b)).collect(),
        MI_INT16 => conv!(i16, 2),
        MI_UINT16 | MI_UTF16 => conv!(u16, 2),
        MI_INT32 => conv!(i32, 4),
        MI_UINT32 | MI_UTF32 => conv!(u32, 4),
        MI_SINGLE => conv!(f32, 4),
        MI_DOUBLE => conv!(f64, 8),
        MI_INT64 => conv!(i64, 8),
        MI_UINT64 => conv!(u64, 8),
        other => return Err(format!("data of type {other} is not numeric")),
    })
}

fn class_name(class: u8, logical: bool) -> Option<&'static str> {
    if logical {
        return Some("logical");
    }
    Some(match class {
        6 => "double",
        7 => "single",
        8 => "int8",
        9 => "uint8",
        10 => "int16",
        11 => "uint16",
        12 => "int32",
        13 => "uint32",
        14 => "int64",
        15 => "uint64",
        _ => return None,
    })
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

/// Decodes the contents of an `miMATRIX` element: its name and value.
fn matrix(data: &[u8], little: bool, depth: usize) -> Result<(String, MatValue), String> {
    if depth > MAX_DEPTH {
        return Err(format!("arrays nest deeper than {MAX_DEPTH} levels"));
    }
    if data.is_empty() {
        // An empty matrix (for example an empty struct field).
        return Ok((
            String::new(),
            MatValue::Empty {
                class: "double".into(),
            },
        ));
    }
    let mut r = Reader {
        data,
        pos: 0,
        little,
    };
    let (k, flags) = r.element()?;
    if k != MI_UINT32 || flags.len() < 8 {
        return Err("array flags missing".into());
    }
    let f = numbers(MI_UINT32, &flags[..8], little)?;
    let (class, flag_bits) = ((f[0] as u32 & 0xff) as u8, (f[0] as u32 >> 8) as u8);
    let (complex, logical) = (flag_bits & 0x08 != 0, flag_bits & 0x02 != 0);
    let (k, dims_raw) = r.element()?;
    if k != MI_INT32 {
        return Err(format!("dimensions have type {k}, expected int32"));
    }
    let dims: Vec<usize> = numbers(MI_INT32, dims_raw, little)?
        .into_iter()
        .map(|d| {
            if d < 0.0 {
                Err(format!("negative dimension {d}"))
            } else {
                Ok(d as usize)
            }
        })
        .collect::<Result<_, _>>()?;
    if dims.len() < 2 {
        return Err(format!("{} dimensions (at least 2)", dims.len()));
    }
    let count = dims
        .iter()
        .try_fold(1_usize, |a, &d| a.checked_mul(d))
        .ok_or("dimensions overflow")?;
    let (k, name_raw) = r.element()?;
    if k != MI_INT8 && k != MI_UINT8 {
        return Err(format!("array name has type {k}"));
    }
    let name = String::from_utf8_lossy(name_raw).into_owned();
    let value = match class {
        1 => {
            // Cell: `count` matrices.
            if count > data.len() / 8 + 1 {
                return Err(format!(
                    "a cell of {count} elements cannot fit in {} bytes",
                    data.len()
                ));
            }
            let mut items = Vec::with_capacity(count);
            for _ in 0..count {
                let (k, d) = r.element()?;
                if k != MI_MATRIX {
                    return Err(format!("cell element has type {k}"));
                }
                items.push(matrix(d, little, depth + 1)?.1);
            }
            MatValue::Cell { dims, items }
        }
        2 => {
            let (k, len_raw) = r.element()?;
            let len = numbers(k, len_raw, little)?.first().copied().unwrap_or(0.0);
            if !(1.0..=4096.0).contains(&len) {
                return Err(format!("field name length {len}"));
            }
            let (_, names_raw) = r.element()?;
            let len = len as usize;
            let fields: Vec<String> = names_raw
                .chunks(len)
                .map(|c| {
                    let end = c.iter().position(|&b| b == 0).unwrap_or(c.len());
                    String::from_utf8_lossy(&c[..end]).into_owned()
                })
                .collect();
            let cells = count.checked_mul(fields.len()).ok_or("struct too large")?;
            if cells > data.len() / 8 + 1 {
                return Err(format!(
                    "a struct of {cells} values cannot fit in {} bytes",
                    data.len()
                ));
            }
            let mut elements = Vec::with_capacity(count);
            for _ in 0..count {
                let mut values = Vec::with_capacity(fields.len());
                for _ in &fields {
                    let (k, d) = r.element()?;
                    if k != MI_MATRIX {
                        return Err(format!("struct field has type {k}"));
                    }
                    values.push(matrix(d, little, depth + 1)?.1);
                }
                elements.push(values);
            }
            MatValue::Struct {
                dims,
                fields,
                elements,
            }
        }
        4 => {
            let (k, d) = r.element()?;
            let codes = numbers(k, d, little)?;
            if codes.len() != count {
                return Err(format!(
                    "char array of {count} has {} code units",
                    codes.len()
                ));
            }
            let text: String = if k == MI_UTF8 {
                String::from_utf8_lossy(d).into_owned()
            } else {
                let units: Vec<u16> = codes.iter().map(|&c| c as u16).collect();
                String::from_utf16_lossy(&units)
            };
            let chars: Vec<char> = text.chars().collect();
            MatValue::Char {
                text: chars_to_text(&dims, &chars),
                dims,
            }
        }
        5 => return Err("sparse arrays are not supported".into()),
        3 | 16 | 17 => return Err("MATLAB objects are not supported".into()),
        c => {
            let class = class_name(c, logical).ok_or_else(|| format!("unknown array class {c}"))?;
            if count == 0 {
                return Ok((
                    name,
                    MatValue::Empty {
                        class: class.into(),
                    },
                ));
            }
            let (k, d) = r.element()?;
            let values = numbers(k, d, little)?;
            if values.len() != count {
                return Err(format!(
                    "{class} array of {count} has {} values",
                    values.len()
                ));
            }
            if complex {
                return Err("complex numbers are not supported".into());
            }
            MatValue::Numeric {
                class: class.into(),
                dims,
                values,
            }
        }
    };
    Ok((name, value))
}
