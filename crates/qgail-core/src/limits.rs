//! Bounds on sizes that come from input (files, flags, configs), checked *before* anything
//! is allocated, so that a small input can never abort the process by asking for terabytes.
//!
//! - Memory: one budget per allocation, `QGAIL_MAX_ALLOC_MB` mebibytes (default
//!   [`DEFAULT_MAX_ALLOC_MB`] = 4096, i.e. 4 GiB). Every buffer whose length comes from input
//!   (an `.npz` array, the steps T/Δt of the sensor, a circuit's parameter vector or state
//!   batch, episodes, batches) is checked with [`check_alloc`] against it; where a caller
//!   checks a working set (several buffers of the same length at once) its doc says so.
//! - Threads: at most `QGAIL_MAX_THREADS` (default [`DEFAULT_MAX_THREADS`]), [`check_threads`]
//!   (a config's `threads`) and [`check_rayon_env`] (`RAYON_NUM_THREADS`).
//!
//! A failed check is one line naming the field, what it asks for, the limit and the variable
//! that raises it. The budget is read from the environment once per process;
//! [`set_max_alloc_bytes`] overrides it (for tests and embedding programs).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use thiserror::Error;

/// Environment variable holding the per-allocation budget in MiB.
pub const MAX_ALLOC_ENV: &str = "QGAIL_MAX_ALLOC_MB";
/// Budget per allocation when `QGAIL_MAX_ALLOC_MB` is unset, in MiB.
pub const DEFAULT_MAX_ALLOC_MB: u64 = 4096;
/// Environment variable holding the thread limit.
pub const MAX_THREADS_ENV: &str = "QGAIL_MAX_THREADS";
/// Thread limit when `QGAIL_MAX_THREADS` is unset.
pub const DEFAULT_MAX_THREADS: usize = 1024;

const MIB: u64 = 1 << 20;

/// A size from input is over its limit, or is not a size at all.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LimitError {
    #[error("{field} = {count} would allocate {} ({count} × {each} bytes), over the limit of {} per allocation; if the machine has the memory, raise it with {MAX_ALLOC_ENV}=<MiB>", human(*bytes), human(*limit as f64))]
    Alloc {
        field: String,
        count: f64,
        each: usize,
        bytes: f64,
        limit: u64,
    },
    #[error("{field} = {count} is over the limit of {limit} threads; raise it with {MAX_THREADS_ENV}=<n>")]
    Threads {
        field: String,
        count: usize,
        limit: usize,
    },
    #[error("{field}: {reason}")]
    Invalid { field: String, reason: String },
}

static OVERRIDE: AtomicU64 = AtomicU64::new(0);

fn from_env(var: &str, default: u64) -> Result<u64, String> {
    match std::env::var(var) {
        Err(_) => Ok(default),
        Ok(s) => s
            .trim()
            .parse::<u64>()
            .ok()
            .filter(|&v| v > 0)
            .ok_or_else(|| format!("`{s}` is not a positive whole number")),
    }
}

fn env_budget() -> Result<u64, LimitError> {
    static BUDGET: OnceLock<Result<u64, String>> = OnceLock::new();
    BUDGET
        .get_or_init(|| {
            from_env(MAX_ALLOC_ENV, DEFAULT_MAX_ALLOC_MB).map(|mb| mb.saturating_mul(MIB))
        })
        .clone()
        .map_err(|reason| LimitError::Invalid {
            field: MAX_ALLOC_ENV.into(),
            reason,
        })
}

/// The budget per allocation in bytes ([`set_max_alloc_bytes`], else `QGAIL_MAX_ALLOC_MB`,
/// else the default). An unreadable `QGAIL_MAX_ALLOC_MB` is an error naming it.
pub fn max_alloc_bytes() -> Result<u64, LimitError> {
    match OVERRIDE.load(Ordering::Relaxed) {
        0 => env_budget(),
        b => Ok(b),
    }
}

/// Override the budget for this process (0 restores `QGAIL_MAX_ALLOC_MB` / the default).
pub fn set_max_alloc_bytes(bytes: u64) {
    OVERRIDE.store(bytes, Ordering::Relaxed);
}

