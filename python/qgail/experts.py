"""Expert demonstrations in the ``.npz`` schema of ``qgail expert`` (docs/expert-npz.md),
so that demonstrations recorded with any Python library are one call away from
``qgail train``."""

import os

import numpy as np

from qgail import _native


def save_npz(path, env_id, observations, actions, rewards, episode_lengths,
             episode_returns=None, algo="python", seed=None, qfi=None, terminated=None,
             truncated=None):
    """Write a compressed ``.npz`` that ``qgail train`` (and ``numpy.load``) reads.

    ``observations``: ``[steps, obs_dim]``; ``actions``: ``[steps]`` integers (discrete
    tasks) or ``[steps, act_dim]`` floats (the sensor); ``rewards``: ``[steps]``;
    ``episode_lengths``: steps per episode, summing to ``steps``; ``episode_returns``:
    per-episode returns (default: summed from ``rewards``); ``qfi``: per-step QFI (sensor,
    optional); ``terminated``/``truncated``: one flag per episode, how it ended (optional;
    without them an episode shorter than the task's time limit counts as terminated).
    Inconsistent arrays raise ``ValueError`` naming the array; nothing is
    written then.
    """
    acts = np.asarray(actions)
    discrete = acts.dtype.kind in "iub"
    if not discrete and acts.ndim == 1:
        raise ValueError(
            "actions: float actions must be [steps, act_dim]; integer actions are [steps]"
        )
    if discrete and acts.ndim != 1:
        raise ValueError(f"actions: integer actions must be 1-D [steps], got shape {acts.shape}")
    lengths = np.asarray(episode_lengths)
    rew = np.asarray(rewards, dtype=np.float64)
    if episode_returns is None:
        if lengths.ndim != 1 or lengths.sum() != rew.shape[0] or (lengths < 0).any():
            raise ValueError(
                f"`episode_lengths` sum to {int(lengths.sum())} but there are "
                f"{rew.shape[0]} steps"
            )
        bounds = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
        episode_returns = [float(rew[a:b].sum()) for a, b in zip(bounds[:-1], bounds[1:])]
    _native.save_npz(
        os.fspath(path), str(env_id), observations, acts, discrete, rew, lengths,
        np.asarray(episode_returns, dtype=np.float64), str(algo),
        None if seed is None else int(seed), qfi,
        None if terminated is None else [bool(x) for x in np.asarray(terminated).ravel()],
        None if truncated is None else [bool(x) for x in np.asarray(truncated).ravel()],
    )
