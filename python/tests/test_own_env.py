"""Your own environment: Gymnasium's environments (not qgail's) trained through the Python
adapter, demonstrations in the ecosystem's forms, bad demonstrations refused before
training, the callback, Ctrl-C and an exact resume."""

import dataclasses
import json
import os
import signal
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import qgail
import qgail.controllers
from qgail.demos import DemonstrationError

TINY = {
    "iterations": 3, "num_envs": 2, "steps_per_iter": 64, "eval_every": 1,
    "eval_episodes": 2, "final_eval_episodes": 3, "threads": 1, "checkpoint_every": 1,
    "ppo": {"epochs": 1, "minibatch_size": 32},
    "disc": {"batch_size": 32, "updates_per_iter": 1}, "bc": {"epochs": 2},
}


cartpole_controller = qgail.controllers.cartpole
pendulum_controller = qgail.controllers.pendulum


@pytest.fixture(scope="module")
def cartpole_demos():
    return qgail.demos.record("CartPole-v1", cartpole_controller, episodes=3, seed=0)


@dataclasses.dataclass
class Trajectory:
    """What imitation's ``Trajectory`` holds (the package itself needs PyTorch)."""
    obs: np.ndarray
    acts: np.ndarray
    infos: object
    terminal: bool


def as_trajectories(d):
    out, start = [], 0
    for n, term in zip(d["episode_lengths"], d["terminated"]):
        obs = d["observations"][start:start + n]
        # imitation keeps the observation after the last action: any row will do here.
        obs = np.vstack([obs, obs[-1:]])
        out.append(Trajectory(obs, d["actions"][start:start + n], None, bool(term)))
        start += n
    return out


def test_gymnasium_cartpole_trains_with_the_adapted_default(tmp_path, cartpole_demos):
    s = qgail.train(env="CartPole-v1", demonstrations=cartpole_demos, overrides=TINY,
                    out_dir=tmp_path)
    assert s["env"] == "gym:CartPole-v1" and s["algo"] == "qgail" and s["policy"] == "qc"
    assert s["iterations"] == 3 and np.isfinite(s["mean_return"])
    cfg = (Path(s["run_dir"]) / "config.toml").read_text()
    # The demonstrations' file is pinned by absolute path and checksum.
    expert = [l for l in cfg.splitlines() if l.startswith("expert =")][0]
    assert os.path.isabs(json.loads(expert.split("=", 1)[1]))
    assert 'expert_checksum = "fnv1a64:' in cfg
    run = qgail.load_run(s["run_dir"])
    assert run.config["policy"]["observables"] == ["Z0", "Z1", "Z2", "Z3"]
    assert len(run.config["policy"]["input_scale"]) == 4
    # The target is the demonstrations' mean return.
    lengths = cartpole_demos["episode_lengths"]
    assert run.config["target"] == pytest.approx(float(np.mean(lengths)))


def test_demonstrations_in_every_accepted_form_give_the_same_file(tmp_path, cartpole_demos):
    spaces = qgail.envs.register("CartPole-v1").spaces
    ref = qgail.demos.to_arrays(cartpole_demos, spaces)
    npz = tmp_path / "d.npz"
    np.savez(npz, **ref)
    trajs = as_trajectories(ref)
    rows = [{"obs": t.obs, "acts": t.acts, "terminal": t.terminal} for t in trajs]

    class MinariLike:
        """The part of a Minari dataset qgail reads."""
        def iterate_episodes(self):
            for t in trajs:
                n = len(t.acts)
                yield type("Ep", (), dict(observations=t.obs, actions=t.acts,
                                          rewards=np.ones(n),
                                          terminations=np.r_[np.zeros(n - 1), t.terminal],
                                          truncations=np.r_[np.zeros(n - 1), not t.terminal]))

    for form in (str(npz), trajs, rows, MinariLike()):
        got = qgail.demos.to_arrays(form, spaces)
        np.testing.assert_array_equal(got["observations"], ref["observations"])
        np.testing.assert_array_equal(got["actions"], ref["actions"])
        np.testing.assert_array_equal(got["terminated"], ref["terminated"])


