//! The candle op and the quantum policy: gradients through candle equal the simulator's,
//! and the heads' log-probability gradients follow eq 19–20.

use std::sync::Arc;

use candle_core::{DType, Device, Tensor, Var};
use qgail_core::policy::quantum::{Head, QuantumPolicy, QuantumPolicyConfig};
use qgail_core::policy::Policy;
use qgail_core::quantum::{
    batch, expectations, expectations_with, AnsatzConfig, Convention, EntanglerKind, GradMethod,
    Vjp,
};

fn sensor_like() -> Arc<qgail_core::quantum::Circuit> {
    let mut cfg = AnsatzConfig::new(3, 2, "Z0");
    cfg.observables = vec!["Z0".into(), "Z1".into(), "0.5*X0 X2 + Y1".into()];
    cfg.entangler = EntanglerKind::Zz;
    Arc::new(cfg.build().unwrap())
}

#[test]
fn candle_gradients_equal_the_simulator() -> candle_core::Result<()> {
    let dev = Device::Cpu;
    let c = sensor_like();
    let (b, k, np) = (5, c.num_outputs(), c.num_params());
    let p0 = c.init_params(3);
    let x0: Vec<f64> = (0..b * 3).map(|i| ((i * 7) as f64 * 0.31).cos()).collect();
    let cot: Vec<f64> = (0..b * k).map(|i| ((i * 3) as f64 * 0.7).sin()).collect();
    let Vjp {
        out: h,
        dparams: dp,
        dinputs: dx,
    } = batch::vjp(&c, &p0, &x0, b, &cot).unwrap();
    for method in [GradMethod::Adjoint, GradMethod::ParamShift] {
        let x = Var::from_vec(x0.clone(), (b, 3), &dev)?;
        let p = Var::from_vec(p0.clone(), np, &dev)?;
        let out = expectations_with(x.as_tensor(), p.as_tensor(), &c, &method)?;
        assert_eq!(out.dims(), &[b, k]);
        let got = out.flatten_all()?.to_vec1::<f64>()?;
        assert!(got.iter().zip(&h).all(|(a, w)| (a - w).abs() < 1e-14));
        let w = Tensor::from_vec(cot.clone(), (b, k), &dev)?;
        let g = (out * w)?.sum_all()?.backward()?;
        let gp = g.get(p.as_tensor()).unwrap().to_vec1::<f64>()?;
        let gx = g
            .get(x.as_tensor())
            .unwrap()
            .flatten_all()?
            .to_vec1::<f64>()?;
        assert!(
            gp.iter().zip(&dp).all(|(a, w)| (a - w).abs() < 1e-12),
            "{method:?} params"
        );
        assert!(
            gx.iter().zip(&dx).all(|(a, w)| (a - w).abs() < 1e-12),
            "{method:?} inputs"
        );
    }
    // f32 storage in, f32 out; the groups may be concatenated first.
    let x = Tensor::from_vec(
        x0.iter().map(|&v| v as f32).collect::<Vec<_>>(),
        (b, 3),
        &dev,
    )?;
    let pa = Var::from_vec(
        p0[..20].iter().map(|&v| v as f32).collect::<Vec<_>>(),
        20,
        &dev,
    )?;
    let pb = Var::from_vec(
        p0[20..].iter().map(|&v| v as f32).collect::<Vec<_>>(),
        np - 20,
        &dev,
    )?;
    let out = expectations(&x, &Tensor::cat(&[pa.as_tensor(), pb.as_tensor()], 0)?, &c)?;
    assert_eq!(out.dtype(), DType::F32);
    let g = out.sum_all()?.backward()?;
    assert_eq!(g.get(pb.as_tensor()).unwrap().dims(), &[np - 20]);
    Ok(())
}

fn cartpole_cfg(head: Head, n_actions: usize) -> QuantumPolicyConfig {
    QuantumPolicyConfig {
        circuit: AnsatzConfig::new(4, 2, "Z0 Z1 Z2 Z3"),
        head,
        n_actions,
        method: GradMethod::Adjoint,
        out_init: 1.0,
        seed: 11,
        input_scale: Vec::new(),
    }
}

