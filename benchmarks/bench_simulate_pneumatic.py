"""Pneumatic cylinder, 60 s: the compiled kernel against the code it replaced, same run.

The paper's Section IV case: the UIE-LQG designed on the linearization at half stroke runs
on the nonlinear cylinder under the paper's disturbance force F_d, RK4 with 4 sub-steps per
1 ms sample (``make paper``'s pneumatic case). The baseline is a verbatim copy of the
per-sample loop and the scalar RK4 of the cylinder as they were before the kernel (commit
77e90cc; kept here, not in the package). Prints both times, the ratio and the largest
deviation of the kernel's traces from the baseline's. Target: ratio >= 50.
"""

from __future__ import annotations

import math
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
from _common import ROOT, best_of  # noqa: E402

import atbmw_tool as at  # noqa: E402
from atbmw_tool.io.convert import load  # noqa: E402
from atbmw_tool.paper.simulation_tables import PAPER_FD, PNEUMATIC_SUBSTEPS  # noqa: E402
from atbmw_tool.simulation.engine import SimulationOptions, simulate  # noqa: E402
from atbmw_tool.simulation.expressions import parse_expression  # noqa: E402
from atbmw_tool.simulation.references import scenario  # noqa: E402


# ---------------------------------------------------------------- baseline (pre-kernel code)

def _derivatives_scalar(self, pos, vel, p_a, p_b, u, force):
    """:meth:`derivatives` for one state in plain floats: a single closed-loop run calls
    it 4 x substeps times per sample, where numpy's per-call overhead would dominate."""
    p = self.params
    A_a, A_b, A_r = self._A
    b, d = p.critical_pressure_ratio, p.root_band
    kf = self._k_flow
    norm = ((1 - b) ** 2 + d * d) ** 0.25 / math.sqrt(1 - b)

    def orifice(p1, p2, area):
        p_up = p1 if p1 > p2 else p2
        xr = (p1 - p2) / p_up
        r = 1.0 - abs(xr)
        if r <= b:
            phi = (xr > 0) - (xr < 0)
        else:
            root = norm * xr / (xr * xr + d * d) ** 0.25
            phi = root * math.sqrt(max(1 + r - 2 * b, 0.0)) / (1 - b)
        return area * kf * p_up * phi

    vmax = p.max_voltage
    sc = (vmax if u > vmax else -vmax if u < -vmax else u) / vmax
    A_max, l_s, l_e = p.valve_max_area, self._leak_supply, p.valve_leakage
    o_sp = 0.5 * (sc + math.sqrt(sc * sc + 4 * l_s * l_s))
    o_sn = 0.5 * (-sc + math.sqrt(sc * sc + 4 * l_s * l_s))
    o_ep = 0.5 * (sc + math.sqrt(sc * sc + 4 * l_e * l_e))
    o_en = 0.5 * (-sc + math.sqrt(sc * sc + 4 * l_e * l_e))
    P_s, P_atm = p.supply_pressure, p.atmospheric_pressure
    m_a = orifice(P_s, p_a, A_max * o_sp) - orifice(p_a, P_atm, A_max * o_en)
    m_b = orifice(P_s, p_b, A_max * o_sn) - orifice(p_b, P_atm, A_max * o_ep)
    V_a = p.dead_volume_a + A_a * pos
    V_b = p.dead_volume_b + A_b * (p.stroke - pos)
    acc = (p_a * A_a - p_b * A_b - P_atm * A_r - p.viscous_friction * vel - force) / p.mass
    k, RT = p.polytropic_index, p.gas_constant * p.temperature
    return (vel, acc, k / V_a * (RT * m_a - p_a * A_a * vel),
            k / V_b * (RT * m_b + p_b * A_b * vel))

def _step_scalar(self, x, u, force, dt, substeps):
    h = dt / substeps
    L = self.params.stroke
    f = lambda *a: _derivatives_scalar(self, *a)
    x0, x1, x2, x3 = (float(v) for v in x)
    u, force = float(u), float(force)
    for _ in range(substeps):
        a0, a1, a2, a3 = f(x0, x1, x2, x3, u, force)
        b0, b1, b2, b3 = f(x0 + 0.5 * h * a0, x1 + 0.5 * h * a1, x2 + 0.5 * h * a2,
                           x3 + 0.5 * h * a3, u, force)
        c0, c1, c2, c3 = f(x0 + 0.5 * h * b0, x1 + 0.5 * h * b1, x2 + 0.5 * h * b2,
                           x3 + 0.5 * h * b3, u, force)
        d0, d1, d2, d3 = f(x0 + h * c0, x1 + h * c1, x2 + h * c2, x3 + h * c3, u, force)
        x0 += h / 6 * (a0 + 2 * b0 + 2 * c0 + d0)
        x1 += h / 6 * (a1 + 2 * b1 + 2 * c1 + d1)
        x2 += h / 6 * (a2 + 2 * b2 + 2 * c2 + d2)
        x3 += h / 6 * (a3 + 2 * b3 + 2 * c3 + d3)
        if (x0 <= 0 and x1 < 0) or (x0 >= L and x1 > 0):
            x1 = 0.0
        x0 = 0.0 if x0 < 0 else (L if x0 > L else x0)
    out = np.array([x0, x1, x2, x3])
    if not np.all(np.isfinite(out)):
        raise RuntimeError("the pneumatic cylinder integration blew up (non-finite state)")
    return out


