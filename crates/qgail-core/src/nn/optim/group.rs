//! [`GroupOptimizer`]: one [`Adam`] per named parameter group (section 5.1 of the paper
//! trains ν, w, λ, the value network and the discriminator each with its own optimizer).

use candle_core::backprop::GradStore;
use candle_core::{Result as CResult, Tensor, Var};

use super::{Adam, AdamConfig, GroupStats, OptimError};

/// A named set of trainable variables (e.g. `var`, `ent`, `enc`, `out`, `log_std`).
#[derive(Clone, Debug)]
pub struct ParamGroup {
    pub name: String,
    pub vars: Vec<Var>,
}

impl ParamGroup {
    pub fn new(name: impl Into<String>, vars: Vec<Var>) -> Self {
        Self {
            name: name.into(),
            vars,
        }
    }

    /// Number of scalar parameters in the group.
    pub fn num_params(&self) -> usize {
        self.vars.iter().map(|v| v.elem_count()).sum()
    }
}

/// One [`Adam`] per named parameter group.
#[derive(Debug, Default)]
pub struct GroupOptimizer {
    groups: Vec<Adam>,
}

impl GroupOptimizer {
    /// One optimizer per `(group, config)`.
    pub fn new(groups: Vec<(ParamGroup, AdamConfig)>) -> Result<Self, OptimError> {
        let groups = groups
            .into_iter()
            .map(|(g, cfg)| Adam::new(g.name, g.vars, cfg))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { groups })
    }

    /// Add one more group (e.g. the value network next to the policy's groups).
    pub fn push(&mut self, group: ParamGroup, config: AdamConfig) -> Result<(), OptimError> {
        self.groups.push(Adam::new(group.name, group.vars, config)?);
        Ok(())
    }

    pub fn groups(&self) -> &[Adam] {
        &self.groups
    }

    pub fn group_mut(&mut self, name: &str) -> Result<&mut Adam, OptimError> {
        let known = self
            .groups
            .iter()
            .map(|g| g.name().to_string())
            .collect::<Vec<_>>()
            .join(", ");
        self.groups
            .iter_mut()
            .find(|g| g.name() == name)
            .ok_or_else(|| OptimError::UnknownGroup(name.to_string(), known))
    }

    /// Multiply every group's *initial* learning rate by `frac` (linear annealing):
    /// `initial` must hold the learning rates at construction, in group order.
    pub fn set_lr_fraction(&mut self, initial: &[f64], frac: f64) {
        for (g, lr0) in self.groups.iter_mut().zip(initial) {
            g.set_learning_rate(lr0 * frac);
        }
    }

    /// Set group k's learning rate to `initial[k] · factors[k]` (per-group schedules).
    pub fn set_lr_factors(&mut self, initial: &[f64], factors: &[f64]) {
        for ((g, lr0), f) in self.groups.iter_mut().zip(initial).zip(factors) {
            g.set_learning_rate(lr0 * f);
        }
    }

    /// Group names in order.
    pub fn names(&self) -> Vec<String> {
        self.groups.iter().map(|g| g.name().to_string()).collect()
    }

    /// Learning rates in group order.
    pub fn learning_rates(&self) -> Vec<f64> {
        self.groups.iter().map(Adam::learning_rate).collect()
    }

    /// Every group's state ([`Adam::state_tensors`]) under `{prefix}{group}.`.
    pub fn state_tensors(&self, prefix: &str) -> CResult<Vec<(String, Tensor)>> {
        let mut out = Vec::new();
        for g in &self.groups {
            out.extend(g.state_tensors(&format!("{prefix}{}.", g.name()))?);
        }
        Ok(out)
    }

    /// Restore what [`Self::state_tensors`] wrote under the same `prefix`. Every group's
    /// state is checked before any is taken, so a failed load changes nothing.
    pub fn load_state(
        &mut self,
        prefix: &str,
        get: &dyn Fn(&str) -> Option<Tensor>,
    ) -> Result<(), OptimError> {
        let states = self
            .groups
            .iter()
            .map(|g| g.read_state(&format!("{prefix}{}.", g.name()), get))
            .collect::<Result<Vec<_>, _>>()?;
        for (g, s) in self.groups.iter_mut().zip(states) {
            g.set_state(s);
        }
        Ok(())
    }

    /// The name of the first group whose gradient in `grads` has a non-finite norm, checked
    /// before any step so that a bad gradient never reaches the parameters.
    pub fn non_finite_group(&self, grads: &GradStore) -> CResult<Option<String>> {
        for g in &self.groups {
            if !super::clip::grad_norm(grads, g.vars())?.is_finite() {
                return Ok(Some(g.name().to_string()));
            }
        }
        Ok(None)
    }

    /// The name of the first group with a non-finite parameter.
    pub fn non_finite_params(&self) -> CResult<Option<String>> {
        for g in &self.groups {
            for v in g.vars() {
                let sq = v
                    .as_tensor()
                    .to_dtype(candle_core::DType::F64)?
                    .sqr()?
                    .sum_all()?
                    .to_scalar::<f64>()?;
                if !sq.is_finite() {
                    return Ok(Some(g.name().to_string()));
                }
            }
        }
        Ok(None)
    }

    /// Clip and step every group; returns per-group gradient norms.
    pub fn step(&mut self, grads: &GradStore) -> CResult<Vec<GroupStats>> {
        self.groups.iter_mut().map(|g| g.step(grads)).collect()
    }

    /// `loss.backward()` then [`Self::step`].
    pub fn backward_step(&mut self, loss: &Tensor) -> CResult<Vec<GroupStats>> {
        let grads = loss.backward()?;
        self.step(&grads)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::optim::testing::quad_loss;
    use candle_core::{Device, Var};
    use std::collections::BTreeMap;

    #[test]
    fn adam_converges_on_a_quadratic() -> anyhow::Result<()> {
        let x = Var::new(&[3.0f32, -1.0], &Device::Cpu)?;
        let mut opt = GroupOptimizer::new(vec![(
            ParamGroup::new("x", vec![x.clone()]),
            AdamConfig::new(0.05),
        )])?;
        for _ in 0..500 {
            opt.backward_step(&quad_loss(&x, &[0.5, 0.25])?)?;
        }
        let got = x.as_tensor().to_vec1::<f32>()?;
        assert!(
            (got[0] - 0.5).abs() < 1e-2 && (got[1] - 0.25).abs() < 1e-2,
            "{got:?}"
        );
        Ok(())
    }

    #[test]
    fn groups_have_their_own_learning_rates() -> anyhow::Result<()> {
        let a = Var::new(&[1.0f32], &Device::Cpu)?;
        let b = Var::new(&[1.0f32], &Device::Cpu)?;
        let mut opt = GroupOptimizer::new(vec![
            (ParamGroup::new("a", vec![a.clone()]), AdamConfig::new(0.1)),
            (ParamGroup::new("b", vec![b.clone()]), AdamConfig::new(0.01)),
        ])?;
        let loss = (a.as_tensor().sum_all()? + b.as_tensor().sum_all()?)?;
        let stats = opt.backward_step(&loss)?;
        assert_eq!(stats.len(), 2);
        assert!((a.as_tensor().to_vec1::<f32>()?[0] - 0.9).abs() < 1e-6);
        assert!((b.as_tensor().to_vec1::<f32>()?[0] - 0.99).abs() < 1e-6);
        assert!(opt
            .group_mut("c")
            .unwrap_err()
            .to_string()
            .contains("known: a, b"));
        Ok(())
    }

    #[test]
    fn state_round_trip_over_groups_is_all_or_nothing() -> anyhow::Result<()> {
        let build = |a: &Var, b: &Var| {
            GroupOptimizer::new(vec![
                (ParamGroup::new("a", vec![a.clone()]), AdamConfig::new(0.1)),
                (ParamGroup::new("b", vec![b.clone()]), AdamConfig::new(0.01)),
            ])
        };
        let (a, b) = (
            Var::new(&[1.0f32], &Device::Cpu)?,
            Var::new(&[2.0f32], &Device::Cpu)?,
        );
        let mut opt = build(&a, &b)?;
        opt.backward_step(&(a.as_tensor().sqr()?.sum_all()? + b.as_tensor().sum_all()?)?)?;
        let saved: BTreeMap<String, Tensor> = opt.state_tensors("opt.")?.into_iter().collect();
        assert!(saved.contains_key("opt.a.m.0") && saved.contains_key("opt.b.step"));
        let mut fresh = build(&a, &b)?;
        fresh.load_state("opt.", &|k| saved.get(k).cloned())?;
        assert!(fresh.groups().iter().all(|g| g.steps() == 1));
        // Group `b`'s state is missing: nothing is loaded, not even `a`'s.
        let partial: BTreeMap<String, Tensor> = saved
            .iter()
            .filter(|(k, _)| k.starts_with("opt.a."))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let mut fresh = build(&a, &b)?;
        let err = fresh
            .load_state("opt.", &|k| partial.get(k).cloned())
            .unwrap_err();
        assert!(err.to_string().contains("`b`"), "{err}");
        assert!(fresh.groups().iter().all(|g| g.steps() == 0));
        Ok(())
    }
}
