"""``wing linearize``: the SISO model a strut's actuator sees inside the wing, against oracles.

* ``closed``: the sampled margins of the strut's controller on the written model equal those
  of the full coupled sampled loop broken at the strut's input, built here in python-control
  from the spec's text alone (the plant of ``test_wing_simulate._hand_plant``, its
  ``c2d(., 'zoh')``, every controller's ``to_control(dt)``, ``control.interconnect``) and
  measured by a dense unit-circle grid refined with brentq (``tests/sampled_oracle``'s
  ``_resp`` and ``_roots``, the pieces of its ``judge``);
* ``locked``: the closed form ``A - B (alpha K_ii / g) C`` from the independent stiffness of
  ``test_wing_truss``;
* ``free``: python-control's ``(i, i)`` channel of the hand-built MIMO plant;
* zero coupling: the actuator's own model (its ZOH for ``closed``).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
import yaml

import atbmw_tool as at
from atbmw_tool.wing.linearize import strut_model

from .conftest import PAPER, ROOT, invoke, ok
from .sampled_oracle import _resp, _roots
from .test_wing_simulate import _hand_plant
from .test_wing_truss import independent

PROTOTYPE = ROOT / "configs" / "wing" / "prototype.yaml"
DT = 1e-3


@pytest.fixture(scope="module")
def prototype():
    wing = at.load(PROTOTYPE)
    ctrls = {n: at.design_uie_lqg(wing.actuators[n],
                                  at.load(PAPER / "configs" / f"table_II_{n}.yaml"))
             for n in wing.struts}
    return wing, ctrls


@pytest.fixture(scope="module")
def specs(prototype, tmp_path_factory):
    d = tmp_path_factory.mktemp("ctrls")
    for n, c in prototype[1].items():
        at.save(c, d / f"{n}.yaml")
    return d


def _hand_stiffness(path):
    """``(K_c, force gains, actuator specs)`` of the spec's active struts, from its text."""
    spec = yaml.safe_load(path.read_text())
    nodes = {str(k): tuple(v) for k, v in spec["nodes"].items()}
    members = [(m["name"], tuple(str(n) for n in m["nodes"]), m.get("stiffness"))
               for m in spec["members"]]
    for k, s in enumerate(spec["skin"]):
        chain = [str(n) for n in s["nodes"]]
        members += [(f"s{k}{j}", (a, b), s["stiffness"]) for j, (a, b) in
                    enumerate(zip(chain[:-1], chain[1:]))]
    Kc, _ = independent(nodes, [str(n) for n in spec["fixed"]], members)
    active = [m for m in spec["members"] if "actuator" in m]
    acts = {m["name"]: yaml.safe_load((path.parent / m["actuator"]).read_text()) for m in active}
    return Kc, {m["name"]: float(m["force_gain"]) for m in active}, acts


def _coupled_return_ratio(struts, ctrls, at_, alpha):
    """``L(z)`` of the full coupled sampled loop broken at ``u_at`` (python-control)."""
    A, B, C = _hand_plant(PROTOTYPE, alpha)
    n = len(struts)
    Pd = ct.c2d(ct.ss(A, B, C, np.zeros((n, n))), DT, "zoh")
    blocks = [ct.ss(Pd.A, Pd.B, Pd.C, Pd.D, DT, inputs=[f"u_{s}" for s in struts],
                    outputs=[f"y_{s}" for s in struts], name="plant")]
    for s in struts:
        K = ctrls[s].to_control(DT)
        iy, iu = K.input_labels.index("y"), K.output_labels.index("u")
        blocks.append(ct.ss(K.A, K.B[:, [iy]], K.C[[iu], :], K.D[[iu]][:, [iy]], DT,
                            inputs=[f"y_{s}"], outputs=[f"cmd_{s}" if s == at_ else f"u_{s}"],
                            name=f"K_{s}"))
    return -ct.interconnect(blocks, inplist=[f"u_{at_}"], outlist=[f"cmd_{at_}"])


