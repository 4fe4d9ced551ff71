//! Model selection without the true return: which of a run's policies it reports.
//!
//! Adversarial imitation oscillates (appendix D reports return drops), so the policy after
//! the last iteration is wherever the last swing left it. With `select = "expert-nll"` the
//! run scores the policy at every periodic evaluation by how likely it makes the expert's
//! demonstrations,
//!
//! ```text
//! NLL(θ) = −(1/N) Σ_{(s_E, a_E)} log π_θ(a_E | s_E)
//! ```
//!
//! (the behaviour-cloning loss of [`super::bc`], measured, never minimised) and keeps the
//! lowest in `selected.safetensors`; `select = "expert-action"` keeps instead the policy whose
//! most likely action is closest to the expert's on the expert's states (`expert_mode_err`,
//! below), the policy a deterministic evaluation runs; `select = "expert-states"` the policy
//! whose evaluation episodes visited the states closest to the expert's ([`chamfer`]
//! distance, each coordinate in units of the expert's standard deviation): GAIL's own
//! objective, occupancy matching, measured directly. Only the expert data decides: the true return of those
//! evaluations is logged beside it but never consulted. The pairs are the ones D is trained
//! on; the policy itself never fits them (unless a BC warm start ran before iteration 1), so
//! they act as held-out data for the policy. The state distance uses the observations of the
//! periodic evaluation and nothing else of it (no reward, no return, no QFI).
//!
//! `expert_mode_err` is logged beside the NLL: the fraction of expert states where the policy's
//! most likely action differs from the expert's (discrete actions), or the RMS distance of
//! the policy's mean from the expert's action (continuous ones). On the sensor presets the NLL
//! is the wrong score: as the policy's σ shrinks (entropy from 1 to −6 over a run) a small
//! error in the mean costs ever more likelihood, so it picked iteration 175 (QFI 14.40) of
//! `sensor_dephasing_qgail` seed 0 and iteration 15 (12.56) of `sensor_emission_qgail` seed 0,
//! where `expert_mode_err` is lowest at iterations 400 (15.17) and 385 (15.87).

use candle_core::{DType, Device, Tensor};
use serde::{Deserialize, Serialize};

use super::bc::expert_tensors;
use super::chamfer::chamfer;
use super::config::Selection;
use super::pairs::Pairs;
use crate::envs::{Action, Space};
use crate::policy::{dist_for_inference, Policy};
use crate::rl::episodes::Episode;

/// Name of the selected policy's file in a run directory.
pub const SELECTED: &str = "selected.safetensors";

/// At most this many states of each side enter the state distance (evenly strided, so the
/// choice is deterministic): 2048² distances per evaluation.
pub const MAX_STATES: usize = 2048;

/// How well a policy explains the expert's pairs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpertFit {
    /// −mean log π(a_E|s_E).
    pub nll: f64,
    /// 1 − greedy accuracy (discrete) or RMS(mode − a_E) (continuous).
    pub mode_err: f64,
    /// Two-sided nearest-neighbour distance between the evaluation's states and the
    /// expert's ([`chamfer`]); NaN without recorded evaluation episodes.
    pub state_dist: f64,
}

/// The selected policy's record in a checkpoint (so a resumed run keeps selecting exactly
/// as the uninterrupted one).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SelectedMeta {
    /// Iteration after which the selected policy was taken.
    pub iteration: usize,
    pub expert_nll: f64,
    pub expert_mode_err: f64,
    #[serde(default)]
    pub expert_state_dist: f64,
}

/// The expert's non-absorbing pairs, ready to score policies on.
pub struct ExpertProbe {
    obs: Tensor,
    acts: Tensor,
    discrete: bool,
    /// At most [`MAX_STATES`] expert states, each coordinate divided by `scale`.
    states: Vec<Vec<f64>>,
    /// The expert's standard deviation per coordinate (1 where it is 0).
    scale: Vec<f64>,
}

impl ExpertProbe {
    pub fn new(expert: &Pairs, space: &Space) -> anyhow::Result<Self> {
        let (obs, acts) = expert_tensors(expert, space, &Device::Cpu)?;
        if obs.dim(0)? == 0 {
            return Err(crate::gail::config::ConfigError::Invalid {
                key: "select".into(),
                reason: "the expert file has no pairs to score policies on".into(),
            }
            .into());
        }
        let rows: Vec<Vec<f64>> = obs.to_dtype(DType::F64)?.to_vec2::<f64>()?;
        let scale = spread(&rows);
        let states = strided(&rows, MAX_STATES)
            .map(|r| normalise(r, &scale))
            .collect();
        Ok(Self {
            obs,
            acts,
            discrete: matches!(space, Space::Discrete { .. }),
            states,
            scale,
        })
    }

