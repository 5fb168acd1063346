"""The exact verification of design by targets, its final gates and its messages.

The search (:mod:`.target_search`, :mod:`.target_pid`) ranks candidates on a frequency
grid; :func:`finish` then takes those that met every target in objective order, checks each
exactly on every named plant (:func:`~atbmw_tool.analysis.sampled.sampled_margins`, or
:func:`~atbmw_tool.analysis.margins.loop_margins` when the continuous loop is judged), and
applies the final gates. A final gate is any callable
``gate(controller, plants, targets) -> GateOutcome``; the honesty check of the UIE
(:func:`uie_effect_db`) is one, built in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable, NamedTuple

import numpy as np

from ..errors import DesignError, DesignFailure
from ..models import html_repr, short_repr
from .target_eval import (CROSSOVER_RATIO, SAMPLE_RATE_LIMIT, UIE_EFFECT_DB, USER_TARGETS,
                          ControllerStack, evaluate, overshoot_slack, roll_off,
                          roll_off_slack, uie_effect_db)

__all__ = ["GateOutcome", "TargetDesign", "finish", "uie_effect_db", "UIE_EFFECT_DB",
           "exact_achieved", "verdict_gate"]

_VERIFY = 20
_TOL = 1e-3
#: The UIE knobs a plain LQG's design config carries (unused: it has no UIE).
LQG_UIE_KNOBS = {"qd_ratio": 1.0, "tau_ratio": 0.1}
#: Without an overshoot target, a linear step overshoot above this (%) is noted (the
#: recovery check's default limit for saturated steps).
OVERSHOOT_NOTE = 25.0
_OBJECTIVES = {"uie-lqg": "|K_d|/tau (UIE integral gain)", "lqg": "|K_w| (integral gain)",
               "pid": "K_I (integral gain)"}


@dataclass(frozen=True)
class GateOutcome:
    """What a final gate found.

    Attributes
    ----------
    met : bool
    name : str
        The gate's name (the binding target when it fails).
    value : float
        Its figure for this candidate (the best one is reported when all fail).
    text : str
        One line for the message.
    """

    met: bool
    name: str
    value: float = float("nan")
    text: str = ""
    verdict: object = None


def verdict_gate(gate):
    """A final gate ``gate(controller) -> verdict`` (``success``, ``name``, ``figures``,
    ``summary``), such as the recovery check, as a gate of this module's form."""
    def wrapped(ctrl, plants, targets) -> GateOutcome:
        v = gate(ctrl)
        return GateOutcome(bool(v.success), v.name, 1.0 if v.success else 0.0, v.summary,
                           verdict=v)
    return wrapped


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
        Plant name -> achieved figures on the judged loop (``bandwidth``,
        ``phase_margin``, ``gain_margin`` in dB, two-sided, ``Ms``, ``delay_margin``,
        ``peak_u``, ``stable``, the guards' figures) and ``met``: target -> bool.
    weights : dict
        The knobs found (and, for a PID, its gains).
    objective : str
        What was maximised among the feasible designs, and its value.
    message : str
    evaluations : int
        Candidates evaluated.
    targets : DesignTargets
    families : dict
        The delay and lag families checked (maximum and members).
    notes : list of str
        What the user should know (e.g. a UIE written as a plain LQG).
    gate : object or None
        The verdict of a ``final_gate`` (e.g. recovery) on this design.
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
    families: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    gate: object = None

    __repr__ = short_repr
    _repr_html_ = html_repr

    def _summary(self) -> dict:
        nominal = {k: v for k, v in self.achieved.get("nominal", {}).items()
                   if not isinstance(v, dict)}
        return {"kind": "design by targets", "success": str(self.success),
                "controller": f"{getattr(self.controller, 'kind', '?')}, dt {self.controller.dt:g} s",
                "loop": self.targets.loop if self.targets is not None else "?",
                "binding": str(self.binding),
                "nominal": ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                     for k, v in nominal.items()),
                "objective": self.objective}

    def spec_block(self) -> dict:
        """The controller spec's ``spec`` block: targets, achieved, weights, objective."""
        out = {"targets": self.targets.as_dict(), "achieved": self.achieved,
               "weights": self.weights, "objective": self.objective,
               "feasible": bool(self.success)}
        if self.families:
            out["robust_to_families"] = self.families
        if self.gate is not None:
            out[self.gate.name] = self.gate.figures
        return out


def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else (None if math.isnan(x) else x)


