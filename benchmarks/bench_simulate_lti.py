"""LTI path: atbmw's simulate against python-control's forced_response, same closed loop.

The loop is the UIE-LQG of Table II (actuator B, designed on Category I) on its Category II
plant, sampled at 1 kHz. Both tools simulate the same discrete closed loop (controller and
ZOH plant); the exact reference is the plain sample recursion z[k+1] = A z[k] + B w[k].
Prints the times, their ratio, and the maximum relative deviation of each from the reference.
Target: ratio >= 100, deviation <= 1e-9.
"""

from __future__ import annotations

import sys

import control
import numpy as np

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
from _common import PAPER, best_of  # noqa: E402

import atbmw_tool as at  # noqa: E402
from atbmw_tool.models import zoh  # noqa: E402
from atbmw_tool.simulation.engine import closed_loop_discrete, simulate  # noqa: E402
from atbmw_tool.simulation.references import high_lift  # noqa: E402


def exact_recursion(A, B, C, D, W):
    z = np.zeros(A.shape[0])
    out = np.empty((W.shape[0], C.shape[0]))
    for k in range(W.shape[0]):
        out[k] = C @ z + D @ W[k]
        z = A @ z + B @ W[k]
    return out


def main() -> int:
    ctrl = at.design_uie_lqg(at.load(PAPER / "models" / "B_catI.yaml"),
                             at.load(PAPER / "configs" / "table_II_B.yaml"))
    plant = at.load(PAPER / "models" / "B_catII.yaml")
    dt = 1e-3
    Ad, Bd = zoh(plant.A, plant.B, dt)
    cl = closed_loop_discrete(ctrl.as_lti(dt), Ad, Bd, plant.C)
    sys_d = control.ss(cl.A, cl.B[:, :1], cl.C[:1], cl.D[:1, :1], dt)  # r -> y
    ok = True
    print(f"{'duration':>9} {'samples':>8} {'atbmw [s]':>10} {'forced_response [s]':>20} "
          f"{'ratio':>7} {'dev atbmw':>10} {'dev control':>12}")
    for duration in (60.0, 600.0):
        n = int(round(duration / dt)) + 1
        t = np.arange(n) * dt
        r = high_lift(t % 60.0, "B")
        ours = best_of(lambda: simulate(ctrl, plant, t, r, dt=dt), repeat=5)
        theirs = best_of(lambda: control.forced_response(sys_d, T=t, U=r), repeat=2)
        y_ours = simulate(ctrl, plant, t, r, dt=dt).y
        y_ctrl = np.asarray(control.forced_response(sys_d, T=t, U=r).outputs).ravel()
        W = np.column_stack([r, np.zeros(n), np.zeros(n)])
        y_ref = exact_recursion(cl.A, cl.B, cl.C[:1], cl.D[:1], W)[:, 0]
        scale = np.abs(y_ref).max()
        dev_ours = np.abs(y_ours - y_ref).max() / scale
        dev_ctrl = np.abs(y_ctrl - y_ref).max() / scale
        ratio = theirs / ours
        print(f"{duration:>8.0f}s {n:>8d} {ours:>10.4f} {theirs:>20.4f} {ratio:>6.0f}x "
              f"{dev_ours:>10.2e} {dev_ctrl:>12.2e}")
        ok &= ratio >= 100 and dev_ours <= 1e-9
    print("target: ratio >= 100x and deviation <= 1e-9 ->", "met" if ok else "NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
