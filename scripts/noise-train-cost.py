#!/usr/bin/env python3
"""Cost per training step of cartpole_qgail under noise: noiseless, the exact density-matrix
gradient, and the parameter-shift rule on the density matrix (exact, and 1000 shots) and on
trajectories. One short run per mode on one thread (no periodic evaluation, one final
episode); prints a Markdown table of the seconds per rollout step (8 rows, forward only),
per PPO minibatch step (256 rows, forward and gradient) and the circuit executions.

    cargo build --release
    python3 scripts/noise-train-cost.py target/release/qgail [OUT_DIR]

Each mode's PPO epochs are given in MODES (the parameter-shift modes cost about 90 circuit
runs per row, so they run one epoch); the per-step times divide the measured phase times
by the counted steps (`grad_steps.csv` rows, rollout steps = steps_per_iter / num_envs).
"""

import csv
import json
import os
import subprocess
import sys
import tempfile

NOISE = "depolarizing:0.001/0.01,amplitude-damping:0.002,readout:0.01"
MODES = [
    ("noiseless (adjoint)", [], 10),
    ("density matrix, exact adjoint gradient", [f"policy.noise={NOISE}"], 10),
    ("density matrix, parameter shift, exact", [
        f"policy.noise={NOISE}", "policy.noise_method=parameter-shift"], 1),
    ("density matrix, parameter shift, 1000 shots", [
        f"policy.noise={NOISE}", "policy.noise_method=parameter-shift", "policy.shots=1000"], 1),
    ("trajectories:32, parameter shift, exact", [
        f"policy.noise={NOISE}", "policy.noise_method=parameter-shift",
        "policy.noise_trajectories=32"], 1),
]
COMMON = ["iterations=1", "eval_every=0", "select=last", "final_eval_episodes=1",
          "log_grad_steps=true", "threads=1", "checkpoint_every=0"]


def main():
    qgail = sys.argv[1]
    out = sys.argv[2] if len(sys.argv) > 2 else tempfile.mkdtemp()
    rows = []
    for name, sets, epochs in MODES:
        d = os.path.join(out, name.split(",")[0].replace(" ", "_") + f"_{len(rows)}")
        args = [qgail, "train", "--config", "cartpole_qgail", "--seed", "0", "--run-dir", d,
                "--quiet"]
        for s in COMMON + sets + [f"ppo.epochs={epochs}"]:
            args += ["--set", s]
        env = dict(os.environ, RAYON_NUM_THREADS="1")
        subprocess.run(args, check=True, env=env, stdout=subprocess.DEVNULL)
        with open(os.path.join(d, "metrics.csv")) as f:
            m = list(csv.DictReader(f))[0]
        with open(os.path.join(d, "grad_steps.csv")) as f:
            steps = len(list(csv.DictReader(f)))
        with open(os.path.join(d, "summary.json")) as f:
            q = json.load(f).get("quantum") or {}
        collect, update = float(m["collect_s"]), float(m["update_s"])
        rollout_steps = 1024 // 8
        rows.append((name, epochs, steps, collect / rollout_steps, update / steps,
                     q.get("train_circuits", "-"), q.get("train_shots", "-")))
        print(rows[-1], file=sys.stderr)
    print("| mode | PPO epochs | minibatch steps | s per rollout step (8 rows) "
          "| s per minibatch step (256 rows) | training circuits | training shots |")
    print("|---|---|---|---|---|---|---|")
    for name, epochs, steps, r, u, c, s in rows:
        print(f"| {name} | {epochs} | {steps} | {r:.4g} | {u:.4g} | {c} | {s} |")


if __name__ == "__main__":
    main()
