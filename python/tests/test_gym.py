"""The Gymnasium environments: check_env, trajectories equal to the Rust binary's
(tests/fixtures/rust_rollouts.json, see make_fixtures.py) and to Gymnasium's own
classic-control environments, the vectorised form, and errors."""

import json
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import qgail.gym

REGISTERED = qgail.gym.register()
FIXTURE = json.loads((Path(__file__).parent / "fixtures" / "rust_rollouts.json").read_text())
CLASSIC = ["CartPole-v1", "MountainCar-v0", "Acrobot-v1"]


def test_register_is_idempotent_and_lists_every_task():
    assert REGISTERED == qgail.gym.register()
    assert REGISTERED == sorted(f"qgail/{g}" for g in qgail.gym.IDS)
    assert sorted(qgail.gym.IDS.values()) == sorted(qgail.TASK_IDS)


@pytest.mark.parametrize("env_id", REGISTERED)
def test_check_env(env_id):
    env = gym.make(env_id)
    # Registered without Gymnasium's wrappers: `step` is the native method.
    assert type(env) is qgail.gym.Env
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # The sensor's controls are bounded by ±4 (the paper's bound), not normalised;
        # CartPole's velocities are unbounded, as in Gymnasium's own CartPole-v1.
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space")
        warnings.filterwarnings("ignore", message=".*value is -?infinity")
        check_env(env, skip_render_check=True)


@pytest.mark.parametrize("env_id", CLASSIC)
def test_spaces_equal_gymnasium(env_id):
    ours, theirs = gym.make(f"qgail/{env_id}"), gym.make(env_id)
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space


@pytest.mark.parametrize("case", FIXTURE["classic"], ids=lambda c: f"{c['env']}-{c['seed']}")
def test_trajectories_equal_the_rust_binary(case):
    env = gym.make(f"qgail/{case['env']}")
    env.reset(seed=case["seed"])
    # The fixture's state went through the binary's JSON parser, which may round the last
    # digit differently; the replay starts from that parsed state, and so does this test.
    np.testing.assert_allclose(env.unwrapped.state(), case["state"], rtol=1e-15, atol=0)
    env.unwrapped.set_state(case["state"])
    for t, a in enumerate(case["actions"][: len(case["rewards"])]):
        obs, r, term, trunc, info = env.step(a)
        assert obs.dtype == np.float32
        assert obs.astype(np.float64).tolist() == case["observations"][t]
        assert (r, term, trunc) == (case["rewards"][t], case["terminated"][t], case["truncated"][t])
    assert term or trunc
    assert env.unwrapped.state().tolist() == case["final_state"]


@pytest.mark.parametrize("case", FIXTURE["sensor"], ids=lambda c: c["env"])
def test_sensor_qfi_equals_the_rust_binary(case):
    gym_id = {"sensor-dephasing": "SensorDephasing-v0", "sensor-emission": "SensorEmission-v0"}
    env = gym.make(f"qgail/{gym_id[case['env']]}")
    env.reset(seed=0)
    for t, u in enumerate(case["controls"]):
        obs, r, term, trunc, info = env.step(np.array(u))
        assert obs.dtype == np.float64 and not term
        assert trunc == (t == len(case["controls"]) - 1)
    assert info["qfi"] == pytest.approx(case["qfi"], rel=1e-12)


@pytest.mark.parametrize("env_id", CLASSIC)
def test_trajectories_equal_gymnasium(env_id):
    ours, theirs = gym.make(f"qgail/{env_id}"), gym.make(env_id)
    rng = np.random.default_rng(5)
    for seed in range(3):
        ours.reset(seed=seed)
        theirs.reset(seed=0)
        theirs.unwrapped.state = ours.unwrapped.state().copy()
        done = False
        while not done:
            a = int(rng.integers(ours.action_space.n))
            o1, r1, te1, tr1, _ = ours.step(a)
            o2, r2, te2, tr2, _ = theirs.step(a)
            np.testing.assert_allclose(o1, o2, atol=1e-6, rtol=0)
            assert (r1, te1, tr1) == (r2, te2, tr2)
            done = te1 or tr1