def _oracle(L):
    """Every gain crossover (rad/s, PM deg) and phase crossover (rad/s, GM ratio) of ``L``
    on the unit circle, and the closed loop's stability (python-control's poles)."""
    nyq = math.pi / DT
    w = np.unique(np.concatenate([np.geomspace(1e-3, nyq * 0.999, 40000),
                                  nyq * (1 - np.geomspace(1e-3, 1e-9, 200)), [nyq]]))
    Lw = _resp(L, w, DT)
    wgc = _roots(lambda x: math.log(abs(_resp(L, [x], DT)[0])), w, np.log(np.abs(Lw)))
    pms = [math.degrees(np.angle(-_resp(L, [x], DT)[0])) for x in wgc]
    wpc = [x for x in _roots(lambda x: float(_resp(L, [x], DT)[0].imag), w[:-1], Lw[:-1].imag)
           if _resp(L, [x], DT)[0].real < 0]
    gms = [1 / abs(_resp(L, [x], DT)[0]) for x in wpc]
    v = complex(np.asarray(L(-1.0)).ravel()[0])
    if v.real < 0:
        wpc, gms = wpc + [nyq], gms + [1 / abs(v)]
    stable = bool(np.all(np.abs(ct.poles(ct.feedback(L, 1))) < 1))
    return np.array(wgc), np.array(pms), np.array(wpc), np.array(gms), stable


def _sides(wpc, gms):
    up = [(20 * math.log10(g), x) for g, x in zip(gms, wpc) if g > 1]
    down = [(-20 * math.log10(g), x) for g, x in zip(gms, wpc) if g < 1]
    return (min(up) if up else (math.inf, math.nan)), (min(down) if down else (math.inf, math.nan))


def _close(a, b, tol=1e-6):
    a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
    assert a.shape == b.shape, (a, b)
    with np.errstate(invalid="ignore"):
        near = np.abs(a - b) <= tol * np.maximum(1, np.abs(b))
        same = (a == b) | (np.isnan(a) & np.isnan(b)) | near
    assert same.all(), (a, b)


def _assert_margins_equal(m, oracle):
    wgc, pms, wpc, gms, stable = oracle
    assert m.domain == "sampled" and m.stable is stable
    _close(m.gain_crossover_frequencies, wgc)
    _close(m.phase_margins, pms)
    _close(m.phase_crossover_frequencies, wpc)
    _close(20 * np.log10(m.gain_margins), 20 * np.log10(gms))
    (up, w_up), (down, w_down) = _sides(wpc, gms)
    _close([m.upward_gain_margin_db, m.upward_gain_margin_frequency,
            m.downward_gain_margin_db, m.downward_gain_margin_frequency], [up, w_up, down, w_down])
    _close(m.phase_margin, pms[np.argmin(np.abs(pms))])


@pytest.mark.parametrize("name, alpha", [
    ("B", 1.0), ("N", 1.0), ("L", 2.0),
    # the same check at the strongest coupling: the slow suite (about 1 s each)
    pytest.param("B", 3.0, marks=pytest.mark.slow), pytest.param("M", 3.0, marks=pytest.mark.slow)])
def test_closed_margins_equal_the_coupled_loop_broken_at_the_strut(prototype, name, alpha):
    wing, ctrls = prototype
    model = strut_model(wing, name, "closed", ctrls, alpha)
    assert model.dt == DT and model.is_siso
    oracle = _oracle(_coupled_return_ratio(wing.struts, ctrls, name, alpha))
    assert oracle[0].size >= 1 and oracle[2].size >= 1  # a gain and a phase crossover
    _assert_margins_equal(at.margins(ctrls[name], model), oracle)
    if name != "B":  # B's bay couples to no other strut; the others' loops move the margins
        free = at.margins(ctrls[name], strut_model(wing, name, "free", coupling=alpha))
        assert abs(free.phase_margin - oracle[1][0]) > 1e-4


def test_the_cli_writes_the_closed_model_and_its_margins_hold(prototype, specs, tmp_path):
    wing, ctrls = prototype
    out = tmp_path / "B_closed.yaml"
    r = ok("wing", "linearize", PROTOTYPE, "--at", "B", "--others", "closed", "--coupling", 2,
           *[a for n in "BLMNO" for a in ("-c", f"{n}={specs / f'{n}.yaml'}")], "-o", out)
    assert "discrete at dt = 0.001 s" in r.output and "B's controller on it" in r.output
    spec = yaml.safe_load(out.read_text())
    assert spec["domain"] == "discrete" and spec["dt"] == DT
    assert "under their sampled controllers" in spec["description"]
    assert len(spec["provenance"]["inputs"]) == 6
    model = at.load(out)
    _assert_margins_equal(at.margins(at.load(specs / "B.yaml"), model),
                          _oracle(_coupled_return_ratio(wing.struts, ctrls, "B", 2.0)))
    with pytest.raises(at.AtbmwError, match="sampled at dt = 0.001 s, the loop runs at 0.002 s"):
        at.margins(ctrls["B"], model, dt=2e-3)


