"""qgail from Python: the batched circuit simulator, Rust-backed Gymnasium environments,
and (Q)GAIL training, on numpy arrays (docs/python.md).

- ``qgail.Circuit``: a circuit spec (``docs/circuit-spec.md``) or OpenQASM 2.0 program
  (``Circuit.from_qasm``) with ``expval``, ``vjp``, ``jacobian`` and ``to_qasm``;
- ``qgail.torch``, ``qgail.jax`` (import them explicitly; they need the framework): a
  circuit as a PyTorch layer or a differentiable JAX function;
- ``qgail.gym``: ``register()`` puts ``qgail/CartPole-v1`` & co. into Gymnasium;
- ``qgail.train``, ``qgail.presets``, ``qgail.load_run``: training runs (the same entry
  point as ``qgail train``) and trained policies; ``qgail.finetune``: a trained run
  fine-tuned on a simulated noisy device (as ``qgail finetune``);
- ``qgail.experts.save_npz``: expert demonstrations in qgail's ``.npz`` schema;
- ``qgail.envs``, ``qgail.demos``: your own Gymnasium environment and demonstrations from
  the ecosystem (``imitation``, Minari, arrays), for ``qgail.train(env=..., demonstrations=...)``.
"""

from qgail._native import TASK_IDS, Circuit
from qgail import controllers, demos, envs, experts
from qgail.runs import QGAIL, Run, finetune, load_run, presets, train

__all__ = ["Circuit", "QGAIL", "TASK_IDS", "Run", "controllers", "demos", "envs", "experts",
           "finetune", "load_run", "presets", "train"]
__version__ = "0.1.0"
