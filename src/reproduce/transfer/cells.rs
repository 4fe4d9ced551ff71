//! The transfer study's cells and jobs: for each preset, tuning seed and noise strength p,
//! the noiselessly trained parent (a preset job), its fine-tuning under the noise model (b)
//! and a run trained from scratch under it (c); the shot budgets S only change the
//! evaluations ([`super::measure`]) and what each execution is charged.

use std::path::Path;

use anyhow::Result;

use super::TransferOptions;
use crate::reproduce::plan::{FinetuneOf, Job, JobKind, Variant};

/// The three arms of a cell (the (a), (b), (c)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Arm {
    /// (a) the noiseless parent evaluated on the noisy device.
    Transferred,
    /// (b) the parent fine-tuned on the device for K iterations.
    FineTuned,
    /// (c) trained from scratch on the device with the budget of (a) + (b).
    Scratch,
}

impl Arm {
    pub const ALL: [Arm; 3] = [Arm::Transferred, Arm::FineTuned, Arm::Scratch];

    /// The arm's name in file names, tables and the figure's legend.
    pub fn name(self) -> &'static str {
        match self {
            Arm::Transferred => "transferred",
            Arm::FineTuned => "fine-tuned",
            Arm::Scratch => "from scratch",
        }
    }

    fn file_name(self) -> &'static str {
        match self {
            Arm::Scratch => "scratch",
            a => a.name(),
        }
    }
}

/// One (preset, noise strength, seed): the runs of its three arms.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    pub preset: String,
    /// Depolarizing rate after every gate.
    pub p: f64,
    pub seed: u64,
}

/// The noise model of strength `p` with the study's readout error, in the `--noise` grammar.
pub fn noise_model(p: f64, readout: f64) -> String {
    if readout > 0.0 {
        format!("depolarizing:{p},readout:{readout}")
    } else {
        format!("depolarizing:{p}")
    }
}

impl Cell {
    /// The cell's noise model.
    pub fn noise(&self, opts: &TransferOptions) -> String {
        noise_model(self.p, opts.readout)
    }

    /// The noiseless parent: the preset itself (its iterations overridden only by a smoke
    /// run's `--parent-iterations`).
    pub fn parent(&self, opts: &TransferOptions) -> Job {
        let mut variant = Variant::preset(&self.preset);
        if let Some(n) = opts.parent_iterations {
            variant.sets.push(format!("iterations={n}"));
        }
        Job {
            id: variant.job_id(self.seed),
            variant,
            seed: self.seed,
            kind: JobKind::Train,
        }
    }

    /// The overrides both noisy arms share: their final evaluation's episodes and the
    /// study's `noisy_sets`.
    fn shared_sets(&self, opts: &TransferOptions) -> Vec<String> {
        let mut v = vec![format!(
            "final_eval_episodes={}",
            opts.episodes_for(&self.preset)
        )];
        v.extend(opts.noisy_sets.iter().cloned());
        v
    }

    /// (b): `qgail finetune` of the parent for K iterations, exact density-matrix gradient.
    pub fn finetuned(&self, opts: &TransferOptions) -> Job {
        let name = format!("finetune-p{}-K{}", self.p, opts.iterations);
        let variant = Variant {
            preset: self.preset.clone(),
            name,
            sets: Vec::new(),
        };
        Job {
            id: variant.job_id(self.seed),
            variant,
            seed: self.seed,
            kind: JobKind::Finetune(FinetuneOf {
                parent: self.parent(opts).id,
                noise: self.noise(opts),
                iterations: opts.iterations,
                sets: self.shared_sets(opts),
            }),
        }
    }

    /// (c): the paper's algorithm from scratch under the noise model (no warm start), stopped
    /// by its device budget of `budget` circuit executions (`None` before (a) and (b) have
    /// run: the plan's placeholder), at most the preset's iterations (or
    /// `--scratch-iterations`).
    pub fn scratch(&self, opts: &TransferOptions, budget: Option<u64>) -> Job {
        let mut sets = vec![format!("policy.noise=\"{}\"", self.noise(opts))];
        sets.extend(self.shared_sets(opts));
        if let Some(n) = opts.scratch_iterations {
            sets.push(format!("iterations={n}"));
        }
        sets.push(match budget {
            Some(b) => format!("budget_circuits={b}"),
            None => "budget_circuits=<(a)+(b)>".into(),
        });
        let name = format!("scratch-p{}-K{}", self.p, opts.iterations);
        let variant = Variant::without_warm_start(&self.preset, &name, &sets);
        Job {
            id: variant.job_id(self.seed),
            variant,
            seed: self.seed,
            kind: JobKind::Train,
        }
    }

    /// The run of `arm` (the parent's for (a)).
    pub fn run_id(&self, arm: Arm, opts: &TransferOptions) -> String {
        match arm {
            Arm::Transferred => self.parent(opts).id,
            Arm::FineTuned => self.finetuned(opts).id,
            Arm::Scratch => self.scratch(opts, None).id,
        }
    }

    /// The file of `arm`'s evaluation with `shots` (under the study's `evals/`).
    pub fn eval_file(&self, arm: Arm, shots: u64, opts: &TransferOptions) -> String {
        format!(
            "{}__{}__p{}__S{shots}__K{}__s{}.json",
            arm.file_name(),
            self.preset,
            self.p,
            opts.iterations,
            self.seed
        )
    }
}

