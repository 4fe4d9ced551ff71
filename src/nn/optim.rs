//! Adam per parameter group, with per-group gradient clipping and gradient-norm reporting.
//!
//! The paper trains each parameter group with its own Adam optimizer and learning rate
//! (section 5.1: one each for the quantum ν, w, λ, the value network and the discriminator)
//! and clips gradients (table D1: element-wise range [−2, 2]; appendix D: a norm bound).
//! [`GroupOptimizer`] does exactly that over candle's [`GradStore`]: per group, optional
//! element-wise value clipping, then optional global-norm clipping, then an Adam step; it
//! returns each group's gradient norm *before* clipping (the quantity of figure D2).
//!
//! Adam here is Kingma & Ba with bias correction and *no* weight decay by default (candle's
//! `AdamW` defaults to 0.01); a non-zero `weight_decay` is decoupled (AdamW). The update is
//! computed in f64 on plain buffers — a handful of candle calls per variable rather than a
//! dozen tensor ops — and written back in the variable's dtype.

use candle_core::backprop::GradStore;
use candle_core::{DType, Result as CResult, Tensor, Var};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::policy::ParamGroup;

/// Invalid optimizer settings; the message names the group and field.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum OptimError {
    #[error("optimizer group `{group}`: {reason}")]
    Config { group: String, reason: String },
    #[error("unknown parameter group `{0}` (known: {1})")]
    UnknownGroup(String, String),
}

/// Settings of one group's Adam optimizer and clipping.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdamConfig {
    /// Learning rate.
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    /// Added to √v̂ in the denominator.
    pub eps: f64,
    /// Decoupled weight decay (AdamW); 0 gives plain Adam.
    pub weight_decay: f64,
    /// Rescale the group's gradient so its global L2 norm is at most this (after value clipping).
    pub max_grad_norm: Option<f64>,
    /// Clip every gradient element to `[-clip_value, clip_value]` (table D1 uses 2).
    pub clip_value: Option<f64>,
}

impl AdamConfig {
    /// Plain Adam (β = 0.9, 0.999, ε = 1e-8, no weight decay, no clipping) at `lr`.
    pub fn new(lr: f64) -> Self {
        Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
            max_grad_norm: None,
            clip_value: None,
        }
    }
    pub fn with_eps(mut self, eps: f64) -> Self {
        self.eps = eps;
        self
    }
    pub fn with_max_grad_norm(mut self, max: Option<f64>) -> Self {
        self.max_grad_norm = max;
        self
    }
    pub fn with_clip_value(mut self, clip: Option<f64>) -> Self {
        self.clip_value = clip;
        self
    }
    pub fn with_weight_decay(mut self, wd: f64) -> Self {
        self.weight_decay = wd;
        self
    }

    fn validate(&self, group: &str) -> Result<(), OptimError> {
        let bad = |reason: String| {
            Err(OptimError::Config {
                group: group.to_string(),
                reason,
            })
        };
        if !(self.lr.is_finite() && self.lr >= 0.0) {
            return bad(format!("`lr` must be finite and >= 0, got {}", self.lr));
        }
        for (name, b) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(0.0..1.0).contains(&b) {
                return bad(format!("`{name}` must be in [0, 1), got {b}"));
            }
        }
        if !(self.eps > 0.0 && self.eps.is_finite()) {
            return bad(format!("`eps` must be > 0, got {}", self.eps));
        }
        if !(self.weight_decay >= 0.0 && self.weight_decay.is_finite()) {
            return bad(format!(
                "`weight_decay` must be >= 0, got {}",
                self.weight_decay
            ));
        }
        for (name, c) in [
            ("max_grad_norm", self.max_grad_norm),
            ("clip_value", self.clip_value),
        ] {
            if let Some(c) = c {
                if !(c > 0.0 && c.is_finite()) {
                    return bad(format!("`{name}` must be > 0, got {c}"));
                }
            }
        }
        Ok(())
    }
}

/// What one step did to one group.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupStats {
    pub name: String,
    /// Global L2 norm of the group's gradient before any clipping.
    pub grad_norm: f64,
    /// Global L2 norm actually applied (after value and norm clipping).
    pub clipped_norm: f64,
}

/// Adam over one set of variables, with that set's clipping.
#[derive(Debug)]
pub struct Adam {
    name: String,
    vars: Vec<Var>,
    m: Vec<Vec<f64>>,
    v: Vec<Vec<f64>>,
    t: i32,
    config: AdamConfig,
}

