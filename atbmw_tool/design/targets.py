"""Design by specification: search a few invariant knobs until every target holds.

Targets (:class:`DesignTargets`): the -3 dB bandwidth of ``r -> y`` on the nominal
model (MATLAB ``bandwidth``) within ``bandwidth_tolerance`` (10 %) of the request; a
minimum phase margin, a two-sided gain margin (the lower gain margin of an
open-loop-unstable loop counts as a distance below 0 dB), a maximum sensitivity
peak Ms, and the peak ``|u|`` for a reference step of amplitude ``step`` at most
``u_max``. Margins, Ms and effort must hold, with a stable closed loop, on the
nominal model and on every ``robust_to`` plant; margins are those of
:func:`atbmw_tool.design.margins.loop_margins` (the loop broken at the plant input).

Knobs (all invariant under state coordinates and output units, see
:mod:`atbmw_tool.design.config`), with ``frequency = w0`` set to the target bandwidth:

* ``uie-lqg``: ``lqi.output_weight`` (solved by :func:`scipy.optimize.brentq` so that
  the nominal bandwidth equals the target; ``R = 1`` since only the ratio matters),
  ``lqi.integral_ratio``, ``kalman.noise_ratio``, ``uie.tau_ratio`` on a small grid,
  and ``uie.qd_ratio``, bisected to the largest value that keeps every target. The
  objective: among designs that meet every target, the largest UIE gain ``|K_d|``
  (the strongest disturbance rejection).
* ``lqg``: the same without the UIE; objective the largest integral gain ``|K_w|``.
* ``pid``: a PIDF (``N = 10 wc``) shaped at its crossover ``wc``: the loop phase
  there (the requested minimum plus 3, 10 or 20 deg) and the integral share
  ``K_I / (wc |C(j wc)|)`` on a small grid, ``wc`` solved by ``brentq`` for the
  bandwidth; objective the largest ``K_I``.

An implicit target keeps every closed-loop pole within :data:`SAMPLE_RATE_LIMIT` / dt
rad/s, so that the controller sampled at ``dt`` behaves as designed, and the sampled
loop (ZOH plants under the controller discretized at ``dt``, as ``atbmw simulate``
runs it) must be stable on every plant.

The search evaluates every candidate on all plants at once with
:func:`atbmw_tool.design.loop_batch.loop_figures` (vectorized over frequency and
plants); the winner is verified with the exact ``loop_margins`` on the nominal model
and each named robust-to plant.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import DesignError, DesignFailure
from ..models import StateSpaceModel, as_model, require_siso_continuous
from ..models import html_repr, short_repr
from .controller import design_uie_lqg
from .loop_batch import PlantBatch, loop_figures
from .target_search import search_pid, search_uie, uie_config

__all__ = ["DesignTargets", "TargetDesign", "design_to_targets", "KINDS"]

KINDS = ("uie-lqg", "lqg", "pid")
#: Implicit target: every closed-loop pole within ``SAMPLE_RATE_LIMIT / dt`` rad/s, so
#: that the controller sampled at ``dt`` behaves as designed (0.5 rad per sample).
SAMPLE_RATE_LIMIT = 0.5
#: Implicit target: the loop broken at the plant input crosses over (|L| = 1) below
#: ``CROSSOVER_RATIO`` times the bandwidth target, so that the bandwidth describes the loop
#: and a large UIE gain does not push the crossover towards unmodelled dynamics.
CROSSOVER_RATIO = 6.0
_VERIFY = 20
_USER_TARGETS = ("bandwidth", "phase_margin", "gain_margin", "max_sensitivity", "u_max")
_FIRST_SAMPLES = 16
_ACTIVE_ROUNDS = 4
_ADD_SAMPLES = 24


@functools.cache
def _blas():
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


@dataclass(frozen=True)
class DesignTargets:
    """What the design must achieve.

    Parameters
    ----------
    bandwidth : float
        -3 dB bandwidth of ``r -> y`` on the nominal model (rad/s).
    phase_margin : float
        Minimum phase margin (deg), in (0, 90).
    gain_margin : float, optional
        Minimum two-sided gain margin (dB).
    max_sensitivity : float, optional
        Maximum Ms (> 1).
    u_max, step : float, optional
        Peak ``|u|`` for a reference step of ``step`` at most ``u_max``; both or neither.
    bandwidth_tolerance : float
        Relative tolerance on the bandwidth (0.1).
    dt : float
        The controller's sample time (s); the bandwidth must stay below Nyquist ``pi/dt``.

    Examples
    --------
    >>> DesignTargets(bandwidth=12.0).phase_margin
    45.0
    >>> DesignTargets(bandwidth=12.0, step=1.0)
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.DesignError: step: needs u_max (the effort limit for that step) (give both --u-max and --step)
    """

    bandwidth: float
    phase_margin: float = 45.0
    gain_margin: float | None = None
    max_sensitivity: float | None = None
    u_max: float | None = None
    step: float | None = None
    bandwidth_tolerance: float = 0.1
    dt: float = 0.001

    def __post_init__(self):
        bw = self.bandwidth
        if not (isinstance(bw, (int, float)) and math.isfinite(bw) and bw > 0):
            raise DesignError(f"must be a positive frequency in rad/s, got {bw}", field="bandwidth",
                              hint="e.g. --bandwidth 12")
        nyq = math.pi / self.dt
        if bw >= nyq:
            raise DesignError(f"{bw:g} rad/s is at or above the Nyquist frequency {nyq:.4g} rad/s "
                              f"of the {self.dt:g} s sample time", field="bandwidth",
                              hint="lower --bandwidth (a tenth of Nyquist is a practical limit)")
        if not (0 < self.phase_margin < 90):
            raise DesignError(f"must be in (0, 90) deg, got {self.phase_margin}",
                              field="phase_margin")
        if self.gain_margin is not None and not (math.isfinite(self.gain_margin)
                                                 and self.gain_margin > 0):
            raise DesignError(f"must be a positive number of dB, got {self.gain_margin}",
                              field="gain_margin")
        if self.max_sensitivity is not None and not (self.max_sensitivity > 1):
            raise DesignError(f"must be > 1, got {self.max_sensitivity}", field="max_sensitivity")
        if (self.u_max is None) != (self.step is None):
            which, other = ("step", "u_max") if self.u_max is None else ("u_max", "step")
            raise DesignError(f"needs {other} (the effort limit for that step)", field=which,
                              hint="give both --u-max and --step")
        if self.u_max is not None and not (self.u_max > 0 and self.step != 0
                                           and math.isfinite(self.step)):
            raise DesignError("u_max must be > 0 and step nonzero", field="u_max")

    def as_dict(self) -> dict:
        """The targets that are set, as plain numbers."""
        d = {"bandwidth": self.bandwidth, "bandwidth_tolerance": self.bandwidth_tolerance,
             "phase_margin": self.phase_margin}
        for k in ("gain_margin", "max_sensitivity", "u_max", "step"):
            if getattr(self, k) is not None:
                d[k] = float(getattr(self, k))
        return d


@dataclass(frozen=True, eq=False)
class TargetDesign:
    """The result of :func:`design_to_targets`.

    Attributes
    ----------
    controller : UieLqgController or PidController
        The design (the closest one when ``success`` is False).
    success : bool
        Every target holds on every plant.
    binding : str or None
        The target that binds (the worst slack) when infeasible, else the tightest one.
    achieved : dict
        Plant name -> achieved figures (``bandwidth``, ``phase_margin``,
        ``gain_margin`` in dB, two-sided, ``Ms``, ``peak_u``, ``stable``).
    weights : dict
        The knobs found (and, for a PID, its gains).
    objective : str
        What was maximised among the feasible designs, and its value.
    message : str
    evaluations : int
        Candidates evaluated.
    """

    controller: object
    success: bool
    binding: str | None
    achieved: dict
    weights: dict
    objective: str
    message: str
    evaluations: int
    targets: DesignTargets = field(default=None)
    gate: object = None  # the final gate's verdict on this design (e.g. recovery), if any

    __repr__ = short_repr
    _repr_html_ = html_repr

    def _summary(self) -> dict:
        nominal = self.achieved.get("nominal", {})
        return {"kind": "design by targets", "success": str(self.success),
                "controller": f"{getattr(self.controller, 'kind', '?')}, dt {self.controller.dt:g} s",
                "binding": str(self.binding),
                "nominal": ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                     for k, v in nominal.items()),
                "objective": self.objective}

    def spec_block(self) -> dict:
        """The controller spec's ``spec`` block: targets, achieved, weights."""
        block = {"targets": self.targets.as_dict(), "achieved": self.achieved,
                 "weights": self.weights, "objective": self.objective,
                 "feasible": bool(self.success)}
        if self.gate is not None:
            block[self.gate.name] = self.gate.figures
        return block


