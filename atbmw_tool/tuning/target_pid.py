"""The PIDF search behind ``design_to_targets(kind="pid")``: vectorized loop shaping.

A 2-DOF PIDF ``u = K_P (b r - y) + K_I b_I (r - y) + K_D b_D (c r - y)``, with feedback
path ``C = K_P + K_I b_I + K_D b_D`` (``b_I = 1/s``, ``b_D = N s/(s + N)``; on the
sampled loop the exact ZOH of each term, ``b_I = dt/(z - 1)`` and
``b_D = N (z - 1)/(z - e^{-N dt})``) is shaped at its crossover ``w_c``: the loop
``L(w_c) = C P(w_c)`` is put at ``-exp(j phi)`` (phase margin ``phi`` there) with the
integral term a share ``s`` of ``|C(w_c)|``; two real equations then give ``K_P`` and
``K_D``. Searched: ``phi`` (the requested margin plus 2..30 deg), the derivative filter
``N / w_c`` (0.5..10) and ``s`` (0.05..0.8); ``w_c`` is solved, by a bisection vectorized
over every combination, so that the nominal bandwidth is the target (or a few per cent
either side, in the refinement). Every combination is then evaluated on every plant at
once; the objective is the largest ``K_I``. Where nothing met every target, the nearest
combinations are refined (each knob stepped both ways); where something did, the best
one is refined for a larger ``K_I``.

The set-point weights shape ``r -> y`` only (the margins, the noise figure and the
roll-off are the feedback path's): ``c = 0``, the derivative on the measurement, so that
a reference step does not kick ``u`` through the derivative; ``b`` is 1, and with an
overshoot target also searched (:data:`SETPOINT_WEIGHTS`), since a lower ``b`` moves the
PI zero off the reference path and trades overshoot for bandwidth.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..analysis.loop_batch import grid_bandwidth
from ..lti.connect import servo_loop
from ..lti.freqresp import evaluation_points, siso_response
from .target_eval import ControllerStack

__all__ = ["search_pid"]

_PHASE_OFFSETS = (2.0, 5.0, 10.0, 15.0, 22.0, 30.0)
#: ``N / w_c``; 0 stands for the fastest filter the sample-rate guard allows, ``0.5/dt``.
_N_RATIOS = (0.5, 0.7, 1.0, 1.4, 2.0, 3.0, 5.0, 8.0, 13.0, 0.0)
_SHARES = (0.01, 0.03, 0.06, 0.1, 0.2, 0.3, 0.45, 0.6, 0.8)
_BRACKET = np.linspace(-0.8, 0.4, 13)   # log10(w_c / bandwidth)
_BISECTIONS = 12
_CHUNK = 160
_REFINE_ROUNDS = 3
_SEEDS = 4
_NEAR = -0.9
#: The derivative's set-point weight ``c`` of designs by targets: derivative on the measurement.
DERIVATIVE_WEIGHT = 0.0
#: The proportional set-point weights ``b`` searched with an overshoot target.
SETPOINT_WEIGHTS = (1.0, 0.8, 0.6, 0.4)


class _Shaper:
    """The nominal plant's response and the PIDF gains shaped at a crossover, continuous or
    sampled."""

    def __init__(self, prob):
        from ._pid_screen import dc_numerator_sign, hf_sign
        from ..lti.discretize import delayed_zoh

        m, t = prob.model, prob.targets
        self.t, self.dt, self.sampled = t, t.dt, prob.sampled
        self.sigma = dc_numerator_sign(m) or hf_sign(m) or 1
        self.Ad, self.Bd, self.Cd, self.Dd = \
            delayed_zoh(m.A, m.B, m.C, m.D, t.dt, m.delay) \
            if self.sampled else (m.A, m.B, m.C, m.D)
        # the bandwidth's own grid: a bandwidth outside W/20..20 W is far off anyway
        self.w = np.logspace(np.log10(t.bandwidth) - 1.3, np.log10(t.bandwidth) + 1.3, 209)
        if self.sampled:
            self.w = self.w[self.w < np.pi / t.dt]
        self.Pw = self.P(self.w)
        self.n_max = 0.5 / t.dt  # the controller's own pole -N within the sample-rate guard

    def P(self, w):
        return siso_response(self.Ad, self.Bd, self.Cd, self.Dd,
                             evaluation_points(w, self.dt if self.sampled else None))

    @np.errstate(invalid="ignore", divide="ignore")
    def gains(self, wc, phi, nr, share):
        """``(K_P, K_I, K_D, N)`` arrays; nan where the signs are not those of a PIDF."""
        N = np.where(nr > 0, nr * wc, self.n_max * (1 - 1e-9))
        c = -np.exp(1j * np.radians(phi)) / self.P(wc)
        bI, bD = ControllerStack.pid_basis(wc, N, self.dt, self.sampled)
        KI = self.sigma * share * np.abs(c) / np.abs(bI)
        rest = c - KI * bI
        KD = rest.imag / bD.imag
        KP = rest.real - KD * bD.real
        ok = (self.sigma * KP >= 0) & (self.sigma * KD >= 0) & (N <= self.n_max) & np.isfinite(KP)
        nan = np.where(ok, 1.0, np.nan)
        return KP * nan, KI * nan, KD * nan, N * nan

    @np.errstate(invalid="ignore", divide="ignore", over="ignore")
    def bandwidth(self, KP, KI, KD, N, b, check: bool = True):
        """Nominal -3 dB bandwidth of ``r -> y`` of each candidate (set-point weights ``b``
        and :data:`DERIVATIVE_WEIGHT`; nan when invalid, or unstable when ``check``)."""
        good = np.isfinite(KP)
        out = np.full(KP.shape, np.nan)
        if not good.any():
            return out
        g = np.flatnonzero(good)
        stack = ControllerStack.pid_gains(KP[g], KI[g], KD[g], N[g], self.dt,
                                          b=np.broadcast_to(b, KP.shape)[g], c=DERIVATIVE_WEIGHT)
        gr, gy = stack.response(self.w, self.sampled)
        L = -gy * self.Pw[None, :]
        bw = grid_bandwidth(np.abs(gr * self.Pw[None, :] / (1.0 + L)), 10 ** (-3 / 20), self.w)
        if check:
            ev = np.linalg.eigvals(servo_loop(stack.realization(self.sampled),
                                              (self.Ad, self.Bd, self.Cd, self.Dd))[0])
            bw = np.where(np.abs(ev).max(axis=1) < 1.0 if self.sampled else
                          ev.real.max(axis=1) < 0, bw, np.nan)
        out[g] = bw
        return out

    def solve_wc(self, phi, nr, share, aim, b):
        """``w_c`` giving ``aim`` times the target bandwidth, per combination (nan if none)."""
        W = self.t.bandwidth
        target = aim * W
        lw = np.log10(W) + _BRACKET
        f = np.full((phi.size, lw.size), np.nan)
        for j, x in enumerate(lw):
            wc = np.full(phi.shape, 10.0 ** x)
            bw = self.bandwidth(*self.gains(wc, phi, nr, share), b)
            f[:, j] = np.log(bw / target)
        ok = np.isfinite(f[:, :-1]) & np.isfinite(f[:, 1:]) & (np.sign(f[:, :-1]) != np.sign(f[:, 1:]))
        has = ok.any(axis=1)
        j = np.argmax(ok, axis=1)
        lo, hi = lw[j], lw[np.minimum(j + 1, lw.size - 1)]
        r = np.arange(phi.size)
        flo, fhi = f[r, j], f[r, np.minimum(j + 1, lw.size - 1)]
        side = np.zeros(phi.size)
        for _ in range(_BISECTIONS):
            # Illinois regula falsi in log w_c (bandwidth ~ proportional to w_c: fast);
            # between two stable bracket points -- the evaluation on every plant checks again
            with np.errstate(invalid="ignore", divide="ignore"):
                mid = np.where(has, (lo * fhi - hi * flo) / (fhi - flo), lo)
            mid = np.where(np.isfinite(mid), mid, 0.5 * (lo + hi))
            fm = np.log(self.bandwidth(*self.gains(10.0 ** mid, phi, nr, share), b, check=False)
                        / target)
            fm = np.where(np.isfinite(fm), fm, 0.0)
            left = np.sign(fm) == np.sign(flo)
            lo, flo = np.where(left, mid, lo), np.where(left, fm, flo)
            hi, fhi = np.where(left, hi, mid), np.where(left, fhi, fm)
            # Illinois: halve the stale end's value when the same end moves twice
            fhi = np.where(left & (side > 0), 0.5 * fhi, fhi)
            flo = np.where(~left & (side < 0), 0.5 * flo, flo)
            side = np.where(left, 1.0, -1.0)
            if np.all(np.abs(fm[has]) < 2e-4):
                break
        best = np.where(np.abs(flo) < np.abs(fhi), lo, hi)
        # No bracket: the grid point whose bandwidth comes closest (a near miss to refine)
        fin = np.isfinite(f)
        near = np.argmin(np.where(fin, np.abs(f), np.inf), axis=1)
        fallback = np.where(fin.any(axis=1), 10.0 ** lw[near], np.nan)
        return np.where(has, 10.0 ** best, fallback)


def _evaluate(prob, sh: _Shaper, combos: list) -> list:
    """Solve, build and evaluate combinations ``(phi, n_ratio, share, aim, b)``; returns
    ``(worst slack, combo)`` for each."""
    from ..synthesis.pid import PidController

    if not combos:
        return []
    arr = np.array(combos, dtype=float)
    out = []
    for aim in np.unique(arr[:, 3]):
        sel = arr[arr[:, 3] == aim]
        wc = sh.solve_wc(sel[:, 0], sel[:, 1], sel[:, 2], aim, sel[:, 4])
        KP, KI, KD, N = sh.gains(wc, sel[:, 0], sel[:, 1], sel[:, 2])
        keep = np.flatnonzero(np.isfinite(KP) & np.isfinite(wc))
        for i in sel[np.setdiff1d(np.arange(sel.shape[0]), keep)]:
            out.append((-1e3, tuple(i)))
        for c in range(0, keep.size, _CHUNK):
            idx = keep[c:c + _CHUNK]
            stack = ControllerStack.pid_gains(KP[idx], KI[idx], KD[idx], N[idx], sh.dt,
                                              b=sel[idx, 4], c=DERIVATIVE_WEIGHT)
            knobs = [{"crossover_phase": float(sel[i, 0]), "filter_ratio": float(sel[i, 1]),
                      "integral_share": float(sel[i, 2]), "bandwidth_aim": float(aim),
                      "setpoint_weight": float(sel[i, 4]), "wc": float(wc[i])} for i in idx]

            def make(k, idx=idx):
                i = idx[k]
                return PidController(float(KP[i]), float(KI[i]), float(KD[i]), float(N[i]),
                                     form="pidf", dt=sh.dt, b=float(sel[i, 4]),
                                     c=DERIVATIVE_WEIGHT)

            worst = prob.evaluate_stack(stack, make, knobs, sh.sigma * KI[idx])
            out += [(float(wv), tuple(sel[i])) for wv, i in zip(worst, idx)]
    return out


def _neighbours(combo, pm_min, weights: bool):
    phi, nr, share, aim, b = combo
    out = []
    for d in (-2.5, 2.5):
        if pm_min + 0.5 <= phi + d <= 88:
            out.append((phi + d, nr, share, aim, b))
    for f in (1 / 1.3, 1.3) if nr > 0 else ():
        out.append((phi, nr * f, share, aim, b))
    for f in (1 / 1.4, 1.4):
        if 0.01 <= share * f <= 0.95:
            out.append((phi, nr, share * f, aim, b))
    for a in (0.95, 1.0, 1.05):
        if a != aim:
            out.append((phi, nr, share, a, b))
    for d in (-0.1, 0.1) if weights else ():
        if 0.0 <= b + d <= 1.0:
            out.append((phi, nr, share, aim, b + d))
    return out


def search_pid(prob) -> None:
    """Grid over crossover phase, filter ratio and integral share; ``w_c`` for the bandwidth;
    then a refinement around the nearest (or the best) combinations."""
    sh = _Shaper(prob)
    pm = prob.targets.phase_margin
    weights = prob.targets.overshoot is not None
    combos = [(pm + o, n, s, 1.0, b) for o, n, s, b in itertools.product(
        _PHASE_OFFSETS, _N_RATIOS, _SHARES, SETPOINT_WEIGHTS if weights else (1.0,))
        if pm + o < 89.0]
    seen = set(combos)
    scores = _evaluate(prob, sh, combos)
    for _ in range(_REFINE_ROUNDS):
        if prob.best.feasible:
            top = sorted(prob.best.feasible, key=lambda c: -c[0])[:_SEEDS]
            seeds = [(k["crossover_phase"], k["filter_ratio"], k["integral_share"],
                      k["bandwidth_aim"], k["setpoint_weight"]) for _, _, k in top]
        else:
            seeds = [c for w, c in sorted(scores, key=lambda s: -s[0])[:_SEEDS] if w > _NEAR]
        new = []
        for c in seeds:
            for q in _neighbours(c, pm, weights):
                q = tuple(round(v, 9) for v in q)
                if q not in seen:
                    seen.add(q)
                    new.append(q)
        if not new:
            return
        scores = _evaluate(prob, sh, new)
