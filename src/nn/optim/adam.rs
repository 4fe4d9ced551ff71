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

use candle_core::backprop::GradStore;
use candle_core::{DType, Device, Result as CResult, Tensor, Var};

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
enum Moments {
    /// [`Precision::F64`]: one flat buffer per variable.
    Host { m: Vec<Vec<f64>>, v: Vec<Vec<f64>> },
    /// [`Precision::Native`]: tensors shaped and typed like the variables.
    Native { m: Vec<Tensor>, v: Vec<Tensor> },
}

/// Adam over one set of variables, with that set's clipping.
#[derive(Debug)]
pub struct Adam {
    name: String,
    vars: Vec<Var>,
    moments: Moments,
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
        if let Some(max) = self.config.max_grad_norm {
            // torch.nn.utils.clip_grad_norm_: scale by max / (norm + eps) when above max.
            let scale = max / (clipped_norm + self.config.norm_eps);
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
            let t = from_f64_vec(theta, var.as_tensor())?;
            var.set(&t)?;
        }
        Ok(GroupStats {
            name: self.name.clone(),
            grad_norm,
            clipped_norm,
        })
    }

    /// The same step as candle tensor operations in the variables' dtype. The order of the
    /// operations is part of the contract: recorded GAIL runs depend on it bit for bit.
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
        if let Some(max) = self.config.max_grad_norm {
            let scale = max / (clipped_norm + self.config.norm_eps);
            if scale < 1.0 {
                for g in gs.iter_mut().flatten() {
                    *g = (&*g * scale)?;
                }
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
        let Moments::Native { m: ms, v: vs } = &mut self.moments else {
            unreachable!("native precision keeps tensor moments")
        };
        for (k, g) in gs.iter().enumerate() {
            let Some(g) = g else { continue };
            let (m, v) = (&mut ms[k], &mut vs[k]);
            *m = ((&*m * beta1)? + (g * (1.0 - beta1))?)?;
            *v = ((&*v * beta2)? + (g.sqr()? * (1.0 - beta2))?)?;
            let m_hat = (&*m / bc1)?;
            let v_hat = (&*v / bc2)?;
            let update = (m_hat / (v_hat.sqrt()? + eps)?)?;
            let var = &self.vars[k];
            let mut next = var.as_tensor().clone();
            if weight_decay > 0.0 {
                next = (next * (1.0 - lr * weight_decay))?;
            }
            var.set(&(next - (update * lr)?)?)?;
        }
        Ok(GroupStats {
            name: self.name.clone(),
            grad_norm,
            clipped_norm,
        })
    }

    /// The optimizer state as named tensors: `{prefix}step` (`[1]`, f64) and, for the
    /// `i`-th variable, `{prefix}m.{i}` and `{prefix}v.{i}` shaped like it (f64 under
    /// [`Precision::F64`], the variable's dtype under [`Precision::Native`]).
    pub fn state_tensors(&self, prefix: &str) -> CResult<Vec<(String, Tensor)>> {
        let dev = self
            .vars
            .first()
            .map_or(Device::Cpu, |v| v.device().clone());
        let mut out = vec![(
            format!("{prefix}step"),
            Tensor::new(&[f64::from(self.t)], &dev)?,
        )];
        for (i, var) in self.vars.iter().enumerate() {
            let (m, v) = match &self.moments {
                Moments::Host { m, v } => (
                    Tensor::from_slice(&m[i], var.shape(), var.device())?,
                    Tensor::from_slice(&v[i], var.shape(), var.device())?,
                ),
                Moments::Native { m, v } => (m[i].clone(), v[i].clone()),
            };
            out.push((format!("{prefix}m.{i}"), m));
            out.push((format!("{prefix}v.{i}"), v));
        }
        Ok(out)
    }

    /// Restore state written by [`Adam::state_tensors`] (under the same `prefix`), looked
    /// up by name through `get`. Every tensor is checked before any is taken, so a failed
    /// load leaves the optimizer as it was; values are converted to this optimizer's
    /// precision, so state saved under one [`Precision`] loads under the other.
    pub fn load_state(
        &mut self,
        prefix: &str,
        get: &dyn Fn(&str) -> Option<Tensor>,
    ) -> Result<(), OptimError> {
        let state = self.read_state(prefix, get)?;
        self.set_state(state);
        Ok(())
    }

    /// Check and convert the state [`Adam::load_state`] would take, without taking it.
    pub(super) fn read_state(
        &self,
        prefix: &str,
        get: &dyn Fn(&str) -> Option<Tensor>,
    ) -> Result<AdamState, OptimError> {
        let fail = |reason: String| OptimError::State {
            group: self.name.clone(),
            reason,
        };
        let candle = |e: candle_core::Error| fail(e.to_string());
        let fetch = |key: String| get(&key).ok_or_else(|| fail(format!("missing tensor `{key}`")));
        let step = fetch(format!("{prefix}step"))?
            .to_dtype(DType::F64)
            .and_then(|t| t.flatten_all()?.to_vec1::<f64>())
            .map_err(candle)?;
        let t = match step.as_slice() {
            [s] if s.is_finite() && *s >= 0.0 && s.fract() == 0.0 && *s <= f64::from(i32::MAX) => {
                *s as i32
            }
            _ => return Err(fail(format!("`{prefix}step` must hold one step count"))),
        };
        let mut ms = Vec::with_capacity(self.vars.len());
        let mut vs = Vec::with_capacity(self.vars.len());
        for (i, var) in self.vars.iter().enumerate() {
            for (key, out) in [
                (format!("{prefix}m.{i}"), &mut ms),
                (format!("{prefix}v.{i}"), &mut vs),
            ] {
                let x = fetch(key.clone())?;
                if x.dims() != var.dims() {
                    return Err(fail(format!(
                        "`{key}` has shape {:?}, the variable has {:?}",
                        x.dims(),
                        var.dims()
                    )));
                }
                out.push(x);
            }
        }
        let moments = match self.config.precision {
            Precision::F64 => {
                let host = |xs: Vec<Tensor>| xs.iter().map(to_f64_vec).collect::<CResult<_>>();
                Moments::Host {
                    m: host(ms).map_err(candle)?,
                    v: host(vs).map_err(candle)?,
                }
            }
            Precision::Native => {
                let like = |xs: Vec<Tensor>| -> CResult<Vec<Tensor>> {
                    xs.into_iter()
                        .zip(&self.vars)
                        .map(|(x, var)| x.to_dtype(var.dtype())?.to_device(var.device()))
                        .collect()
                };
                Moments::Native {
                    m: like(ms).map_err(candle)?,
                    v: like(vs).map_err(candle)?,
                }
            }
        };
        Ok(AdamState { t, moments })
    }

    pub(super) fn set_state(&mut self, state: AdamState) {
        self.t = state.t;
        self.moments = state.moments;
    }
}

