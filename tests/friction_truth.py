"""A friction plant solved exactly, sample by sample, with numpy and the set-valued sign.

``x1' = x2``, ``x2' = -x2 / tau + (K / tau) (u - F_c sgn(x2))`` with sticking: at ``x2 = 0`` the
plant stays at rest while ``|u| <= F_s`` (``F_s >= F_c``, stiction). Between events the
velocity relaxes exponentially, so each sample is solved in closed form, with the zero
crossing of the velocity found exactly. This law differs from the smooth sign the fit uses.
"""

from __future__ import annotations

import math

import numpy as np


def _advance(x, v, u, h, K, tau, Fc, Fs):
    """Position and velocity after ``h`` s of constant ``u``, events included."""
    while h > 0.0:
        if v == 0.0:
            if abs(u) <= Fs:
                return x, 0.0
            s = math.copysign(1.0, u)
        else:
            s = math.copysign(1.0, v)
        v_inf = K * (u - Fc * s)
        if v != 0.0 and v_inf * s < 0.0:  # decelerating toward 0: does it get there within h?
            tc = tau * math.log((v - v_inf) / (0.0 - v_inf))
            if tc < h:
                x += v_inf * tc + (v - v_inf) * tau * (1.0 - math.exp(-tc / tau))
                v, h = 0.0, h - tc
                continue
        if v == 0.0 and v_inf * s <= 0.0:  # breakaway impossible against the Coulomb level
            return x, 0.0
        e = math.exp(-h / tau)
        x += v_inf * h + (v - v_inf) * tau * (1.0 - e)
        v = v_inf + (v - v_inf) * e
        return x, v
    return x, v


def lead_screw_log(u, dt, *, K=40.0, tau=0.02, coulomb=0.25, static=0.25, noise=0.0, seed=0):
    """Position ``y`` (N,) of the lead-screw actuator driven by ``u`` held over each sample."""
    rng = np.random.default_rng(seed)
    x, v = 0.0, 0.0
    y = np.empty(len(u))
    for k, uk in enumerate(np.asarray(u, dtype=float)):
        y[k] = x
        x, v = _advance(x, v, float(uk), dt, K, tau, coulomb, static)
    return y + noise * rng.standard_normal(y.size)
