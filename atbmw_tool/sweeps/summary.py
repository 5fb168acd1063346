"""The summary of a sweep's rows: failures, yields per spec, quantiles, worst cases, a bound.

A spec is ``METRIC OP NUMBER`` with ``OP`` one of ``<=``, ``<``, ``>=``, ``>``, parsed by a
small strict grammar (never evaluated as code). Metrics are the row columns, in the units of
the summary: ``nrte`` in %, errors in the plant's output unit, ``max_abs_u`` in its input unit,
``saturated_fraction`` in [0, 1], margins in degrees, dB and the small-gain gap.

A plant fails when its closed loop is unstable or it misses any spec (a missing or
non-finite metric misses the spec). The failure probability gets a one-sided
Clopper-Pearson upper bound: with ``k`` failures in ``n`` plants, ``p_up`` solves
``P(X <= k | n, p_up) = 1 - confidence``, i.e. ``Beta(confidence; k + 1, n - k)`` quantile.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DataError

__all__ = ["Spec", "METRICS", "QUANTILES", "clopper_pearson_upper", "summarize"]

#: Metric columns a spec may name, with what "worse" means: +1 larger, -1 smaller, 0 closer
#: to zero (a phase margin or a gain margin in dB, either side: the crossover nearest to
#: instability, as loop_margins reports it).
METRICS = {"nrte": 1, "rms_error": 1, "max_error": 1, "max_abs_u": 1, "saturated_fraction": 1,
           "phase_margin": 0, "gain_margin_db": 0, "upward_gain_margin_db": -1,
           "downward_gain_margin_db": -1, "small_gain_margin": -1,
           "max_pole_radius": 1}
#: Quantiles reported, in percent.
QUANTILES = (5, 50, 95, 99)


@dataclass(frozen=True)
class Spec:
    """``metric op bound``, e.g. ``nrte <= 5``.

    Attributes
    ----------
    metric : str
        One of :data:`METRICS`.
    op : {"<=", "<", ">=", ">"}
    bound : float
    text : str
        As given.
    kind : str, optional
        The report's gates only: the controller kind it judges (``uie_lqg``, ``lqg``,
        ``pid``), from ``KIND: METRIC OP NUMBER``; None: the controllers under test.
    """

    metric: str
    op: str
    bound: float
    text: str
    kind: str | None = None

    def passes(self, values: np.ndarray) -> np.ndarray:
        """Boolean mask of ``values`` meeting the spec (non-finite values fail).

        Parameters
        ----------
        values : (n,) array

        Examples
        --------
        >>> Spec("nrte", "<=", 5.0, "nrte<=5").passes(np.array([4.0, 6.0, np.nan])).tolist()
        [True, False, False]
        """
        v = np.asarray(values, dtype=float)
        with np.errstate(invalid="ignore"):
            ok = {"<=": v <= self.bound, "<": v < self.bound, ">=": v >= self.bound,
                  ">": v > self.bound}[self.op]
        return ok & np.isfinite(v)


def clopper_pearson_upper(failures: int, n: int, confidence: float = 0.95) -> float:
    """One-sided Clopper-Pearson upper confidence bound on a failure probability.

    Parameters
    ----------
    failures, n : int
        ``0 <= failures <= n``, ``n >= 1``.
    confidence : float

    Returns
    -------
    float

    Examples
    --------
    >>> round(clopper_pearson_upper(0, 100), 6)  # 1 - 0.05 ** (1 / 100)
    0.029513
    """
    # beta.ppf(confidence, failures + 1, n - failures) is this function; scipy.special has it
    # without importing scipy.stats (1.5 s).
    from scipy.special import betaincinv

    if not (0 <= failures <= n and n >= 1):
        raise DataError(f"need 0 <= failures <= n, n >= 1; got {failures}, {n}")
    if failures == n:
        return 1.0
    return float(betaincinv(failures + 1, n - failures, confidence))


def _quantiles(v: np.ndarray) -> dict:
    f = v[np.isfinite(v)]
    if f.size == 0:
        return {f"p{q}": None for q in QUANTILES} | {"n_finite": 0}
    out = {f"p{q}": float(x) for q, x in zip(QUANTILES, np.percentile(f, QUANTILES))}
    out.update(min=float(f.min()), max=float(f.max()), mean=float(f.mean()), n_finite=int(f.size))
    return out


def _worst(columns: dict, metric: str, param_columns) -> dict | None:
    v = np.asarray(columns[metric], dtype=float)
    sign = METRICS[metric]
    stable = np.asarray(columns["stable"], dtype=bool)
    # An unstable plant is worse than any stable one; among them, any non-finite first.
    with np.errstate(invalid="ignore"):
        score = -np.abs(v) if sign == 0 else sign * v
    score = np.where(np.isnan(v), np.inf, score)
    score = np.where(stable, score, np.inf)
    if score.size == 0:
        return None
    k = int(np.argmax(score))
    return {"id": int(columns["id"][k]), "value": float(v[k]) if np.isfinite(v[k]) else None,
            "stable": bool(stable[k]),
            "parameters": {c: float(columns[c][k]) for c in param_columns}}


def summarize(columns: dict, specs=(), param_columns=(), confidence: float = 0.95) -> dict:
    """The summary of a sweep's rows.

    Parameters
    ----------
    columns : dict of str to (n,) array
        At least ``id`` and ``stable``; the metric columns present are summarized.
    specs : sequence of Spec
    param_columns : sequence of str
        The sampled-parameter columns, reported with each worst case.
    confidence : float
        Of the Clopper-Pearson bound.

    Returns
    -------
    dict
        ``n``, ``failures``, ``unstable``, ``wound_up`` (rows whose run wound up, when the
        rows have that column; they count as failures only through a spec they miss),
        ``yield`` per spec, ``quantiles`` per metric, ``worst`` per metric,
        ``failure_probability_upper``.

    Examples
    --------
    >>> cols = {"id": np.arange(4), "stable": np.array([True, True, True, False]),
    ...         "nrte": np.array([1.0, 2.0, 7.0, np.nan])}
    >>> s = summarize(cols, [Spec("nrte", "<=", 5.0, "nrte<=5")])
    >>> s["n"], s["failures"], s["yield"]["nrte<=5"], s["worst"]["nrte"]["id"]
    (4, 2, 0.5, 3)
    """
    ids = np.asarray(columns["id"])
    n = int(ids.size)
    if n == 0:
        raise DataError("the sweep has no rows to summarize")
    stable = np.asarray(columns["stable"], dtype=bool)
    ok = stable.copy()
    yields = {}
    for spec in specs:
        if spec.metric not in columns:
            raise DataError(f"--spec {spec.text!r}: the rows have no column {spec.metric!r}",
                            field="--spec", hint="phase/gain/small-gain margins need --margins")
        passed = spec.passes(columns[spec.metric]) & stable
        yields[spec.text] = float(passed.mean())
        ok &= passed
    failures = int(n - ok.sum())
    metrics = [m for m in METRICS if m in columns]
    return {
        "n": n, "failures": failures, "unstable": int(n - stable.sum()),
        "wound_up": (int(np.asarray(columns["wound_up"], dtype=bool).sum())
                     if "wound_up" in columns else None),
        "yield": yields, "overall_yield": float(ok.mean()),
        "quantiles": {m: _quantiles(np.asarray(columns[m], dtype=float)) for m in metrics},
        "worst": {m: _worst(columns, m, param_columns) for m in metrics},
        "failure_probability_upper": clopper_pearson_upper(failures, n, confidence),
        "confidence": confidence,
        "failed_ids": [int(i) for i in ids[~ok][:1000]],
    }
