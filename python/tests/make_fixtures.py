#!/usr/bin/env python3
"""Regenerate tests/fixtures/rust_rollouts.json: trajectories computed by the `qgail`
binary (not by the extension), which test_gym.py replays through the Python environments.

    python tests/make_fixtures.py PATH/TO/qgail    # e.g. ../target/release/qgail

Classic tasks: the start state of `qgail.gym.Env.reset(seed=s)` and random actions go to
`qgail env replay`; the fixture keeps the seed, the state and the replay's output. The
sensor: random controls (some beyond the bound, so clipped) go to `qgail sensor qfi`,
which returns the final QFI.
"""

import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import qgail.gym

OUT = Path(__file__).resolve().parent / "fixtures" / "rust_rollouts.json"
CLASSIC = {"CartPole-v1": 2, "MountainCar-v0": 3, "Acrobot-v1": 3}


def main(binary):
    rng = np.random.default_rng(2024)
    cases = []
    for env_id, n_actions in CLASSIC.items():
        for seed in (0, 1, 12345):
            env = qgail.gym.Env(env_id)
            env.reset(seed=seed)
            actions = rng.integers(n_actions, size=520).tolist()
            cases.append({"env": env_id, "seed": seed, "state": env.state().tolist(),
                          "actions": actions})
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp, "cases.json"), Path(tmp, "out.json")
        src.write_text(json.dumps(cases))
        subprocess.run([binary, "env", "replay", "--input", src, "--output", dst], check=True)
        classic = json.loads(dst.read_text())
        sensor = []
        for noise, dim in (("dephasing", 3), ("emission", 2)):
            for k in range(2):
                controls = rng.uniform(-5, 5, size=(50, dim)).tolist()
                path = Path(tmp, f"{noise}{k}.csv")
                with path.open("w", newline="") as f:
                    csv.writer(f).writerows(controls)
                out = subprocess.run(
                    [binary, "sensor", "qfi", "--noise", noise, "--controls", path, "--json"],
                    check=True, capture_output=True, text=True,
                ).stdout
                sensor.append({"env": f"sensor-{noise}", "controls": controls,
                               "qfi": json.loads(out)["qfi"]})
    OUT.write_text(json.dumps({"classic": classic, "sensor": sensor}) + "\n")
    print(f"wrote {OUT}: {len(classic)} classic cases, {len(sensor)} sensor cases")


if __name__ == "__main__":
    main(sys.argv[1])
