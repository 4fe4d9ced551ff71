//! What drawing reads beyond a run's `config.toml`, `metrics.csv` and `summary.json`, and
//! what the evidence therefore records in its `references.json`: the experts' levels and
//! the state–action pairs the runs imitate (from the experts cache, absent on a fresh
//! clone), each sensor run's replayed evaluation
//! episode (from its checkpoint, which the evidence leaves out) and each run's largest
//! policy-group gradient norm per minibatch step (from its `grad_steps.csv`).
//!
//! Drawing from a study's folder computes these from those files; drawing from the evidence
//! reads the recorded values ([`Recorded`], attached to the runs by [`Recorded::attach`]),
//! so both draw the same pixels and the same `results.md`.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Result;
use serde::{Deserialize, Serialize};

use qgail_core::envs::Action;
use qgail_core::gail::config::GailConfig;
use qgail_core::gail::expert::{cached_name, expert_algo, is_cache_name};
use qgail_core::rl::episodes::{run_episodes, EpisodeOptions};

use super::collect::{Results, RunResult};
use super::plan::{load_preset, Job, Presets};

/// One deterministic evaluation episode of a run's reported policy: its controls, one row
/// per step, and its final QFI (none where the episode has none; NaN reads back as none).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    pub controls: Vec<Vec<f64>>,
    pub qfi: Option<f64>,
}

impl Replay {
    /// The episode of the policy in run folder `dir` (its checkpoint).
    pub fn of_run(dir: &Path) -> Result<Self> {
        let t = qgail_core::gail::trained::TrainedRun::open(dir)?;
        let make = || qgail_core::tasks::make(&t.cfg.env);
        let opts = EpisodeOptions {
            record: true,
            ..EpisodeOptions::evaluation(1, 0)
        };
        let ep = run_episodes(&make, t.policy.as_ref(), &opts)?.remove(0);
        let controls = ep
            .actions
            .iter()
            .map(|a| match a {
                Action::Continuous(v) => v.clone(),
                Action::Discrete(i) => vec![*i as f64],
            })
            .collect();
        Ok(Self {
            controls,
            qfi: ep.final_qfi(),
        })
    }
}

/// Per minibatch step of a run's `grad_steps.csv` (`None` where the run has no such file):
/// the largest gradient norm over the columns `groups` (`None` where no cell of them parses
/// to a number). Records the reader cannot parse are left out.
pub fn grad_step_max_of(dir: &Path, groups: &[&str]) -> Option<Vec<Option<f64>>> {
    let path = dir.join(qgail_core::gail::run_dir::grad_steps::GRAD_STEPS);
    let mut rdr = csv::Reader::from_path(&path).ok()?;
    let header = rdr.headers().cloned().ok()?;
    let cols: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| groups.contains(h))
        .map(|(i, _)| i)
        .collect();
    let rows = rdr
        .records()
        .flatten()
        .map(|rec| {
            cols.iter()
                .filter_map(|&i| rec.get(i)?.parse::<f64>().ok())
                .filter(|v| !v.is_nan())
                .reduce(f64::max)
        })
        .collect();
    Some(rows)
}

/// The name under which an expert level is recorded: the experts cache's file name, or the
/// config's own expert file as written in it.
pub fn expert_key(cfg: &GailConfig) -> String {
    if is_cache_name(cfg) {
        cached_name(&cfg.env, expert_algo(cfg), cfg.expert_seed)
    } else {
        cfg.expert.clone()
    }
}

/// The key under which the pairs a run of `cfg` imitates are recorded: its [`expert_key`]
/// and how many of the file's episodes it takes.
pub fn pairs_key(cfg: &GailConfig) -> String {
    format!("{} × {}", expert_key(cfg), cfg.expert_episodes)
}

/// The values of `references.json`, keyed by expert file name and by job id.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Recorded {
    /// Expert level per [`expert_key`]; an expert whose file was absent has no entry.
    pub experts: BTreeMap<String, f64>,
    /// [`super::references::expert_pairs`] per [`pairs_key`] of every preset and run
    /// recorded; an expert whose file was absent has no entry.
    pub expert_pairs: BTreeMap<String, usize>,
    /// Sensor runs' [`Replay`]s by job id.
    pub replays: BTreeMap<String, Replay>,
    /// [`grad_step_max_of`] the policy groups of figures D2–D3, by job id of the runs that
    /// logged their steps.
    pub grad_step_max: BTreeMap<String, Vec<Option<f64>>>,
    /// [`grad_step_max_of`] the groups figure D3's norm bounds apply to
    /// ([`D3_BOUND_GROUPS`]), by job id.
    pub grad_step_max_bounded: BTreeMap<String, Vec<Option<f64>>>,
}

impl Recorded {
    /// Record what drawing `res` (the runs of `jobs`) reads beyond the run files: the expert
    /// level of every preset of `presets_of` (`configs`' presets), every sensor run's replay
    /// and every run's gradient-step maxima. Returns the record and, per sensor run whose
    /// policy could not be replayed, its id and why (figure 4 then cannot show its controls).
    pub fn record(
        res: &Results,
        presets_of: &[Job],
        configs: &Presets,
    ) -> Result<(Self, Vec<(String, String)>)> {
        let mut rec = Self::default();
        let mut presets: Vec<&str> = presets_of
            .iter()
            .map(|j| j.variant.preset.as_str())
            .collect();
        presets.sort_unstable();
        presets.dedup();
        for p in presets {
            let cfg = load_preset(configs, p)?;
            if let Some(level) = res.expert_level(&cfg) {
                rec.experts.insert(expert_key(&cfg), level);
            }
            rec.record_pairs(res, &cfg);
        }
        for run in res.runs.values() {
            rec.record_pairs(res, &run.config);
        }
        let mut unreplayed = Vec::new();
        for (id, run) in &res.runs {
            if run.config.is_sensor() {
                match run.replay() {
                    Ok(r) => {
                        rec.replays.insert(id.clone(), r);
                    }
                    Err(e) => unreplayed.push((id.clone(), format!("{e:#}"))),
                }
            }
            if let Some(m) = run.grad_step_max() {
                rec.grad_step_max.insert(id.clone(), m);
            }
            if let Some(m) = run.grad_step_max_bounded() {
                rec.grad_step_max_bounded.insert(id.clone(), m);
            }
        }
        Ok((rec, unreplayed))
    }

