"""Batch: 1000 perturbed plants, 60 s at 1 kHz, saturation on -- time and peak memory.

One Table II UIE-LQG (actuator B) runs on 1000 Category II plants whose A and B entries are
perturbed by +-20 % (uniform, seeded), with |u| <= 10 V. The baseline, measured in the same
run, is a loop of single `simulate` calls on the first 20 plants, extrapolated to 1000.
Targets: at most 10 s and at most 1 GB peak memory (resident set, read from the kernel).
"""

from __future__ import annotations

import resource
import sys
import time

import numpy as np

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
from _common import PAPER  # noqa: E402

import atbmw_tool as at  # noqa: E402
from atbmw_tool.simulation.engine import simulate, simulate_batch  # noqa: E402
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


def main() -> int:
    ctrl = at.design_uie_lqg(at.load(PAPER / "models" / "B_catI.yaml"),
                             at.load(PAPER / "configs" / "table_II_B.yaml"))
    plants = perturbed(at.load(PAPER / "models" / "B_catII.yaml"), 1000, seed=1)
    t, r = scenario("high-lift", actuator="B")
    limits = (-10.0, 10.0)
    t0 = time.perf_counter()
    res = simulate_batch(ctrl, plants, t, r, u_limits=limits)
    batch_s = time.perf_counter() - t0
    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # KiB -> GB
    k = 20
    t0 = time.perf_counter()
    singles = [simulate(ctrl, p, t, r, u_limits=limits) for p in plants[:k]]
    loop_s = (time.perf_counter() - t0) * len(plants) / k
    y_I = simulate(ctrl, ctrl.nominal_model, t, r, u_limits=limits).y
    dev = max(abs(res.nrte[j] - 100 * np.sqrt(np.mean((s.y - y_I) ** 2)) / res.alpha_I)
              for j, s in enumerate(singles))
    print(f"plants: {len(plants)}, samples: {t.size}, saturation {limits} V")
    print(f"batch: {batch_s:.2f} s   single-run loop (extrapolated from {k}): {loop_s:.1f} s   "
          f"ratio {loop_s / batch_s:.1f}x")
    print(f"peak memory (max RSS): {peak_gb:.2f} GB")
    print(f"NRTE over the batch: median {np.nanmedian(res.nrte):.3f} %, max {np.nanmax(res.nrte):.3f} %, "
          f"unstable runs {int((~res.stable).sum())}; batch vs single max |dNRTE| {dev:.2e} %")
    ok = batch_s <= 10.0 and peak_gb <= 1.0
    print("target: <= 10 s and <= 1 GB ->", "met" if ok else "NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