# ----------------------------------------------------------------- slack of a candidate

def _slacks(fig, targets: DesignTargets, nominal_index: int = 0) -> dict:
    """Normalized slack of each target, worst over plants (>= 0: met)."""
    s = {}
    unstable = ~fig.stable
    s["stability"] = float(np.min(np.where(unstable, -1.0 - np.maximum(fig.max_pole, 0), 1.0)))
    bw = fig.bandwidth[nominal_index]
    s["bandwidth"] = (1.0 - abs(bw / targets.bandwidth - 1.0) / targets.bandwidth_tolerance
                      if np.isfinite(bw) else -1.0)
    s["phase_margin"] = float(np.min(fig.phase_margin) / targets.phase_margin - 1.0)
    s["sample_rate"] = float(1.0 - np.max(fig.fastest_pole) * targets.dt / SAMPLE_RATE_LIMIT)
    s["sampled_stability"] = float(1.0 - np.max(fig.sampled_radius))
    s["crossover"] = float(1.0 - np.max(fig.crossover) / (CROSSOVER_RATIO * targets.bandwidth))
    if targets.gain_margin is not None:
        s["gain_margin"] = float(np.min(fig.gain_margin_db) / targets.gain_margin - 1.0)
    if targets.max_sensitivity is not None:
        s["max_sensitivity"] = float(1.0 - np.max(fig.Ms) / targets.max_sensitivity)
    if targets.u_max is not None:
        s["u_max"] = float(1.0 - np.nanmax(np.where(fig.stable, fig.peak_u, np.inf)) / targets.u_max)
    # +inf (no phase crossover: an infinite gain margin) is met; nan is not
    return {k: (min(v, 1e3) if not np.isnan(v) else -1e3) for k, v in s.items()}


