"""Design by specification: search a few invariant knobs until every target holds.

Targets (:class:`DesignTargets`), judged on **the loop that runs**: the exact ZOH plant
at ``dt`` under the discrete controller that ``atbmw simulate`` and ``atbmw export`` run
(:mod:`atbmw_tool.analysis.sampled`); ``continuous=True`` judges the continuous loop instead.

* the -3 dB bandwidth of ``r -> y`` on the nominal model within ``bandwidth_tolerance``
  (10 %) of the request;
* a minimum phase margin (45 deg), a two-sided gain margin (6 dB; the lower gain margin of
  an open-loop-unstable loop counts as a distance below 0 dB), a maximum sensitivity peak
  ``Ms`` (2) and a delay margin ``min_i PM_i / w_i`` (``2 dt``) -- the defaults are the
  gates of ``atbmw check``, so that design and check agree; each can be overridden (0 dB,
  ``inf`` and 0 s switch them off);
* optionally the peak ``|u|`` for a reference step of amplitude ``step`` at most ``u_max``;
* optionally, on the sampled loop that runs (whichever loop is judged): the rms of ``u``
  caused by white measurement noise of standard deviation ``noise_std`` per sample,
  ``noise_std`` times the exact H2 norm of the closed loop from the noise to ``u``, at most
  ``u_noise_rms`` (``noise_std`` alone reports the figure); the overshoot (%) of the step
  response ``r -> y`` at most ``overshoot``;
* optionally the roll-off: ``|K|`` at the Nyquist frequency at least ``roll_off`` dB below
  ``|K|`` at the highest gain crossover (``K`` the controller's path ``y -> u``).

Every target but the bandwidth holds on the nominal model and on every robust-to plant:
named plants, the members of a delay or lag family (``robust_delay``, ``robust_lag``),
and samples of the identification covariance.

Implicit guards keep the result implementable; they follow physics:

* ``sample_rate``: the eigenvalues of the controller itself (observer, UIE filter, PID
  derivative filter) and the closed-loop poles that the feedback *moved* lie within
  :data:`SAMPLE_RATE_LIMIT` / dt rad/s. A closed-loop pole is unmoved when a stable
  open-loop plant pole ``p`` lies within ``0.05 |p|`` of it
  (:data:`~atbmw_tool.tuning.target_eval.UNMOVED_TOLERANCE`): a drive lag or the poles of
  a Pade delay that no controller moves never make a design infeasible;
* ``sampled_stability``: the sampled loop is stable on every plant (no margin from the
  unit circle is added: slow closed-loop poles are normal here);
* ``crossover``: the loop crosses over below :data:`CROSSOVER_RATIO` times the bandwidth.

Knobs (all invariant under state coordinates and output units), with ``w0`` the target
bandwidth: for ``uie-lqg`` and ``lqg`` the LQI output weight (solved for the bandwidth),
integral ratio, Kalman noise ratio, UIE filter ratio and ``q_d`` (bisected), refined where
a target is nearly met (:mod:`.target_search`); for ``pid`` a PIDF shaped at its
crossover: phase, derivative filter ``N / w_c`` and integral share searched, ``w_c``
solved for the bandwidth (:mod:`.target_pid`). The objective -- the largest UIE integral
gain ``|K_d|/tau``, integral gain ``|K_w|`` or ``K_I`` among the designs that meet every
target -- is recorded in ``spec.objective``. The winner is verified exactly
(:mod:`.target_verify`), then passes the final gates (a list of callables).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import DesignError
from ..linalg import one_blas_thread
from ..lti.connect import series
from ..models import StateSpaceModel, as_model, require_siso_continuous
from .target_eval import (CROSSOVER_RATIO, SAMPLE_RATE_LIMIT, AnalysisPlant, ControllerStack,
                          PlantSet, evaluate, overshoot_slack, roll_off_slack)
from .target_verify import TargetDesign

__all__ = ["DesignTargets", "TargetDesign", "design_to_targets", "KINDS", "SAMPLE_RATE_LIMIT",
           "CROSSOVER_RATIO", "family_members", "check_families"]

KINDS = ("uie-lqg", "lqg", "pid")
#: The members of a delay or lag family that are checked: these fractions of its maximum.
FAMILY_FRACTIONS = (0.25, 0.5, 0.75, 1.0)
_FLOOR = 5.0
_STABILITY = ("stability", "sampled_stability")
_FIRST_SAMPLES = 16
_ACTIVE_ROUNDS = 4
_ADD_SAMPLES = 24


def _finite_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class DesignTargets:
    """What the design must achieve.

    Parameters
    ----------
    bandwidth : float
        -3 dB bandwidth of ``r -> y`` on the nominal model (rad/s).
    phase_margin : float
        Minimum phase margin (deg), in (0, 90).
    gain_margin : float or None
        Minimum two-sided gain margin (dB), default 6 (``check``'s gate); 0 or None: none.
    max_sensitivity : float or None
        Maximum Ms, default 2 (``check``'s gate); ``inf`` or None: none.
    delay_margin : float or None
        Minimum delay margin (s); None: twice ``dt`` (``check``'s gate); 0: none.
    u_max : float, optional
        Largest peak ``|u|`` (input units) for a reference step of ``step``; given with
        ``step`` or not at all.
    step : float, optional
        Amplitude (output units) of the reference step whose peak ``|u|`` is bounded by
        ``u_max``; given with ``u_max`` or not at all.
    noise_std : float, optional
        Standard deviation of white measurement noise per sample (output units): the
        noise-to-``u`` rms is reported (and gated by ``u_noise_rms``).
    u_noise_rms : float, optional
        Largest rms of ``u`` caused by that noise (input units); needs ``noise_std``.
    overshoot : float, optional
        Largest overshoot (%) of the linear sampled loop's step response ``r -> y``.
    roll_off : float, optional
        ``|K(pi/dt)|`` at least this many dB below ``|K|`` at the crossover.
    bandwidth_tolerance : float
        Relative tolerance on the bandwidth (0.1).
    dt : float
        The controller's sample time (s); the bandwidth must stay below Nyquist ``pi/dt``.
    continuous : bool
        Judge the continuous loop instead of the sampled one.

    Examples
    --------
    >>> t = DesignTargets(bandwidth=12.0)
    >>> t.phase_margin, t.gain_margin, t.max_sensitivity, t.min_delay_margin
    (45.0, 6.0, 2.0, 0.002)
    >>> DesignTargets(bandwidth=12.0, step=1.0)
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.DesignError: step: needs u_max (the effort limit for that step) (give both --u-max and --step)
    """

    bandwidth: float
    phase_margin: float = 45.0
    gain_margin: float | None = 6.0
    max_sensitivity: float | None = 2.0
    delay_margin: float | None = None
    u_max: float | None = None
    step: float | None = None
    noise_std: float | None = None
    u_noise_rms: float | None = None
    overshoot: float | None = None
    roll_off: float | None = None
    bandwidth_tolerance: float = 0.1
    dt: float = 0.001
    continuous: bool = False

    def __post_init__(self):
        bw = self.bandwidth
        if not (_finite_number(self.dt) and self.dt > 0):
            raise DesignError(f"must be a positive sample time in seconds, got {self.dt}",
                              field="dt", hint="e.g. --dt 0.001")
        if not (_finite_number(bw) and bw > 0):
            raise DesignError(f"must be a positive frequency in rad/s, got {bw}", field="bandwidth",
                              hint="e.g. --bandwidth 12")
        nyq = math.pi / self.dt
        if bw >= nyq:
            raise DesignError(f"{bw:g} rad/s is at or above the Nyquist frequency {nyq:.4g} rad/s "
                              f"of the {self.dt:g} s sample time", field="bandwidth",
                              hint="lower --bandwidth (a tenth of Nyquist is a practical limit)")
        if not (_finite_number(self.phase_margin) and 0 < self.phase_margin < 90):
            raise DesignError(f"must be in (0, 90) deg, got {self.phase_margin}",
                              field="phase_margin")
        if self.gain_margin is not None and not (_finite_number(self.gain_margin)
                                                 and self.gain_margin >= 0):
            raise DesignError(f"must be a number of dB >= 0, got {self.gain_margin}",
                              field="gain_margin", hint="0 switches the target off")
        if self.max_sensitivity is not None and not (
                isinstance(self.max_sensitivity, (int, float)) and self.max_sensitivity > 1):
            raise DesignError(f"must be > 1, got {self.max_sensitivity}", field="max_sensitivity",
                              hint="inf switches the target off")
        if self.delay_margin is not None and not (_finite_number(self.delay_margin)
                                                  and self.delay_margin >= 0):
            raise DesignError(f"must be a number of seconds >= 0, got {self.delay_margin}",
                              field="delay_margin", hint="0 switches the target off")
        if (self.u_max is None) != (self.step is None):
            which, other = ("step", "u_max") if self.u_max is None else ("u_max", "step")
            raise DesignError(f"needs {other} (the effort limit for that step)", field=which,
                              hint="give both --u-max and --step")
        if self.u_max is not None and not (_finite_number(self.u_max) and self.u_max > 0
                                           and _finite_number(self.step) and self.step != 0):
            raise DesignError("u_max must be > 0 and step nonzero", field="u_max")
        self._check_noise_and_shape()

    def _check_noise_and_shape(self):
        for name, positive, hint in (
                ("noise_std", True, "the sensor's noise per sample, e.g. --noise-std 0.02"),
                ("u_noise_rms", True, "input units, e.g. --u-noise-rms 0.3"),
                ("overshoot", False, "a percentage, e.g. --overshoot 10"),
                ("roll_off", False, "dB, e.g. --roll-off 6")):
            v = getattr(self, name)
            if v is not None and not (_finite_number(v) and (v > 0 if positive else v >= 0)):
                raise DesignError(f"must be a finite number {'> 0' if positive else '>= 0'}, "
                                  f"got {v}", field=name, hint=hint)
        if self.u_noise_rms is not None and self.noise_std is None:
            raise DesignError("needs noise_std (the measurement noise it bounds)",
                              field="u_noise_rms", hint="give --noise-std SIGMA with --u-noise-rms")

    @property
    def min_delay_margin(self) -> float:
        """The delay-margin target in seconds (``2 dt`` unless given)."""
        return 2.0 * self.dt if self.delay_margin is None else float(self.delay_margin)

    @property
    def loop(self) -> str:
        """``"sampled"`` or ``"continuous"``: which loop the targets are judged on."""
        return "continuous" if self.continuous else "sampled"

    def active(self) -> dict:
        """The optional targets in force: name -> threshold."""
        out = {}
        if self.gain_margin:
            out["gain_margin"] = float(self.gain_margin)
        if self.max_sensitivity is not None and math.isfinite(self.max_sensitivity):
            out["max_sensitivity"] = float(self.max_sensitivity)
        if self.min_delay_margin > 0:
            out["delay_margin"] = self.min_delay_margin
        if self.u_max is not None:
            out["u_max"] = float(self.u_max)
        if self.u_noise_rms is not None:
            out["u_noise_rms"] = float(self.u_noise_rms)
        if self.overshoot is not None:
            out["overshoot"] = float(self.overshoot)
        if self.roll_off is not None:
            out["roll_off"] = float(self.roll_off)
        return out

    @property
    def sampled_figures(self) -> bool:
        """Whether the search needs the noise and overshoot figures of the sampled loop."""
        return self.noise_std is not None or self.overshoot is not None

    def as_dict(self) -> dict:
        """The targets in force, as plain numbers, and the loop they are judged on."""
        d = {"bandwidth": self.bandwidth, "bandwidth_tolerance": self.bandwidth_tolerance,
             "phase_margin": self.phase_margin, **self.active(), "loop": self.loop,
             "dt": float(self.dt)}
        if self.step is not None:
            d["step"] = float(self.step)
        if self.noise_std is not None:
            d["noise_std"] = float(self.noise_std)
        return d


def family_members(maximum: float) -> list[float]:
    """The members of a delay or lag family that are checked (:data:`FAMILY_FRACTIONS`).

    Examples
    --------
    >>> family_members(0.004)
    [0.001, 0.002, 0.003, 0.004]
    """
    return [round(f * maximum, 15) for f in FAMILY_FRACTIONS]


def _lagged(model: StateSpaceModel, tau: float) -> StateSpaceModel:
    """``model`` behind an input lag ``1 / (tau s + 1)`` (states ``[x_lag; x]``)."""
    A, B, C, D = series(([[-1.0 / tau]], [[1.0 / tau]], [[1.0]], [[0.0]]), model)
    return model.replace(A=A, B=B, C=C, D=D, name=None)


def _analysis_plants(model, robust_to, samples, robust_delay, robust_lag):
    plants = [AnalysisPlant("nominal", model)]
    plants += [AnalysisPlant(k, v) for k, v in robust_to.items()]
    families = {}
    if robust_delay:
        members = family_members(robust_delay)
        plants += [AnalysisPlant(f"delay {d * 1e3:.4g} ms", model, delay=d, group="delay")
                   for d in members]
        families["delay"] = {"max": float(robust_delay), "members": members,
                             "applied_to": "nominal", "exact": "modified z-transform"}
    if robust_lag:
        members = family_members(robust_lag)
        plants += [AnalysisPlant(f"lag {t * 1e3:.4g} ms", _lagged(model, t), group="lag")
                   for t in members]
        families["lag"] = {"max": float(robust_lag), "members": members, "applied_to": "nominal"}
    plants += [AnalysisPlant(f"identified[{i}]", s, group="identified")
               for i, s in enumerate(samples)]
    return plants, families


# ----------------------------------------------------------------- slack of candidates

def slacks(fig, t: DesignTargets) -> dict:
    """Normalized slack of each target and guard, worst over plants, ``(K,)`` arrays (>= 0 met)."""
    s = {}
    # An unstable loop ranks below every stable one, and by how unstable it is; the other
    # slacks are clipped at -FLOOR (their figures mean little there).
    if t.continuous:
        s["stability"] = np.where(fig.stable, 1.0, -_FLOOR - 1.0).min(axis=1)
    s["sampled_stability"] = np.where(fig.radius < 1.0, 1.0, -_FLOOR - 1.0 - np.minimum(
        fig.radius - 1.0, 1e3)).min(axis=1)
    bw = fig.bandwidth[:, 0]
    with np.errstate(invalid="ignore"):
        s["bandwidth"] = np.where(np.isfinite(bw), 1.0 - np.abs(bw / t.bandwidth - 1.0)
                                  / t.bandwidth_tolerance, -1.0)
        s["phase_margin"] = fig.phase_margin.min(axis=1) / t.phase_margin - 1.0
        guard = fig.controller_pole
        if t.continuous:  # on the sampled loop the moved poles are judged exactly already
            guard = np.maximum(guard, np.nanmax(
                np.where(np.isnan(fig.moved_pole), 0.0, fig.moved_pole), axis=1))
        s["sample_rate"] = 1.0 - guard * t.dt / SAMPLE_RATE_LIMIT
        s["crossover"] = 1.0 - fig.crossover.max(axis=1) / (CROSSOVER_RATIO * t.bandwidth)
        act = t.active()
        if "gain_margin" in act:
            s["gain_margin"] = fig.gain_margin_db.min(axis=1) / act["gain_margin"] - 1.0
        if "max_sensitivity" in act:
            s["max_sensitivity"] = 1.0 - fig.Ms.max(axis=1) / act["max_sensitivity"]
        if "delay_margin" in act:
            s["delay_margin"] = fig.delay_margin.min(axis=1) / act["delay_margin"] - 1.0
        if "u_max" in act:
            pk = np.where(fig.stable, fig.peak_u, np.inf)
            s["u_max"] = 1.0 - np.nanmax(pk, axis=1) / act["u_max"]
        if "u_noise_rms" in act:
            rms = np.where(fig.stable, t.noise_std * fig.noise_gain, np.inf)
            s["u_noise_rms"] = 1.0 - np.nanmax(rms, axis=1) / act["u_noise_rms"]
        if "overshoot" in act:
            over = np.where(fig.stable, fig.overshoot, np.inf)
            s["overshoot"] = overshoot_slack(np.nanmax(over, axis=1), act["overshoot"])
        if "roll_off" in act:
            s["roll_off"] = roll_off_slack(np.nanmin(fig.roll_off, axis=1), act["roll_off"])
    # +inf (no phase crossover: an infinite gain margin) is met; nan is not
    return {k: np.where(np.isnan(v), -_FLOOR, np.clip(v, -_FLOOR if k not in _STABILITY else
                                                      -np.inf, 1e3)) for k, v in s.items()}


@dataclass
class _Best:
    feasible: list = field(default_factory=list)   # (objective, ctrl, knobs)
    closest: tuple | None = None                    # (min slack, ctrl, knobs, slacks)
    evaluations: int = 0


class _Problem:
    """The search state that :mod:`.target_search` and :mod:`.target_pid` drive."""

    def __init__(self, model, targets: DesignTargets, plants):
        self.model, self.targets = model, targets
        self.plants = list(plants)
        self.pset = PlantSet(self.plants, targets.dt, targets.bandwidth,
                             sampled=not targets.continuous)
        self.best = _Best()
        self.cache: dict = {}

    @property
    def sampled(self) -> bool:
        return not self.targets.continuous

    def figures(self, stack: ControllerStack):
        t = self.targets
        return evaluate(stack, self.pset, step=t.step, t_end=60.0 / t.bandwidth,
                        sampled_figures=t.sampled_figures, with_roll_off=t.roll_off is not None)

    def evaluate(self, ctrl, knobs, objective) -> float:
        """Offer one controller; returns its worst slack."""
        return float(self.evaluate_stack(ControllerStack.of([ctrl], self.targets.dt),
                                          lambda i: ctrl, [knobs], [objective])[0])

    def evaluate_stack(self, stack: ControllerStack, make, knobs: list, objectives) -> np.ndarray:
        """Offer ``K`` candidates at once; ``make(i)`` builds controller ``i`` when kept."""
        sl = slacks(self.figures(stack), self.targets)
        worst = np.min(np.vstack(list(sl.values())), axis=0)
        for i in range(stack.K):
            one = {k: float(v[i]) for k, v in sl.items()}
            self.best.evaluations += 1
            if worst[i] >= 0:
                self.best.feasible.append((float(objectives[i]), make(i), knobs[i]))
            if self.best.closest is None or worst[i] > self.best.closest[0]:
                self.best.closest = (float(worst[i]), make(i), knobs[i], one)
        return worst


# ----------------------------------------------------------------- the function

def design_to_targets(model: StateSpaceModel, targets: DesignTargets, *, kind: str = "uie-lqg",
                      robust_to: dict | None = None, samples=None,
                      robust_delay: float | None = None, robust_lag: float | None = None,
                      final_gates=()) -> TargetDesign:
    """Search the design knobs so that every target holds on the nominal and robust-to plants.

    Parameters
    ----------
    model : StateSpaceModel
        Continuous-time SISO nominal model.
    targets : DesignTargets
    kind : {"uie-lqg", "lqg", "pid"}
    robust_to : dict of str -> StateSpaceModel, optional
        Other plants (same units) on which stability, margins, Ms and effort must hold;
        the winner is verified on each exactly.
    samples : list of StateSpaceModel, optional
        Sampled plants (e.g. from the identification covariance), checked like
        ``robust_to`` but on the frequency grid only; named ``identified[i]``.
    robust_delay : float, optional
        An input delay up to this many seconds on the nominal model (members
        :func:`family_members`, each exact in the sampled loop).
    robust_lag : float, optional
        An extra first-order input lag up to this time constant (s) on the nominal model.
    final_gates : sequence of callables
        Applied, in objective order, to the candidates that met every target:
        ``gate(controller, plants, targets)`` with ``plants`` the named plants
        (name -> ``AnalysisPlant``) returns a :class:`~.target_verify.GateOutcome`; the
        first candidate that passes them all wins. A gate of the form
        ``gate(controller)`` -> a verdict with ``success``, ``name``, ``figures`` and
        ``summary`` (e.g. the recovery check of
        :func:`atbmw_tool.simulation.recovery.recovery_gate`) enters this list as
        :func:`~.target_verify.verdict_gate` ``(gate)``: the winner's verdict is then the
        result's ``gate``, and its ``figures`` go into the spec block under its ``name``.

    Returns
    -------
    TargetDesign
        ``success`` False (with ``binding`` and the closest design) when no design met
        every target.

    Examples
    --------
    >>> m = StateSpaceModel(A=[[0.0, 1.0], [0.0, -20.0]], B=[[0.0], [400.0]], C=[[1.0, 0.0]])
    >>> r = design_to_targets(m, DesignTargets(bandwidth=10.0), kind="lqg")
    >>> r.success, abs(r.achieved["nominal"]["bandwidth"] / 10.0 - 1) < 0.1
    (True, True)
    """
    from .target_pid import search_pid
    from .target_search import search_uie
    from .target_verify import finish

    model = require_siso_continuous(model, "the design", strictly_proper=True)
    if kind not in KINDS:
        raise DesignError(f"must be one of {', '.join(KINDS)}, got {kind!r}", field="kind")
    check_families(targets, robust_delay, robust_lag)
    final_gates = list(final_gates)
    robust_to = {k: as_model(v) for k, v in (robust_to or {}).items()}
    samples = list(samples or [])
    plants, families = _analysis_plants(model, robust_to, samples, robust_delay, robust_lag)
    n_named = sum(p.group != "identified" for p in plants)
    search = search_pid if kind == "pid" else functools.partial(search_uie, lqg=(kind == "lqg"))
    with one_blas_thread():
        # Active set: search on the named plants and the first samples (the ±3 sigma corners),
        # verify on all of them, add the samples that fail, search again.
        full = _Problem(model, targets, plants)
        active = list(range(min(_FIRST_SAMPLES, len(samples))))
        for _ in range(_ACTIVE_ROUNDS):
            idx = list(range(n_named)) + [n_named + i for i in active]
            prob = full if len(idx) == len(plants) else \
                _Problem(model, targets, [plants[i] for i in idx])
            search(prob)
            res, failing = finish(prob, kind, full, final_gates, families)
            new = [i - n_named for i in failing if i >= n_named and i - n_named not in active]
            if res.success or not new:
                return res
            active += new[:_ADD_SAMPLES]
        return res


def check_families(t: DesignTargets, delay, lag) -> None:
    """Validate ``--robust-to-delay`` and ``--robust-to-lag`` against the targets (ValueError)."""
    for name, v in (("robust_delay", delay), ("robust_lag", lag)):
        if v is None:
            continue
        if not (_finite_number(v) and v > 0):
            raise DesignError(f"must be a positive number of seconds, got {v}",
                              field="--" + name.replace("_", "-to-"), hint="e.g. 0.003")
        if v > 1.0 / t.bandwidth:
            raise DesignError(f"{v:g} s is longer than 1/bandwidth = {1 / t.bandwidth:.4g} s: no "
                              "loop at that bandwidth survives it",
                              field="--" + name.replace("_", "-to-"),
                              hint="lower --bandwidth or the family's maximum")
    if delay and t.continuous:
        raise DesignError("an exact delay is a property of the sampled loop; with --continuous "
                          "give a plant file with a Pade delay to --robust-to",
                          field="--robust-to-delay")

