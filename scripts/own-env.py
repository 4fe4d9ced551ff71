#!/usr/bin/env python3
"""QGAIL on Gymnasium's own environments through the Python adapter (docs/python.md):
the measurements behind docs/results/own-env.md.

Run with the Python package installed in release mode (``pip install ./python``, or
``maturin develop --release`` in python/):

    python scripts/own-env.py controllers
    python scripts/own-env.py overhead [--iterations 10]
    python scripts/own-env.py acrobot --seeds 0 1 2 3 4 --experts-dir DIR
    python scripts/own-env.py pendulum --seeds 0 1 2 [--kind qc|mlp] [--set KEY=VALUE ...]
    python scripts/own-env.py pendulum --expert sac [--sac-steps 20000] --seeds 0 1 2

- ``controllers``: the hand-written experts' mean return over 100 episodes (seeds 0-99).
- ``overhead``: the cost per environment step of the adapter. The preset acrobot_qgail runs
  ``--iterations`` iterations natively (qgail's Acrobot-v1) and on Gymnasium's Acrobot-v1
  through the adapter, alternately, three times; the rollout time per step (``collect_s``
  / steps per iteration, median over iterations and repeats) of each, and Gymnasium's own
  ``env.step`` alone, in microseconds.
- ``acrobot``: the preset acrobot_qgail at its budget on Gymnasium's Acrobot-v1 through the
  adapter, imitating the preset's own expert (qgail's PPO expert file in the experts cache)
  handed over in ``imitation``'s trajectory format.
- ``pendulum``: the adapted default configuration on Pendulum-v1, imitating 20 episodes of
  the hand-written swing-up controller (``qgail.controllers.pendulum``; ``--episodes``), or
  with ``--expert sac`` of a Stable-Baselines3 SAC expert trained here for ``--sac-steps``
  steps (seed 0; needs PyTorch and stable-baselines3, which the tests do not install).
Prints one line per run and the mean; ``--out`` keeps the run directories.
"""

import argparse
import dataclasses
import os
import statistics
import tempfile
import time

import gymnasium as gym
import numpy as np

import qgail
import qgail.controllers


def controllers(_):
    for env_id, ctl in (("CartPole-v1", qgail.controllers.cartpole),
                        ("Pendulum-v1", qgail.controllers.pendulum)):
        d = qgail.demos.record(env_id, ctl, episodes=100, seed=0)
        returns = np.add.reduceat(d["rewards"], np.r_[0, np.cumsum(d["episode_lengths"])[:-1]])
        print(f"{env_id}: mean return {returns.mean():.1f} over 100 episodes "
              f"(min {returns.min():.1f})")


@dataclasses.dataclass
class Trajectory:
    """imitation's Trajectory (obs has one row more than acts)."""
    obs: np.ndarray
    acts: np.ndarray
    infos: object
    terminal: bool


def acrobot_trajectories(experts_dir):
    """The preset's expert file as imitation-format trajectories."""
    # The cache's name of the preset's expert (`<env>__<algo>__<seed>.npz`).
    path = os.path.join(experts_dir, "Acrobot-v1__ppo__0.npz")
    if not os.path.isfile(path):
        raise SystemExit(f"{path} is missing: record it with `qgail train --config "
                         f"acrobot_qgail --experts-dir {experts_dir}` (it records the expert first)")
    z = np.load(path)
    out, start = [], 0
    for n in z["episode_lengths"]:
        obs = z["observations"][start:start + n]
        # The observation after the last action is not in qgail's schema; a terminal
        # episode's last row is repeated (imitation's obs[-1] is never an input to D).
        out.append(Trajectory(np.vstack([obs, obs[-1:]]), z["actions"][start:start + n],
                              None, bool(n < 500)))
        start += n
    return out


def collect_per_step(summary):
    run = qgail.load_run(summary["run_dir"])
    steps = run.config["steps_per_iter"]
    return [m["collect_s"] / steps * 1e6 for m in run.metrics]


def overhead(args):
    sets = {"iterations": args.iterations, "eval_every": 0, "threads": 1,
            "final_eval_episodes": 1, "bc": {"epochs": 0}}
    trajs = acrobot_trajectories(args.experts_dir)
    native, adapted = [], []
    with tempfile.TemporaryDirectory() as out:
        for _ in range(3):
            s = qgail.train("acrobot_qgail", seed=0, overrides=sets, out_dir=out,
                            experts_dir=args.experts_dir)
            native += collect_per_step(s)
            s = qgail.train("acrobot_qgail", seed=0, overrides=sets, out_dir=out,
                            env="Acrobot-v1", demonstrations=trajs)
            adapted += collect_per_step(s)
    env = gym.make("Acrobot-v1")
    env.reset(seed=0)
    t, n = time.perf_counter(), 20000
    for _ in range(n):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    raw = (time.perf_counter() - t) / n * 1e6
    a, b = statistics.median(native), statistics.median(adapted)
    print(f"rollout per step (policy, environment, bookkeeping), median of "
          f"{len(native)} iterations: native {a:.2f} us, Gymnasium through the adapter "
          f"{b:.2f} us (+{b - a:.2f} us, {b / a:.2f}x); Gymnasium's env.step alone "
          f"{raw:.2f} us, so the adapter's own cost is {b - a - raw:.2f} us per step")


