"""One-line hints after an identification that fitted, but probably not the right model.

Two symptoms, each documented by its threshold:

* **Integrating-looking log, no integrator in the model.** Under a zero-mean input
  (``|mean u| <= ZERO_MEAN_RATIO * std u``) the output follows the *integral* of the input
  (correlation of ``y`` with ``cumsum(u)`` at least :data:`DRIFT_CORRELATION`),
  yet every fitted pole has ``Re p < -delta``, with ``delta = 1 / (10 T)`` and ``T`` the
  log's duration (a pole slower than that cannot be told from an integrator over the
  log, so a fit that has one is fine).
* **Validation far below estimation.** The simulation fit on the validation log is
  :data:`FIT_GAP` percentage points or more below the estimation log's.

Each hint names the options to try: ``--fix a21=0`` (an integrator in the companion
form), ``--focus simulation`` and ``--structure free --order 3``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["identification_hints", "looks_integrating", "integrator_distance", "FIT_GAP",
           "DRIFT_CORRELATION", "ZERO_MEAN_RATIO", "OPTIONS_TO_TRY"]

#: |mean(u)| at most this fraction of std(u) counts as a zero-mean input.
ZERO_MEAN_RATIO = 0.2
#: Correlation of y with the running integral of u above which the log looks integrating.
DRIFT_CORRELATION = 0.9
#: Validation fit this many percentage points below the estimation fit draws a hint.
FIT_GAP = 20.0
OPTIONS_TO_TRY = "try --fix a21=0, --focus simulation, or --structure free --order 3"


def looks_integrating(u, y) -> bool:
    """Whether ``y`` drifts with the integral of a zero-mean ``u``.

    Parameters
    ----------
    u, y : (N,) arrays
        Input and output samples on a uniform grid.

    Returns
    -------
    bool

    Examples
    --------
    >>> import numpy as np
    >>> u = np.sign(np.sin(np.arange(4000) * 0.013))
    >>> looks_integrating(u, np.cumsum(u)), looks_integrating(u, u)
    (True, False)
    """
    u = np.asarray(u, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    su = float(np.std(u))
    if su == 0 or u.size < 10 or abs(float(np.mean(u))) > ZERO_MEAN_RATIO * su:
        return False
    integral = np.cumsum(u)
    a, b = integral - integral.mean(), y - y.mean()
    den = float(np.sqrt(np.dot(a, a) * np.dot(b, b)))
    return bool(den > 0 and np.dot(a, b) / den >= DRIFT_CORRELATION)


def integrator_distance(duration: float) -> float:
    """``delta = 1 / (10 T)`` rad/s: a pole with ``Re p >= -delta`` acts as an integrator.

    Parameters
    ----------
    duration : float
        Length of the log in s.

    Returns
    -------
    float

    Examples
    --------
    >>> integrator_distance(60.0)
    0.0016666666666666668
    """
    return 1.0 / (10.0 * max(float(duration), 1e-12))


def identification_hints(t, u, y, poles, fit: dict) -> list[str]:
    """The hints that apply to a fit, as one-line strings (empty when none).

    Parameters
    ----------
    t, u, y : (N,) arrays
        The estimation record (s, input and output units).
    poles : (n,) complex array
        Poles of the fitted continuous-time model.
    fit : dict
        ``{"estimation": {"simulation": pct, ...}, "validation": {...}}`` as in
        ``IdentResult.fit``.

    Returns
    -------
    list of str

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(4000) * 1e-3
    >>> u = np.sign(np.sin(t * 13))
    >>> identification_hints(t, u, np.cumsum(u), np.array([-1.4, -41.0]), {})[0][:25]
    'the log looks integrating'
    """
    out = []
    t = np.asarray(t, dtype=float)
    delta = integrator_distance(t[-1] - t[0]) if t.size > 1 else np.inf
    p = np.asarray(poles, dtype=complex).ravel()
    if looks_integrating(u, y) and not np.any(p.real >= -delta):
        slowest = p[np.argmax(p.real)] if p.size else complex("nan")
        out.append(f"the log looks integrating (the output follows the integral of a zero-mean "
                   f"input) but the slowest fitted pole is {slowest.real:.4g} rad/s, none within "
                   f"{delta:.3g} rad/s of 0; {OPTIONS_TO_TRY}")
    est = (fit.get("estimation") or {}).get("simulation")
    val = (fit.get("validation") or {}).get("simulation")
    if est is not None and val is not None and np.isfinite(est) and np.isfinite(val) \
            and val <= est - FIT_GAP:
        out.append(f"the validation fit ({val:.1f} %) is far below the estimation fit "
                   f"({est:.1f} %): the model does not generalize; {OPTIONS_TO_TRY}")
    return out
