"""The loop parts of an actuator's section: margins (Bode, Nyquist), robustness (A.16), steps.

The numbers come from `atbmw_tool.reports.analysis`; here they are tabulated and their
figures queued.
"""

from __future__ import annotations

import numpy as np

from .figures import Column, Curve, Panel, reduced
from .results import ControllerMetrics
from .sections import ReportContext, anchor
from .sections import actuator_title as _title
from .tables import NA, Heading, Paragraph, Table, fmt, fmt_at
from .time_figures import step_marks
from .visual import REFERENCE_COLOUR

__all__ = ["margins_section", "robustness_section", "noise_section", "step_section",
           "controller_metrics", "NOISE_SHARE"]

#: The share of the input range (``u_limits`` hi - lo) above which the rms of ``u`` that the
#: measurement noise causes is a note of the report.
NOISE_SHARE = 0.10


def controller_metrics(a, actuator) -> ControllerMetrics:
    """The numbers of one analysed loop, unformatted."""
    return ControllerMetrics(controller=a.ref.label, kind=a.ref.kind, plant=a.plant.label,
                             margins=a.margins, robustness=a.robustness, nyquist=a.nyquist,
                             step=a.step_metrics, max_pole_radius=a.sampled_radius,
                             actuator=actuator)


def _crossings(values, unit="rad/s") -> str:
    v = [x for x in np.asarray(values, dtype=float) if np.isfinite(x)]
    return ", ".join(fmt(x, ".3g") for x in v) + f" {unit}" if v else "none"


def margins_section(ctx: ReportContext, actuator, loops) -> list[ControllerMetrics]:
    """Margins table (every crossover listed) and a Bode (+ Nyquist) figure per loop."""
    ctx.blocks.append(Heading(f"{_title(actuator)}: loop margins", 3, anchor("actuator", actuator or "runs", "margins")))
    ctx.blocks.append(Paragraph(
        "The loop is the sampled one that runs, as atbmw check judges it (the controller at "
        "its dt, the plant by exact ZOH), broken at the plant input (L = -G_uy P), on the unit "
        "circle up to the Nyquist frequency. The gain margins are MATLAB allmargin's two sides: "
        "how far the loop gain may rise (upward) or fall (downward: the lower margin of an "
        "open-loop-unstable plant) before the loop is unstable, each at the phase crossover "
        "nearest 1 on its side; PM is the crossover nearest instability; the delay margin is the smallest extra loop delay that destabilizes the "
        "loop, at the crossover marked on the plot. Nyquist: N clockwise encirclements of -1, P "
        "open-loop right-half-plane poles, Z = N + P closed-loop ones (python-control's count "
        "and indentation), on the continuous loop."))
    rows = [controller_metrics(a, actuator) for a in loops]
    ctx.blocks.append(Table(
        headers=("controller", "plant", "GM upward", "GM downward", "PM", "delay margin",
                 "gain crossovers",
                 "phase crossovers", "Ms", "bandwidth [rad/s]", "Nyquist N, P, Z", "closed loop"),
        rows=tuple((r.controller, r.plant,
                    fmt_at(r.margins.upward_gain_margin_db,
                           r.margins.upward_gain_margin_frequency, ".2f", "dB"),
                    fmt_at(r.margins.downward_gain_margin_db,
                           r.margins.downward_gain_margin_frequency, ".2f", "dB"),
                    fmt_at(r.margins.phase_margin, r.margins.gain_crossover_frequency, ".2f", "deg"),
                    fmt_at(r.margins.delay_margin * 1e3, r.margins.delay_margin_frequency, ".4g",
                           "ms"),
                    _crossings(r.margins.gain_crossover_frequencies),
                    _crossings(r.margins.phase_crossover_frequencies), fmt(r.margins.Ms),
                    fmt(r.margins.bandwidth),
                    NA if r.nyquist is None else
                    f"{r.nyquist.encirclements}, {r.nyquist.open_loop_rhp_poles}, "
                    f"{r.nyquist.closed_loop_rhp_poles}",
                    "stable" if r.margins.stable else "UNSTABLE") for r in rows),
        caption="Margins at the plant input, every crossover, and the Nyquist count.",
        numeric_columns=frozenset({2, 3, 4, 5, 8, 9})))
    for a in loops:
        name = ctx.names.take("loop", actuator or "", a.ref.label, a.plant.label)
        ny = "" if a.nyquist is None else " and its Nyquist plot (the plant is open-loop unstable)"
        ctx.figure("loop", name, "loop_figures.loop_figure",
                   f"Bode plot of {a.ref.label} on {a.plant.label}, loop broken at the plant input, "
                   f"every gain and phase crossover marked and the delay margin's crossover "
                   f"ringed{ny}.",
                   margins=a.margins, nyquist=a.nyquist, title=f"{a.ref.label} on {a.plant.label}",
                   colour=ctx.colour(a.ref), key=a.ref.key)
    return rows