def test_seeding_and_unseeded_resets():
    env = gym.make("qgail/CartPole-v1")
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset()
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    fresh = [gym.make("qgail/CartPole-v1").reset()[0] for _ in range(2)]
    assert not np.array_equal(*fresh), "an unseeded first reset draws fresh entropy"


def test_vectorised_random_rollout_of_ten_thousand_steps():
    envs = gym.make_vec("qgail/CartPole-v1", num_envs=16)
    assert isinstance(envs, qgail.gym.VecEnv) and envs.num_envs == 16
    rng = np.random.default_rng(0)
    actions = rng.integers(2, size=(625, 16))

    def rollout():
        obs, _ = envs.reset(seed=3)
        out, lengths, ended = [obs], np.zeros(16, int), []
        for a in actions:
            obs, r, term, trunc, info = envs.step(a)
            assert obs.shape == (16, 4) and obs.dtype == np.float32
            assert obs in envs.observation_space
            np.testing.assert_array_equal(r, 1.0)
            done = term | trunc
            lengths += 1
            if done.any():
                np.testing.assert_array_equal(info["_final_obs"], done)
                for i in np.flatnonzero(done):
                    last = info["final_obs"][i]
                    assert abs(last[0]) > 2.4 or abs(last[2]) > 0.2094 or trunc[i]
                    assert np.abs(obs[i]).max() < 0.05, "the copy was reset on the same step"
                ended.extend(lengths[done].tolist())
                lengths[done] = 0
            else:
                assert "final_obs" not in info
            out.append(obs)
        return np.array(out), ended

    first, ended = rollout()
    assert len(ended) > 300 and max(ended) <= 500
    again, _ = rollout()
    np.testing.assert_array_equal(first, again)


def test_vectorised_sensor_reports_qfi_and_truncates_together():
    envs = gym.make_vec("qgail/SensorEmission-v0", num_envs=3)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3, 8) and obs.dtype == np.float64
    for t in range(50):
        obs, r, term, trunc, info = envs.step(np.full((3, 2), 0.5))
        assert info["_qfi"].all() and np.isfinite(info["qfi"]).all()
    assert trunc.all() and not term.any()
    single = gym.make("qgail/SensorEmission-v0")
    single.reset(seed=0)
    for _ in range(50):
        *_, last = single.step(np.full(2, 0.5))
    np.testing.assert_allclose(info["qfi"], last["qfi"], rtol=1e-12)


def test_sync_vector_env_over_the_native_env_works():
    envs = gym.make_vec("qgail/Acrobot-v1", num_envs=2, vectorization_mode="sync")
    envs.reset(seed=1)
    obs, *_ = envs.step(np.array([0, 2]))
    assert obs.shape == (2, 6)


def test_bad_input_raises_value_error():
    env = gym.make("qgail/MountainCar-v0")
    with pytest.raises(ValueError, match="MountainCar-v0: step called before reset"):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action 3 is out of range 0..3"):
        env.step(3)
    with pytest.raises(ValueError, match="out of range"):
        env.step(-1)
    with pytest.raises(ValueError, match="expected an integer"):
        env.step("left")
    with pytest.raises(ValueError, match="unknown environment id `Pong-v5`"):
        qgail.gym.Env("Pong-v5")
    sensor = gym.make("qgail/SensorDephasing-v0")
    sensor.reset()
    with pytest.raises(ValueError, match="sensor-dephasing"):
        sensor.step(np.zeros(2))
    with pytest.raises(ValueError, match="only the classic-control tasks"):
        sensor.unwrapped.state()
    envs = gym.make_vec("qgail/CartPole-v1", num_envs=2)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected shape \[2\]"):
        envs.step(np.zeros(3, dtype=int))
    with pytest.raises(ValueError, match="environment copy 1: invalid action"):
        envs.step(np.array([0, 7]))
    with pytest.raises(ValueError, match="one integer seed"):
        envs.reset(seed=[1, 2])
