"""An input dead time, exact: the modified z-transform of the zero-order hold.

With the input delayed by ``tau = m dt + f`` (0 <= f < dt), the held input switches inside
every sample interval, at ``f`` after its start: u[k-m-1] acts over the first ``f`` and
u[k-m] over the remaining ``dt - f``. Hence, exactly,

    x[k+1] = Ad x[k] + G0 u[k-m] + G1 u[k-m-1],
    G0 = Gamma(dt - f) B,  G1 = exp(A (dt - f)) Gamma(f) B,  G0 + G1 = Gamma(dt) B,

with ``Gamma(h) = int_0^h exp(A s) ds``: the input enters through two lagged copies of u and
the state keeps its order (no delay states). A whole-sample delay (f = 0) has one lagged copy.
:func:`atbmw_tool.lti.discretize.delayed_zoh` is the same model with the delay line as states.
"""

from __future__ import annotations

import numpy as np

from ..lti.discretize import delay_split
from .structures import _block_exponential, block_exponential_with_derivatives

__all__ = ["lagged_inputs", "delayed_gains", "delayed_gains_with_derivatives"]


def lagged_inputs(u: np.ndarray, m: int, fractional: bool) -> np.ndarray:
    """The lagged copies ``u[k-m]`` (and ``u[k-m-1]`` when ``fractional``), shape (p, N).

    Before the record the input is zero (the actuator at rest), as the simulator's delay line.

    Examples
    --------
    >>> lagged_inputs(np.array([1.0, 2.0, 3.0]), 1, True)
    array([[0., 1., 2.],
           [0., 0., 1.]])
    """
    u = np.asarray(u, dtype=float)
    rows = []
    for lag in (m, m + 1) if fractional else (m,):
        lag = min(lag, u.size)
        rows.append(np.concatenate([np.zeros(lag), u[:u.size - lag]]))
    return np.array(rows)


def delayed_gains(A: np.ndarray, B: np.ndarray, dt: float, f: float) -> np.ndarray:
    """The input gains ``[G0, G1]`` (n, 2) of a delay's fraction ``f`` (``[Gamma(dt) B]`` if 0).

    Examples
    --------
    Half a sample of delay in front of an integrator splits the sample's input evenly:

    >>> delayed_gains(np.zeros((1, 1)), np.ones((1, 1)), 1.0, 0.5)
    array([[0.5, 0.5]])
    """
    if f == 0.0:
        return _block_exponential(A, dt)[2] @ B
    _, E0, G0 = _block_exponential(A, dt - f)
    _, _, Gf = _block_exponential(A, f)
    return np.hstack([G0 @ B, E0 @ Gf @ B])


def delayed_gains_with_derivatives(A, B, dt: float, f: float, dA, dB):
    """:func:`delayed_gains` and their derivatives (P, n, p) along ``dA`` (P, n, n), ``dB``.

    The derivatives of ``exp(A h)`` and ``Gamma(h)`` are the Frechet derivatives of the block
    exponential (:func:`.structures.block_exponential_with_derivatives`).
    """
    steps = (dt,) if f == 0.0 else (dt - f, f)
    blocks = [block_exponential_with_derivatives(A, h, dA) for h in steps]
    E0, G0, dE0, dG0 = blocks[0]
    gains = [G0 @ B]
    dgains = [dG0 @ B + G0 @ dB]
    if f:
        _, Gf, _, dGf = blocks[1]
        gains.append(E0 @ Gf @ B)
        dgains.append(dE0 @ Gf @ B + E0 @ dGf @ B + E0 @ Gf @ dB)
    return np.hstack(gains), np.concatenate(dgains, axis=2)

