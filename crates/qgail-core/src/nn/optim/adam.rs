//! Adam over one parameter group: clipping, the step in either [`Precision`], and the
//! optimizer state as named tensors.
//!
//! Per step: the group's gradient norm ‖g‖₂ is measured (reported as
//! [`GroupStats::grad_norm`]); each element is clipped to `[−clip_value, clip_value]`; if the
//! (clipped) norm n exceeds `max_grad_norm`, g is scaled by `max_grad_norm / (n + norm_eps)`;
//! then, with t the step count,
//!
//! ```text
//! m ← β₁ m + (1 − β₁) g        m̂ = m / (1 − β₁ᵗ)
//! v ← β₂ v + (1 − β₂) g²       v̂ = v / (1 − β₂ᵗ)
//! θ ← θ (1 − lr·weight_decay) − lr · m̂ / (√v̂ + ε)
//! ```
//!
//! and, with a `lower_bound` b, θ ← max(θ, b) (projection onto the feasible box).
//!
//! The state (t, m, v) is exported and imported in [`super::state`].

use candle_core::backprop::GradStore;
use candle_core::{DType, Result as CResult, Tensor, Var};

use super::native_step::{step_var, StepConsts};
use super::{AdamConfig, OptimError, Precision};

/// What one step did to one group.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupStats {
    pub name: String,
    /// Global L2 norm of the group's gradient before any clipping.
    pub grad_norm: f64,
    /// Global L2 norm actually applied (after value and norm clipping).
    pub clipped_norm: f64,
}

/// First and second moments, stored as the configured [`Precision`] wants.
#[derive(Debug)]
pub(super) enum Moments {
    /// [`Precision::F64`]: one flat buffer per variable.
    Host { m: Vec<Vec<f64>>, v: Vec<Vec<f64>> },
    /// [`Precision::Native`]: tensors shaped and typed like the variables.
    Native { m: Vec<Tensor>, v: Vec<Tensor> },
}

