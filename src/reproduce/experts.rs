//! The experts study (`qgail reproduce experts`): the paper's claims about the experts
//! themselves (section 5.1, appendices C and E) need expert trainings on the reporting seeds,
//! not imitators. Each cell is one `qgail expert` configuration, run on every reporting
//! seed into `runs/<id>/expert.npz`; its summary `runs/<id>/expert.json` marks the job
//! finished. The rows are [`super::claims_experts`].

use std::path::{Path, PathBuf};

pub use super::job::{npz, ExpertJob};
use super::job::{Job, JobKind};
use super::variant::Variant;

/// One `qgail expert` configuration of the study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpertCell {
    /// Part of the job id (`expert__<name>__s<seed>`).
    pub name: &'static str,
    /// The task id (`--env`).
    pub env: &'static str,
    /// The expert algorithm (`--algo`).
    pub algo: &'static str,
    /// `--set` overrides of the expert's preset.
    pub sets: &'static [&'static str],
    /// `--env-set` reward options of the sensor task it trains on (eq 33).
    pub env_set: &'static [&'static str],
    /// `--set` overrides that shorten a quick job (`--quick`) to seconds.
    pub quick: &'static [&'static str],
    /// The claims of docs/results/claims.md whose rows read this cell.
    pub claims: &'static str,
}

const PPO_QUICK: &[&str] = &["total_timesteps=4096"];
const DQN_QUICK: &[&str] = &["total_timesteps=2000"];
const A3C_QUICK: &[&str] = &["iterations=2"];

/// The cells, one per arm of a claim (their measured cost: `super::cost`).
pub const CELLS: [ExpertCell; 8] = [
    ExpertCell {
        name: "cartpole-ppo",
        env: "CartPole-v1",
        algo: "ppo",
        sets: &[],
        env_set: &[],
        quick: PPO_QUICK,
        claims: "C6",
    },
    ExpertCell {
        name: "acrobot-ppo",
        env: "Acrobot-v1",
        algo: "ppo",
        sets: &[],
        env_set: &[],
        quick: PPO_QUICK,
        claims: "C7",
    },
    // PPO with its CartPole settings on MountainCar, at the DQN expert's budget.
    ExpertCell {
        name: "mountaincar-ppo",
        env: "MountainCar-v0",
        algo: "ppo",
        sets: &["total_timesteps=120000"],
        env_set: &[],
        quick: PPO_QUICK,
        claims: "C8",
    },
    ExpertCell {
        name: "mountaincar-dqn",
        env: "MountainCar-v0",
        algo: "dqn",
        sets: &[],
        env_set: &[],
        quick: DQN_QUICK,
        claims: "C9",
    },
    ExpertCell {
        name: "mountaincar-dqn-paper",
        env: "MountainCar-v0",
        algo: "dqn",
        sets: &["preset=paper"],
        env_set: &[],
        quick: DQN_QUICK,
        claims: "C105",
    },
    ExpertCell {
        name: "dephasing-a3c-paper",
        env: "sensor-dephasing",
        algo: "a3c-ppo",
        sets: &["preset=paper"],
        env_set: &[],
        quick: A3C_QUICK,
        claims: "C5, C106",
    },
    // Eq 33 without its amplification: every step's reward × 1 instead of × 10.
    ExpertCell {
        name: "dephasing-a3c-paper-scale1",
        env: "sensor-dephasing",
        algo: "a3c-ppo",
        sets: &["preset=paper"],
        env_set: &["reward_scale=1"],
        quick: A3C_QUICK,
        claims: "C4",
    },
    ExpertCell {
        name: "emission-a3c-paper",
        env: "sensor-emission",
        algo: "a3c-ppo",
        sets: &["preset=paper"],
        env_set: &[],
        quick: A3C_QUICK,
        claims: "C5, C107",
    },
];

/// The summary `qgail expert` writes beside `expert.npz` once it has recorded.
pub fn summary_path(dir: &Path) -> PathBuf {
    dir.join("expert.json")
}

/// The job id of `cell` on `seed`.
pub fn job_id(cell: &ExpertCell, seed: u64) -> String {
    format!("expert__{}__s{seed}", cell.name)
}

/// Every cell on every seed; quick jobs shortened.
pub fn jobs(seeds: &[u64], quick: bool) -> Vec<Job> {
    let mut out = Vec::new();
    for cell in &CELLS {
        let mut sets: Vec<String> = cell.sets.iter().map(|s| s.to_string()).collect();
        if quick {
            sets.extend(cell.quick.iter().map(|s| s.to_string()));
        }
        for &seed in seeds {
            out.push(Job {
                id: job_id(cell, seed),
                variant: Variant {
                    preset: "expert".into(),
                    name: cell.name.into(),
                    sets: Vec::new(),
                },
                seed,
                kind: JobKind::Expert(ExpertJob {
                    env: cell.env.into(),
                    algo: cell.algo.into(),
                    sets: sets.clone(),
                    env_set: cell.env_set.iter().map(|s| s.to_string()).collect(),
                }),
            });
        }
    }
    out.sort();
    out
}

/// Whether expert job `id` has recorded: its summary beside the `.npz` reads as JSON (it
/// is written last, atomically, so an interrupted job has none and runs again).
pub fn finished(out: &Path, id: &str) -> bool {
    read_summary(&out.join("runs").join(id)).is_some()
}

/// The summary of the expert recorded in `dir`, if there is one that reads.
pub fn read_summary(dir: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(summary_path(dir)).ok()?;
    serde_json::from_str(&text).ok()
}

/// The cell of an expert job (by the variant's name).
pub fn cell_of(job: &Job) -> Option<&'static ExpertCell> {
    match job.kind {
        JobKind::Expert(_) => CELLS.iter().find(|c| c.name == job.variant.name),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_name_their_cell_and_seed_and_run_qgail_expert() {
        let j = jobs(&[1000, 1001], false);
        assert_eq!(j.len(), CELLS.len() * 2);
        let dqn = j
            .iter()
            .find(|j| j.id == "expert__mountaincar-dqn-paper__s1001")
            .unwrap();
        let line = dqn.command_line(
            "qgail",
            &super::super::presets::Presets::BuiltIn,
            "st".as_ref(),
        );
        assert_eq!(
            line,
            "qgail expert --env MountainCar-v0 --algo dqn --seed 1001 --out st/runs/expert__mountaincar-dqn-paper__s1001/expert.npz --set preset=paper --quiet"
        );
        assert_eq!(cell_of(dqn).unwrap().claims, "C105");
        let quick = jobs(&[0], true);
        let JobKind::Expert(e) = &quick
            .iter()
            .find(|j| j.id == "expert__dephasing-a3c-paper__s0")
            .unwrap()
            .kind
        else {
            panic!("an expert job");
        };
        assert_eq!(e.sets, ["preset=paper", "iterations=2"]);
    }

    #[test]
    fn a_job_is_finished_once_its_summary_reads() {
        let dir = tempfile::tempdir().unwrap();
        let id = "expert__cartpole-ppo__s0";
        assert!(!finished(dir.path(), id));
        let run = dir.path().join("runs").join(id);
        std::fs::create_dir_all(&run).unwrap();
        std::fs::write(summary_path(&run), "{\"mean_return\": 5").unwrap();
        assert!(!finished(dir.path(), id), "a torn summary is not finished");
        std::fs::write(summary_path(&run), "{\"mean_return\": 500.0}").unwrap();
        assert!(finished(dir.path(), id));
    }
}
