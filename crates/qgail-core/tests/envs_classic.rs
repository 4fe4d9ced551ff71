//! The classic environments through the public registry: reset distributions, time limits,
//! finished episodes, and vectorised runs that do not depend on the thread count.

use qgail_core::envs::{self, Action, Env, EnvError, Space, VecEnv, CLASSIC_IDS};

/// (id, reset half-width or range per state component, time limit)
fn spec(id: &str) -> (Vec<(f64, f64)>, usize) {
    match id {
        "CartPole-v1" => (vec![(-0.05, 0.05); 4], 500),
        "MountainCar-v0" => (vec![(-0.6, -0.4), (0.0, 0.0)], 200),
        _ => (vec![(-0.1, 0.1); 4], 500),
    }
}

#[test]
fn reset_states_are_uniform_on_gymnasium_ranges() {
    for id in CLASSIC_IDS {
        let mut env = envs::make_replayable(id).unwrap();
        let (ranges, _) = spec(id);
        let n = 4000;
        let mut sums = vec![0.0; ranges.len()];
        let mut sq = vec![0.0; ranges.len()];
        env.reset(Some(123)).unwrap();
        for _ in 0..n {
            env.reset(None).unwrap();
            for (i, (&x, &(lo, hi))) in env.state().iter().zip(&ranges).enumerate() {
                assert!(
                    x >= lo && (x < hi || lo == hi),
                    "{id}: component {i} = {x} outside [{lo}, {hi})"
                );
                sums[i] += x;
                sq[i] += x * x;
            }
        }
        for (i, &(lo, hi)) in ranges.iter().enumerate() {
            let mean = sums[i] / n as f64;
            let var = sq[i] / n as f64 - mean * mean;
            let (want_mean, want_var) = (0.5 * (lo + hi), (hi - lo).powi(2) / 12.0);
            // 5 standard errors of the mean; variance within 10 %.
            let se = (want_var / n as f64).sqrt();
            assert!(
                (mean - want_mean).abs() <= 5.0 * se + 1e-12,
                "{id}[{i}]: mean {mean}"
            );
            assert!(
                (var - want_var).abs() <= 0.1 * want_var + 1e-12,
                "{id}[{i}]: variance {var}"
            );
        }
    }
}

#[test]
fn time_limits_truncate_and_finished_episodes_refuse_steps() {
    // Actions that keep each task alive to its limit from a calm start.
    for id in CLASSIC_IDS {
        let mut env = envs::make_replayable(id).unwrap();
        let (_, limit) = spec(id);
        let start: Vec<f64> = match id {
            "MountainCar-v0" => vec![-0.5, 0.0],
            _ => vec![0.0; 4],
        };
        env.set_state(&start).unwrap();
        let mut t = 0;
        loop {
            let s = env.state();
            let a = match id {
                "CartPole-v1" => usize::from(s[2] + 0.5 * s[3] > 0.0),
                _ => 1,
            };
            let step = env.step(&Action::Discrete(a)).unwrap();
            t += 1;
            assert!(!step.terminated, "{id} terminated at {t}");
            if step.truncated {
                break;
            }
        }
        assert_eq!(t, limit, "{id}");
        assert!(matches!(
            env.step(&Action::Discrete(0)),
            Err(EnvError::EpisodeFinished { .. })
        ));
        assert!(env.reset(None).is_ok() && env.step(&Action::Discrete(0)).is_ok());
    }
}

#[test]
fn observation_spaces_have_gymnasium_shapes() {
    let dims: Vec<(usize, usize)> = CLASSIC_IDS
        .iter()
        .map(|id| {
            let env = envs::make(id).unwrap();
            let Space::Discrete { n } = env.action_space() else {
                panic!()
            };
            (env.observation_space().dim(), n)
        })
        .collect();
    assert_eq!(dims, [(4, 2), (2, 3), (6, 3)]);
    let e = envs::make("cartpole").err().unwrap().to_string();
    assert_eq!(
        e,
        "unknown environment id `cartpole` (known: CartPole-v1, MountainCar-v0, Acrobot-v1)"
    );
}