def _where(rob) -> str:
    if rob.binding == "dc":
        return "w -> 0 (closed form)"
    if rob.binding == "high_frequency":
        return "w -> inf (closed form)"
    edge = " (grid edge: limit not confirmed)" if rob.binding == "grid_edge" else ""
    return fmt(rob.worst_frequency, ".4g") + " rad/s" + edge


def robustness_section(ctx: ReportContext, actuator, loops) -> None:
    """The small-gain test (A.16): infimum, where it binds, the near-touch; one figure per plant."""
    obs = [a for a in loops if a.robustness is not None]
    if not obs:
        return
    ctx.blocks.append(Heading(f"{_title(actuator)}: small gain (A.16)", 3,
                              anchor("actuator", actuator or "runs", "robustness")))
    ctx.blocks.append(Paragraph(
        "(A.16): |M(jw)| < |1 + 1/(H P_n)| with M = P/P_n - 1 and H = -G_uy. The margin is the "
        "infimum of the gap over w in [0, inf): the w -> 0 limit in closed form where it binds, "
        "else the refined interior minimum; the near-touch is the lowest interior minimum."))
    ctx.blocks.append(Table(
        headers=("controller", "plant", "margin (infimum)", "binds at", "w -> 0 limit",
                 "near-touch", "(A.16)"),
        rows=tuple((a.ref.label, a.plant.label, fmt(a.robustness.margin, ".4g"), _where(a.robustness),
                    fmt(a.robustness.dc_limit, ".4g"),
                    fmt_at(a.robustness.interior_margin, a.robustness.interior_frequency, ".4g"),
                    ("holds" if a.robustness.small_gain_holds else "VIOLATED")
                    + ("" if a.robustness.m_stable else "; M(s) unstable, indicative"))
                   for a in obs),
        caption="The small-gain margin of (A.16) and where it binds.",
        numeric_columns=frozenset({2, 4})))
    by_plant: dict = {}
    for a in obs:
        by_plant.setdefault(a.plant.sha256, []).append(a)
    for group in by_plant.values():
        for k in range(0, len(group), 3):
            part = group[k:k + 3]
            plant = part[0].plant.label
            name = ctx.names.take("small_gain", actuator or "", plant)
            ctx.figure("small_gain", name, "loop_figures.small_gain_figure",
                       f"Small-gain test (A.16) on {plant}: |M(jw)| against each controller's "
                       "bound (top) and the gap (bottom), the infimum starred where it binds "
                       "(the left edge stands for w -> 0), the near-touch circled.",
                       entries=[{"label": a.ref.label, "key": a.ref.key, "colour": ctx.colour(a.ref),
                                 "robustness": a.robustness} for a in part],
                       title=f"Small-gain test (A.16), actuator {actuator or '-'} on {plant}")


