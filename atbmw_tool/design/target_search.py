"""The knob searches behind :func:`atbmw_tool.design.targets.design_to_targets`.

``problem`` is the target module's search state: ``model``, ``targets``, ``w`` (the
frequency grid), ``cache``, ``best`` and ``evaluate(controller, knobs, objective)``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from ..errors import DesignError, DesignFailure
from .config import DesignConfig, KalmanWeights, LqiWeights, UieWeights
from .lqi import feedforward_gain, lqi_gains

__all__ = ["search_uie", "search_pid", "uie_config"]

_INTEGRAL_GRID = (0.1, 0.25)
_LQG_INTEGRAL_GRID = (0.05, 0.1, 0.2, 0.35, 0.5)
_NOISE_GRID = (30.0, 300.0, 3000.0, 30000.0)
_TAU_GRID = (0.05, 0.15, 0.5)
_LOG_QD = (-3.0, 8.0)
_BISECTIONS = 9
_PID_PM_OFFSETS = (3.0, 10.0, 20.0)
_PID_SHARES = (0.1, 0.2, 0.35, 0.5, 0.7)
_PID_N_RATIO = 10.0


# ----------------------------------------------------------------- UIE-LQG / LQG search

def _lqi_bandwidth(model, output_weight, integral_ratio, w0, w) -> float:
    """Nominal -3 dB bandwidth of r -> y (it depends on the LQI only: separation)."""
    cfg = LqiWeights(output_weight=output_weight, integral_ratio=integral_ratio)
    W = DesignConfig(lqi=cfg, frequency=w0).resolve(model.A, model.B, model.C)
    K_x, K_w, _ = lqi_gains(model.A, model.B, model.C, W.Q, W.R)
    K_r = feedforward_gain(model.A, model.B, model.C, K_x)
    n = model.n_states
    A = np.block([[model.A - model.B @ K_x, -model.B @ K_w], [-model.C, np.zeros((1, 1))]])
    B = np.vstack([model.B @ K_r, [[1.0]]])
    C = np.hstack([model.C, np.zeros((1, 1))])
    X = np.linalg.solve(1j * w[:, None, None] * np.eye(n + 1) - A,
                        np.broadcast_to(B.astype(complex), (w.size, n + 1, 1)))
    mag = np.abs((C @ X)[:, 0, 0])
    dc = abs((-C @ np.linalg.solve(A, B))[0, 0])
    level = dc * 10 ** (-3 / 20)
    below = np.flatnonzero(mag < level)
    if below.size == 0:
        return float("inf")
    i = max(int(below[0]), 1)
    x = np.log(w)
    fr = (mag[i - 1] - level) / (mag[i - 1] - mag[i])
    return float(np.exp(x[i - 1] + fr * (x[i] - x[i - 1])))


def _output_weight_for_bandwidth(model, integral_ratio, w0, w, target) -> float | None:
    def f(lrho):
        try:
            return math.log(_lqi_bandwidth(model, 10.0 ** lrho, integral_ratio, w0, w) / target)
        except (DesignError, DesignFailure, np.linalg.LinAlgError, ValueError):
            return float("nan")

    grid = np.linspace(-6, 8, 15)
    vals = np.array([f(x) for x in grid])
    ok = np.isfinite(vals)
    idx = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(vals[:-1]) != np.sign(vals[1:])))
    if idx.size == 0:
        return None
    i = int(idx[0])
    return 10.0 ** brentq(f, grid[i], grid[i + 1], xtol=1e-4)


def uie_config(knobs) -> DesignConfig:
    """The design config of a knob dict (``frequency``, ``output_weight``, ...)."""
    return DesignConfig(
        lqi=LqiWeights(output_weight=knobs["output_weight"], integral_ratio=knobs["integral_ratio"]),
        kalman=KalmanWeights(noise_ratio=knobs["noise_ratio"]),
        uie=UieWeights(qd_ratio=knobs["qd_ratio"], tau_ratio=knobs["tau_ratio"]),
        frequency=knobs["frequency"])


def _dual_gain(Ao, C, Qd, Rd):
    """``K_v' = X C' Rd^-1`` of the filter Riccati equation, from the stable invariant
    subspace of its Hamiltonian (small n: one eigen-decomposition instead of a QZ);
    None when the residual is not small (then the checked solver is used)."""
    n = Ao.shape[0]
    Ri = np.linalg.inv(Rd)
    H = np.block([[Ao.T, -C.T @ Ri @ C], [-Qd, -Ao]])
    lam, V = np.linalg.eig(H)
    stable = np.argsort(lam.real)[:n]
    if np.any(lam.real[stable] >= 0):
        return None
    U1, U2 = V[:n, stable], V[n:, stable]
    try:
        X = np.real(U2 @ np.linalg.inv(U1))
    except np.linalg.LinAlgError:
        return None
    X = 0.5 * (X + X.T)
    res = Ao @ X + X @ Ao.T - X @ C.T @ Ri @ C @ X + Qd
    scale = np.linalg.norm(Qd) + 2 * np.linalg.norm(Ao @ X) + np.linalg.norm(X @ C.T @ Ri @ C @ X)
    if not np.all(np.isfinite(X)) or np.linalg.norm(res) > 1e-8 * scale:
        return None
    return X @ C.T @ Ri


def _fast_controller(prob, knobs, lqg: bool):
    """The candidate's controller, reusing the LQI and Kalman gains across ``qd`` values.

    Only the UIE's dual Riccati equation changes along a ``qd`` bisection; the full
    checks of :func:`design_uie_lqg` run on the winner.
    """
    from .controller import UieLqgController, UieLqgGains
    from .kalman import kalman_gain
    from .uie import uie_gain

    m = prob.model
    A, B, C = m.A, m.B, m.C
    W = uie_config(knobs).resolve(A, B, C)
    key_lqi = (knobs["output_weight"], knobs["integral_ratio"])
    if key_lqi not in prob.cache:
        K_x, K_w, _ = lqi_gains(A, B, C, W.Q, W.R)
        prob.cache[key_lqi] = (K_x, K_w, feedforward_gain(A, B, C, K_x))
    K_x, K_w, K_r = prob.cache[key_lqi]
    key_kal = ("kalman", knobs["noise_ratio"])
    if key_kal not in prob.cache:
        L, sol = kalman_gain(A, C, W.Qn, W.Rn, G=W.G)
        prob.cache[key_kal] = (L, np.linalg.inv(sol.X))
    L, metric = prob.cache[key_kal]
    if lqg:
        K_d = np.zeros((1, 1))
    else:
        K_v = _dual_gain(A - L @ C, C, W.Qd, W.Rd)
        if K_v is None:
            K_d, _ = uie_gain(A, B, C, L, W.Qd, W.Rd, W=metric)
        else:
            BtW = B.T @ metric
            K_d = np.linalg.solve(BtW @ B, BtW @ K_v)
        if not np.all(np.linalg.eigvals(A - L @ C - B @ K_d @ C).real < 0):
            return None
    gains = UieLqgGains(K_x=K_x, K_w=K_w, K_r=K_r, L=L, K_d=K_d)
    return UieLqgController(nominal_model=m, gains=gains, filter=W.filter,
                            config=uie_config(knobs))


def _objective(ctrl, lqg: bool) -> float:
    """|K_w| for an LQG; for the UIE the integral gain |K_d| / tau of d_e_hat = K_d e_y +
    (K_d / tau) int e_y (A_f + B_f C_f = 0), which sets its low-frequency rejection."""
    if lqg:
        return abs(float(ctrl.gains.K_w[0, 0]))
    return abs(float(ctrl.gains.K_d[0, 0])) / ctrl.filter.tau


def _try(prob, knobs, lqg: bool):
    try:
        ctrl = _fast_controller(prob, knobs, lqg)
    except (DesignError, DesignFailure, np.linalg.LinAlgError):
        ctrl = None
    if ctrl is None:
        prob.best.evaluations += 1
        return None, False
    objective = _objective(ctrl, lqg)
    ok, _ = prob.evaluate(ctrl, dict(knobs), objective)
    return ctrl, ok


def search_uie(prob, lqg: bool) -> None:
    """Grid over (integral, noise, tau) knobs, bandwidth by brentq, qd by bisection."""
    t = prob.targets
    w0 = t.bandwidth
    grid = _LQG_INTEGRAL_GRID if lqg else _INTEGRAL_GRID
    for ir in grid:
        rho = _output_weight_for_bandwidth(prob.model, ir, w0, prob.w, t.bandwidth)
        if rho is None:
            continue
        base = {"frequency": w0, "output_weight": rho, "integral_ratio": ir}
        for nr in _NOISE_GRID:
            if lqg:
                _try(prob, {**base, "noise_ratio": nr, "qd_ratio": 1.0, "tau_ratio": 0.1}, True)
                continue
            for tr in _TAU_GRID:
                knobs = {**base, "noise_ratio": nr, "tau_ratio": tr}
                lo, hi = _LOG_QD
                _, ok = _try(prob, {**knobs, "qd_ratio": 10.0 ** lo}, False)
                if not ok:
                    continue
                _, ok = _try(prob, {**knobs, "qd_ratio": 10.0 ** hi}, False)
                if ok:
                    continue
                for _ in range(_BISECTIONS):
                    mid = 0.5 * (lo + hi)
                    _, ok = _try(prob, {**knobs, "qd_ratio": 10.0 ** mid}, False)
                    lo, hi = (mid, hi) if ok else (lo, mid)


# ----------------------------------------------------------------- PID search

def _pid_at(P_wc: complex, wc: float, pm: float, share: float):
    """PIDF gains with ``L(j wc) = -exp(j pm)`` and ``K_I = share * wc * |C(j wc)|``
    (``N = 10 wc``); None when the derivative or proportional gain would be negative."""
    c = np.exp(1j * (np.radians(pm) - np.pi)) / P_wc
    N = _PID_N_RATIO * wc
    d = N * 1j * wc / (1j * wc + N)
    K_I = share * wc * abs(c)
    K_D = (c.imag + K_I / wc) / d.imag
    K_P = c.real - K_D * d.real
    if K_D < 0 or K_P < 0:
        return None
    return float(K_P), float(K_I), float(K_D), float(N)


def search_pid(prob) -> None:
    """PIDF by loop shaping at crossover: phase ``pm`` at ``wc`` with an integral share;
    ``wc`` solved (brentq) for the bandwidth; the objective is the largest K_I."""
    from .pid import PidController

    t, m = prob.targets, prob.model

    def pid(lwc, pm, share):
        wc = 10.0 ** lwc
        P_wc = (m.C @ np.linalg.solve(1j * wc * np.eye(m.n_states) - m.A, m.B))[0, 0]
        g = _pid_at(complex(P_wc), wc, pm, share)
        return None if g is None else PidController(*g, form="pidf")

    def f(lwc, pm, share):
        c = pid(lwc, pm, share)
        if c is None:
            return float("nan")
        fig = prob.figures(c)
        bw = fig.bandwidth[0]
        return math.log(bw / t.bandwidth) if fig.stable[0] and np.isfinite(bw) else float("nan")

    for pm in (t.phase_margin + o for o in _PID_PM_OFFSETS):
        if pm >= 89.0:
            continue
        for share in _PID_SHARES:
            grid = np.log10(t.bandwidth) + np.linspace(-0.7, 0.3, 6)
            vals = np.array([f(x, pm, share) for x in grid])
            ok = np.isfinite(vals)
            idx = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(vals[:-1]) != np.sign(vals[1:])))
            if idx.size == 0:
                continue
            i = int(idx[0])
            lwc = brentq(f, grid[i], grid[i + 1], args=(pm, share), xtol=1e-4)
            c = pid(lwc, pm, share)
            if c is not None:
                prob.evaluate(c, {"crossover_phase": float(pm), "integral_share": float(share),
                                  "wc": float(10.0 ** lwc)}, float(c.K_I))
