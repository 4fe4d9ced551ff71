//! `qgail._native`: the compiled core of the `qgail` Python package (PyO3, abi3).
//!
//! - [`circuit`]: `Circuit` (values, VJPs, Jacobians, OpenQASM) over numpy arrays;
//! - [`env`], [`vec_env`]: Rust environments behind the Gymnasium step API;
//! - [`py_env`]: a Python (Gymnasium) environment registered as a qgail task;
//! - [`runs`]: training, trained runs and expert files (the only file that uses the
//!   training library).
//!
//! The Python modules in `qgail/` wrap these into the public API (`docs/python.md`).

use pyo3::prelude::*;

// mimalloc for the extension's own (Rust) allocations, as in the `qgail` binary: the circuit's
// recorded VJP and candle's tensors allocate large and many small buffers per call, and
// glibc returned the large ones to the system after every call (page faults and clearing on
// the next). Python's objects keep Python's allocator; a buffer is always freed by the
// allocator that made it.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

mod arrays;
mod circuit;
mod env;
mod errors;
mod py_env;
mod runs;
mod vec_env;

#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<circuit::PyCircuit>()?;
    m.add_class::<env::NativeEnv>()?;
    m.add_class::<vec_env::NativeVecEnv>()?;
    m.add_class::<runs::NativeRun>()?;
    m.add_function(wrap_pyfunction!(runs::train, m)?)?;
    m.add_function(wrap_pyfunction!(runs::finetune, m)?)?;
    m.add_function(wrap_pyfunction!(runs::save_npz, m)?)?;
    m.add_function(wrap_pyfunction!(py_env::register_env, m)?)?;
    m.add_function(wrap_pyfunction!(py_env::unregister_env, m)?)?;
    let ids: Vec<&str> = qgail_core::tasks::ids();
    m.add("TASK_IDS", ids)?;
    m.add("PRESETS", qgail_core::presets::names())?;
    m.add("DEFAULT_PRESET", qgail_core::presets::DEFAULT)?;
    Ok(())
}
