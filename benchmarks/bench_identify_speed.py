"""Speed of ``atbmw identify``: a 60 s, 1 kHz log (60,000 samples), companion structure.

Times the default fit (prediction focus, K and x0 estimated, 3 starts, analytic
sensitivities) and the same fit with finite-difference Jacobians, in the same run.
Budget: the default fit must take at most 1 s. Prints both times and their ratio.

Run: ``python benchmarks/bench_identify_speed.py [--repeat 5] [--model category_II/B]``
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from atbmw_tool.identification import identify, prbs, synthetic_record
from atbmw_tool.models import StateSpaceModel

BUDGET_S = 1.0
TABLE_I = {
    "category_I/B": {"a21": 0.0006, "a22": -14.75, "b1": 0.099, "b2": 11.36},
    "category_II/B": {"a21": 5.49, "a22": -59.61, "b1": 0.113, "b2": 26.70},
}


def timed(repeat: int, **kw):
    times, res = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = identify(**kw)
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times)), res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--model", default="category_I/B", choices=sorted(TABLE_I))
    args = ap.parse_args(argv)
    P = TABLE_I[args.model]
    model = StateSpaceModel([[0, 1], [P["a21"], P["a22"]]], [[P["b1"]], [P["b2"]]], [[1, 0]])
    dt, N = 1e-3, 60_000
    t = np.arange(N) * dt
    u = prbs(N, dt, min_hold_s=0.05, seed=1, drift_rate=max(0.0, float(np.max(model.poles.real))))
    y, _ = synthetic_record(model, t, u, snr_db=40, seed=2)
    identify(t, u, y, max_nfev=2)          # warm-up (imports, caches)

    s_min, s_med, rs = timed(args.repeat, t=t, u=u, y=y)
    f_min, f_med, rf = timed(max(1, args.repeat // 2), t=t, u=u, y=y, jacobian="fd")
    print(f"identify speed: {args.model}, N={N}, companion, focus=prediction, n_starts=3")
    print(f"  sensitivity Jacobian: min {s_min:.3f} s, median {s_med:.3f} s, nfev {rs.nfev}, "
          f"success {rs.success}, loss {rs.loss:.6g}")
    print(f"  finite differences  : min {f_min:.3f} s, median {f_med:.3f} s, nfev {rf.nfev}, "
          f"success {rf.success}, loss {rf.loss:.6g}")
    print(f"  ratio fd/sensitivity: {f_min / s_min:.2f}x; sensitivity fit / 1 s budget: "
          f"{s_min / BUDGET_S:.2f}")
    ok = s_min <= BUDGET_S and rs.success
    print("PASS" if ok else f"FAIL (budget {BUDGET_S} s)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
