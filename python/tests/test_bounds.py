"""Sizes are bounded before any work, and failures are typed as Python users expect:
`FileNotFoundError` for a missing run, `ValueError` for bad values (the message is the
CLI's one line)."""

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import qgail
import qgail.gym

ROOT = Path(__file__).resolve().parents[2]
qgail.gym.register()


def test_a_vector_env_of_a_billion_copies_is_refused_not_allocated():
    with pytest.raises(ValueError, match="num_envs"):
        gym.make_vec("qgail/CartPole-v1", num_envs=10**9)
    with pytest.raises(ValueError, match="num_envs"):
        gym.make_vec("qgail/CartPole-v1", num_envs=0)


def test_jacobian_rows_are_bounded_by_the_allocation_budget():
    # A child process with a 1 MiB budget (the budget is read once per process).
    code = (
        "import numpy as np, qgail\n"
        f"c = qgail.Circuit({str(ROOT / 'examples/circuits/cartpole.toml')!r})\n"
        "x = np.zeros((20000, c.num_inputs))\n"
        "try:\n"
        "    c.jacobian(c.params, x)\n"
        "except ValueError as e:\n"
        "    print('refused:', e)\n"
    )
    env = dict(os.environ, QGAIL_MAX_ALLOC_MB="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "refused:" in out.stdout and "jacobian rows" in out.stdout, out.stdout


def test_a_missing_run_is_file_not_found():
    with pytest.raises(FileNotFoundError, match="not a run directory"):
        qgail.load_run("/nonexistent/run")


def test_seeds_above_the_largest_toml_integer_are_a_value_error(tmp_path):
    with pytest.raises(ValueError, match="largest seed"):
        qgail.train("cartpole_qgail", seed=2**63, out_dir=tmp_path)
    assert not any(tmp_path.iterdir())
