"""Continuous-time structured state-space prediction-error method (like MATLAB ``ssest``/``pem``).

Model (innovations form, continuous time)::

    x' = A(p) x + B(p) u + K e,    y = C x + e

sampled exactly at the log's sample time ``dt`` with ``u`` and ``e`` held over each
sample (zero-order hold of ``[B K]`` jointly)::

    Ad = exp(A dt),  Gamma = int_0^dt exp(A s) ds,  Bd = Gamma B,  Kd = Gamma K

One-step-ahead predictor, residuals and loss::

    xh[k+1] = (Ad - Kd C) xh[k] + Bd u[k] + Kd y[k],   xh[0] = x0
    e[k]    = y[k] - C xh[k],      V = mean(e^2)

``focus="prediction"`` estimates ``K``; ``focus="simulation"`` fixes ``K = 0`` (output
error; the simulation may then be unstable, as Category I/II actuators are). The
structure parameters, ``K`` and ``x0`` are estimated together by
:func:`scipy.optimize.least_squares`.

Jacobian. Forward sensitivities of the predictor: differentiating the recursion gives,
for each parameter ``th``, again an LTI recursion with the same ``F = Ad - Kd C``::

    dxh[k+1] = F dxh[k] + (dAd - dKd C) xh[k] + dBd u[k] + dKd y[k],   dxh[0] = dx0/dth

with ``dAd``, ``dGamma`` the Frechet derivatives of the block exponential. All
recursions run as short FIR sums and one all-pole pass (see :mod:`.structures`), so a
residual plus Jacobian costs a few vectorised filter passes, not a Python loop over the
samples.

Three implementation choices make a 60,000-sample fit take well under a second:

* the optimiser sees an exactly equivalent (d + 1)-row system built from ``J^T J``,
  ``J^T e`` and ``e^T e`` (:meth:`Predictor.compressed`), so its per-iteration SVD is
  on a 9 x 8 matrix, not 60,000 x 8;
* the gain is parametrised through the reflection coefficients of the predictor
  polynomial, so every trial point is a stable predictor and no step is wasted on the
  stability boundary (see :class:`Predictor`);
* products over the long signals avoid multithreaded BLAS (see :mod:`.structures`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np
from scipy.optimize import least_squares

from .. import options as O
from ..errors import DataError, IdentificationFailure
from ..linalg import single_blas_thread
from ..models import Signal, StateSpaceModel
from ..models import html_repr, short_repr
from . import diagnostics as dg
from .init import candidates, fallback_start
from .predictor import Predictor, Unknowns, perturb, place_gain, x0_least_squares
from .delayed_input import lagged_inputs
from .covariance import sandwich_covariance
from .delay_search import (check_delay_length, delay_sensitivity, hold_zeros_for_delay,
                           identify_with_delay)
from .record_checks import check_record
from .structures import Structure, make_structure

__all__ = ["IdentResult", "identify"]

#: A predicted output larger than this multiple of the data's scale counts as a blow-up.
BLOWUP_FACTOR = 1e6


@dataclass(frozen=True, eq=False)
class IdentResult:
    """Result of [at.identify][atbmw_tool.identify].

    Attributes
    ----------
    model : StateSpaceModel
        Identified continuous-time model (with the input/output signals and units).
    parameters : dict
        Structure parameter name -> value (fixed ones included).
    std : dict
        Standard deviation of every parameter: the structure parameters (0 for fixed
        ones), ``K1..Kn``, ``x0_1..x0_n`` and ``delay`` when estimated. From the covariance
        that holds for coloured residuals (``covariance_method``;
        ``atbmw_tool.identification.covariance.sandwich_covariance``).
    covariance : (d, d) array
        Covariance of the free parameters, in the order of ``free_names``.
    free_names : tuple of str
    K : (n,) array
        Continuous-time innovations gain (zeros for ``focus="simulation"``).
    x0 : (n,) array
        Initial state in the structure's coordinates.
    dt : float
    n_samples : int
    loss : float
        MATLAB's loss: ``det(E^T E / N)``, the mean squared residual for SISO.
    mse : float
        Mean squared prediction error (= ``loss`` for SISO).
    fpe : float
        Akaike's final prediction error, ``loss (1 + d/N) / (1 - d/N)`` for ``d`` estimated
        parameters and ``N`` samples (MATLAB's ``fpe``).
    aic : float
        Akaike's information criterion, MATLAB's "raw" AIC ``N log(loss) + 2 d + N (log 2 pi
        + 1)``.
    bic : float
        The Bayesian information criterion ``N log(loss) + d log N + N (log 2 pi + 1)``
        (``atbmw_tool.identification.diagnostics.information_criteria``).
    fit : dict
        ``{"estimation": {"simulation": %, "one-step": %}, "validation": {...}}``, NRMSE
        fits (see ``atbmw_tool.identification.diagnostics.nrmse_fit``).
    residual_tests : ResidualTests
        Of the focus predictor's residuals on the estimation data.
    success : bool
    status : int
        ``least_squares`` status (0: max_nfev reached, -1: failure, >0: converged);
        -2 for a non-finite or blown-up fit.
    message : str
    nfev : int
        Residual evaluations over all starts.
    structure : str
    focus : str
    init : str
        The initial estimate the best start came from, e.g. ``"subspace/4"``.
    starts : tuple of (str, float)
        Label and final loss of every start.
    covariance_method : str
        How ``covariance`` was estimated (the lag window and its number of lags).
    std_white : dict
        The σ that white residuals would give, Gauss-Newton's ``sigma^2 (J^T J)^-1`` with
        ``sigma^2 = sum e^2 / (N - d)``, for comparison with ``std``.
    validation_residual_tests : ResidualTests or None
        Of the one-step predictor on the validation record.

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.identification import prbs, synthetic_record
    >>> true = at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [20]], C=[[1, 0]])
    >>> t = np.arange(0, 2, 1e-3); u = prbs(t.size, 1e-3, seed=3, max_integral_s=0.2)
    >>> res = at.identify(t, u, synthetic_record(true, t, u, snr_db=40, seed=4)[0],
    ...                   input_unit="V", output_unit="mm")
    >>> isinstance(res, at.IdentResult), res.free_names[:4]
    (True, ('a21', 'a22', 'b1', 'b2'))
    """

    model: StateSpaceModel
    parameters: dict
    std: dict
    covariance: np.ndarray
    free_names: tuple
    K: np.ndarray
    x0: np.ndarray
    dt: float
    n_samples: int
    loss: float
    mse: float
    fpe: float
    aic: float
    bic: float
    fit: dict
    residual_tests: dg.ResidualTests
    success: bool
    status: int
    message: str
    nfev: int
    structure: str = "companion"
    focus: str = "prediction"
    init: str = ""
    starts: tuple = field(default_factory=tuple)
    covariance_method: str = ""
    std_white: dict = field(default_factory=dict)
    validation_residual_tests: dg.ResidualTests | None = None

    __repr__, _repr_html_ = short_repr, html_repr

    def _summary(self) -> dict:
        fit = self.fit.get("validation") or self.fit.get("estimation") or {}
        par = ", ".join(f"{k} {v:.4g} ± {self.std.get(k, 0.0):.2g}" for k, v in self.parameters.items())
        return {"kind": "identification", "success": str(self.success), "parameters": par,
                "fit": ", ".join(f"{k} {v:.3g} %" for k, v in fit.items())}


# ----------------------------------------------------------------------------------------------

@single_blas_thread
def identify(t, u, y, options: O.IdentifyOptions | None = None, *,
             progress: Callable[[int, float], None] | None = None,
             input: Signal = Signal("u", "V"), output: Signal = Signal("y", "mm"),
             validation: tuple | None = None) -> IdentResult:
    """Estimate a continuous-time structured state-space model from one sampled record.

    The numerics of :func:`atbmw_tool.identify`, which builds ``options`` from its keywords
    and documents the method's choices.

    Parameters
    ----------
    t, u, y : (N,) arrays
        Uniformly sampled time (s), input and output.
    options : IdentifyOptions, optional
        Structure, fixed parameters, focus, initial state, initial estimate, optimiser and
        its budget (:class:`atbmw_tool.options.IdentifyOptions`); its defaults without.
    progress : callable(int, float), optional
        Called after every residual evaluation with the running evaluation count (over
        all starts) and the cost ``0.5 sum e^2`` of the evaluated point (inf for a
        rejected one).
    input, output : Signal
        Names and units attached to the identified model.
    validation : tuple of (t, u, y), optional
        A second record; its simulation and one-step fits go to ``fit["validation"]``
        (with the initial state re-estimated on that record).

    Returns
    -------
    IdentResult
        A fit that does not converge returns ``success=False`` with a message; only
        invalid input raises.

    Raises
    ------
    DataError
        Invalid signals (lengths, NaN/Inf, non-monotonic or non-uniform time, constant
        input, too few samples) or fixed parameters (unknown names, non-finite values).

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.identification import prbs, synthetic_record
    >>> from atbmw_tool.options import IdentifyOptions
    >>> true = at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [20]], C=[[1, 0]])
    >>> t = np.arange(0, 5, 1e-3)
    >>> u = prbs(t.size, 1e-3, seed=1, max_integral_s=0.2)
    >>> y, _ = synthetic_record(true, t, u, snr_db=40, seed=2)
    >>> res = identify(t, u, y, IdentifyOptions(fix={"a21": 0.0, "b1": 0.0}))
    >>> res.success, round(res.parameters["a22"], 1), round(res.parameters["b2"], 1)
    (True, -10.0, 20.0)
    """
    # ---- options (checked first: the parameter count depends on them)
    options = O.IdentifyOptions() if options is None else options
    st = make_structure(options.structure, options.order)
    _check_fix(st, options)
    options = replace(options, fix=hold_zeros_for_delay(st, options.fix, options.delay))
    free = np.array([i for i, nme in enumerate(st.param_names) if nme not in options.fix],
                    dtype=int)
    unknowns = Unknowns(free, K=options.estimate_K, x0=options.estimate_x0)
    d = free.size + (st.order if unknowns.K else 0) + (st.order if unknowns.x0 else 0)

    # ---- signals
    t, u, y, dt = check_record(t, u, y)
    N = t.size
    if N < 2 * d:
        raise DataError(f"fewer samples than parameters: {N} samples for {d} free parameters "
                        f"(need at least {2 * d})", hint="use a longer record")
    if validation is not None:
        try:
            tv, uv, yv = validation
        except (TypeError, ValueError):
            raise DataError("validation must be a (t, u, y) tuple", field="validation") from None
        tv, uv, yv, _ = check_record(tv, uv, yv, where="validation")

    check_delay_length(options.delay, N * dt)

    # overflow in a wild trial point is handled by the finiteness checks: no warnings
    try:
        with np.errstate(all="ignore"):
            setup = _FitSetup(options=options, structure=st, unknowns=unknowns,
                              progress=progress, input=input, output=output,
                              delay=0.0 if options.delay == "auto" else options.delay)
            record = _Record(t=t, u=u, y=y, dt=dt,
                             validation=(tv, uv, yv) if validation is not None else None)
            if options.delay == "auto":
                return identify_with_delay(setup, record, _identify)
            return _identify(setup, record)
    except np.linalg.LinAlgError as exc:  # a start so wild that a matrix became non-finite
        raise IdentificationFailure(f"identification diverged: {exc}",
                                  hint="check the signals' scale, or try another --init or "
                                  "--structure") from None


def _check_fix(st: Structure, options: O.IdentifyOptions) -> None:
    """Every fixed parameter is one of the structure's and has a finite value."""
    unknown = [k for k in options.fix if k not in st.param_names]
    if unknown:
        raise DataError(f"fix has unknown parameter {unknown[0]!r}; {options.structure} parameters "
                        f"are {', '.join(st.param_names)}", field="fix")
    for k, v in options.fix.items():
        try:
            ok = np.isfinite(float(v))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise DataError(f"fixed value of {k} must be a finite number, got {v!r}",
                            field=f"fix.{k}")


