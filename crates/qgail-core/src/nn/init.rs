//! How [`super::Mlp`] layers (and any `VarMap`) are initialised, always from qgail's seeded
//! RNG ([`crate::rng`]): PyTorch's uniform default, a scaled uniform, or orthogonal.

use candle_core::{Result as CResult, Tensor};
use candle_nn::VarMap;
use rand::Rng as _;
use rand_distr::{Distribution, StandardNormal, Uniform};
use serde::{Deserialize, Serialize};

use crate::rng::Rng;

/// How a layer's weights and biases are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Init {
    /// PyTorch's `nn.Linear` default: weights and biases from U(−1/√fan_in, 1/√fan_in).
    TorchDefault,
    /// Orthogonal weights scaled by `gain`, zero biases (the CleanRL / SB3 choice for PPO:
    /// √2 for hidden layers, 0.01 for a policy head, 1 for a value head).
    Orthogonal { gain: f64 },
    /// `scale · u` for every weight and then every bias, u drawn one at a time from the
    /// half-open U[−1/√fan_in, 1/√fan_in) with `rand`'s `random_range`, the product taken
    /// in f64 and rounded to f32. `scale = 1` is PyTorch's default again, but not bit for bit
    /// the same draws as [`Init::TorchDefault`] (closed range, another rounding of the same
    /// random word). The (Q)GAIL networks use it: scale 1 for hidden layers, a small output
    /// scale (0.01 policy head, 0.1 discriminator) to start near uniform / D = ½.
    ScaledUniform { scale: f64 },
}

/// Draw one layer's `(weight [out·in] row-major, bias [out])`.
pub(crate) fn init_layer(
    init: Init,
    fan_in: usize,
    fan_out: usize,
    rng: &mut Rng,
) -> (Vec<f32>, Vec<f32>) {
    match init {
        Init::TorchDefault => {
            let bound = 1.0 / (fan_in as f64).sqrt();
            let u = Uniform::new_inclusive(-bound, bound).expect("finite bound");
            let w = (0..fan_in * fan_out)
                .map(|_| u.sample(rng) as f32)
                .collect();
            let b = (0..fan_out).map(|_| u.sample(rng) as f32).collect();
            (w, b)
        }
        Init::Orthogonal { gain } => (orthogonal(fan_out, fan_in, gain, rng), vec![0.0; fan_out]),
        Init::ScaledUniform { scale } => {
            let bound = 1.0 / (fan_in as f64).sqrt();
            let mut draw = || (scale * rng.random_range(-bound..bound)) as f32;
            let w = (0..fan_in * fan_out).map(|_| draw()).collect();
            let b = (0..fan_out).map(|_| draw()).collect();
            (w, b)
        }
    }
}

/// A `rows × cols` matrix with orthonormal rows (or columns, whichever are fewer), times
/// `gain`: QR of a standard-normal matrix with the signs of `diag(R)` folded into `Q`
/// (Saxe et al. 2014; the same construction as `torch.nn.init.orthogonal_`).
pub fn orthogonal(rows: usize, cols: usize, gain: f64, rng: &mut Rng) -> Vec<f32> {
    let (tall, short) = (rows.max(cols), rows.min(cols));
    let a = nalgebra::DMatrix::<f64>::from_fn(tall, short, |_, _| StandardNormal.sample(rng));
    let qr = a.qr();
    let (mut q, r) = (qr.q(), qr.r());
    for j in 0..short {
        if r[(j, j)] < 0.0 {
            q.column_mut(j).neg_mut();
        }
    }
    // q is tall × short; we need rows × cols.
    let mut out = Vec::with_capacity(rows * cols);
    for i in 0..rows {
        for j in 0..cols {
            let v = if rows >= cols { q[(i, j)] } else { q[(j, i)] };
            out.push((gain * v) as f32);
        }
    }
    out
}

/// Re-initialise every floating-point variable of a `VarMap` (e.g. one built through a
/// `VarBuilder`) from `rng`, visiting names in sorted order so the result does not depend
/// on `HashMap` iteration order. `init_for(name, shape)` picks the rule: matrices use
/// `[out, in]` fan conventions; vectors (biases) follow the rule's bias choice.
pub fn reinit_varmap(
    varmap: &VarMap,
    rng: &mut Rng,
    init_for: impl Fn(&str, &[usize]) -> Init,
) -> CResult<()> {
    let data = varmap.data().lock().expect("VarMap lock");
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    for name in names {
        let var = &data[name];
        if !var.dtype().is_float() {
            continue;
        }
        let dims = var.dims().to_vec();
        let init = init_for(name, &dims);
        let values: Vec<f32> = match dims.as_slice() {
            [out, inp] => init_layer(init, *inp, *out, rng).0,
            [n] => match init {
                Init::TorchDefault | Init::ScaledUniform { .. } => init_layer(init, *n, 1, rng).0,
                Init::Orthogonal { .. } => vec![0.0; *n],
            },
            _ => {
                let n: usize = dims.iter().product();
                let fan_in = dims.iter().skip(1).product::<usize>().max(1);
                let fan_out = n / fan_in;
                init_layer(init, fan_in, fan_out, rng).0
            }
        };
        let t = Tensor::from_vec(values, dims.as_slice(), var.device())?.to_dtype(var.dtype())?;
        var.set(&t)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng;
    use candle_core::{DType, Device};

    #[test]
    fn orthogonal_rows_are_orthonormal_times_gain() {
        for (rows, cols) in [(3, 5), (5, 3), (4, 4)] {
            let w = orthogonal(rows, cols, 2.0, &mut rng(2));
            let m = nalgebra::DMatrix::from_row_slice(rows, cols, &w).map(|x| x as f64);
            let g = if rows <= cols {
                &m * m.transpose()
            } else {
                m.transpose() * &m
            };
            let k = rows.min(cols);
            let want = nalgebra::DMatrix::<f64>::identity(k, k) * 4.0;
            assert!((g - want).abs().max() < 1e-5, "{rows}x{cols}");
        }
    }

    #[test]
    fn reinit_varmap_is_order_independent_and_seeded() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let build = || -> anyhow::Result<VarMap> {
            let vm = VarMap::new();
            let vb = candle_nn::VarBuilder::from_varmap(&vm, DType::F32, &dev);
            candle_nn::linear(3, 4, vb.pp("b"))?;
            candle_nn::linear(4, 2, vb.pp("a"))?;
            Ok(vm)
        };
        let (x, y) = (build()?, build()?);
        reinit_varmap(&x, &mut rng(9), |_, _| Init::TorchDefault)?;
        reinit_varmap(&y, &mut rng(9), |_, _| Init::TorchDefault)?;
        let get = |vm: &VarMap, n: &str| {
            vm.data().lock().unwrap()[n]
                .as_tensor()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()
        };
        assert_eq!(get(&x, "a.weight"), get(&y, "a.weight"));
        assert_eq!(get(&x, "b.bias"), get(&y, "b.bias"));
        Ok(())
    }
}
