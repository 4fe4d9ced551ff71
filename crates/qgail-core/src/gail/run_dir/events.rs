//! TensorBoard event files: every metrics row as scalars (`tensorboard --logdir DIR`).
//!
//! The format (TensorFlow's `TFRecord` of `Event` protocol buffers), written by hand so that
//! the library needs neither TensorFlow nor a protobuf compiler:
//! - a record is `len: u64 LE`, `masked_crc32c(len bytes): u32 LE`, `data`,
//!   `masked_crc32c(data): u32 LE`, where `masked(c) = ((c >> 15) | (c << 17)) + 0xa282ead8`
//!   and CRC-32C is the Castagnoli polynomial (reflected 0x82f63b78);
//! - the first event holds `file_version = "brain.Event:2"`;
//! - each row is one `Event { wall_time: double (field 1), step: int64 (field 2),
//!   summary: Summary (field 5) }` with `Summary.value` (field 1, repeated)
//!   `{ tag: string (field 1), simple_value: float (field 2) }`, one value per finite column
//!   (`rollout/train_return`, `eval/return`, …; NaN cells, "not measured this iteration",
//!   are left out).
//!
//! A file is `events.out.tfevents.<seconds>.<host>.<pid>.qgail` (TensorBoard reads every file
//! of that prefix in a directory); a resumed run starts a new file whose steps continue.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::metrics::MetricsRow;