@dataclass
class _Best:
    feasible: list = field(default_factory=list)   # (objective, ctrl, knobs, fig)
    closest: tuple | None = None                    # (min slack, ctrl, knobs, fig, slacks)
    evaluations: int = 0

    def offer(self, ctrl, knobs, fig, slacks, objective):
        self.evaluations += 1
        worst = min(slacks.values())
        if worst >= 0:
            self.feasible.append((objective, ctrl, knobs, fig))
        if self.closest is None or worst > self.closest[0]:
            self.closest = (worst, ctrl, knobs, fig, slacks)
        return worst >= 0


class _Problem:
    def __init__(self, model, targets, plants, names, n_exact=1):
        self.model, self.targets = model, targets
        wb = targets.bandwidth
        self.w = np.logspace(np.log10(wb) - 3, np.log10(wb) + 3, 601)
        self.batches = _group(plants, names, self.w)
        self.best = _Best()
        self.cache: dict = {}
        self.n_exact = n_exact

    def figures(self, ctrl):
        k = ctrl.as_lti()
        dt = self.targets.dt
        sampled = (ctrl.as_lti(dt), dt)
        figs = [loop_figures(k, b, step=self.targets.step, t_end=60.0 / self.targets.bandwidth,
                             sampled=sampled) for b in self.batches]
        return _concat(figs)

    def evaluate(self, ctrl, knobs, objective) -> tuple[bool, dict]:
        fig = self.figures(ctrl)
        sl = _slacks(fig, self.targets)
        return self.best.offer(ctrl, knobs, fig, sl, objective), sl


def _group(plants, names, w):
    """PlantBatch per state dimension, keeping the order (nominal first) recoverable."""
    by_n: dict[int, list] = {}
    for i, p in enumerate(plants):
        by_n.setdefault(p.n_states, []).append(i)
    out = []
    for idx in by_n.values():
        b = PlantBatch.from_models([plants[i] for i in idx], w, [names[i] for i in idx])
        object.__setattr__(b, "index", np.array(idx))
        out.append(b)
    return out


def _concat(figs):
    if len(figs) == 1:
        return figs[0]
    from .loop_batch import LoopFigures

    return LoopFigures(**{f: np.concatenate([getattr(x, f) for x in figs])
                          for f in LoopFigures.__dataclass_fields__})


