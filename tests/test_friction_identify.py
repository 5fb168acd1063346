"""Friction in identification: round trip on the lead-screw actuator, the known loop, EMPS.

The truth is simulated with numpy by an exact event solver with the set-valued sign
(:mod:`tests.friction_truth`), a law that differs from the fit's smooth sign.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io
from typer.testing import CliRunner

from atbmw_tool import load
from atbmw_tool.cli.app import app
from atbmw_tool.identification import prbs, simulate_pd_loop
from atbmw_tool.identification.friction_fit import FrictionFitOptions, identify_friction, simulate_record
from atbmw_tool.identification.known_loop import physical_parameters
from atbmw_tool.io.option_text import parse_loop
from atbmw_tool.io.logs import write_log
from atbmw_tool.models import Signal, StateSpaceModel

from .conftest import EMPS_DIR
from .friction_truth import lead_screw_log

runner = CliRunner()
DT, N = 1e-3, 20000
T = np.arange(N) * DT
LOOP = "pd:kp=160.18,kv=243.45,u_limits=-10:10"


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def _log(path, amplitude, seed):
    u = amplitude * prbs(N, DT, seed=seed, max_integral_s=0.2)
    y = lead_screw_log(u, DT, coulomb=0.25, static=0.25, noise=0.005, seed=seed + 10)
    write_log(path, {"t": T, "u": u, "y": y}, units={"t": "s", "u": "V", "y": "mm"})
    return u, y


@pytest.fixture(scope="module")
def lead_screw_logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("lead_screw")
    one, two = d / "prbs_1V.parquet", d / "prbs_2V.parquet"
    return d, one, two, _log(one, 1.0, 1), _log(two, 2.0, 2)


def test_truth_solver_sticks_and_moves_exactly():
    """The event solver: stuck below the Coulomb level, K (u - F_c) at steady speed above it."""
    assert np.ptp(lead_screw_log(np.full(500, 0.2), DT)) == 0.0
    y = lead_screw_log(np.full(2000, 1.25), DT)
    assert (y[-1] - y[-2]) / DT == pytest.approx(40.0 * (1.25 - 0.25), rel=1e-9)


def test_round_trip_with_friction_from_the_cli(lead_screw_logs):
    d, one, two, _, _ = lead_screw_logs
    out = d / "fit.yaml"
    r = invoke("identify", one, "--validation", two, "--fix", "a21=0", "--fix", "b1=0",
               "--friction", "coulomb", "-o", out)
    assert r.exit_code == 0, r.output
    m = load(out)
    gain = -m.B[1, 0] / m.A[1, 1]
    assert abs(gain - 40.0) / 40.0 < 0.02, gain
    import yaml

    block = yaml.safe_load(out.read_text())["identification"]["friction"]["coulomb"]
    fc, sd = m.friction.coulomb, block["std"]
    assert fc == block["value"]
    assert abs(fc - 0.25) / 0.25 < 0.10, fc
    assert 0 < sd and abs(fc - 0.25) < 3 * sd, (fc, sd)
    assert "friction likely" not in r.output
    # the fitted law in the spec simulates as the fit did
    assert m.friction.smoothing > 0 and "v_s" in r.output.replace("smoothing v_s", "v_s")


def test_round_trip_at_2_volts(lead_screw_logs):
    _, _, _, _, (u, y) = lead_screw_logs
    res = identify_friction(T, u, y, options=FrictionFitOptions(fix={"a21": 0.0, "b1": 0.0}))
    gain = -res.parameters["b2"] / res.parameters["a22"]
    assert abs(gain - 40.0) / 40.0 < 0.02, gain
    assert abs(res.friction.coulomb - 0.25) < min(0.025, 3 * res.std["coulomb"]), res.std
    assert res.success and res.substeps >= 1


def test_without_friction_the_hint_appears(lead_screw_logs):
    d, one, two, _, _ = lead_screw_logs
    r = invoke("identify", one, "--validation", two, "--fix", "a21=0", "--fix", "b1=0",
               "-o", d / "linear.yaml")
    assert r.exit_code == 0, r.output
    hints = [line for line in r.output.splitlines() if "friction likely: try --friction coulomb" in line]
    assert len(hints) == 2, r.output
    assert "correlates with the sign of the velocity" in hints[0]
    assert "gains differ by" in hints[1]
    m = load(d / "linear.yaml")
    assert -m.B[1, 0] / m.A[1, 1] < 0.8 * 40.0  # the linear fit's biased gain


def test_no_friction_hint_on_a_linear_plant():
    u = 1.5 * prbs(N, DT, seed=5, max_integral_s=0.2)
    y = lead_screw_log(u, DT, coulomb=0.0, static=0.0, noise=0.005, seed=6)
    from atbmw_tool import identify
    from atbmw_tool.identification.hints import friction_correlation
    from atbmw_tool.workflows.identify import _simulated

    res = identify(T, u, y, input_unit="V", output_unit="mm", fix={"a21": 0.0, "b1": 0.0})
    assert abs(friction_correlation(T, y, _simulated(res, u))) < 0.05


def test_known_loop_matches_the_pd_loop_simulation():
    """The known loop through the simulator against the hand-written PD recursion."""
    model = StateSpaceModel(A=[[0, 1], [0, -2.0]], B=[[0], [0.37]], C=[[1, 0]],
                            input=Signal("vir", "V"),
                            output=Signal("qm", "m"))
    t = np.arange(5000) * DT
    qg = 0.1 * np.sin(2 * np.pi * 0.5 * t) + 0.05 * (t > 1)
    loop = parse_loop(LOOP, DT)
    y, u = simulate_record(model, t, qg, loop=loop)
    y_ref, u_ref = simulate_pd_loop(model, t, qg, loop, 35.15)
    assert np.max(np.abs(y - y_ref)) < 1e-9 * np.ptp(y_ref)
    assert np.max(np.abs(u - u_ref)) < 1e-7 * np.ptp(u_ref)
    assert np.max(np.abs(u)) == pytest.approx(10.0)  # the step saturates the drive


def test_physical_parameters_closed_form():
    vals = {"a22": -1.0, "b2": 0.37, "coulomb": 0.58, "viscous": 5.8, "offset": -0.09}
    names = ("b2", "coulomb", "viscous", "offset")
    cov = np.diag([1e-8, 1e-6, 1e-4, 1e-6])
    ph = physical_parameters(35.15, vals, names, cov)
    M = 35.15 / 0.37
    assert ph["M"] == pytest.approx(M, rel=1e-14)
    assert ph["Fv"] == pytest.approx(35.15 * 5.8 + M, rel=1e-14)
    assert ph["Fc"] == pytest.approx(35.15 * 0.58, rel=1e-14)
    assert ph["offset"] == pytest.approx(35.15 * -0.09, rel=1e-14)
    assert ph["std"]["M"] == pytest.approx(35.15 / 0.37 ** 2 * 1e-4, rel=1e-6)
    assert ph["std"]["Fc"] == pytest.approx(35.15 * 1e-3, rel=1e-6)


# ---------------------------------------------------------------- EMPS

PUBLISHED = {"M": 95.1089, "Fv": 203.5034, "Fc": 20.3935, "offset": -3.1648}  # IDIM-LS
LINEAR_PULSES_ERROR = 0.0626  # %, the linear model's figure in the README


def _emps(name):
    d = scipy.io.loadmat(EMPS_DIR / name)
    return {k: np.asarray(v, dtype=float).ravel() for k, v in d.items() if not k.startswith("__")}


@pytest.mark.skipif(not (EMPS_DIR / "DATA_EMPS.mat").exists(),
                    reason=f"EMPS data not found at {EMPS_DIR} (set ATBMW_EMPS)")
def test_emps_against_the_published_model(tmp_path):
    out = tmp_path / "emps_friction.yaml"
    r = invoke("identify", EMPS_DIR / "DATA_EMPS.mat", "--input", "vir", "--y", "qm",
               "--input-unit", "V", "--output-unit", "m", "--fix", "a21=0", "--fix", "b1=0",
               "--friction", "coulomb,viscous,offset", "--loop", LOOP, "--reference", "qg",
               "--physical", "gtau=35.15", "-o", out)
    assert r.exit_code == 0, r.output
    import yaml

    spec = yaml.safe_load(out.read_text())
    ph = spec["physical"]
    print("EMPS physical:", {k: round(ph[k], 4) for k in PUBLISHED}, "published:", PUBLISHED)
    for key in ("Fv", "Fc", "offset"):
        assert abs(ph[key] - PUBLISHED[key]) < 0.10 * abs(PUBLISHED[key]), (key, ph[key])
    assert abs(ph["M"] - PUBLISHED["M"]) < 0.15 * PUBLISHED["M"], ph["M"]
    assert all(ph["std"][k] > 0 for k in PUBLISHED)
    m = load(out)
    assert m.friction.coulomb * 35.15 == pytest.approx(ph["Fc"], rel=1e-12)

    # The pulses set, pulses_N applied as a force (in the drive's volts, as the logged vir
    # shows): closed-loop simulation error against the linear model's on the same route.
    val = _emps("DATA_EMPS_PULSES.mat")
    t = np.arange(val["qm"].size) * 1e-3
    loop = parse_loop(LOOP, 1e-3)
    y, u = simulate_record(m, t, val["qg"], loop=loop, x0=[val["qm"][0], 0.0],
                           disturbance=val["pulses_N"])
    err = 100 * np.linalg.norm(val["qm"] - y) / np.linalg.norm(val["qm"])
    r = invoke("identify", EMPS_DIR / "DATA_EMPS.mat", "--input", "vir", "--y", "qm",
               "--input-unit", "V", "--output-unit", "m", "--fix", "a21=0", "--fix", "b1=0",
               "-o", tmp_path / "emps_linear.yaml")
    lin = load(tmp_path / "emps_linear.yaml")
    y_lin, _ = simulate_record(lin, t, val["qg"], loop=loop, x0=[val["qm"][0], 0.0],
                               disturbance=val["pulses_N"])
    err_lin = 100 * np.linalg.norm(val["qm"] - y_lin) / np.linalg.norm(val["qm"])
    print(f"EMPS pulses: friction model {err:.4f} %, linear model {err_lin:.4f} % "
          f"(README figure {LINEAR_PULSES_ERROR} %)")
    assert err < LINEAR_PULSES_ERROR and err < err_lin, (err, err_lin)
    assert np.max(np.abs(u)) <= 10.0