impl Adam {
    pub fn new(
        name: impl Into<String>,
        vars: Vec<Var>,
        config: AdamConfig,
    ) -> Result<Self, OptimError> {
        let name = name.into();
        config.validate(&name)?;
        let vars: Vec<Var> = vars.into_iter().filter(|v| v.dtype().is_float()).collect();
        let m = vars.iter().map(|v| vec![0.0; v.elem_count()]).collect();
        let v = vars.iter().map(|v| vec![0.0; v.elem_count()]).collect();
        Ok(Self {
            name,
            vars,
            m,
            v,
            t: 0,
            config,
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }
    pub fn config(&self) -> &AdamConfig {
        &self.config
    }
    pub fn learning_rate(&self) -> f64 {
        self.config.lr
    }
    pub fn set_learning_rate(&mut self, lr: f64) {
        self.config.lr = lr;
    }
    /// Number of steps taken.
    pub fn steps(&self) -> i32 {
        self.t
    }

    /// Clip this group's gradients from `grads` and take one Adam step. Variables without a
    /// gradient (not in the graph of the loss) are left untouched.
    pub fn step(&mut self, grads: &GradStore) -> CResult<GroupStats> {
        let mut gs: Vec<Option<Vec<f64>>> = Vec::with_capacity(self.vars.len());
        for var in &self.vars {
            gs.push(match grads.get(var.as_tensor()) {
                Some(g) => Some(to_f64_vec(g)?),
                None => None,
            });
        }
        let grad_norm = global_norm(gs.iter().flatten());
        if let Some(c) = self.config.clip_value {
            gs.iter_mut()
                .flatten()
                .flat_map(|g| g.iter_mut())
                .for_each(|x| *x = x.clamp(-c, c));
        }
        let mut clipped_norm = match self.config.clip_value {
            Some(_) => global_norm(gs.iter().flatten()),
            None => grad_norm,
        };
        if let Some(max) = self.config.max_grad_norm {
            // torch.nn.utils.clip_grad_norm_: scale by max / (norm + 1e-6) when above max.
            let scale = max / (clipped_norm + 1e-6);
            if scale < 1.0 {
                gs.iter_mut()
                    .flatten()
                    .flat_map(|g| g.iter_mut())
                    .for_each(|x| *x *= scale);
                clipped_norm *= scale;
            }
        }
        self.t += 1;
        let AdamConfig {
            lr,
            beta1,
            beta2,
            eps,
            weight_decay,
            ..
        } = self.config;
        let bc1 = 1.0 - beta1.powi(self.t);
        let bc2 = 1.0 - beta2.powi(self.t);
        for (k, g) in gs.iter().enumerate() {
            let Some(g) = g else { continue };
            let var = &self.vars[k];
            let mut theta = to_f64_vec(var.as_tensor())?;
            let (m, v) = (&mut self.m[k], &mut self.v[k]);
            for i in 0..theta.len() {
                m[i] = beta1 * m[i] + (1.0 - beta1) * g[i];
                v[i] = beta2 * v[i] + (1.0 - beta2) * g[i] * g[i];
                let m_hat = m[i] / bc1;
                let v_hat = v[i] / bc2;
                theta[i] = theta[i] * (1.0 - lr * weight_decay) - lr * m_hat / (v_hat.sqrt() + eps);
            }
            let t = from_f64_vec(theta, var.as_tensor())?;
            var.set(&t)?;
        }
        Ok(GroupStats {
            name: self.name.clone(),
            grad_norm,
            clipped_norm,
        })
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
            .map(|g| g.name.clone())
            .collect::<Vec<_>>()
            .join(", ");
        self.groups
            .iter_mut()
            .find(|g| g.name == name)
            .ok_or_else(|| OptimError::UnknownGroup(name.to_string(), known))
    }

    /// Multiply every group's *initial* learning rate by `frac` (linear annealing):
    /// `initial` must hold the learning rates at construction, in group order.
    pub fn set_lr_fraction(&mut self, initial: &[f64], frac: f64) {
        for (g, lr0) in self.groups.iter_mut().zip(initial) {
            g.set_learning_rate(lr0 * frac);
        }
    }

    /// Learning rates in group order.
    pub fn learning_rates(&self) -> Vec<f64> {
        self.groups.iter().map(Adam::learning_rate).collect()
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

/// Global L2 norm of the gradients of `vars` in `grads` (missing gradients count as zero).
pub fn grad_norm(grads: &GradStore, vars: &[Var]) -> CResult<f64> {
    let mut sq = 0.0;
    for v in vars {
        if let Some(g) = grads.get(v.as_tensor()) {
            sq += g
                .to_dtype(DType::F64)?
                .sqr()?
                .sum_all()?
                .to_scalar::<f64>()?;
        }
    }
    Ok(sq.sqrt())
}

/// Rescale the gradients of `vars` in place so their global norm is at most `max_norm`
/// (for users of candle-nn's own optimizers). Returns the norm before clipping.
pub fn clip_grad_norm(grads: &mut GradStore, vars: &[Var], max_norm: f64) -> CResult<f64> {
    let norm = grad_norm(grads, vars)?;
    let scale = max_norm / (norm + 1e-6);
    if scale < 1.0 {
        for v in vars {
            if let Some(g) = grads.remove(v.as_tensor()) {
                grads.insert(v.as_tensor(), (g * scale)?);
            }
        }
    }
    Ok(norm)
}

/// Clamp every gradient element of `vars` in place to `[-clip, clip]`.
pub fn clip_grad_value(grads: &mut GradStore, vars: &[Var], clip: f64) -> CResult<()> {
    for v in vars {
        if let Some(g) = grads.remove(v.as_tensor()) {
            grads.insert(v.as_tensor(), g.clamp(-clip, clip)?);
        }
    }
    Ok(())
}

fn global_norm<'a>(gs: impl Iterator<Item = &'a Vec<f64>>) -> f64 {
    gs.flat_map(|g| g.iter()).map(|x| x * x).sum::<f64>().sqrt()
}

fn to_f64_vec(t: &Tensor) -> CResult<Vec<f64>> {
    let flat = t.flatten_all()?;
    match t.dtype() {
        DType::F64 => flat.to_vec1::<f64>(),
        DType::F32 => Ok(flat.to_vec1::<f32>()?.into_iter().map(f64::from).collect()),
        _ => flat.to_dtype(DType::F64)?.to_vec1::<f64>(),
    }
}

fn from_f64_vec(values: Vec<f64>, like: &Tensor) -> CResult<Tensor> {
    match like.dtype() {
        DType::F64 => Tensor::from_vec(values, like.shape(), like.device()),
        DType::F32 => {
            let v: Vec<f32> = values.into_iter().map(|x| x as f32).collect();
            Tensor::from_vec(v, like.shape(), like.device())
        }
        dt => Tensor::from_vec(values, like.shape(), like.device())?.to_dtype(dt),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    fn quad_loss(x: &Var, target: &[f32]) -> CResult<Tensor> {
        let t = Tensor::new(target, &Device::Cpu)?;
        (x.as_tensor() - t)?.sqr()?.sum_all()
    }

    #[test]
    fn first_adam_step_moves_each_coordinate_by_lr() -> anyhow::Result<()> {
        // With bias correction the first step is −lr·g/(|g| + ε) ≈ −lr·sign(g).
        let x = Var::new(&[1.0f32, -2.0, 0.5], &Device::Cpu)?;
        let mut opt = Adam::new("x", vec![x.clone()], AdamConfig::new(0.1))?;
        let grads = quad_loss(&x, &[0.0, 0.0, 0.0])?.backward()?;
        let s = opt.step(&grads)?;
        let want_norm = (4.0f64 + 16.0 + 1.0).sqrt();
        assert!((s.grad_norm - want_norm).abs() < 1e-5);
        let got = x.as_tensor().to_vec1::<f32>()?;
        for (g, w) in got.iter().zip([0.9f32, -1.9, 0.4]) {
            assert!((g - w).abs() < 1e-5, "{got:?}");
        }
        Ok(())
    }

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
    fn clipping_by_value_then_norm() -> anyhow::Result<()> {
        // grad = 2x = [6, -8, 1]; clip to ±2 → [2, -2, 1] (norm 3); norm clip to 1.5 → half.
        let x = Var::new(&[3.0f32, -4.0, 0.5], &Device::Cpu)?;
        let cfg = AdamConfig::new(0.0)
            .with_clip_value(Some(2.0))
            .with_max_grad_norm(Some(1.5));
        let mut opt = Adam::new("x", vec![x.clone()], cfg)?;
        let s = opt.step(&quad_loss(&x, &[0.0; 3])?.backward()?)?;
        assert!((s.grad_norm - 101f64.sqrt()).abs() < 1e-4);
        assert!((s.clipped_norm - 1.5).abs() < 1e-4);
        // The free functions agree.
        let vars = [x.clone()];
        let mut g = quad_loss(&x, &[0.0; 3])?.backward()?;
        clip_grad_value(&mut g, &vars, 2.0)?;
        let before = clip_grad_norm(&mut g, &vars, 1.5)?;
        assert!((before - 3.0).abs() < 1e-5);
        assert!((grad_norm(&g, &vars)? - 1.5).abs() < 1e-4);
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
    fn bad_settings_name_group_and_field() {
        let err = Adam::new("value", vec![], AdamConfig::new(-1.0)).unwrap_err();
        assert!(
            err.to_string().contains("`value`") && err.to_string().contains("`lr`"),
            "{err}"
        );
        let err = Adam::new(
            "d",
            vec![],
            AdamConfig::new(1e-3).with_clip_value(Some(0.0)),
        )
        .unwrap_err();
        assert!(err.to_string().contains("clip_value"), "{err}");
    }
}
