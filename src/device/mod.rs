//! From a trained policy to a (noisy) device: the robustness study of a QC or CQC run's
//! return against noise strength and shots ([`robustness`], drawn by [`plot_robustness`]),
//! on the library's reopened run ([`QuantumRun`], [`QuantumRun::noisy`]); `docs/noise.md`.

mod plot;
mod random;
mod study;

pub use plot::plot_robustness;
pub use qgail_core::gail::quantum_run::QuantumRun;
pub use random::RandomPolicy;
pub use study::{level, robustness, Level, NoiseFamily, RobustnessTable, StudyOptions};
