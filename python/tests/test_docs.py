"""The worked examples of docs/python.md ("Your own environment") run as written, on a tiny
budget: ``qgail.train`` is wrapped so that every call also gets ``TINY``'s overrides. The
Stable-Baselines3 block needs PyTorch and is skipped (its numbers are in the docs)."""

import re
from pathlib import Path

import numpy as np
import pytest

import qgail

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "python.md"

TINY = {
    "iterations": 1, "num_envs": 2, "steps_per_iter": 64, "eval_every": 1,
    "eval_episodes": 1, "final_eval_episodes": 1, "threads": 1,
    "ppo.epochs": 1, "ppo.minibatch_size": 32,
    "disc.batch_size": 32, "disc.updates_per_iter": 1, "bc.epochs": 0, "expert_episodes": 0,
}


def blocks():
    text = DOC.read_text()
    tail = text.split("<!-- The blocks below run as tests", 1)[1]
    return re.findall(r"```python\n(.*?)```", tail, flags=re.S)


def test_the_docs_have_their_examples():
    assert len(blocks()) == 3


@pytest.mark.parametrize("index", [0, 1])
def test_worked_example_runs(index, tmp_path, monkeypatch):
    real = qgail.train
    runs = []

    def tiny(*args, overrides=None, **kw):
        kw.setdefault("out_dir", tmp_path)
        s = real(*args, overrides={**(overrides or {}), **TINY}, **kw)
        runs.append(s)
        return s

    monkeypatch.setattr(qgail, "train", tiny)
    # The Acrobot example reads an expert file: a short hand-made one of qgail's schema.
    expert = tmp_path / "Acrobot-v1__ppo__0.npz"
    rng = np.random.default_rng(0)
    obs = rng.uniform(-0.5, 0.5, size=(60, 6))
    np.savez(expert, observations=obs, actions=rng.integers(0, 3, 60),
             rewards=-np.ones(60), episode_lengths=np.array([30, 30]), env_id="Acrobot-v1")
    exec(compile(blocks()[index], f"{DOC}:block{index}", "exec"), {"expert_file": expert})
    assert runs and all(np.isfinite(s["mean_return"]) for s in runs)
    assert all(s["env"].startswith("gym:") for s in runs)