@dataclass(frozen=True)
class _FitSetup:
    """One fit's checked options, its structure and unknowns, the result's signals, the input
    dead time (s) the fit holds (``delay_free``: its σ is wanted) and an optional start of
    the structure parameters (which then replaces the initial estimates)."""

    options: O.IdentifyOptions
    structure: Structure
    unknowns: Unknowns
    progress: Callable | None
    input: Signal
    output: Signal
    delay: float = 0.0
    delay_free: bool = False
    start: np.ndarray | None = None


@dataclass(frozen=True)
class _Record:
    """The checked estimation record and the optional validation record."""

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    dt: float
    validation: tuple | None = None

    @property
    def N(self) -> int:
        return self.t.size


def _identify(setup: _FitSetup, rec: _Record) -> IdentResult:
    """The initial estimates, the optimisation from every start, the best start's result."""
    scored = _initial_estimates(setup, rec)
    _, init_label, p_init = scored[0]
    counter = {"nfev": 0}
    best = None
    runs = []
    for label, p0 in _starts(setup, scored):
        pred, res = _run_start(setup, rec, p0, counter)
        runs.append((label, res))
        if res is not None and np.isfinite(res.cost) and (best is None or res.cost < best[1].cost):
            best = (label, res, pred)

    start_losses = tuple((lab, (2 * r.cost / rec.N) if r is not None else float("inf"))
                         for lab, r in runs)
    if best is None:
        return _failed_result(setup, rec, p=p_init, nfev=counter["nfev"], init_label=init_label,
                              starts=start_losses,
                              message="no start gave finite residuals (the initial model blows up)")
    label, res, pred = best
    return _finish(setup, rec, pred=pred, res=res, nfev=counter["nfev"], label=label,
                   starts=start_losses)