/// A step count and moments read by [`Adam::read_state`].
#[derive(Debug)]
pub(super) struct AdamState {
    t: i32,
    moments: Moments,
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
    use std::collections::BTreeMap;

    fn quad_loss(x: &Var, target: &[f32]) -> CResult<Tensor> {
        let t = Tensor::new(target, &Device::Cpu)?;
        (x.as_tensor() - t)?.sqr()?.sum_all()
    }

    fn values(x: &Var) -> Vec<f32> {
        x.as_tensor()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()
    }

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

    /// Saving after two steps and loading into a fresh optimizer continues exactly as the
    /// original does, in either precision and across precisions' storage formats.
    #[test]
    fn state_round_trip_continues_bit_for_bit() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        for precision in [Precision::F64, Precision::Native] {
            let cfg = AdamConfig::new(0.05)
                .with_clip_value(Some(1.0))
                .with_precision(precision);
            let x = Var::new(&[[3.0f32, -1.0], [0.5, 2.0]], &dev)?;
            let b = Var::new(&[0.1f32, -0.2], &dev)?;
            let loss = |x: &Var, b: &Var| -> CResult<Tensor> {
                (x.as_tensor().sqr()?.sum_all()? + (b.as_tensor() * 3.0)?.sum_all()?)?.exp()
            };
            let mut a = Adam::new("a", vec![x.clone(), b.clone()], cfg.clone())?;
            for _ in 0..2 {
                a.step(&loss(&x, &b)?.backward()?)?;
            }
            let saved: BTreeMap<String, Tensor> = a.state_tensors("opt.a.")?.into_iter().collect();
            let mut keys: Vec<&str> = saved.keys().map(String::as_str).collect();
            keys.sort_unstable();
            assert_eq!(
                keys,
                [
                    "opt.a.m.0",
                    "opt.a.m.1",
                    "opt.a.step",
                    "opt.a.v.0",
                    "opt.a.v.1"
                ]
            );
            let x2 = Var::from_tensor(&x.as_tensor().copy()?)?;
            let b2 = Var::from_tensor(&b.as_tensor().copy()?)?;
            let mut c = Adam::new("a", vec![x2.clone(), b2.clone()], cfg)?;
            c.load_state("opt.a.", &|k| saved.get(k).cloned())?;
            assert_eq!(c.steps(), 2);
            a.step(&loss(&x, &b)?.backward()?)?;
            c.step(&loss(&x2, &b2)?.backward()?)?;
            assert_eq!(values(&x), values(&x2), "{precision:?}");
            assert_eq!(values(&b), values(&b2), "{precision:?}");
            // The other precision reads the same state (converted, not bit-exact).
            let other = match precision {
                Precision::F64 => Precision::Native,
                Precision::Native => Precision::F64,
            };
            let mut d = Adam::new(
                "a",
                vec![x2, b2],
                AdamConfig::new(0.05).with_precision(other),
            )?;
            d.load_state("opt.a.", &|k| saved.get(k).cloned())?;
            assert_eq!(d.steps(), 2);
        }
        Ok(())
    }

    #[test]
    fn bad_state_is_refused_and_leaves_the_optimizer_alone() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let x = Var::new(&[1.0f32, 2.0], &dev)?;
        let mut opt = Adam::new("value", vec![x.clone()], AdamConfig::new(0.1))?;
        opt.step(&quad_loss(&x, &[0.0, 0.0])?.backward()?)?;
        let mut saved: BTreeMap<String, Tensor> = opt.state_tensors("")?.into_iter().collect();
        let mut fresh = Adam::new("value", vec![x.clone()], AdamConfig::new(0.1))?;
        saved.insert("v.0".into(), Tensor::zeros(3, DType::F64, &dev)?);
        let err = fresh
            .load_state("", &|k| saved.get(k).cloned())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`value`") && err.contains("`v.0` has shape [3]"),
            "{err}"
        );
        saved.remove("v.0");
        let err = fresh
            .load_state("", &|k| saved.get(k).cloned())
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing tensor `v.0`"), "{err}");
        saved.insert("step".into(), Tensor::new(&[1.5f64], &dev)?);
        let err = fresh
            .load_state("", &|k| saved.get(k).cloned())
            .unwrap_err()
            .to_string();
        assert!(err.contains("step"), "{err}");
        assert_eq!(fresh.steps(), 0);
        Ok(())
    }
}
