"""qgail's Rust environments as Gymnasium environments.

``register()`` adds ``qgail/CartPole-v1``, ``qgail/MountainCar-v0``, ``qgail/Acrobot-v1``,
``qgail/SensorDephasing-v0`` and ``qgail/SensorEmission-v0`` to Gymnasium's registry:
``gymnasium.make(id)`` returns an :class:`Env` and ``gymnasium.make_vec(id, num_envs=N)``
a :class:`VecEnv`, which steps all N copies in one native call.

The native environments enforce the time limit (``truncated``) and the reset-before-step
order themselves and pass ``check_env``, so they are registered without Gymnasium's
``TimeLimit``, ``OrderEnforcing`` and ``PassiveEnvChecker`` wrappers: ``env.step`` is a
native method, with no Python frame per step.
"""

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv as _GymVectorEnv
from gymnasium.vector.utils import batch_space

from qgail._native import NativeEnv, NativeVecEnv

NAMESPACE = "qgail"

#: Gymnasium id (without the namespace) → qgail task id.
IDS = {
    "CartPole-v1": "CartPole-v1",
    "MountainCar-v0": "MountainCar-v0",
    "Acrobot-v1": "Acrobot-v1",
    "SensorDephasing-v0": "sensor-dephasing",
    "SensorEmission-v0": "sensor-emission",
}

_CLASSIC = {"CartPole-v1", "MountainCar-v0", "Acrobot-v1"}


def _space(desc, dtype):
    kind, a, b = desc
    if kind == "discrete":
        return spaces.Discrete(a)
    return spaces.Box(low=a.astype(dtype), high=b.astype(dtype), dtype=dtype)


def _spaces(native, env_id):
    obs, act = native._spaces()
    obs_dtype = np.float32 if env_id in _CLASSIC else np.float64
    return _space(obs, obs_dtype), _space(act, np.float64)


def _check_seed(seed):
    """A seed is an int or ``None``; anything else (a string, a float) is a TypeError."""
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
        raise TypeError(f"seed must be an int or None, not {type(seed).__name__}")


def _check_render_mode(render_mode):
    if render_mode is not None:
        raise ValueError(f"render_mode={render_mode!r}: qgail environments do not render")


class Env(NativeEnv, gymnasium.Env):
    """One Rust environment with Gymnasium's API (``step`` is native).

    Classic-control observations are float32 (as Gymnasium's own); the sensor's are
    float64 and its ``info`` holds ``qfi``. Stepping a finished episode, or before
    ``reset``, raises ``ValueError``. ``reset(seed=s)`` reseeds the Rust generator with
    ``s``; an unseeded first reset draws its seed from fresh entropy.
    """

    metadata = {"render_modes": []}

    def __init__(self, env_id, env_set=None, render_mode=None):
        _check_render_mode(render_mode)
        self.observation_space, self.action_space = _spaces(self, env_id)
        self.render_mode = None
        self._seeded = False

    def reset(self, *, seed=None, options=None):
        _check_seed(seed)
        if seed is not None:
            seed = int(seed)  # numpy integers too, which Gymnasium's seeding refuses
            gymnasium.Env.reset(self, seed=seed)
        elif not self._seeded:
            seed = int(self.np_random.integers(2**63))
        self._seeded = True
        return self._reset(seed), {}


class VecEnv(NativeVecEnv, _GymVectorEnv):
    """``num_envs`` copies of one Rust environment, stepped in one native call, with
    Gymnasium's same-step autoreset (``infos["final_obs"]``, masked by
    ``infos["_final_obs"]``, holds the last observation of each episode that ended).

    ``reset(seed=s)`` resets copy i with the i-th draw of qgail's seed stream of ``s``
    (``qgail::envs::VecEnv``); ``reset()`` without a seed draws ``s`` from the vector
    env's own generator (seeded by the last seed given, else by fresh entropy).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, env_id, num_envs=1, env_set=None, render_mode=None, **_ignored):
        _check_render_mode(render_mode)
        self.single_observation_space, self.single_action_space = _spaces(self, env_id)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self._np_random = None

    def reset(self, *, seed=None, options=None):
        if isinstance(seed, (list, tuple, np.ndarray)):
            raise ValueError("seed: qgail's VecEnv takes one integer seed for all copies")
        _check_seed(seed)
        if seed is not None:
            self._np_random, _ = seeding.np_random(int(seed))
        else:
            if self._np_random is None:
                self._np_random, _ = seeding.np_random()
            seed = int(self._np_random.integers(2**63))
        return self._reset(int(seed)), {}


def _registered(gym_id):
    return f"{NAMESPACE}/{gym_id}"


def register():
    """Register every qgail environment under the ``qgail/`` namespace (idempotent)."""
    for gym_id, qgail_id in IDS.items():
        full = _registered(gym_id)
        if full in gymnasium.registry:
            continue
        gymnasium.register(
            id=full,
            entry_point="qgail.gym:Env",
            vector_entry_point="qgail.gym:VecEnv",
            kwargs={"env_id": qgail_id},
            order_enforce=False,
            disable_env_checker=True,
        )
    return sorted(_registered(g) for g in IDS)
