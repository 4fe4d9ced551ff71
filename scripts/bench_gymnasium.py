#!/usr/bin/env python3
"""Gymnasium's side of `qgail bench env`: environment steps per second, same workload.

Run in a throwaway virtualenv, in the same session as qgail's benchmark:

    python3 -m venv /tmp/gym && /tmp/gym/bin/pip install "gymnasium>=1.0,<2"
    cargo build --release
    target/release/qgail bench env --json > /tmp/qgail_env.json   # 200k steps per measurement
    /tmp/gym/bin/python scripts/bench_gymnasium.py --qgail-json /tmp/qgail_env.json  # 20k: Python is slower

Workload (as in qgail): uniformly random actions drawn before timing; a single environment
from `gym.make` (with its default wrappers) is reset when an episode ends; vectorised
environments of `--num-envs` copies autoreset; steps per second count environment steps
over all copies; each figure is the median of `--repeats` measurements. Vectorised modes:
`vec-sync` (SyncVectorEnv, every id) and `vec-entry-point` (Gymnasium's NumPy-vectorised
CartPoleVectorEnv, CartPole only). With `--qgail-json` it prints qgail/Gymnasium ratios.
"""

import argparse
import json
import statistics
import time

import gymnasium as gym
import numpy as np

IDS = ["CartPole-v1", "MountainCar-v0", "Acrobot-v1"]


def bench_single(env_id, steps, seed):
    env = gym.make(env_id)
    actions = [int(a) for a in np.random.default_rng(seed).integers(env.action_space.n, size=steps)]
    env.reset(seed=seed)
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed


def bench_vec(env_id, steps, num_envs, mode, seed):
    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=mode)
    iterations = max(steps // num_envs, 1)
    n = envs.single_action_space.n
    rows = np.random.default_rng(seed).integers(n, size=(iterations, num_envs))
    envs.reset(seed=seed)
    start = time.perf_counter()
    for row in rows:
        envs.step(row)
    elapsed = time.perf_counter() - start
    envs.close()
    return iterations * num_envs / elapsed


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--envs", default=",".join(IDS))
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--qgail-json", help="output of `qgail bench env --json` to compare with")
    args = p.parse_args()

    results = []
    for env_id in args.envs.split(","):
        modes = [("single", None), ("vec-sync", "sync")]
        if env_id == "CartPole-v1":
            modes.append(("vec-entry-point", "vector_entry_point"))
        for name, mode in modes:
            runs = []
            for _ in range(args.repeats):
                if mode is None:
                    runs.append(bench_single(env_id, args.steps, args.seed))
                else:
                    runs.append(bench_vec(env_id, args.steps, args.num_envs, mode, args.seed))
            results.append({
                "env": env_id,
                "mode": name,
                "num_envs": 1 if mode is None else args.num_envs,
                "steps_per_sec": statistics.median(runs),
                "runs": runs,
            })
    report = {"tool": f"gymnasium {gym.__version__}, numpy {np.__version__}", "steps": args.steps,
              "repeats": args.repeats, "seed": args.seed, "results": results}
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"{report['tool']}: {args.steps} steps per measurement, median of {args.repeats}")
        print(f"{'env':16} {'mode':16} {'copies':>6} {'steps/s':>14}")
        for r in results:
            print(f"{r['env']:16} {r['mode']:16} {r['num_envs']:>6} {r['steps_per_sec']:>14.0f}")

    if args.qgail_json:
        with open(args.qgail_json) as f:
            ours = {(r["env"], r["mode"]): r["steps_per_sec"] for r in json.load(f)["results"]}
        theirs = {(r["env"], r["mode"]): r["steps_per_sec"] for r in results}
        pairs = [("single", "single"), ("vec-serial", "vec-sync"), ("vec-serial", "vec-entry-point"),
                 ("vec-parallel", "vec-sync")]
        print("\nratio qgail / Gymnasium (steps per second)")
        for env_id in args.envs.split(","):
            for q, g in pairs:
                if (env_id, q) in ours and (env_id, g) in theirs:
                    ratio = ours[(env_id, q)] / theirs[(env_id, g)]
                    print(f"{env_id:16} qgail {q:13} / gymnasium {g:16} {ratio:10.1f}x")


if __name__ == "__main__":
    main()
