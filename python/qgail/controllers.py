"""Hand-written controllers for Gymnasium's classic tasks: experts that need no training,
for examples, tests and quick demonstrations (``qgail.demos.record(env, controller)``).

Measured with ``scripts/own-env.py controllers`` (Gymnasium 1.x, episodes reset with seeds
0-99): CartPole-v1 500.0 (every episode to the time limit), Pendulum-v1 -145.2.
"""

import numpy as np


def cartpole(obs):
    """CartPole-v1: push towards the side the pole falls to (a PD rule on its angle)."""
    return int(3.0 * obs[2] + obs[3] > 0)


def pendulum(obs):
    """Pendulum-v1: pump energy until the pendulum swings up (E = w²/2 + 15(cos θ − 1) is 0
    upright, at rest), then hold it with a PD rule. Returns a float32 action of shape (1,)."""
    cos, sin, w = (float(x) for x in obs)
    theta = np.arctan2(sin, cos)
    if cos > 0.93:
        u = -10.0 * theta - 2.0 * w
    else:
        energy = 0.5 * w * w + 15.0 * (cos - 1.0)
        u = 2.0 * np.sign(w) if energy < 0 else 0.0
    return np.array([np.clip(u, -2.0, 2.0)], dtype=np.float32)
