"""The UIE-LQG and LQG knob search behind :func:`atbmw_tool.tuning.targets.design_to_targets`.

``problem`` is the target module's search state: ``model``, ``targets``, ``cache``,
``best`` and ``evaluate(controller, knobs, objective)`` (the candidate's worst slack).

A coarse grid over the integral ratio, the Kalman noise ratio and the UIE filter ratio,
the LQI output weight solved (Brent's root finder) for the bandwidth and ``q_d`` bisected to
the largest value that keeps every target; then, where no candidate met every target but some nearly
did, the knobs around the nearest ones are refined (each ratio stepped both ways and the
bandwidth aimed inside its tolerance), a few rounds of a pattern search on the worst slack.
Every Riccati equation of a candidate is solved and checked by
:func:`atbmw_tool.linalg.solve_care` (through :func:`~atbmw_tool.synthesis.lqi.lqi_gains`,
:func:`~atbmw_tool.synthesis.kalman.kalman_gain` and :func:`~atbmw_tool.synthesis.uie.uie_gain`),
as in the final design.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.loop_batch import grid_bandwidth
from ..errors import DesignError, DesignFailure
from ..lti.connect import feedback
from ..lti.discretize import zoh
from ..lti.freqresp import evaluation_points, siso_response
from ..lti.roots import find_root
from ..synthesis.config import DesignConfig, KalmanWeights, LqiWeights, UieWeights
from ..synthesis.lqi import augment_integral, feedforward_gain, lqi_gains

__all__ = ["search_uie", "uie_config", "design_objective"]

_INTEGRAL_GRID = (0.1, 0.25)
_LQG_INTEGRAL_GRID = (0.05, 0.1, 0.2, 0.35, 0.5)
_NOISE_GRID = (30.0, 300.0, 3000.0, 30000.0)
_TAU_GRID = (0.05, 0.15, 0.5)
_LOG_QD = (-3.0, 8.0)
_BISECTIONS = 9
#: Refinement: candidates whose worst normalized slack is above this are "nearly met".
_NEAR = -0.3
_REFINE_SEEDS = 3
_REFINE_MOVES = 4
_OBJECTIVE_SEEDS = 2
_STEPS = {"integral_ratio": 1.6, "noise_ratio": 3.0, "tau_ratio": 1.7, "aim": 1.05}


# ----------------------------------------------------------------- UIE-LQG / LQG search

def _lqi_bandwidth(model, output_weight, integral_ratio, w0, w, dt=None) -> float:
    """Nominal -3 dB bandwidth of r -> y (it depends on the LQI only: separation holds for
    the continuous loop and for the sampled one, whose observer is the exact ZOH model)."""
    cfg = LqiWeights(output_weight=output_weight, integral_ratio=integral_ratio)
    W = DesignConfig(lqi=cfg, frequency=w0).resolve(model.A, model.B, model.C)
    K_x, K_w, _ = lqi_gains(model.A, model.B, model.C, W.Q, W.R)
    K_r = feedforward_gain(model.A, model.B, model.C, K_x)
    n = model.n_states
    if dt is None:
        A_a, B_a = augment_integral(model.A, model.B, model.C)
    else:
        Ad, Bd = zoh(model.A, model.B, dt)
        A_a = np.block([[Ad, np.zeros((n, 1))], [-dt * model.C, np.ones((1, 1))]])
        B_a = np.vstack([Bd, np.zeros((1, 1))])
    # u = K_r r - [K_x, K_w] [x; x_w]; r also drives the integrator (1, or dt per sample)
    A, B_u, _, _ = feedback((A_a, B_a, np.hstack([K_x, K_w]), np.zeros((1, 1))))
    B = B_u @ K_r + np.vstack([np.zeros((n, 1)), [[1.0 if dt is None else dt]]])
    C, D = np.hstack([model.C, np.zeros((1, 1))]), np.zeros((1, 1))
    mag = np.abs(siso_response(A, B, C, D, evaluation_points(w, dt)))
    dc = abs(siso_response(A, B, C, D, [0.0 if dt is None else 1.0])[0])
    if not np.isfinite(dc):  # a closed-loop pole at DC
        return float("nan")
    return float(grid_bandwidth(mag[None], dc * 10 ** (-3 / 20), w)[0])


def _output_weight_for_bandwidth(model, integral_ratio, w0, w, target, dt=None,
                                 guess: float | None = None) -> float | None:
    def f(lrho):
        try:
            bw = _lqi_bandwidth(model, 10.0 ** lrho, integral_ratio, w0, w, dt)
            return math.log(bw / target) if np.isfinite(bw) else float("nan")
        except (DesignError, DesignFailure, np.linalg.LinAlgError, ValueError):
            return float("nan")

    if guess is not None:  # the bandwidth grows with the weight: bracket around a neighbour's
        lg = math.log10(guess)
        a, b = f(lg - 1.0), f(lg + 1.0)
        if np.isfinite(a) and np.isfinite(b) and a < 0 < b:
            return 10.0 ** find_root(f, lg - 1.0, lg + 1.0, xtol=1e-4)
    grid = np.linspace(-6, 8, 15)
    vals = np.array([f(x) for x in grid])
    ok = np.isfinite(vals)
    idx = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(vals[:-1]) != np.sign(vals[1:])))
    if idx.size == 0:  # out of reach: the weight that comes closest (a near miss, reported)
        return 10.0 ** grid[int(np.nanargmin(np.abs(vals)))] if ok.any() else None
    i = int(idx[0])
    return 10.0 ** find_root(f, grid[i], grid[i + 1], xtol=1e-4)


def uie_config(knobs) -> DesignConfig:
    """The design config of a knob dict (``frequency``, ``output_weight``, ...)."""
    return DesignConfig(
        lqi=LqiWeights(output_weight=knobs["output_weight"], integral_ratio=knobs["integral_ratio"]),
        kalman=KalmanWeights(noise_ratio=knobs["noise_ratio"]),
        uie=UieWeights(qd_ratio=knobs["qd_ratio"], tau_ratio=knobs["tau_ratio"]),
        frequency=knobs["frequency"])


def _fast_controller(prob, knobs, lqg: bool):
    """The candidate's controller, reusing the LQI and Kalman gains across ``qd`` values.

    Only the UIE's dual Riccati equation changes along a ``qd`` bisection; the full
    checks of :func:`design_uie_lqg` run on the winner.
    """
    from ..synthesis.controller import UieLqgController, UieLqgGains
    from ..synthesis.kalman import kalman_gain
    from ..synthesis.uie import uie_gain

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
        K_d, _ = uie_gain(A, B, C, L, W.Qd, W.Rd, W=metric)
        if not np.all(np.linalg.eigvals(A - L @ C - B @ K_d @ C).real < 0):
            return None
    gains = UieLqgGains(K_x=K_x, K_w=K_w, K_r=K_r, L=L, K_d=K_d)
    return UieLqgController(nominal_model=m, gains=gains, filter=W.filter,
                            config=uie_config(knobs))


def design_objective(ctrl, lqg: bool) -> float:
    """|K_w| for an LQG; for the UIE the integral gain |K_d| / tau of d_e_hat = K_d e_y +
    (K_d / tau) int e_y (A_f + B_f C_f = 0), which sets its low-frequency rejection."""
    if lqg:
        return abs(float(ctrl.gains.K_w[0, 0]))
    return abs(float(ctrl.gains.K_d[0, 0])) / ctrl.filter.tau


def _rho(prob, ir: float, aim: float):
    """The LQI output weight giving ``aim`` times the target bandwidth (cached)."""
    key = ("rho", ir, aim)
    if key not in prob.cache:
        t = prob.targets
        if "bandwidth grid" not in prob.cache:  # the bandwidth's own grid (W/20 .. 20 W)
            w = np.logspace(np.log10(t.bandwidth) - 1.3, np.log10(t.bandwidth) + 1.3, 209)
            prob.cache["bandwidth grid"] = w if t.continuous else w[w < np.pi / t.dt]
        known = [v for k, v in prob.cache.items()
                 if isinstance(k, tuple) and k[0] == "rho" and v is not None]
        prob.cache[key] = _output_weight_for_bandwidth(
            prob.model, ir, t.bandwidth, prob.cache["bandwidth grid"], aim * t.bandwidth,
            None if t.continuous else t.dt, guess=known[-1] if known else None)
    return prob.cache[key]


def _run(prob, point: dict, lqg: bool, hint: float | None = None) -> tuple:
    """Design at one knob point (``integral_ratio``, ``noise_ratio``, ``tau_ratio``, ``aim``);
    for the UIE ``log10 q_d`` bisected to the largest value that meets every target (in a
    bracket around ``hint`` when given). Returns ``(met, value, log10 q_d)``: ``value`` the
    objective of the best design that met every target, else the best worst-slack."""
    key = ("point", lqg) + tuple(sorted(point.items()))
    if key in prob.cache:
        return prob.cache[key]
    t = prob.targets
    rho = _rho(prob, point["integral_ratio"], point["aim"])
    if rho is None:
        prob.cache[key] = (False, -1e3, None)
        return prob.cache[key]
    knobs = {"frequency": t.bandwidth, "output_weight": rho,
             "integral_ratio": point["integral_ratio"], "noise_ratio": point["noise_ratio"]}
    if lqg:
        w, obj = _worst(prob, {**knobs, "qd_ratio": 1.0, "tau_ratio": 0.1}, True)
        out = (w >= 0, obj if w >= 0 else w, None)
    else:
        out = _bisect_qd(prob, {**knobs, "tau_ratio": point["tau_ratio"]}, hint)
    prob.cache[key] = out
    return out


def _bisect_qd(prob, knobs: dict, hint) -> tuple:
    lo, hi = _LOG_QD
    steps = _BISECTIONS
    if hint is not None:  # a neighbour of a point that met: start around its q_d
        lo, hi, steps = max(lo, hint - 1.5), min(hi, hint + 1.5), _BISECTIONS - 3
    w_lo, obj = _worst(prob, {**knobs, "qd_ratio": 10.0 ** lo}, False)
    if w_lo < 0 and hint is not None and lo > _LOG_QD[0]:
        return _bisect_qd(prob, knobs, None)
    if w_lo < 0:
        return False, w_lo, None
    best = (obj, lo)
    w_hi, obj_hi = _worst(prob, {**knobs, "qd_ratio": 10.0 ** hi}, False)
    if w_hi >= 0:
        return True, obj_hi, hi
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        w_m, obj_m = _worst(prob, {**knobs, "qd_ratio": 10.0 ** mid}, False)
        if w_m >= 0:
            lo, best = mid, max(best, (obj_m, mid))
        else:
            hi = mid
    return True, best[0], best[1]


def _worst(prob, knobs, lqg: bool) -> tuple[float, float]:
    """``(worst slack, objective)`` of one candidate."""
    try:
        ctrl = _fast_controller(prob, knobs, lqg)
    except (DesignError, DesignFailure, np.linalg.LinAlgError):
        ctrl = None
    if ctrl is None:
        prob.best.evaluations += 1
        return -1e3, 0.0
    obj = design_objective(ctrl, lqg)
    return prob.evaluate(ctrl, dict(knobs), obj), obj


def search_uie(prob, lqg: bool) -> None:
    """Grid over (integral, noise, tau) knobs, bandwidth by a root finder, qd by bisection; then a
    pattern search: on the worst slack around the nearly met points when nothing met every
    target, on the objective around the best points when the UIE found does nothing."""
    grid = _LQG_INTEGRAL_GRID if lqg else _INTEGRAL_GRID
    taus = (0.1,) if lqg else _TAU_GRID
    scores = []
    for ir in grid:
        for nr in _NOISE_GRID:
            for tr in taus:
                point = {"integral_ratio": ir, "noise_ratio": nr, "tau_ratio": tr, "aim": 1.0}
                scores.append((_run(prob, point, lqg), point))
    if not prob.best.feasible:
        seeds = [p for r, p in sorted(scores, key=lambda sp: -sp[0][1])[:_REFINE_SEEDS]
                 if r[1] > _NEAR]
        for point in seeds:
            _refine(prob, point, lqg)
            if prob.best.feasible:
                break
        scores = [(prob.cache[k], dict(k[2:])) for k in prob.cache
                  if isinstance(k, tuple) and k[:2] == ("point", lqg)]
    if lqg or not prob.best.feasible or _uie_effective(prob):
        return
    met = sorted([sp for sp in scores if sp[0][0]], key=lambda sp: -sp[0][1])
    for _, point in met[:_OBJECTIVE_SEEDS]:
        _refine(prob, point, lqg, objective=True)
        if _uie_effective(prob):
            return


def _uie_effective(prob) -> bool:
    """Whether the best design found so far is a UIE worth its name (see target_verify)."""
    from .target_eval import UIE_EFFECT_DB, uie_effect_db

    objective, ctrl, _ = max(prob.best.feasible, key=lambda c: c[0])
    return abs(uie_effect_db(ctrl, prob.model, prob.targets)) >= UIE_EFFECT_DB


def _refine(prob, point: dict, lqg: bool, objective: bool = False) -> None:
    """Pattern search: step each knob both ways, move to the best neighbour, halve the
    steps (in log) when none is better; the score is the worst slack (stop at the first
    point that meets every target) or, with ``objective``, the objective among the points
    that meet every target."""
    res = _run(prob, point, lqg)
    keys = [k for k in _STEPS if not (lqg and k == "tau_ratio")]
    scale, moves = 1.0, 0
    while moves < _REFINE_MOVES and scale >= 0.25:
        best_res, best_point = res, point
        for k in keys:
            for up in (True, False):
                q = _step(point, k, up, scale)
                if q is None:
                    continue
                r = _run(prob, q, lqg, hint=res[2] if objective else None)
                if r[0] and not objective:
                    return
                if r[:2] > best_res[:2]:
                    best_res, best_point = r, q
        if best_point is point:
            scale *= 0.5
            continue
        res, point, moves = best_res, best_point, moves + 1


def _step(point: dict, key: str, up: bool, scale: float = 1.0) -> dict | None:
    f = _STEPS[key] ** scale
    v = point[key] * (f if up else 1.0 / f)
    if key == "aim":
        v = round(v, 6)
        if abs(v - 1.0) > 0.08:
            return None
    return {**point, key: round(v, 9)}
