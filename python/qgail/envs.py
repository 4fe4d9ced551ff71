"""Your own environment in qgail: a Gymnasium environment (an instance, a callable that
makes one, a registered id, or a ``SyncVectorEnv`` of copies) registered as a qgail task,
so that ``qgail.train(env=...)`` runs Algorithm 1 on it through the same library code as
on the built-in tasks.

Spaces. Observations: a ``Box`` of any shape (flattened to a vector) or a ``Discrete``
(one-hot). Actions: ``Discrete(n, start)`` (the policy's index i is the action
``start + i``; softmax head, eq 5-6) or a ``Box`` (Gaussian head, eq 7). A Gaussian sample
outside a finite box is **clipped** to its bounds before the environment sees it; PPO's
probabilities and the discriminator use the unclipped sample (as Stable-Baselines3 does).
Other spaces raise ``TypeError``.

Task ids. ``gym:<id>`` for an environment with a Gymnasium spec (``gym:Pendulum-v1``),
``py:<ClassName>`` for one without; ``env_id=`` chooses another. Each of the run's copies
is a fresh environment from the callable (or ``gymnasium.make(id)``); an instance is
deep-copied. Episodes end where the environment says (``terminated``/``truncated``); the
task's time limit is the spec's ``max_episode_steps``.

Checkpoints pickle each copy (with ``cloudpickle``, which takes wrappers' lambdas too), so
a run resumes exactly where it stopped; an environment that cannot be pickled (an open
window, a socket) stops the run at its first checkpoint with the pickle's error.
"""

import copy
import pickle

import numpy as np

from qgail import _native


def _gym():
    try:
        import gymnasium
    except ImportError as e:  # pragma: no cover - gymnasium is a dependency of the tests
        raise ImportError("qgail.train(env=...) needs gymnasium (pip install gymnasium)") from e
    return gymnasium


def _space_desc(space, what):
    """qgail's description of a Gymnasium space: ``("discrete", n)`` or
    ``("box", low, high)`` (flat float lists)."""
    spaces = _gym().spaces
    if isinstance(space, spaces.Discrete):
        return ("discrete", int(space.n))
    if isinstance(space, spaces.Box):
        low = np.asarray(space.low, dtype=np.float64).ravel()
        high = np.asarray(space.high, dtype=np.float64).ravel()
        return ("box", low.tolist(), high.tolist())
    raise TypeError(
        f"{what} space {space!r}: qgail trains on Box and Discrete spaces "
        "(flatten or wrap the environment, e.g. gymnasium.wrappers.FlattenObservation)"
    )


class Spaces:
    """What qgail needs of an environment's spaces, and the conversions between
    Gymnasium's values and qgail's flat ones."""

    def __init__(self, observation_space, action_space):
        self.observation_space = observation_space
        self.action_space = action_space
        self.obs_desc = _space_desc(observation_space, "observation")
        self.act_desc = _space_desc(action_space, "action")
        self.obs_dim = self.obs_desc[1] if self.obs_desc[0] == "discrete" else len(self.obs_desc[1])
        self.discrete_actions = self.act_desc[0] == "discrete"
        if self.discrete_actions:
            self.act_start = int(getattr(action_space, "start", 0))
        else:
            self.act_shape = action_space.shape
            self.act_dtype = action_space.dtype
            self.act_low = np.asarray(action_space.low, dtype=np.float64).ravel()
            self.act_high = np.asarray(action_space.high, dtype=np.float64).ravel()
        if self.obs_desc[0] == "discrete":
            self.obs_start = int(getattr(observation_space, "start", 0))

    def flat_obs(self, obs):
        """A Gymnasium observation as qgail's flat float64 vector."""
        if self.obs_desc[0] == "discrete":
            out = np.zeros(self.obs_dim)
            out[int(obs) - self.obs_start] = 1.0
            return out
        return np.asarray(obs, dtype=np.float64).ravel()

    def env_action(self, action):
        """qgail's action (an index, or a list of floats) as the environment takes it."""
        if self.discrete_actions:
            return self.act_start + int(action)
        a = np.clip(np.asarray(action, dtype=np.float64), self.act_low, self.act_high)
        return a.reshape(self.act_shape).astype(self.act_dtype)

    def flat_action(self, action):
        """An environment's action as qgail stores it: an index, or a flat float vector."""
        if self.discrete_actions:
            return int(action) - self.act_start
        return np.asarray(action, dtype=np.float64).ravel()