def _initial_estimates(setup: _FitSetup, rec: _Record) -> list:
    """``(output error, label, p)`` of every initial estimate, fixed values set, best first."""
    st, fix = setup.structure, setup.options.fix

    def with_fixed(p):
        q = np.array(p, dtype=float)
        for k, v in fix.items():
            q[st.param_names.index(k)] = float(v)
        return q

    if setup.start is not None:
        p = with_fixed(setup.start)
        return [(_output_error(st, p, rec, setup.unknowns.x0, setup.delay), "warm start", p)]
    scored = []
    # behind a delay, the initial fits see the input shifted by the delay's whole samples
    u = rec.u if not setup.delay else lagged_inputs(rec.u, int(round(setup.delay / rec.dt)),
                                                    False)[0]
    for label, p in candidates(st, rec.dt, u, rec.y, method=setup.options.init):
        p = with_fixed(p)
        scored.append((_output_error(st, p, rec, setup.unknowns.x0, setup.delay), label, p))
    scored = [s for s in scored if np.isfinite(s[0])]
    if not scored:
        # every fit failed or blows up: a generic slow stable guess scaled to the data
        scored.append((np.inf, "fallback", with_fixed(fallback_start(st, rec.u, rec.y, rec.dt))))
    scored.sort(key=lambda s: s[0])
    return scored


