"""Demonstrations from the ecosystem, as the flat arrays of qgail's ``.npz`` schema
(docs/expert-npz.md), checked against an environment's spaces before any training.

``demonstrations=`` of :func:`qgail.train` accepts
- a sequence of trajectories: objects (or dicts) with ``obs`` (T + 1 rows: the last is
  the observation after the final action) and ``acts`` (T rows), optionally ``rews``
  and ``terminal`` — ``imitation``'s ``Trajectory``/``TrajectoryWithRew`` and anything shaped
  like them, including the rows of the HuggingFace ``datasets.Dataset`` that ``imitation``
  saves;
- a Minari dataset (anything with ``iterate_episodes()`` yielding episodes with
  ``observations`` (T + 1), ``actions``, ``rewards``, ``terminations``, ``truncations``);
- a dict of arrays ``observations`` (one row per step), ``actions``, ``episode_lengths``
  and optionally ``rewards``, ``terminated``, ``truncated`` (per episode);
- the path of an ``.npz`` file in that schema (``qgail expert`` writes them).

:func:`record` records demonstrations from any policy (a callable ``obs -> action`` or a
Stable-Baselines3 model) on any Gymnasium environment.
"""

import hashlib
import os

import numpy as np

from qgail import experts


class DemonstrationError(ValueError):
    """Demonstrations that do not fit the environment (the message says where)."""


def _get(item, name, default=None):
    if isinstance(item, dict):
        return item.get(name, default)
    return getattr(item, name, default)


def _from_trajectories(trajs, spaces):
    obs, acts, rews, lengths, term, trunc = [], [], [], [], [], []
    for k, t in enumerate(trajs):
        o, a = _get(t, "obs"), _get(t, "acts")
        if o is None or a is None:
            raise DemonstrationError(f"trajectory {k}: needs `obs` and `acts`")
        a = list(a) if not isinstance(a, np.ndarray) else a
        n = len(a)
        if n == 0:
            raise DemonstrationError(f"trajectory {k}: has no actions")
        if len(o) != n + 1:
            raise DemonstrationError(
                f"trajectory {k}: `obs` has {len(o)} rows, `acts` {n}; obs needs one more "
                "(the observation after the last action)")
        obs.extend(spaces.flat_obs(x) for x in list(o)[:n])
        acts.extend(a)
        r = _get(t, "rews")
        rews.extend(np.zeros(n) if r is None else np.asarray(r, dtype=np.float64))
        lengths.append(n)
        terminal = bool(_get(t, "terminal", True))
        term.append(terminal)
        trunc.append(not terminal)
    return obs, acts, rews, lengths, term, trunc


def _from_minari(dataset, spaces):
    obs, acts, rews, lengths, term, trunc = [], [], [], [], [], []
    for k, ep in enumerate(dataset.iterate_episodes()):
        a = np.asarray(ep.actions)
        n = len(a)
        o = ep.observations
        if len(o) != n + 1:
            raise DemonstrationError(f"episode {k}: {len(o)} observations for {n} actions")
        obs.extend(spaces.flat_obs(x) for x in o[:n])
        acts.extend(a)
        rews.extend(np.asarray(ep.rewards, dtype=np.float64))
        lengths.append(n)
        term.append(bool(np.asarray(ep.terminations)[-1]))
        trunc.append(bool(np.asarray(ep.truncations)[-1]))
    return obs, acts, rews, lengths, term, trunc


def _from_arrays(d, spaces, where):
    for key in ("observations", "actions", "episode_lengths"):
        if key not in d:
            raise DemonstrationError(f"{where}: missing `{key}` (found: {', '.join(d)})")
    raw_obs = np.asarray(d["observations"])
    obs = [spaces.flat_obs(x) for x in raw_obs]
    acts = list(np.asarray(d["actions"]))
    lengths = [int(x) for x in np.asarray(d["episode_lengths"]).ravel()]
    n = len(acts)
    rews = np.asarray(d["rewards"], dtype=np.float64) if "rewards" in d else np.zeros(n)
    flag = lambda key: [bool(x) for x in np.asarray(d[key]).ravel()] if key in d else None  # noqa: E731
    return obs, acts, list(rews), lengths, flag("terminated"), flag("truncated")


def to_arrays(demonstrations, spaces):
    """Any accepted form (module docs) as a dict of the ``.npz`` schema's arrays, checked
    against ``spaces`` (a :class:`qgail.envs.Spaces`): shapes, finiteness, actions inside
    the action space. Raises :class:`DemonstrationError` (a ``ValueError``) naming the
    problem."""
    d = demonstrations
    if isinstance(d, (str, os.PathLike)):
        path = os.fspath(d)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"demonstrations: no such file {path}")
        with np.load(path, allow_pickle=False) as z:
            parts = _from_arrays({k: z[k] for k in z.files}, spaces, path)
    elif isinstance(d, dict):
        parts = _from_arrays(d, spaces, "demonstrations")
    elif hasattr(d, "iterate_episodes"):
        parts = _from_minari(d, spaces)
    else:
        try:
            items = list(d)
        except TypeError:
            raise TypeError("demonstrations must be trajectories (obs/acts), a Minari dataset, "
                            f"a dict of arrays or an .npz path, not {type(d).__name__}") from None
        if not items:
            raise DemonstrationError("demonstrations: no trajectories")
        parts = _from_trajectories(items, spaces)
    obs, acts, rews, lengths, term, trunc = parts
    return _checked(obs, acts, rews, lengths, term, trunc, spaces)


