"""The `make paper` pipeline: real file dependencies, nothing rerun when up to date, and only
the dependants of a deleted model spec rerun.

The paper is not built again here: these tests read ``build/paper`` from the ``make paper``
that ``.ci/run`` runs before the slow suite (``tests/paper_build.py``), and rebuild in a copy
of it (with its file times, so that ``make`` sees the same state) in a temporary directory."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import ROOT
from .paper_build import SYNTHETIC, built_paper

# make's plans on a copy of make paper's build, and one model's identification again: 10 s.
pytestmark = [pytest.mark.skipif(shutil.which("make") is None, reason="GNU make not installed"),
              pytest.mark.slow]


def make(*args, **kw):
    venv = Path(sys.executable).parent.parent
    return subprocess.run(["make", "-C", str(ROOT), f"VENV={venv}", *args], capture_output=True,
                          text=True, **kw)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A copy of ``build/paper`` and its synthetic logs, file times kept, and make's paths to it."""
    paper = built_paper()
    tmp = tmp_path_factory.mktemp("make")
    shutil.copytree(paper, tmp / "paper", copy_function=shutil.copy2, symlinks=True)
    shutil.copytree(SYNTHETIC, tmp / "synthetic", copy_function=shutil.copy2)
    venv = Path(sys.executable).parent.parent
    (venv / ".stamp").touch()  # the suite runs inside an installed venv
    paths = [f"PAPER={tmp / 'paper'}", f"SYN={tmp / 'synthetic'}"]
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
