"""Proof on real data: design by targets from the identified EMPS drive model.

The model is identified as the README shows (metres, volts, a21 = b1 = 0). The servo
targets are 20 rad/s, 45 deg, 6 dB, with the drive's 10 V limit for a reference step,
robust to the identification covariance (200 samples including the +-3 sigma corners).
"""

from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.analysis import loop_margins
from atbmw_tool.io.convert import load

from .conftest import EMPS_DIR

EMPS = EMPS_DIR / "DATA_EMPS.mat"
pytestmark = pytest.mark.skipif(not EMPS.exists(), reason="EMPS data not available")
runner = CliRunner()
TARGETS = ["--bandwidth", "20", "--phase-margin", "45", "--gain-margin", "6", "--u-max", "10"]


@pytest.fixture(scope="module")
def emps_model(tmp_path_factory):
    out = tmp_path_factory.mktemp("emps") / "emps.yaml"
    r = runner.invoke(app, ["identify", str(EMPS), "--input", "vir", "--y", "qm", "--input-unit",
                            "V", "--output-unit", "m", "--fix", "a21=0", "--fix", "b1=0",
                            "-o", str(out)])
    assert r.exit_code == 0, r.output
    return out


def corners(model_path):
    """The four +-3 sigma corners of the free parameters (a22, b2)."""
    doc = yaml.safe_load(Path(model_path).read_text())
    blk = doc["identification"]
    names = blk["covariance"]["parameters"]
    cov = np.array(blk["covariance"]["matrix"])
    assert cov.shape == (len(names), len(names))  # the full covariance is stored
    i, j = names.index("a22"), names.index("b2")
    sa, sb = np.sqrt(cov[i, i]), np.sqrt(cov[j, j])
    a22, b2 = blk["parameters"]["a22"]["value"], blk["parameters"]["b2"]["value"]
    m = load(model_path)
    for da in (-3, 3):
        for db in (-3, 3):
            A = m.A.copy()
            A[1, 1] = a22 + da * sa
            B = m.B.copy()
            B[1, 0] = b2 + db * sb
            yield m.replace(A=A, B=B)


def test_emps_servo_targets_met_and_stable_at_the_3_sigma_corners(emps_model, tmp_path):
    out = tmp_path / "emps_uie_lqg.yaml"
    r = runner.invoke(app, ["design", str(emps_model), *TARGETS, "--step", "0.01",
                            "--robust-to", "identified", "--force", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "200 identified" in r.output
    ctrl = load(out)
    m = loop_margins(ctrl, plant=ctrl.nominal_model)
    assert m.stable and abs(m.bandwidth / 20 - 1) <= 0.1
    assert m.phase_margin >= 45 and abs(m.gain_margin_db) >= 6
    spec = yaml.safe_load(out.read_text())["spec"]
    assert spec["achieved"]["nominal"]["peak_u"] <= 10
    assert all(a["stable"] for a in spec["achieved"].values()) and len(spec["achieved"]) == 201
    for plant in corners(emps_model):
        mc = loop_margins(ctrl, plant=plant)
        assert mc.stable and mc.phase_margin >= 44.9 and abs(mc.gain_margin_db) >= 5.9


def test_emps_5cm_step_within_10V_at_20rad_s_is_infeasible_and_says_why(emps_model, tmp_path):
    """b2 = 0.349 m/s^2 per V: 10 V accelerate at most 3.5 m/s^2, so even bang-bang a 5 cm move
    takes 2 sqrt(0.05 / 3.49) = 0.24 s, slower than a 20 rad/s response; u_max binds."""
    out = tmp_path / "c.yaml"
    r = runner.invoke(app, ["design", str(emps_model), *TARGETS, "--step", "0.05", "-o", str(out)])
    assert r.exit_code == 1 and not out.exists()
    assert "u_max binds" in r.output and "peak |u|" in r.output
    b2 = load(emps_model).B[1, 0]
    assert 2 * np.sqrt(0.05 / (10 * b2)) > 0.2
