//! Settings shared by the CLI tests that train a preset for two tiny iterations (a module,
//! not a test binary of its own).

/// Two iterations of 64 steps from 2 environments, one evaluation episode per iteration, two
/// final ones, a checkpoint every iteration, one epoch of PPO and one discriminator step on
/// batches of 32. Add `expert_episodes=…` as the test needs.
pub const TINY: &[&str] = &[
    "iterations=2",
    "num_envs=2",
    "steps_per_iter=64",
    "eval_every=1",
    "eval_episodes=1",
    "final_eval_episodes=2",
    "checkpoint_every=1",
    "ppo.epochs=1",
    "ppo.minibatch_size=32",
    "disc.batch_size=32",
    "disc.updates_per_iter=1",
];
