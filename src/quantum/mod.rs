//! Batched state-vector simulator of the paper's variational circuit (eq 1–5, 21).
