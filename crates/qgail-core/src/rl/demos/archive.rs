//! The `.npz` container: a zip archive of `.npy` arrays, stored or deflated.
//!
//! Each array is read with its archive entry's sizes in hand: a stored entry holds exactly
//! its bytes, a deflated one at most [`DEFLATE_MAX_RATIO`] times its compressed size, so the
//! size an `.npy` header declares is checked against what the entry can really hold before
//! anything is allocated (see [`super::npy`]). A payload that fails to decompress or whose
//! CRC does not match is reported as corruption, naming the array.

use std::io::Cursor;

use zip::{CompressionMethod, ZipArchive};

use super::npy::{read_data, read_header, Array, Values};

/// Deflate cannot expand data by more than about 1032:1 (a 258-byte match per 2 bits).
pub const DEFLATE_MAX_RATIO: u64 = 1032;

/// An opened `.npz` archive over borrowed bytes.
pub struct Archive<'a> {
    zip: ZipArchive<Cursor<&'a [u8]>>,
}

impl<'a> Archive<'a> {
    pub fn open(bytes: &'a [u8]) -> Result<Self, String> {
        let zip = ZipArchive::new(Cursor::new(bytes))
            .map_err(|e| format!("not a readable .npz archive (truncated or corrupt?): {e}"))?;
        Ok(Self { zip })
    }

    /// Array names (entry names without `.npy`).
    pub fn names(&self) -> Vec<String> {
        self.zip
            .file_names()
            .map(|n| n.strip_suffix(".npy").unwrap_or(n).to_string())
            .collect()
    }

    fn index(&self, name: &str) -> Option<usize> {
        self.zip
            .index_for_name(&format!("{name}.npy"))
            .or_else(|| self.zip.index_for_name(name))
    }

    pub fn has(&self, name: &str) -> bool {
        self.index(name).is_some()
    }

    /// Read array `name` (an error if it is missing).
    pub fn array(&mut self, name: &str) -> Result<Array, String> {
        let i = self
            .index(name)
            .ok_or_else(|| format!("missing array `{name}`"))?;
        let mut entry = self
            .zip
            .by_index(i)
            .map_err(|e| format!("array `{name}`: corrupt archive entry ({e})"))?;
        let (size, packed) = (entry.size(), entry.compressed_size());
        let most = match entry.compression() {
            CompressionMethod::Stored => packed,
            CompressionMethod::Deflated => packed.saturating_mul(DEFLATE_MAX_RATIO),
            other => return Err(format!("array `{name}`: unsupported compression {other}")),
        };
        if size > most {
            return Err(format!(
                "array `{name}`: corrupt archive entry (it claims {size} bytes from {packed} compressed)"
            ));
        }
        let (header, used) = read_header(&mut entry).map_err(|e| corrupt(name, &e))?;
        let available = size.saturating_sub(used as u64);
        read_data(&mut entry, &header, name, available)
    }

    /// Floating-point array `name` (integer arrays are widened).
    pub fn floats(&mut self, name: &str) -> Result<(Vec<usize>, Vec<f64>), String> {
        let a = self.array(name)?;
        match a.values {
            Values::Float(v) => Ok((a.shape, v)),
            Values::Int(v) => Ok((a.shape, v.into_iter().map(|x| x as f64).collect())),
            Values::Str(_) => Err(format!("array `{name}` must be numeric, not strings")),
        }
    }

    /// Integer array `name`.
    pub fn ints(&mut self, name: &str) -> Result<(Vec<usize>, Vec<i64>), String> {
        let a = self.array(name)?;
        match a.values {
            Values::Int(v) => Ok((a.shape, v)),
            _ => Err(format!("array `{name}` must be an integer array")),
        }
    }

    /// The first string of string array `name`.
    pub fn string(&mut self, name: &str) -> Result<String, String> {
        match self.array(name)?.values {
            Values::Str(v) => v
                .into_iter()
                .next()
                .ok_or_else(|| format!("array `{name}` is empty")),
            _ => Err(format!("array `{name}` must be a string")),
        }
    }
}

fn corrupt(name: &str, e: &str) -> String {
    format!("array `{name}` is corrupt: {e}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn garbage_is_not_an_archive() {
        let e = Archive::open(b"PK\x03\x04 not really").err().unwrap();
        assert!(e.starts_with("not a readable .npz archive"), "{e}");
    }
}
