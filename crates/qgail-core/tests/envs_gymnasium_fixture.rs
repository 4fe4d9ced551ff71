//! Replays trajectories recorded from Gymnasium itself
//! (`scripts/record_gymnasium_fixture.py`) and requires the same MDP: observations within
//! 1e-6, identical rewards, terminated and truncated flags, and episode lengths.

use qgail_core::envs::replay::replay_cases;
use serde_json::Value;

const FIXTURE: &str = include_str!("fixtures/gymnasium_classic.json");

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn bools(v: &Value) -> Vec<bool> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_bool().unwrap())
        .collect()
}

#[test]
fn fixture_covers_every_environment_and_both_endings() {
    let cases: Value = serde_json::from_str(FIXTURE).unwrap();
    for id in qgail_core::envs::CLASSIC_IDS {
        let of_env: Vec<&Value> = cases
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["env"] == id)
            .collect();
        let ends = |flag: &str| of_env.iter().any(|c| bools(&c[flag]).last() == Some(&true));
        assert!(
            ends("terminated") && ends("truncated"),
            "{id}: needs terminating and truncating cases"
        );
        let starts: Vec<Vec<f64>> = of_env.iter().map(|c| floats(&c["state"])).collect();
        assert!(starts.len() >= 4, "{id}: needs varied start states");
    }
}

#[test]
fn replay_matches_gymnasium() {
    let recorded: Value = serde_json::from_str(FIXTURE).unwrap();
    let ours = replay_cases(&recorded).unwrap();
    let mut worst_obs = 0.0f64;
    for (want, got) in recorded
        .as_array()
        .unwrap()
        .iter()
        .zip(ours.as_array().unwrap())
    {
        let name = want["name"].as_str().unwrap();
        let (w_obs, g_obs) = (
            want["observations"].as_array().unwrap(),
            got["observations"].as_array().unwrap(),
        );
        assert_eq!(g_obs.len(), w_obs.len(), "{name}: episode length");
        for (t, (w, g)) in w_obs.iter().zip(g_obs).enumerate() {
            for (a, b) in floats(w).iter().zip(floats(g)) {
                let d = (a - b).abs();
                worst_obs = worst_obs.max(d);
                assert!(
                    d <= 1e-6,
                    "{name} step {t}: observation {a} (Gymnasium) vs {b} (qgail)"
                );
            }
        }
        assert_eq!(
            floats(&got["rewards"]),
            floats(&want["rewards"]),
            "{name}: rewards"
        );
        assert_eq!(
            bools(&got["terminated"]),
            bools(&want["terminated"]),
            "{name}: terminated"
        );
        assert_eq!(
            bools(&got["truncated"]),
            bools(&want["truncated"]),
            "{name}: truncated"
        );
        // Internal float64 states agree far more closely than the float32 observations.
        for (a, b) in floats(&want["final_state"])
            .iter()
            .zip(floats(&got["final_state"]))
        {
            assert!(
                (a - b).abs() <= 1e-9 * (1.0 + a.abs()),
                "{name}: final state {a} vs {b}"
            );
        }
    }
    eprintln!("largest observation difference from Gymnasium: {worst_obs:e}");
}
