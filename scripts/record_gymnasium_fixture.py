#!/usr/bin/env python3
"""Record reference trajectories of Gymnasium's classic-control environments.

Regenerate the fixture that `tests/envs_gymnasium_fixture.rs` replays, in a throwaway
virtualenv (the project itself never needs Python):

    python3 -m venv /tmp/gym && /tmp/gym/bin/pip install "gymnasium>=1.0,<2"
    /tmp/gym/bin/python scripts/record_gymnasium_fixture.py crates/qgail-core/tests/fixtures/gymnasium_classic.json

The output has the format of `qgail env replay`: a JSON array of cases
`{"env", "state", "actions", "observations", "rewards", "terminated", "truncated"}` plus
`name`, `recorded_with` and `final_state` (Gymnasium's internal float64 state after the last
step). Each case starts from `state` with the step counter at 0 and stops after the first
step that terminates or truncates (or when its actions run out). Actions come from fixed
controllers or a seeded NumPy generator, so the file is reproducible; the cases cover
terminating and truncating episodes of all three environments, the CartPole position and
angle limits, the MountainCar walls and speed limit, and Acrobot's angle wrapping and
velocity bounds.
"""

import json
import sys

import gymnasium as gym
import numpy as np

MAX_STEPS = {"CartPole-v1": 500, "MountainCar-v0": 200, "Acrobot-v1": 500}


def run_case(name, env_id, state, policy, seed=0):
    """Play `policy(internal_state, rng) -> action` from `state` until the episode ends."""
    env = gym.make(env_id)
    env.reset(seed=0)  # starts the TimeLimit counter at 0; the state is replaced below
    env.unwrapped.state = np.array(state, dtype=np.float64)
    rng = np.random.default_rng(seed)
    case = {
        "name": name,
        "env": env_id,
        "state": [float(x) for x in state],
        "actions": [],
        "observations": [],
        "rewards": [],
        "terminated": [],
        "truncated": [],
    }
    for _ in range(MAX_STEPS[env_id]):
        action = int(policy(np.asarray(env.unwrapped.state, dtype=np.float64), rng))
        obs, reward, terminated, truncated, _ = env.step(action)
        case["actions"].append(action)
        # Shortest repr of the float32 observation: exact as a float32, 1e-8 as a float64.
        case["observations"].append([float(str(np.float32(x))) for x in obs])
        case["rewards"].append(float(reward))
        case["terminated"].append(bool(terminated))
        case["truncated"].append(bool(truncated))
        if terminated or truncated:
            break
    case["final_state"] = [float(x) for x in np.asarray(env.unwrapped.state, dtype=np.float64)]
    case["recorded_with"] = f"gymnasium {gym.__version__}, numpy {np.__version__}"
    env.close()
    return case


def random_policy(n):
    return lambda s, rng: rng.integers(n)


def constant(a):
    return lambda s, rng: a


def cartpole_balance(s, rng):
    x, x_dot, theta, theta_dot = s
    return int(theta + 0.5 * theta_dot + 0.02 * x + 0.1 * x_dot > 0.0)


def mountain_pump(s, rng):
    return 2 if s[1] >= 0.0 else 0


def acrobot_pump(s, rng):
    """Torque along the second joint's motion: swings up in under 100 steps."""
    return 2 if s[3] > 0.0 else 0


def acrobot_slow_pump(s, rng):
    """A weaker pump that needs a few hundred steps."""
    return 2 if s[2] * np.cos(s[1]) + s[3] > 0.0 else 0


CASES = [
    ("cartpole_random_terminates", "CartPole-v1", [0.01, -0.02, 0.03, 0.04], random_policy(2), 1),
    ("cartpole_push_right_falls", "CartPole-v1", [0.0, 0.0, 0.0, 0.0], constant(1), 0),
    ("cartpole_leaves_track", "CartPole-v1", [2.1, 1.2, 0.0, 0.0], constant(1), 0),
    ("cartpole_negative_angle", "CartPole-v1", [-0.3, -0.5, -0.15, -0.3], random_policy(2), 2),
    ("cartpole_balanced_truncates", "CartPole-v1", [0.04, -0.03, 0.02, -0.01], cartpole_balance, 0),
    ("mountaincar_random_truncates", "MountainCar-v0", [-0.52, 0.0], random_policy(3), 3),
    ("mountaincar_idle_truncates", "MountainCar-v0", [-0.4, 0.0], constant(1), 0),
    ("mountaincar_pump_terminates", "MountainCar-v0", [-0.5, 0.0], mountain_pump, 0),
    ("mountaincar_left_wall", "MountainCar-v0", [-1.1, -0.06], lambda s, rng: 0 if s[0] > -1.19 and s[1] < 0 else mountain_pump(s, rng), 0),
    ("mountaincar_near_goal", "MountainCar-v0", [0.45, 0.03], constant(2), 0),
    ("mountaincar_speed_limit", "MountainCar-v0", [-0.9, 0.069], mountain_pump, 0),
    ("acrobot_idle_truncates", "Acrobot-v1", [0.05, -0.03, 0.02, 0.01], constant(1), 0),
    ("acrobot_random", "Acrobot-v1", [-0.08, 0.09, -0.05, 0.07], random_policy(3), 4),
    ("acrobot_pump_terminates", "Acrobot-v1", [0.02, 0.01, 0.0, 0.0], acrobot_pump, 0),
    ("acrobot_slow_pump_terminates", "Acrobot-v1", [0.02, 0.01, 0.0, 0.0], acrobot_slow_pump, 0),
    ("acrobot_wraps_angles", "Acrobot-v1", [3.0, -3.0, 5.0, -8.0], random_policy(3), 5),
    ("acrobot_velocity_bounds", "Acrobot-v1", [0.0, 0.0, 12.0, 28.0], random_policy(3), 6),
]


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "crates/qgail-core/tests/fixtures/gymnasium_classic.json"
    cases = [run_case(*c) for c in CASES]
    for c in cases:
        ending = "terminated" if c["terminated"][-1] else "truncated" if c["truncated"][-1] else "open"
        print(f'{c["name"]:32} {len(c["actions"]):4} steps, {ending}')
    with open(out, "w") as f:
        json.dump(cases, f, separators=(",", ":"))
        f.write("\n")
    print(f"wrote {len(cases)} cases to {out}")


if __name__ == "__main__":
    main()
