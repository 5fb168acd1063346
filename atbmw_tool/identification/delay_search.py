"""Estimating an input dead time with the prediction-error fit.

As MATLAB's ``delayest`` and then ``tfest``/``ssest`` with ``InputDelay`` free:

1. **Grid.** The structure is fitted (one start) at every whole-sample delay from 0 up to
   :func:`delay_grid_limit`, each fit warm-started from the previous one; the search stops
   once the loss has stayed above its minimum for :data:`PATIENCE` grid points.
2. **Refinement.** The loss, minimised over the other parameters at each delay (the
   profile), is minimised over the delay within one sample either side of the grid's best
   (bounded Brent, :func:`scipy.optimize.minimize_scalar`). A fractional delay is exact: the
   modified z-transform of the zero-order hold (:func:`.structures.delayed_gains`). The
   optimum of the profile is the joint optimum of all the parameters.
3. **The fit** at that delay, from the refinement's parameters, and the covariance of all the parameters, the
   delay's column by central differences of the predictions.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np

from ..errors import DataError

__all__ = ["identify_with_delay", "delay_grid_limit", "hold_zeros_for_delay", "check_delay_length",
           "PATIENCE"]

#: Residual evaluations of each grid and refinement fit (they only locate the minimum; the
#: final fit has the options' budget).
GRID_NFEV = 60
#: The refinement's tolerance on the delay, in samples.
XATOL = 0.02
#: Grid points of rising loss after the minimum that end the grid search.
PATIENCE = 6
#: The longest delay searched: this fraction of the record, at most :data:`MAX_SEARCH_S`.
MAX_FRACTION = 0.1
#: ... and at most this many seconds (a mechanical drive's dead time is milliseconds).
MAX_SEARCH_S = 0.1


def delay_grid_limit(n_samples: int, dt: float) -> int:
    """The largest whole-sample delay of the grid search.

    Examples
    --------
    >>> delay_grid_limit(40000, 1e-3)
    100
    """
    return max(1, int(min(MAX_FRACTION * n_samples, MAX_SEARCH_S / dt)))


def check_delay_length(delay, duration: float) -> None:
    """A fixed delay at most a tenth of the record (beyond, too few samples see its effect)."""
    if delay != "auto" and delay > 0.1 * duration:
        raise DataError(f"the delay {delay:g} s is longer than a tenth of the record "
                        f"({duration:g} s)", field="delay",
                        hint="check its unit (seconds), or use a longer record")


def hold_zeros_for_delay(structure, fix: dict, delay) -> dict:
    """``fix`` with the free structure's numerator zeros held at 0 when the delay is estimated.

    A numerator zero and a dead time trade against each other to first order
    (``e^{-s tau} (1 + s z) ~ e^{-s (tau - z)}``), so with both free the delay is not
    identifiable: on the lead screw's logs it wanders from 3 to 12 ms. With ``delay="auto"``
    on the ``free`` structure, ``b1 .. b(n-1)`` that ``fix`` does not name are held at 0 (the
    model has relative degree n), with a one-line warning; the identification block records
    them as fixed. A fixed delay leaves them free.

    Examples
    --------
    >>> from atbmw_tool.identification.structures import free
    >>> import warnings
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")
    ...     hold_zeros_for_delay(free(3), {"a3": 0.0}, "auto")
    {'a3': 0.0, 'b1': 0.0, 'b2': 0.0}
    """
    from ..errors import AtbmwWarning

    if delay != "auto" or structure.name != "free":
        return dict(fix)
    held = [f"b{i}" for i in range(1, structure.order) if f"b{i}" not in fix]
    if held:
        warnings.warn(f"--delay auto: the numerator's zeros ({', '.join(held)}) are held at 0, "
                      "since a zero and the delay trade against each other; give a fixed "
                      "--delay to fit them", AtbmwWarning, stacklevel=2)
    return {**fix, **{k: 0.0 for k in held}}


def identify_with_delay(setup, rec, fit):
    """The fit of :func:`.pem.identify` with the input dead time estimated (module docstring).

    Parameters
    ----------
    setup : pem._FitSetup
        The checked options and structure (its ``delay`` is ignored).
    rec : pem._Record
        The checked record.
    fit : callable(setup, rec) -> IdentResult
        One fit at the setup's fixed delay (``pem._identify``); a setup's ``start`` is the
        warm start of the grid's next point.

    Returns
    -------
    IdentResult
        With ``model.delay`` the estimate, ``std["delay"]`` its σ and the delay last in
        ``free_names`` and ``covariance``; ``starts`` lists the grid's losses.
    """
    from scipy.optimize import minimize_scalar

    quick = replace(setup, options=replace(setup.options, n_starts=1,
                                           max_nfev=min(setup.options.max_nfev, GRID_NFEV)),
                    delay_free=False)
    dt = rec.dt
    fits = {}

    def loss(delay: float, start=None) -> float:
        try:
            with warnings.catch_warnings():  # a grid point's soft problems are not the fit's
                warnings.simplefilter("ignore")
                res = fit(replace(quick, delay=float(delay), start=start), rec)
        except np.linalg.LinAlgError:   # a start so wild that a matrix became non-finite
            return np.inf
        fits[float(delay)] = res
        return float(res.loss) if np.isfinite(res.loss) else np.inf

    grid = _grid(loss, fits, rec.N, dt)
    best_delay = min(grid, key=lambda g: g[1])[0]
    start = _parameters(fits[best_delay])
    found = minimize_scalar(lambda d: loss(d, start), bounds=(max(best_delay - dt, 0.0),
                                                              best_delay + dt),
                            method="bounded", options={"xatol": XATOL * dt})
    delay = float(found.x) if found.fun <= dict(grid)[best_delay] else best_delay
    start = _parameters(fits.get(delay, fits[best_delay]))
    res = fit(replace(setup, options=replace(setup.options, n_starts=1), delay=delay,
                      delay_free=True, start=start), rec)
    grid_losses = tuple((f"delay {g[0] * 1e3:.6g} ms", g[1]) for g in grid)
    return replace(res, starts=res.starts + grid_losses)


def _parameters(res) -> np.ndarray:
    """The structure parameters of a fit, in the structure's order (a warm start)."""
    return np.array(list(res.parameters.values()))


def _grid(loss, fits: dict, n_samples: int, dt: float) -> list:
    """``(delay, loss)`` at whole samples from 0, each fit warm-started from the previous one,
    until the loss has stayed above its minimum for :data:`PATIENCE` points."""
    grid = [(0.0, loss(0.0))]
    for m in range(1, delay_grid_limit(n_samples, dt) + 1):
        prev = fits.get(grid[-1][0])
        start = _parameters(prev) if prev is not None and prev.success else None
        grid.append((m * dt, loss(m * dt, start)))
        best = min(range(len(grid)), key=lambda i: grid[i][1])
        if len(grid) - 1 - best >= PATIENCE:
            break
    return grid


def delay_sensitivity(setup, rec, pred, theta) -> np.ndarray:
    """``d yhat / d delay`` (N,) by central differences, the other parameters held.

    Parameters
    ----------
    setup : pem._FitSetup
    rec : pem._Record
    pred : Predictor
        The fit's predictor at its delay.
    theta : (d,) array
        Its optimum.
    """
    from .predictor import Predictor

    h = 1e-3 * rec.dt
    lo, hi = max(setup.delay - h, 0.0), setup.delay + h

    def residuals(delay):
        other = Predictor(setup.structure, pred.p_full, setup.unknowns, rec.dt, rec.u, rec.y,
                          delay=delay)
        return other.residuals(theta)

    return (residuals(lo) - residuals(hi)) / (hi - lo)
