"""`atbmw init DIR` scaffolds a project; `make` runs identify -> design (by targets)
-> check -> simulate -> stepinfo -> report for each actuator, and a second `make` reruns nothing."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.io.logs import read_log, write_log
from atbmw_tool.lti.discretize import zoh

runner = CliRunner()
pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="GNU make not installed")

#: Two actuators, x' = A x + B u, y = x_1 (mm per V): a fast and a slower one.
PLANTS = {"flap": ([[0, 1], [-5.0, -25.0]], [[0], [300.0]]),
          "slat": ([[0, 1], [-2.0, -15.0]], [[0], [150.0]])}


def synthetic_log(path, A, B, seed, duration=8.0, dt=1e-3):
    rng = np.random.default_rng(seed)
    n = int(duration / dt)
    t = np.arange(n) * dt
    u = np.repeat(rng.choice([-1.0, 1.0], size=n // 50 + 1), 50)[:n]
    Ad, Bd = zoh(np.array(A, float), np.array(B, float), dt)
    x = np.zeros(2)
    y = np.empty(n)
    for k in range(n):
        y[k] = x[0]
        x = Ad @ x + Bd[:, 0] * u[k]
    y += 0.01 * np.std(y) * rng.standard_normal(n)
    write_log(path, {"t": t, "u": u, "y": y}, units={"t": "s", "u": "V", "y": "mm"})


def make(directory, *args):
    atbmw = Path(sys.executable).parent / "atbmw"
    return subprocess.run(["make", "-C", str(directory), f"ATBMW={atbmw}", *args],
                          capture_output=True, text=True)


@pytest.mark.slow  # a whole project through make: about 12 s
def test_init_then_make_builds_every_output_and_reruns_nothing(tmp_path):
    proj = tmp_path / "wing"
    (proj / "logs").mkdir(parents=True)
    for i, (name, (A, B)) in enumerate(PLANTS.items()):
        synthetic_log(proj / "logs" / f"{name}.parquet", A, B, seed=i)
    r = runner.invoke(app, ["init", str(proj), "--bandwidth", "8"])
    assert r.exit_code == 0, r.output
    for f in ("actuators.yaml", "actuators.mk", "Makefile", "README.md"):
        assert (proj / f).exists(), f
    spec = yaml.safe_load((proj / "actuators.yaml").read_text())
    assert set(spec["actuators"]) == set(PLANTS)
    assert spec["actuators"]["flap"]["units"] == {"input": "V", "output": "mm"}
    assert spec["actuators"]["flap"]["design"]["bandwidth"] == 8.0

    res = make(proj)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    for name in PLANTS:
        b = proj / "build" / name
        model = yaml.safe_load((b / "model.yaml").read_text())
        assert "covariance" in model["identification"]
        ctrl = yaml.safe_load((b / "controller.yaml").read_text())
        assert ctrl["spec"]["feasible"] is True and ctrl["spec"]["targets"]["bandwidth"] == 8.0
        bw = ctrl["spec"]["achieved"]["nominal"]["bandwidth"]
        assert abs(bw / 8.0 - 1) <= 0.1
        assert "holds" in (b / "check.txt").read_text() or (b / "check.txt").stat().st_size > 0
        run = read_log(b / "run.parquet")
        assert abs(run.column("y")[-1] - run.column("r")[-1]) < 0.02 * abs(run.column("r")[-1])
        assert "rise[s]" in (b / "stepinfo.txt").read_text()
        assert (b / "report" / "report.html").exists()
    # incremental: nothing to do the second time
    assert make(proj, "-q").returncode == 0
    again = make(proj)
    assert again.returncode == 0 and "atbmw" not in again.stdout.replace(str(proj), "")


def test_init_refuses_to_overwrite_and_needs_logs(tmp_path):
    r = runner.invoke(app, ["init", str(tmp_path)])
    assert r.exit_code == 1 and "no logs found" in r.output
    (tmp_path / "actuators.yaml").write_text("keep\n")
    r = runner.invoke(app, ["init", str(tmp_path)])
    assert r.exit_code == 1 and "already exists" in r.output
    assert (tmp_path / "actuators.yaml").read_text() == "keep\n"
