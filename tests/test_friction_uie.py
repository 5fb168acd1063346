"""The UIE against friction: a UIE-LQG and a plain LQG of the same targets, both designed from
the linear lead-screw model, on the plant with 0.25 V of Coulomb friction, tracking a 5 mm
step then a ±5 mm triangle at 0.5 Hz (velocity reversals)."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.tuning.targets import DesignTargets
from atbmw_tool.friction import Friction
from atbmw_tool.io.logs import write_log
from atbmw_tool.models import StateSpaceModel
from atbmw_tool.workflows.friction_compare import compare_on_friction, reversal_reference

runner = CliRunner()
LINEAR = StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [2000]], C=[[1, 0]])  # 40/(s(0.02s+1))
PLANT = LINEAR.replace(friction=Friction(coulomb=0.25, smoothing=0.5))
TARGETS = DesignTargets(bandwidth=20.0, phase_margin=45.0)
SPEC = """schema_version: 1
kind: state_space
name: lead_screw
domain: continuous
A: [[0, 1], [0, -50]]
B: [[0], [2000]]
C: [[1, 0]]
D: [[0]]
input: {name: u, unit: V}
output: {name: y, unit: mm}
"""


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_reversal_reference_shape():
    t = np.arange(0, 6, 1e-3)
    r = reversal_reference(t)
    assert np.all(r[t < 2] == 5.0) and r.max() == 5.0 and r.min() == pytest.approx(-5.0)
    assert np.max(np.abs(np.diff(r))) == pytest.approx(10 * 1e-3, rel=1e-9)  # 4 A f = 10 mm/s


def test_uie_lqg_tracks_better_than_lqg_on_friction():
    res = compare_on_friction(PLANT, TARGETS)
    print(f"UIE against friction: RMS UIE-LQG {res.rms_uie_lqg:.4f} mm, LQG {res.rms_lqg:.4f} mm, "
          f"ratio {res.ratio:.3f}")
    assert res.ratio < 1.0, res
    # without friction neither controller is that far off: the gap is friction's doing
    lin = compare_on_friction(LINEAR.replace(friction=Friction(coulomb=0.0, smoothing=0.5)), TARGETS)
    assert lin.rms_lqg < res.rms_lqg


def test_report_shows_the_ratio(tmp_path):
    lin, plant = tmp_path / "lead_screw.yaml", tmp_path / "lead_screw_friction.yaml"
    lin.write_text(SPEC)
    plant.write_text(SPEC.replace("name: lead_screw", "name: lead_screw_friction")
                     + "friction: {coulomb: 0.25, smoothing: 0.5}\n")
    t = np.arange(0, 6, 1e-3)
    ref = tmp_path / "reversals.parquet"
    write_log(ref, {"t": t, "r": reversal_reference(t)}, units={"t": "s", "r": "mm"})
    runs = []
    for kind in ("uie-lqg", "lqg"):
        ctrl = tmp_path / f"{kind}.yaml"
        r = invoke("design", lin, "--kind", kind, "--bandwidth", "20", "--phase-margin", "45", "-o", ctrl)
        assert r.exit_code == 0, r.output
        run = tmp_path / f"{kind}.parquet"
        r = invoke("simulate", ctrl, "--plant", plant, "-r", ref, "-o", run)
        assert r.exit_code == 0, r.output
        runs.append(run)
    r = invoke("report", *runs, "-o", tmp_path / "report")
    assert r.exit_code == 0, r.output
    md = (tmp_path / "report" / "report.md").read_text()
    assert "## UIE against friction" in md
    expected = compare_on_friction(PLANT, TARGETS)
    assert f"{expected.ratio:.4f}" in md, md[md.index("UIE against friction"):][:800]
