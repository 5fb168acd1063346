"""The `make paper` pipeline: real file dependencies, nothing rerun when up to date, and only
the dependants of a deleted model spec rerun. Builds into a temporary directory."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import ROOT

# The whole paper through make, twice and a rebuild: minutes. `make paper` runs in CI anyway.
pytestmark = [pytest.mark.skipif(shutil.which("make") is None, reason="GNU make not installed"),
              pytest.mark.slow]


def make(*args, **kw):
    venv = Path(sys.executable).parent.parent
    return subprocess.run(["make", "-C", str(ROOT), f"VENV={venv}", *args], capture_output=True,
                          text=True, **kw)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("make")
    paths = [f"PAPER={tmp / 'paper'}", f"SYN={tmp / 'synthetic'}"]
    venv = Path(sys.executable).parent.parent
    (venv / ".stamp").touch()  # the suite runs inside an installed venv
    r = make("paper", *paths)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return tmp, paths


def test_paper_builds_every_output(built):
    tmp, _ = built
    paper = tmp / "paper"
    for name in ("table_II", "table_V", "table_III", "table_VI", "table_IV", "pneumatic_case",
                 "table_I_identified", "table_II_identified", "table_V_identified",
                 "robustness_table_II", "table_spec_design",
                 "table_VII", "table_VIII", "table_sweep"):  # table_sweep: the robustness sweep
        assert (paper / f"{name}.csv").exists(), name
    for fig in ("fig10_case2_load", "fig11_case2_test_A", "fig12_case2_test_B", "fig13_case2_test_C"):
        assert (paper / "wind_tunnel" / f"{fig}.png").stat().st_size > 1000, fig
    assert (paper / "index.html").exists() and (paper / "report" / "report.html").exists()
    assert "all within tolerance" in (paper / "check.txt").read_text()
    index = (paper / "index.html").read_text()
    assert "report/report.html" in index and "table_IV" in index
    assert "wind_tunnel/fig13_case2_test_C.png" in index and "table_VIII" in index


def test_second_run_reruns_nothing(built):
    _, paths = built
    assert make("-q", "paper", *paths).returncode == 0


def test_deleting_one_model_spec_reruns_only_its_dependants(built):
    tmp, paths = built
    paper = tmp / "paper"
    target = paper / "identified" / "M_catII.yaml"
    untouched = [paper / "identified" / "B_catI.yaml", paper / "identified" / "O_catII.yaml",
                 paper / "table_II.csv", paper / "table_III.csv", paper / "table_IV.csv",
                 paper / "report" / "report.html", tmp / "synthetic" / "M_catII.stamp"]
    dependants = [paper / "table_I_identified.csv", paper / "check.txt"]
    before = {p: p.stat().st_mtime_ns for p in untouched + dependants}
    target.unlink()
    plan = make("-n", "paper", *paths).stdout
    assert "M_catII_prbs_40dB_estimation" in plan and "--stage identify" in plan
    for other in ("B_catI", "L_catI", "N_catII"):
        assert f"{other}_prbs_40dB_estimation" not in plan
    for stage in ("--stage design", "--stage pid", "--stage simulate", "atbmw report"):
        assert stage not in plan, stage
    r = make("paper", *paths)
    assert r.returncode == 0, r.stdout[-2000:]
    assert target.exists()
    assert all(p.stat().st_mtime_ns == before[p] for p in untouched)
    assert all(p.stat().st_mtime_ns > before[p] for p in dependants)
    assert make("-q", "paper", *paths).returncode == 0