# ----------------------------------------------------------------- the function

def design_to_targets(model: StateSpaceModel, targets: DesignTargets, *, kind: str = "uie-lqg",
                      robust_to: dict | None = None, samples=None, final_gate=None) -> TargetDesign:
    """Search the design knobs so that every target holds on the nominal and robust-to plants.

    Parameters
    ----------
    model : StateSpaceModel
        Continuous-time SISO nominal model.
    targets : DesignTargets
    kind : {"uie-lqg", "lqg", "pid"}
    robust_to : dict of str -> StateSpaceModel, optional
        Other plants (same units) on which stability, margins, Ms and effort must hold;
        the winner is verified on each with the exact ``loop_margins``.
    samples : list of StateSpaceModel, optional
        Sampled plants (e.g. from the identification covariance), checked like
        ``robust_to`` but on the frequency grid only; named ``identified[i]``.
    final_gate : callable, optional
        ``final_gate(controller)`` -> a verdict with ``success``, ``name``, ``figures`` and
        ``summary``, run on the designs that meet every other target, in the order of the
        objective (e.g. the recovery check of
        :func:`atbmw_tool.simulation.recovery.recovery_gate`); the first that passes wins,
        and when none does the gate's ``name`` binds.

    Returns
    -------
    TargetDesign
        ``success`` False (with ``binding`` and the closest design) when no design met
        every target.

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> m = StateSpaceModel(A=[[0.0, 1.0], [0.0, -20.0]], B=[[0.0], [400.0]], C=[[1.0, 0.0]])
    >>> r = design_to_targets(m, DesignTargets(bandwidth=10.0), kind="lqg")
    >>> r.success, abs(r.achieved["nominal"]["bandwidth"] / 10.0 - 1) < 0.1
    (True, True)
    """
    model = require_siso_continuous(model, "the design", strictly_proper=True)
    if kind not in KINDS:
        raise DesignError(f"must be one of {', '.join(KINDS)}, got {kind!r}", field="kind")
    robust_to = {k: as_model(v) for k, v in (robust_to or {}).items()}
    samples = list(samples or [])
    names = ["nominal"] + list(robust_to) + [f"identified[{i}]" for i in range(len(samples))]
    plants = [model] + list(robust_to.values()) + samples
    n_named = 1 + len(robust_to)
    search = search_pid if kind == "pid" else functools.partial(search_uie, lqg=(kind == "lqg"))
    with _blas().limit(limits=1, user_api="blas"):
        full = _Problem(model, targets, plants, names, n_named)
        if not samples:
            search(full)
            return _finish(full, kind, names, plants, full, final_gate)[0]
        # Active set: search on the named plants and the first samples (the ±3 sigma corners),
        # verify on all of them, add the samples that fail, search again.
        active = list(range(min(_FIRST_SAMPLES, len(samples))))
        for _ in range(_ACTIVE_ROUNDS):
            idx = list(range(n_named)) + [n_named + i for i in active]
            prob = _Problem(model, targets, [plants[i] for i in idx], [names[i] for i in idx],
                            n_named)
            search(prob)
            res, failing = _finish(prob, kind, names, plants, full, final_gate)
            new = [i - n_named for i in failing if i >= n_named and i - n_named not in active]
            if res.success or not new:
                return res
            active += new[:_ADD_SAMPLES]
        return res


def _entry_ok(a: dict, t: DesignTargets) -> bool:
    """One plant's achieved figures against the targets (bandwidth is nominal-only)."""
    ok = a["stable"] and a.get("sampled_radius", 0.0) < 1.0
    ok &= a.get("phase_margin", -math.inf) >= t.phase_margin * (1 - 1e-3)
    ok &= a.get("fastest_pole", 0.0) * t.dt <= SAMPLE_RATE_LIMIT * (1 + 1e-3)
    ok &= a.get("crossover", 0.0) <= CROSSOVER_RATIO * t.bandwidth * (1 + 1e-3)
    if t.gain_margin is not None:
        ok &= a.get("gain_margin", 0.0) >= t.gain_margin * (1 - 1e-3)
    if t.max_sensitivity is not None:
        ok &= a.get("Ms", math.inf) <= t.max_sensitivity * (1 + 1e-3)
    if t.u_max is not None:
        ok &= a.get("peak_u", math.inf) <= t.u_max * (1 + 1e-3)
    return bool(ok)


