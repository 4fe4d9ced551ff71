"""`qgail.train` and `qgail train` are thin callers of one library entry point: the same
request gives the same run directory, byte for byte apart from wall-clock columns; and
the Python call honours per-call `threads`, `experts_dir`, `run_dir` and `resume`."""

import csv
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import qgail
from qgail.runs import _sets
from test_train import TINY, record_expert

ROOT = Path(__file__).resolve().parents[2]
# Columns and keys that measure time, not the run.
TIMING = {"collect_s", "disc_s", "update_s", "eval_s", "wall_s"}
SUMMARY_TIMING = {"wall_seconds", "seconds_to_target"}


def qgail_binary():
    """The CLI built by the root's `cargo test` (scripts/test.sh runs it first), else built
    now; `QGAIL_BIN` names another."""
    if os.environ.get("QGAIL_BIN"):
        return os.environ["QGAIL_BIN"]
    target = Path(os.environ.get("QGAIL_CLI_TARGET_DIR", ROOT / "target"))
    exe = target / "debug" / "qgail"
    if not exe.is_file():
        subprocess.run(["cargo", "build", "--bin", "qgail"], cwd=ROOT, check=True)
    return str(exe)


def metrics_rows(run_dir):
    with open(Path(run_dir) / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


def summary(run_dir):
    s = json.loads((Path(run_dir) / "summary.json").read_text())
    return {k: v for k, v in s.items() if k not in SUMMARY_TIMING}


@pytest.fixture(scope="module")
def expert(tmp_path_factory):
    path, _ = record_expert(tmp_path_factory.mktemp("expert") / "expert.npz")
    return path


def test_cli_and_python_give_the_same_run_directory(tmp_path, expert):
    overrides = {**TINY, "expert": str(expert), "threads": 2}
    py_dir, cli_dir = tmp_path / "py", tmp_path / "cli"
    s = qgail.train("cartpole_qgail", seed=3, overrides=overrides, run_dir=py_dir,
                    experts_dir=tmp_path / "cache")
    assert Path(s["run_dir"]) == py_dir
    cmd = [qgail_binary(), "train", "--config", "cartpole_qgail", "--seed", "3", "--quiet",
           "--run-dir", str(cli_dir), "--experts-dir", str(tmp_path / "cache")]
    for kv in _sets(overrides):
        cmd += ["--set", kv]
    subprocess.run(cmd, check=True, capture_output=True)
    assert (py_dir / "config.toml").read_text() == (cli_dir / "config.toml").read_text()
    assert metrics_rows(py_dir) == metrics_rows(cli_dir)
    assert summary(py_dir) == summary(cli_dir)
    # The expert is pinned by its absolute path and checksum in both.
    cfg = (py_dir / "config.toml").read_text()
    assert f'expert = "{expert}"' in cfg and 'expert_checksum = "fnv1a64:' in cfg


def test_threads_are_per_call_and_do_not_change_the_run(tmp_path, expert):
    runs = []
    for threads in (1, 2):
        over = {**TINY, "expert": str(expert), "threads": threads}
        runs.append(qgail.train("cartpole_qgail", seed=5, overrides=over,
                                run_dir=tmp_path / f"t{threads}"))
    assert metrics_rows(runs[0]["run_dir"]) == metrics_rows(runs[1]["run_dir"])


def test_run_dir_reports_a_finished_run_and_resume_continues_one(tmp_path, expert):
    over = {**TINY, "expert": str(expert)}
    d = tmp_path / "run"
    first = qgail.train("cartpole_qgail", seed=2, overrides=over, run_dir=d)
    again = qgail.train("cartpole_qgail", seed=2, overrides=over, run_dir=d)
    assert again["mean_return"] == first["mean_return"]
    assert len(metrics_rows(d)) == TINY["iterations"]
    with pytest.raises(ValueError, match="holds a run of another config"):
        qgail.train("cartpole_qgail", seed=9, overrides=over, run_dir=d)
    with pytest.raises(ValueError, match="saved config"):
        qgail.train(seed=1, resume=d)
    resumed = qgail.train(resume=d)
    assert resumed["run_dir"] == str(d)


def test_presets_by_name_and_the_default_preset():
    names = qgail.presets()
    assert names[0] == "cartpole_qgail" and "sensor_dephasing_qgail" in names
    with pytest.raises(ValueError, match="no preset of that name"):
        qgail.train("no_such_preset")


def test_run_to_qasm_is_the_clis_policy_qasm(tmp_path, expert):
    over = {**TINY, "expert": str(expert)}
    s = qgail.train("cartpole_qgail", seed=3, overrides=over, run_dir=tmp_path / "q")
    obs = [0.01, -0.2, 0.03, 0.4]
    cli = subprocess.run([qgail_binary(), "policy", "qasm", "--run", s["run_dir"], "--obs",
                          ",".join(map(str, obs))], check=True, capture_output=True, text=True)
    run = qgail.load_run(s["run_dir"])
    assert run.to_qasm(obs) == cli.stdout
    assert '// qgail_policy: "CartPole-v1 qc policy of run' in run.to_qasm(np.array(obs))
    with pytest.raises(ValueError, match="obs: 3 entries, the policy reads 4"):
        run.to_qasm(obs[:3])
    with pytest.raises(TypeError):
        run.to_qasm("0,0,0,0")
    mlp = qgail.train("cartpole_qgail", seed=3, overrides={**over, "policy.kind": "mlp"},
                      run_dir=tmp_path / "m")
    with pytest.raises(ValueError, match="no circuit"):
        qgail.load_run(mlp["run_dir"]).to_qasm(obs)