@pytest.mark.parametrize("name, alpha", [("B", 1.0), ("O", 3.0)])
def test_locked_is_the_actuator_under_its_own_diagonal_stiffness(prototype, name, alpha):
    Kc, gains, acts = _hand_stiffness(PROTOTYPE)
    i = list(acts).index(name)
    a = acts[name]
    A, B, C = (np.array(a[k], float) for k in ("A", "B", "C"))
    A_ref = A - B * (alpha * Kc[i, i] / gains[name]) @ C
    m = strut_model(prototype[0], name, "locked", coupling=alpha)
    assert m.dt is None
    np.testing.assert_allclose(m.A, A_ref, rtol=1e-12, atol=1e-12 * np.abs(A_ref).max())
    np.testing.assert_allclose(m.B, B, rtol=1e-12)
    np.testing.assert_allclose(m.C, C, rtol=1e-12)
    w = np.logspace(-2, 3, 60)
    ref = ct.ss(A_ref, B, C, 0)(1j * w)
    np.testing.assert_allclose(m.frequency_response(w)[:, 0, 0], np.ravel(ref), rtol=1e-12)


@pytest.mark.parametrize("name, alpha", [("B", 1.0), ("M", 3.0)])
def test_free_is_the_channel_of_the_mimo_plant(prototype, name, alpha):
    wing = prototype[0]
    A, B, C = _hand_plant(PROTOTYPE, alpha)
    i = wing.struts.index(name)
    P = ct.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))[i, i]
    w = np.logspace(-2, 3, 60)
    m = strut_model(wing, name, "free", coupling=alpha)
    assert m.dt is None
    np.testing.assert_allclose(m.frequency_response(w)[:, 0, 0], np.ravel(P(1j * w)), rtol=1e-10)
    locked = strut_model(wing, name, "locked", coupling=alpha).frequency_response(w)[:, 0, 0]
    gap = np.max(np.abs(locked / np.ravel(P(1j * w)) - 1))
    Kc = _hand_stiffness(PROTOTYPE)[0]
    if np.abs(np.delete(Kc[i], i)).max() > 1e-9 * Kc[i, i]:  # coupled: the back-driven others show
        assert gap > 1e-3
    else:  # the leading-edge bay's B couples to no other strut: free is locked
        assert gap < 1e-12


@pytest.mark.parametrize("others", ["locked", "free", "closed"])
def test_zero_coupling_is_the_actuator_itself(prototype, others):
    wing, ctrls = prototype
    for name in ("B", "O"):
        act = yaml.safe_load(wing_actuator_path(name).read_text())
        P = ct.ss(act["A"], act["B"], act["C"], 0)
        w = np.logspace(-1, 3, 40)
        m = strut_model(wing, name, others, ctrls, 0.0)
        if others == "closed":
            P = ct.c2d(P, DT, "zoh")
            ref = np.ravel(P(np.exp(1j * w * DT)))
        else:
            ref = np.ravel(P(1j * w))
        np.testing.assert_allclose(m.frequency_response(w)[:, 0, 0], ref, rtol=1e-12)


def wing_actuator_path(name):
    spec = yaml.safe_load(PROTOTYPE.read_text())
    member = next(m for m in spec["members"] if m["name"] == name)
    return PROTOTYPE.parent / member["actuator"]


def _refused(tmp_path, *args):
    out = tmp_path / "model.yaml"
    r = invoke("wing", "linearize", PROTOTYPE, *args, "-o", out)
    assert r.exit_code == 1, r.output
    line = r.stderr.strip()
    assert line and "\n" not in line, line
    assert not out.exists()
    return line


def test_bad_input_is_one_line_and_nothing_is_written(specs, tmp_path):
    c = [a for n in "LMNO" for a in ("-c", f"{n}={specs / f'{n}.yaml'}")]
    assert "no active strut 'Q'" in _refused(tmp_path, "--at", "Q")
    line = _refused(tmp_path, "--at", "B", "--others", "closed", *c[:-2])
    assert "no controller for strut 'O'" in line and "L, M, N, O" in line
    assert "no active strut 'Q'" in _refused(tmp_path, "--at", "B", "--others", "closed", *c,
                                              "-c", f"Q={specs / 'B.yaml'}")
    pid = at.save(at.PidController(K_P=1.0, K_I=1.0, K_D=0.0, N=0.0, form="pi", dt=2e-3),
                  tmp_path / "pid.yaml")
    line = _refused(tmp_path, "--at", "B", "--others", "closed", *c[:-2], "-c", f"O={pid}")
    assert str(pid) in line and "dt = 0.002 s, the controller of L at 0.001 s" in line
    assert "--others closed only" in _refused(tmp_path, "--at", "B", *c)
    assert "locked, free, closed" in _refused(tmp_path, "--at", "B", "--others", "open")
