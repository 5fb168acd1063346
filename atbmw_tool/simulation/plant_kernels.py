"""Compiled models of the nonlinear plants, used by :mod:`.kernel`'s loops.

**Pneumatic cylinder** (:mod:`.pneumatic`): :func:`pneumatic_step`.

**Friction plant** (:mod:`atbmw_tool.friction`), with the input ``w = sat(u) - u0 + d`` held over
each step ``h`` and integrated by ``sub`` fixed RK4 sub-steps::

    x' = A x + b (w - F(c_v . x)),   F(v) = (F_c + dS exp(-(v/v_st)^2)) tanh(v/v_s) + F_v v + F_0

The friction plant is a :class:`FrictionPlant` (or any named tuple with its fields ``A``,
``B``, ``cv`` and ``friction``, such as :class:`.kernel.Plant`); ``friction`` (``P`` below) is
:meth:`~atbmw_tool.friction.Friction.kernel_parameters`: ``F_c, F_v, F_0, v_s,
dS = F_s - F_c, v_st``. Scratch arrays are passed in, so nothing is allocated per step.
With ``NUMBA_DISABLE_JIT=1`` these are plain Python (the tests' oracle).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = ["FrictionPlant", "friction_force", "friction_step", "friction_block_step", "pneumatic_step"]


class FrictionPlant(NamedTuple):
    """A linear plant with friction at its input, as the compiled steps read it.

    One plant: ``A`` (n, n), ``B``, ``cv`` (n,), ``friction`` (8,); a block of plants stored
    plant-last: ``A`` (n, n, B), ``B``, ``cv`` (n, B), ``friction`` (8, B).

    Attributes
    ----------
    A : array
        Continuous-time state matrix of the linear part.
    B : array
        The input column ``B[:, 0]``.
    cv : array
        The velocity row ``C A``.
    friction : array
        The friction law's parameters (:meth:`~atbmw_tool.friction.Friction.kernel_parameters`).
    G : (n, 3) array
        One plant: ``G[:, 0]`` is the friction's column when it acts past the input
        (:meth:`~atbmw_tool.friction.Friction.column`); the block steps hold it at the input.
    """

    A: np.ndarray
    B: np.ndarray
    cv: np.ndarray
    friction: np.ndarray
    G: np.ndarray


# ------------------------------------------------------------------ pneumatic cylinder

@njit(cache=True)
def _orifice(p1, p2, area, P):
    """ISO 6358 mass flow from ``p1`` to ``p2`` (see PneumaticCylinder._orifice)."""
    b, d, kf, norm = P[3], P[4], P[5], P[6]
    p_up = p1 if p1 > p2 else p2
    xr = (p1 - p2) / p_up
    r = 1.0 - abs(xr)
    if r <= b:
        phi = 1.0 if xr > 0 else (-1.0 if xr < 0 else 0.0)
    else:
        root = norm * xr / (xr * xr + d * d) ** 0.25
        phi = root * math.sqrt(max(1 + r - 2 * b, 0.0)) / (1 - b)
    return area * kf * p_up * phi


@njit(cache=True)
def _pneumatic_derivatives(pos, vel, p_a, p_b, u, force, P):
    """``(v, a, p_a', p_b')`` of the cylinder; ``P`` from ``kernel_parameters()``."""
    A_a, A_b, A_r = P[0], P[1], P[2]
    vmax, A_max, l_s, l_e, P_s, P_atm = P[7], P[8], P[9], P[10], P[11], P[12]
    sc = (vmax if u > vmax else -vmax if u < -vmax else u) / vmax
    o_sp = 0.5 * (sc + math.sqrt(sc * sc + 4 * l_s * l_s))
    o_sn = 0.5 * (-sc + math.sqrt(sc * sc + 4 * l_s * l_s))
    o_ep = 0.5 * (sc + math.sqrt(sc * sc + 4 * l_e * l_e))
    o_en = 0.5 * (-sc + math.sqrt(sc * sc + 4 * l_e * l_e))
    m_a = _orifice(P_s, p_a, A_max * o_sp, P) - _orifice(p_a, P_atm, A_max * o_en, P)
    m_b = _orifice(P_s, p_b, A_max * o_sn, P) - _orifice(p_b, P_atm, A_max * o_ep, P)
    V_a = P[13] + A_a * pos
    V_b = P[14] + A_b * (P[15] - pos)
    acc = (p_a * A_a - p_b * A_b - P_atm * A_r - P[16] * vel - force) / P[17]
    k, RT = P[18], P[19]
    return (vel, acc, k / V_a * (RT * m_a - p_a * A_a * vel),
            k / V_b * (RT * m_b + p_b * A_b * vel))


@njit(cache=True)
def pneumatic_step(x, u, force, dt, substeps, P):
    """Advance the cylinder state ``x`` (4,) in place by ``dt`` with RK4 sub-steps.

    After each sub-step the rod is clipped to the stroke ``[0, P[15]]`` and a velocity into
    a stop is zeroed.

    Parameters
    ----------
    x : (4,) float array
        ``(x [m], v [m/s], p_a [Pa], p_b [Pa])``; overwritten.
    u, force : float
        Valve command [V] and load force [N], held over the step.
    dt : float
        Step [s].
    substeps : int
        RK4 steps of ``dt / substeps``.
    P : (20,) float array
        ``PneumaticCylinder.kernel_parameters()``.

    Returns
    -------
    bool
        True when the new state is finite.

    Examples
    --------
    >>> from atbmw_tool.simulation.pneumatic import PneumaticCylinder
    >>> cyl = PneumaticCylinder()
    >>> x = cyl.initial_state()
    >>> bool(pneumatic_step(x, 1.0, 0.0, 1e-3, 10, cyl.kernel_parameters()))
    True
    >>> bool(x[1] > 0)  # a positive command pushes the rod out
    True
    """
    h = dt / substeps
    L = P[15]
    f = _pneumatic_derivatives
    x0, x1, x2, x3 = x[0], x[1], x[2], x[3]
    for _ in range(substeps):
        a0, a1, a2, a3 = f(x0, x1, x2, x3, u, force, P)
        b0, b1, b2, b3 = f(x0 + 0.5 * h * a0, x1 + 0.5 * h * a1, x2 + 0.5 * h * a2,
                           x3 + 0.5 * h * a3, u, force, P)
        c0, c1, c2, c3 = f(x0 + 0.5 * h * b0, x1 + 0.5 * h * b1, x2 + 0.5 * h * b2,
                           x3 + 0.5 * h * b3, u, force, P)
        d0, d1, d2, d3 = f(x0 + h * c0, x1 + h * c1, x2 + h * c2, x3 + h * c3, u, force, P)
        x0 += h / 6 * (a0 + 2 * b0 + 2 * c0 + d0)
        x1 += h / 6 * (a1 + 2 * b1 + 2 * c1 + d1)
        x2 += h / 6 * (a2 + 2 * b2 + 2 * c2 + d2)
        x3 += h / 6 * (a3 + 2 * b3 + 2 * c3 + d3)
        if (x0 <= 0 and x1 < 0) or (x0 >= L and x1 > 0):
            x1 = 0.0
        x0 = 0.0 if x0 < 0 else (L if x0 > L else x0)
    x[0], x[1], x[2], x[3] = x0, x1, x2, x3
    return math.isfinite(x0) and math.isfinite(x1) and math.isfinite(x2) and math.isfinite(x3)


# ------------------------------------------------------------------ friction plant


@njit(cache=True, inline="always")
def friction_force(v, P):
    """``F(v)`` in input units (see the module docstring)."""
    g = P[0]
    if P[4] != 0.0:
        z = v / P[5]
        g += P[4] * math.exp(-z * z)
    return g * math.tanh(v / P[3]) + P[1] * v + P[2]


@njit(cache=True, inline="always")
def _rhs(plant, x, w, K, row, src, c):
    """``K[row] = A z + b (w - F(cv . z))`` at ``z = x + c K[src]`` (``z = x`` when ``src < 0``),
    or ``A z + b w - g F`` when the friction acts past the input (``P[6]``, ``g = G[:, 0]``);
    ``z`` is kept in ``K[4]``. Writing into rows of one scratch array, not views of it, keeps
    the RK4 stages free of per-call array objects."""
    A, b, cv, P = plant.A, plant.B, plant.cv, plant.friction
    n = x.size
    v = 0.0
    for l in range(n):
        z = x[l] + c * K[src, l] if src >= 0 else x[l]
        K[4, l] = z
        v += cv[l] * z
    if P[6] != 0.0:  # past the input: A z + b w - g F, g the column plant.G[:, 0]
        F = friction_force(v, P)
        g = plant.G
        for m in range(n):
            acc = 0.0
            for l in range(n):
                acc += A[m, l] * K[4, l]
            K[row, m] = acc + b[m] * w - g[m, 0] * F
        return
    f = w - friction_force(v, P)
    for m in range(n):
        acc = 0.0
        for l in range(n):
            acc += A[m, l] * K[4, l]
        K[row, m] = acc + b[m] * f


@njit(cache=True)
def friction_step(plant, x, w, h, sub, K):
    """Advance ``x`` (n,) in place over ``h`` by ``sub`` RK4 steps with the input ``w`` held.

    Parameters
    ----------
    plant : FrictionPlant
        One plant: ``A`` (n, n), ``B``, ``cv`` (n,) and ``friction`` (8,).
    x : (n,) array
        State, overwritten.
    w : float
        Input (input units) held over the step.
    h : float
        Step [s].
    sub : int
        RK4 sub-steps.
    K : (5, n) array
        Scratch.

    Examples
    --------
    A unit mass with 1 N of Coulomb friction pushed by 2 N from rest: after 1 s its velocity
    is 1 m/s.

    >>> import numpy as np
    >>> from atbmw_tool.friction import Friction
    >>> A, b, cv = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 1.0]), np.array([0.0, 1.0])
    >>> x, K = np.zeros(2), np.zeros((5, 2))
    >>> plant = FrictionPlant(A, b, cv, Friction(coulomb=1.0, smoothing=1e-3).kernel_parameters(),
    ...                       np.zeros((2, 3)))
    >>> for _ in range(1000):
    ...     friction_step(plant, x, 2.0, 1e-3, 2, K)
    >>> round(float(x[1]), 3)
    1.0
    """
    hs = h / sub
    n = x.size
    for _ in range(sub):
        _rhs(plant, x, w, K, 0, -1, 0.0)
        _rhs(plant, x, w, K, 1, 0, 0.5 * hs)
        _rhs(plant, x, w, K, 2, 1, 0.5 * hs)
        _rhs(plant, x, w, K, 3, 2, hs)
        for m in range(n):
            x[m] += hs / 6 * (K[0, m] + 2 * K[1, m] + 2 * K[2, m] + K[3, m])


@njit(cache=True, inline="always")
def _block_rhs(plant, X, W, out, v):
    """``out[:, p] = A_p X[:, p] + b_p (W[p] - F_p(cv_p . X[:, p]))`` for a block (plant-last)."""
    A, b, cv, P = plant.A, plant.B, plant.cv, plant.friction
    n, B = X.shape
    for p in range(B):
        v[p] = 0.0
    for l in range(n):
        for p in range(B):
            v[p] += cv[l, p] * X[l, p]
    for p in range(B):
        v[p] = W[p] - friction_force(v[p], P[:, p])
    for m in range(n):
        for p in range(B):
            out[m, p] = 0.0
        for l in range(n):
            for p in range(B):
                out[m, p] += A[m, l, p] * X[l, p]
        for p in range(B):
            out[m, p] += b[m, p] * v[p]


@njit(cache=True)
def friction_block_step(plant, X, W, h, sub, K, v):
    """:func:`friction_step` for a block of plants stored plant-last (``X`` (n, B), ``plant``
    a :class:`FrictionPlant` of ``A`` (n, n, B), ``B``/``cv`` (n, B), ``friction`` (8, B),
    ``W`` (B,)); ``K`` (5, n, B) and ``v`` (B,) are scratch. Per plant, the arithmetic is
    :func:`friction_step`'s, in the same order."""
    hs = h / sub
    n, B = X.shape
    k1, k2, k3, k4, tmp = K[0], K[1], K[2], K[3], K[4]
    for _ in range(sub):
        _block_rhs(plant, X, W, k1, v)
        for m in range(n):
            for p in range(B):
                tmp[m, p] = X[m, p] + 0.5 * hs * k1[m, p]
        _block_rhs(plant, tmp, W, k2, v)
        for m in range(n):
            for p in range(B):
                tmp[m, p] = X[m, p] + 0.5 * hs * k2[m, p]
        _block_rhs(plant, tmp, W, k3, v)
        for m in range(n):
            for p in range(B):
                tmp[m, p] = X[m, p] + hs * k3[m, p]
        _block_rhs(plant, tmp, W, k4, v)
        for m in range(n):
            for p in range(B):
                X[m, p] += hs / 6 * (k1[m, p] + 2 * k2[m, p] + 2 * k3[m, p] + k4[m, p])