/// Check that `count` items of `each` bytes fit the budget; returns `count` as `usize`.
/// `count` is an `f64` so that products of sizes and ratios such as T/Δt never overflow
/// before they are checked; it must be a finite whole number ≥ 0.
pub fn check_alloc(field: &str, count: f64, each: usize) -> Result<usize, LimitError> {
    if !(count.is_finite() && count >= 0.0) {
        return Err(LimitError::Invalid {
            field: field.into(),
            reason: format!("{count} is not a size (must be finite and ≥ 0)"),
        });
    }
    let limit = max_alloc_bytes()?;
    let bytes = count * each as f64;
    if bytes > limit as f64 || count > usize::MAX as f64 {
        return Err(LimitError::Alloc {
            field: field.into(),
            count,
            each,
            bytes,
            limit,
        });
    }
    Ok(count as usize)
}

/// [`check_alloc`] for a byte count (e.g. a file about to be read whole).
pub fn check_bytes(field: &str, bytes: u64) -> Result<usize, LimitError> {
    check_alloc(field, bytes as f64, 1)
}

/// Read a whole file whose size is first checked against the budget; a file over it is
/// an `io::Error` carrying the [`LimitError`]'s line.
pub fn read_file(path: &std::path::Path) -> std::io::Result<Vec<u8>> {
    let size = std::fs::metadata(path)?.len();
    check_bytes("the file's size", size).map_err(|e| std::io::Error::other(e.to_string()))?;
    std::fs::read(path)
}

/// [`read_file`] of a UTF-8 text file.
pub fn read_text(path: &std::path::Path) -> std::io::Result<String> {
    String::from_utf8(read_file(path)?)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))
}

/// The thread limit (`QGAIL_MAX_THREADS`, else the default).
pub fn max_threads() -> Result<usize, LimitError> {
    static THREADS: OnceLock<Result<u64, String>> = OnceLock::new();
    THREADS
        .get_or_init(|| from_env(MAX_THREADS_ENV, DEFAULT_MAX_THREADS as u64))
        .clone()
        .map(|n| n.min(usize::MAX as u64) as usize)
        .map_err(|reason| LimitError::Invalid {
            field: MAX_THREADS_ENV.into(),
            reason,
        })
}

/// Check a requested thread count (0, "as many as cores", always passes).
pub fn check_threads(field: &str, count: usize) -> Result<usize, LimitError> {
    let limit = max_threads()?;
    if count > limit {
        return Err(LimitError::Threads {
            field: field.into(),
            count,
            limit,
        });
    }
    Ok(count)
}

/// `RAYON_NUM_THREADS`, the size of rayon's global pool, checked against the thread limit
/// like a config's `threads` (an unparsable value is left to rayon, which ignores it).
/// Call it before the global pool is first used.
pub fn check_rayon_env() -> Result<(), LimitError> {
    if let Some(n) = std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
    {
        check_threads("RAYON_NUM_THREADS", n)?;
    }
    Ok(())
}

/// Bytes in binary units, three significant figures (`1.50 GiB`).
fn human(bytes: f64) -> String {
    let units = ["bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = bytes;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{v} bytes")
    } else {
        format!("{v:.3} {}", units[u])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn human_units() {
        assert_eq!(human(512.0), "512 bytes");
        assert_eq!(human(1536.0), "1.500 KiB");
        assert_eq!(human(4096.0 * MIB as f64), "4.000 GiB");
    }

    #[test]
    fn sizes_within_and_beyond_the_default_budget() {
        // The default budget, unless the environment of this test process sets one.
        if std::env::var(MAX_ALLOC_ENV).is_ok() {
            return;
        }
        assert_eq!(check_alloc("n", 1000.0, 8), Ok(1000));
        let e = check_alloc("`observations` elements", 4e11, 8).unwrap_err();
        assert_eq!(
            e.to_string(),
            "`observations` elements = 400000000000 would allocate 2.910 TiB \
             (400000000000 × 8 bytes), over the limit of 4.000 GiB per allocation; \
             if the machine has the memory, raise it with QGAIL_MAX_ALLOC_MB=<MiB>"
        );
        assert!(check_alloc("x", f64::INFINITY, 1)
            .unwrap_err()
            .to_string()
            .contains("is not a size"));
        assert!(check_alloc("x", -1.0, 1).is_err());
        assert_eq!(check_threads("threads", 8), Ok(8));
        assert_eq!(
            check_threads("threads", 100_000).unwrap_err().to_string(),
            "threads = 100000 is over the limit of 1024 threads; raise it with QGAIL_MAX_THREADS=<n>"
        );
    }
}