fn rollout(id: &str, parallel: bool, threads: usize) -> (Vec<f64>, Vec<f64>, usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut venv = qgail_core::tasks::make_vec(id, 7)
            .unwrap()
            .with_parallel(parallel);
        let Space::Discrete { n } = venv.action_space() else {
            panic!()
        };
        let mut obs = venv.reset(2024).unwrap();
        let (mut rewards, mut episodes) = (Vec::new(), 0);
        for t in 0..600 {
            let actions: Vec<Action> = (0..7)
                .map(|i| Action::Discrete((t * 3 + i * 5 + t / 7) % n))
                .collect();
            let s = venv.step(&actions).unwrap();
            rewards.extend(&s.rewards);
            episodes += s.episodes.len();
            obs = s.observations;
        }
        (obs, rewards, episodes)
    })
}

#[test]
fn vectorised_runs_do_not_depend_on_threads() {
    for id in CLASSIC_IDS {
        let serial = rollout(id, false, 1);
        assert!(serial.2 > 0, "{id}: some episodes end within 600 steps");
        assert_eq!(serial, rollout(id, true, 2), "{id}");
        assert_eq!(serial, rollout(id, true, 3), "{id}");
    }
}

#[test]
fn vec_env_accepts_any_env_implementation() {
    let envs: Vec<Box<dyn Env>> = vec![
        envs::make("Acrobot-v1").unwrap(),
        envs::make("Acrobot-v1").unwrap(),
    ];
    let mut venv = VecEnv::new(envs).unwrap();
    assert_eq!(venv.reset(0).unwrap().len(), 12);
    assert_eq!(venv.obs_dim(), 6);
}

mod invariants {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Observations are the f32 rounding of the state (of its cos/sin for Acrobot's angles),
        /// Acrobot's angles stay wrapped and its velocities bounded, MountainCar stays in its box.
        #[test]
        fn steps_keep_gymnasium_invariants(
            s in prop::collection::vec(-3.0f64..3.0, 4),
            actions in prop::collection::vec(0usize..3, 1..60),
        ) {
            for id in CLASSIC_IDS {
                let mut env = envs::make_replayable(id).unwrap();
                let start: Vec<f64> = match id {
                    "MountainCar-v0" => vec![s[0] * 0.6 - 0.3, s[1] * 0.02],
                    "CartPole-v1" => vec![s[0] * 0.5, s[1], s[2] * 0.05, s[3]],
                    _ => vec![s[0], s[1], s[2] * 4.0, s[3] * 9.0],
                };
                env.set_state(&start).unwrap();
                let Space::Discrete { n } = env.action_space() else { panic!() };
                for &a in &actions {
                    let step = env.step(&Action::Discrete(a % n)).unwrap();
                    let st = env.state();
                    let f = |x: f64| x as f32 as f64;
                    match id {
                        "Acrobot-v1" => {
                            prop_assert!(st[0].abs() <= PI && st[1].abs() <= PI);
                            prop_assert!(st[2].abs() <= 4.0 * PI && st[3].abs() <= 9.0 * PI);
                            let want = [f(st[0].cos()), f(st[0].sin()), f(st[1].cos()), f(st[1].sin()), f(st[2]), f(st[3])];
                            prop_assert_eq!(&step.observation[..], &want[..]);
                            prop_assert_eq!(step.reward, if step.terminated { 0.0 } else { -1.0 });
                        }
                        "MountainCar-v0" => {
                            prop_assert!((-1.2..=0.6).contains(&st[0]) && st[1].abs() <= 0.07);
                            prop_assert_eq!(step.observation, st.iter().map(|&x| f(x)).collect::<Vec<_>>());
                        }
                        _ => {
                            prop_assert_eq!(step.observation, st.iter().map(|&x| f(x)).collect::<Vec<_>>());
                            prop_assert_eq!(step.terminated, st[0].abs() > 2.4 || st[2].abs() > 12.0 * 2.0 * PI / 360.0);
                        }
                    }
                    if step.terminated || step.truncated {
                        break;
                    }
                }
            }
        }
    }
}
