//! One Adam(W) optimizer per parameter group, with the two clipping rules of the paper:
//! element-wise clipping to [−v, v] (table D1, figure D3) and global-L2-norm clipping per
//! group (appendix D: ‖∇θ‖₂ ≤ 3). Each step reports the group's gradient norm *before*
//! clipping, which is what figure D2 plots (the "gradient anomaly").
//!
//! The moments are plain tensors so a checkpoint can save them and `--resume` continues
//! with the same optimizer state.

use candle_core::backprop::GradStore;
use candle_core::{Result, Tensor, Var};

/// Hyperparameters of one group's optimizer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamParams {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    /// Decoupled weight decay (AdamW); 0 = Adam.
    pub weight_decay: f64,
    /// Element-wise gradient clip value (0 = off).
    pub clip_value: f64,
    /// Global-norm bound of the group's gradient (0 = off).
    pub max_grad_norm: f64,
}

impl AdamParams {
    /// Adam with the usual β = (0.9, 0.999), ε = 1e-8 and no clipping.
    pub fn adam(lr: f64) -> Self {
        Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
            clip_value: 0.0,
            max_grad_norm: 0.0,
        }
    }
}

/// Adam over one named group of variables.
pub struct GroupAdam {
    pub name: String,
    vars: Vec<Var>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    t: u64,
    pub params: AdamParams,
}

