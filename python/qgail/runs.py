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
    raise TypeError(f"cannot express {v!r} ({type(v).__name__}) as a config value")


def _int(name, v):
    """``v`` as an int (``None`` stays ``None``); a value of another type is a TypeError
    (a bool or a string is not an int here, not even ``"3"``)."""
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise TypeError(f"{name} must be an int, not {type(v).__name__}")
    return int(v)


def _path(name, v):
    """``v`` as a path string (``None`` stays ``None``); anything but a str or an
    ``os.PathLike`` is a TypeError naming the argument."""
    if v is None:
        return None
    if not isinstance(v, (str, os.PathLike)):
        raise TypeError(f"{name} must be a str or os.PathLike, not {type(v).__name__}")
    return os.fspath(v)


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
          env=None, demonstrations=None, env_id=None, callback=None, threads=None,
          log_dir=None, experts_dir=None, run_dir=None, resume=None):
    """Train QGAIL or classical GAIL, exactly as ``qgail train --config CONFIG --seed SEED
    --set KEY=VALUE... --out-dir OUT_DIR`` (both call the library's one entry point);
    returns the summary (``summary.json``) as a dict with ``run_dir`` added.

    ``config``: a preset's name (``"cartpole_qgail"``, see ``presets()``) or a TOML file
    (``configs/cartpole_qgail.toml``), or a dict of config keys (nested or dotted) on top
    of the library's defaults, or ``None``: the default preset of ``qgail train``, or with
    ``env`` the default configuration adapted to its spaces (docs/python.md).
    ``overrides``: ``{"ppo.epochs": 2, "policy": {"layers": 1}}``, as ``--set``;
    ``{"policy.kind": "mlp"}`` gives classical GAIL.

    ``env``: your own environment — a ``gymnasium.Env``, a callable that makes one, a
    Gymnasium id or a ``SyncVectorEnv`` (see ``qgail.envs``); ``demonstrations``: its
    expert's demonstrations in any form ``qgail.demos`` reads (trajectories with
    ``obs``/``acts``, a Minari dataset, a dict of arrays, an ``.npz`` path), checked against
    the environment's spaces and written under ``OUT_DIR/demonstrations/``. ``env_id``:
    the task id to register it under (default ``gym:<id>``).

    ``callback(row)``: called after every iteration with its ``metrics.csv`` row as a dict;
    returning ``False`` stops the run early (its summary then says ``stopped_early``; not
    for reported results, which run to the end). Ctrl-C stops the run after its current
    iteration, leaves a checkpoint and raises ``KeyboardInterrupt``; ``resume=`` continues
    it exactly. ``threads``: worker threads of this call (default: the config's).
    ``log_dir``: also write TensorBoard event files, into ``LOG_DIR/<run directory's name>``
    (``tensorboard --logdir LOG_DIR``).

    ``experts_dir``: the experts cache, as ``--experts-dir``. ``run_dir``: train in exactly
    this directory, as ``--run-dir`` (a finished run of the same config is reported, an
    interrupted one resumed). ``resume``: continue that run directory from its last
    checkpoint, as ``--resume`` (no config, seed or overrides then; a run on your own
    environment needs the same ``env`` again). The run's ``config.toml`` pins the expert
    file's absolute path and checksum. Bad keys, values or demonstrations raise
    ``ValueError`` with the CLI's message, an argument of the wrong type ``TypeError``;
    nothing is created then.
    """
    sets = []
    spec = None
    adapted = None
    if isinstance(config, dict):
        sets.extend(_sets(config))
    elif config is None:
        spec = _native.DEFAULT_PRESET
    elif isinstance(config, (str, os.PathLike)):
        spec = os.fspath(config)
    else:
        raise TypeError("config must be a preset name, a TOML file's path or a dict of "
                        f"config keys, not {type(config).__name__}")
    seed = _int("seed", seed)
    threads = _int("threads", threads)
    if overrides is not None and not isinstance(overrides, dict):
        raise TypeError(f"overrides must be a dict, not {type(overrides).__name__}")
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable, not {type(callback).__name__}")
    out_dir = _path("out_dir", out_dir)
    experts_dir = _path("experts_dir", experts_dir)
    run_dir = _path("run_dir", run_dir)
    resume = _path("resume", resume)
    log_dir = _path("log_dir", log_dir)
    if resume is not None:
        if config is not None or seed is not None or overrides or demonstrations is not None:
            raise ValueError("resume: a resumed run keeps its saved config; "
                             "pass no config, seed, overrides or demonstrations with it")
        spec = None
    if env is not None:
        from qgail import demos, envs

        task = envs.register(env, env_id)
        if resume is None:
            if demonstrations is None:
                raise ValueError(
                    "demonstrations: qgail has no expert for your own environment; pass its "
                    "demonstrations (qgail.demos.record(env, policy) records some)")
            arrays = demos.to_arrays(demonstrations, task.spaces)
            path = demos.save(arrays, os.path.join(out_dir, "demonstrations"), task.id)
            sets[:0] = [f"env={_toml_value(task.id)}", f"expert={_toml_value(path)}"]
            if task.num_envs:
                # A SyncVectorEnv's copies are the run's (the adapted default's 2048 steps
                # per iteration rounded up to a multiple of them).
                n = task.num_envs
                sets[2:2] = [f"num_envs={n}", f"steps_per_iter={-(-2048 // n) * n}"]
            if config is None:
                spec, adapted = None, task.id
    elif demonstrations is not None:
        raise ValueError("demonstrations: give them with env= (the environment they are of)")
    if overrides:
        sets.extend(_sets(overrides))
    if threads is not None:
        sets.append(f"threads={threads}")

    def on_row(text):
        return callback(json.loads(text)) is not False

    summary, run_dir = _native.train(
        spec, sets, out_dir, seed, bool(progress), experts_dir, run_dir, resume, adapted,
        on_row if callback is not None else None, log_dir,
    )
    out = json.loads(summary)
    out["run_dir"] = run_dir
    return out