def _starts(setup: _FitSetup, scored: list) -> list:
    """``(label, p)`` of every start: the best initial estimate, the runner-up from the other
    method (if any), then random perturbations of the best."""
    n_starts = setup.options.n_starts
    _, init_label, p_init = scored[0]
    rng = np.random.default_rng(12345)
    starts = [(init_label, p_init)]
    other = [s for s in scored[1:] if s[1].split("/")[0] != init_label.split("/")[0]]
    if n_starts > 1 and other:
        starts.append((other[0][1], other[0][2]))
    while len(starts) < n_starts:
        starts.append((f"{init_label}+perturbed{len(starts)}",
                       perturb(p_init, setup.unknowns.free, rng, 0.3)))
    return starts


def _run_start(setup: _FitSetup, rec: _Record, p0, counter: dict):
    """The predictor of one start and its optimisation (None: no stabilising start gain)."""
    st, unknowns = setup.structure, setup.unknowns
    pred = Predictor(st, p0, unknowns, rec.dt, rec.u, rec.y, fd=setup.options.jacobian == "fd",
                     delay=setup.delay)
    K0 = _initial_gain(st, p0, rec.dt, rec.N) if unknowns.K else np.zeros((st.order, 1))
    x0 = (x0_least_squares(st, p0, K0, rec.dt, rec.u, rec.y, setup.delay) if unknowns.x0
          else None)
    try:
        theta0 = pred.pack(p0, K0, x0)
    except ValueError:              # no stabilising start gain for this start
        return pred, None
    return pred, _optimize(pred, theta0, setup, counter)


def _initial_gain(st: Structure, p, dt: float, N: int) -> np.ndarray:
    """A starting innovations gain ``K`` (n, 1) that makes the predictor stable.

    The predictor poles are placed at the model's poles with unstable ones mirrored
    into the left half plane and every real part at most ``-10 / T`` (T the record
    length): close to the simulation predictor, so the start stays near the
    output-error fit, but stable, which the prediction-error criterion requires.
    """
    A, _, _ = st.matrices(p)
    with np.errstate(all="ignore"):
        s = np.linalg.eigvals(A)
        s = np.minimum(-np.abs(s.real), -10.0 / (N * dt)) + 1j * s.imag
        try:
            K = place_gain(st, p, dt, np.exp(s * dt))
        except np.linalg.LinAlgError:
            return np.zeros((st.order, 1))
    return K if np.all(np.isfinite(K)) else np.zeros((st.order, 1))


