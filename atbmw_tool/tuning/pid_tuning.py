"""Tuning a PIDF to a phase margin (MATLAB ``pidtune``-like) on an exact loop response.

Tuning rule (:func:`tune_pid`)
------------------------------
Hard requirements: a stable closed loop (from its poles) and exactly one gain
crossover, at ``wc``, where ``|L(j wc)| = 1`` and ``arg L(j wc) = -180 deg + PM``
(so the reported phase margin is the target). One crossover is required because
pushing ``K_I`` up otherwise makes ``|L|`` touch 1 again near ``wc`` or cross it
elsewhere, and the margin then sits at a crossover nobody designed. Soft
requirements: ``Ms <= 2`` (:data:`MS_MAX`) and every gain margin at least 6 dB away
from 0 dB (:data:`GM_MIN_DB`; open-loop unstable plants have a *lower* gain margin
``GM < 1`` at low frequency, which must then be below -6 dB).

* PI at a given ``wc``: the two crossover equations fix ``K_P`` and ``K_I``.
* PIDF at a given ``wc``: for each filter ``N`` on ``[1, 10] wc`` (the derivative
  filter within a decade above the crossover, as MATLAB's tables in the paper have it)
  the crossover equations leave ``K_I`` free (``K_P`` and ``K_D`` follow from it,
  linearly); the tuner takes the largest low-frequency gain -- the largest ``K_I``
  (``K_P`` for a PD), signed by the plant's high-frequency gain -- that meets all
  requirements (Astrom-Hagglund's MIGO idea: best load-disturbance rejection under
  a robustness bound). Setpoint overshoot is then reduced with ``b`` and ``c``.
* Without ``wc``: the largest crossover that meets all requirements, searched
  downwards (20 steps a decade, then bisection) from the limit of
  :func:`crossover_limit`:
  ``wc <= min(max(w_fast, 2 p_rhp), 0.1 pi / dt)`` with ``w_fast`` the magnitude of
  the fastest plant pole, ``p_rhp`` the largest real part of an unstable pole and
  ``dt = 1 ms`` the simulation/implementation sample time. Rationale: a loop faster
  than the fastest mode the identified model describes relies on dynamics the model
  does not contain (and asks the actuator to move faster than it can); an unstable
  pole needs a crossover of about twice its rate; and at a tenth of the Nyquist
  frequency the zero-order hold of a 1 ms implementation costs at most 9 deg of phase.
  The integral term must then also keep at least 10 % of ``|C(j wc)|``
  (:data:`MIN_INTEGRAL_SHARE`), otherwise a PI would "reach" the largest crossover
  with a vanishing ``K_I``.

If only the soft requirements (or the integral share) cannot be met, the
hard-feasible controller with the smallest ``Ms`` is returned with ``success = False``
and the message names what failed; if no controller of the form meets the hard ones,
:class:`~atbmw_tool.errors.DesignError` is raised, reporting the reachable phase
margin closest to the target ("best phase margin found ...").

The search screens candidates on a 100-points-a-decade grid of the exact plant
response (vectorized; closed-loop poles by batched eigenvalues) and verifies the
chosen controller with :func:`~atbmw_tool.analysis.margins.loop_margins`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..lti.zeros import transmission_zeros
from ..models import StateSpaceModel, require_siso_continuous
from ..models import html_repr, short_repr
from ..analysis.margins import MarginsResult
from ._pid_screen import (GM_MIN_DB, MIN_INTEGRAL_SHARE, MS_MAX, PID_FILTER_FACTOR, Tuner,
                          dc_numerator_sign, hf_sign)
from ..synthesis.pid import PID_FORMS, PidController, checked_number

__all__ = ["PidTuneResult", "tune_pid", "crossover_limit", "MS_MAX", "GM_MIN_DB",
           "MIN_INTEGRAL_SHARE", "PID_FILTER_FACTOR", "SIMULATION_DT", "NYQUIST_FRACTION"]

#: Sample time (s) the crossover limit assumes for the implementation (paper: 1 ms).
SIMULATION_DT = 1e-3
#: The crossover stays below this fraction of the Nyquist frequency pi/dt.
NYQUIST_FRACTION = 0.1



# ============================================================== tuner result

@dataclass(frozen=True, eq=False)
class PidTuneResult:
    """Outcome of :func:`tune_pid`.

    Attributes
    ----------
    controller : PidController
    phase_margin : float
        Achieved phase margin (deg), the smallest over all gain crossovers.
    wc : float
        Its gain-crossover frequency (rad/s).
    margins : MarginsResult
        Full margins of the tuned loop on the model.
    success : bool
        All requirements met: stable, the target PM at the one crossover, ``Ms <= 2``,
        gain margins >= 6 dB from 0 dB and, without ``wc``, the 10 % integral share.
    message : str
    target_phase_margin : float
    wc_limit : float or None
        The crossover limit used when ``wc`` was not given.
    """

    controller: PidController
    phase_margin: float
    wc: float
    margins: MarginsResult
    success: bool
    message: str
    target_phase_margin: float = 60.0
    wc_limit: float | None = None

    __repr__ = short_repr
    _repr_html_ = html_repr

    def _summary(self) -> dict:
        c = self.controller
        return {"kind": "PID tuning", "success": str(self.success),
                "phase margin": f"{self.phase_margin:.4g} deg at {self.wc:.4g} rad/s "
                                f"(target {self.target_phase_margin:g})",
                "gains": f"K_P {c.K_P:.4g}, K_I {c.K_I:.4g}, K_D {c.K_D:.4g}, N {c.N:.4g}",
                "Ms": f"{self.margins.Ms:.4g}"}

    def as_dict(self) -> dict:
        return {"controller": self.controller.as_dict(), "phase_margin": float(self.phase_margin),
                "wc": float(self.wc), "target_phase_margin": float(self.target_phase_margin),
                "wc_limit": None if self.wc_limit is None else float(self.wc_limit),
                "success": bool(self.success), "message": self.message,
                "margins": self.margins.as_dict()}


# ============================================================== helpers

def crossover_limit(model: StateSpaceModel, dt: float = SIMULATION_DT) -> float:
    """Largest crossover frequency (rad/s) :func:`tune_pid` considers without ``wc``.

    ``min(max(w_fast, 2 p_rhp), NYQUIST_FRACTION * pi / dt)``: ``w_fast`` is the
    magnitude of the fastest plant pole (of the fastest zero for a pure integrator
    chain; ``0.1 pi/dt`` if neither exists), ``p_rhp`` the largest real part of an
    unstable pole.

    Parameters
    ----------
    model : StateSpaceModel
        Continuous-time SISO plant.
    dt : float
        Sample time (s) of the implementation.
    """
    nyq = NYQUIST_FRACTION * np.pi / dt
    poles = np.linalg.eigvals(model.A)
    mags = np.abs(poles)
    scale = max(1.0, mags.max(initial=0.0))
    nz = mags[mags > 1e-12 * scale]
    if nz.size:
        w_fast = float(nz.max())
    else:
        z = transmission_zeros(model.A, model.B, model.C, model.D)
        z = np.abs(z[np.isfinite(z)])
        z = z[z > 1e-12]
        w_fast = float(z.max()) if z.size else nyq
    rhp = poles.real[poles.real > 0]
    if rhp.size:
        w_fast = max(w_fast, 2.0 * float(rhp.max()))
    return float(min(w_fast, nyq))


# ============================================================== tune_pid

_FORM_LABEL = {"pidf": "PIDF", "pid": "PID", "pi": "PI", "pd": "PD"}


def _validate(model, phase_margin, wc, form, b, c, dt):
    dt = checked_number("dt", dt)
    if dt <= 0:
        raise DesignError(f"dt must be a positive sample time (s), got {dt:g}", field="dt")
    pm = checked_number("phase_margin", phase_margin)
    if not 0 < pm < 90:
        raise DesignError(f"phase_margin must be strictly between 0 and 90 degrees, got {pm:g}",
                          field="phase_margin")
    if wc is not None:
        wc = checked_number("wc", wc)
        if wc <= 0:
            raise DesignError(f"the crossover frequency wc must be positive (rad/s), got {wc:g}",
                              field="wc")
        # A crossover at or above Nyquist cannot be realised by the sampled controller.
        if wc >= np.pi / dt:
            raise DesignError(f"wc = {wc:g} rad/s is not below the Nyquist frequency pi/dt = "
                              f"{np.pi / dt:.4g} rad/s of the {dt:g} s controller sample time",
                              field="wc", hint=f"choose wc below {NYQUIST_FRACTION * np.pi / dt:.4g} "
                              "rad/s, or omit it to let the tuner pick")
    if form not in PID_FORMS:
        raise DesignError(f"form must be one of {', '.join(PID_FORMS)}, got {form!r}", field="form")
    b, c = checked_number("b", b), checked_number("c", c)
    if hf_sign(model) == 0:
        raise DesignError("the model has no input-output path: its transfer function is zero",
                          field="C", hint="check that B reaches the states C measures")
    if form != "pd" and dc_numerator_sign(model) == 0:
        raise DesignError("the model has a zero at s = 0, which cancels integral action",
                          field="form", hint="use form pd")
    return pm, wc, b, c


def _closest_margin(tuner: Tuner, pm: float, wcs, min_share: bool) -> float | None:
    """The phase margin in (0, 90) closest to ``pm`` that the form reaches at some ``wcs``."""
    def ok(p):
        return any(tuner.flags(w, p, coarse=True)[1 if min_share else 2] for w in wcs)

    levels = sorted(np.arange(2.5, 90.0, 2.5), key=lambda p: (abs(p - pm), p))
    found = next((p for p in levels if abs(p - pm) > 1e-9 and ok(p)), None)
    if found is None:
        return None
    lo, hi = found, pm  # reachable ... unreachable
    for _ in range(8):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _search_wc(tuner: Tuner, pm: float, scan: list[float]):
    """Largest crossover on ``scan`` (descending) with a verified controller.

    Preference: all requirements with the integral share; then stability and phase
    margin only, with the share; then without the share. The first crossover found is
    refined upwards by bisection towards the next (infeasible) scan point.
    """
    hard_share = hard_any = None
    for k, w in enumerate(scan):
        soft_ok, hard_ok, hard_no_share = tuner.flags(w, pm)
        if hard_ok and hard_share is None:
            hard_share = w
        if hard_no_share and hard_any is None:
            hard_any = w
        if not soft_ok:
            continue
        lo, hi = w, (scan[k - 1] if k > 0 else None)
        if hi is not None:
            for _ in range(10):
                mid = np.sqrt(lo * hi)
                lo, hi = (mid, hi) if tuner.flags(mid, pm)[0] else (lo, mid)
        for w_try in (lo, w):
            got = tuner.pick(w_try, pm, need_soft=True, min_share=True)
            if got is not None:
                return got
    for w, share in ((hard_share, True), (hard_any, False)):
        if w is not None:
            got = tuner.pick(w, pm, need_soft=False, min_share=share)
            if got is not None:
                return got
    return None


def tune_pid(model: StateSpaceModel, phase_margin: float = 60.0, wc: float | None = None,
             form: str = "pidf", b: float = 1.0, c: float = 1.0, *,
             dt: float = SIMULATION_DT) -> PidTuneResult:
    """Tune a PID for a target phase margin (MATLAB ``pidtune``-like); see the module notes.

    Parameters
    ----------
    model : StateSpaceModel
        Continuous-time SISO plant (may be unstable or integrating).
    phase_margin : float
        Target phase margin in degrees, strictly between 0 and 90.
    wc : float, optional
        Gain-crossover frequency (rad/s). When omitted, the largest crossover up to
        :func:`crossover_limit` that meets the requirements.
    form : {"pidf", "pid", "pi", "pd"}
    b, c : float
        Setpoint weights stored in the controller (they do not change the loop).
    dt : float
        Implementation sample time (s) used by the crossover limit.

    Returns
    -------
    PidTuneResult
        ``success`` is False when only ``Ms <= 2`` / the 6 dB gain margins (or, without
        ``wc``, the 10 % integral share) could not be met; the message says which.

    Raises
    ------
    DesignError
        Invalid arguments, a model without input-output path, or a target phase
        margin no controller of the form reaches with a stable loop (the message
        gives the closest margin that is reachable).

    Examples
    --------
    MATLAB's ``pidtune(tf(1, [1 3 3 1]), 'PI', 0.5205)`` gives K_P = 1.14, K_I = 0.454:

    >>> import atbmw_tool as at
    >>> plant = at.StateSpaceModel(A=[[0, 1, 0], [0, 0, 1], [-1, -3, -3]], B=[[0], [0], [1]],
    ...                            C=[[1, 0, 0]])
    >>> res = at.tune_pid(plant, phase_margin=60, wc=0.5205, form="pi")
    >>> round(res.controller.K_P, 3), round(res.controller.K_I, 3), round(res.phase_margin, 6)
    (1.137, 0.454, 60.0)
    """
    model = require_siso_continuous(model, "tuning")
    pm, wc_req, b, c = _validate(model, phase_margin, wc, form, b, c, dt)
    label = _FORM_LABEL[form]
    limit = None if wc_req is not None else crossover_limit(model, dt)
    tuner = Tuner(model, form, b, c, wc_req if wc_req is not None else limit)

    if wc_req is not None:
        picked = tuner.pick(wc_req, pm, need_soft=False, min_share=False)
    else:
        scan = list(limit * 10.0 ** (-np.arange(0, 61) / 20.0))  # 3 decades, 20 a decade
        picked = _search_wc(tuner, pm, scan)

    if picked is None:
        if wc_req is not None:
            where, wcs, share = f"at wc = {wc_req:.4g} rad/s", [wc_req], False
        else:
            where, wcs, share = f"at any crossover up to {limit:.4g} rad/s", scan[::6], True
        best = _closest_margin(tuner, pm, wcs, share)
        best_txt = (f"best phase margin found {best:.2f} deg" if best is not None else
                    "no phase margin between 0 and 90 deg is reachable with a stable loop")
        raise DesignError(f"no {label} reaches a {pm:g} deg phase margin with a stable closed loop "
                          f"{where}; {best_txt}", field="phase_margin",
                          hint="change the target phase margin, wc or form")

    ctrl, m, soft = picked
    w_used = m.gain_crossover_frequency
    pm_used = float(np.min(m.phase_margins))
    why = f"wc limit {limit:.4g} rad/s" if limit is not None else "requested wc"
    msg = (f"{label} K_P={ctrl.K_P:.5g} K_I={ctrl.K_I:.5g} K_D={ctrl.K_D:.5g} N={ctrl.N:.5g}: "
           f"PM {pm_used:.2f} deg at {w_used:.4g} rad/s ({why}), GM {m.gain_margin_summary}, "
           f"Ms {m.Ms:.3f}, Mt {m.Mt:.3f}")
    problems = []
    if not soft:
        problems.append(f"Ms <= {MS_MAX:g} and GM >= {GM_MIN_DB:g} dB upward and downward "
                        "not met")
    if limit is not None and ctrl.has_integrator:
        share = abs(ctrl.K_I / w_used) * abs(tuner.P(w_used))
        if share < MIN_INTEGRAL_SHARE * (1 - 1e-9):
            problems.append(f"integral share {share:.3f} < {MIN_INTEGRAL_SHARE:g} at crossover")
    if problems:
        msg += "; NOT all requirements met: " + ", ".join(problems)
    return PidTuneResult(controller=ctrl, phase_margin=pm_used, wc=float(w_used), margins=m,
                         success=not problems, message=msg, target_phase_margin=pm,
                         wc_limit=limit)
