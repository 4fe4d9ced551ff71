//! Shot estimates agree with exact values within their statistical error, and are seeded.

use qgail_core::quantum::{batch, shift, shots, AnsatzConfig, EntanglerKind, Vjp};

#[test]
fn shot_estimates_are_within_statistical_error() {
    let mut cfg = AnsatzConfig::new(3, 2, "Z0 Z1 Z2");
    cfg.observables.push("X0 Y1".into());
    cfg.observables.push("0.5*Z0 + 0.5*X2".into());
    cfg.entangler = EntanglerKind::Zz;
    let c = cfg.build().unwrap();
    let p = c.init_params(7);
    let b = 4;
    let x: Vec<f64> = (0..b * 3).map(|i| (i as f64 * 0.9).sin()).collect();
    let n_shots = 4000u64;
    let mut exact = vec![0.0; b * 3];
    batch::forward(&c, &p, &x, b, &mut exact).unwrap();
    let mut est = vec![0.0; b * 3];
    shots::forward(&c, &p, &x, b, n_shots, 42, &mut est).unwrap();
    for (e, s) in exact.iter().zip(&est) {
        // σ ≤ 1/√shots for a Pauli string (and the weighted sums here); allow 5σ.
        assert!(
            (e - s).abs() < 5.0 / (n_shots as f64).sqrt(),
            "exact {e} vs shots {s}"
        );
    }
    let mut again = vec![0.0; b * 3];
    shots::forward(&c, &p, &x, b, n_shots, 42, &mut again).unwrap();
    assert_eq!(est, again);

    // Shot-estimated parameter-shift gradient vs the exact one: each component is a sum
    // of ½-weighted differences of estimates, so its σ ≤ √(#gates using it / 2 / shots)·scale.
    let cot = [1.0, 0.0, 0.0].repeat(b);
    let Vjp { dparams: g1, .. } = shift::vjp(&c, &p, &x, b, &cot).unwrap();
    let Vjp { dparams: g2, .. } = shots::vjp(&c, &p, &x, b, &cot, n_shots, 5).unwrap();
    let sigma = (b as f64 / 2.0 / n_shots as f64).sqrt() * 2.5; // |λ s| scales enc entries up to ~2.5
    for (j, (a, e)) in g2.iter().zip(&g1).enumerate() {
        assert!(
            (a - e).abs() < 5.0 * sigma,
            "param {j}: shots {a} vs exact {e}"
        );
    }
    assert!(shots::forward(&c, &p, &x, b, 0, 1, &mut est).is_err());
}
