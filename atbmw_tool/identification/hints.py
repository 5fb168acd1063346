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

* **Friction likely** (effect sizes, not significance: with 25,000 samples any
  correlation is significant). Either the simulation residual, its drift removed (a
  centred moving average over :data:`DRIFT_WINDOW_S` subtracted), correlates with the
  sign of the simulated velocity beyond :data:`FRICTION_CORRELATION` in magnitude; or the
  estimation and validation logs give gains (``G(0)``, or ``s G(s)`` at 0 with an
  integrator) that differ by more than :data:`GAIN_GAP` and 3 σ: friction makes the
  gain of a linear fit depend on the amplitude. The hint says "friction likely: try
  --friction coulomb" with the number that triggered it.

Each hint names the options to try: ``--fix a21=0`` (an integrator in the companion
form), ``--focus simulation`` and ``--structure free --order 3``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["identification_hints", "looks_integrating", "integrator_distance", "FIT_GAP",
           "friction_correlation", "gain_with_std", "FRICTION_CORRELATION", "GAIN_GAP",
           "DRIFT_WINDOW_S",
           "DRIFT_CORRELATION", "ZERO_MEAN_RATIO", "OPTIONS_TO_TRY"]

#: |mean(u)| at most this fraction of std(u) counts as a zero-mean input.
ZERO_MEAN_RATIO = 0.2
#: Correlation of y with the running integral of u above which the log looks integrating.
DRIFT_CORRELATION = 0.9
#: Validation fit this many percentage points below the estimation fit draws a hint.
FIT_GAP = 20.0
#: |corr(residual, sign(simulated velocity))| above which friction is likely.
FRICTION_CORRELATION = 0.2
#: Window [s] of the moving average that removes the simulation residual's drift.
DRIFT_WINDOW_S = 0.5
#: Relative gain difference between estimation and validation fits (with 3 sigma).
GAIN_GAP = 0.05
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


def friction_correlation(t, y, ysim) -> float:
    """``corr(e - mean_w(e), sign(d ysim / dt))`` with ``e = y - ysim`` (module docstring).

    Examples
    --------
    >>> t = np.arange(4000) * 1e-3
    >>> ysim = np.sin(2 * np.pi * t)
    >>> y = ysim - 0.01 * np.sign(np.cos(2 * np.pi * t))  # a force against each motion
    >>> round(friction_correlation(t, y, ysim), 2)
    -0.88
    """
    t, y, ysim = (np.asarray(a, dtype=float) for a in (t, y, ysim))
    if t.size < 4 or not np.all(np.isfinite(ysim)):
        return 0.0
    dt = float(t[1] - t[0])
    e = y - ysim
    w = int(min(max(3, round(DRIFT_WINDOW_S / dt)), e.size))
    e = e - np.convolve(e, np.ones(w) / w, mode="same")
    s = np.sign(np.gradient(ysim))
    if np.std(e) == 0 or np.std(s) == 0:
        return 0.0
    return float(np.corrcoef(e, s)[0, 1])


def gain_with_std(model, covariance, free_names, parameters, structure: str, order: int,
                  duration: float) -> tuple[float, float]:
    """A fit's gain and its σ (delta method): ``G(0)``, or ``s G(s)`` at 0 with an integrator."""
    from .covariance import delta_std
    from .structures import make_structure, transfer_coefficients

    st = make_structure(structure, order)
    delta = integrator_distance(duration)

    def gain(v):
        A, B, C = st.matrices(np.array([v[n] for n in st.param_names]))
        num, den = transfer_coefficients(A, B, C)
        if abs(den[-1]) <= delta * abs(den[-2]) + 1e-300:  # a pole within delta of 0
            return float(num[-1] / den[-2])
        return float(num[-1] / den[-1])

    values = {n: parameters[n] for n in st.param_names}
    g, sd = delta_std(gain, values, free_names, np.asarray(covariance), 1e-6, 1e-9)
    return float(g[0]), float(sd[0])


def identification_hints(t, u, y, poles, fit: dict, *, ysim=None, gains=None) -> list[str]:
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
    ysim : (N,) array, optional
        The fit's simulated output (for the friction hint).
    gains : ((g, sd), (g, sd)), optional
        The estimation and validation fits' gains with σ (:func:`gain_with_std`).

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
    if ysim is not None:
        r = friction_correlation(t, y, ysim)
        if abs(r) > FRICTION_CORRELATION:
            out.append(f"friction likely: try --friction coulomb (the simulation residual "
                       f"correlates with the sign of the velocity: {r:.2f}, beyond "
                       f"{FRICTION_CORRELATION})")
    if gains is not None:
        (g1, s1), (g2, s2) = gains
        diff, sd = abs(g1 - g2), float(np.hypot(s1, s2))
        if diff > GAIN_GAP * max(abs(g1), abs(g2)) and diff > 3 * sd:
            out.append(f"friction likely: try --friction coulomb (the estimation and validation "
                       f"gains differ by {100 * diff / max(abs(g1), abs(g2)):.1f} %, {g1:.4g} "
                       f"against {g2:.4g}, {diff / sd if sd else float('inf'):.1f} sigma: the gain "
                       "depends on the amplitude)")
    return out