    /// [`chamfer`] distance between the states `episodes` visited (recorded episodes) and
    /// the expert's, in units of the expert's spread; NaN when nothing was recorded.
    pub fn state_dist(&self, episodes: &[Episode]) -> f64 {
        let visited: Vec<&Vec<f64>> = episodes.iter().flat_map(|e| &e.observations).collect();
        if visited.is_empty() {
            return f64::NAN;
        }
        let ours: Vec<Vec<f64>> = strided(&visited, MAX_STATES)
            .map(|r| normalise(r, &self.scale))
            .collect();
        chamfer(&ours, &self.states)
    }

    /// Score `policy`, whose evaluation produced `episodes` (a non-finite NLL, from a policy
    /// that gives an expert action zero probability, is reported as +inf: never selected).
    pub fn fit(&self, policy: &dyn Policy, episodes: &[Episode]) -> anyhow::Result<ExpertFit> {
        let dist = dist_for_inference(policy, &self.obs)?;
        let nll = dist
            .log_prob(&self.acts)?
            .to_dtype(DType::F64)?
            .mean_all()?
            .neg()?
            .to_scalar::<f64>()?;
        let mode = dist.mode()?;
        let mode_err = if self.discrete {
            let acts = self.acts.to_vec1::<u32>()?;
            let misses = mode
                .iter()
                .zip(&acts)
                .filter(|(m, a)| !matches!(m, Action::Discrete(i) if *i as u32 == **a))
                .count();
            misses as f64 / acts.len() as f64
        } else {
            let acts = self.acts.to_dtype(DType::F64)?.to_vec2::<f64>()?;
            let (mut sq, mut n) = (0.0, 0usize);
            for (m, a) in mode.iter().zip(&acts) {
                if let Action::Continuous(m) = m {
                    sq += m.iter().zip(a).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
                    n += a.len();
                }
            }
            (sq / n.max(1) as f64).sqrt()
        };
        Ok(ExpertFit {
            nll: if nll.is_finite() { nll } else { f64::INFINITY },
            mode_err,
            state_dist: self.state_dist(episodes),
        })
    }
}

/// Per-coordinate standard deviation of `rows` (1 where it is 0 or not finite).
fn spread(rows: &[Vec<f64>]) -> Vec<f64> {
    let (n, d) = (rows.len().max(1) as f64, rows.first().map_or(0, Vec::len));
    (0..d)
        .map(|j| {
            let m = rows.iter().map(|r| r[j]).sum::<f64>() / n;
            let v = rows.iter().map(|r| (r[j] - m) * (r[j] - m)).sum::<f64>() / n;
            let s = v.sqrt();
            if s > 1e-12 && s.is_finite() {
                s
            } else {
                1.0
            }
        })
        .collect()
}

/// At most `max` of `rows`, evenly strided from the first.
fn strided<T>(rows: &[T], max: usize) -> impl Iterator<Item = &T> {
    let step = rows.len().div_ceil(max).max(1);
    rows.iter().step_by(step)
}

fn normalise(r: &[f64], scale: &[f64]) -> Vec<f64> {
    r.iter().zip(scale).map(|(x, s)| x / s).collect()
}

impl ExpertFit {
    /// The score `select` minimises (`+inf` for [`Selection::Last`], which selects nothing).
    pub fn score(&self, select: Selection) -> f64 {
        match select {
            Selection::Last => f64::INFINITY,
            Selection::ExpertNll => self.nll,
            Selection::ExpertAction => self.mode_err,
            Selection::ExpertStates => self.state_dist,
        }
    }
}

impl SelectedMeta {
    fn score(&self, select: Selection) -> f64 {
        ExpertFit {
            nll: self.expert_nll,
            mode_err: self.expert_mode_err,
            state_dist: self.expert_state_dist,
        }
        .score(select)
    }
}

