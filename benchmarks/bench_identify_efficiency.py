"""Statistical efficiency of ``atbmw identify``: Monte Carlo against the Cramer-Rao bound.

One Table I model (Category I, actuator M), one fixed 60 s / 1 kHz drift-bounded PRBS,
white Gaussian output noise at 40 dB SNR, output-error fits (``focus="simulation"``,
x0 estimated) for ``--seeds`` noise realisations. For every structure parameter it
prints the empirical standard deviation of the estimates, the Cramer-Rao bound
``sigma^2 (J^T J)^-1`` evaluated at the true parameters (J: output sensitivities of the
noise-free simulation, over all free parameters including x0), and the mean standard
deviation the tool reports. Passes if every empirical std is within 1.3x of the bound
and every reported std within 25 % of the empirical one.

Run: ``python benchmarks/bench_identify_efficiency.py [--seeds 100] [--model category_I/M]``
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from atbmw_tool.identification import identify, prbs, synthetic_record
from atbmw_tool.identification.predictor import Predictor as _Predictor
from atbmw_tool.identification.structures import companion
from atbmw_tool.models import StateSpaceModel

# Table I of the paper (shared/paper/tables.yaml), inlined so the benchmark needs no files
TABLE_I = {
    "category_I/M": {"a21": 0.0455, "a22": -23.65, "b1": 0.032, "b2": 19.11},
    "category_I/B": {"a21": 0.0006, "a22": -14.75, "b1": 0.099, "b2": 11.36},
    "category_II/N": {"a21": 0.37, "a22": -39.34, "b1": 0.004, "b2": 24.40},
}
NAMES = ("a21", "a22", "b1", "b2")


def cramer_rao(p: np.ndarray, t, u, y_clean, sigma2: float) -> np.ndarray:
    """CRB of (a21, a22, b1, b2, x0_1, x0_2) for output error at the true parameters."""
    st = companion()
    pred = _Predictor(st, p, np.arange(4), t[1] - t[0], u, y_clean, estimate_K=False, estimate_x0=True)
    theta = pred.pack(p, None, np.zeros(2))
    return sigma2 * np.linalg.inv(pred.gram(theta))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--model", default="category_I/M", choices=sorted(TABLE_I))
    ap.add_argument("--snr-db", type=float, default=40.0)
    args = ap.parse_args(argv)

    P = TABLE_I[args.model]
    p_true = np.array([P[k] for k in NAMES])
    model = StateSpaceModel([[0, 1], [P["a21"], P["a22"]]], [[P["b1"]], [P["b2"]]], [[1, 0]])
    dt, N = 1e-3, 60_000
    t = np.arange(N) * dt
    drift = max(0.0, float(np.max(model.poles.real)))
    u = prbs(N, dt, min_hold_s=0.05, seed=7, drift_rate=drift)
    _, y_clean = synthetic_record(model, t, u, snr_db=args.snr_db, seed=0)
    sigma2 = np.var(y_clean) / 10 ** (args.snr_db / 10)
    crb = np.sqrt(np.diag(cramer_rao(p_true, t, u, y_clean, sigma2))[:4])

    est, rep, fails = [], [], 0
    t0 = time.perf_counter()
    for seed in range(args.seeds):
        y, _ = synthetic_record(model, t, u, snr_db=args.snr_db, seed=1000 + seed)
        r = identify(t, u, y, focus="simulation")
        if not r.success:
            fails += 1
        est.append([r.parameters[k] for k in NAMES])
        rep.append([r.std[k] for k in NAMES])
    elapsed = time.perf_counter() - t0
    est, rep = np.array(est), np.array(rep)
    emp = est.std(axis=0, ddof=1)
    bias = est.mean(axis=0) - p_true
    rep_mean = rep.mean(axis=0)

    print(f"identify efficiency: {args.model}, N={N}, SNR={args.snr_db:g} dB, {args.seeds} seeds, "
          f"output error, {elapsed:.1f} s ({elapsed / args.seeds:.2f} s/fit), {fails} failed")
    print(f"{'param':>6} {'true':>10} {'bias':>11} {'emp std':>11} {'CRB std':>11} "
          f"{'emp/CRB':>8} {'reported':>11} {'rep/emp':>8}")
    ok = fails == 0
    for i, k in enumerate(NAMES):
        r1 = emp[i] / crb[i]
        r2 = rep_mean[i] / emp[i]
        ok &= (1 / 1.3 <= r1 <= 1.3) and (0.75 <= r2 <= 1.25)
        print(f"{k:>6} {p_true[i]:10.4f} {bias[i]:+11.3e} {emp[i]:11.3e} {crb[i]:11.3e} "
              f"{r1:8.3f} {rep_mean[i]:11.3e} {r2:8.3f}")
    worst = max(max(emp / crb), max(crb / emp))
    print(f"worst emp/CRB ratio {worst:.3f} (limit 1.3); worst |reported/emp - 1| "
          f"{np.max(np.abs(rep_mean / emp - 1)):.3f} (limit 0.25): {'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
