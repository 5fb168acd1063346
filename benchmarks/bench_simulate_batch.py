"""Batch: 1000 perturbed plants, 60 s at 1 kHz, saturation on -- time, peak memory, ratio.

One Table II UIE-LQG (actuator B) runs on 1000 Category II plants whose A and B entries are
perturbed by +-20 % (uniform, seeded), with |u| <= 10 V. The baseline, measured in the same
run, is a copy of the numpy loop that ``simulate_batch`` used before the compiled kernel
(time-major, vectorized over the plants; commit 77e90cc), kept here and not in the package.
The numba thread count is printed (NUMBA_NUM_THREADS sets it; default: the cores).
Targets: at most 1.5 s on 2 cores and at most 1 GB peak memory (resident set, read from
the kernel after the batch, before the baseline runs).
"""

from __future__ import annotations

import resource
import sys
import time

import numpy as np

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
from _common import PAPER  # noqa: E402

import atbmw_tool as at  # noqa: E402
from atbmw_tool.lti.discretize import zoh
from atbmw_tool.simulation.engine import SimulationOptions, simulate, simulate_batch  # noqa: E402
from atbmw_tool.simulation.references import scenario  # noqa: E402


def perturbed(base, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        A = base.A.copy()
        B = base.B.copy()
        A[1] *= rng.uniform(0.8, 1.2, 2)
        B *= rng.uniform(0.8, 1.2, B.shape)
        out.append(base.replace(A=A, B=B))
    return out


def baseline_batch(controller, plants, r, u_limits, dt=1e-3):
    """The pre-kernel vectorized loop (no noise, no quantization): RMS error per plant."""
    k = controller.as_lti(dt)
    b, n_p = len(plants), plants[0].n_states
    AdT, Bd, Cp = np.empty((b, n_p, n_p)), np.empty((b, n_p)), np.empty((b, n_p))
    for j, p in enumerate(plants):
        A_, B_ = zoh(p.A, p.B, dt)
        AdT[j], Bd[j], Cp[j] = A_.T, B_[:, 0], p.C[0]
    AkT, Ck0 = k.A.T, k.C[0]
    Bkr, Bky = k.B[:, 0], k.B[:, 1]
    Dkr0, Dky0 = k.D[0, 0], k.D[0, 1]
    lo, hi = u_limits
    x, xi, sse = np.zeros((b, n_p)), np.zeros((b, k.A.shape[0])), np.zeros(b)
    for i in range(r.size):
        y = np.einsum("bj,bj->b", Cp, x)
        u = xi @ Ck0 + Dkr0 * r[i] + Dky0 * y
        us = np.clip(u, lo, hi)
        e = y - r[i]
        sse += e * e
        xi = xi @ AkT + np.outer(y, Bky) + r[i] * Bkr
        x = np.einsum("bij,bi->bj", AdT, x) + Bd * us[:, None]
    return np.sqrt(sse / r.size)


def main() -> int:
    import numba

    ctrl = at.design_uie_lqg(at.load(PAPER / "models" / "B_catI.yaml"),
                             at.load(PAPER / "configs" / "table_II_B.yaml"))
    plants = perturbed(at.load(PAPER / "models" / "B_catII.yaml"), 1000, seed=1)
    t, r = scenario("high-lift", actuator="B")
    limits = (-10.0, 10.0)
    simulate_batch(ctrl, plants[:2], t[:2000], r[:2000], options=SimulationOptions(u_limits=limits))  # load the JIT cache
    times, cpu = [], []
    for _ in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        res = simulate_batch(ctrl, plants, t, r, options=SimulationOptions(u_limits=limits))
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    batch_s = min(times)
    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # KiB -> GB
    t0 = time.perf_counter()
    rms_base = baseline_batch(ctrl, plants, r, limits)
    base_s = time.perf_counter() - t0
    k = 5
    y_I = simulate(ctrl, ctrl.nominal_model, t, r, options=SimulationOptions(u_limits=limits)).y
    dev = max(abs(res.nrte[j] - 100 * np.sqrt(np.mean((simulate(ctrl, p, t, r, options=SimulationOptions(u_limits=limits)).y
                                                        - y_I) ** 2)) / res.alpha_I)
              for j, p in enumerate(plants[:k]))
    dev_base = np.abs(res.rms_error - rms_base).max() / np.abs(rms_base).max()
    print(f"plants: {len(plants)}, samples: {t.size}, saturation {limits} V, "
          f"numba threads: {numba.get_num_threads()}")
    print(f"batch (kernel): {batch_s:.3f} s (best of 3: {', '.join(f'{x:.3f}' for x in times)})   "
          f"pre-kernel numpy batch: {base_s:.2f} s   ratio {base_s / batch_s:.1f}x")
    print(f"CPU time of the batch (all threads): {min(cpu):.3f} s, "
          f"{min(cpu) / (len(plants) * t.size) * 1e9:.1f} ns per plant-sample")
    print(f"peak memory (max RSS): {peak_gb:.3f} GB")
    print(f"NRTE over the batch: median {np.nanmedian(res.nrte):.3f} %, max {np.nanmax(res.nrte):.3f} %, "
          f"unstable runs {int((~res.stable).sum())}, saturated samples median "
          f"{100 * np.nanmedian(res.saturated_fraction):.2f} %")
    print(f"batch vs single runs (first {k}) max |dNRTE| {dev:.2e} %; vs pre-kernel RMS error "
          f"max rel. dev {dev_base:.2e}")
    ok = batch_s <= 1.5 and peak_gb <= 1.0 and dev <= 1e-9 and dev_base <= 1e-9
    print("target: <= 1.5 s and <= 1 GB ->", "met" if ok else "NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
