"""Design by targets on a realistic set of 24 actuators (tests/realistic_actuators.py).

For every case, feasibility is proven without atbmw's search: a PIDF found by scipy's
differential evolution -- or, where no PIDF exists (one case: an unstable pole under a
lightly damped resonance), an integral-action LQG from python-control's ``lqr``/``lqe``
whose three weights scipy searches -- judged by python-control on the sampled loop
(``c2d(P, dt, 'zoh')``) on the nominal model and the true plant, meets every target (PM
45 deg, GM 6 dB two-sided, Ms 2, delay margin 2 dt, bandwidth +-10 %) and the implicit
guards (controller poles within 0.5/dt, crossover below 6x the bandwidth, sampled loop
stable). Then ``atbmw design`` by
targets (``--kind uie-lqg`` and ``--kind pid``) must meet at least 22 of the 24, every design
it writes must hold when judged the same way (to 0.1 deg and 0.1 dB: no false acceptance),
and ``check`` with the same limits must pass it on both plants (design and check agree).

With measurement noise of 0.1 % of each actuator's output range and at most 5 % of its
input range of ``u`` rms (:func:`~tests.realistic_actuators.noise_targets`, its assumed
ranges), every kind must write at least 20 of the 24, and every written design must also
meet the noise bound under python-control (:func:`~tests.sampled_oracle.noise_to_u_rms`).

The whole set is slow (``make test-realistic``, run by ``.ci/run``); three cases, one per
family, run in ``make test``.
"""

from __future__ import annotations

import functools
import math

import control as ct
import numpy as np
import pytest

from atbmw_tool.analysis.loop_check import CheckGates, check_loop
from atbmw_tool.tuning.targets import DesignTargets, design_to_targets

from .realistic_actuators import DT, noise_targets, realistic_set
from .sampled_oracle import (controller_ru, controller_yu, feasible_lqg, feasible_pidf, judge,
                             noise_to_u_rms, pidf_d)

CASES = realistic_set()
PM, GM, MS = 45.0, 6.0, 2.0
TOL_DEG, TOL_DB = 0.1, 0.1
QUICK = [0, 3, 9]   # integrating, stable, unstable


def targets(case, noise: bool = False) -> DesignTargets:
    return DesignTargets(bandwidth=case.bandwidth, phase_margin=PM, gain_margin=GM,
                         **(noise_targets(case) if noise else {}))


def noise_failures(ctrl, case) -> list[str]:
    """Where python-control finds the noise-to-u rms above the case's bound."""
    nt = noise_targets(case)
    out = []
    for name, plant in (("nominal", case.nominal), ("true", case.true)):
        rms = noise_to_u_rms(ctrl, plant, DT, nt["noise_std"])
        if rms > nt["u_noise_rms"] * (1 + 1e-6):
            out.append(f"{name}: noise-to-u rms {rms:.4g} > {nt['u_noise_rms']:g}")
    return out


def independent_failures(Cyu, K, case, controller_pole: float) -> list[str]:
    """What fails when python-control judges a discrete controller on both plants."""
    out = []
    if controller_pole * DT > 0.5 * (1 + 1e-9):
        out.append(f"controller pole {controller_pole:.4g} rad/s above 0.5/dt")
    for name, plant in (("nominal", case.nominal), ("true", case.true)):
        j = judge(Cyu, K, plant, DT)
        if not j["stable"]:
            out.append(f"{name}: sampled loop unstable (radius {j['radius']:.6g})")
            continue
        if j["PM"] < PM - TOL_DEG:
            out.append(f"{name}: PM {j['PM']:.3f}")
        if j["GM"] < GM - TOL_DB:
            out.append(f"{name}: GM {j['GM']:.3f} dB")
        if 20 * math.log10(j["Ms"] / MS) > TOL_DB:
            out.append(f"{name}: Ms {j['Ms']:.4f}")
        if j["DM"] < 2 * DT * (1 - 1e-3):
            out.append(f"{name}: delay margin {j['DM']:.4g} s")
        if j["crossover"] > 6 * case.bandwidth * (1 + 1e-3):
            out.append(f"{name}: crossover {j['crossover']:.4g} rad/s")
        if name == "nominal" and abs(j["bandwidth"] / case.bandwidth - 1) > 0.1 + 1e-3:
            out.append(f"nominal: bandwidth {j['bandwidth']:.4g} (target {case.bandwidth:.4g})")
    return out


