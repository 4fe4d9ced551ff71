"""Peer for `qgail expert --env CartPole-v1 --algo ppo`: Stable-Baselines3 PPO with
rl-baselines3-zoo's CartPole-v1 hyperparameters, stopped with the same criterion as ours
(every 10 iterations = 2560 steps, 50 deterministic evaluation episodes, mean >= 500).

    python3 -m venv /tmp/sb3 && /tmp/sb3/bin/pip install stable-baselines3 gymnasium
    /tmp/sb3/bin/python scripts/sb3_ppo_cartpole.py SEED [stop|fixed]

`stop` (default) prints wall seconds (and process CPU seconds) to reach 500 and the env
steps; evaluation runs the 50 episodes on 50 vectorised copies, as qgail does.
SB3_THREADS sets torch's thread count (default 2, as the shared peer script).
`fixed` trains the full 100k steps (the "about 24 s" baseline) and then evaluates.
"""
import sys, time
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import os
torch.set_num_threads(int(os.environ.get("SB3_THREADS", "2")))  # the shared peer uses 2
seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
mode = sys.argv[2] if len(sys.argv) > 2 else "stop"
t0, c0 = time.time(), time.process_time()
venv = make_vec_env("CartPole-v1", n_envs=8, seed=seed)
eval_env = make_vec_env("CartPole-v1", n_envs=50, seed=seed + 1000)


class StopAt500(BaseCallback):
    def __init__(self):
        super().__init__()
        self.rollouts = 0
        self.reached = None

    def _on_rollout_end(self):
        self.rollouts += 1

    def _on_step(self):
        return True

    def _on_rollout_start(self):
        if mode == "stop" and self.rollouts and self.rollouts % 10 == 0 and self.reached is None:
            m, _ = evaluate_policy(self.model, eval_env, 50, deterministic=True)
            if m >= 500:
                self.reached = (self.num_timesteps, time.time() - t0, time.process_time() - c0)


class Stopper(BaseCallback):
    def __init__(self, inner):
        super().__init__()
        self.inner = inner

    def _on_step(self):
        return self.inner.reached is None


cb = StopAt500()
model = PPO("MlpPolicy", venv, n_steps=32, batch_size=256, gae_lambda=0.8, gamma=0.98, n_epochs=20,
            ent_coef=0.0, learning_rate=lambda f: 1e-3 * f, clip_range=lambda f: 0.2 * f, seed=seed, verbose=0)
model.learn(100_000, callback=[cb, Stopper(cb)])
if cb.reached:
    steps, wall, cpu = cb.reached
    print(f"sb3 ppo CartPole-v1 seed {seed}: reached 500 at {steps} steps, {wall:.2f} s wall, {cpu:.2f} s cpu")
else:
    m, _ = evaluate_policy(model, eval_env, 50, deterministic=True)
    print(f"sb3 ppo CartPole-v1 seed {seed}: not reached in 100k steps (final eval {m:.1f}), "
          f"{time.time() - t0:.2f} s wall, {time.process_time() - c0:.2f} s cpu")
