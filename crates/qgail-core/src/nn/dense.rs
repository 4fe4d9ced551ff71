//! One fully connected layer `y = σ(x Wᵀ + b)` as a single candle op, forward and backward.
//!
//! Written as candle ops, a layer is a matrix product, a broadcast bias add and an activation,
//! and its backward pass another six ops (the activation's derivative, two products, a
//! transpose, a reduction over the batch for the bias, accumulations), each allocating a
//! tensor. On the widths of this project (64-unit layers, minibatches of a few hundred rows)
//! that dispatch cost the same as the arithmetic, and candle's product asks the operating
//! system for the number of CPU cores on every call. [`dense`] does the same arithmetic in
//! one pass each way, with the matrix products on `gemm` (the kernels candle itself calls) on
//! the calling thread.
//!
//! **Forward** (`x`: `[B, in]`, `W`: `[out, in]`, `b`: `[out]`):
//! `z = x Wᵀ` by the same `gemm` call as candle's `matmul`, then `z + b` and σ in one loop,
//! so with [`Epilogue::Identity`] the output is bit for bit candle's
//! `x.matmul(&w.t())?.broadcast_add(&b)?`; with [`Epilogue::Tanh`] σ is [`super::tanh`]'s
//! kernel.
//!
//! **Backward** with `g = ∂L/∂y`: `g_z = g ⊙ σ'(z)` (`1 − y²` for tanh, from the output),
//! `∂L/∂x = g_z W`, `∂L/∂W = g_zᵀ x`, `∂L/∂b = Σ_rows g_z` (summed row by row in order). These
//! are the sums candle's autodiff forms; the products may group the terms of their sums
//! differently, so the gradients agree with candle's to f32 rounding (the unit tests bound the
//! difference against the f64 reference [`dense_reference`]). The input's gradient is skipped
//! when the input is not part of a graph (a batch of observations).

use candle_core::{
    CpuStorage, CustomOp3, DType, Layout, Result as CResult, Shape, Storage, Tensor,
};
use gemm::Parallelism;

use super::tanh::{f32_data, tanh_grad, tanh_in_place};

/// The non-linearity fused into the layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Epilogue {
    /// `y = z` (output layers, linear models).
    Identity,
    /// `y = tanh(z)`.
    Tanh,
}

/// `σ(x Wᵀ + b)` for f32 CPU tensors `x: [B, in]`, `w: [out, in]`, `b: [out]`; other dtypes and
/// devices take candle's own ops.
pub fn dense(x: &Tensor, w: &Tensor, b: &Tensor, epilogue: Epilogue) -> CResult<Tensor> {
    let fused = [x, w, b]
        .iter()
        .all(|t| t.dtype() == DType::F32 && t.device().is_cpu());
    if !fused || x.rank() != 2 {
        let z = x.matmul(&w.t()?)?.broadcast_add(b)?;
        return match epilogue {
            Epilogue::Identity => Ok(z),
            Epilogue::Tanh => z.tanh(),
        };
    }
    let (x, w, b) = (x.contiguous()?, w.contiguous()?, b.contiguous()?);
    x.apply_op3(&w, &b, DenseOp { epilogue })
}

/// The plain reference, in f64 with the obvious loops: `y[r][o] = σ(b[o] + Σᵢ x[r][i] w[o][i])`.
pub fn dense_reference(
    x: &[f32],
    w: &[f32],
    b: &[f32],
    rows: usize,
    epilogue: Epilogue,
) -> Vec<f64> {
    let (out, inp) = (b.len(), w.len() / b.len());
    let mut y = vec![0f64; rows * out];
    for r in 0..rows {
        for o in 0..out {
            let mut z = b[o] as f64;
            for i in 0..inp {
                z += x[r * inp + i] as f64 * w[o * inp + i] as f64;
            }
            y[r * out + o] = match epilogue {
                Epilogue::Identity => z,
                Epilogue::Tanh => z.tanh(),
            };
        }
    }
    y
}