def _achieved(prob: _Problem, ctrl, names, plants) -> dict:
    """Exact figures (loop_margins) on each named plant; grid figures for sampled ones."""
    from .margins import loop_margins

    fig = prob.figures(ctrl)
    order = np.concatenate([b.index for b in prob.batches])
    out = {}
    exact_names = set(names[:prob.n_exact])
    for pos, i in enumerate(order):
        name = names[i]
        entry = {"stable": bool(fig.stable[pos]), "fastest_pole": _num(fig.fastest_pole[pos]),
                 "sampled_radius": _num(fig.sampled_radius[pos]),
                 "crossover": _num(fig.crossover[pos]),
                 "peak_u": _num(fig.peak_u[pos]) if prob.targets.u_max is not None else None}
        if name in exact_names:
            m = loop_margins(ctrl, plant=plants[i])
            entry.update(stable=bool(m.stable), phase_margin=_num(m.phase_margin),
                         gain_margin=_num(abs(m.gain_margin_db)), Ms=_num(m.Ms),
                         bandwidth=_num(m.bandwidth))
        else:
            entry.update(phase_margin=_num(fig.phase_margin[pos]),
                         gain_margin=_num(fig.gain_margin_db[pos]), Ms=_num(fig.Ms[pos]),
                         bandwidth=_num(fig.bandwidth[pos]))
        out[name] = {k: v for k, v in entry.items() if v is not None}
    return out


def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else (None if math.isnan(x) else x)


def _exact_slacks(achieved: dict, targets: DesignTargets) -> dict:
    s = {"stability": min(1.0 if a["stable"] else -1.0 for a in achieved.values())}
    s["sample_rate"] = 1.0 - max(a.get("fastest_pole", 0.0) for a in achieved.values()) \
        * targets.dt / SAMPLE_RATE_LIMIT
    s["sampled_stability"] = 1.0 - max(a.get("sampled_radius", 0.0) for a in achieved.values())
    s["crossover"] = 1.0 - max(a.get("crossover", 0.0) for a in achieved.values()) \
        / (CROSSOVER_RATIO * targets.bandwidth)
    bw = achieved["nominal"].get("bandwidth")
    s["bandwidth"] = (1.0 - abs(bw / targets.bandwidth - 1.0) / targets.bandwidth_tolerance
                      if bw is not None and math.isfinite(bw) else -1.0)
    s["phase_margin"] = min(a.get("phase_margin", -math.inf) for a in achieved.values()) \
        / targets.phase_margin - 1.0
    if targets.gain_margin is not None:
        s["gain_margin"] = min(a.get("gain_margin", 0.0) for a in achieved.values()) \
            / targets.gain_margin - 1.0
    if targets.max_sensitivity is not None:
        s["max_sensitivity"] = 1.0 - max(a.get("Ms", math.inf) for a in achieved.values()) \
            / targets.max_sensitivity
    if targets.u_max is not None:
        s["u_max"] = 1.0 - max(a.get("peak_u", math.inf) for a in achieved.values()) / targets.u_max
    return s


def _weights(ctrl, knobs, kind) -> dict:
    if kind == "pid":
        return {**knobs, "K_P": float(ctrl.K_P), "K_I": float(ctrl.K_I), "K_D": float(ctrl.K_D),
                "N": float(ctrl.N)}
    out = {k: float(v) for k, v in knobs.items()}
    out["r"] = 1.0
    if kind == "lqg":
        out.pop("qd_ratio", None)
        out.pop("tau_ratio", None)
    return out


