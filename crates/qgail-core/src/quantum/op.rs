//! The circuit as a candle op: forward = **h** for the batch, backward = a VJP with respect
//! to both the inputs and the parameters (adjoint by default).

use std::cell::Cell;
use std::sync::{Arc, Mutex};

use candle_core::{
    backend::BackendStorage, CpuStorage, CustomOp2, DType, Layout, Result, Shape, Tensor,
};
use serde::{Deserialize, Serialize};

use super::batch::Vjp;
use super::gradients::{shift, shots};
use super::record::Record;
use super::{batch, Circuit};

/// How the circuit's gradient (and, for shots, its value) is computed.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "kebab-case", deny_unknown_fields)]
pub enum GradMethod {
    /// Exact values, adjoint-method VJP (one reverse sweep per sample). The default.
    #[default]
    Adjoint,
    /// Exact values, parameter-shift gradient (eq 21): 2 circuit runs per gate per sample.
    ParamShift,
    /// `shots` seeded measurements per expectation and per shifted run (hardware-faithful).
    /// The forward uses `seed`, the backward `seed + 1` (see [`super::gradients::shots`]).
    Shots { shots: u64, seed: u64 },
}

impl GradMethod {
    /// Parse `adjoint`, `param-shift` or `shots:N[:SEED]`.
    pub fn parse(s: &str) -> std::result::Result<Self, String> {
        match s {
            "adjoint" => Ok(Self::Adjoint),
            "param-shift" | "parameter-shift" => Ok(Self::ParamShift),
            _ => {
                let rest = s.strip_prefix("shots:").ok_or_else(|| {
                    format!("unknown gradient method `{s}` (expected adjoint, param-shift or shots:N[:SEED])")
                })?;
                let mut it = rest.split(':');
                let shots = it.next().and_then(|v| v.parse().ok()).filter(|&v| v > 0);
                let seed = it.next().map_or(Some(0), |v| v.parse().ok());
                match (shots, seed, it.next()) {
                    (Some(shots), Some(seed), None) => {
                        shots::check_shots(shots).map_err(|e| format!("`{s}`: {e}"))?;
                        Ok(Self::Shots { shots, seed })
                    }
                    _ => Err(format!(
                        "bad shots method `{s}` (expected shots:N[:SEED] with N ≥ 1)"
                    )),
                }
            }
        }
    }

    /// Run the forward pass with this method.
    pub fn forward(
        &self,
        c: &Circuit,
        params: &[f64],
        inputs: &[f64],
        batch: usize,
        out: &mut [f64],
    ) -> std::result::Result<(), super::QuantumError> {
        match self {
            Self::Shots { shots, seed } => {
                shots::forward(c, params, inputs, batch, *shots, *seed, out)
            }
            _ => batch::forward(c, params, inputs, batch, out),
        }
    }

    /// Run forward + VJP with this method (the shot estimator uses `seed + 1` here).
    pub fn vjp(
        &self,
        c: &Circuit,
        params: &[f64],
        inputs: &[f64],
        batch: usize,
        cot: &[f64],
    ) -> std::result::Result<Vjp, super::QuantumError> {
        match self {
            Self::Adjoint => batch::vjp(c, params, inputs, batch, cot),
            Self::ParamShift => shift::vjp(c, params, inputs, batch, cot),
            Self::Shots { shots, seed } => {
                shots::vjp(c, params, inputs, batch, cot, *shots, seed.wrapping_add(1))
            }
        }
    }
}

/// The candle op. Arguments: inputs `[B, n_inputs]`, params `[P]` (f32 or f64).
struct CircuitOp {
    circuit: Arc<Circuit>,
    method: GradMethod,
    /// Keep the forward pass for the backward one (adjoint, and only when candle will
    /// differentiate this op: an argument is tracked).
    keep: bool,
    record: Mutex<Option<Record>>,
}

fn to_f64(s: &CpuStorage, l: &Layout) -> Result<Vec<f64>> {
    storage_f64(s, l, "quantum circuit op")
}

/// An op argument's contiguous f32 or f64 storage as f64 (`op` names the op in errors);
/// also the noisy circuit op's (`noise::op`).
pub(crate) fn storage_f64(s: &CpuStorage, l: &Layout, op: &str) -> Result<Vec<f64>> {
    let (a, b) = l
        .contiguous_offsets()
        .ok_or_else(|| candle_core::Error::Msg(format!("{op}: non-contiguous argument")))?;
    match s {
        CpuStorage::F64(v) => Ok(v[a..b].to_vec()),
        CpuStorage::F32(v) => Ok(v[a..b].iter().map(|&x| x as f64).collect()),
        _ => Err(candle_core::Error::Msg(format!(
            "{op}: unsupported dtype {:?} (use f32 or f64)",
            s.dtype()
        ))),
    }
}

fn tensor_f64(t: &Tensor) -> Result<Vec<f64>> {
    t.to_dtype(DType::F64)?.flatten_all()?.to_vec1::<f64>()
}