def _margins(ctrl, plant, targets):
    if targets.continuous:
        from ..analysis.margins import loop_margins

        return loop_margins(ctrl, plant=plant.model)
    from ..analysis.sampled import sampled_margins

    return sampled_margins(ctrl, plant.model, dt=targets.dt, delay=plant.delay)


def _margin_figures(m) -> dict:
    """The achieved figures of a loop's exact margins (a ``MarginsResult``)."""
    return {"phase_margin": _num(m.phase_margin), "gain_margin": _num(m.two_sided_gain_margin_db),
            "Ms": _num(m.Ms), "delay_margin": _num(m.delay_margin),
            "bandwidth": _num(m.bandwidth)}


def exact_achieved(verify, ctrl, *, with_continuous: bool = False) -> dict:
    """Figures of ``ctrl`` on every plant of ``verify`` (a search problem): exact margins
    on the named plants, grid figures on identification samples; guards from the poles."""
    t = verify.targets
    stack = ControllerStack.of([ctrl], t.dt)
    fig = evaluate(stack, verify.pset, step=t.step, t_end=60.0 / t.bandwidth,
                   sampled_figures=True).row(0)
    out = {}
    for j, p in enumerate(verify.plants):
        e = {"stable": bool(fig.stable[0, j]), "sampled_radius": _num(fig.radius[0, j]),
             "controller_pole": _num(fig.controller_pole[0]),
             "moved_pole": _num(fig.moved_pole[0, j]),
             "crossover": _num(fig.crossover[0, j]),
             "peak_u": _num(fig.peak_u[0, j]) if t.u_max is not None else None,
             "overshoot": _num(fig.overshoot[0, j]),
             "noise_gain": _num(fig.noise_gain[0, j]),
             "u_noise_rms": (_num(t.noise_std * fig.noise_gain[0, j])
                             if t.noise_std is not None else None)}
        if p.group != "identified":
            m = _margins(ctrl, p, t)
            e.update(stable=bool(m.stable), **_margin_figures(m),
                     crossover=_num(max(m.gain_crossover_frequencies, default=0.0)))
            if with_continuous and not t.continuous and p.delay == 0 \
                    and not p.model.delay:
                from ..analysis.margins import loop_margins

                c = loop_margins(ctrl, plant=p.model)
                e["continuous"] = {**_margin_figures(c), "stable": bool(c.stable)}
        else:
            e.update(phase_margin=_num(fig.phase_margin[0, j]),
                     gain_margin=_num(fig.gain_margin_db[0, j]), Ms=_num(fig.Ms[0, j]),
                     delay_margin=_num(fig.delay_margin[0, j]),
                     bandwidth=_num(fig.bandwidth[0, j]))
        out[p.name] = {k: v for k, v in e.items() if v is not None}
    # the roll-off at each plant's crossover: the exact one on the named plants
    crossover = np.array([[out[p.name].get("crossover", np.nan) for p in verify.plants]])
    for name, value in zip(out, roll_off(stack, crossover)[0]):
        if _num(value) is not None:
            out[name]["roll_off"] = _num(value)
    for name, e in out.items():
        e["met"] = _met(e, t, name == "nominal")
    return out


def _met(a: dict, t, nominal: bool) -> dict:
    """Each target and guard on one plant: met or not (bandwidth on the nominal only), its
    slack (:func:`_target_slacks`) at least ``-_TOL``."""
    slack = _target_slacks([a], t)
    out = {"stable": bool(a["stable"]), "sampled_stability": a.get("sampled_radius", 2.0) < 1.0,
           "phase_margin": slack.pop("phase_margin") >= -_TOL}
    if nominal:
        out["bandwidth"] = _bandwidth_slack(a, t) >= -_TOL
    out.update({k: v >= -_TOL for k, v in slack.items()})
    out["sample_rate"] = 1.0 - _guarded_pole(a, t) * t.dt / SAMPLE_RATE_LIMIT >= -_TOL
    out["crossover"] = 1.0 - a.get("crossover", 0.0) / (CROSSOVER_RATIO * t.bandwidth) >= -_TOL
    return {k: bool(v) for k, v in out.items()}


def _guarded_pole(a: dict, t) -> float:
    """The fastest pole the sample-rate guard counts: the controller's own, and with the
    continuous loop judged also the closed-loop poles the feedback moved."""
    fast = a.get("controller_pole", 0.0)
    return max(fast, a.get("moved_pole", 0.0)) if t.continuous else fast


