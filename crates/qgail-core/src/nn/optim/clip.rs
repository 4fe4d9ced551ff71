//! Gradient norms and clipping over a [`GradStore`], for users of candle-nn's own
//! optimizers ([`super::Adam`] clips by itself).

use candle_core::backprop::GradStore;
use candle_core::{DType, Result as CResult, Var};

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

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Tensor};

    #[test]
    fn value_then_norm_clipping() -> anyhow::Result<()> {
        // grad = 2x = [6, -8, 1]; clip to ±2 → [2, -2, 1] (norm 3); norm clip to 1.5 → half.
        let x = Var::new(&[3.0f32, -4.0, 0.5], &Device::Cpu)?;
        let vars = [x.clone()];
        let mut g = x.as_tensor().sqr()?.sum_all()?.backward()?;
        assert!((grad_norm(&g, &vars)? - 101f64.sqrt()).abs() < 1e-4);
        clip_grad_value(&mut g, &vars, 2.0)?;
        let before = clip_grad_norm(&mut g, &vars, 1.5)?;
        assert!((before - 3.0).abs() < 1e-5);
        assert!((grad_norm(&g, &vars)? - 1.5).abs() < 1e-4);
        let clipped = g.get(x.as_tensor()).unwrap().to_vec1::<f32>()?;
        let want = Tensor::new(&[1.0f32, -1.0, 0.5], &Device::Cpu)?.to_vec1::<f32>()?;
        for (a, b) in clipped.iter().zip(&want) {
            assert!((a - b).abs() < 1e-5, "{clipped:?}");
        }
        Ok(())
    }
}
