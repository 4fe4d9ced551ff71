"""An argument of the wrong type is a `TypeError` naming the argument, raised before any work
(nothing is created); a value of the right type that is wrong stays a `ValueError`."""

import gymnasium as gym
import numpy as np
import pytest

import qgail
import qgail.gym

qgail.gym.register()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"config": 5}, "config must be"),
        ({"config": ["cartpole_qgail"]}, "config must be"),
        ({"seed": "3"}, "seed must be an int, not str"),
        ({"seed": 1.5}, "seed must be an int, not float"),
        ({"seed": True}, "seed must be an int, not bool"),
        ({"overrides": ["iterations=2"]}, "overrides must be a dict"),
        ({"overrides": {"iterations": object()}}, "cannot express"),
        ({"out_dir": 5}, "out_dir must be a str or os.PathLike"),
        ({"experts_dir": 5}, "experts_dir must be"),
        ({"run_dir": 3.0}, "run_dir must be"),
    ],
)
def test_train_refuses_arguments_of_the_wrong_type(tmp_path, kwargs, match):
    kwargs.setdefault("out_dir", tmp_path)
    with pytest.raises(TypeError, match=match):
        qgail.train(**kwargs)
    assert not any(tmp_path.iterdir())


def test_a_right_type_with_a_wrong_value_stays_a_value_error(tmp_path):
    with pytest.raises(ValueError, match="config key `iterations`"):
        qgail.train("cartpole_qgail", overrides={"iterations": "many"}, out_dir=tmp_path)


def test_load_run_and_circuit_refuse_non_paths():
    with pytest.raises(TypeError, match="path must be"):
        qgail.load_run(5)
    with pytest.raises(TypeError, match="expected a dict or the path"):
        qgail.Circuit(5)


def test_environment_seeds_must_be_integers():
    env = gym.make("qgail/CartPole-v1")
    for seed in ["1", 1.5]:
        with pytest.raises(TypeError, match="seed must be an int or None"):
            env.reset(seed=seed)
    env.reset(seed=np.int64(3))
    envs = gym.make_vec("qgail/CartPole-v1", num_envs=2)
    with pytest.raises(TypeError, match="seed must be an int or None"):
        envs.reset(seed="0")
    envs.reset(seed=0)
