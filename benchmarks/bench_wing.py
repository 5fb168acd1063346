"""The wing: coupled runs against single-actuator runs, the 24-strut kernel, the coupling sweep.

1. **The prototype** (5 struts, Table II UIE-LQGs, high-lift, 60 s at 1 kHz): ``at.wing_simulate``
   against its baseline, the five single-actuator ``at.simulate`` runs of the same controllers
   on their own models, measured in the same run. Goal: at most 2x (median of 5).
2. **The 24-strut wing** (configs/wing/advanced-24.yaml, default UIE-LQGs, 60 s at 1 kHz,
   every strut stepping): the compiled kernel alone, with a warm cache, median of 5; the
   set-up (designs, plant, discretization, the loop's stability) is printed apart, and so is
   the same wing with masses at every free node (the figure, no goal). Goal: kernel <= 1 s.
3. **The coupling sweep**: ``wing sweep`` of the prototype, 1,000 stiffness draws at +-10 %,
   10 s of steps, one controller set, alpha in {0, 1}, without the bound, on 2 local Dask
   workers; the baseline is the same draws in this process, serially, measured in the same
   run. Goal: at most 60 s. The full study's cost (9 alphas, three sets and the bound) is
   printed per draw.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import PAPER, ROOT  # noqa: E402

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # a spinning BLAS thread doubles CPU time

import atbmw_tool as at  # noqa: E402
from atbmw_tool.simulation.references import high_lift  # noqa: E402

PROTOTYPE = ROOT / "configs" / "wing" / "prototype.yaml"
ADVANCED = ROOT / "configs" / "wing" / "advanced-24.yaml"


def _median(fn, n=5):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def prototype() -> bool:
    wing = at.load(PROTOTYPE)
    ctrls = {n: at.design_uie_lqg(wing.actuators[n], at.load(PAPER / "configs" / f"table_II_{n}.yaml"))
             for n in wing.struts}
    t = np.arange(60001) * 1e-3
    refs = {n: high_lift(t, n) for n in wing.struts}
    coupled = lambda: at.wing_simulate(wing, ctrls, refs, t=t)  # noqa: E731
    singles = lambda: [at.simulate(ctrls[n], wing.actuators[n], t, refs[n], u_limits=(-12, 12))  # noqa: E731
                       for n in wing.struts]
    coupled(), singles()
    wing_s, wing_all = _median(coupled)
    single_s, single_all = _median(singles)
    ratio = wing_s / single_s
    print(f"prototype, 5 struts, 60 s at 1 kHz: wing_simulate {wing_s:.3f} s (median of 5: "
          f"{', '.join(f'{x:.3f}' for x in wing_all)}), five at.simulate {single_s:.3f} s "
          f"-> ratio {ratio:.2f}x (goal <= 2x)")
    return ratio <= 2.0


def advanced(masses: bool) -> tuple[bool, float]:
    from atbmw_tool.simulation.mimo import prepare_loop, run_loop
    from atbmw_tool.lti.discretize import zoh
    from atbmw_tool.simulation.kernel_inputs import BLEW_UP
    from atbmw_tool.simulation.mimo import CHECK_EVERY
    from atbmw_tool.simulation.mimo_kernel import MimoLogs, MimoPlant, mimo_closed_loop

    t0 = time.perf_counter()
    wing = at.load(ADVANCED)
    if masses:
        from dataclasses import replace

        free = [n for n in wing.truss.nodes if n not in wing.truss.fixed]
        wing = replace(wing, masses={n: 0.05 for n in free}, damping=0.02)
    ctrls = [at.design_uie_lqg(wing.actuators[n]) for n in wing.struts]
    plant = wing.plant(1.0)
    n = len(wing.struts)
    t = np.arange(60001) * 1e-3
    R = np.column_stack([np.where(t >= 1 + 0.1 * j, 1.0 + 0.05 * j, 0.0) for j in range(n)])
    loop = prepare_loop(ctrls, n, u_limits=wing.limits(), dt=1e-3)
    run_loop(loop, plant, t[:10], R[:10])  # compiles or loads the kernel; checks stability
    Ad, Bd = zoh(np.asarray(plant.A), np.asarray(plant.B), 1e-3)
    setup = time.perf_counter() - t0
    mplant = MimoPlant(np.ascontiguousarray(Ad), np.ascontiguousarray(Bd),
                       np.ascontiguousarray(np.asarray(plant.C)[:n]), np.zeros(Ad.shape[0]))
    N = t.size
    logs = MimoLogs(*(np.empty((N, n)) for _ in range(5)), np.empty((0, Ad.shape[0])))
    status = np.zeros(2, dtype=np.int64)
    zeros = np.zeros((N, n))
    kernel = lambda: mimo_closed_loop(loop.blocks, mplant, R, zeros, zeros, logs,  # noqa: E731
                                      CHECK_EVERY, status)
    kernel()
    k_s, k_all = _median(kernel)
    assert status[0] != BLEW_UP
    full = run_loop(loop, plant, t, R)
    assert np.array_equal(full.y, logs.y)  # the timed kernel is the run's
    what = "with masses at every free node" if masses else "without masses"
    print(f"advanced-24 {what}: {Ad.shape[0]} plant states, {n} controllers; set-up "
          f"{setup:.2f} s; kernel over 60 s at 1 kHz {k_s:.3f} s (median of 5: "
          f"{', '.join(f'{x:.3f}' for x in k_all)})" + ("" if masses else " (goal <= 1 s)"))
    return k_s <= 1.0, k_s


def sweep() -> bool:
    from atbmw_tool.workflows.wing_sweep import WingSweepOptions, wing_sweep_file

    tmp = Path(tempfile.mkdtemp())
    for n in "BLMNO":
        ctrl = at.design_uie_lqg(at.load(PAPER / "models" / f"{n}_catI.yaml"),
                                 at.load(PAPER / "configs" / f"table_II_{n}.yaml"))
        at.save(ctrl, tmp / f"{n}.yaml")
    refs = {n: "step:2:0.5" for n in "BLMNO"}
    opts = dict(alpha_max=1.0, alphas=2, percent=10.0, duration=10.0, bound=False, seed=1)
    t0 = time.perf_counter()
    wing_sweep_file(PROTOTYPE, {"II": str(tmp)}, refs, tmp / "s",
                    WingSweepOptions(draws=999, workers=2, **opts))
    dask_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    wing_sweep_file(PROTOTYPE, {"II": str(tmp)}, refs, tmp / "s1",
                    WingSweepOptions(draws=99, workers=1, **opts))
    serial_100 = time.perf_counter() - t0
    t0 = time.perf_counter()
    wing_sweep_file(PROTOTYPE, {"II": str(tmp)}, refs, tmp / "full",
                    WingSweepOptions(alpha_max=4.0, alphas=9, percent=10.0, duration=10.0,
                                     draws=9, workers=2, seed=1, bound=True))
    full_s = time.perf_counter() - t0
    print(f"wing sweep, prototype, 1000 draws x 2 alphas x 1 set, 10 s: {dask_s:.1f} s on 2 "
          f"workers (goal <= 60 s); 100 draws on 1 worker {serial_100:.1f} s "
          f"-> {10 * serial_100 / dask_s:.2f}x from the second worker")
    print(f"the full study (9 alphas, 1 set + the MIMO bound, 10 draws, 2 workers): "
          f"{full_s:.1f} s, {full_s / 10:.2f} s per draw")
    return dask_s <= 60.0


def main() -> int:
    ok = prototype()
    ok24, _ = advanced(masses=False)
    advanced(masses=True)
    oks = sweep()
    good = ok and ok24 and oks
    print("targets:", "met" if good else "NOT met")
    return 0 if good else 1


if __name__ == "__main__":
    raise SystemExit(main())