def _output_error(st: Structure, p, rec: _Record, estimate_x0: bool, delay: float) -> float:
    """Mean squared simulation error of the structure at ``p`` behind the input dead time
    ``delay`` (x0 by least squares), or inf."""
    u, y = rec.u, rec.y
    zeroK = np.zeros((st.order, 1))
    x0 = (x0_least_squares(st, p, zeroK, rec.dt, u, y, delay) if estimate_x0
          else np.zeros(st.order))
    with np.errstate(all="ignore"):
        sampled = dg.innovations(StateSpaceModel(*st.matrices(p), delay=delay), rec.dt)
        e = y - dg.predict(sampled, u, y, x0=x0, horizon=None)
        V = float(np.mean(e * e))
    return V if np.isfinite(V) else np.inf


def _optimize(pred: Predictor, theta0, setup: _FitSetup, counter: dict):
    """One ``least_squares`` run on the compressed system; None if theta0 is not finite."""
    method, max_nfev, progress = setup.options.method, setup.options.max_nfev, setup.progress
    if not np.all(np.isfinite(pred.residuals(theta0))):
        return None
    big = None

    def fun(theta):
        c, _ = pred.compressed(theta)
        counter["nfev"] += 1
        if progress is not None:
            finite = np.all(np.isfinite(c))
            progress(counter["nfev"], 0.5 * float(c @ c) if finite else float("inf"))
        if method == "lm" and not np.all(np.isfinite(c)):
            return big          # MINPACK needs finite values: a huge cost rejects the step
        return c

    def jac(theta, *_):
        return pred.compressed(theta)[1]

    c0, _ = pred.compressed(theta0)
    big = np.full(c0.size, 1e100)
    try:
        return least_squares(fun, theta0, jac=jac, method=method, x_scale="jac", max_nfev=max_nfev)
    except (ValueError, np.linalg.LinAlgError):    # pragma: no cover - defensive
        return None


def _params_dict(st: Structure, p) -> dict:
    return {nme: float(v) for nme, v in zip(st.param_names, p)}


def _model(setup: _FitSetup, p) -> StateSpaceModel:
    """The structure's model at ``p`` behind the fit's delay, with the result's signals."""
    return StateSpaceModel(*setup.structure.matrices(p), dt=None, input=setup.input,
                           output=setup.output, delay=setup.delay)


def _failed_result(setup: _FitSetup, rec: _Record, *, p, nfev: int, init_label: str,
                   starts: tuple, message: str) -> IdentResult:
    st, n = setup.structure, setup.structure.order
    model = _model(setup, p)
    names = tuple(st.param_names[i] for i in setup.unknowns.free)
    nan = float("nan")
    return IdentResult(
        model=model, parameters=_params_dict(st, p),
        std={nme: (0.0 if nme in setup.options.fix else nan) for nme in st.param_names},
        covariance=np.full((len(names),) * 2, nan), free_names=names, K=np.zeros(n),
        x0=np.zeros(n), dt=rec.dt, n_samples=rec.N, loss=nan, mse=nan, fpe=nan, aic=nan, bic=nan,
        fit={"estimation": {"simulation": nan, "one-step": nan}},
        residual_tests=dg.ResidualTests.unavailable(), success=False, status=-2, message=message,
        nfev=nfev, structure=setup.options.structure, focus=setup.options.focus, init=init_label,
        starts=starts)


def _finish(setup: _FitSetup, rec: _Record, *, pred: Predictor, res, nfev: int, label: str,
            starts: tuple) -> IdentResult:
    """The result of the best start: parameters, covariance, criteria, fits, residual tests."""
    st, y = setup.structure, rec.y
    theta = res.x
    p, K, x0 = pred.split(theta)
    model = _model(setup, p)
    e = pred.residuals(theta)
    success, status, message = _status(res, setup.options.max_nfev)
    finite = np.all(np.isfinite(e))
    scale = np.max(np.abs(y)) + np.std(y) + 1e-300
    if not finite or np.max(np.abs(y - e)) > BLOWUP_FACTOR * scale:
        success, status = False, -2
        message = "fit blew up: the predicted output is not finite or diverges"

    sandwich, names = _parameter_covariance(setup, rec, pred, theta, e)
    fit, val_tests = _fits(setup, rec, model, p, K, x0, e)
    return IdentResult(model=model, parameters=_params_dict(st, p), K=K.ravel().copy(),
                       x0=np.asarray(x0, float).copy(), dt=rec.dt, fit=fit,
                       validation_residual_tests=val_tests, success=success, status=status,
                       message=message, nfev=nfev, structure=setup.options.structure,
                       focus=setup.options.focus, init=label, starts=starts,
                       **_statistics(sandwich, names, st.param_names, e, rec.u))


