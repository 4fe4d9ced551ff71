//! One `.npy` array's data, read without trusting its header ([`super::npy_header`]).
//!
//! The size the shape declares is checked against the memory budget ([`crate::limits`])
//! and against the bytes the caller says are there before anything is allocated; the data
//! is then read through a bounded reader, so a lying header can never make the reader
//! allocate more than the input really holds.

use std::io::Read;

use ndarray_npy::WritableElement;
use py_literal::Value as PyValue;

pub use super::npy_header::read_header;
use super::npy_header::{Header, Kind};

/// An array's elements, widened.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    Float(Vec<f64>),
    Int(Vec<i64>),
    Str(Vec<String>),
}

/// A decoded array in row-major (C) order.
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    pub shape: Vec<usize>,
    pub values: Values,
}

/// Read the data of `header` from `r`, which holds `available` bytes after the header.
/// `name` is used in messages. The size the shape declares is checked against the memory
/// budget and against `available` before anything is allocated.
pub fn read_data<R: Read>(
    r: &mut R,
    header: &Header,
    name: &str,
    available: u64,
) -> Result<Array, String> {
    let h = header;
    let field = format!("`{name}` of shape {:?}", h.shape);
    // Counted in f64 first: a product of usize dimensions may overflow, an f64 one cannot.
    let count = h.shape.iter().map(|&d| d as f64).product::<f64>();
    let count =
        crate::limits::check_alloc(&field, count, h.item.max(8)).map_err(|e| e.to_string())?;
    let bytes = count as u64 * h.item as u64;
    if bytes > available {
        return Err(format!(
            "{field} declares {bytes} bytes of data but the file holds {available} (truncated or corrupt)"
        ));
    }
    let mut raw = Vec::new();
    r.take(bytes + 1)
        .read_to_end(&mut raw)
        .map_err(|e| format!("the data of `{name}` is corrupt (zip: {e})"))?;
    if raw.len() as u64 != bytes {
        return Err(format!(
            "{field} declares {bytes} bytes of data but {} are there (truncated or corrupt)",
            raw.len()
        ));
    }
    let values = decode(h, &raw).map_err(|e| format!("`{name}`: {e}"))?;
    let values = if h.fortran && h.shape.len() > 1 {
        if h.shape.len() > 2 {
            return Err(format!(
                "`{name}`: Fortran-order arrays above 2-D are not supported"
            ));
        }
        transpose(values, h.shape[0], h.shape[1])
    } else {
        values
    };
    Ok(Array {
        shape: h.shape.clone(),
        values,
    })
}

fn decode(h: &Header, raw: &[u8]) -> Result<Values, String> {
    let word = |c: &[u8]| -> u64 {
        let mut b = [0u8; 8];
        if h.big_endian {
            b[8 - c.len()..].copy_from_slice(c);
            u64::from_be_bytes(b)
        } else {
            b[..c.len()].copy_from_slice(c);
            u64::from_le_bytes(b)
        }
    };
    let items = raw.chunks_exact(h.item);
    Ok(match h.kind {
        Kind::Float if h.item == 4 => Values::Float(
            items
                .map(|c| f32::from_bits(word(c) as u32) as f64)
                .collect(),
        ),
        Kind::Float => Values::Float(items.map(|c| f64::from_bits(word(c))).collect()),
        Kind::Int => {
            let shift = 64 - 8 * h.item as u32;
            Values::Int(
                items
                    .map(|c| ((word(c) << shift) as i64) >> shift)
                    .collect(),
            )
        }
        Kind::UInt | Kind::Bool => Values::Int(
            items
                .map(|c| {
                    i64::try_from(word(c)).map_err(|_| "an unsigned value over 2^63".to_string())
                })
                .collect::<Result<_, _>>()?,
        ),
        Kind::Unicode => Values::Str(
            items
                .map(|c| {
                    c.chunks_exact(4)
                        .map(|u| word(u) as u32)
                        .take_while(|&u| u != 0)
                        .map(|u| char::from_u32(u).unwrap_or('\u{FFFD}'))
                        .collect()
                })
                .collect(),
        ),
        Kind::Bytes => Values::Str(
            items
                .map(|c| {
                    String::from_utf8_lossy(c)
                        .trim_end_matches('\0')
                        .to_string()
                })
                .collect(),
        ),
    })
}

