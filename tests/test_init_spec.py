"""`atbmw init`'s actuators.yaml is validated, every simulate option reaches the run, the
Makefile finds the project's atbmw without PATH, and a failed check leaves no stale result."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.io.logs import read_log

from .test_init import PLANTS, synthetic_log

runner = CliRunner()
pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="GNU make not installed")
ROOT = Path(__file__).resolve().parents[1]


def _project(tmp_path, name="flap"):
    proj = tmp_path / "wing"
    (proj / "logs").mkdir(parents=True)
    A, B = PLANTS[name]
    synthetic_log(proj / "logs" / f"{name}.parquet", A, B, seed=0, duration=4.0)
    r = runner.invoke(app, ["init", str(proj), "--bandwidth", "8"])
    assert r.exit_code == 0, r.output
    return proj


def _edit(proj, fn):
    spec_path = proj / "actuators.yaml"
    doc = yaml.safe_load(spec_path.read_text())
    fn(doc["actuators"]["flap"])
    spec_path.write_text(yaml.safe_dump(doc, sort_keys=False))


def _make_without_path(proj, *args):
    """make with a PATH that has no atbmw on it (and no ATBMW override)."""
    env = {k: v for k, v in os.environ.items() if k not in ("ATBMW", "VIRTUAL_ENV")}
    env["PATH"] = os.pathsep.join(p for p in ("/usr/local/bin", "/usr/bin", "/bin")
                                  if not (Path(p) / "atbmw").exists())
    return subprocess.run(["make", "-C", str(proj), *args], capture_output=True, text=True, env=env)


@pytest.mark.parametrize("edit, match", [
    (lambda a: a["design"].update(bandwdith=a["design"].pop("bandwidth")),
     r"actuators\.flap\.design\.bandwdith: unknown key \(did you mean `bandwidth`\?\)"),
    (lambda a: a["simulate"].update(u_limit=[-1, 1]),
     r"actuators\.flap\.simulate\.u_limit: unknown key \(did you mean `u_limits`\?\)"),
    (lambda a: a["simulate"].update(u_limits=[1, -1]),
     r"actuators\.flap\.simulate: .*u_limits must be two finite numbers lo < hi"),
    (lambda a: a["simulate"].update(seed=-3), r"seed must be a non-negative integer"),
    (lambda a: a["design"].update(phase_margin=120), r"actuators\.flap\.design: .*phase"),
    (lambda a: a.update(colums={}), r"actuators\.flap\.colums: unknown key \(did you mean `columns`\?\)"),
])
def test_a_bad_actuators_yaml_stops_make_with_one_line(tmp_path, edit, match):
    import re

    proj = _project(tmp_path)
    mk_before = (proj / "actuators.mk").read_bytes()
    _edit(proj, edit)
    r = runner.invoke(app, ["init", str(proj), "--makefile"])
    assert r.exit_code == 1, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {proj / 'actuators.yaml'}: "), r.output
    assert re.search(match, lines[0]), lines[0]
    assert (proj / "actuators.mk").read_bytes() == mk_before
    # make regenerates actuators.mk first, so it stops there, before any stage runs
    res = _make_without_path(proj)
    assert res.returncode != 0 and re.search(match, res.stderr), res.stderr
    assert not (proj / "build").exists()


def test_simulate_options_reach_the_run_without_path_and_a_failed_check_leaves_nothing(tmp_path):
    proj = _project(tmp_path)
    makefile = (proj / "Makefile").read_text()
    assert f"ATBMW ?= {Path(sys.executable).parent / 'atbmw'}" in makefile
    _edit(proj, lambda a: a["simulate"].update(
        u_limits=[-20.0, 20.0], quantization=0.001, noise_std=0.002, seed=5,
        disturbance="0.1*sin(3*t)", duration=3.0))
    res = _make_without_path(proj)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    b = proj / "build" / "flap"
    log = read_log(b / "run.parquet")
    opts = log.metadata["options"]
    assert list(opts["u_limits"]) == [-20.0, 20.0] and opts["quantization"] == 0.001
    assert opts["noise_std"] == 0.002 and opts["seed"] == 5 and log.metadata["seed"] == 5
    assert log.metadata["disturbance"] == "0.1*sin(3*t)"
    d = log.column("d")
    assert abs(d.max() - 0.1) < 1e-3 and abs(d.min() + 0.1) < 1e-3
    assert (b / "check.txt").exists() and (b / "report" / "report.html").exists()

    # a plant the controller cannot hold: the check fails, and nothing of the passing run stays
    bad = proj / "bad_plant.yaml"
    bad.write_text(yaml.safe_dump({
        "schema_version": 1, "kind": "state_space", "A": [[0.0, 1.0], [40.0, -1.0]],
        "B": [[0.0], [-300.0]], "C": [[1.0, 0.0]], "input": {"name": "u", "unit": "V"},
        "output": {"name": "y", "unit": "mm"}}))
    _edit(proj, lambda a: a.update(plant="bad_plant.yaml"))
    res = _make_without_path(proj)
    assert res.returncode != 0, res.stdout[-2000:]
    assert "check fails" in res.stderr or "unstable" in (res.stdout + res.stderr), res.stderr
    for stale in ("check.txt", "check.txt.tmp", "run.parquet", "stepinfo.txt", "report"):
        assert not (b / stale).exists(), f"{stale} left behind after a failed check"
    assert (b / "controller.yaml").exists()  # the stages before the check keep their results
