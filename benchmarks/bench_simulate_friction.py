"""Friction plant, 60 s at 1 kHz: cost per sample against the linear plant, same run.

The UIE-LQG designed on the lead-screw actuator ``40 / (s (0.02 s + 1))`` mm/V tracks a
5 mm step then a ±5 mm triangle at 0.5 Hz, once on the linear plant (the compiled kernel's
linear path, exact ZOH) and once with 0.25 V of Coulomb friction smoothed over
``v_s = 0.5`` mm/s (the kernel's FRICTION plant, RK4 with the sub-steps of the stability
rule: 4 per sample here), and with ``v_s = 5`` mm/s (1 sub-step: the cost of the friction
branch itself). Prints the costs per sample, v_s, the sub-steps and the ratios.
Target: ratio <= 10 at v_s = 0.5 mm/s.
"""

from __future__ import annotations

import os
import sys
import warnings

import numpy as np

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
from _common import best_of, load_average  # noqa: E402

import atbmw_tool as at  # noqa: E402
from atbmw_tool.friction import Friction  # noqa: E402
from atbmw_tool.simulation.engine import simulate  # noqa: E402
from atbmw_tool.workflows.friction_compare import reversal_reference  # noqa: E402

V_S = (0.5, 5.0)


def main() -> int:
    lin = at.StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [2000]], C=[[1, 0]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctrl = at.design_to_targets(lin, at.DesignTargets(bandwidth=20.0), kind="uie-lqg").controller
    t = np.arange(0.0, 60.0, 1e-3)
    r = reversal_reference(t)
    plants = {"linear": lin}
    plants.update({v: lin.replace(friction=Friction(coulomb=0.25, smoothing=v)) for v in V_S})
    runs = {name: (lambda p=p: simulate(ctrl, p, t, r)) for name, p in plants.items()}
    for fn in runs.values():
        fn()  # compile and warm
    cost = {name: best_of(fn, repeat=7) for name, fn in runs.items()}
    print(f"{t.size} samples (60 s at 1 kHz); load average {load_average()} on {os.cpu_count()} cores")
    print(f"linear plant ({runs['linear']().info.get('path')}): {cost['linear'] / t.size * 1e9:.0f} ns/sample")
    ratios = {}
    for v in V_S:
        info = runs[v]().info
        ratios[v] = cost[v] / cost["linear"]
        print(f"friction plant (v_s = {v:g} mm/s, {info.get('friction_substeps')} RK4 sub-steps per "
              f"sample): {cost[v] / t.size * 1e9:.0f} ns/sample, ratio {ratios[v]:.2f}x")
    ok = ratios[V_S[0]] <= 10.0
    print(f"target <= 10x at v_s = {V_S[0]:g} mm/s ->", "met" if ok else "NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