#[test]
fn a_parameter_changed_between_forward_and_backward_is_recomputed() -> candle_core::Result<()> {
    // The op keeps its forward pass for the backward one; when a variable is set in place
    // in between, the kept pass is of other values and the gradient is that of the values
    // candle holds at backward time, exactly as without the record.
    let dev = Device::Cpu;
    let c = sensor_like();
    let (b, k, np) = (4, c.num_outputs(), c.num_params());
    let (p0, p1) = (c.init_params(3), c.init_params(4));
    let x0: Vec<f64> = (0..b * 3).map(|i| (i as f64 * 0.43).sin()).collect();
    let cot: Vec<f64> = (0..b * k).map(|i| (i as f64 * 0.9).cos()).collect();
    let x = Tensor::from_vec(x0.clone(), (b, 3), &dev)?;
    let w = Tensor::from_vec(cot.clone(), (b, k), &dev)?;
    let grad = |p: &Var| -> candle_core::Result<Vec<f64>> {
        let out = expectations(&x, p.as_tensor(), &c)?;
        let loss = (out * &w)?.sum_all()?;
        loss.backward()?
            .get(p.as_tensor())
            .unwrap()
            .to_vec1::<f64>()
    };
    let p = Var::from_vec(p0.clone(), np, &dev)?;
    assert_eq!(
        grad(&p)?,
        batch::vjp(&c, &p0, &x0, b, &cot).unwrap().dparams
    );
    let out = expectations(&x, p.as_tensor(), &c)?;
    let loss = (out * &w)?.sum_all()?;
    p.set(&Tensor::from_vec(p1.clone(), np, &dev)?)?;
    let g = loss
        .backward()?
        .get(p.as_tensor())
        .unwrap()
        .to_vec1::<f64>()?;
    assert_eq!(g, batch::vjp(&c, &p1, &x0, b, &cot).unwrap().dparams);
    Ok(())
}

#[test]
fn input_scale_multiplies_each_feature_before_the_encoding() -> candle_core::Result<()> {
    let dev = Device::Cpu;
    let head = Head::Softmax { beta: 1.0 };
    let plain = QuantumPolicy::new(&cartpole_cfg(head.clone(), 2), &dev)?;
    let mut cfg = cartpole_cfg(head, 2);
    cfg.input_scale = vec![1.0, 20.0, 0.5, 3.0];
    let scaled = QuantumPolicy::new(&cfg, &dev)?;
    let x = Tensor::new(&[[0.1f32, 0.02, -0.3, 0.05]], &dev)?;
    let x_scaled = Tensor::new(&[[0.1f32, 0.4, -0.15, 0.15]], &dev)?;
    let (ActionDist::Categorical { logits: a }, ActionDist::Categorical { logits: b }) =
        (scaled.dist(&x)?, plain.dist(&x_scaled)?)
    else {
        panic!("softmax heads give categorical distributions")
    };
    let (a, b) = (a.to_vec2::<f32>()?, b.to_vec2::<f32>()?);
    for (p, q) in a[0].iter().zip(&b[0]) {
        assert!((p - q).abs() < 1e-6, "{a:?} vs {b:?}");
    }
    cfg.input_scale = vec![1.0, 2.0];
    let err = QuantumPolicy::new(&cfg, &dev).err().unwrap().to_string();
    assert!(
        err.contains("input_scale has 2 entries but the circuit has 4 inputs"),
        "{err}"
    );
    Ok(())
}

#[test]
fn softmax_head_follows_eq19() -> candle_core::Result<()> {
    let dev = Device::Cpu;
    let beta = 1.7;
    let pol = QuantumPolicy::new(&cartpole_cfg(Head::Softmax { beta }, 2), &dev)?;
    let names: Vec<String> = pol.param_groups().iter().map(|g| g.name.clone()).collect();
    assert_eq!(names, ["var", "enc", "out"]);
    assert_eq!(pol.num_params(), (5 * 2 - 2) * 4 + 2);
    let obs = Tensor::new(&[[0.1f32, -0.4, 0.8, 0.05]], &dev)?;
    let d = pol.dist(&obs)?;
    let a = 1u32;
    let lp = d.log_prob(&Tensor::new(&[a], &dev)?)?;
    let grads = lp.sum_all()?.backward()?;
    let groups = pol.param_groups();
    let var = &groups[0].vars[0];
    let g_auto = grads.get(var.as_tensor()).unwrap().to_vec1::<f32>()?;
    // eq 19 with ⟨O_a⟩ = w_a h: ∇ log π(a) = β (w_a − Σ_a' π_a' w_a') ∇h.
    let w = groups[2].vars[0]
        .as_tensor()
        .flatten_all()?
        .to_vec1::<f32>()?;
    let ActionDist::Categorical { logits } = &d else {
        panic!()
    };
    let pi = candle_nn::ops::softmax(logits, 1)?
        .flatten_all()?
        .to_vec1::<f32>()?;
    let c = pol.circuit();
    let p = pol
        .circuit_params()?
        .to_dtype(DType::F64)?
        .to_vec1::<f64>()?;
    let x: Vec<f64> = [0.1f32, -0.4, 0.8, 0.05]
        .iter()
        .map(|&v| v as f64)
        .collect();
    let Vjp {
        out: h,
        dparams: dh,
        ..
    } = batch::vjp(c, &p, &x, 1, &[1.0]).unwrap();
    let factor = beta * (w[a as usize] as f64 - (pi[0] * w[0] + pi[1] * w[1]) as f64);
    for (j, ga) in g_auto.iter().enumerate() {
        assert!(
            (*ga as f64 - factor * dh[j]).abs() < 1e-4,
            "param {j}: {ga} vs {}",
            factor * dh[j]
        );
    }
    // ∂/∂w = h (eq 5): ∂ log π(a)/∂w_b = β h (δ_ab − π_b).
    let gw = grads
        .get(groups[2].vars[0].as_tensor())
        .unwrap()
        .flatten_all()?
        .to_vec1::<f32>()?;
    for b in 0..2 {
        let want = beta * h[0] * (if b == a as usize { 1.0 } else { 0.0 } - pi[b] as f64);
        assert!((gw[b] as f64 - want).abs() < 1e-5);
    }
    Ok(())
}
use qgail_core::policy::ActionDist;

