//! The noisy circuit as a candle op, for training under noise: forward = the noisy **h**
//! (exact, or estimated from finite shots), backward = a VJP with respect to the inputs and
//! the parameters, either the exact adjoint sweep on the density matrix
//! ([`super::adjoint`]) or the parameter-shift rule on noisy (shot) estimates
//! ([`super::shift`]). Every call counts what it spends in a [`Ledger`].
//!
//! Seeding: call c (the ledger's counter) uses seed_c = the first draw of
//! `rng::stream(seed, c)`; its forward pass simulates with the seed `stream(seed_c, 0)`'s
//! first draw and its backward pass with `stream(seed_c, 1)`'s, and within them rows (and
//! shifted runs) have streams of their own. No draw depends on a thread.

use std::fmt;
use std::sync::Arc;

use candle_core::{
    backend::BackendStorage, CpuStorage, CustomOp2, DType, Layout, Result, Shape, Tensor,
};
use rand::Rng as _;

use super::ledger::Ledger;
use super::{adjoint, shift, NoiseModel, Simulation};
use crate::quantum::Circuit;

/// How the gradient of the noisy expectations is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoisyGradient {
    /// Exact: the adjoint sweep on the density matrix (exact expectations only).
    DensityMatrix,
    /// The parameter-shift rule, every shifted circuit simulated by the [`Simulation`]
    /// (with its shots, if any): what a device would run.
    ParameterShift,
}

impl NoisyGradient {
    /// Parse `density-matrix` or `parameter-shift`.
    pub fn parse(text: &str) -> std::result::Result<Self, String> {
        match text.trim() {
            "density-matrix" | "dm" => Ok(Self::DensityMatrix),
            "parameter-shift" | "param-shift" => Ok(Self::ParameterShift),
            t => Err(format!(
                "unknown noisy gradient method `{t}` (expected density-matrix or parameter-shift)"
            )),
        }
    }
}

impl fmt::Display for NoisyGradient {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::DensityMatrix => "density-matrix",
            Self::ParameterShift => "parameter-shift",
        })
    }
}

/// A circuit's device: the noise model, how it is simulated (method, shots, seed), the
/// gradient method and the ledger every call reports to.
#[derive(Clone, Debug)]
pub struct NoisyDevice {
    pub model: NoiseModel,
    pub sim: Simulation,
    pub gradient: NoisyGradient,
    pub ledger: Arc<Ledger>,
}

impl NoisyDevice {
    /// Check the combination: the exact gradient needs the exact density matrix.
    pub fn new(
        model: NoiseModel,
        sim: Simulation,
        gradient: NoisyGradient,
    ) -> std::result::Result<Self, String> {
        if gradient == NoisyGradient::DensityMatrix
            && (sim.shots().is_some() || sim.method() != super::Method::DensityMatrix)
        {
            return Err("the density-matrix gradient is exact: it needs exact expectations on the density matrix (use parameter-shift for shots or trajectories)".into());
        }
        Ok(Self {
            model,
            sim,
            gradient,
            ledger: Arc::new(Ledger::new()),
        })
    }

    /// Shots one execution of `c` spends: `shots` per measurement basis.
    pub fn shots_per_execution(&self, c: &Circuit) -> u64 {
        self.sim
            .shots()
            .map_or(0, |s| s * crate::quantum::shots::groups(c).len() as u64)
    }
}

struct NoisyOp {
    circuit: Arc<Circuit>,
    device: NoisyDevice,
    /// seed_c of this call (module docs).
    seed: u64,
}

fn to_f64(s: &CpuStorage, l: &Layout) -> Result<Vec<f64>> {
    crate::quantum::op::storage_f64(s, l, "noisy circuit op")
}

fn msg(e: impl fmt::Display) -> candle_core::Error {
    candle_core::Error::Msg(format!("noisy circuit: {e}"))
}

impl NoisyOp {
    fn phase_sim(&self, phase: u64) -> Simulation {
        let s = crate::rng::stream(self.seed, phase).random();
        self.device.sim.with_seed(s)
    }
}

