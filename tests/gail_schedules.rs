//! Learning-rate schedules of the GAIL loop (appendix D, figure D1): linear annealing of
//! every group and exponential decay per policy group, lr_g(i) = lr_g · (1 − i/iterations) ·
//! γ_g^i at iteration i (counted from 0).

mod guard_common;

use guard_common::tiny_gail_with;

fn rate(g: &qgail_core::gail::algorithm::Gail, group: &str) -> f64 {
    g.learning_rates()
        .into_iter()
        .find(|(n, _)| n == group)
        .unwrap_or_else(|| panic!("no group {group}"))
        .1
}

#[test]
fn exponential_decay_per_group_times_linear_annealing() {
    let mut g = tiny_gail_with(
        "qc",
        0,
        &[
            "iterations=4",
            "anneal_lr=true",
            "policy.lr_decay_var=0.5",
            "policy.lr_decay_out=0.9",
        ],
    );
    let (var0, out0, value0) = (rate(&g, "var"), rate(&g, "out"), rate(&g, "value"));
    for i in 0..3 {
        g.iteration().unwrap();
        let linear = 1.0 - i as f64 / 4.0;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        assert!(
            close(rate(&g, "var"), var0 * linear * 0.5f64.powi(i)),
            "iteration {i}"
        );
        assert!(
            close(rate(&g, "out"), out0 * linear * 0.9f64.powi(i)),
            "iteration {i}"
        );
        // No decay key for λ: linear only; the value network follows anneal_lr alone.
        assert!(close(rate(&g, "value"), value0 * linear), "iteration {i}");
    }
}

#[test]
fn without_schedules_the_rates_stay_as_configured() {
    let mut g = tiny_gail_with("mlp", 0, &["iterations=3", "anneal_lr=false"]);
    let before = g.learning_rates();
    g.iteration().unwrap();
    g.iteration().unwrap();
    assert_eq!(g.learning_rates(), before);
}

#[test]
fn after_a_warm_start_the_policy_groups_run_at_gail_lr_scale() {
    let sets = |extra: &[&'static str]| {
        let mut v = vec!["iterations=2", "anneal_lr=false"];
        v.extend_from_slice(extra);
        v
    };
    let plain = tiny_gail_with("qc", 0, &sets(&[]));
    // The scale needs a warm start: without one (bc.epochs = 0) it changes nothing.
    let ignored = tiny_gail_with("qc", 0, &sets(&["bc.gail_lr_scale=0.1"]));
    assert_eq!(ignored.learning_rates(), plain.learning_rates());
    let scaled = tiny_gail_with("qc", 0, &sets(&["bc.epochs=1", "bc.gail_lr_scale=0.1"]));
    let groups: Vec<String> = plain.learning_rates().into_iter().map(|(n, _)| n).collect();
    assert!(groups.len() >= 3, "{groups:?}");
    for group in groups.iter().filter(|g| *g != "value") {
        let (a, b) = (rate(&scaled, group), rate(&plain, group));
        assert!((a - 0.1 * b).abs() <= 1e-15 * b, "{group}: {a} against {b}");
    }
    // The value network is not a policy group.
    assert_eq!(rate(&scaled, "value"), rate(&plain, "value"));
}
