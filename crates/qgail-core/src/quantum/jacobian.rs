//! Per-sample Jacobians of a circuit's expectation values, built from the VJPs of any
//! [`GradMethod`] (one VJP per observable with a one-hot cotangent).

use super::{Circuit, GradMethod, QuantumError};

/// One sample's expectations and Jacobians.
#[derive(Clone, Debug, PartialEq)]
pub struct Jacobian {
    /// **h** = (⟨O_1⟩, …, ⟨O_K⟩).
    pub expectations: Vec<f64>,
    /// ∂h_k/∂params, `[K][P]`.
    pub d_params: Vec<Vec<f64>>,
    /// ∂h_k/∂inputs, `[K][n_inputs]`.
    pub d_inputs: Vec<Vec<f64>>,
}

/// Expectations and Jacobians of the input row `x` by `method`.
pub fn jacobian(
    c: &Circuit,
    params: &[f64],
    x: &[f64],
    method: &GradMethod,
) -> Result<Jacobian, QuantumError> {
    let k = c.num_outputs();
    let mut expectations = vec![0.0; k];
    method.forward(c, params, x, 1, &mut expectations)?;
    let (mut d_params, mut d_inputs) = (Vec::with_capacity(k), Vec::with_capacity(k));
    for o in 0..k {
        let mut cot = vec![0.0; k];
        cot[o] = 1.0;
        let r = method.vjp(c, params, x, 1, &cot)?;
        d_params.push(r.dparams);
        d_inputs.push(r.dinputs);
    }
    Ok(Jacobian {
        expectations,
        d_params,
        d_inputs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::AnsatzConfig;

    #[test]
    fn rows_agree_with_the_vjp_of_a_weighted_cotangent() {
        // J^T c = Σ_k c_k J_k: the Jacobian's rows recombine into the VJP of c.
        let mut cfg = AnsatzConfig::new(3, 2, "Z0");
        cfg.observables = vec!["Z0".into(), "X1 Z2".into(), "0.5*Y2".into()];
        let c = cfg.build().unwrap();
        let p = c.init_params(4);
        let x = [0.3, -0.7, 1.1];
        let j = jacobian(&c, &p, &x, &GradMethod::Adjoint).unwrap();
        let cot = [0.5, -2.0, 1.5];
        let v = GradMethod::Adjoint.vjp(&c, &p, &x, 1, &cot).unwrap();
        for (i, want) in v.dparams.iter().enumerate() {
            let got: f64 = (0..3).map(|k| cot[k] * j.d_params[k][i]).sum();
            assert!((got - want).abs() < 1e-12, "param {i}: {got} vs {want}");
        }
        for (i, want) in v.dinputs.iter().enumerate() {
            let got: f64 = (0..3).map(|k| cot[k] * j.d_inputs[k][i]).sum();
            assert!((got - want).abs() < 1e-12, "input {i}: {got} vs {want}");
        }
        assert_eq!(j.expectations, v.out);
    }
}