def _checked(obs, acts, rews, lengths, term, trunc, spaces):
    n = len(acts)
    if len(obs) != n:
        raise DemonstrationError(f"demonstrations: {len(obs)} observations for {n} actions")
    if sum(lengths) != n or any(l <= 0 for l in lengths):
        raise DemonstrationError(
            f"demonstrations: episode lengths sum to {sum(lengths)} but there are {n} steps")
    o = np.array(obs, dtype=np.float64)
    if o.ndim != 2 or o.shape[1] != spaces.obs_dim:
        per = o.shape[1] if o.ndim == 2 else f"shape {o.shape[1:]}"
        raise DemonstrationError(
            f"demonstrations: observations have {per} components per step, the environment's "
            f"observation space has {spaces.obs_dim} ({spaces.observation_space})")
    bad = np.argwhere(~np.isfinite(o))
    if len(bad):
        raise DemonstrationError(f"demonstrations: observation of step {bad[0][0]} is not finite")
    if spaces.discrete_actions:
        raw = np.asarray(acts)
        if raw.dtype.kind == "f" and np.any(raw != np.round(raw)):
            raise DemonstrationError("demonstrations: the action space is discrete but actions "
                                     "are fractional numbers")
        a = np.array([spaces.flat_action(x) for x in np.asarray(acts).ravel()], dtype=np.int64)
        if len(a) != n:
            raise DemonstrationError(f"demonstrations: {len(a)} actions for {n} steps")
        nact = spaces.act_desc[1]
        out = np.argwhere((a < 0) | (a >= nact))
        if len(out):
            k = out[0][0]
            raise DemonstrationError(
                f"demonstrations: action of step {k} is {a[k] + spaces.act_start}, outside the "
                f"action space {spaces.action_space}")
    else:
        a = np.array([spaces.flat_action(x) for x in acts], dtype=np.float64)
        dim = len(spaces.act_low)
        if a.ndim != 2 or a.shape[1] != dim:
            per = a.shape[1] if a.ndim == 2 else f"shape {a.shape[1:]}"
            raise DemonstrationError(
                f"demonstrations: actions have {per} components per step, the action space "
                f"has {dim} ({spaces.action_space})")
        if not np.isfinite(a).all():
            k = np.argwhere(~np.isfinite(a))[0][0]
            raise DemonstrationError(f"demonstrations: action of step {k} is not finite")
        tol = 1e-6 * np.maximum(1.0, np.abs(spaces.act_high))
        out = np.argwhere((a < spaces.act_low - tol) | (a > spaces.act_high + tol))
        if len(out):
            k, i = out[0]
            raise DemonstrationError(
                f"demonstrations: action of step {k} has component {i} = {a[k, i]}, outside the "
                f"action space's [{spaces.act_low[i]}, {spaces.act_high[i]}]")
        a = np.clip(a, spaces.act_low, spaces.act_high)
    r = np.asarray(rews, dtype=np.float64)
    if len(r) != n or not np.isfinite(r).all():
        raise DemonstrationError("demonstrations: rewards must be one finite number per step")
    out = {"observations": o, "actions": a, "rewards": r,
           "episode_lengths": np.asarray(lengths, dtype=np.int64)}
    for key, flags in (("terminated", term), ("truncated", trunc)):
        if flags is not None:
            if len(flags) != len(lengths):
                raise DemonstrationError(
                    f"demonstrations: `{key}` has {len(flags)} entries for {len(lengths)} episodes")
            out[key] = np.asarray(flags, dtype=bool)
    return out


def save(arrays, directory, env_id):
    """Write ``arrays`` (from :func:`to_arrays`) as an ``.npz`` for task ``env_id`` into
    ``directory``, named by its content (the same demonstrations give the same file, so a
    run's pinned checksum keeps matching); returns its path."""
    h = hashlib.sha256(env_id.encode())
    for key in sorted(arrays):
        h.update(key.encode())
        h.update(np.ascontiguousarray(arrays[key]).tobytes())
    safe = env_id.replace(":", "_").replace("/", "_")
    path = os.path.join(directory, f"{safe}__{h.hexdigest()[:16]}.npz")
    if not os.path.isfile(path):
        os.makedirs(directory, exist_ok=True)
        experts.save_npz(path, env_id, arrays["observations"], arrays["actions"],
                         arrays["rewards"], arrays["episode_lengths"], algo="python",
                         terminated=arrays.get("terminated"), truncated=arrays.get("truncated"))
    return path


def record(env, policy, episodes=10, seed=0, deterministic=True):
    """Record ``episodes`` episodes of ``policy`` on ``env`` (a Gymnasium environment, a
    callable that makes one, or an id) and return them as a dict of the ``.npz`` schema's
    arrays (observations, actions, rewards, episode_lengths, terminated, truncated), which
    ``demonstrations=`` accepts. ``policy``: ``policy(obs) -> action``, or an SB3 model
    (its ``predict(obs, deterministic=...)``). Episode k is reset with seed ``seed + k``."""
    from qgail.envs import Spaces, _maker

    make, e = _maker(env)
    if hasattr(policy, "predict"):
        act = lambda o: policy.predict(o, deterministic=deterministic)[0]  # noqa: E731
    elif callable(policy):
        act = policy
    else:
        raise TypeError(f"policy must be callable or have predict(), not {type(policy).__name__}")
    spaces = Spaces(e.observation_space, e.action_space)
    obs, acts, rews, lengths, term, trunc = [], [], [], [], [], []
    for k in range(int(episodes)):
        o, _ = e.reset(seed=seed + k)
        n, done = 0, False
        while not done:
            a = act(o)
            obs.append(o)
            acts.append(a)
            o, r, terminated, truncated, _ = e.step(a)
            rews.append(float(r))
            n += 1
            done = terminated or truncated
        lengths.append(n)
        term.append(bool(terminated))
        trunc.append(bool(truncated and not terminated))
    e.close()
    flat = [spaces.flat_obs(x) for x in obs]
    return _checked(flat, acts, rews, lengths, term, trunc, spaces)