def _noise_std(a) -> tuple:
    """``(std, where from)``: the std the controller was designed for, else the largest a run
    of it on this plant (else on any plant) was simulated with; ``(None, "")`` when unknown."""
    designed = a.ref.given.noise_std if a.ref.given is not None else None
    if designed is not None:
        return designed, "the controller spec"
    runs = a.ref.runs
    for chosen in ([r for r in runs if r.plant_sha == a.plant.sha256], runs):
        stds = [r.meta.get("options", {}).get("noise_std") for r in chosen
                if isinstance(r.meta.get("options"), dict)]
        stds = [float(x) for x in stds if isinstance(x, (int, float)) and x > 0]
        if stds:
            return max(stds), "a run"
    return None, ""


def noise_section(ctx: ReportContext, actuator, loops) -> None:
    """The rms of u that white measurement noise causes on each sampled loop, for the noise std
    the controller was designed for (else a run's), else per unit of noise; a note when it
    exceeds `NOISE_SHARE` of the controller's input range."""
    if not loops:
        return
    rows = []
    for a in loops:
        u, y = a.plant.model.input.unit, a.plant.model.output.unit
        std, source = _noise_std(a)
        limits = getattr(a.ref.given.obj, "u_limits", None) if a.ref.given is not None else None
        span = float(limits[1] - limits[0]) if limits is not None else float("nan")
        rms = std * a.noise_gain if std is not None else float("nan")
        share = rms / span if np.isfinite(span) and span > 0 else float("nan")
        rows.append((a.ref.label, a.plant.label,
                     NA if std is None else f"{fmt(std, '.4g')} {y} ({source})",
                     NA if std is None else f"{fmt(rms, '.4g')} {u}",
                     f"{fmt(a.noise_gain, '.4g')} {u} per {y}",
                     NA if limits is None else f"[{limits[0]:g}, {limits[1]:g}] {u}",
                     NA if not np.isfinite(share) else f"{fmt(100 * share, '.3g')} %"))
        if np.isfinite(share) and share > NOISE_SHARE:
            ctx.notes.append(
                f"{a.ref.label} on {a.plant.label}: measurement noise of std {std:g} {y} "
                f"({source}) drives u at {rms:.4g} {u} rms, {100 * share:.3g} % of its input "
                f"range [{limits[0]:g}, {limits[1]:g}] {u} (more than {100 * NOISE_SHARE:g} %).")
    ctx.blocks.append(Heading(f"{_title(actuator)}: measurement noise", 3,
                              anchor("actuator", actuator or "runs", "noise")))
    ctx.blocks.append(Paragraph(
        "The rms of u that white measurement noise (one independent sample per dt, read by the "
        "controller with y) causes on the sampled loop: the exact H2 norm of n -> u, as atbmw "
        "check prints it, times the noise std the controller was designed for (its spec's "
        "targets), else the one its runs were simulated with; without either, per unit of "
        f"noise std. Above {100 * NOISE_SHARE:g} % of the input range it is noted."))
    ctx.blocks.append(Table(
        headers=("controller", "plant", "noise std", "u noise rms", "u rms per unit noise",
                 "input range", "share of the range"),
        rows=tuple(rows), caption="The rms of u caused by measurement noise (sampled loop).",
        numeric_columns=frozenset({3, 4, 6})))