@pytest.mark.parametrize("change, message", [
    (lambda d: d.update(observations=d["observations"][:, :3]), "have 3 components per step"),
    (lambda d: d["observations"].__setitem__((5, 1), np.nan), "step 5 is not finite"),
    (lambda d: d["actions"].__setitem__(7, 2), "action of step 7 is 2, outside"),
    (lambda d: d.update(episode_lengths=d["episode_lengths"] + 1), "sum to"),
    (lambda d: d.pop("actions"), "missing `actions`"),
])
def test_bad_demonstrations_are_refused_before_training(tmp_path, cartpole_demos, change,
                                                        message):
    d = {k: np.array(v, copy=True) for k, v in cartpole_demos.items()}
    change(d)
    with pytest.raises(DemonstrationError, match=message):
        qgail.train(env="CartPole-v1", demonstrations=d, overrides=TINY, out_dir=tmp_path)
    assert not any(p.name.startswith("gym_CartPole") for p in tmp_path.iterdir())


def test_demonstrations_of_another_environment_are_refused(tmp_path, cartpole_demos):
    with pytest.raises(DemonstrationError, match="have 4 components per step, the environment's observation space has 3"):
        qgail.train(env="Pendulum-v1", demonstrations=cartpole_demos, out_dir=tmp_path)
    box = qgail.demos.record("Pendulum-v1", pendulum_controller, episodes=1)
    box["actions"][3, 0] = 2.5
    with pytest.raises(DemonstrationError, match=r"component 0 = 2.5, outside .*\[-2.0, 2.0\]"):
        qgail.train(env="Pendulum-v1", demonstrations=box, out_dir=tmp_path)


def test_pendulum_continuous_actions_and_classical_gail(tmp_path):
    demos = qgail.demos.record("Pendulum-v1", pendulum_controller, episodes=2, seed=3)
    assert demos["actions"].shape == (400, 1) and demos["truncated"].all()
    s = qgail.train(env=gym.make("Pendulum-v1"), demonstrations=demos,
                    overrides={**TINY, "iterations": 1}, out_dir=tmp_path)
    assert s["env"] == "gym:Pendulum-v1" and s["policy"] == "qc"
    g = qgail.train(env=lambda: gym.make("Pendulum-v1"), demonstrations=demos,
                    overrides={**TINY, "iterations": 1, "policy.kind": "mlp"},
                    out_dir=tmp_path)
    assert g["algo"] == "gail" and g["policy"] == "mlp"
    assert g["policy_params"] > s["policy_params"]


def test_a_wide_observation_goes_through_a_linear_compression(tmp_path):
    wide = gym.spaces.Box(-np.inf, np.inf, (12,), np.float64)

    def make():
        return gym.wrappers.TransformObservation(
            gym.make("CartPole-v1"), lambda o: np.tile(np.asarray(o, np.float64), 3), wide)

    d = qgail.demos.record(make, lambda o: cartpole_controller(o[:4]), episodes=2)
    s = qgail.train(env=make, demonstrations=d, out_dir=tmp_path,
                    overrides={**TINY, "iterations": 1})
    cfg = qgail.load_run(s["run_dir"]).config
    assert s["policy"] == "cqc" and cfg["policy"]["qubits"] == 8
    assert s["param_counts"]["pre"] == 12 * 8 + 8


def test_a_sync_vector_env_gives_its_copies(tmp_path, cartpole_demos):
    venv = gym.vector.SyncVectorEnv([lambda: gym.make("CartPole-v1")] * 3)
    over = {k: v for k, v in TINY.items() if k not in ("num_envs", "steps_per_iter")}
    s = qgail.train(env=venv, demonstrations=cartpole_demos, out_dir=tmp_path,
                    overrides={**over, "iterations": 1})
    cfg = qgail.load_run(s["run_dir"]).config
    assert (cfg["num_envs"], cfg["steps_per_iter"]) == (3, 2049)


def test_the_callback_stops_early_and_the_run_resumes_to_its_end(tmp_path, cartpole_demos):
    rows = []

    def stop_after_two(row):
        rows.append(row)
        return row["iteration"] < 2

    s = qgail.train(env="CartPole-v1", demonstrations=cartpole_demos, overrides=TINY,
                    out_dir=tmp_path, callback=stop_after_two)
    assert [r["iteration"] for r in rows] == [1, 2]
    assert s["stopped_early"] and s["iterations"] == 2
    done = qgail.train(env="CartPole-v1", resume=s["run_dir"])
    assert done["iterations"] == 3 and "stopped_early" not in done