class _Figure(NamedTuple):
    """How a user target is read from the plants' achieved figures and shown."""

    key: str  # the achieved figure it reads
    worst: Callable  # min or max: the worst plant's value
    missing: float  # the value of a plant without the figure
    label: str
    fmt: str
    unit: str
    infinite: str  # shown for an infinite value
    scale: float  # of the value and its limit, as shown


#: Each user target but the bandwidth, and how :func:`best_values` shows its worst value.
_FIGURES = {
    "phase_margin": _Figure("phase_margin", min, -math.inf, "PM", ".1f", " deg", "not reached",
                            1.0),
    "gain_margin": _Figure("gain_margin", min, 0.0, "GM", ".1f", " dB",
                           "without a phase crossover", 1.0),
    "max_sensitivity": _Figure("Ms", max, math.inf, "Ms", ".3g", "", "unbounded", 1.0),
    "delay_margin": _Figure("delay_margin", min, 0.0, "delay margin", ".3g", " ms",
                            "without a crossover", 1e3),
    "u_max": _Figure("peak_u", max, math.inf, "peak |u|", ".4g", "", "unbounded", 1.0),
    "u_noise_rms": _Figure("u_noise_rms", max, math.inf, "noise-to-u rms", ".4g", "",
                           "unbounded", 1.0),
    "overshoot": _Figure("overshoot", max, math.inf, "overshoot", ".3g", " %", "unbounded", 1.0),
    "roll_off": _Figure("roll_off", min, -math.inf, "roll-off", ".3g", " dB", "not reached", 1.0),
}


def _worst_figures(vals, t) -> dict:
    """The phase margin's and every active target's ``(worst value over vals, limit)``."""
    limits = {"phase_margin": t.phase_margin, **t.active()}
    return {k: (_FIGURES[k].worst(a.get(_FIGURES[k].key, _FIGURES[k].missing) for a in vals),
                 limit)
            for k, limit in limits.items()}


def _target_slacks(vals, t) -> dict:
    """The normalized slack (>= 0 met) of the phase margin and every active target, worst
    over the plants' achieved figures ``vals``."""
    out = {}
    for k, (v, limit) in _worst_figures(vals, t).items():
        if k == "overshoot":
            out[k] = float(overshoot_slack(v, limit))
        elif k == "roll_off":
            out[k] = float(roll_off_slack(v, limit))
        else:
            out[k] = v / limit - 1 if _FIGURES[k].worst is min else 1 - v / limit
    return out


def _bandwidth_slack(a: dict, t) -> float:
    bw = a.get("bandwidth")
    return (1.0 - abs(bw / t.bandwidth - 1.0) / t.bandwidth_tolerance
            if bw is not None and math.isfinite(bw) else -1.0)


def _exact_slacks(achieved: dict, t) -> dict:
    vals = list(achieved.values())
    s = {"sampled_stability": min(1.0 if a.get("sampled_radius", 2.0) < 1 else -1.0 for a in vals)}
    if t.continuous:
        s["stability"] = min(1.0 if a["stable"] else -1.0 for a in vals)
    fastest = max(_guarded_pole(a, t) for a in vals)
    s["sample_rate"] = 1.0 - fastest * t.dt / SAMPLE_RATE_LIMIT
    s["crossover"] = 1.0 - max(a.get("crossover", 0.0) for a in vals) / (
        CROSSOVER_RATIO * t.bandwidth)
    s["bandwidth"] = _bandwidth_slack(achieved["nominal"], t)
    return {**s, **_target_slacks(vals, t)}


def _uie_gate(model):
    def gate(ctrl, plants, targets) -> GateOutcome:
        if getattr(ctrl, "kind", "") != "uie_lqg":
            return GateOutcome(True, "uie_effect")
        d = uie_effect_db(ctrl, model, targets)
        return GateOutcome(abs(d) >= UIE_EFFECT_DB, "uie_effect", abs(d),
                           f"the UIE changes |S| at bandwidth/10 by {abs(d):.2f} dB "
                           f"(less than {UIE_EFFECT_DB:g} dB against K_d = 0)")
    return gate


