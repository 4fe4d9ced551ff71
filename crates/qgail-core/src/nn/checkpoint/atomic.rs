//! Atomic writes: a reader (or a run killed mid-write) never sees half a file. The library's
//! one writer of files is [`crate::output::write`]; checkpoints use it under this name.

pub use crate::output::write as write_atomic;