def _statistics(sandwich, names: tuple, param_names: tuple, e, u) -> dict:
    """The :class:`IdentResult` fields that follow from a fit's residuals ``e`` (on the input
    ``u``) and the covariance ``sandwich`` of its free parameters ``names`` (None where it is
    undefined): loss and criteria, covariance and σ (0 for a structure parameter not in
    ``names``, a fixed one), the residual tests."""
    finite = bool(np.all(np.isfinite(e)))
    d = len(names)
    V = float(np.mean(e * e)) if finite else float("inf")
    cov = sandwich.covariance if sandwich is not None else np.full((d, d), np.nan)
    sd = dict(zip(names, np.sqrt(np.clip(np.diag(cov), 0.0, None)).tolist()))
    std = {nme: sd.get(nme, 0.0) for nme in param_names}
    std.update({nme: sd[nme] for nme in names if nme not in std})
    crit = dg.information_criteria(V, e.size, d)
    return dict(std=std, covariance=cov, free_names=tuple(names), n_samples=e.size, loss=V,
                mse=V, fpe=crit["fpe"], aic=crit["aic"], bic=crit["bic"],
                residual_tests=dg.residual_tests(e, u) if finite else dg.ResidualTests.unavailable(),
                std_white={} if sandwich is None else dict(zip(names, sandwich.white_std.tolist())),
                covariance_method=sandwich.method if sandwich is not None else "")


def _parameter_covariance(setup: _FitSetup, rec: _Record, pred: Predictor, theta, e):
    """The covariance of the free parameters ``[p_free, K, x0]`` (and of the delay, last, when
    the fit estimated it) that holds for coloured residuals, and the parameters' names.

    Returns
    -------
    SandwichCovariance or None
        None where it is undefined (non-finite residuals, fewer samples than parameters).
    names : tuple of str
    """
    names = pred.names + (("delay",) if setup.delay_free else ())
    if not (np.all(np.isfinite(e)) and rec.N > len(names)):
        return None, names
    J = pred.jacobian(theta)
    if setup.delay_free:
        J = np.column_stack([J, delay_sensitivity(setup, rec, pred, theta)])
    return sandwich_covariance(J, e), names


def _status(res, max_nfev: int) -> tuple[bool, int, str]:
    """``(success, status, message)`` of a ``least_squares`` result."""
    message = str(res.message)
    if res.status == 0:
        message = f"not converged: maximum number of evaluations reached (max_nfev={max_nfev})"
    elif res.status < 0:
        message = f"optimizer failed: {res.message}"
    return bool(res.status > 0), int(res.status), message


def _fits(setup: _FitSetup, rec: _Record, model: StateSpaceModel, p, K, x0, e) -> dict:
    """NRMSE fits: simulation (K = 0, the estimated x0) and the one-step predictor (residuals
    ``e``), on the estimation record and, if given, the validation record; and the residual
    tests of the one-step predictor on the validation record (None without one)."""
    u, y = rec.u, rec.y
    with np.errstate(all="ignore"):
        ysim = dg.predict(dg.innovations(model, rec.dt), u, y, x0=x0, horizon=None)
        y1 = y - e
    fit = {"estimation": {"simulation": dg.nrmse_fit(y, ysim), "one-step": dg.nrmse_fit(y, y1)}}
    tests = None
    if rec.validation:
        tv, uv, yv = rec.validation
        Kv = K.ravel() if setup.unknowns.K else None
        y1v, fit1v = dg.compare(model, tv, uv, yv, 1, K=Kv)
        fit["validation"] = {"simulation": dg.compare(model, tv, uv, yv, "simulation")[1],
                             "one-step": fit1v}
        ev = yv - y1v
        tests = dg.residual_tests(ev, uv) if np.all(np.isfinite(ev)) else None
    return fit, tests