def finish(prob, kind: str, verify, final_gates=(), families=None):
    """The best feasible design that the exact check and the final gates confirm, or the closest.

    Returns the TargetDesign and the indices (into ``verify.plants``) of the plants where
    the last candidate failed. Warnings of the full designs (a nearly uncontrollable
    model, ...) are collected once each into the result's ``notes``, which the caller
    shows when it writes the design.
    """
    import warnings

    from ..errors import AtbmwWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", AtbmwWarning)
        res, failing = _finish(prob, kind, verify, final_gates, families)
    seen = []
    for w in caught:
        if not issubclass(w.category, AtbmwWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        elif str(w.message) not in seen:
            seen.append(str(w.message))
    return (replace(res, notes=seen + list(res.notes)) if seen else res), failing


def _finish(prob, kind: str, verify, final_gates, families):
    best, t = prob.best, prob.targets
    gates = list(final_gates)
    named = {p.name: p for p in verify.plants if p.group != "identified"}
    uie_gate = _uie_gate(prob.model) if kind == "uie-lqg" else None
    failing, gate_best, lqg_fallback, gated = [], {}, None, None
    for objective, ctrl, knobs in sorted(best.feasible, key=lambda c: -c[0])[:_VERIFY]:
        ctrl, failure = _designed(prob, kind, ctrl, knobs)
        if failure is not None:
            continue
        achieved = exact_achieved(verify, ctrl)
        failing = [i for i, p in enumerate(verify.plants) if not all(achieved[p.name]["met"].values())]
        if failing:
            continue
        outs = [g(ctrl, named, t) for g in gates]
        bad = [o for o in outs if not o.met]
        for o in bad:
            if o.name not in gate_best or o.value > gate_best[o.name].value:
                gate_best[o.name] = o
        if bad:
            gated = gated or (ctrl, knobs, bad[0])
            continue
        if uie_gate is not None:
            o = uie_gate(ctrl, named, t)
            if not o.met:
                if lqg_fallback is None:
                    lqg_fallback = _lqg_version(prob, verify, ctrl, knobs, o, gates, named)
                continue
        return _success(prob, verify, kind, ctrl, knobs, objective, families, outs), []
    if lqg_fallback is not None:
        ctrl, knobs, o, outs = lqg_fallback
        return _written(prob, verify, "lqg", (ctrl, knobs), families, outs,
                        f"{o.text}: written as a plain LQG (kind: lqg) that meets every "
                        "target; the UIE-LQG objective is not reachable here"), []
    if gated is not None:
        return _gated(prob, verify, kind, gated, families), []
    return _closest(prob, verify, kind, failing, gate_best, families, (gates, named))


def _lqg_version(prob, verify, ctrl, knobs, outcome, gates, named):
    """The candidate without its UIE (designed as the plain LQG, with its checks), when it
    meets every target and gate as well."""
    lqg, failure = _designed(prob, "lqg", ctrl, knobs)
    if failure is not None:
        return None
    ach = exact_achieved(verify, lqg)
    if all(all(a["met"].values()) for a in ach.values()):
        outs = [g(lqg, named, verify.targets) for g in gates]
        if all(o.met for o in outs):
            return lqg, knobs, outcome, outs
    return None


def _gated(prob, verify, kind, gated, families):
    """Every target holds, but a final gate refuses every candidate: it binds."""
    ctrl, knobs, outcome = gated
    t = prob.targets
    return TargetDesign(
        controller=ctrl, success=False, binding=outcome.name,
        achieved=exact_achieved(verify, ctrl, with_continuous=True),
        weights=_weights(ctrl, knobs, kind),
        objective=f"largest {_OBJECTIVES[kind]} among the designs meeting every other target",
        message=f"no design meets every target ({t.loop} loop at dt = {t.dt:g} s): "
                f"{outcome.name} binds: {outcome.text}",
        evaluations=prob.best.evaluations, targets=t, families=dict(families or {}),
        gate=outcome.verdict)


def _overshoot_note(achieved: dict, t) -> list:
    """A one-line note when the linear step overshoots more than :data:`OVERSHOOT_NOTE` %
    and no overshoot target bounds it."""
    if t.overshoot is not None:
        return []
    plant, worst = max(((k, a.get("overshoot", 0.0)) for k, a in achieved.items()),
                       key=lambda kv: kv[1])
    if not worst > OVERSHOOT_NOTE:
        return []
    return [f"the linear sampled step r -> y overshoots by {worst:.3g} % on plant '{plant}' "
            "(no overshoot target): give --overshoot PCT to bound it"]


def _success(prob, verify, kind, ctrl, knobs, objective, families, outs=()):
    t = prob.targets
    achieved = exact_achieved(verify, ctrl, with_continuous=True)
    tight = _tightest(_exact_slacks(achieved, t))
    name = _OBJECTIVES[kind]
    return TargetDesign(notes=_overshoot_note(achieved, t),
        controller=ctrl, success=True, binding=tight, achieved=achieved,
        weights=_weights(ctrl, knobs, kind),
        objective=f"largest {name} among the designs meeting every target: {objective:.6g}",
        message=f"every target met on {len(verify.plants)} plant(s) ({t.loop} loop at dt = "
                f"{t.dt:g} s); largest {name} {objective:.4g}; tightest target: {tight}",
        evaluations=prob.best.evaluations, targets=t, families=dict(families or {}),
        gate=next((o.verdict for o in outs if o.verdict is not None), None))


def _closest(prob, verify, kind, failing, gate_best, families, gating):
    """The closest design, refused; or written when its exact figures meet every target and
    it passes the final gates (the grid screening judged it a near miss)."""
    best, t = prob.best, prob.targets
    if best.closest is None:
        raise DesignFailure("no candidate design could be computed for these targets",
                            field="bandwidth", hint="check the model and the bandwidth")
    _, ctrl, knobs, sl = best.closest
    notes = []
    ctrl, failure = _designed(prob, kind, ctrl, knobs)
    if kind == "uie-lqg" and abs(uie_effect_db(ctrl, prob.model, t)) < UIE_EFFECT_DB:
        ctrl = ctrl.without_uie()
        notes.append("the closest design's UIE changes |S| at bandwidth/10 by less than "
                     f"{UIE_EFFECT_DB:g} dB: it is a plain LQG (kind: lqg)")
        kind = "lqg"  # the LQG's own design and checks, without the UIE's
        lqg, failure = _designed(prob, kind, ctrl, knobs)
        ctrl = lqg if failure is None else ctrl
    designed = failure is None
    achieved = exact_achieved(verify, ctrl, with_continuous=True)
    if not failing:
        failing = [i for i, p in enumerate(verify.plants) if not all(achieved[p.name]["met"].values())]
    if designed and all(all(a["met"].values()) for a in achieved.values()):
        outs = [g(ctrl, gating[1], t) for g in gating[0]]
        if all(o.met for o in outs):
            return _written(prob, verify, kind, (ctrl, knobs), families, outs,
                            notes[0] + "; it meets every target" if notes else None), []
    sl = _exact_slacks(achieved, t)
    binding = min(sl, key=sl.get)
    unstable = "stability" if t.continuous else "sampled_stability"
    if sl[unstable] < 0:  # an unstable loop: its margins mean nothing, stability binds
        binding = unstable
    unmet = [k for a in achieved.values() for k, ok in a["met"].items() if not ok]
    if sl[binding] >= 0 and unmet:  # a plant's own verdict (an identified sample's grid)
        binding = unmet[0]
    elif sl[binding] >= 0 and not designed:  # every figure holds; its full design does not
        gate_best = {"design_checks": GateOutcome(
            False, "design_checks", text=f"the closest design fails the design's own checks: "
                                         f"{failure}")}
    if sl[binding] >= 0 and gate_best:
        binding = next(iter(gate_best))
        text = f"{binding} binds: {gate_best[binding].text}"
    else:
        text = f"{binding} binds{guard_detail(binding, achieved, t)}; best reached " \
            + best_values(achieved, t)
    return TargetDesign(
        controller=ctrl, success=False, binding=binding, achieved=achieved,
        weights=_weights(ctrl, knobs, kind), objective="closest design (max of the worst slack)",
        message=f"no design meets every target ({t.loop} loop at dt = {t.dt:g} s): {text}",
        evaluations=best.evaluations, targets=t, families=dict(families or {}),
        notes=notes), failing


def _designed(prob, kind, ctrl, knobs):
    """``(controller, None)`` for the full design of a candidate at ``dt`` (a UIE/LQG's: every
    check of (A.12)), or ``(the candidate at dt, the reason)`` when a check fails: it can then
    only be refused."""
    from ..synthesis.controller import design_uie_lqg
    from .target_search import uie_config

    dt = prob.targets.dt
    if kind == "pid":
        return replace(ctrl, dt=dt), None
    try:
        full = design_uie_lqg(prob.model, uie_config({**LQG_UIE_KNOBS, **knobs}),
                              uie=kind != "lqg")
    except (DesignError, DesignFailure) as exc:
        return replace(ctrl, dt=dt), str(exc)
    return replace(full, dt=dt), None


def _written(prob, verify, kind, design, families, outs, note=None):
    """A design written without being the search's best feasible one, with ``note`` on its
    notes and message: the plain LQG of a UIE that does nothing, or the closest design when
    its exact figures meet every target and it passes the final gates (the grid screening
    judged it a near miss)."""
    from .target_search import design_objective

    ctrl, knobs = design
    objective = (abs(float(ctrl.K_I)) if kind == "pid"
                 else design_objective(ctrl, kind == "lqg"))
    res = _success(prob, verify, kind, ctrl, knobs, objective, families, outs)
    if note is None:
        return res
    return replace(res, notes=res.notes + [note], message=res.message + "; " + note)


def _tightest(slacks: dict) -> str:
    """The user target with the least slack (the implicit guards only when they bind)."""
    user = {k: v for k, v in slacks.items() if k in USER_TARGETS}
    return min(user, key=user.get)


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


def guard_detail(binding: str, achieved: dict, t) -> str:
    """For an implicit guard: which pole or plant binds, and a concrete fix (``: ...``)."""
    limit = SAMPLE_RATE_LIMIT / t.dt
    if binding == "sample_rate":
        ctrl_pole = max(a.get("controller_pole", 0.0) for a in achieved.values())
        plant, moved = max(((k, a.get("moved_pole", 0.0) if t.continuous else 0.0)
                            for k, a in achieved.items()), key=lambda kv: kv[1])
        if ctrl_pole >= moved:
            what, fast = f"the controller's own pole at {ctrl_pole:.4g} rad/s", ctrl_pole
        else:
            what, fast = (f"a closed-loop pole at {moved:.4g} rad/s on plant '{plant}' (moved "
                          "by the feedback)"), moved
        return (f": {what} is faster than {SAMPLE_RATE_LIMIT:g}/dt = {limit:.4g} rad/s; use "
                f"--dt {_round_down(SAMPLE_RATE_LIMIT / fast)} or a lower --bandwidth")
    if binding == "sampled_stability":
        bad = {k: a.get("sampled_radius", 2.0) for k, a in achieved.items()
               if a.get("sampled_radius", 2.0) >= 1.0}
        plant = "nominal" if "nominal" in bad or not bad else max(bad, key=bad.get)
        r = bad.get(plant, 1.0)
        drop = "" if plant == "nominal" else f", or drop the robust-to plant '{plant}'"
        return (f": the sampled loop at dt = {t.dt:g} s is unstable on plant '{plant}' "
                f"(spectral radius {r:.4g}); use --dt {_round_down(t.dt / 2)} or a lower "
                f"--bandwidth{drop}")
    if binding == "crossover":
        plant, wc = max(((k, a.get("crossover", 0.0)) for k, a in achieved.items()),
                        key=lambda kv: kv[1])
        drop = "" if plant == "nominal" else f", or drop the robust-to plant '{plant}'"
        return (f": the loop on plant '{plant}' crosses over at {wc:.4g} rad/s, above "
                f"{CROSSOVER_RATIO:g}x the bandwidth; lower --bandwidth{drop}")
    worst = [k for k, a in achieved.items() if not a.get("met", {}).get(binding, True)]
    return f" (on {', '.join(worst[:3])})" if worst else ""


def _round_down(x: float) -> str:
    """``x`` rounded down to two significant digits, as an option value."""
    e = math.floor(math.log10(x))
    return f"{math.floor(x / 10 ** (e - 1)) * 10 ** (e - 1):.2g}"


def _value(x: float, fmt: str, unit: str = "", infinite: str = "not reached") -> str:
    """``x`` formatted; "not reached" for nan (no such point: a bandwidth never crossed, an
    unstable loop), ``infinite`` for an infinite value: a refusal's message never shows nan
    or inf."""
    if math.isnan(x):
        return "not reached"
    return f"{x:{fmt}}{unit}" if math.isfinite(x) else infinite


def best_values(achieved: dict, t) -> str:
    """The worst achieved value of each target over the plants, against the target."""
    nom = achieved["nominal"]
    parts = [f"bandwidth {_value(nom.get('bandwidth', math.nan), '.4g', ' rad/s')} (target {t.bandwidth:g})"]
    for k, (v, limit) in _worst_figures(list(achieved.values()), t).items():
        f = _FIGURES[k]
        both = " both ways" if k == "gain_margin" else ""
        parts.append(f"{f.label} {_value(v * f.scale, f.fmt, f.unit, f.infinite)}{both} "
                     f"({'min' if f.worst is min else 'max'} {limit * f.scale:g})")
    unstable = [k for k, a in achieved.items() if not a["stable"]]
    if unstable:
        parts.append(f"unstable on {len(unstable)} plant(s) ({', '.join(unstable[:3])})")
    return ", ".join(parts)