impl CircuitOp {
    fn dims(&self, l1: &Layout, l2: &Layout) -> Result<usize> {
        let c = &self.circuit;
        let (b, ni) = l1.shape().dims2()?;
        if ni != c.num_inputs() {
            candle_core::bail!(
                "quantum circuit: inputs have {ni} columns but the circuit reads {}",
                c.num_inputs()
            );
        }
        if l2.shape().elem_count() != c.num_params() || l2.shape().rank() != 1 {
            candle_core::bail!(
                "quantum circuit: params must be a vector of {} values, got shape {:?}",
                c.num_params(),
                l2.shape()
            );
        }
        Ok(b)
    }
}

impl CustomOp2 for CircuitOp {
    fn name(&self) -> &'static str {
        "qgail-circuit"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let b = self.dims(l1, l2)?;
        let (x, p) = (to_f64(s1, l1)?, to_f64(s2, l2)?);
        let k = self.circuit.num_outputs();
        let mut out = vec![0.0; b * k];
        if self.keep {
            let rec = batch::forward_recorded(&self.circuit, &p, &x, b, &mut out)?;
            *self.record.lock().unwrap_or_else(|e| e.into_inner()) = rec;
        } else {
            self.method.forward(&self.circuit, &p, &x, b, &mut out)?;
        }
        let storage = match s1.dtype() {
            DType::F32 => CpuStorage::F32(out.into_iter().map(|v| v as f32).collect()),
            _ => CpuStorage::F64(out),
        };
        Ok((storage, Shape::from((b, k))))
    }

    fn bwd(
        &self,
        inputs: &Tensor,
        params: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let (b, ni) = inputs.dims2()?;
        let (x, p, g) = (
            tensor_f64(inputs)?,
            tensor_f64(params)?,
            tensor_f64(grad_res)?,
        );
        let kept = self.record.lock().unwrap_or_else(|e| e.into_inner()).take();
        let r = match kept {
            // The arguments' values are those of the forward pass unless a variable was
            // changed in place in between; then the forward is recomputed.
            Some(rec) if rec.matches(&p, &x) => batch::vjp_recorded(&self.circuit, rec, b, &g)?,
            _ => self.method.vjp(&self.circuit, &p, &x, b, &g)?,
        };
        let dev = inputs.device();
        let dx = Tensor::from_vec(r.dinputs, (b, ni), dev)?.to_dtype(inputs.dtype())?;
        let dp = Tensor::from_vec(r.dparams, params.shape(), dev)?.to_dtype(params.dtype())?;
        Ok((Some(dx), Some(dp)))
    }
}

thread_local! {
    static INFERENCE: Cell<bool> = const { Cell::new(false) };
}

/// Run `f` with circuit ops that keep nothing for a backward pass. By default an op whose
/// arguments candle tracks keeps its forward states (`record.rs`) so that its backward
/// pass does not recompute them; where nothing is differentiated (rollouts, evaluation)
/// that copy is wasted. Ops built inside `f` on this thread can still be differentiated:
/// their backward pass then recomputes the forward, with the same result.
pub fn inference<T>(f: impl FnOnce() -> T) -> T {
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            INFERENCE.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(INFERENCE.with(|c| c.replace(true)));
    f()
}

/// **h** = (⟨O_1⟩, …, ⟨O_K⟩) for each row of `inputs` (`[B, n_inputs]`) with the shared
/// circuit parameters `params` (`[P]`), as a `[B, K]` tensor of the inputs' dtype. Inside
/// a candle graph it is differentiable with respect to both arguments (adjoint VJP).
/// Parameter groups kept as separate `Var`s can be joined with `Tensor::cat` first.
pub fn expectations(inputs: &Tensor, params: &Tensor, circuit: &Arc<Circuit>) -> Result<Tensor> {
    expectations_with(inputs, params, circuit, &GradMethod::Adjoint)
}

/// [`expectations`] with a chosen gradient method.
pub fn expectations_with(
    inputs: &Tensor,
    params: &Tensor,
    circuit: &Arc<Circuit>,
    method: &GradMethod,
) -> Result<Tensor> {
    let op = CircuitOp {
        circuit: circuit.clone(),
        method: method.clone(),
        keep: *method == GradMethod::Adjoint
            && (inputs.track_op() || params.track_op())
            && !INFERENCE.with(Cell::get),
        record: Mutex::new(None),
    };
    inputs.contiguous()?.apply_op2(&params.contiguous()?, op)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shot_counts_are_bounded_before_anything_runs() {
        assert_eq!(
            GradMethod::parse("shots:1000:7"),
            Ok(GradMethod::Shots {
                shots: 1000,
                seed: 7
            })
        );
        let e = GradMethod::parse("shots:100000000000").unwrap_err();
        assert!(
            e.contains("shots = 100000000000") && e.contains("limit of 100000000"),
            "{e}"
        );
        assert!(GradMethod::parse("shots:0").is_err());
    }
}