/// Column-major storage of an `[r, c]` array (element (i, j) at j·r + i) → row-major
/// (element (i, j) at i·c + j).
fn transpose(v: Values, r: usize, c: usize) -> Values {
    fn t<T: Clone>(v: Vec<T>, r: usize, c: usize) -> Vec<T> {
        (0..r * c).map(|k| v[(k % c) * r + k / c].clone()).collect()
    }
    match v {
        Values::Float(x) => Values::Float(t(x, r, c)),
        Values::Int(x) => Values::Int(t(x, r, c)),
        Values::Str(x) => Values::Str(t(x, r, c)),
    }
}

/// A numpy string element, written as `<U64` (UTF-32).
#[derive(Clone, Debug, PartialEq)]
pub struct NpyStr(pub String);

const NPY_STR_LEN: usize = 64;

impl WritableElement for NpyStr {
    fn type_descriptor() -> PyValue {
        PyValue::String(format!("<U{NPY_STR_LEN}"))
    }
    fn write<W: std::io::Write>(&self, mut writer: W) -> Result<(), ndarray_npy::WriteDataError> {
        let chars: Vec<char> = self.0.chars().collect();
        if chars.len() > NPY_STR_LEN {
            return Err(ndarray_npy::WriteDataError::FormatData(
                format!(
                    "string `{}` is longer than {NPY_STR_LEN} characters",
                    self.0
                )
                .into(),
            ));
        }
        for k in 0..NPY_STR_LEN {
            let c = chars.get(k).map_or(0u32, |&c| c as u32);
            writer.write_all(&c.to_le_bytes())?;
        }
        Ok(())
    }
    fn write_slice<W: std::io::Write>(
        slice: &[Self],
        mut writer: W,
    ) -> Result<(), ndarray_npy::WriteDataError> {
        slice.iter().try_for_each(|s| s.write(&mut writer))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(dict: &str, data: &[u8]) -> Vec<u8> {
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(dict.len() as u16 + 1).to_le_bytes());
        out.extend_from_slice(dict.as_bytes());
        out.push(b'\n');
        out.extend_from_slice(data);
        out
    }

    fn read(bytes: &[u8]) -> Result<Array, String> {
        let mut r = bytes;
        let (h, n) = read_header(&mut r)?;
        read_data(&mut r, &h, "a", (bytes.len() - n) as u64)
    }

    #[test]
    fn decodes_dtypes_orders_and_endianness() {
        let d: Vec<u8> = [1.5f32, -2.0]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let a = read(&npy(
            "{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }",
            &d,
        ));
        assert_eq!(a.unwrap().values, Values::Float(vec![1.5, -2.0]));
        let d: Vec<u8> = [-3i16, 7].iter().flat_map(|x| x.to_be_bytes()).collect();
        let a = read(&npy(
            "{'descr': '>i2', 'fortran_order': False, 'shape': (2,), }",
            &d,
        ));
        assert_eq!(a.unwrap().values, Values::Int(vec![-3, 7]));
        // [[1, 2, 3], [4, 5, 6]] stored column-major: 1 4 2 5 3 6.
        let d: Vec<u8> = [1u8, 4, 2, 5, 3, 6].to_vec();
        let a = read(&npy(
            "{'descr': '|u1', 'fortran_order': True, 'shape': (2, 3), }",
            &d,
        ));
        assert_eq!(a.unwrap().values, Values::Int(vec![1, 2, 3, 4, 5, 6]));
        let a = read(&npy(
            "{'descr': '|S3', 'fortran_order': False, 'shape': (), }",
            b"ab\0",
        ));
        assert_eq!(a.unwrap().values, Values::Str(vec!["ab".into()]));
    }

    #[test]
    fn lying_or_malformed_headers_are_errors() {
        let e = read(&npy(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (100000000000, 4), }",
            &[0; 64],
        ))
        .unwrap_err();
        assert!(
            e.contains("`a` of shape [100000000000, 4]") && e.contains("QGAIL_MAX_ALLOC_MB"),
            "{e}"
        );
        let e = read(&npy(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }",
            &[0; 16],
        ))
        .unwrap_err();
        assert_eq!(e, "`a` of shape [3] declares 24 bytes of data but the file holds 16 (truncated or corrupt)");
        let e = read(&npy(
            "{'descr': '|O', 'fortran_order': False, 'shape': (1,), }",
            &[0; 8],
        ))
        .unwrap_err();
        assert!(e.contains("object arrays"), "{e}");
        let e = read(&npy("{'descr': '<f8', 'shape': (1,), }", &[0; 8])).unwrap_err();
        assert_eq!(e, "header lacks `fortran_order`");
        let e = read(&npy(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (1,) ",
            &[],
        ))
        .unwrap_err();
        assert!(e.starts_with("malformed header"), "{e}");
    }
}