/// CRC-32C of `data`, bit by bit (the reference the table version is tested against).
#[cfg(test)]
fn crc32c_reference(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0x82f6_3b78
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

const fn crc_table() -> [u32; 256] {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 == 1 {
                (c >> 1) ^ 0x82f6_3b78
            } else {
                c >> 1
            };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
}

static CRC_TABLE: [u32; 256] = crc_table();

/// CRC-32C of `data`, a byte at a time from a table.
fn crc32c(data: &[u8]) -> u32 {
    !data.iter().fold(!0u32, |crc, &b| {
        CRC_TABLE[((crc ^ u32::from(b)) & 0xff) as usize] ^ (crc >> 8)
    })
}

fn masked(crc: u32) -> u32 {
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// A length-delimited field (wire type 2).
fn bytes_field(out: &mut Vec<u8>, field: u32, data: &[u8]) {
    varint(out, u64::from(field << 3 | 2));
    varint(out, data.len() as u64);
    out.extend_from_slice(data);
}

/// An `Event` with `wall_time`, `step` and either a `file_version` or scalar values.
fn event(
    wall_time: f64,
    step: i64,
    file_version: Option<&str>,
    scalars: &[(String, f32)],
) -> Vec<u8> {
    let mut e = Vec::new();
    varint(&mut e, 1 << 3 | 1); // wall_time: double
    e.extend_from_slice(&wall_time.to_le_bytes());
    varint(&mut e, 2 << 3); // step: varint (two's complement of an int64)
    varint(&mut e, step as u64);
    if let Some(v) = file_version {
        bytes_field(&mut e, 3, v.as_bytes());
    }
    if !scalars.is_empty() {
        let mut summary = Vec::new();
        for (tag, value) in scalars {
            let mut v = Vec::new();
            bytes_field(&mut v, 1, tag.as_bytes());
            varint(&mut v, 2 << 3 | 5); // simple_value: float
            v.extend_from_slice(&value.to_le_bytes());
            bytes_field(&mut summary, 1, &v);
        }
        bytes_field(&mut e, 5, &summary);
    }
    e
}

fn record(data: &[u8]) -> Vec<u8> {
    let len = (data.len() as u64).to_le_bytes();
    let mut r = Vec::with_capacity(data.len() + 16);
    r.extend_from_slice(&len);
    r.extend_from_slice(&masked(crc32c(&len)).to_le_bytes());
    r.extend_from_slice(data);
    r.extend_from_slice(&masked(crc32c(data)).to_le_bytes());
    r
}

/// The tag of each metrics column (TensorBoard groups tags by the part before `/`).
fn tag(column: &str) -> String {
    match column {
        "eval_return" => "eval/return".into(),
        "train_return" => "rollout/train_return".into(),
        "qfi" => "rollout/qfi".into(),
        c if c.starts_with("d_") || c.starts_with("disc") || c == "expert_reward" => {
            format!("discriminator/{c}")
        }
        c if c.ends_with("_s") => format!("time/{c}"),
        c if c.starts_with("expert_") => format!("selection/{c}"),
        c if c.starts_with("grad_norm") || c.starts_with("disc_max") => format!("grad_norm/{c}"),
        c => format!("ppo/{c}"),
    }
}

/// Writes a run's rows into one event file (see the module docs).
pub struct EventWriter {
    out: BufWriter<File>,
    pub path: PathBuf,
}

impl EventWriter {
    /// A new event file in `dir` (created if missing).
    pub fn create(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| {
            format!("cannot create the TensorBoard directory {}", dir.display())
        })?;
        let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH)?;
        let host = std::env::var("HOSTNAME").unwrap_or_else(|_| "localhost".into());
        let host: String = host
            .chars()
            .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
            .collect();
        let name = format!(
            "events.out.tfevents.{}.{host}.{}.qgail",
            now.as_secs(),
            std::process::id()
        );
        let path = dir.join(name);
        let file = File::create(&path)
            .with_context(|| format!("cannot create the event file {}", path.display()))?;
        let mut w = Self {
            out: BufWriter::new(file),
            path,
        };
        w.write(&event(now.as_secs_f64(), 0, Some("brain.Event:2"), &[]))?;
        Ok(w)
    }

    fn write(&mut self, event: &[u8]) -> Result<()> {
        self.out
            .write_all(&record(event))
            .and_then(|()| self.out.flush())
            .with_context(|| format!("writing the event file {}", self.path.display()))
    }

    /// The row's finite values (and the gradient-norm columns) at step `row.iteration`.
    pub fn write_row(&mut self, row: &MetricsRow, extra: &BTreeMap<String, f64>) -> Result<()> {
        let mut scalars = Vec::new();
        let value = serde_json::to_value(row)?;
        if let Some(map) = value.as_object() {
            for (k, v) in map {
                if k == "iteration" {
                    continue;
                }
                if let Some(x) = v.as_f64().filter(|x| x.is_finite()) {
                    scalars.push((tag(k), x as f32));
                }
            }
        }
        for (k, &x) in extra {
            if x.is_finite() {
                scalars.push((tag(&format!("grad_norm_{k}")), x as f32));
            }
        }
        let wall = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)?
            .as_secs_f64();
        self.write(&event(wall, row.iteration as i64, None, &scalars))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_matches_the_standard_check_value_and_the_reference() {
        // The CRC-32C check value of "123456789" (RFC 3720, appendix B.4).
        assert_eq!(crc32c(b"123456789"), 0xe306_9283);
        for n in [0usize, 1, 7, 64, 1000] {
            let data: Vec<u8> = (0..n).map(|i| (i * 131 % 251) as u8).collect();
            assert_eq!(crc32c(&data), crc32c_reference(&data));
        }
    }

    /// Read the records back, checking both CRCs, as TensorBoard's reader does.
    fn records(bytes: &[u8]) -> Vec<Vec<u8>> {
        let mut out = Vec::new();
        let mut at = 0;
        while at < bytes.len() {
            let len = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
            let c = u32::from_le_bytes(bytes[at + 8..at + 12].try_into().unwrap());
            assert_eq!(c, masked(crc32c_reference(&bytes[at..at + 8])));
            let data = &bytes[at + 12..at + 12 + len];
            let c = u32::from_le_bytes(bytes[at + 12 + len..at + 16 + len].try_into().unwrap());
            assert_eq!(c, masked(crc32c_reference(data)));
            out.push(data.to_vec());
            at += 16 + len;
        }
        out
    }

    #[test]
    fn rows_become_framed_events_with_their_finite_values() {
        let dir = tempfile::tempdir().unwrap();
        let mut w = EventWriter::create(dir.path()).unwrap();
        let row = MetricsRow {
            iteration: 3,
            train_return: 12.5,
            eval_return: f64::NAN,
            ..Default::default()
        };
        w.write_row(&row, &BTreeMap::from([("var".to_string(), 0.25)]))
            .unwrap();
        let bytes = std::fs::read(&w.path).unwrap();
        let recs = records(&bytes);
        assert_eq!(recs.len(), 2);
        assert!(recs[0].windows(13).any(|s| s == b"brain.Event:2"));
        let e = &recs[1];
        // step = 3 follows the 8-byte wall time.
        assert_eq!(&e[9..11], &[0x10, 3]);
        let has = |tag: &str, v: f32| {
            let mut want = vec![0x0a, tag.len() as u8];
            want.extend_from_slice(tag.as_bytes());
            want.push(0x15);
            want.extend_from_slice(&v.to_le_bytes());
            e.windows(want.len()).any(|s| s == want.as_slice())
        };
        assert!(has("rollout/train_return", 12.5));
        assert!(has("grad_norm/grad_norm_var", 0.25));
        assert!(!e.windows(11).any(|s| s == b"eval/return"));
    }
}
