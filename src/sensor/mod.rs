//! Noisy quantum sensor: Lindblad evolution, exact QFI, GRAPE (eq 25–37).
