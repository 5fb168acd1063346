"""Loop figures of many loops at once, read off a frequency grid, vectorized over loops.

The design-by-targets search (:func:`atbmw_tool.tuning.target_eval.evaluate`) evaluates
hundreds of candidate controllers on up to a few hundred plants. Each figure here is the grid
version of what :func:`atbmw_tool.analysis.margins.loop_margins` computes exactly
(same conventions: the loop broken at the plant input, ``L = -G_uy P``; the reported
phase margin is the crossover with the smallest ``|PM|``; the gain margin is
two-sided, the phase crossover with the smallest ``|GM in dB|``). Crossings are
interpolated linearly in log-frequency between grid points; the test suite checks
the figures against ``loop_margins``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["step_peak", "frequency_figures", "grid_bandwidth"]


def step_peak(A, Br, Cu, Du, t) -> np.ndarray:
    """Peak ``|u(t)|`` of unit-step responses of stacked stable systems, by eigen-decomposition.

    Parameters
    ----------
    A : (k, N, N) array
    Br : (k, N, 1) array
    Cu : (k, 1, N) array
    Du : (k, 1, 1) array
    t : (M,) array
        Time grid (s), starting at 0.

    Returns
    -------
    (k,) array

    Examples
    --------
    >>> A = np.array([[[-2.0]]]); B = np.array([[[2.0]]])
    >>> C = np.array([[[-1.0]]]); D = np.array([[[1.0]]])   # u = 1 - y, y -> 1
    >>> float(step_peak(A, B, C, D, np.linspace(0, 5, 50))[0])
    1.0
    """
    lam, V = np.linalg.eig(A)  # (k, N), (k, N, N)
    coef = np.linalg.solve(V, Br.astype(complex))[..., 0]  # (k, N)
    out_w = (Cu.astype(complex) @ V)[:, 0, :]  # (k, N)
    lt = lam[:, None, :] * t[None, :, None]
    with np.errstate(over="ignore", invalid="ignore"):
        small = np.abs(lam) < 1e-12
        phi = np.where(small[:, None, :], t[None, :, None],
                       np.expm1(lt) / np.where(small, 1.0, lam)[:, None, :])
    u = np.real(np.einsum("kmn,kn->km", phi, out_w * coef)) + Du[:, 0, 0][:, None]
    return np.max(np.abs(u), axis=1)


def _crossings(x: np.ndarray, f: np.ndarray, mask=None):
    """Per row, log-interpolated abscissae where ``f`` changes sign (list of arrays)."""
    sign = np.sign(f)
    idx = sign[:, :-1] * sign[:, 1:] < 0
    if mask is not None:
        idx &= mask
    rows, cols = np.nonzero(idx)
    fa, fb = f[rows, cols], f[rows, cols + 1]
    frac = fa / (fa - fb)
    xc = x[cols] + frac * (x[cols + 1] - x[cols])
    return rows, cols, frac, xc


def grid_bandwidth(mag, level, w) -> np.ndarray:
    """Per row, the first frequency where ``mag`` falls below ``level``, interpolated linearly
    in log-frequency between that grid point and the one before it.

    Parameters
    ----------
    mag : (k, N) array
        Magnitudes (of ``r -> y``) on the grid ``w``.
    level : float or (k,) array
        The level of each row (``|T(0)|`` 3 dB down).
    w : (N,) array

    Returns
    -------
    (k,) array
        ``inf`` where a row never falls below its level.

    Examples
    --------
    >>> w = np.array([1.0, 10.0, 100.0])
    >>> grid_bandwidth(np.array([[1.0, 0.8, 0.6], [1.0, 1.0, 1.0]]), 0.7, w).round(6).tolist()
    [31.622777, inf]
    """
    below = mag < np.reshape(level, (-1, 1))
    i1 = np.maximum(np.argmax(below, axis=1), 1)
    r = np.arange(mag.shape[0])
    m0, m1 = mag[r, i1 - 1], mag[r, i1]
    x = np.log(w)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        bw = np.exp(x[i1 - 1] + (m0 - level) / (m0 - m1) * (x[i1] - x[i1 - 1]))
    return np.where(below.any(axis=1), bw, np.inf)


def frequency_figures(L, T, dc, w, stable, *, nyquist: bool = False) -> dict:
    """Margins, Ms, bandwidth and delay margin of loops given on a frequency grid.

    Parameters
    ----------
    L : (k, N) complex array
        Return ratios on the grid ``w`` (``L(jw)``, or ``L(exp(j w dt))`` for a sampled
        loop, whose grid then ends at Nyquist).
    T : (k, N) complex array
        ``r -> y`` on the same grid.
    dc : (k,) array
        ``|T|`` at DC.
    w : (N,) array
    stable : (k,) bool array
    nyquist : bool
        The grid's last point is Nyquist, where a sampled ``L`` is real: a negative real
        value there is a phase crossover.

    Returns
    -------
    dict of (k,) arrays
        ``phase_margin`` (deg, the crossover of smallest ``|PM|``), ``gain_margin_db``
        (two-sided: the smallest ``|GM|`` in dB), ``Ms``, ``bandwidth``, ``crossover``
        (the highest gain crossover), ``delay_margin`` (s, ``min PM_i / w_i``).
    """
    x = np.log(w)
    kk = L.shape[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        magL = np.abs(L)
        rows, cols, frac, xc = _crossings(x, np.log(magL))
        ph = np.angle(-L)
        dph = np.angle(np.exp(1j * (ph[rows, cols + 1] - ph[rows, cols])))
        pm_i = np.degrees(np.angle(np.exp(1j * (ph[rows, cols] + frac * dph))))
        pm = np.full(kk, np.inf)
        wgc = np.zeros(kk)
        dm = np.full(kk, np.inf)
        if rows.size:
            np.maximum.at(wgc, rows, np.exp(xc))
            order = np.lexsort((np.abs(pm_i), rows))
            first = np.unique(rows[order], return_index=True)[1]
            pm[rows[order][first]] = pm_i[order][first]
            np.minimum.at(dm, rows, np.mod(np.radians(pm_i), 2 * np.pi) / np.exp(xc))
        neg = (L.real[:, :-1] < 0) & (L.real[:, 1:] < 0)
        rows, cols, frac, xc = _crossings(x, L.imag / magL, mask=neg)
        lg = np.log(magL)
        gm_i = -20 / np.log(10) * (lg[rows, cols] + frac * (lg[rows, cols + 1] - lg[rows, cols]))
        gm = np.full(kk, np.inf)
        if rows.size:
            np.minimum.at(gm, rows, np.abs(gm_i))
        if nyquist:
            at_nyq = L[:, -1].real < 0
            gm = np.where(at_nyq, np.minimum(gm, np.abs(20 * np.log10(magL[:, -1]))), gm)
        S = np.abs(1.0 / (1.0 + L))
        Ms = np.where(stable, np.nanmax(S, axis=1), np.inf)
        bw = np.where(stable, grid_bandwidth(np.abs(T), dc * 10 ** (-3 / 20), w), np.nan)
    return {"phase_margin": pm, "gain_margin_db": gm, "Ms": Ms, "bandwidth": bw,
            "crossover": wgc, "delay_margin": np.where(stable, dm, 0.0)}
