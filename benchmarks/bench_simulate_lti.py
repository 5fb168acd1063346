"""LTI path: the whole ``simulate()`` call against python-control's ``forced_response`` and
against a bare compiled recursion of the same closed loop.

The loop is the UIE-LQG of Table II (actuator B, designed on Category I) on its Category II
plant, sampled at 1 kHz, tracking the high-lift trajectory (repeated for 600 s). Every timing
is of a whole call, what a user pays:

* ``simulate(ctrl, plant, t, r)``: input checks, discretization, the stability check, the
  compiled kernel and every log channel (y, y_meas, u, u_c, d_e_hat, x_hat, plant states);
* ``control.forced_response`` of the same discrete closed loop (inputs r, d, n; every
  output, and the states);
* the recursion ``z[k+1] = A z[k] + B w[k]``, ``out[k] = C z[k] + D w[k]`` of that 6-state
  loop compiled with numba, writing the same channels into arrays allocated in the call:
  the physical limit's proxy.

The three run interleaved, round after round, so that a change of load hits them alike;
each figure is the best round. Wall time is what the targets judge; the CPU time of the
same calls is printed beside it, because a call of seconds cannot dodge the other jobs on a
busy machine while a call of milliseconds often can (which inflates a wall-time ratio of the
two under load).

Targets: forced_response / simulate >= 100x at 60 s and 600 s; simulate / recursion <= 2x
at 600 s; deviation from the exact recursion <= 1e-9 of max |y| (the compiled recursion
within 1e-12 of simulate).

Run: ``python benchmarks/bench_simulate_lti.py [--rounds 3]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import control
import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import PAPER, load_average  # noqa: E402

import atbmw_tool as at  # noqa: E402
from atbmw_tool.lti.discretize import zoh
from atbmw_tool.simulation.engine import SimulationOptions, closed_loop_discrete, simulate  # noqa: E402
from atbmw_tool.simulation.references import high_lift  # noqa: E402

RATIO_TARGET = 100.0
RECURSION_TARGET = 2.0
DEVIATION_TARGET = 1e-9


@njit(cache=True)
def _recursion_into(A, B, C, D, r, logged, outs, states):
    n = A.shape[0]
    z = np.zeros(n)
    nxt = np.zeros(n)
    for k in range(r.size):
        rk = r[k]
        for m in range(C.shape[0]):
            acc = 0.0
            for j in range(n):
                acc += C[m, j] * z[j]
            outs[k, m] = acc + D[m, 0] * rk
        for m in range(logged.size):
            states[k, m] = z[logged[m]]
        for m in range(n):
            acc = 0.0
            for j in range(n):
                acc += A[m, j] * z[j]
            nxt[m] = acc + B[m, 0] * rk
        for m in range(n):
            z[m] = nxt[m]


def compiled_recursion(A, B, C, D, r, logged):
    """The closed loop driven by r alone (d = n = 0): outputs (N, p) and logged states."""
    outs = np.empty((r.size, C.shape[0]))
    states = np.empty((r.size, logged.size))
    _recursion_into(A, B, C, D, r, logged, outs, states)
    return outs, states


def exact_recursion(A, B, C, D, W):
    """The same recursion in numpy, one sample at a time (the reference for deviations)."""
    z = np.zeros(A.shape[0])
    out = np.empty((W.shape[0], C.shape[0]))
    for k in range(W.shape[0]):
        out[k] = C @ z + D @ W[k]
        z = A @ z + B @ W[k]
    return out


def timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w0, time.process_time() - c0, out


def the_loop():
    ctrl = at.design_uie_lqg(at.load(PAPER / "models" / "B_catI.yaml"),
                             at.load(PAPER / "configs" / "table_II_B.yaml"))
    plant = at.load(PAPER / "models" / "B_catII.yaml")
    dt = 1e-3
    Ad, Bd = zoh(plant.A, plant.B, dt)
    cl = closed_loop_discrete(ctrl.as_lti(dt), Ad, Bd, plant.C)
    # The states simulate logs: the plant's, then the observer's x_hat (not x_w, x_f).
    n_p = plant.n_states
    logged = np.array(list(range(n_p)) + [n_p + i for i, s in enumerate(cl.state_names[n_p:])
                                          if s.startswith("x_hat")], dtype=np.int64)
    return ctrl, plant, dt, cl, logged


def measure(duration, rounds, ctrl, plant, dt, cl, logged):
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    r = high_lift(t % 60.0, "B")
    W = np.column_stack([r, np.zeros(n), np.zeros(n)])
    sys_d = control.ss(cl.A, cl.B, cl.C, cl.D, dt)
    A, B, C, D = (np.ascontiguousarray(m) for m in (cl.A, cl.B, cl.C, cl.D))
    calls = {"simulate": lambda: simulate(ctrl, plant, t, r, options=SimulationOptions(dt=dt)),
             "recursion": lambda: compiled_recursion(A, B, C, D, r, logged),
             "forced_response": lambda: control.forced_response(sys_d, T=t, U=W.T, return_x=True)}
    calls["simulate"](), calls["recursion"]()  # warm: the JIT caches, first touch of the inputs
    best = {k: [np.inf, np.inf] for k in calls}
    outputs = {}
    for _ in range(rounds):
        for k, fn in calls.items():
            wall, cpu, outputs[k] = timed(fn)
            best[k][0], best[k][1] = min(best[k][0], wall), min(best[k][1], cpu)
    sim, (rec_out, rec_states) = outputs["simulate"], outputs["recursion"]
    y_ref = exact_recursion(cl.A, cl.B, cl.C[:1], cl.D[:1], W)[:, 0]
    scale = np.abs(y_ref).max()
    y_ctrl = np.asarray(outputs["forced_response"].outputs)[0]
    channels = np.column_stack([sim.y, sim.y_meas, sim.u, sim.u_c, sim.d_e_hat])
    dev = {"simulate": np.abs(sim.y - y_ref).max() / scale,
           "forced_response": np.abs(y_ctrl - y_ref).max() / scale,
           "recursion vs simulate": max(
               np.abs(rec_out - channels).max() / np.abs(channels).max(),
               np.abs(rec_states - np.column_stack([sim.plant_states, sim.x_hat])).max()
               / np.abs(rec_states).max())}
    return n, best, dev


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    loop = the_loop()
    print(f"load average {load_average()}; best of {args.rounds} interleaved rounds; wall (cpu)")
    print(f"{'duration':>8} {'samples':>8} {'simulate [ms]':>16} {'recursion [ms]':>16} "
          f"{'forced_response [s]':>21} {'fr/sim':>14} {'sim/rec':>12}")
    ok = True
    for duration in (60.0, 600.0):
        n, best, dev = measure(duration, args.rounds, *loop)
        (sw, sc), (rw, rc), (fw, fc) = best["simulate"], best["recursion"], best["forced_response"]
        print(f"{duration:>7.0f}s {n:>8d} {sw * 1e3:>7.2f} ({sc * 1e3:>6.2f}) "
              f"{rw * 1e3:>7.2f} ({rc * 1e3:>6.2f}) {fw:>10.3f} ({fc:>7.3f}) "
              f"{fw / sw:>5.0f}x ({fc / sc:>4.0f}x) {sw / rw:>5.2f}x ({sc / rc:>4.2f}x)")
        print(f"{'':>17} deviation from the exact recursion: simulate {dev['simulate']:.2e}, "
              f"forced_response {dev['forced_response']:.2e}; compiled recursion vs simulate "
              f"{dev['recursion vs simulate']:.2e}")
        ok &= fw / sw >= RATIO_TARGET and dev["simulate"] <= DEVIATION_TARGET
        ok &= dev["recursion vs simulate"] <= 1e-12
        if duration == 600.0:
            ok &= sw / rw <= RECURSION_TARGET
    print(f"targets: forced_response/simulate >= {RATIO_TARGET:g}x, simulate/recursion <= "
          f"{RECURSION_TARGET:g}x at 600 s, deviation <= {DEVIATION_TARGET:g} ->",
          "met" if ok else "NOT met")
    print(f"load average {load_average()}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
