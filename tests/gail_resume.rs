//! A (Q)GAIL checkpoint restores everything the next iteration depends on: the policy, value
//! and discriminator weights, every group's Adam state, the environments in the middle of
//! their episodes and every RNG stream. A trainer of another seed restored from it takes
//! exactly the same next iteration, rollout included.

mod guard_common;

use std::collections::BTreeMap;

use candle_core::DType;
use guard_common::tiny_gail;
use qgail_core::gail::algorithm::Gail;
use qgail_core::nn::Checkpoint;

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
fn restored_trainer_takes_the_same_next_iteration() {
    for kind in ["qc", "mlp"] {
        let mut a = tiny_gail(kind, 0);
        a.iteration().unwrap();
        let ckpt = Checkpoint {
            tensors: a.checkpoint_tensors().unwrap().into_iter().collect(),
            metadata: BTreeMap::new(),
        };
        assert!(ckpt.get("opt.value.step").is_some() && ckpt.get("opt.disc.m.0").is_some());
        let resume = serde_json::to_string(&a.resume_state().unwrap()).unwrap();

        // Another seed: every weight differs until the checkpoint is restored.
        let mut b = tiny_gail(kind, 1);
        assert!(differing(&a, &b).contains(&"critic.layer0.weight".to_string()));
        b.restore(&ckpt, &serde_json::from_str(&resume).unwrap())
            .unwrap();
        assert_eq!(differing(&a, &b), Vec::<String>::new(), "{kind}: restore");
        assert_eq!((b.iteration, b.env_steps()), (1, 64));

        let (sa, sb) = (a.iteration().unwrap(), b.iteration().unwrap());
        assert_eq!(
            sa.episode_returns, sb.episode_returns,
            "{kind}: same episodes"
        );
        assert_eq!(sa.ppo.policy_loss, sb.ppo.policy_loss);
        assert_eq!(
            differing(&a, &b),
            Vec::<String>::new(),
            "{kind}: the iteration after the restore"
        );
    }
}