def finetune(run, noise, shots=0, *, noise_method=None, trajectories=0, iterations=10,
             out=None, experts_dir=None, overrides=None):
    """Fine-tune a trained QC or CQC run on a simulated noisy device, exactly as ``qgail
    finetune --run RUN --noise NOISE --shots SHOTS --iterations ITERATIONS [--out OUT]``
    (both call the library's ``gail::finetune``): the run's reported policy, value network
    and discriminator train ``iterations`` more iterations under ``noise`` (the ``--noise``
    grammar, docs/noise.md) in a new run directory that records its parent. Returns the
    new run's summary (``summary.json``, with ``parent`` and ``quantum``: the circuit
    executions and shots spent) as a dict with ``run_dir`` added.

    ``noise_method``: ``"density-matrix"`` (exact gradient) or ``"parameter-shift"``
    (default with shots or trajectories); ``trajectories``: simulate each circuit by that
    many trajectories (parameter shift only); ``overrides``: config keys of the fine-tuning
    run, as for :func:`train` and ``qgail finetune --set`` (``{"ppo.epochs": 2}``). Bad values
    raise ``ValueError`` with the CLI's message.
    """
    if overrides is not None and not isinstance(overrides, dict):
        raise TypeError(f"overrides must be a dict, not {type(overrides).__name__}")
    summary, run_dir = _native.finetune(
        _path("run", run), str(noise), _int("shots", shots), noise_method,
        _int("trajectories", trajectories), _int("iterations", iterations),
        _path("out", out), _path("experts_dir", experts_dir), _sets(overrides or {}),
    )
    result = json.loads(summary)
    result["run_dir"] = run_dir
    return result


class Run:
    """A trained run directory: its config, summary, metrics and policy."""

    def __init__(self, path):
        self._native = _native.NativeRun(_path("path", path))
        self.path = self._native.path
        self.config = json.loads(self._native.config_json())
        self.summary = json.loads(self._native.summary_json())

    def act(self, obs):
        """The policy's most likely action: for ``obs`` ``[obs_dim]`` one action (an int,
        or a float vector for the sensor), for ``[B, obs_dim]`` an array of B actions."""
        bad = TypeError(f"obs must be an array of numbers, not {type(obs).__name__}")
        if obs is None or isinstance(obs, (str, bytes, dict, set)):
            raise bad
        try:
            x = np.asarray(obs, dtype=np.float64)
        except TypeError:
            raise bad from None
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
        episodes = n0 if episodes is None else _int("episodes", episodes)
        seed = s0 if seed is None else _int("seed", seed)
        deterministic = d0 if deterministic is None else bool(deterministic)
        returns, qfis, seeds = self._native.evaluate(episodes, seed, deterministic)
        return {
            "returns": returns,
            "qfis": qfis,
            "mean_return": float(returns.mean()),
            "seeds": seeds,
        }

    def to_qasm(self, obs):
        """The reported policy's circuit bound to one observation ``[obs_dim]``, as
        OpenQASM 2.0 with a header of ``key: JSON`` comment lines (the inputs, observables,
        read-out and the expectations qgail computes for it), as ``qgail policy qasm
        --obs``. QC and CQC runs only (a classical policy has no circuit: ``ValueError``)."""
        if obs is None or isinstance(obs, (str, bytes, dict, set)):
            raise TypeError(f"obs must be an array of numbers, not {type(obs).__name__}")
        return self._native.to_qasm(np.asarray(obs, dtype=np.float64))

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


class QGAIL:
    """Stable-Baselines3's shape around :func:`train`: ``QGAIL(env, demonstrations)`` then
    ``.learn(total_timesteps)``, which trains one run of ``ceil(total_timesteps /
    steps_per_iter)`` iterations and returns ``self``; ``.run`` is the trained
    :class:`Run`, ``.summary`` its summary, ``.predict(obs)`` its most likely action (as SB3:
    ``(action, None)``). ``policy="mlp"`` gives classical GAIL; every other keyword goes to
    :func:`train` (``config``, ``seed``, ``overrides``, ``out_dir``, ``callback``, …)."""

    def __init__(self, env, demonstrations, policy="qc", **train_kwargs):
        if policy not in ("qc", "cqc", "mlp"):
            raise ValueError(f"policy must be qc, cqc or mlp, not {policy!r}")
        self.env = env
        self.demonstrations = demonstrations
        self.policy = policy
        self.train_kwargs = train_kwargs
        self.run = None
        self.summary = None

    def learn(self, total_timesteps):
        steps = _int("total_timesteps", total_timesteps)
        if steps is None or steps < 1:
            raise ValueError(f"total_timesteps must be a positive int, got {total_timesteps!r}")
        kw = dict(self.train_kwargs)
        over = dict(kw.pop("overrides", None) or {})
        per = int(over.get("steps_per_iter", 2048))
        over.setdefault("iterations", -(-steps // per))
        over.setdefault("policy.kind", self.policy)
        self.summary = train(env=self.env, demonstrations=self.demonstrations, overrides=over,
                             **kw)
        self.run = Run(self.summary["run_dir"])
        return self

    def predict(self, obs, deterministic=True):
        if self.run is None:
            raise RuntimeError("QGAIL.predict: call learn() first")
        return self.run.act(obs), None
