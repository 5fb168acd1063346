"""``wing simulate``: every strut's controller on the coupled wing, against independent loops.

The oracle is a plain numpy loop of the same discrete closed loop: scipy's ZOH
(``scipy.signal.cont2discrete``) of the MIMO plant assembled here from the spec (the actuators
block-diagonal, loaded through ``G^-1 alpha K_c`` with ``K_c`` from the second, null-space
assembly of ``test_wing_truss``), and each controller's python-control ``to_control(dt)``
with the documented saturation and anti-windup (``aw = u_s - u`` into the controller's third
input). Zero coupling is each strut's own ``at.simulate`` run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.signal import cont2discrete

import atbmw_tool as at
from atbmw_tool.io.logs import read_log
from atbmw_tool.simulation.mimo import simulate_mimo
from atbmw_tool.simulation.references import high_lift

from .conftest import PAPER, ROOT, design_table_ii, invoke, ok
from .test_wing_truss import independent

PROTOTYPE = ROOT / "configs" / "wing" / "prototype.yaml"


@pytest.fixture(scope="module")
def prototype():
    wing = at.load(PROTOTYPE)
    ctrls = [at.design_uie_lqg(wing.actuators[n], at.load(PAPER / "configs" / f"table_II_{n}.yaml"))
             for n in wing.struts]
    return wing, ctrls


def _hand_plant(path: Path, alpha: float):
    """``(A, B, C)`` of the coupled plant from the spec's text alone (strokes as outputs)."""
    spec = yaml.safe_load(path.read_text())
    nodes = {str(k): tuple(v) for k, v in spec["nodes"].items()}
    members, active = [], []
    for m in spec["members"]:
        ends = tuple(str(n) for n in m["nodes"])
        members.append((m["name"], ends, m.get("stiffness")))
        if "actuator" in m:
            active.append(m)
    for k, s in enumerate(spec["skin"]):
        chain = [str(n) for n in s["nodes"]]
        members += [(f"s{k}{j}", (a, b), s["stiffness"]) for j, (a, b) in
                    enumerate(zip(chain[:-1], chain[1:]))]
    Kc, _ = independent(nodes, [str(n) for n in spec["fixed"]], members)
    blocks = [yaml.safe_load((path.parent / m["actuator"]).read_text()) for m in active]
    n = sum(len(b["A"]) for b in blocks)
    A, B, C = np.zeros((n, n)), np.zeros((n, len(blocks))), np.zeros((len(blocks), n))
    i = 0
    for j, b in enumerate(blocks):
        k = len(b["A"])
        A[i:i + k, i:i + k], B[i:i + k, j], C[j, i:i + k] = b["A"], np.ravel(b["B"]), b["C"][0]
        i += k
    G_inv = np.diag([1.0 / m["force_gain"] for m in active])
    return A - B @ G_inv @ (alpha * Kc) @ C, B, C


def _numpy_loop(ctrls, plant, R, dt, limits):
    """The discrete closed loop, sample by sample, in plain numpy."""
    A, B, C = plant
    Ad, Bd, *_ = cont2discrete((A, B, C, np.zeros((C.shape[0], B.shape[1]))), dt, method="zoh")
    ks = [c.to_control(dt) for c in ctrls]
    x, xi = np.zeros(A.shape[0]), [np.zeros(k.nstates) for k in ks]
    N, n = R.shape
    Y, U = np.zeros((N, n)), np.zeros((N, n))
    for i in range(N):
        y = C @ x
        us = np.zeros(n)
        for j, k in enumerate(ks):
            u = (k.C[0] @ xi[j] + k.D[0, 0] * R[i, j] + k.D[0, 1] * y[j])
            us[j] = min(max(u, limits[j][0]), limits[j][1])
            xi[j] = k.A @ xi[j] + k.B[:, 0] * R[i, j] + k.B[:, 1] * y[j] + k.B[:, 2] * (us[j] - u)
        Y[i], U[i] = y, us
        x = Ad @ x + Bd @ us
    return Y, U


@pytest.mark.parametrize("alpha, seconds", [(1.0, 20.0), (6.0, 12.0)])
def test_the_kernel_equals_a_numpy_loop_of_the_sampled_loop(prototype, alpha, seconds):
    wing, ctrls = prototype
    t = np.arange(int(seconds * 1000) + 1) * 1e-3
    R = np.column_stack([high_lift(t, n) for n in wing.struts])
    run = simulate_mimo(ctrls, wing.plant(alpha), t, R, u_limits=wing.limits())
    Y, U = _numpy_loop(ctrls, _hand_plant(PROTOTYPE, alpha), R, 1e-3, wing.limits())
    span = np.ptp(Y, axis=0)
    assert np.all(np.abs(run.y - Y).max(axis=0) <= 1e-9 * span)
    assert np.abs(run.u - U).max() <= 1e-9 * 24
    if alpha == 6.0:  # the truss outpulls 12 V somewhere: the saturated path is exercised
        assert np.any(np.abs(U) == 12.0)


