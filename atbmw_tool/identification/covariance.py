"""Parameter covariance of a least-squares fit whose residuals are coloured.

Gauss-Newton's ``sigma^2 (J^T J)^-1`` holds for white residuals only. An output-error fit
(simulation focus, every friction fit) leaves coloured residuals, and its ``sigma`` from that
formula are too small. The covariance that holds for coloured residuals is the sandwich with
the residual autocovariance (Ljung, *System Identification*, 2nd ed., eq. 9.42 for the
output-error case; Hannan; in econometrics the Newey-West estimator)::

    P = G^-1 M G^-1,   G = J^T J,
    M = sum_{|l| <= L} w_l r_e(l) sum_k J_k J_{k-l}^T,   r_e(l) = (1/N) sum_k e_k e_{k-l}

with ``J`` (N, d) the Jacobian of the residuals (or of the predictions: the sign cancels)
with respect to the free parameters at the optimum and ``w_l`` a lag window (Bartlett or
Parzen, both with a non-negative spectral window, so ``M`` and ``P`` are positive
semidefinite). ``M = J^T (C J)`` with ``C`` the banded Toeplitz matrix of the windowed
autocovariance; ``C J`` is one FFT convolution per column of ``J``, so the cost is
``O(d N log N)`` whatever ``L`` is.

The residual autocovariance is scaled by ``N / (N - d)``, the degrees of freedom of the
classical ``sigma^2 = sum e^2 / (N - d)``: with ``L = 0`` (white residuals) the sandwich is
the classical covariance up to ``G^-1 (J^T J) G^-1 = G^-1`` exactly. The residuals are used as
they are, not de-meaned: a constant offset the model lacks counts as coloured error.

Number of lags ``L`` (:func:`choose_lags`), when not given: the first lag ``l0`` after which
the residual autocorrelation stays inside its 99 % band for ``RUN_LAGS`` consecutive lags,
the band being Bartlett's (the one for an MA(l-1) process, ``2.576 sqrt((1 + 2 sum_{j<l}
rho_j^2) / N)``, which reduces to ``2.576 / sqrt(N)`` for white residuals); then ``L =
SAFETY_FACTOR * l0``, capped at ``N // MAX_LAG_FRACTION``. White residuals give ``L = 0``
most of the time.

Numerics only: arrays in, a frozen dataclass out; nothing reads files.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import fft as sfft

from ..errors import AtbmwWarning, DataError

__all__ = ["SandwichCovariance", "sandwich_covariance", "choose_lags", "lag_window",
           "residual_autocovariance", "scaled_pinv", "white_covariance", "delta_std",
           "RUN_LAGS", "SAFETY_FACTOR", "MAX_LAG_FRACTION", "WINDOWS"]

#: Consecutive lags the autocorrelation must stay inside its 99 % band (:func:`choose_lags`).
RUN_LAGS = 20
#: ``L = SAFETY_FACTOR * l0``: the window's taper must not cut the correlation that is there.
SAFETY_FACTOR = 4
#: ``L <= N // MAX_LAG_FRACTION``.
MAX_LAG_FRACTION = 10
#: The lag windows :func:`lag_window` knows.
WINDOWS = ("bartlett", "parzen")
#: The two-sided 99 % point of the standard normal distribution.
_Z99 = 2.5758293035489004
#: The relative rank tolerance of :func:`scaled_pinv`.
_RCOND = 1e-13


def scaled_pinv(G: np.ndarray) -> np.ndarray:
    """The inverse of a Gram matrix ``G = J^T J`` with diagonal scaling (a pseudo-inverse,
    relative tolerance 1e-13, if it is rank deficient).

    Parameters
    ----------
    G : (d, d) array
        Symmetric positive semidefinite.

    Returns
    -------
    (d, d) array
        ``S^-1 pinv(S^-1 G S^-1) S^-1`` with ``S = diag(sqrt(diag(G)))`` (a zero diagonal
        entry is scaled by 1, its row and column of the result are 0).

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.identification.covariance import scaled_pinv
    >>> G = np.array([[4.0, 1.0], [1.0, 2.0]])
    >>> bool(np.allclose(scaled_pinv(G), np.linalg.inv(G)))
    True
    >>> scaled_pinv(np.diag([4.0, 0.0])).tolist()
    [[0.25, 0.0], [0.0, 0.0]]
    """
    return white_covariance(G, 1.0)


def white_covariance(JTJ: np.ndarray, sigma2: float) -> np.ndarray:
    """Gauss-Newton's covariance for white residuals, ``sigma2 (J^T J)^-1``, the inverse
    with the diagonal scaling of :func:`scaled_pinv`.

    Parameters
    ----------
    JTJ : (d, d) array
        The Gram matrix ``J^T J`` of the Jacobian at the optimum.
    sigma2 : float
        The residual variance, usually ``sum e^2 / (N - d)``.

    Returns
    -------
    (d, d) array

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.identification.covariance import white_covariance
    >>> white_covariance(np.diag([4.0, 100.0]), 2.0).tolist()
    [[0.5, 0.0], [0.0, 0.02]]
    """
    JTJ = np.asarray(JTJ, dtype=float)
    s = np.sqrt(np.diag(JTJ)).copy()
    s[s == 0] = 1.0
    Ginv = np.linalg.pinv(JTJ / np.outer(s, s), rcond=_RCOND, hermitian=True)
    return sigma2 * Ginv / np.outer(s, s)


def residual_autocovariance(e: np.ndarray, max_lag: int) -> np.ndarray:
    """The biased residual autocovariance ``r_e(l) = (1/N) sum_{k=l}^{N-1} e_k e_{k-l}``,
    ``l = 0..max_lag`` (one FFT; not de-meaned).

    Parameters
    ----------
    e : (N,) array
        The residuals.
    max_lag : int
        The largest lag, ``0 <= max_lag < N``.

    Returns
    -------
    (max_lag + 1,) array

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.identification.covariance import residual_autocovariance
    >>> np.round(residual_autocovariance(np.array([1.0, 2.0, 3.0]), 2) * 3, 12).tolist()
    [14.0, 8.0, 3.0]
    """
    e = np.asarray(e, dtype=float)
    N = e.size
    if not 0 <= max_lag < N:
        raise DataError(f"max_lag must be in [0, {N - 1}], got {max_lag}", field="max_lag")
    n = sfft.next_fast_len(N + max_lag + 1, real=True)
    E = sfft.rfft(e, n)
    r = sfft.irfft(E.real ** 2 + E.imag ** 2, n)[:max_lag + 1]
    return r / N


def lag_window(lags: int, window: str = "bartlett") -> np.ndarray:
    """The lag window ``w_l``, ``l = 0..lags``, with ``x = l / (lags + 1)``: Bartlett
    ``1 - x``; Parzen ``1 - 6x^2 + 6x^3`` (``x <= 1/2``), ``2 (1 - x)^3`` (``x > 1/2``).
    Both have a non-negative Fourier transform, so the windowed autocovariance stays a
    positive semidefinite sequence.

    Parameters
    ----------
    lags : int
        ``L >= 0``; ``w_0 = 1`` and ``w_L > 0``.
    window : {"bartlett", "parzen"}

    Returns
    -------
    (lags + 1,) array

    Examples
    --------
    >>> from atbmw_tool.identification.covariance import lag_window
    >>> lag_window(3).tolist()
    [1.0, 0.75, 0.5, 0.25]
    >>> lag_window(3, "parzen").tolist()
    [1.0, 0.71875, 0.25, 0.03125]
    """
    if window not in WINDOWS:
        raise DataError(f"unknown lag window {window!r}", field="window",
                        hint=f"use one of {', '.join(WINDOWS)}")
    x = np.arange(lags + 1) / (lags + 1)
    if window == "bartlett":
        return 1.0 - x
    return np.where(x <= 0.5, 1.0 - 6.0 * x ** 2 + 6.0 * x ** 3, 2.0 * (1.0 - x) ** 3)


def choose_lags(e: np.ndarray) -> tuple[int, bool]:
    """The number of lags ``L`` of the sandwich for the residuals ``e`` (the rule of the
    module docstring) and whether the cap ``N // MAX_LAG_FRACTION`` cut it.

    Parameters
    ----------
    e : (N,) array
        The residuals, ``N >= 2``.

    Returns
    -------
    lags : int
        ``SAFETY_FACTOR * l0``, at most ``N // MAX_LAG_FRACTION``.
    capped : bool
        True if ``SAFETY_FACTOR * l0`` exceeds the cap (or the autocorrelation never settles
        inside its band): ``lags`` is then the cap, and the covariance a lower bound.

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.identification.covariance import choose_lags
    >>> rng = np.random.default_rng(0)
    >>> choose_lags(rng.standard_normal(20000))
    (0, False)
    >>> v = np.convolve(rng.standard_normal(20000), 0.8 ** np.arange(60))[:20000]
    >>> L, capped = choose_lags(v)
    >>> 40 <= L <= 200, capped
    (True, False)
    """
    e = np.asarray(e, dtype=float)
    N = e.size
    cap = N // MAX_LAG_FRACTION
    top = min(N - 1, cap + RUN_LAGS)
    r = residual_autocovariance(e, top)
    if r[0] <= 0 or top < 1:
        return 0, False
    rho = r[1:] / r[0]                          # lags 1..top
    band = _Z99 * np.sqrt((1.0 + 2.0 * np.concatenate(([0.0], np.cumsum(rho[:-1] ** 2)))) / N)
    outside = np.concatenate(([0], np.cumsum(np.abs(rho) > band)))   # outside[l]: lags 1..l
    run = min(RUN_LAGS, top)
    starts = np.arange(0, top - run + 1)        # l0 = start: lags l0+1..l0+run all inside
    quiet = outside[starts + run] - outside[starts] == 0
    hits = starts[quiet]
    if hits.size == 0 or SAFETY_FACTOR * hits[0] > cap:
        return cap, True
    return int(SAFETY_FACTOR * hits[0]), False


@dataclass(frozen=True, eq=False)
class SandwichCovariance:
    """The parameter covariance of a least-squares fit that holds for coloured residuals.

    Attributes
    ----------
    covariance : (d, d) array
        The sandwich ``G^-1 M G^-1`` (module docstring); symmetric positive semidefinite.
    white : (d, d) array
        Gauss-Newton's ``sigma^2 (J^T J)^-1``, ``sigma^2 = sum e^2 / (N - d)``, for comparison.
    std : (d,) array
        ``sqrt(diag(covariance))``.
    white_std : (d,) array
        ``sqrt(diag(white))``.
    inflation : (d,) array
        ``std / white_std`` (NaN where ``white_std`` is 0, a parameter the data do not see).
    lags : int
        The number of lags ``L`` of the window.
    window : str
        ``"bartlett"`` or ``"parzen"``.
    capped : bool
        True if the automatic ``L`` hit the cap ``N // MAX_LAG_FRACTION``.
    method : str
        One line for a model spec, e.g. ``"sandwich, residual autocovariance, Bartlett
        window, L=120 lags"``.

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.identification.covariance import sandwich_covariance
    >>> rng = np.random.default_rng(1)
    >>> J = rng.standard_normal((5000, 2))
    >>> res = sandwich_covariance(J, rng.standard_normal(5000), lags=0)
    >>> res.covariance.shape, res.lags, bool(np.allclose(res.inflation, 1.0))
    ((2, 2), 0, True)
    """

    covariance: np.ndarray
    white: np.ndarray
    std: np.ndarray
    white_std: np.ndarray
    inflation: np.ndarray
    lags: int
    window: str
    capped: bool
    method: str


def _checked(J, e) -> tuple[np.ndarray, np.ndarray]:
    """``J`` (N, d) and ``e`` (N,) as float arrays, or a :class:`DataError` naming the fix."""
    J = np.asarray(J, dtype=float)
    e = np.asarray(e, dtype=float)
    if J.ndim != 2:
        raise DataError(f"the Jacobian must be an (N, d) array, got shape {J.shape}",
                        field="J", hint="pass one column per free parameter")
    if e.ndim != 1 or e.size != J.shape[0]:
        raise DataError(f"the residuals must be an (N,) array with N = {J.shape[0]} (the "
                        f"Jacobian's rows), got shape {e.shape}", field="e")
    N, d = J.shape
    if d < 1 or N <= d:
        raise DataError(f"need more samples than parameters, got N = {N}, d = {d}",
                        field="J", hint="fit on a longer record or free fewer parameters")
    if not np.all(np.isfinite(J)):
        raise DataError("the Jacobian has NaN or infinite entries", field="J",
                        hint="check the fit converged and the model is finite at the optimum")
    if not np.all(np.isfinite(e)):
        raise DataError("the residuals have NaN or infinite entries", field="e",
                        hint="check the fit converged and the model is finite at the optimum")
    return J, e


def _windowed_product(J: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``M = J^T (C J)`` with ``C`` the symmetric banded Toeplitz matrix of ``c`` (lags
    ``0..L``): one FFT convolution per column, zero-padded so nothing wraps around."""
    N, L = J.shape[0], c.size - 1
    if L == 0:
        return c[0] * (J.T @ J)
    n = sfft.next_fast_len(N + L, real=True)
    kernel = np.zeros(n)
    kernel[:L + 1] = c
    kernel[n - L:] = c[:0:-1]                   # c_{-l} = c_l at n - l
    CJ = sfft.irfft(sfft.rfft(J, n, axis=0) * sfft.rfft(kernel)[:, None], n, axis=0)[:N]
    M = J.T @ CJ
    return 0.5 * (M + M.T)