/// Adam over one set of variables, with that set's clipping.
#[derive(Debug)]
pub struct Adam {
    pub(super) name: String,
    pub(super) vars: Vec<Var>,
    pub(super) moments: Moments,
    pub(super) t: i32,
    pub(super) config: AdamConfig,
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
        let moments = match config.precision {
            Precision::F64 => Moments::Host {
                m: vars.iter().map(|v| vec![0.0; v.elem_count()]).collect(),
                v: vars.iter().map(|v| vec![0.0; v.elem_count()]).collect(),
            },
            Precision::Native => {
                let zeros = || {
                    vars.iter()
                        .map(|v| v.zeros_like())
                        .collect::<CResult<Vec<_>>>()
                        .map_err(|e| OptimError::Config {
                            group: name.clone(),
                            reason: e.to_string(),
                        })
                };
                Moments::Native {
                    m: zeros()?,
                    v: zeros()?,
                }
            }
        };
        Ok(Self {
            name,
            vars,
            moments,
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
    /// The group's (floating-point) variables, in the order given to [`Adam::new`].
    pub fn vars(&self) -> &[Var] {
        &self.vars
    }
    /// Number of scalar parameters in the group.
    pub fn num_params(&self) -> usize {
        self.vars.iter().map(|v| v.elem_count()).sum()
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
        match self.config.precision {
            Precision::F64 => self.step_f64(grads),
            Precision::Native => self.step_native(grads),
        }
    }

    fn step_f64(&mut self, grads: &GradStore) -> CResult<GroupStats> {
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
        if let Some(scale) = self.norm_clip_scale(clipped_norm) {
            gs.iter_mut()
                .flatten()
                .flat_map(|g| g.iter_mut())
                .for_each(|x| *x *= scale);
            clipped_norm *= scale;
        }
        let (bc1, bc2) = self.advance();
        let AdamConfig {
            lr,
            beta1,
            beta2,
            eps,
            weight_decay,
            ..
        } = self.config;
        let Moments::Host { m: ms, v: vs } = &mut self.moments else {
            unreachable!("F64 precision keeps host moments")
        };
        for (k, g) in gs.iter().enumerate() {
            let Some(g) = g else { continue };
            let var = &self.vars[k];
            let mut theta = to_f64_vec(var.as_tensor())?;
            let (m, v) = (&mut ms[k], &mut vs[k]);
            for i in 0..theta.len() {
                m[i] = beta1 * m[i] + (1.0 - beta1) * g[i];
                v[i] = beta2 * v[i] + (1.0 - beta2) * g[i] * g[i];
                let m_hat = m[i] / bc1;
                let v_hat = v[i] / bc2;
                theta[i] = theta[i] * (1.0 - lr * weight_decay) - lr * m_hat / (v_hat.sqrt() + eps);
            }
            if let Some(b) = self.config.lower_bound {
                theta.iter_mut().for_each(|x| *x = x.max(b));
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

    /// The factor that brings a gradient of norm `norm` down to `max_grad_norm`
    /// (torch.nn.utils.clip_grad_norm_: `max / (norm + eps)`), if it is below 1.
    fn norm_clip_scale(&self, norm: f64) -> Option<f64> {
        let max = self.config.max_grad_norm?;
        let scale = max / (norm + self.config.norm_eps);
        (scale < 1.0).then_some(scale)
    }

    /// Count one more step; returns the bias corrections (1 − β₁ᵗ, 1 − β₂ᵗ).
    fn advance(&mut self) -> (f64, f64) {
        self.t += 1;
        (
            1.0 - self.config.beta1.powi(self.t),
            1.0 - self.config.beta2.powi(self.t),
        )
    }

    /// The same step in the variables' dtype, with the element operations of candle's tensor
    /// arithmetic in their order ([`super::native_step`]): recorded GAIL runs depend on it
    /// bit for bit.
    fn step_native(&mut self, grads: &GradStore) -> CResult<GroupStats> {
        let mut gs: Vec<Option<Tensor>> = self
            .vars
            .iter()
            .map(|v| grads.get(v.as_tensor()).cloned())
            .collect();
        let grad_norm = native_norm(&gs)?;
        if let Some(c) = self.config.clip_value {
            for g in gs.iter_mut().flatten() {
                *g = g.clamp(-c, c)?;
            }
        }
        let mut clipped_norm = match self.config.clip_value {
            Some(_) => native_norm(&gs)?,
            None => grad_norm,
        };
        if let Some(scale) = self.norm_clip_scale(clipped_norm) {
            for g in gs.iter_mut().flatten() {
                *g = (&*g * scale)?;
            }
            clipped_norm *= scale;
        }
        let (bc1, bc2) = self.advance();
        let c = &self.config;
        let Moments::Native { m: ms, v: vs } = &mut self.moments else {
            unreachable!("native precision keeps tensor moments")
        };
        let consts = StepConsts {
            beta1: c.beta1,
            beta2: c.beta2,
            eps: c.eps,
            lr: c.lr,
            weight_decay: c.weight_decay,
            lower_bound: c.lower_bound,
            bc1,
            bc2,
        };
        for ((g, var), (m, v)) in gs.iter().zip(&self.vars).zip(ms.iter_mut().zip(vs)) {
            let Some(g) = g else { continue };
            let (m_next, v_next, theta) = step_var(g, m, v, var.as_tensor(), &consts)?;
            (*m, *v) = (m_next, v_next);
            var.set(&theta)?;
        }
        Ok(GroupStats {
            name: self.name.clone(),
            grad_norm,
            clipped_norm,
        })
    }
}

/// √(Σ_vars Σ g²), each variable's sum taken in its own dtype.
fn native_norm(gs: &[Option<Tensor>]) -> CResult<f64> {
    let mut sq = 0.0f64;
    for g in gs.iter().flatten() {
        sq += g
            .sqr()?
            .sum_all()?
            .to_dtype(DType::F64)?
            .to_scalar::<f64>()?;
    }
    Ok(sq.sqrt())
}

fn global_norm<'a>(gs: impl Iterator<Item = &'a Vec<f64>>) -> f64 {
    gs.flat_map(|g| g.iter()).map(|x| x * x).sum::<f64>().sqrt()
}

pub(super) fn to_f64_vec(t: &Tensor) -> CResult<Vec<f64>> {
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
    use crate::nn::optim::testing::{quad_loss, values};
    use candle_core::Device;

    #[test]
    fn first_adam_step_moves_each_coordinate_by_lr() -> anyhow::Result<()> {
        // With bias correction the first step is −lr·g/(|g| + ε) ≈ −lr·sign(g).
        for precision in [Precision::F64, Precision::Native] {
            let x = Var::new(&[1.0f32, -2.0, 0.5], &Device::Cpu)?;
            let cfg = AdamConfig::new(0.1).with_precision(precision);
            let mut opt = Adam::new("x", vec![x.clone()], cfg)?;
            let grads = quad_loss(&x, &[0.0, 0.0, 0.0])?.backward()?;
            let s = opt.step(&grads)?;
            let want_norm = (4.0f64 + 16.0 + 1.0).sqrt();
            assert!((s.grad_norm - want_norm).abs() < 1e-5);
            let got = values(&x);
            for (g, w) in got.iter().zip([0.9f32, -1.9, 0.4]) {
                assert!((g - w).abs() < 1e-5, "{precision:?}: {got:?}");
            }
        }
        Ok(())
    }

    #[test]
    fn clipping_by_value_then_norm_in_both_precisions() -> anyhow::Result<()> {
        // grad = 2x = [6, -8, 1]; clip to ±2 → [2, -2, 1] (norm 3); norm clip to 1.5 → half,
        // so the first moment is 0.1 · [1, -1, 0.5].
        for precision in [Precision::F64, Precision::Native] {
            let x = Var::new(&[3.0f32, -4.0, 0.5], &Device::Cpu)?;
            let cfg = AdamConfig::new(0.0)
                .with_clip_value(Some(2.0))
                .with_max_grad_norm(Some(1.5))
                .with_precision(precision);
            let mut opt = Adam::new("x", vec![x.clone()], cfg)?;
            let s = opt.step(&quad_loss(&x, &[0.0; 3])?.backward()?)?;
            assert!((s.grad_norm - 101f64.sqrt()).abs() < 1e-4);
            assert!((s.clipped_norm - 1.5).abs() < 1e-4);
            let m = opt.state_tensors("")?[1].1.to_dtype(DType::F64)?;
            let m = m.to_vec1::<f64>()?;
            for (a, b) in m.iter().zip([0.1, -0.1, 0.05]) {
                assert!((a - b).abs() < 1e-6, "{precision:?}: {m:?}");
            }
        }
        Ok(())
    }

    #[test]
    fn a_lower_bound_projects_after_the_step_in_both_precisions() -> anyhow::Result<()> {
        // The loss pulls x towards −3; after the first step (x ≈ x0 − lr) every coordinate
        // below the bound −1 is set to it, the others move freely.
        for precision in [Precision::F64, Precision::Native] {
            let x = Var::new(&[-0.95f32, 2.0], &Device::Cpu)?;
            let cfg = AdamConfig::new(0.1)
                .with_lower_bound(Some(-1.0))
                .with_precision(precision);
            let mut opt = Adam::new("x", vec![x.clone()], cfg)?;
            opt.step(&quad_loss(&x, &[-3.0, -3.0])?.backward()?)?;
            let got = values(&x);
            assert!((got[0] + 1.0).abs() < 1e-6, "{precision:?}: {got:?}");
            assert!((got[1] - 1.9).abs() < 1e-5, "{precision:?}: {got:?}");
        }
        let bad = AdamConfig::new(0.1).with_lower_bound(Some(f64::NAN));
        assert!(Adam::new("x", vec![], bad).is_err());
        Ok(())
    }

    #[test]
    fn precisions_agree_to_f32_rounding_with_decay() -> anyhow::Result<()> {
        let run = |precision| -> anyhow::Result<Vec<f32>> {
            let x = Var::new(&[3.0f32, -1.0, 0.25], &Device::Cpu)?;
            let cfg = AdamConfig::new(0.05)
                .with_weight_decay(0.1)
                .with_max_grad_norm(Some(1.0))
                .with_precision(precision);
            let mut opt = Adam::new("x", vec![x.clone()], cfg)?;
            for _ in 0..50 {
                opt.step(&quad_loss(&x, &[0.5, 0.25, -1.0])?.backward()?)?;
            }
            Ok(values(&x))
        };
        let (a, b) = (run(Precision::F64)?, run(Precision::Native)?);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-4, "{a:?} vs {b:?}");
        }
        Ok(())
    }
}