@pytest.mark.slow  # 60 s of five struts in a Python loop: about 10 s
def test_the_high_lift_run_equals_a_numpy_loop_over_sixty_seconds(prototype):
    wing, ctrls = prototype
    t = np.arange(60001) * 1e-3
    R = np.column_stack([high_lift(t, n) for n in wing.struts])
    run = simulate_mimo(ctrls, wing.plant(1.0), t, R, u_limits=wing.limits())
    Y, _ = _numpy_loop(ctrls, _hand_plant(PROTOTYPE, 1.0), R, 1e-3, wing.limits())
    assert np.all(np.abs(run.y - Y).max(axis=0) <= 1e-9 * np.ptp(Y, axis=0))


def test_zero_coupling_is_each_struts_own_simulate_run(prototype):
    wing, ctrls = prototype
    t = np.arange(30001) * 1e-3
    R = np.column_stack([high_lift(t, n) for n in wing.struts])
    run = simulate_mimo(ctrls, wing.plant(0.0), t, R, u_limits=wing.limits())
    for j, name in enumerate(wing.struts):
        own = at.simulate(ctrls[j], wing.actuators[name], t, R[:, j], u_limits=(-12, 12))
        for key in ("y", "u", "u_c", "d_e_hat"):
            ref = getattr(own, key)
            assert np.abs(getattr(run, key)[:, j] - ref).max() <= 1e-12 * max(np.ptp(ref), 1.0)


def test_the_profile_is_the_condensed_displacements_of_the_strokes(prototype):
    wing, ctrls = prototype
    t = np.arange(2001) * 1e-3
    R = np.column_stack([np.where(t > 0.2, 1.0, 0.0)] * len(wing.struts))
    run = simulate_mimo(ctrls, wing.plant(1.0), t, R, u_limits=wing.limits())
    X = wing.condensed.profile
    assert run.output_names[0] == "profile.3.dx"
    np.testing.assert_allclose(run.outputs, run.y @ X.T, rtol=0, atol=1e-12)


# ----------------------------------------------------------------- the command


@pytest.fixture(scope="module")
def controllers(tmp_path_factory):
    return design_table_ii(tmp_path_factory.mktemp("wing_ctrls"))


def _args(ctrl_dir, names="BLMNO"):
    out = []
    for n in names:
        out += ["-c", f"{n}={ctrl_dir / (n + '.yaml')}", "-r", f"{n}=high-lift"]
    return out


def test_wing_simulate_writes_every_struts_columns_and_the_profile(controllers, tmp_path):
    out = tmp_path / "run.parquet"
    r = ok("wing", "simulate", PROTOTYPE, *_args(controllers), "--duration", "8", "-o", out)
    assert "5 struts" in r.output
    log = read_log(out)
    for n in "BLMNO":
        for key in ("r", "y", "u", "u_c", "d_e_hat"):
            assert f"{n}.{key}" in log.columns
        assert log.unit(f"{n}.y") == "mm" and log.unit(f"{n}.u") == "V"
    assert log.unit("profile.13.dy") == "mm"
    assert log.metadata["kind"] == "wing_simulation" and log.metadata["coupling"] == 1.0
    wing, _ = at.load(PROTOTYPE), None
    ctrls = [at.load(controllers / f"{n}.yaml") for n in "BLMNO"]
    t = log.column("t")
    R = np.column_stack([log.column(f"{n}.r") for n in "BLMNO"])
    run = simulate_mimo(ctrls, wing.plant(1.0), t, R, u_limits=wing.limits())
    np.testing.assert_array_equal(log.column("M.y"), run.y[:, 2])


def _edited(tmp_path, change) -> Path:
    spec = yaml.safe_load(PROTOTYPE.read_text())
    for m in spec["members"]:
        if "actuator" in m:
            m["actuator"] = str((PROTOTYPE.parent / m["actuator"]).resolve())
    change(spec)
    path = tmp_path / "wing.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _member(spec, name):
    return next(m for m in spec["members"] if m["name"] == name)


def _mm_to_m(tmp_path):
    model = yaml.safe_load((PAPER / "models" / "B_catI.yaml").read_text())
    model["output"]["unit"] = "m"
    path = tmp_path / "B_m.yaml"
    path.write_text(yaml.safe_dump(model))
    return str(path)


@pytest.mark.parametrize("change, match", [
    (lambda s, d: _member(s, "u31").update(nodes=[3, 99]), r"unknown node '99'"),
    (lambda s, d: [s["members"].remove(_member(s, m)) for m in ("d32", "v34")] and s["skin"].clear(),
     r"mechanism: nodes .*3.* can move"),
    (lambda s, d: _member(s, "B").pop("force_gain"), r"'B' is active and needs a force_gain"),
    (lambda s, d: _member(s, "B").update(actuator=_mm_to_m(d)), r"stroke is in m, the truss in mm"),
])
def test_bad_wing_specs_get_one_line_naming_the_file(controllers, tmp_path, change, match):
    path = _edited(tmp_path, lambda s: change(s, tmp_path))
    out = tmp_path / "run.parquet"
    r = invoke("wing", "simulate", path, *_args(controllers), "-o", out)
    assert r.exit_code == 1, r.output
    line = r.stderr.strip()
    assert "\n" not in line and str(path) in line
    import re

    assert re.search(match, line), line
    assert not out.exists()