/// Whether `fit` replaces the current selection `best` under `select` (a strictly lower
/// finite score: ties keep the earlier policy).
pub fn improves(fit: &ExpertFit, best: Option<&SelectedMeta>, select: Selection) -> bool {
    let s = fit.score(select);
    s.is_finite() && best.is_none_or(|b| s < b.score(select))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::mlp::{MlpPolicy, MlpPolicyConfig};

    fn cartpole_pairs(actions: &[usize]) -> Pairs {
        let space = Space::Discrete { n: 2 };
        let mut p = Pairs::new(4, 2);
        for (i, &a) in actions.iter().enumerate() {
            let x = i as f64 * 0.1;
            p.push(&[x, -x, 0.5 * x, 0.0], &Action::Discrete(a), &space);
        }
        p.push_absorbing();
        p
    }

    #[test]
    fn a_uniform_policy_scores_log_2_and_the_absorbing_pair_is_ignored() {
        let space = Space::Discrete { n: 2 };
        let probe = ExpertProbe::new(&cartpole_pairs(&[0, 1, 1, 0]), &space).unwrap();
        // All weights zero: logits 0, π = (1/2, 1/2) everywhere.
        let cfg = MlpPolicyConfig {
            hidden: vec![3],
            ..Default::default()
        };
        let policy =
            MlpPolicy::new(4, &space, &cfg, &mut crate::rng::stream(0, 0), &Device::Cpu).unwrap();
        for g in policy.param_groups() {
            for v in &g.vars {
                v.set(&v.as_tensor().zeros_like().unwrap()).unwrap();
            }
        }
        let fit = probe.fit(&policy, &[]).unwrap();
        assert!(fit.state_dist.is_nan(), "nothing recorded: {fit:?}");
        assert!((fit.nll - std::f64::consts::LN_2).abs() < 1e-6, "{fit:?}");
        // argmax of a tie is action 0: two of four expert actions missed.
        assert!((fit.mode_err - 0.5).abs() < 1e-12, "{fit:?}");
    }

    #[test]
    fn only_a_strictly_better_finite_fit_replaces_the_selection() {
        let best = SelectedMeta {
            iteration: 5,
            expert_nll: 0.3,
            expert_mode_err: 0.1,
            expert_state_dist: 2.0,
        };
        let nll = Selection::ExpertNll;
        let fit = |nll| ExpertFit {
            nll,
            mode_err: 0.0,
            state_dist: 0.0,
        };
        assert!(improves(&fit(0.2), Some(&best), nll));
        assert!(!improves(&fit(0.3), Some(&best), nll));
        assert!(!improves(&fit(f64::INFINITY), None, nll));
        assert!(improves(&fit(5.0), None, nll));
        // `expert-action` compares the mode error only; `last` never selects.
        let act = Selection::ExpertAction;
        let fit = |nll, mode_err, state_dist| ExpertFit {
            nll,
            mode_err,
            state_dist,
        };
        assert!(improves(&fit(9.0, 0.05, 9.0), Some(&best), act));
        assert!(!improves(&fit(0.1, 0.1, 0.0), Some(&best), act));
        assert!(improves(
            &fit(9.0, 0.9, 1.5),
            Some(&best),
            Selection::ExpertStates
        ));
        assert!(!improves(
            &fit(0.0, 0.0, f64::NAN),
            None,
            Selection::ExpertStates
        ));
        assert!(!improves(&fit(0.0, 0.0, 0.0), None, Selection::Last));
    }

    #[test]
    fn visited_states_are_measured_in_units_of_the_expert_spread() {
        let space = Space::Discrete { n: 2 };
        let pairs = cartpole_pairs(&[0, 1, 1, 0]);
        let probe = ExpertProbe::new(&pairs, &space).unwrap();
        let expert_states: Vec<Vec<f64>> = (0..4)
            .map(|i| {
                let x = i as f64 * 0.1;
                vec![x, -x, 0.5 * x, 0.0]
            })
            .collect();
        let replay = |states: Vec<Vec<f64>>| Episode {
            rewards: vec![1.0; states.len()],
            observations: states,
            ..Default::default()
        };
        let same = probe.state_dist(&[replay(expert_states.clone())]);
        assert!(same.abs() < 1e-6, "{same}");
        // Shifting coordinate 0 by its spread moves every state one unit away.
        let sd0 = probe.scale[0];
        let shifted: Vec<Vec<f64>> = expert_states
            .iter()
            .map(|s| {
                let mut s = s.clone();
                s[0] += sd0;
                s
            })
            .collect();
        let d = probe.state_dist(&[replay(shifted)]);
        assert!(d > 0.5 && d <= 2.0 + 1e-9, "{d}");
    }

    #[test]
    fn an_empty_expert_is_refused_naming_the_key() {
        let e = ExpertProbe::new(&Pairs::new(4, 2), &Space::Discrete { n: 2 })
            .err()
            .unwrap();
        assert!(e.to_string().contains("`select`"), "{e}");
    }
}