/// Every cell of the study, presets outermost.
pub fn cells(opts: &TransferOptions) -> Vec<Cell> {
    let mut out = Vec::new();
    for preset in &opts.presets {
        for &p in &opts.strengths {
            for &seed in &opts.seeds {
                out.push(Cell {
                    preset: preset.clone(),
                    p,
                    seed,
                });
            }
        }
    }
    out
}

/// (c)'s budget: the executions of (a)'s evaluations (the larger over the shot budgets, so
/// that (c) never gets less than (a) + (b) at any S) and of (b)'s fine-tuning.
pub fn scratch_budget(transferred: &[u64], finetuned: u64) -> u64 {
    transferred.iter().copied().max().unwrap_or(0) + finetuned
}

/// Seconds per iteration of training under noise with the exact density-matrix gradient at
/// the preset's own settings, one thread, on the 2-core development machine: CartPole and
/// Acrobot as `qgail reproduce transfer` measured them for `docs/results/transfer.md`
/// (about 7 and 200 s); the sensor's scaled from its noisy evaluation's cost per step
/// (`docs/noise.md`), never measured. `--noisy-set` reductions are not estimated.
const NOISY_SECONDS_PER_ITERATION: [(&str, f64); 3] = [
    ("cartpole_qgail", 8.0),
    ("acrobot_qgail", 200.0),
    ("sensor_dephasing_qgail", 2000.0),
];

/// Seconds per step of a noisy evaluation (density matrix, `docs/noise.md`) and the steps
/// of a typical episode.
const EVAL_COST: [(&str, f64, f64); 3] = [
    ("cartpole_qgail", 0.0005, 400.0),
    ("acrobot_qgail", 0.0047, 100.0),
    ("sensor_dephasing_qgail", 0.053, 50.0),
];

/// The estimated CPU seconds of a noisy job of `iterations` iterations on `preset`.
pub fn noisy_job_seconds(preset: &str, iterations: usize) -> f64 {
    let per = NOISY_SECONDS_PER_ITERATION
        .iter()
        .find(|(p, _)| *p == preset)
        .map_or(60.0, |(_, s)| *s);
    per * iterations as f64
}

/// The estimated CPU seconds of one evaluation of `episodes` episodes on `preset`.
pub fn eval_seconds(preset: &str, episodes: usize) -> f64 {
    let (per, steps) = EVAL_COST
        .iter()
        .find(|(p, ..)| *p == preset)
        .map_or((0.01, 100.0), |(_, s, n)| (*s, *n));
    per * steps * episodes as f64
}

/// The plan: every job and evaluation as a shell line ending in its estimated seconds.
pub fn plan_lines(opts: &TransferOptions, exe: &str, out: &Path) -> Result<Vec<(String, f64)>> {
    let configs = &opts.configs;
    let mut lines = Vec::new();
    let mut parents = Vec::new();
    for c in cells(opts) {
        let parent = c.parent(opts);
        if !parents.contains(&parent.id) {
            let est =
                crate::reproduce::cost::estimate_seconds(std::slice::from_ref(&parent), configs)?;
            lines.push((parent.command_line(exe, configs, out), est));
            parents.push(parent.id.clone());
        }
        let e = opts.episodes_for(&c.preset);
        let eval = |arm: Arm, shots: u64| {
            let flag = if shots == 0 {
                String::new()
            } else {
                format!(" --shots {shots}")
            };
            format!(
                "{exe} eval --run {} --noise {}{flag} --episodes {e}",
                out.join("runs").join(c.run_id(arm, opts)).display(),
                c.noise(opts)
            )
        };
        for s in opts.evaluated_shots() {
            lines.push((eval(Arm::Transferred, s), eval_seconds(&c.preset, e)));
        }
        let (b, sc) = (c.finetuned(opts), c.scratch(opts, None));
        let fixed = eval_seconds(&c.preset, 2 * e);
        let k = noisy_job_seconds(&c.preset, opts.iterations) + fixed;
        lines.push((b.command_line(exe, configs, out), k));
        // (c) stops at the budget of (a) + (b): about K + 1 iterations.
        let k1 = noisy_job_seconds(&c.preset, opts.iterations + 1) + fixed;
        lines.push((sc.command_line(exe, configs, out), k1));
        for arm in [Arm::FineTuned, Arm::Scratch] {
            for s in opts.evaluated_shots() {
                lines.push((eval(arm, s), eval_seconds(&c.preset, e)));
            }
        }
    }
    Ok(lines)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_names_its_three_runs_and_the_scratch_run_has_no_warm_start() {
        let opts = TransferOptions::default();
        let c = Cell {
            preset: "acrobot_qgail".into(),
            p: 0.1,
            seed: 2,
        };
        assert_eq!(c.parent(&opts).id, "acrobot_qgail__preset__s2");
        let b = c.finetuned(&opts);
        let f = b.finetune().unwrap();
        assert_eq!(f.parent, "acrobot_qgail__preset__s2");
        assert_eq!(f.noise, "depolarizing:0.1,readout:0.02");
        let sc = c.scratch(&opts, Some(1234));
        assert!(sc.variant.sets.contains(&"budget_circuits=1234".into()));
        assert!(sc.variant.sets.contains(&"bc.epochs=0".into()));
        assert_eq!(
            sc.id,
            c.scratch(&opts, None).id,
            "the id leaves out the budget"
        );
        assert_eq!(
            c.eval_file(Arm::Scratch, 100, &opts),
            "scratch__acrobot_qgail__p0.1__S100__K5__s2.json"
        );
        assert_eq!(scratch_budget(&[10, 30], 5), 35);
        assert_eq!(cells(&opts).len(), 3 * 3 * 3);
    }
}