/// `dst[m×n] = lhs[m×k] · rhs[k×n]`, each operand given by its row and column strides (in
/// elements), `dst` row-major; on the calling thread.
#[allow(clippy::too_many_arguments)]
fn matmul(
    (m, n, k): (usize, usize, usize),
    dst: &mut [f32],
    lhs: &[f32],
    (lhs_rs, lhs_cs): (usize, usize),
    rhs: &[f32],
    (rhs_rs, rhs_cs): (usize, usize),
) {
    if m == 0 || n == 0 {
        return;
    }
    assert_eq!(dst.len(), m * n, "matmul: destination size");
    if k == 0 {
        dst.fill(0.0);
        return;
    }
    let last = |rs: usize, cs: usize, r: usize, c: usize| (r - 1) * rs + (c - 1) * cs;
    assert!(last(lhs_rs, lhs_cs, m, k) < lhs.len(), "matmul: lhs bounds");
    assert!(last(rhs_rs, rhs_cs, k, n) < rhs.len(), "matmul: rhs bounds");
    // SAFETY: every index gemm reads or writes lies inside the slices (asserted above), and
    // `dst` does not alias the operands (it is a distinct `&mut`).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            false,
            lhs.as_ptr(),
            lhs_cs as isize,
            lhs_rs as isize,
            rhs.as_ptr(),
            rhs_cs as isize,
            rhs_rs as isize,
            0.0,
            1.0,
            false,
            false,
            false,
            Parallelism::None,
        )
    }
}

/// Runs `f` on the contiguous f32 data of a CPU tensor.
fn with_f32<R>(t: &Tensor, what: &str, f: impl FnOnce(&[f32]) -> CResult<R>) -> CResult<R> {
    let t = t.contiguous()?;
    let (storage, layout) = t.storage_and_layout();
    match &*storage {
        Storage::Cpu(s) => f(f32_data(s, layout, what)?),
        _ => candle_core::bail!("qgail-dense: {what} must be on the CPU"),
    }
}

struct DenseOp {
    epilogue: Epilogue,
}

