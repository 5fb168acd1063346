"""Same inputs and seed, same bytes; a different seed, different noise; provenance recorded.

Every command runs twice as a real process (``python -m atbmw_tool``), each from its own
working directory with the same relative output name, so the recorded command lines are
identical, and with different ``PYTHONHASHSEED`` values, so that any dependence on set or
dict-of-hash ordering shows up as a difference. The copies run concurrently.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from typer.testing import CliRunner

from atbmw_tool import __version__
from atbmw_tool.cli.app import app
from atbmw_tool.io.logs import write_log

from .conftest import PAPER

# Eleven real processes at once, some twice: about 15 s on CI's machine.
pytestmark = pytest.mark.slow
runner = CliRunner()
B_CATI = PAPER / "models" / "B_catI.yaml"
B_CATII = PAPER / "models" / "B_catII.yaml"
CONFIG_B = PAPER / "configs" / "table_II_B.yaml"
DEPENDENCIES = ("numpy", "scipy", "control", "pandas", "pyarrow", "pydantic")
SIM_OPTIONS = ["-r", "step", "--duration", "5", "--noise-std", "0.01", "--seed", "3",
               "--quantization", "0.1", "--u-limits", "-5", "5"]


def _sha256(p: Path) -> str:
    return hashlib.sha256(Path(p).read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Run every command twice (dirs ``a`` and ``b``), plus simulate with another seed (``c``)."""
    base = tmp_path_factory.mktemp("repro")
    inputs = base / "inputs"
    inputs.mkdir()
    ctrl = inputs / "B_ctrl.yaml"
    r = runner.invoke(app, ["design", str(B_CATI), "--config", str(CONFIG_B), "-o", str(ctrl)])
    assert r.exit_code == 0, r.output
    rng = np.random.default_rng(11)
    t = np.arange(20_000) * 1e-3
    u = np.repeat(np.sign(rng.standard_normal(1000)), 20)
    import scipy.signal

    num, den, _ = scipy.signal.cont2discrete(([11.36], [1.0, 14.75, -0.0006]), 1e-3)
    y = scipy.signal.lfilter(np.ravel(num), den, u) + 1e-3 * rng.standard_normal(t.size)
    log = inputs / "ident.parquet"
    write_log(log, {"t": t, "u": u, "y": y}, units={"t": "s", "u": "V", "y": "mm"})

    jobs = {
        "design": ["design", B_CATI, "--config", CONFIG_B, "-o", "ctrl.yaml"],
        "tune-pid": ["tune-pid", B_CATI, "-o", "pid.yaml"],
        "identify": ["identify", log, "--quiet", "-o", "model.yaml"],
        "datasets": ["datasets", "generate", "--model", "B_catI", "-o", "synthetic"],
        "simulate": ["simulate", ctrl, "--plant", B_CATII, *SIM_OPTIONS, "-o", "run.parquet"],
    }
    procs = []
    for name, args in jobs.items():
        copies = [("a", "1"), ("b", "2")] + ([("c", "3")] if name == "simulate" else [])
        for copy, hashseed in copies:
            cwd = base / copy / name
            cwd.mkdir(parents=True)
            argv = [str(a) for a in args]
            if copy == "c":
                argv[argv.index("--seed") + 1] = "4"
            env = {**os.environ, "PYTHONHASHSEED": hashseed}
            procs.append((name, copy, subprocess.Popen(
                [sys.executable, "-m", "atbmw_tool", *argv], cwd=cwd, env=env,
                stdout=subprocess.PIPE, stderr=subprocess.PIPE)))
    for name, copy, p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, f"{name} ({copy}) failed:\n{out.decode()}{err.decode()}"
    return {"base": base, "ctrl": ctrl, "log": log}


def _out(runs, copy, name, file):
    return runs["base"] / copy / name / file


# ----------------------------------------------------------------- Parquet outputs

def _assert_same_parquet(a: Path, b: Path):
    ta, tb = pq.read_table(a), pq.read_table(b)
    assert ta.column_names == tb.column_names
    for name, ca, cb in zip(ta.column_names, ta.columns, tb.columns):
        va, vb = ca.to_numpy(), cb.to_numpy()
        assert va.dtype == vb.dtype and np.array_equal(va, vb, equal_nan=True), f"column {name} differs"
    assert ta.schema.metadata == tb.schema.metadata, "schema metadata differs"
    assert a.read_bytes() == b.read_bytes(), f"{a.name}: same columns and metadata, different bytes"