@functools.cache
def proof(i: int):
    """``(Cyu, K, controller pole, what)`` of a controller that meets every target on both
    plants, found without atbmw (a PIDF, else an LQG), or ``(None, slack)``."""
    c = CASES[i]
    gains, slack = feasible_pidf(c.nominal, c.true, c.bandwidth, DT, seed=i)
    if gains is not None:
        return pidf_d(*gains, DT), controller_ru(_Pid(*gains), DT), gains[3], "PIDF"
    k, slack = feasible_lqg(c.nominal, c.true, c.bandwidth, DT, seed=i)
    if k is None:
        return None, slack
    kd = ct.c2d(k, DT, "zoh")
    Cyu = -ct.ss(kd.A, kd.B[:, 1:2], kd.C, kd.D[:, 1:2], DT)
    return Cyu, kd, float(np.abs(np.linalg.eigvals(k.A)).max()), "LQG"


def _assert_feasible(i):
    found = proof(i)
    c = CASES[i]
    assert found[0] is not None, f"{c.name}: no controller found (best slack {found[1]:.3f})"
    Cyu, K, pole, _ = found
    fails = independent_failures(Cyu, K, c, pole)
    assert not fails, f"{c.name}: {fails}"


class _Pid:
    kind = "pid"

    def __init__(self, KP, KI, KD, N):
        self.K_P, self.K_I, self.K_D, self.N = KP, KI, KD, N


def _controller_pole(ctrl) -> float:
    A = ctrl.as_lti().A
    return float(np.abs(np.linalg.eigvals(A)).max()) if A.size else 0.0


def _design_and_verify(kind: str, indices, noise: bool = False) -> dict:
    met, refused, false_accept, disagree = [], {}, {}, {}
    gates = CheckGates(min_phase_margin=PM, min_gain_margin=GM, max_sensitivity=MS)
    for i in indices:
        c = CASES[i]
        res = design_to_targets(c.nominal, targets(c, noise), kind=kind,
                                robust_to={"true": c.true})
        if not res.success:
            refused[c.name] = res.binding
            continue
        ctrl = res.controller
        assert ctrl.dt == DT
        expected = {"pid": "pid", "lqg": "lqg"}.get(kind, "uie_lqg")
        assert ctrl.kind in (expected, "lqg"), ctrl.kind
        fails = independent_failures(controller_yu(ctrl, DT), controller_ru(ctrl, DT), c,
                                     _controller_pole(ctrl))
        fails += noise_failures(ctrl, c) if noise else []
        if fails:
            false_accept[c.name] = fails
        for plant in (c.nominal, c.true):
            chk = check_loop(ctrl, plant, gates=gates)
            if not (chk.stable and all(g.passed for g in chk.gates)):
                disagree.setdefault(c.name, []).extend(g.line for g in chk.gates if not g.passed)
        met.append((c.name, ctrl.kind))
    return {"met": met, "refused": refused, "false": false_accept, "disagree": disagree}


# ----------------------------------------------------------------- make test: three cases

@pytest.mark.parametrize("i", QUICK)
def test_feasibility_is_proven_independently(i):
    _assert_feasible(i)


@pytest.mark.parametrize("kind", ["uie-lqg", "pid"])
def test_three_realistic_cases_met_and_verified(kind):
    r = _design_and_verify(kind, QUICK)
    assert not r["false"] and not r["disagree"], r
    assert len(r["met"]) == len(QUICK), r


def test_three_realistic_cases_with_a_noise_bound():
    r = _design_and_verify("uie-lqg", QUICK, noise=True)
    assert not r["false"] and not r["disagree"], r
    assert len(r["met"]) == len(QUICK), r


# ----------------------------------------------------------------- the whole set (slow)

@pytest.mark.slow
@pytest.mark.parametrize("i", [i for i in range(len(CASES)) if i not in QUICK])
def test_feasibility_is_proven_independently_whole_set(i):
    _assert_feasible(i)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["uie-lqg", "pid"])
def test_whole_realistic_set_met_verified_and_checked(kind):
    r = _design_and_verify(kind, range(len(CASES)))
    print(f"\n{kind}: met {len(r['met'])}/24 {r['met']}; refused {r['refused']}")
    assert not r["false"], f"false acceptances: {r['false']}"
    assert not r["disagree"], f"check disagrees with design: {r['disagree']}"
    assert len(r["met"]) >= 22, r
    if kind == "uie-lqg":  # honest kinds: a UIE that does nothing is written as an LQG
        assert sum(k == "uie_lqg" for _, k in r["met"]) >= 22, r["met"]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["uie-lqg", "lqg", "pid"])
def test_whole_realistic_set_with_a_noise_bound(kind):
    r = _design_and_verify(kind, range(len(CASES)), noise=True)
    print(f"\n{kind} with a noise bound: met {len(r['met'])}/24; refused {r['refused']}")
    assert not r["false"], f"false acceptances: {r['false']}"
    assert not r["disagree"], f"check disagrees with design: {r['disagree']}"
    assert len(r["met"]) >= 20, r