def _step(plant, x, u, force, dt, substeps):
    """The pre-kernel ``PneumaticCylinder.step`` for one state: checks, then the scalar RK4."""
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt}")
    if int(substeps) != substeps or substeps < 1:
        raise ValueError(f"substeps must be a positive integer, got {substeps}")
    x, (u, force) = plant._batch(x, u, force)
    return _step_scalar(plant, x, u, force, dt, int(substeps))


def baseline_run(controller, plant, r, d, dt, substeps):
    """The pre-kernel engine's per-sample loop (``_run_loop``), nonlinear-plant branch."""
    k = controller.as_lti(dt)
    Ak, Ck = k.A, k.C
    Bkr, Bky = k.B[:, 0].copy(), k.B[:, 1].copy()
    Dkr, Dky = k.D[:, 0].copy(), k.D[:, 1].copy()
    lo, hi = -np.inf, np.inf
    x = plant.initial_state()
    N = r.size
    xi = np.zeros(Ak.shape[0])
    out = np.empty((N, Ck.shape[0]))
    ys = np.empty(N)
    us = np.empty(N)
    xp = np.empty((N, x.size))
    nom = controller.nominal_model
    u_c0, y_c0 = nom.u0, nom.y0
    r = r - y_c0
    for i in range(N):
        y = float(plant.output(x))
        ym = y
        o = Ck @ xi + Dkr * r[i] + Dky * (ym - y_c0)
        u = o[0] + u_c0
        us_ = min(max(u, lo), hi)
        ys[i], out[i], us[i], xp[i] = y, o, us_, x
        xi = Ak @ xi + Bkr * r[i] + Bky * (ym - y_c0)
        x = _step(plant, x, us_, d[i], dt, substeps)
        if (i + 1) % 1000 == 0 or i == N - 1:
            if not (np.all(np.isfinite(x)) and np.all(np.isfinite(xi))):
                raise RuntimeError("baseline blew up")
    return ys, us, xp


def main() -> int:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the design's near-uncontrollability warning
        cyl = load(ROOT / "configs" / "pneumatic_cylinder.yaml", expect=("pneumatic_cylinder",))
        lin = cyl.linearize(cyl.initial_state())
        uie = at.design_uie_lqg(lin, load(ROOT / "configs" / "pneumatic_design.yaml",
                                          expect=("design_config",)))
    t, r = scenario("high-lift-pneumatic")
    fd = parse_expression(PAPER_FD)
    run = lambda: simulate(uie, cyl, t, r, disturbance=fd, options=SimulationOptions(substeps=PNEUMATIC_SUBSTEPS))  # noqa: E731
    ours = best_of(run, repeat=5)
    res = run()
    d = fd.evaluate(res.t)
    t0 = time.perf_counter()
    y, u, xp = baseline_run(uie, cyl, res.r, d, 1e-3, PNEUMATIC_SUBSTEPS)
    theirs = time.perf_counter() - t0
    dev_y = np.abs(res.y - y).max() / np.abs(y).max()
    dev_u = np.abs(res.u - u).max() / np.abs(u).max()
    dev_x = (np.abs(res.plant_states - xp).max(axis=0) / np.abs(xp).max(axis=0)).max()
    ratio = theirs / ours
    print(f"pneumatic cylinder, {t.size} samples (60 s at 1 kHz), RK4 x {PNEUMATIC_SUBSTEPS}")
    print(f"kernel: {ours:.4f} s ({ours / t.size * 1e9:.0f} ns/sample)   pre-kernel loop: "
          f"{theirs:.2f} s   ratio {ratio:.0f}x")
    print(f"max relative deviation: y {dev_y:.2e}, u {dev_u:.2e}, plant states {dev_x:.2e}")
    ok = ratio >= 50 and max(dev_y, dev_u, dev_x) <= 1e-9
    print("target: ratio >= 50x, deviation <= 1e-9 ->", "met" if ok else "NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