def test_a_controller_for_an_unknown_member_and_a_missing_one_are_refused(controllers, tmp_path):
    out = tmp_path / "run.parquet"
    r = invoke("wing", "simulate", PROTOTYPE, *_args(controllers),
               "-c", f"Q={controllers / 'B.yaml'}", "-o", out)
    assert r.exit_code == 1 and "no active strut 'Q'" in r.stderr and "B, L, M, N, O" in r.stderr
    r = invoke("wing", "simulate", PROTOTYPE, *_args(controllers, "BLMN"), "-o", out)
    assert r.exit_code == 1 and "no controller for strut 'O'" in r.stderr
    assert not out.exists()


def test_a_controller_at_another_dt_is_refused(controllers, tmp_path):
    spec = yaml.safe_load((controllers / "L.yaml").read_text())
    spec["dt"] = 0.002
    other = tmp_path / "L2.yaml"
    other.write_text(yaml.safe_dump(spec))
    args = _args(controllers)
    args[args.index(f"L={controllers / 'L.yaml'}")] = f"L={other}"
    r = invoke("wing", "simulate", PROTOTYPE, *args, "-o", tmp_path / "run.parquet")
    assert r.exit_code == 1
    assert str(other) in r.stderr and "dt = 0.002 s, the controller of B at 0.001 s" in r.stderr


def test_a_name_given_twice_is_a_one_line_refusal(controllers, tmp_path):
    r = invoke("wing", "simulate", PROTOTYPE, *_args(controllers), "-r", "B=step:2",
               "-o", tmp_path / "run.parquet")
    assert r.exit_code == 2 and "each NAME once" in r.stderr  # a usage error


def test_the_api_run_is_the_commands_log(controllers, tmp_path):
    out = tmp_path / "run.parquet"
    args = [a for n in "BLMNO" for a in ("-c", f"{n}={controllers / (n + '.yaml')}")]
    ok("wing", "simulate", PROTOTYPE, *args, "-r", "B=step:2:0.5", "-r", "N=high-lift",
       "--duration", "3", "--coupling", "1.5", "--u-limits", "L=-5:5", "-o", out)
    run = at.wing_simulate(str(PROTOTYPE), {n: controllers / f"{n}.yaml" for n in "BLMNO"},
                           {"B": "step:2:0.5", "N": "high-lift"}, duration=3.0, coupling=1.5,
                           u_limits={"L": (-5, 5)})
    log = read_log(out)
    for j, n in enumerate("BLMNO"):
        np.testing.assert_array_equal(log.column(f"{n}.u"), run.u[:, j])
        np.testing.assert_array_equal(log.column(f"{n}.r"), run.r[:, j])
    assert run.info["u_limits"][1] == [-5.0, 5.0] and not run.r[:, 1].any()


def test_nrte_and_stepinfo_read_a_struts_columns_of_a_wing_run(controllers, tmp_path):
    args = [a for n in "BLMNO" for a in ("-c", f"{n}={controllers / (n + '.yaml')}")]
    runs = {}
    for alpha in ("0", "1.5"):
        runs[alpha] = tmp_path / f"run_{alpha}.parquet"
        ok("wing", "simulate", PROTOTYPE, *args, "-r", "M=step:2:0.5", "--duration", "3",
           "--coupling", alpha, "-o", runs[alpha])
    a, b = read_log(runs["0"]), read_log(runs["1.5"])
    ya, yb, r = a.column("M.y"), b.column("M.y"), a.column("M.r")
    nrte = np.sqrt(np.mean((yb - ya) ** 2)) / np.sqrt(np.mean((ya - r) ** 2)) * 100
    out = ok("nrte", runs["0"], runs["1.5"], "--actuator", "M", "--json").output
    import json

    assert json.loads(out)["nrte_percent"] == pytest.approx(nrte, rel=1e-12)
    assert at.nrte(runs["0"], runs["1.5"], actuator="M").nrte_percent == pytest.approx(nrte, rel=1e-12)
    steps = at.stepinfo(runs["1.5"], actuator="M")
    assert len(steps) == 1 and steps[0].overshoot == pytest.approx(
        at.stepinfo(b.column("t"), yb, b.column("M.r"))[0].overshoot, rel=1e-12)
    assert f"{steps[0].rise_time:.4g}" in ok("stepinfo", runs["1.5"], "--actuator", "M").output
    r = invoke("nrte", runs["0"], runs["1.5"])
    assert r.exit_code == 1 and "a wing run: give --actuator NAME" in r.stderr and "B, L, M" in r.stderr
    r = invoke("stepinfo", runs["0"], "--actuator", "Q")
    assert r.exit_code == 1 and "no strut 'Q'" in r.stderr
