//! Helpers shared by the guard tests (a module, not a test binary of its own).
#![allow(dead_code)] // each test binary uses some of them

use std::process::{Command, Output};

/// Run the `qgail` binary in the crate root with extra environment variables.
pub fn qgail_env(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_qgail"));
    c.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    for (k, v) in envs {
        c.env(k, v);
    }
    c.output().expect("run qgail")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// An `.npy` with the given header fields and raw data (version 1.0, unpadded).
pub fn npy(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(dict.len() as u16 + 1).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out.push(b'\n');
    out.extend_from_slice(data);
    out
}

/// Exit 2 and exactly one stderr line containing every piece of `wanted`; returns it.
pub fn one_line_error(o: &Output, wanted: &[&str]) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for w in wanted {
        assert!(err.contains(w), "missing `{w}` in: {err}");
    }
    err
}
