"""expm: the hand-written Taylor ``expm_small`` against ``scipy.linalg.expm``, alone and in a fit.

Prints the time per call on the matrix sizes the identification uses (2n x 2n blocks of a
second-order model: 3x3 for the ZOH, 6x6 for the Frechet derivative) and the time of a
60,000-sample companion fit with each, measured in the same run. The package keeps
whichever wins inside the fit (see the comment above ``expm_small``).
"""

from __future__ import annotations

import time
import timeit

import numpy as np
import scipy.linalg as sla

import atbmw_tool as at
from atbmw_tool.identification import prbs, structures, synthetic_record


def per_call_us(fn, M) -> float:
    return min(timeit.repeat(lambda: fn(M), number=2000, repeat=5)) / 2000 * 1e6


def fit_seconds(t, u, y) -> float:
    at.identify(t, u, y, max_nfev=2)
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        at.identify(t, u, y)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    rng = np.random.default_rng(0)
    for n in (3, 6):
        M = rng.standard_normal((n, n)) * 0.5
        ours, theirs = per_call_us(structures.expm_small, M), per_call_us(sla.expm, M)
        err = np.abs(structures.expm_small(M) - sla.expm(M)).max() / np.abs(sla.expm(M)).max()
        print(f"{n}x{n}: expm_small {ours:.1f} us, scipy.linalg.expm {theirs:.1f} us "
              f"(scipy/ours {theirs / ours:.2f}), max relative difference {err:.1e}")
    model = at.StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    t = np.arange(0, 60, 1e-3)
    u = prbs(t.size, 1e-3, seed=1, max_integral_s=0.2)
    y, _ = synthetic_record(model, t, u, snr_db=40, seed=2)
    ours = fit_seconds(t, u, y)
    original = structures.expm_small
    structures.expm_small = sla.expm  # both call sites (ZOH and Frechet) look it up here
    try:
        theirs = fit_seconds(t, u, y)
    finally:
        structures.expm_small = original
    print(f"60,000-sample companion fit: expm_small {ours:.3f} s, scipy.linalg.expm {theirs:.3f} s "
          f"(ratio {theirs / ours:.2f}x)")


if __name__ == "__main__":
    main()