def step_section(ctx: ReportContext, actuator, runs, loops) -> list:
    """stepinfo of every step in the runs; without any, of the sampled loop's step response."""
    from ..simulation.step_metrics import find_steps, stepinfo

    stepped = [r for r in runs if find_steps(r.r).size]
    items = []  # (ref, plant label, t, y, r, StepMetrics, source)
    for r in stepped:
        for m in stepinfo(r.t, r.y, r.r, source=str(r.path)):
            items.append((ctx.ref(r), ctx.plant(r), r.t, r.y, r.r, m, "run"))
    units = {r.units.get("y") for r in stepped}
    if not stepped:
        items = [(a.ref, a.plant.label, a.step.t, a.step.y, a.step.r, a.step_metrics,
                  "sampled loop") for a in loops if a.step_metrics is not None]
        units = {a.plant.model.output.unit for a in loops if a.step_metrics is not None}
    if not items:
        return []
    ctx.blocks.append(Heading(f"{_title(actuator)}: step response", 3, anchor("actuator", actuator or "runs", "steps")))
    what = ("every step of the runs' references" if stepped else
            "a unit step of the reference on the sampled loop (the controller at its dt on the "
            "ZOH plant, as simulate runs it)")
    ctx.blocks.append(Paragraph(
        f"MATLAB stepinfo characteristics of {what}: rise time 10-90 %, settling time to 2 %, "
        "overshoot and undershoot in % of the step, peak and peak time (times from the step)."))
    ctx.blocks.append(Table(
        headers=("controller", "plant", "source", "step at [s]", "rise time [s]",
                 "settling time [s]", "overshoot [%]", "undershoot [%]", "peak", "steady-state error"),
        rows=tuple((ref.label, plant, src, fmt(m.step_time, ".4g"), fmt(m.rise_time, ".4g"),
                    fmt(m.settling_time, ".4g"), fmt(m.overshoot, ".4g"), fmt(m.undershoot, ".4g"),
                    fmt(m.peak, ".5g"), fmt(m.steady_state_error, ".3g"))
                   for ref, plant, _, _, _, m, src in items),
        caption="Step characteristics (atbmw stepinfo).", numeric_columns=frozenset(range(3, 10))))
    _step_figure(ctx, actuator, items, ", ".join(sorted(u for u in units if u)) or NA)
    return [(f"{ref.label} \u00b7 {plant}", m) for ref, plant, *_, m, _ in items]


def _step_figure(ctx, actuator, items, unit: str) -> None:
    """Every step on one time axis, from its own step time (``t - t_step``), one y unit."""
    panels = []
    span = max(t[-1] - m.step_time for _, _, t, _, _, m, _ in items[:16])
    for ref, plant, t, y, r, m, _ in items[:16]:
        final, band = m.steady_state_value, 0.02 * abs(m.steady_state_value - m.r_before)
        seg = (t >= m.step_time - 0.05 * span) & (t <= m.step_time + span)
        ts = t[seg] - m.step_time
        title = (f"{ref.label} on {plant}\nrise {fmt(m.rise_time, '.3g')} s, settling "
                 f"{fmt(m.settling_time, '.3g')} s, overshoot {fmt(m.overshoot, '.3g')} %")
        p = Panel(title, (reduced(Curve("r", ts, r[seg], {"color": REFERENCE_COLOUR, "lw": 0.9},
                                        "reference", "ref")),
                          reduced(Curve(plant, ts, y[seg], {"color": ctx.colour(ref),
                                                            "ls": ctx.vl.line_style(plant)},
                                        ref.key))),
                  ctx.colour(ref), hlines=((final - band, "settling band"), (final + band, "settling band")),
                  marks=tuple((x - m.step_time, v, what, mk) for x, v, what, mk in step_marks(t, y, m)))
        panels.append(p)
    cols = 2 if len(panels) > 1 else 1
    rows = [panels[i:i + cols] + [None] * (cols - len(panels[i:i + cols]))
            for i in range(0, len(panels), cols)]
    name = ctx.names.take("step", actuator or "")
    ctx.figure("step", name, "time_figures.panels_figure",
               f"Step responses, actuator {actuator or '-'}: rise (10 % and 90 % triangles), "
               "settling into the 2 % band (square) and the peak (circle) marked.",
               rows=rows, columns=[Column(f"y [{unit}]", shared=False)] * cols,
               x_label="time from the step t - t_step [s]", sharex=True,
               title=f"Step responses, actuator {actuator or '-'}",
               legend=[("r(t), the step", {"color": REFERENCE_COLOUR, "lw": 0.9}),
                       ("10 % / 90 % (rise)", {"color": "0.3", "ls": "none", "marker": "^"}),
                       ("settled to 2 %", {"color": "0.3", "ls": "none", "marker": "s", "mfc": "white"}),
                       ("peak", {"color": "0.3", "ls": "none", "marker": "o", "mfc": "white"})])
