//! The `qgail` application on the [`qgail_core`] library: everything that is not the
//! library itself (dependencies point downwards only, and nothing in `qgail_core` knows
//! of this crate).
//!
//! - [`cli`]: the `qgail` command line (parses, calls the library, prints; nothing imports it).
//! - [`reproduce`]: the paper's figures and claims from one command (plan, executors, collect).
//! - [`device`]: a trained quantum policy exported, evaluated under noise, robustness study.
//! - [`plot`]: every PNG (learning curves, the paper's figures), with an embedded font.

pub mod cli;
pub mod device;
pub mod plot;
pub mod reproduce;