impl CustomOp2 for NoisyOp {
    fn name(&self) -> &'static str {
        "qgail-noisy-circuit"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let c = &self.circuit;
        let (b, _) = l1.shape().dims2()?;
        let (x, p) = (to_f64(s1, l1)?, to_f64(s2, l2)?);
        let d = &self.device;
        let h = super::estimate(c, &p, &x, b, &d.model, &self.phase_sim(0))
            .map_err(msg)?
            .values;
        d.ledger.add(b as u64, b as u64 * d.shots_per_execution(c));
        let storage = match s1.dtype() {
            DType::F32 => CpuStorage::F32(h.into_iter().map(|v| v as f32).collect()),
            _ => CpuStorage::F64(h),
        };
        Ok((storage, Shape::from((b, c.num_outputs()))))
    }

    fn bwd(
        &self,
        inputs: &Tensor,
        params: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let f64s = |t: &Tensor| t.to_dtype(DType::F64)?.flatten_all()?.to_vec1::<f64>();
        let (b, ni) = inputs.dims2()?;
        let (x, p, g) = (f64s(inputs)?, f64s(params)?, f64s(grad_res)?);
        let (c, d) = (&self.circuit, &self.device);
        let r = match d.gradient {
            NoisyGradient::DensityMatrix => {
                d.ledger.add_shortcut(b as u64 * shift::runs_per_row(c));
                adjoint::vjp(c, &p, &x, b, &g, &d.model)
            }
            NoisyGradient::ParameterShift => {
                let runs = b as u64 * shift::runs_per_row(c);
                d.ledger.add(runs, runs * d.shots_per_execution(c));
                shift::vjp(c, &p, &x, b, &g, &d.model, &self.phase_sim(1))
            }
        }
        .map_err(msg)?;
        let dev = inputs.device();
        let dx = Tensor::from_vec(r.dinputs, (b, ni), dev)?.to_dtype(inputs.dtype())?;
        let dp = Tensor::from_vec(r.dparams, params.shape(), dev)?.to_dtype(params.dtype())?;
        Ok((Some(dx), Some(dp)))
    }
}

/// Noisy **h** `[B, K]` for inputs `[B, n_inputs]` and parameters `[P]` on `device`,
/// differentiable in a candle graph with respect to both (module docs).
pub fn expectations(
    inputs: &Tensor,
    params: &Tensor,
    circuit: &Arc<Circuit>,
    device: &NoisyDevice,
) -> Result<Tensor> {
    let (_, ni) = inputs.dims2()?;
    if ni != circuit.num_inputs() || params.elem_count() != circuit.num_params() {
        candle_core::bail!(
            "noisy circuit: inputs have {ni} columns and params {} values, the circuit needs {} and {}",
            params.elem_count(),
            circuit.num_inputs(),
            circuit.num_params()
        );
    }
    let call = device.ledger.next_call();
    let op = NoisyOp {
        circuit: circuit.clone(),
        device: device.clone(),
        seed: crate::rng::stream(device.sim.seed(), call).random(),
    };
    inputs.contiguous()?.apply_op2(&params.contiguous()?, op)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::AnsatzConfig;
    use candle_core::{Device, Var};

    fn grads(device: &NoisyDevice) -> (Vec<f64>, Vec<f64>) {
        let c = Arc::new(AnsatzConfig::new(2, 2, "Z0 Z1").build().unwrap());
        let dev = Device::Cpu;
        let p = Var::from_vec(c.init_params(1), c.num_params(), &dev).unwrap();
        let x = Var::from_vec(vec![0.3, -0.2, 0.9, 0.4], (2, 2), &dev).unwrap();
        let h = expectations(x.as_tensor(), p.as_tensor(), &c, device).unwrap();
        let g = h.sum_all().unwrap().backward().unwrap();
        let v = |t: &Tensor| g.get(t).unwrap().flatten_all().unwrap().to_vec1().unwrap();
        (v(p.as_tensor()), v(x.as_tensor()))
    }

    #[test]
    fn both_gradients_agree_and_the_ledger_counts_them() {
        let m = NoiseModel::parse("depolarizing:0.02,amplitude-damping:0.01").unwrap();
        let sim = Simulation::density_matrix();
        let dm = NoisyDevice::new(m, sim, NoisyGradient::DensityMatrix).unwrap();
        let ps = NoisyDevice::new(m, sim, NoisyGradient::ParameterShift).unwrap();
        let (a, b) = (grads(&dm), grads(&ps));
        for (u, v) in a.0.iter().chain(&a.1).zip(b.0.iter().chain(&b.1)) {
            assert!((u - v).abs() < 1e-12, "{u} vs {v}");
        }
        let c = AnsatzConfig::new(2, 2, "Z0 Z1").build().unwrap();
        // The exact sweep runs nothing more, and counts what the shift rule would have run.
        let d = dm.ledger.spent();
        assert_eq!(d.train_circuits, 2);
        assert_eq!(d.shortcut_circuits, 2 * shift::runs_per_row(&c));
        assert_eq!(ps.ledger.spent().shortcut_circuits, 0);
        assert_eq!(
            ps.ledger.spent().train_circuits,
            2 + 2 * shift::runs_per_row(&c)
        );
        let shots = sim.with_shots(10).unwrap();
        assert!(NoisyDevice::new(m, shots, NoisyGradient::DensityMatrix).is_err());
        let ps = NoisyDevice::new(m, shots, NoisyGradient::ParameterShift).unwrap();
        grads(&ps);
        let s = ps.ledger.spent();
        assert_eq!(s.train_shots, 10 * s.train_circuits);
        assert_eq!(s.calls, 1);
    }
}