def report(rows, key="mean_return"):
    vals = [r[key] for r in rows]
    print(f"mean {np.mean(vals):.2f}, min {np.min(vals):.2f}, max {np.max(vals):.2f} "
          f"over {len(vals)} seeds")


def parse_sets(items):
    out = {}
    for kv in items or []:
        k, v = kv.split("=", 1)
        try:
            out[k] = int(v)
        except ValueError:
            try:
                out[k] = float(v)
            except ValueError:
                out[k] = v
    return out


def acrobot(args):
    trajs = acrobot_trajectories(args.experts_dir)
    rows = []
    for seed in args.seeds:
        s = qgail.train("acrobot_qgail", seed=seed, env="Acrobot-v1", demonstrations=trajs,
                        out_dir=args.out, overrides=parse_sets(args.set))
        rows.append(s)
        print(f"seed {seed}: mean return {s['mean_return']:.2f} ({s['wall_seconds']:.0f} s) "
              f"{s['run_dir']}", flush=True)
    report(rows)


def sac_expert(steps):
    """A Stable-Baselines3 SAC expert for Pendulum-v1 (seed 0), and its mean return over 100
    deterministic episodes (seeds 0-99)."""
    from stable_baselines3 import SAC

    t0 = time.perf_counter()
    model = SAC("MlpPolicy", "Pendulum-v1", seed=0, verbose=0).learn(steps)
    took = time.perf_counter() - t0
    check = qgail.demos.record("Pendulum-v1", model, episodes=100, seed=0)
    ret = float(np.sum(check["rewards"]) / 100)
    print(f"SAC expert: {steps} steps in {took:.0f} s; mean return {ret:.2f} over 100 "
          f"episodes", flush=True)
    return model


def pendulum(args):
    if args.expert == "sac":
        policy, name = sac_expert(args.sac_steps), "Stable-Baselines3 SAC"
    else:
        policy, name = qgail.controllers.pendulum, "hand-written controller"
    demos = qgail.demos.record("Pendulum-v1", policy, episodes=args.episodes, seed=0)
    expert = float(np.sum(demos["rewards"]) / len(demos["episode_lengths"]))
    print(f"expert ({name}): mean return {expert:.2f} over the "
          f"{args.episodes} demonstrated episodes; within 20 %: {1.2 * expert:.2f}", flush=True)
    for kind in args.kind:
        rows = []
        for seed in args.seeds:
            over = {"policy.kind": kind, **parse_sets(args.set)}
            s = qgail.train(env="Pendulum-v1", demonstrations=demos, seed=seed,
                            out_dir=args.out, overrides=over)
            rows.append(s)
            bc = (f", behaviour cloning alone {s['bc']['eval_return']:.2f}"
                  if s.get("bc") else "")
            print(f"{kind} seed {seed}: mean return {s['mean_return']:.2f}{bc} "
                  f"({s['wall_seconds']:.0f} s, {s['policy_params']} policy parameters) "
                  f"{s['run_dir']}", flush=True)
        report(rows)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("what", choices=["controllers", "overhead", "acrobot", "pendulum"])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--episodes", type=int, default=20,
                   help="pendulum: demonstrated episodes of the controller")
    p.add_argument("--experts-dir", default=os.environ.get("QGAIL_EXPERTS"),
                   help="the experts cache holding acrobot_qgail's expert (default $QGAIL_EXPERTS)")
    p.add_argument("--kind", nargs="+", default=["qc"], choices=["qc", "cqc", "mlp"],
                   help="pendulum: the policies to train, one after the other")
    p.add_argument("--expert", default="controller", choices=["controller", "sac"],
                   help="pendulum: whose demonstrations")
    p.add_argument("--sac-steps", type=int, default=20_000,
                   help="pendulum --expert sac: SAC's training steps")
    p.add_argument("--set", action="append", help="a config override KEY=VALUE")
    p.add_argument("--out", default=None, help="keep the run directories here")
    args = p.parse_args()
    if args.out is None:
        args.out = tempfile.mkdtemp(prefix="qgail-own-env-")
    {"controllers": controllers, "overhead": overhead, "acrobot": acrobot,
     "pendulum": pendulum}[args.what](args)


if __name__ == "__main__":
    main()
