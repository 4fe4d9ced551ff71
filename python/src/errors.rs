//! The boundary between Rust errors and Python exceptions.
//!
//! Every error a user can cause becomes a Python exception whose text is the one line the
//! `qgail` command line prints after `error: ` (an `anyhow` error with its causes joined by
//! `: `), typed as Python users expect: `FileNotFoundError` for a missing file or run
//! directory, `RuntimeError` for a training run that diverged, `ValueError` for every bad
//! value. A panic inside the library is caught here too and becomes a `RuntimeError`
//! naming it as an internal error, so no call can abort the interpreter.

use std::fmt::Display;
use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError, PyValueError};
use pyo3::PyErr;

/// A `ValueError` with `e`'s message.
pub fn value_error(e: impl Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// An `anyhow` error as the CLI prints it (the error and its causes on one line), as the
/// exception its causes call for (see the module docs).
pub fn cli_error(e: anyhow::Error) -> PyErr {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        msg.push_str(&format!(": {cause}"));
    }
    let not_found = e.chain().any(|c| {
        c.is::<qgail_core::gail::run_dir::NotARunDir>()
            || c.downcast_ref::<std::io::Error>()
                .is_some_and(|io| io.kind() == std::io::ErrorKind::NotFound)
    });
    let diverged = e.chain().any(|c| {
        matches!(
            c.downcast_ref::<qgail_core::rl::RlError>(),
            Some(
                qgail_core::rl::RlError::Diverged { .. }
                    | qgail_core::rl::RlError::NonFinite { .. }
            )
        )
    });
    if not_found {
        PyFileNotFoundError::new_err(msg)
    } else if diverged {
        PyRuntimeError::new_err(msg)
    } else {
        PyValueError::new_err(msg)
    }
}

/// Run `f`, turning a panic into a `ValueError` instead of unwinding into Python.
pub fn guard<T>(f: impl FnOnce() -> Result<T, PyErr>) -> Result<T, PyErr> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(PyRuntimeError::new_err(format!(
                "internal error in qgail (please report it): {what}"
            )))
        }
    }
}