    /// Record the pairs a run of `cfg` imitates, reading its expert file only the first
    /// time its key comes up (many runs share one file).
    fn record_pairs(&mut self, res: &Results, cfg: &GailConfig) {
        let key = pairs_key(cfg);
        if self.expert_pairs.contains_key(&key) {
            return;
        }
        if let Some(n) = res.expert_pairs(cfg) {
            self.expert_pairs.insert(key, n);
        }
    }

    /// Attach the record to runs read back from the evidence: from then on `res` answers
    /// from it alone, never from an experts cache, a checkpoint or a `grad_steps.csv`.
    pub fn attach(&self, res: &mut Results) {
        res.recorded_experts = Some(self.experts.clone());
        res.recorded_expert_pairs = Some(self.expert_pairs.clone());
        for (id, run) in res.runs.iter_mut() {
            run.recorded_replay = Some(self.replays.get(id).cloned());
            run.recorded_grad_step_max = Some(self.grad_step_max.get(id).cloned());
            run.recorded_grad_step_max_bounded = Some(self.grad_step_max_bounded.get(id).cloned());
        }
    }
}

/// The policy groups whose norms figures D2–D3 and their claims count.
pub const D2_POLICY_GROUPS: [&str; 4] = ["var", "ent", "enc", "out"];

/// The groups figure D3's norm bounds apply to: θ_ent and λ (`policy.max_grad_norm_groups`).
pub const D3_BOUND_GROUPS: [&str; 2] = ["ent", "enc"];

impl RunResult {
    /// The run's [`Replay`]: the recorded one when drawn from the evidence, else replayed
    /// from its checkpoint.
    pub fn replay(&self) -> Result<Replay> {
        match &self.recorded_replay {
            Some(Some(r)) => Ok(r.clone()),
            Some(None) => anyhow::bail!(
                "{}: the evidence records no replay of this run's policy",
                self.dir.display()
            ),
            None => Replay::of_run(&self.dir),
        }
    }

    /// [`grad_step_max_of`] the run over [`D2_POLICY_GROUPS`]: the recorded one when drawn
    /// from the evidence.
    pub fn grad_step_max(&self) -> Option<Vec<Option<f64>>> {
        match &self.recorded_grad_step_max {
            Some(r) => r.clone(),
            None => grad_step_max_of(&self.dir, &D2_POLICY_GROUPS),
        }
    }

    /// [`grad_step_max_of`] the run over [`D3_BOUND_GROUPS`], the recorded one when drawn
    /// from the evidence.
    pub fn grad_step_max_bounded(&self) -> Option<Vec<Option<f64>>> {
        match &self.recorded_grad_step_max_bounded {
            Some(r) => r.clone(),
            None => grad_step_max_of(&self.dir, &D3_BOUND_GROUPS),
        }
    }
}

impl Results {
    /// The expert's level of `cfg` ([`super::references::expert_level`]), or the recorded
    /// one when drawn from the evidence.
    pub fn expert_level(&self, cfg: &GailConfig) -> Option<f64> {
        match &self.recorded_experts {
            Some(m) => m.get(&expert_key(cfg)).copied(),
            None => super::references::expert_level(cfg),
        }
    }

    /// The state–action pairs a run of `cfg` imitates
    /// ([`super::references::expert_pairs`]), or the recorded count when drawn from the
    /// evidence.
    pub fn expert_pairs(&self, cfg: &GailConfig) -> Option<usize> {
        match &self.recorded_expert_pairs {
            Some(m) => m.get(&pairs_key(cfg)).copied(),
            None => super::references::expert_pairs(cfg),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grad_step_maxima_take_the_named_groups_and_skip_what_does_not_parse() {
        let dir = tempfile::tempdir().unwrap();
        let csv = "iteration,var,ent,disc\n1,0.5,3.0,9\n2,x,NaN,9\n3,1.5,0.25,9\n";
        std::fs::write(
            dir.path()
                .join(qgail_core::gail::run_dir::grad_steps::GRAD_STEPS),
            csv,
        )
        .unwrap();
        let m = grad_step_max_of(dir.path(), &D2_POLICY_GROUPS).unwrap();
        assert_eq!(m, vec![Some(3.0), None, Some(1.5)]);
        assert_eq!(grad_step_max_of(&dir.path().join("none"), &["var"]), None);
    }

    #[test]
    fn attached_records_answer_alone() {
        let cfg = GailConfig::default();
        let mut res = Results::default();
        let rec = Recorded {
            experts: BTreeMap::from([(expert_key(&cfg), 487.5)]),
            ..Default::default()
        };
        rec.attach(&mut res);
        assert_eq!(res.expert_level(&cfg), Some(487.5));
        let other = GailConfig {
            expert_seed: cfg.expert_seed + 1,
            ..cfg.clone()
        };
        assert_eq!(res.expert_level(&other), None);
        let json = serde_json::to_string(&rec).unwrap();
        assert_eq!(serde_json::from_str::<Recorded>(&json).unwrap(), rec);
    }
}
