//! The robustness study of a trained QC/CQC run: its mean return (final QFI for the sensor)
//! under gate noise of growing strength with exact expectations, and under finite shots
//! with noiseless gates, beside the noiseless and the random-policy levels.
//!
//! Every point evaluates the same episodes (the same seed, so the same initial states) with
//! the run's own evaluation rule (`eval_deterministic`); the random policy samples its
//! actions. The error of each mean is the standard error over episodes.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Result};
use serde::Serialize;

use super::random::RandomPolicy;
use qgail_core::gail::quantum_run::QuantumRun;
use qgail_core::gail::trained::final_eval_seed;
use qgail_core::noise::{Method, NoiseError, NoiseModel, Rates, Simulation};
use qgail_core::policy::Policy;
use qgail_core::rl::episodes::Episode;

/// Which channel the strength p sets (the others are off).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseFamily {
    /// `depolarizing:p` after every gate.
    Depolarizing,
    /// `amplitude-damping:p` after every gate.
    AmplitudeDamping,
    /// `readout:p`: every measured bit flips with probability p.
    Readout,
}

impl NoiseFamily {
    pub fn parse(text: &str) -> Result<Self, NoiseError> {
        match text.trim() {
            "depolarizing" => Ok(Self::Depolarizing),
            "amplitude-damping" => Ok(Self::AmplitudeDamping),
            "readout" => Ok(Self::Readout),
            t => Err(NoiseError::Invalid(format!(
                "noise family `{t}`: expected depolarizing, amplitude-damping or readout"
            ))),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Depolarizing => "depolarizing",
            Self::AmplitudeDamping => "amplitude-damping",
            Self::Readout => "readout",
        }
    }

    /// The model of strength `p` (validated: p in [0, 1]).
    pub fn model(self, p: f64) -> Result<NoiseModel, NoiseError> {
        let (off, on) = (Rates::uniform(0.0), Rates::uniform(p));
        match self {
            Self::Depolarizing => NoiseModel::new(on, off, 0.0),
            Self::AmplitudeDamping => NoiseModel::new(off, on, 0.0),
            Self::Readout => NoiseModel::new(off, off, p),
        }
    }
}

/// What [`robustness`] sweeps.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyOptions {
    /// Noise strengths p in [0, 1], evaluated with exact expectations.
    pub strengths: Vec<f64>,
    /// Shot counts ≥ 1 per measurement basis, evaluated with noiseless gates.
    pub shots: Vec<u64>,
    /// Episodes per point (default: the run's `final_eval_episodes`).
    pub episodes: Option<usize>,
    /// Seed of the episodes (default: the run's final-evaluation seed).
    pub seed: Option<u64>,
    pub family: NoiseFamily,
    /// Density matrix (exact) or trajectories for the strength sweep.
    pub method: Method,
    /// Seed of trajectories and shots.
    pub noise_seed: u64,
}

impl Default for StudyOptions {
    fn default() -> Self {
        Self {
            strengths: vec![0.001, 0.003, 0.01, 0.03, 0.1, 0.3],
            shots: vec![10, 30, 100, 300, 1000, 10000],
            episodes: None,
            seed: None,
            family: NoiseFamily::Depolarizing,
            method: Method::DensityMatrix,
            noise_seed: 0,
        }
    }
}

/// One evaluated point: its x (strength or shots; NaN for a level) and the mean of the
/// episodes' metric with its standard error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Level {
    pub x: f64,
    pub mean: f64,
    pub std_err: f64,
}

/// The study's result (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RobustnessTable {
    pub env: String,
    /// `return` or `final QFI`.
    pub metric: String,
    pub family: NoiseFamily,
    pub episodes: usize,
    pub noiseless: Level,
    pub random: Level,
    pub vs_strength: Vec<Level>,
    pub vs_shots: Vec<Level>,
}

impl RobustnessTable {
    /// `sweep,x,mean,std_err` rows: `noiseless`, `random`, then the two sweeps.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("sweep,x,mean,std_err\n");
        let mut row = |name: &str, l: &Level| {
            let x = if l.x.is_nan() {
                String::new()
            } else {
                l.x.to_string()
            };
            let _ = writeln!(s, "{name},{x},{},{}", l.mean, l.std_err);
        };
        row("noiseless", &self.noiseless);
        row("random", &self.random);
        let family = self.family.name();
        self.vs_strength.iter().for_each(|l| row(family, l));
        self.vs_shots.iter().for_each(|l| row("shots", l));
        s
    }
}

/// Per-episode metric: the final QFI where the task reports one, else the return.
pub fn level(x: f64, eps: &[Episode]) -> Level {
    let v: Vec<f64> = eps
        .iter()
        .map(|e| e.final_qfi().unwrap_or_else(|| e.total_reward()))
        .collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    Level {
        x,
        mean,
        std_err: (var / n).sqrt(),
    }
}

/// Run the study on the run in `run_dir`; `on_point` sees each point as it is done
/// (`noiseless`, `random`, `depolarizing p=…`, `shots=…`).
pub fn robustness(
    run_dir: &Path,
    opts: &StudyOptions,
    on_point: &mut dyn FnMut(&str, &Level),
) -> Result<RobustnessTable> {
    let qr = QuantumRun::open(run_dir)?;
    let cfg = &qr.run.cfg;
    let episodes = opts.episodes.unwrap_or(cfg.final_eval_episodes);
    if episodes == 0 {
        bail!(qgail_core::failure::BadInput::new(
            "episodes must be at least 1"
        ));
    }
    let seed = opts.seed.unwrap_or_else(|| final_eval_seed(cfg));
    let det = cfg.eval_deterministic;
    let exact = Simulation::density_matrix()
        .with_method(opts.method)?
        .with_seed(opts.noise_seed);
    // Validate every point before the first (possibly long) evaluation.
    let models: Vec<NoiseModel> = opts
        .strengths
        .iter()
        .map(|&p| opts.family.model(p))
        .collect::<Result<_, _>>()?;
    let sims: Vec<Simulation> = opts
        .shots
        .iter()
        .map(|&s| {
            Simulation::density_matrix()
                .with_shots(s)
                .map(|m| m.with_seed(opts.noise_seed))
        })
        .collect::<Result<_, _>>()?;
    let mut eval = |name: String, x: f64, policy: &dyn Policy, det: bool| -> Result<Level> {
        let l = level(x, &qr.episodes(policy, episodes, seed, det)?);
        on_point(&name, &l);
        Ok(l)
    };
    let noiseless = eval("noiseless".into(), f64::NAN, qr.run.policy.as_ref(), det)?;
    let space = qgail_core::tasks::task(&cfg.env)?.action_space();
    let random = eval("random".into(), f64::NAN, &RandomPolicy::new(space), false)?;
    let mut vs_strength = Vec::new();
    for (&p, model) in opts.strengths.iter().zip(models) {
        let name = format!("{} p={p}", opts.family.name());
        vs_strength.push(eval(name, p, &qr.noisy(model, exact), det)?);
    }
    let mut vs_shots = Vec::new();
    for (&s, sim) in opts.shots.iter().zip(sims) {
        let policy = qr.noisy(NoiseModel::ideal(), sim);
        vs_shots.push(eval(format!("shots={s}"), s as f64, &policy, det)?);
    }
    let metric = if qgail_core::tasks::is_sensor(&cfg.env) {
        "final QFI"
    } else {
        "return"
    };
    Ok(RobustnessTable {
        env: cfg.env.clone(),
        metric: metric.into(),
        family: opts.family,
        episodes,
        noiseless,
        random,
        vs_strength,
        vs_shots,
    })
}