impl CustomOp3 for DenseOp {
    fn name(&self) -> &'static str {
        "qgail-dense"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> CResult<(CpuStorage, Shape)> {
        let (rows, inp) = l1.shape().dims2()?;
        let (out, w_in) = l2.shape().dims2()?;
        if w_in != inp || l3.shape().dims() != [out] {
            candle_core::bail!(
                "qgail-dense: input {:?}, weight {:?} and bias {:?} do not fit",
                l1.shape(),
                l2.shape(),
                l3.shape()
            );
        }
        let (x, w, b) = (
            f32_data(s1, l1, "input")?,
            f32_data(s2, l2, "weight")?,
            f32_data(s3, l3, "bias")?,
        );
        let mut y = vec![0f32; rows * out];
        // z = x · Wᵀ: rhs[i, o] = W[o, i] has row stride 1 and column stride `inp`.
        matmul((rows, out, inp), &mut y, x, (inp, 1), w, (1, inp));
        for row in y.chunks_exact_mut(out) {
            for (z, &bias) in row.iter_mut().zip(b) {
                *z += bias;
            }
        }
        if self.epilogue == Epilogue::Tanh {
            tanh_in_place(&mut y);
        }
        Ok((CpuStorage::F32(y), Shape::from((rows, out))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _b: &Tensor,
        res: &Tensor,
        grad_res: &Tensor,
    ) -> CResult<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (rows, out) = res.dims2()?;
        let inp = w.dim(1)?;
        // g_z = g ⊙ σ'(z).
        let gz = with_f32(grad_res, "gradient", |g| match self.epilogue {
            Epilogue::Identity => Ok(g.to_vec()),
            Epilogue::Tanh => with_f32(res, "output", |y| Ok(tanh_grad(y, g))),
        })?;
        // ∂L/∂b: rows summed in order.
        let mut db = vec![0f32; out];
        for row in gz.chunks_exact(out) {
            for (acc, &v) in db.iter_mut().zip(row) {
                *acc += v;
            }
        }
        // ∂L/∂W = g_zᵀ x: lhs[o, r] = g_z[r, o] (row stride 1, column stride `out`).
        let mut dw = vec![0f32; out * inp];
        with_f32(x, "input", |xv| {
            matmul((out, inp, rows), &mut dw, &gz, (1, out), xv, (inp, 1));
            Ok(())
        })?;
        // ∂L/∂x = g_z W, only when the input carries a gradient.
        let dx = if x.track_op() {
            let mut dx = vec![0f32; rows * inp];
            with_f32(w, "weight", |wv| {
                matmul((rows, inp, out), &mut dx, &gz, (out, 1), wv, (inp, 1));
                Ok(())
            })?;
            Some(Tensor::from_vec(dx, (rows, inp), x.device())?)
        } else {
            None
        };
        let dev = w.device();
        Ok((
            dx,
            Some(Tensor::from_vec(dw, (out, inp), dev)?),
            Some(Tensor::from_vec(db, out, dev)?),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng;
    use candle_core::{Device, Var};
    use rand::Rng as _;

    fn random(n: usize, seed: u64) -> Vec<f32> {
        let mut r = rng(seed);
        (0..n).map(|_| r.random_range(-1.0..1.0)).collect()
    }

    fn flat(t: &Tensor) -> Vec<f32> {
        t.flatten_all().unwrap().to_vec1::<f32>().unwrap()
    }

    /// candle's composition of the same layer, the reference for the gradients.
    fn candle_layer(x: &Tensor, w: &Tensor, b: &Tensor, e: Epilogue) -> CResult<Tensor> {
        let z = x.matmul(&w.t()?)?.broadcast_add(b)?;
        match e {
            Epilogue::Identity => Ok(z),
            Epilogue::Tanh => z.tanh(),
        }
    }

    #[test]
    fn forward_is_candles_product_bit_for_bit_and_near_the_f64_reference() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        for (rows, inp, out) in [(1, 4, 64), (400, 64, 64), (37, 5, 3), (512, 64, 1)] {
            let (xv, wv, bv) = (random(rows * inp, 1), random(out * inp, 2), random(out, 3));
            let x = Tensor::from_vec(xv.clone(), (rows, inp), &dev)?;
            let w = Tensor::from_vec(wv.clone(), (out, inp), &dev)?;
            let b = Tensor::from_vec(bv.clone(), out, &dev)?;
            for e in [Epilogue::Identity, Epilogue::Tanh] {
                let ours = flat(&dense(&x, &w, &b, e)?);
                let reference = dense_reference(&xv, &wv, &bv, rows, e);
                for (p, q) in ours.iter().zip(&reference) {
                    // f32 accumulation over `inp` terms of magnitude ≤ 1.
                    assert!(
                        (*p as f64 - q).abs() <= 1e-6 * (inp as f64 + 1.0),
                        "{p} vs {q}"
                    );
                }
                if e == Epilogue::Identity {
                    assert_eq!(ours, flat(&candle_layer(&x, &w, &b, e)?));
                }
            }
        }
        Ok(())
    }

    #[test]
    fn gradients_match_candles_autodiff() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let (rows, inp, out) = (300, 7, 64);
        let x = Var::from_tensor(&Tensor::from_vec(random(rows * inp, 4), (rows, inp), &dev)?)?;
        let w = Var::from_tensor(&Tensor::from_vec(random(out * inp, 5), (out, inp), &dev)?)?;
        let b = Var::from_tensor(&Tensor::from_vec(random(out, 6), out, &dev)?)?;
        let up = Tensor::from_vec(random(rows * out, 7), (rows, out), &dev)?;
        for e in [Epilogue::Identity, Epilogue::Tanh] {
            let loss = |y: Tensor| y.mul(&up).unwrap().sum_all().unwrap();
            let ours = loss(dense(&x, &w, &b, e)?).backward()?;
            let theirs = loss(candle_layer(&x, &w, &b, e)?).backward()?;
            for v in [&x, &w, &b] {
                let p = flat(ours.get(v.as_tensor()).expect("our gradient"));
                let q = flat(theirs.get(v.as_tensor()).expect("candle's gradient"));
                let scale = q.iter().fold(1f32, |m, v| m.max(v.abs()));
                for (a, c) in p.iter().zip(&q) {
                    assert!((a - c).abs() <= 1e-5 * scale, "{a} vs {c}");
                }
            }
        }
        Ok(())
    }

    #[test]
    fn an_input_without_a_graph_gets_no_gradient_and_shapes_are_checked() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let x = Tensor::from_vec(random(8, 8), (2, 4), &dev)?;
        let w = Var::from_tensor(&Tensor::from_vec(random(12, 9), (3, 4), &dev)?)?;
        let b = Var::from_tensor(&Tensor::zeros(3, DType::F32, &dev)?)?;
        let g = dense(&x, &w, &b, Epilogue::Tanh)?.sum_all()?.backward()?;
        assert!(g.get(&x).is_none());
        assert_eq!(g.get(w.as_tensor()).unwrap().dims(), &[3, 4]);
        let bad = Tensor::zeros(5, DType::F32, &dev)?;
        let err = dense(&x, &w, &bad, Epilogue::Identity).unwrap_err();
        assert!(err.to_string().contains("do not fit"), "{err}");
        // An empty batch gives an empty output.
        let empty = Tensor::zeros((0, 4), DType::F32, &dev)?;
        assert_eq!(dense(&empty, &w, &b, Epilogue::Tanh)?.dims(), &[0, 3]);
        Ok(())
    }
}