#[test]
fn gaussian_head_follows_eq20_and_exposes_groups() -> candle_core::Result<()> {
    let dev = Device::Cpu;
    let mut cfg = cartpole_cfg(Head::Gaussian { log_std_init: -0.5 }, 3);
    cfg.circuit.observables = (0..4).map(|q| format!("Z{q}")).collect();
    cfg.circuit.entangler = EntanglerKind::Zz;
    cfg.circuit.freeze_lambda = true;
    let pol = QuantumPolicy::new(&cfg, &dev)?;
    let names: Vec<String> = pol.param_groups().iter().map(|g| g.name.clone()).collect();
    assert_eq!(names, ["var", "ent", "out", "log_std"]);
    let obs = Tensor::new(&[[0.3f32, 0.2, -0.1, 0.9], [0.0, 1.0, -1.0, 0.5]], &dev)?;
    let d = pol.dist(&obs)?;
    let ActionDist::Gaussian { mean, log_std } = &d else {
        panic!()
    };
    assert_eq!(mean.dims(), &[2, 3]);
    let act = Tensor::new(&[[0.1f32, -0.2, 0.3], [0.0, 0.5, -0.5]], &dev)?;
    // eq 20: ∂ log π / ∂μ = (a − μ)/σ²; check via the mean's gradient on a detached copy.
    let m = Var::from_tensor(&mean.detach())?;
    let d2 = ActionDist::Gaussian {
        mean: m.as_tensor().clone(),
        log_std: log_std.detach(),
    };
    let g = d2.log_prob(&act)?.sum_all()?.backward()?;
    let gm = g
        .get(m.as_tensor())
        .unwrap()
        .flatten_all()?
        .to_vec1::<f32>()?;
    let (mv, av) = (
        mean.flatten_all()?.to_vec1::<f32>()?,
        act.flatten_all()?.to_vec1::<f32>()?,
    );
    let var = (-1.0f32).exp();
    for j in 0..6 {
        assert!((gm[j] - (av[j] - mv[j]) / var).abs() < 1e-4);
    }
    // Gradients reach every group.
    let g = d.log_prob(&act)?.sum_all()?.backward()?;
    for grp in pol.param_groups() {
        assert!(g.get(grp.vars[0].as_tensor()).is_some(), "{}", grp.name);
    }
    Ok(())
}

#[test]
fn policy_is_seeded_and_validates() {
    let dev = Device::Cpu;
    let a = QuantumPolicy::new(&cartpole_cfg(Head::Softmax { beta: 1.0 }, 2), &dev).unwrap();
    let b = QuantumPolicy::new(&cartpole_cfg(Head::Softmax { beta: 1.0 }, 2), &dev).unwrap();
    let pa = a.circuit_params().unwrap().to_vec1::<f32>().unwrap();
    assert_eq!(pa, b.circuit_params().unwrap().to_vec1::<f32>().unwrap());
    let mut cfg = cartpole_cfg(Head::Softmax { beta: 1.0 }, 2);
    cfg.circuit.layers = 1;
    let e = QuantumPolicy::new(&cfg, &dev).err().unwrap().to_string();
    assert!(e.contains("encode-first"), "{e}");
    cfg.circuit.convention = Convention::EncodeFirst;
    let p = QuantumPolicy::new(&cfg, &dev).unwrap();
    assert!(p
        .dist(&Tensor::zeros((2, 3), DType::F32, &dev).unwrap())
        .is_err());
    cfg.head = Head::Softmax { beta: f64::NAN };
    assert!(QuantumPolicy::new(&cfg, &dev).is_err());
}