def sandwich_covariance(J: np.ndarray, e: np.ndarray, *, lags: int | None = None,
                        window: str = "bartlett") -> SandwichCovariance:
    """The parameter covariance of a least-squares fit that holds for coloured residuals:
    the sandwich with the windowed residual autocovariance (module docstring), next to
    Gauss-Newton's white-residual covariance.

    Parameters
    ----------
    J : (N, d) array
        The Jacobian of the residuals (or of the predictions) with respect to the free
        parameters at the optimum, on the same scale as ``e``; ``N > d``, finite.
    e : (N,) array
        The residuals at the optimum, finite.
    lags : int, optional
        The number of lags ``L``, ``0 <= L < N``; by default :func:`choose_lags` (which
        warns with :class:`~atbmw_tool.errors.AtbmwWarning` when it hits its cap).
    window : {"bartlett", "parzen"}
        The lag window (:func:`lag_window`).

    Returns
    -------
    SandwichCovariance

    Raises
    ------
    DataError
        ``J`` not (N, d), ``e`` not (N,), ``N <= d``, a NaN or infinite entry, ``lags``
        outside ``[0, N)`` or an unknown window.

    Examples
    --------
    A regression on a slow regressor with AR(1) noise: the white sigma is about 3.6 times
    too small (the exact ratio is ``sqrt((1 + 0.9*0.95) / (1 - 0.9*0.95)) = 3.58``).

    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> from atbmw_tool.identification.covariance import sandwich_covariance
    >>> rng = np.random.default_rng(2)
    >>> x = lfilter([1.0], [1.0, -0.95], rng.standard_normal(40000))
    >>> v = lfilter([1.0], [1.0, -0.9], rng.standard_normal(40000))
    >>> J = x[:, None]
    >>> e = v - x * (x @ v) / (x @ x)
    >>> res = sandwich_covariance(J, e)
    >>> bool(3.0 < res.inflation[0] < 4.2), res.method.startswith("sandwich")
    (True, True)
    """
    J, e = _checked(J, e)
    N, d = J.shape
    lag_window(0, window)                       # refuses an unknown window before any work
    capped = False
    if lags is None:
        lags, capped = choose_lags(e)
        if capped:
            warnings.warn(f"the residual autocorrelation lasts too long for the window's cap "
                          f"of N/{MAX_LAG_FRACTION} = {lags} lags; the sandwich standard "
                          f"deviations are a lower bound (the model misses slow dynamics or drift)",
                          AtbmwWarning, stacklevel=2)
    elif not (isinstance(lags, (int, np.integer)) and 0 <= lags < N):
        raise DataError(f"lags must be an integer in [0, {N - 1}], got {lags!r}", field="lags")
    w = lag_window(int(lags), window)
    c = w * residual_autocovariance(e, int(lags)) * (N / (N - d))
    Ginv = scaled_pinv(J.T @ J)
    P = Ginv @ _windowed_product(J, c) @ Ginv
    P = 0.5 * (P + P.T)
    white = white_covariance(J.T @ J, float(e @ e) / (N - d))
    std = np.sqrt(np.clip(np.diag(P), 0.0, None))
    white_std = np.sqrt(np.clip(np.diag(white), 0.0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        inflation = np.where(white_std > 0, std / np.where(white_std > 0, white_std, 1.0), np.nan)
    method = (f"sandwich, residual autocovariance, {window.capitalize()} window, "
              f"L={int(lags)} lags" + (f" (capped at N/{MAX_LAG_FRACTION})" if capped else ""))
    for a in (P, white, std, white_std, inflation):
        a.setflags(write=False)
    return SandwichCovariance(covariance=P, white=white, std=std, white_std=white_std,
                              inflation=inflation, lags=int(lags), window=window, capped=capped,
                              method=method)


def delta_std(f, values: dict, names, covariance, rel_step: float, floor: float):
    """``f(values)`` (m,) and its σ (m,) by the delta method: central differences of ``f``
    along each of ``names`` (the order of ``covariance``) that ``values`` holds, by
    ``rel_step * max(|v|, floor)``; σ is NaN for an empty or a non-finite ``covariance``.

    Examples
    --------
    >>> import numpy as np
    >>> delta_std(lambda v: 2.0 * v["a"], {"a": 1.0}, ("a", "K1"), np.diag([0.25, 1.0]),
    ...           1e-6, 1e-9)[1].round(9).tolist()
    [1.0]
    """
    base = np.atleast_1d(np.asarray(f(values), dtype=float))
    J = np.zeros((base.size, len(names)))
    for j, name in enumerate(names):
        if name in values:
            h = rel_step * max(abs(values[name]), floor)
            hi, lo = dict(values), dict(values)
            hi[name] += h
            lo[name] -= h
            J[:, j] = (np.atleast_1d(f(hi)) - np.atleast_1d(f(lo))) / (2 * h)
    if not (np.size(covariance) and np.all(np.isfinite(covariance))):
        return base, np.full(base.size, np.nan)
    return base, np.sqrt(np.clip(np.diag(J @ covariance @ J.T), 0.0, None))