def test_ctrl_c_leaves_a_checkpoint_and_the_resumed_run_is_the_same_run(tmp_path,
                                                                       cartpole_demos):
    full = qgail.train(env="CartPole-v1", demonstrations=cartpole_demos, overrides=TINY,
                       out_dir=tmp_path / "a")

    def ctrl_c_at_one(row):
        if row["iteration"] == 1:
            os.kill(os.getpid(), signal.SIGINT)
            # The interpreter's thread sees the signal within 50 ms; a person is slower.
            time.sleep(0.5)

    with pytest.raises(KeyboardInterrupt):
        qgail.train(env="CartPole-v1", demonstrations=cartpole_demos, overrides=TINY,
                    out_dir=tmp_path / "b", callback=ctrl_c_at_one)
    (run_dir,) = [p for p in (tmp_path / "b").iterdir() if p.name.startswith("gym_")]
    assert (run_dir / "checkpoint.safetensors").is_file()
    resumed = qgail.train(env="CartPole-v1", resume=run_dir)
    assert resumed["mean_return"] == full["mean_return"]
    cols = lambda r: [(m["iteration"], m["train_return"], m["disc_loss"], m["eval_return"])  # noqa: E731
                      for m in qgail.load_run(r).metrics]
    assert cols(run_dir) == cols(full["run_dir"])


def test_a_callback_that_raises_stops_the_run_with_its_exception(tmp_path, cartpole_demos):
    def boom(row):
        raise RuntimeError("my callback failed")

    with pytest.raises(RuntimeError, match="my callback failed"):
        qgail.train(env="CartPole-v1", demonstrations=cartpole_demos, overrides=TINY,
                    out_dir=tmp_path, callback=boom)


def test_unsupported_spaces_and_missing_demonstrations_say_what_to_do(tmp_path):
    with pytest.raises(ValueError, match="demonstrations"):
        qgail.train(env="CartPole-v1", out_dir=tmp_path)

    class Tuple(gym.Env):
        observation_space = gym.spaces.Tuple((gym.spaces.Discrete(2), gym.spaces.Discrete(2)))
        action_space = gym.spaces.Discrete(2)

    with pytest.raises(TypeError, match="Box and Discrete"):
        qgail.train(env=Tuple(), demonstrations={}, out_dir=tmp_path)


def test_tensorboard_event_files_are_read_by_tensorboard(tmp_path, cartpole_demos):
    ea = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")
    s = qgail.train(env="CartPole-v1", demonstrations=cartpole_demos, overrides=TINY,
                    out_dir=tmp_path / "runs", log_dir=tmp_path / "tb")
    logdir = tmp_path / "tb" / Path(s["run_dir"]).name
    acc = ea.EventAccumulator(str(logdir))
    acc.Reload()
    tags = acc.Tags()["scalars"]
    assert "rollout/train_return" in tags and "discriminator/disc_loss" in tags
    got = [(e.step, e.value) for e in acc.Scalars("discriminator/disc_loss")]
    want = [(m["iteration"], m["disc_loss"]) for m in qgail.load_run(s["run_dir"]).metrics]
    assert [g[0] for g in got] == [w[0] for w in want]
    np.testing.assert_allclose([g[1] for g in got], [w[1] for w in want], rtol=1e-6)


def test_a_minari_dataset_made_with_its_data_collector_trains(tmp_path, monkeypatch):
    minari = pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    env = minari.DataCollector(gym.make("CartPole-v1"))
    for ep in range(3):
        obs, _ = env.reset(seed=ep)
        done = False
        while not done:
            obs, _, term, trunc, _ = env.step(cartpole_controller(obs))
            done = term or trunc
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Minari's reminders to name an author
        ds = env.create_dataset(dataset_id="qgail-test/cartpole-v0", algorithm_name="pd")
    s = qgail.train(env="CartPole-v1", demonstrations=ds, overrides=TINY, out_dir=tmp_path)
    assert s["iterations"] == 3
    z = np.load(qgail.load_run(s["run_dir"]).config["expert"])
    assert z["observations"].shape == (1500, 4) and z["truncated"].all()


def test_the_sb3_shaped_class_learns_and_predicts(tmp_path, cartpole_demos):
    tiny = {k: v for k, v in TINY.items() if k != "iterations"}
    model = qgail.QGAIL("CartPole-v1", cartpole_demos, out_dir=tmp_path, overrides=tiny)
    assert model.learn(total_timesteps=130) is model
    assert model.summary["iterations"] == 3  # ceil(130 / 64)
    action, state = model.predict(np.zeros(4))
    assert action in (0, 1) and state is None
    with pytest.raises(ValueError, match="total_timesteps"):
        model.learn(0)