def _finish(prob: _Problem, kind: str, names, plants, verify: _Problem, final_gate=None):
    """The best feasible design that the exact check on every plant confirms, or the closest.

    Returns the TargetDesign and the indices of the plants where the last candidate failed.
    """
    best, t = prob.best, prob.targets
    obj_name = {"uie-lqg": "|K_d|/tau (UIE integral gain)", "lqg": "|K_w| (integral gain)",
                "pid": "K_I (integral gain)"}[kind]
    failing: list[int] = []
    gated = None  # the best design that met every target but the final gate
    for objective, ctrl, knobs, _fig in sorted(best.feasible, key=lambda c: -c[0])[:_VERIFY]:
        if kind != "pid":
            try:  # the full design with every check of (A.12) and Assumptions 1-3
                ctrl = design_uie_lqg(prob.model, uie_config(knobs))
            except (DesignError, DesignFailure):
                continue
            ctrl = ctrl.without_uie() if kind == "lqg" else ctrl
        achieved = _achieved(verify, ctrl, names, plants)
        sl = _exact_slacks(achieved, t)
        failing = [i for i, n in enumerate(names) if not _entry_ok(achieved[n], t)]
        if min(sl.values()) >= -1e-3 and not failing:
            verdict = final_gate(ctrl) if final_gate is not None else None
            if verdict is not None and not verdict.success:
                gated = gated or (ctrl, knobs, achieved, verdict)
                continue
            tight = _tightest(sl)
            return TargetDesign(
                controller=ctrl, success=True, binding=tight, achieved=achieved,
                weights=_weights(ctrl, knobs, kind),
                objective=f"largest {obj_name} among the designs meeting every target: "
                          f"{objective:.6g}",
                message=f"every target met on {len(names)} plant(s); largest {obj_name} "
                        f"{objective:.4g}; tightest target: {tight}",
                evaluations=best.evaluations, targets=t, gate=verdict), []
    if gated is not None:  # every other target holds; the final gate binds
        ctrl, knobs, achieved, verdict = gated
        return TargetDesign(
            controller=ctrl, success=False, binding=verdict.name, achieved=achieved,
            weights=_weights(ctrl, knobs, kind),
            objective=f"largest {obj_name} among the designs meeting every other target",
            message=f"no design meets every target: {verdict.name} binds; best reached "
                    f"{verdict.summary}", evaluations=best.evaluations, targets=t,
            gate=verdict), []
    if best.closest is None:
        raise DesignFailure("no candidate design could be computed for these targets",
                            field="bandwidth", hint="check the model and the bandwidth")
    _, ctrl, knobs, _fig, sl = best.closest
    achieved = _achieved(verify, ctrl, names, plants)
    if not failing:
        failing = [i for i, n in enumerate(names) if not _entry_ok(achieved[n], t)]
    sl = _exact_slacks(achieved, t) if best.feasible else sl
    binding = min(sl, key=sl.get)
    return TargetDesign(
        controller=ctrl, success=False, binding=binding, achieved=achieved,
        weights=_weights(ctrl, knobs, kind), objective="closest design (max of the worst slack)",
        message=f"no design meets every target: {binding} binds; best reached "
                + _best_values(achieved, t),
        evaluations=best.evaluations, targets=t), failing


def _tightest(slacks: dict) -> str:
    """The user target with the least slack (the implicit guards only when they bind)."""
    user = {k: v for k, v in slacks.items() if k in _USER_TARGETS}
    return min(user, key=user.get)


def _best_values(achieved: dict, t: DesignTargets) -> str:
    nom = achieved["nominal"]
    parts = [f"bandwidth {nom.get('bandwidth', float('nan')):.4g} rad/s (target {t.bandwidth:g})"]
    pm = min(a.get("phase_margin", -math.inf) for a in achieved.values())
    parts.append(f"PM {pm:.1f} deg (min {t.phase_margin:g})")
    if t.gain_margin is not None:
        gm = min(a.get("gain_margin", 0.0) for a in achieved.values())
        parts.append(f"GM {gm:.1f} dB (min {t.gain_margin:g})")
    if t.max_sensitivity is not None:
        ms = max(a.get("Ms", math.inf) for a in achieved.values())
        parts.append(f"Ms {ms:.3g} (max {t.max_sensitivity:g})")
    if t.u_max is not None:
        pu = max(a.get("peak_u", math.inf) for a in achieved.values())
        parts.append(f"peak |u| {pu:.4g} (max {t.u_max:g})")
    unstable = [k for k, a in achieved.items() if not a["stable"]]
    if unstable:
        parts.append(f"unstable on {len(unstable)} plant(s) ({', '.join(unstable[:3])})")
    return ", ".join(parts)


def replace_targets(t: DesignTargets, **kw) -> DesignTargets:
    """A copy of ``t`` with some fields changed (validated again).

    Examples
    --------
    >>> replace_targets(DesignTargets(bandwidth=5.0), bandwidth=6.0).bandwidth
    6.0
    """
    return replace(t, **kw)