impl GroupAdam {
    pub fn new(name: impl Into<String>, vars: Vec<Var>, params: AdamParams) -> Result<Self> {
        let m = vars
            .iter()
            .map(|v| v.zeros_like())
            .collect::<Result<Vec<_>>>()?;
        let v = vars
            .iter()
            .map(|v| v.zeros_like())
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            name: name.into(),
            vars,
            m,
            v,
            t: 0,
            params,
        })
    }

    /// Number of scalar parameters in the group.
    pub fn num_params(&self) -> usize {
        self.vars.iter().map(|v| v.elem_count()).sum()
    }

    /// The group's variables.
    pub fn vars(&self) -> &[Var] {
        &self.vars
    }

    /// L2 norm of the group's gradient in `grads` (missing gradients count as zero).
    pub fn grad_norm(&self, grads: &GradStore) -> Result<f64> {
        let mut sq = 0.0f64;
        for var in &self.vars {
            if let Some(g) = grads.get(var.as_tensor()) {
                sq += g
                    .sqr()?
                    .sum_all()?
                    .to_dtype(candle_core::DType::F64)?
                    .to_scalar::<f64>()?;
            }
        }
        Ok(sq.sqrt())
    }

    /// One update from `grads`; returns the gradient norm before clipping.
    pub fn step(&mut self, grads: &GradStore) -> Result<f64> {
        let norm = self.grad_norm(grads)?;
        let p = self.params;
        let norm_scale = if p.max_grad_norm > 0.0 && norm > p.max_grad_norm {
            p.max_grad_norm / (norm + 1e-12)
        } else {
            1.0
        };
        self.t += 1;
        let bc1 = 1.0 - p.beta1.powi(self.t as i32);
        let bc2 = 1.0 - p.beta2.powi(self.t as i32);
        for ((var, m), v) in self
            .vars
            .iter()
            .zip(self.m.iter_mut())
            .zip(self.v.iter_mut())
        {
            let Some(g) = grads.get(var.as_tensor()) else {
                continue;
            };
            let mut g = g.clone();
            if p.clip_value > 0.0 {
                g = g.clamp(-p.clip_value, p.clip_value)?;
            }
            if norm_scale != 1.0 {
                g = (g * norm_scale)?;
            }
            *m = ((&*m * p.beta1)? + (&g * (1.0 - p.beta1))?)?;
            *v = ((&*v * p.beta2)? + (g.sqr()? * (1.0 - p.beta2))?)?;
            let m_hat = (&*m / bc1)?;
            let v_hat = (&*v / bc2)?;
            let update = (m_hat / (v_hat.sqrt()? + p.eps)?)?;
            let mut next = var.as_tensor().clone();
            if p.weight_decay > 0.0 {
                next = (next * (1.0 - p.lr * p.weight_decay))?;
            }
            var.set(&(next - (update * p.lr)?)?)?;
        }
        Ok(norm)
    }

    /// Optimizer state as named tensors for a checkpoint.
    pub fn state_tensors(&self, prefix: &str) -> Result<Vec<(String, Tensor)>> {
        let dev = self
            .vars
            .first()
            .map(|v| v.device().clone())
            .unwrap_or(candle_core::Device::Cpu);
        let mut out = vec![(format!("{prefix}.t"), Tensor::new(&[self.t as f64], &dev)?)];
        for (i, (m, v)) in self.m.iter().zip(&self.v).enumerate() {
            out.push((format!("{prefix}.m{i}"), m.clone()));
            out.push((format!("{prefix}.v{i}"), v.clone()));
        }
        Ok(out)
    }

    /// Restore state written by [`GroupAdam::state_tensors`].
    pub fn load_state(&mut self, prefix: &str, get: &dyn Fn(&str) -> Option<Tensor>) -> Result<()> {
        let missing =
            |k: &str| candle_core::Error::Msg(format!("checkpoint lacks optimizer state `{k}`"));
        let t = get(&format!("{prefix}.t")).ok_or_else(|| missing(&format!("{prefix}.t")))?;
        self.t = t.to_vec1::<f64>()?[0] as u64;
        for i in 0..self.m.len() {
            let (km, kv) = (format!("{prefix}.m{i}"), format!("{prefix}.v{i}"));
            let m = get(&km).ok_or_else(|| missing(&km))?;
            let v = get(&kv).ok_or_else(|| missing(&kv))?;
            if m.dims() != self.m[i].dims() || v.dims() != self.v[i].dims() {
                candle_core::bail!("optimizer state `{km}` has the wrong shape");
            }
            self.m[i] = m;
            self.v[i] = v;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    #[test]
    fn adam_first_step_moves_by_lr_and_clips() -> Result<()> {
        let dev = Device::Cpu;
        let x = Var::new(&[1.0f32, -2.0], &dev)?;
        let mut opt = GroupAdam::new("x", vec![x.clone()], AdamParams::adam(0.1))?;
        // loss = 10·Σx²: gradient (20, −40), norm √2000.
        let grads = (x.as_tensor().sqr()?.sum_all()? * 10.0)?.backward()?;
        let norm = opt.step(&grads)?;
        assert!((norm - 2000f64.sqrt()).abs() < 1e-3);
        let after = x.as_tensor().to_vec1::<f32>()?;
        // First Adam step is lr·sign(g).
        assert!(
            (after[0] - 0.9).abs() < 1e-5 && (after[1] + 1.9).abs() < 1e-5,
            "{after:?}"
        );

        // Element-wise clipping: gradient (100, 0.5) becomes (1, 0.5) before the moments.
        let y = Var::new(&[1.0f32, 1.0], &dev)?;
        let mut p = AdamParams::adam(0.1);
        p.clip_value = 1.0;
        let mut opt = GroupAdam::new("y", vec![y.clone()], p)?;
        let w = Tensor::new(&[100.0f32, 0.5], &dev)?;
        let grads = (y.as_tensor() * &w)?.sum_all()?.backward()?;
        opt.step(&grads)?;
        let state = opt.state_tensors("y")?;
        let m0 = state[1].1.to_vec1::<f32>()?;
        assert!(
            (m0[0] - 0.1).abs() < 1e-6 && (m0[1] - 0.05).abs() < 1e-6,
            "clipped first moment {m0:?}"
        );

        // Norm clipping: gradient (3, 4) with bound 1 becomes (0.6, 0.8).
        let z = Var::new(&[0.0f32, 0.0], &dev)?;
        let mut p = AdamParams::adam(0.1);
        p.max_grad_norm = 1.0;
        let mut opt = GroupAdam::new("z", vec![z.clone()], p)?;
        let grads = (z.as_tensor() * Tensor::new(&[3.0f32, 4.0], &dev)?)?
            .sum_all()?
            .backward()?;
        assert!((opt.step(&grads)? - 5.0).abs() < 1e-6);
        let m = opt.state_tensors("z")?[1].1.to_vec1::<f32>()?;
        assert!(
            (m[0] - 0.06).abs() < 1e-6 && (m[1] - 0.08).abs() < 1e-6,
            "{m:?}"
        );
        Ok(())
    }
}
