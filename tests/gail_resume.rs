//! A (Q)GAIL checkpoint restores everything the next update depends on: the policy, value
//! and discriminator weights *and* every group's Adam state (step count and moments). A
//! trainer restored from it, fed the same batch and RNG, takes exactly the same next step.

use std::collections::BTreeMap;

use candle_core::DType;
use qgail::envs::{Action, Space};
use qgail::gail::config::GailConfig;
use qgail::gail::discriminator::Pairs;
use qgail::gail::qgail::Gail;
use qgail::gail::runner::make_vec_env;
use qgail::nn::Checkpoint;
use rand::Rng as _;

fn trainer(kind: &str, seed: u64) -> Gail {
    let sets: Vec<String> = [
        format!("policy.kind=\"{kind}\""),
        "num_envs=2".into(),
        "steps_per_iter=64".into(),
        "ppo.minibatch_size=32".into(),
        "ppo.epochs=2".into(),
        "disc.batch_size=32".into(),
        "disc.updates_per_iter=2".into(),
        format!("seed={seed}"),
    ]
    .into();
    let cfg = GailConfig::from_toml_str("", "test", &sets).unwrap();
    let mut expert = Pairs::new(4, 2);
    let mut r = qgail::rng::rng(7);
    for _ in 0..100 {
        let obs: Vec<f64> = (0..4).map(|_| r.random_range(-0.1..0.1)).collect();
        let a = Action::Discrete(r.random_range(0..2));
        expert.push(&obs, &a, &Space::Discrete { n: 2 });
    }
    let envs = make_vec_env(&cfg.env, cfg.num_envs).unwrap();
    Gail::new(cfg, envs, expert).unwrap()
}

/// Lines 3–5 of Algorithm 1 on `batch`.
fn update(g: &mut Gail, batch: &qgail::gail::qgail::Batch) {
    g.update_discriminator(batch).unwrap();
    let (rewards, abs) = g.expert_rewards(batch).unwrap();
    let (adv, ret) = g.advantages(batch, &rewards, abs);
    g.ppo_update(batch, &adv, &ret, true).unwrap();
}

fn state(g: &Gail) -> BTreeMap<String, Vec<f64>> {
    g.checkpoint_tensors()
        .unwrap()
        .into_iter()
        .map(|(k, t)| {
            let v = t.flatten_all().unwrap().to_dtype(DType::F64).unwrap();
            (k, v.to_vec1::<f64>().unwrap())
        })
        .collect()
}

/// Names of the tensors whose values differ (empty: identical states).
fn differing(a: &Gail, b: &Gail) -> Vec<String> {
    let (sa, sb) = (state(a), state(b));
    assert_eq!(sa.keys().collect::<Vec<_>>(), sb.keys().collect::<Vec<_>>());
    sa.into_iter()
        .filter(|(k, v)| sb[k] != *v)
        .map(|(k, _)| k)
        .collect()
}

#[test]
fn restored_trainer_takes_the_same_next_step() {
    for kind in ["qc", "mlp"] {
        let mut a = trainer(kind, 0);
        let batch = a.collect().unwrap();
        update(&mut a, &batch);
        let ckpt = Checkpoint {
            tensors: a.checkpoint_tensors().unwrap().into_iter().collect(),
            metadata: BTreeMap::new(),
        };
        assert!(ckpt.get("opt.value.step").is_some() && ckpt.get("opt.disc.m.0").is_some());

        // Another seed: every weight differs until the checkpoint is restored.
        let mut b = trainer(kind, 1);
        assert!(differing(&a, &b).contains(&"value.layer0.weight".to_string()));
        b.restore(&ckpt).unwrap();
        assert_eq!(differing(&a, &b), Vec::<String>::new(), "{kind}: restore");

        let batch = a.collect().unwrap();
        b.rng = a.rng.clone();
        update(&mut a, &batch);
        update(&mut b, &batch);
        assert_eq!(
            differing(&a, &b),
            Vec::<String>::new(),
            "{kind}: the step after the restore"
        );
    }
}