def test_simulate_same_seed_same_bytes(runs):
    a, b = _out(runs, "a", "simulate", "run.parquet"), _out(runs, "b", "simulate", "run.parquet")
    _assert_same_parquet(a, b)
    meta = json.loads(pq.read_schema(a).metadata[b"atbmw"])
    assert meta["seed"] == 3
    opts = meta["options"]
    assert opts["noise_std"] == 0.01 and opts["quantization"] == 0.1 and list(opts["u_limits"]) == [-5, 5]


def test_simulate_different_seed_different_noise(runs):
    a = pq.read_table(_out(runs, "a", "simulate", "run.parquet")).to_pydict()
    c = pq.read_table(_out(runs, "c", "simulate", "run.parquet")).to_pydict()
    assert np.array_equal(a["t"], c["t"]) and np.array_equal(a["r"], c["r"])
    assert not np.array_equal(a["y_meas"], c["y_meas"]), "seed 3 and seed 4 gave the same measurements"
    na = np.asarray(a["y_meas"]) - np.asarray(a["y"])
    nc = np.asarray(c["y_meas"]) - np.asarray(c["y"])
    assert not np.allclose(na, nc)
    # the noise is there at the requested size (quantized to 0.1 on top, so loosely)
    assert 0.001 < np.std(na) < 0.2 and 0.001 < np.std(nc) < 0.2
    assert json.loads(pq.read_schema(_out(runs, "c", "simulate", "run.parquet")).metadata[b"atbmw"])[
        "seed"] == 4


def test_datasets_generate_same_bytes(runs):
    da, db = _out(runs, "a", "datasets", "synthetic"), _out(runs, "b", "datasets", "synthetic")
    names = sorted(p.name for p in da.glob("*.parquet"))
    assert len(names) == 8
    assert names == sorted(p.name for p in db.glob("*.parquet"))
    for n in names:
        _assert_same_parquet(da / n, db / n)


# ----------------------------------------------------------------- YAML outputs

@pytest.mark.parametrize("name,file", [("design", "ctrl.yaml"), ("tune-pid", "pid.yaml"),
                                       ("identify", "model.yaml")])
def test_yaml_outputs_same_bytes(runs, name, file):
    a, b = _out(runs, "a", name, file), _out(runs, "b", name, file)
    ta, tb = a.read_text(), b.read_text()
    if ta != tb:
        import difflib

        diff = "".join(list(difflib.unified_diff(ta.splitlines(True), tb.splitlines(True), "a", "b"))[:40])
        pytest.fail(f"{name}: two runs on the same inputs differ:\n{diff}")


# ----------------------------------------------------------------- provenance

def _check_provenance(prov: dict, inputs: list[Path], command_word: str):
    assert prov["tool_version"] == __version__
    deps = prov["dependencies"]
    for pkg in DEPENDENCIES:
        assert deps.get(pkg) == metadata.version(pkg), f"{pkg}: recorded {deps.get(pkg)!r}"
    recorded = {Path(i["path"]).name: i["sha256"] for i in prov["inputs"]}
    for p in inputs:
        assert recorded.get(p.name) == _sha256(p), f"input {p} not recorded with its sha256"
    if command_word:
        assert prov["command"] and prov["command"].startswith(f"atbmw {command_word} "), prov["command"]


def test_provenance_in_yaml_outputs(runs):
    for name, file, inputs in (("design", "ctrl.yaml", [B_CATI, CONFIG_B]),
                               ("tune-pid", "pid.yaml", [B_CATI]),
                               ("identify", "model.yaml", [runs["log"]])):
        spec = yaml.safe_load(_out(runs, "a", name, file).read_text())
        _check_provenance(spec["provenance"], inputs, name)


def test_provenance_in_parquet_outputs(runs):
    meta = json.loads(pq.read_schema(_out(runs, "a", "simulate", "run.parquet")).metadata[b"atbmw"])
    _check_provenance(meta["provenance"], [runs["ctrl"], B_CATII], "simulate")
    assert meta["controller"]["sha256"] == _sha256(runs["ctrl"])
    assert meta["plant"]["sha256"] == _sha256(B_CATII)
    for p in sorted(_out(runs, "a", "datasets", "synthetic").glob("*.parquet")):
        meta = json.loads(pq.read_schema(p).metadata[b"atbmw"])
        _check_provenance(meta["provenance"], [PAPER / "models" / "B_catI.yaml"], "")
