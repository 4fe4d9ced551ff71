//! The optimizer state of [`Adam`] as named tensors, for checkpoints: the step count and
//! both moments of every variable, so `train --resume` continues with the same Adam state.

use candle_core::{DType, Device, Result as CResult, Tensor};

use super::adam::{to_f64_vec, Adam, Moments};
use super::{OptimError, Precision};

impl Adam {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::optim::testing::{quad_loss, values};
    use crate::nn::optim::AdamConfig;
    use candle_core::Var;
    use std::collections::BTreeMap;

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
