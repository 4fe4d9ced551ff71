"""Training from Python: an expert written with qgail.experts.save_npz, a tiny
qgail.train run, and qgail.load_run reproducing the run's own evaluation."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import qgail
import qgail.gym

ROOT = Path(__file__).resolve().parents[2]
qgail.gym.register()

TINY = {
    "iterations": 2, "num_envs": 2, "steps_per_iter": 64, "eval_every": 1,
    "eval_episodes": 2, "final_eval_episodes": 6, "stop_at_target": False, "threads": 1,
    "expert_episodes": 0,
    "policy": {"layers": 2},
    "ppo": {"epochs": 1, "minibatch_size": 32},
    "disc": {"batch_size": 32, "updates_per_iter": 1},
}


def record_expert(path, episodes=4):
    """A hand-written CartPole controller's episodes, recorded through qgail.gym."""
    env = gym.make("qgail/CartPole-v1")
    obs_all, act_all, rew_all, lengths = [], [], [], []
    for ep in range(episodes):
        obs, _ = env.reset(seed=ep)
        done, n = False, 0
        while not done:
            a = int(3.0 * obs[2] + obs[3] > 0)
            obs_all.append(obs)
            act_all.append(a)
            obs, r, term, trunc, _ = env.step(a)
            rew_all.append(r)
            done, n = term or trunc, n + 1
        lengths.append(n)
    qgail.experts.save_npz(path, "CartPole-v1", np.array(obs_all), np.array(act_all),
                           np.array(rew_all), np.array(lengths), algo="heuristic", seed=0)
    return path, lengths


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    d = tmp_path_factory.mktemp("train")
    expert, lengths = record_expert(d / "expert.npz")
    summary = qgail.train(ROOT / "configs/cartpole_qgail.toml", seed=1,
                          overrides={**TINY, "expert": expert}, out_dir=d / "runs")
    return summary, expert, lengths


def test_save_npz_writes_the_documented_schema(trained):
    _, expert, lengths = trained
    d = np.load(expert)
    steps = sum(lengths)
    assert d["observations"].shape == (steps, 4) and d["observations"].dtype == np.float64
    assert d["actions"].shape == (steps,) and d["actions"].dtype == np.int64
    assert d["episode_lengths"].tolist() == lengths
    np.testing.assert_array_equal(d["episode_returns"], np.array(lengths, dtype=float))
    assert str(d["env_id"]) == "CartPole-v1" and str(d["algo"]) == "heuristic"
    assert int(d["seed"]) == 0


def test_train_returns_the_summary(trained):
    s, _, _ = trained
    assert (s["env"], s["algo"], s["seed"], s["iterations"]) == ("CartPole-v1", "qgail", 1, 2)
    assert s["eval_episodes"] == 6 and np.isfinite(s["mean_return"])
    assert s["policy_params"] > 0 and s["env_steps"] == 128
    run_dir = Path(s["run_dir"])
    for name in ("config.toml", "metrics.csv", "checkpoint.safetensors", "summary.json"):
        assert (run_dir / name).is_file(), name


def test_load_run_reproduces_the_evaluation_with_act(trained):
    s, _, _ = trained
    run = qgail.load_run(s["run_dir"])
    assert run.summary["mean_return"] == s["mean_return"]
    ev = run.evaluate()
    assert ev["mean_return"] == s["mean_return"]
    # The same episodes stepped from Python with run.act, all live episodes in one batch.
    envs = [gym.make("qgail/CartPole-v1") for _ in ev["seeds"]]
    obs = [env.reset(seed=seed)[0] for env, seed in zip(envs, ev["seeds"])]
    returns, live = np.zeros(len(envs)), list(range(len(envs)))
    while live:
        actions = run.act(np.array([obs[k] for k in live]))
        still = []
        for k, a in zip(live, actions):
            obs[k], r, term, trunc, _ = envs[k].step(int(a))
            returns[k] += r
            if not (term or trunc):
                still.append(k)
        live = still
    np.testing.assert_array_equal(returns, ev["returns"])
    assert isinstance(run.act(obs[0]), int)


