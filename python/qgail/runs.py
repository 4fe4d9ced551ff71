"""Training runs: ``train`` (``qgail train`` as a function) and ``load_run`` (a trained
run's policy, evaluation and metrics)."""

import json
import math
import os

import numpy as np

from qgail import _native


def _toml_value(v):
    """A Python value as a TOML literal (the right-hand side of ``--set key=value``)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, (str, os.PathLike)):
        return json.dumps(os.fspath(v))
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise ValueError(f"cannot express {v!r} ({type(v).__name__}) as a config value")


def _sets(mapping, prefix=""):
    """A (possibly nested) dict of config keys as ``key=value`` overrides."""
    out = []
    for key, value in mapping.items():
        key = f"{prefix}{key}"
        if isinstance(value, dict):
            out.extend(_sets(value, key + "."))
        else:
            out.append(f"{key}={_toml_value(value)}")
    return out


def presets():
    """The names of the built-in presets (``qgail presets``), the default one first."""
    names = list(_native.PRESETS)
    names.remove(_native.DEFAULT_PRESET)
    return [_native.DEFAULT_PRESET] + names


def train(config=None, seed=None, overrides=None, out_dir="runs", progress=False, *,
          experts_dir=None, run_dir=None, resume=None):
    """Train QGAIL or classical GAIL, exactly as ``qgail train --config CONFIG --seed SEED
    --set KEY=VALUE... --out-dir OUT_DIR`` (both call the library's one entry point);
    returns the summary (``summary.json``) as a dict with ``run_dir`` added.

    ``config``: a preset's name (``"cartpole_qgail"``, see ``presets()``) or a TOML file
    (``configs/cartpole_qgail.toml``), or a dict of config keys (nested or dotted) on top
    of the library's defaults, or ``None`` for the default preset of ``qgail train``.
    ``overrides``: ``{"ppo.epochs": 2, "policy": {"layers": 1}}``, as ``--set``.
    ``experts_dir``: the experts cache, as ``--experts-dir``. ``run_dir``: train in exactly
    this directory, as ``--run-dir`` (a finished run of the same config is reported, an
    interrupted one resumed). ``resume``: continue that run directory from its last
    checkpoint, as ``--resume`` (no config, seed or overrides then). The expert file is
    recorded first if it is missing, and the run's ``config.toml`` pins its absolute path
    and checksum. Bad keys or values raise ``ValueError`` with the CLI's message; nothing
    is created then. The config's ``threads`` apply to this call alone.
    """
    sets = []
    spec = None
    if isinstance(config, dict):
        sets.extend(_sets(config))
    elif config is None:
        spec = _native.DEFAULT_PRESET
    else:
        spec = os.fspath(config)
    if overrides:
        sets.extend(_sets(overrides))
    if resume is not None:
        if config is not None or seed is not None or sets:
            raise ValueError("resume: a resumed run keeps its saved config; "
                             "pass no config, seed or overrides with it")
        spec = None
    def fs(p):
        return None if p is None else os.fspath(p)

    summary, run_dir = _native.train(
        spec, sets, os.fspath(out_dir), None if seed is None else int(seed), bool(progress),
        fs(experts_dir), fs(run_dir), fs(resume),
    )
    out = json.loads(summary)
    out["run_dir"] = run_dir
    return out


class Run:
    """A trained run directory: its config, summary, metrics and policy."""

    def __init__(self, path):
        self._native = _native.NativeRun(os.fspath(path))
        self.path = self._native.path
        self.config = json.loads(self._native.config_json())
        self.summary = json.loads(self._native.summary_json())

    def act(self, obs):
        """The policy's most likely action: for ``obs`` ``[obs_dim]`` one action (an int,
        or a float vector for the sensor), for ``[B, obs_dim]`` an array of B actions."""
        x = np.asarray(obs, dtype=np.float64)
        if x.ndim == 1:
            a = self._native.act(x[None, :])
            return int(a[0]) if a.ndim == 1 else a[0]
        return self._native.act(x)

    def evaluate(self, episodes=None, seed=None, deterministic=None):
        """Evaluation episodes on the true reward, stepped as in training. The defaults
        repeat the run's final evaluation, so ``mean_return`` equals
        ``summary["mean_return"]``. Returns a dict: ``returns``, ``qfis`` (final QFI per
        episode, NaN for classic tasks), ``mean_return``, ``seeds`` (episode k's reset seed)."""
        s0, n0, d0 = self._native.final_evaluation()
        episodes = n0 if episodes is None else int(episodes)
        seed = s0 if seed is None else int(seed)
        deterministic = d0 if deterministic is None else bool(deterministic)
        returns, qfis, seeds = self._native.evaluate(episodes, seed, deterministic)
        return {
            "returns": returns,
            "qfis": qfis,
            "mean_return": float(returns.mean()),
            "seeds": seeds,
        }

    @property
    def metrics(self):
        """``metrics.csv`` as a list of dicts, one per iteration."""
        names, rows = self._native.metrics()
        return [dict(zip(names, row)) for row in rows]

    def metrics_array(self):
        """``metrics.csv`` as a numpy structured array (one float64 field per column)."""
        names, rows = self._native.metrics()
        dtype = [(n, np.float64) for n in names]
        return np.array([tuple(r) for r in rows], dtype=dtype)

    def __repr__(self):
        return f"Run({self.path!r})"


def load_run(path):
    """Open a run directory written by ``qgail train`` or :func:`train`."""
    return Run(path)
