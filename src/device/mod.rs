//! From a trained policy to a (noisy) device: a QC or CQC run reopened as its circuit and
//! read-out ([`QuantumRun`]), evaluated under a noise model ([`QuantumRun::noisy`]), and the
//! robustness study of its return against noise strength and shots ([`robustness`],
//! drawn by [`plot_robustness`]). Sits above `gail` (it reopens runs); `docs/noise.md`.

mod plot;
mod random;
mod run;
mod study;

pub use plot::plot_robustness;
pub use random::RandomPolicy;
pub use run::{evaluate, final_eval_seed, NotQuantum, QuantumRun};
pub use study::{robustness, Level, NoiseFamily, RobustnessTable, StudyOptions};