def test_metrics_as_dicts_and_a_structured_array(trained):
    run = qgail.load_run(trained[0]["run_dir"])
    rows = run.metrics
    assert [r["iteration"] for r in rows] == [1.0, 2.0]
    assert rows[-1]["env_steps"] == 128 and "grad_norm_var" in rows[0]
    arr = run.metrics_array()
    assert arr.shape == (2,) and "eval_return" in arr.dtype.names
    assert run.config["iterations"] == 2 and run.config["ppo"]["epochs"] == 1


def test_bad_input_raises_value_error(tmp_path, trained):
    _, expert, _ = trained
    cfg = ROOT / "configs/cartpole_qgail.toml"
    with pytest.raises(ValueError, match="unknown config key `ppo.nonsense`"):
        qgail.train(cfg, overrides={"ppo.nonsense": 1}, out_dir=tmp_path)
    with pytest.raises(ValueError, match="config key `ppo.clip_coef`: expected a float"):
        qgail.train(cfg, overrides={"ppo": {"clip_coef": "abc"}}, out_dir=tmp_path)
    with pytest.raises(ValueError, match="holds demonstrations for `CartPole-v1`"):
        qgail.train(ROOT / "configs/acrobot_qgail.toml",
                    overrides={"expert": expert}, out_dir=tmp_path)
    assert not any(tmp_path.iterdir()), "a rejected config leaves no run directory"
    with pytest.raises(FileNotFoundError, match="not a run directory"):
        qgail.load_run(tmp_path / "missing")
    with pytest.raises(ValueError, match="obs: expected at least one row"):
        qgail.load_run(trained[0]["run_dir"]).act(np.zeros((0, 4)))
    run = qgail.load_run(trained[0]["run_dir"])
    with pytest.raises(ValueError, match="obs: expected rows of 4 values"):
        run.act(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="`episode_lengths` sum to 3 but there are 2 steps"):
        qgail.experts.save_npz(tmp_path / "x.npz", "CartPole-v1", np.zeros((2, 4)),
                               np.array([0, 1]), np.ones(2), np.array([3]))
    with pytest.raises(ValueError, match="observations"):
        qgail.experts.save_npz(tmp_path / "x.npz", "CartPole-v1", np.zeros(2),
                               np.array([0, 1]), np.ones(2), np.array([2]))
    assert not (tmp_path / "x.npz").exists()


def test_finetune_continues_a_run_on_a_noisy_device(trained, tmp_path):
    summary, _, _ = trained
    out = qgail.finetune(summary["run_dir"], "depolarizing:0.01,readout:0.02", shots=20,
                         iterations=1, out=tmp_path / "ft")
    assert out["run_dir"] == str(tmp_path / "ft")
    assert out["iterations"] == 1
    parent = out["parent"]
    assert Path(parent["run"]) == Path(summary["run_dir"]).resolve()
    assert parent["config_hash"].startswith("fnv1a64:")
    q = out["quantum"]
    assert q["noise_method"] == "parameter-shift" and q["shots"] == 20
    assert q["train_shots"] == 20 * q["train_circuits"] > 0
    run = qgail.load_run(out["run_dir"])
    assert run.summary["parent"] == parent
    with pytest.raises(ValueError, match="policy.shots"):
        qgail.finetune(summary["run_dir"], "depolarizing:0.01", shots=10,
                       noise_method="density-matrix", out=tmp_path / "bad")


def test_finetune_overrides_reach_the_fine_tuning_config(trained, tmp_path):
    summary, _, _ = trained
    out = qgail.finetune(summary["run_dir"], "depolarizing:0.01", shots=20, iterations=1,
                         out=tmp_path / "ft", overrides={"final_eval_episodes": 3})
    assert qgail.load_run(out["run_dir"]).config["final_eval_episodes"] == 3
    with pytest.raises(ValueError, match="ppo.nope"):
        qgail.finetune(summary["run_dir"], "depolarizing:0.01", shots=20, iterations=1,
                       out=tmp_path / "bad", overrides={"ppo": {"nope": 1}})
    with pytest.raises(TypeError, match="overrides"):
        qgail.finetune(summary["run_dir"], "depolarizing:0.01", overrides=["x=1"])