class _Adapter:
    """One copy of the environment as the Rust side steps it (``python/src/py_env.rs``)."""

    def __init__(self, env, spaces):
        self.env = env
        self.spaces = spaces

    def reset(self, seed):
        obs, _ = self.env.reset(seed=None if seed is None else int(seed) % 2**63)
        return self.spaces.flat_obs(obs)

    def step(self, action):
        obs, reward, terminated, truncated, _ = self.env.step(self.spaces.env_action(action))
        return (self.spaces.flat_obs(obs), float(reward), bool(terminated), bool(truncated))

    def snapshot(self):
        # cloudpickle (a dependency of Gymnasium) also takes the lambdas of wrappers.
        import cloudpickle

        return cloudpickle.dumps(self.env)

    def restore(self, data):
        self.env = pickle.loads(data)


def _maker(env):
    """A function making a fresh environment, and one instance made by it (to read its
    spaces and spec)."""
    gym = _gym()
    if isinstance(env, str):
        make = lambda: gym.make(env)  # noqa: E731
    elif isinstance(env, gym.vector.SyncVectorEnv):
        first = env.envs[0]
        make = lambda: copy.deepcopy(first)  # noqa: E731
    elif isinstance(env, gym.vector.VectorEnv):
        spec = getattr(env, "spec", None)
        if spec is None:
            raise TypeError("a VectorEnv without a spec: pass its single environment, a "
                            "callable that makes one, or a SyncVectorEnv")
        make = lambda: gym.make(spec.id)  # noqa: E731
    elif isinstance(env, gym.Env):
        make = lambda: copy.deepcopy(env)  # noqa: E731
    elif callable(env):
        make = env
    else:
        raise TypeError("env must be a gymnasium.Env, a callable that makes one, a "
                        f"Gymnasium id or a VectorEnv, not {type(env).__name__}")
    probe = make()
    if not isinstance(probe, gym.Env):
        raise TypeError(f"env: the callable returned {type(probe).__name__}, not a gymnasium.Env")
    return make, probe


def task_id_of(env):
    """The qgail task id an environment instance gets (see the module docs)."""
    spec = getattr(env, "spec", None)
    if spec is not None and getattr(spec, "id", None):
        return "gym:" + spec.id.replace("/", "-")
    return "py:" + type(env.unwrapped).__name__


class Task:
    """An environment registered as a qgail task: its ``id``, ``spaces``, time limit, the
    number of copies a ``SyncVectorEnv`` brought (``num_envs``, else ``None``), and
    ``make()``."""

    def __init__(self, env, env_id=None):
        gym = _gym()
        make, probe = _maker(env)
        self.make = make
        self.num_envs = len(env.envs) if isinstance(env, gym.vector.SyncVectorEnv) else None
        self.id = env_id or task_id_of(probe)
        self.spaces = Spaces(probe.observation_space, probe.action_space)
        spec = getattr(probe, "spec", None)
        self.time_limit = getattr(spec, "max_episode_steps", None) if spec else None
        probe.close()
        spaces = self.spaces
        _native.register_env(
            self.id,
            lambda: _Adapter(make(), spaces),
            spaces.obs_desc,
            spaces.act_desc,
            self.time_limit,
        )

    def __repr__(self):
        return f"Task({self.id!r})"


def register(env, env_id=None):
    """Register ``env`` as a qgail task (see the module docs); returns the :class:`Task`,
    whose ``id`` a config's ``env`` may name for the rest of the process."""
    return Task(env, env_id)
