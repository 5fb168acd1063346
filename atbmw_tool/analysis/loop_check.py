"""``atbmw check``: practical robustness gates beside the small-gain condition (A.16).

A loop that is merely stable on the actual plant can still be useless: 17 deg of phase
margin or Ms = 4.6 ring and amplify noise, and a delay margin of a few samples breaks on
the target. The gates, checked first, on the loop broken at the plant input:

* phase margin ``>= 30 deg`` (the smallest ``|PM|`` over the gain crossovers);
* gain margin ``>= 6 dB`` **in both directions**: the loop gain may rise by 6 dB and
  fall by 6 dB without instability. Open-loop unstable plants (the paper's) give
  conditionally stable loops, whose *lower* gain margin (the largest phase-crossover
  ratio below 1) is a distance below 0 dB; a missing crossover on one side is an
  infinite margin on that side;
* sensitivity peak ``Ms <= 2``;
* delay margin ``>= 2 dt`` (``dt`` the controller's sample time).

The gates are judged on **the sampled loop** -- the exact ZOH plant at the controller's
``dt`` under the discrete controller that ``simulate`` and ``export`` run
(:func:`~atbmw_tool.analysis.sampled.sampled_margins`); ``continuous=True`` judges the
continuous loop instead. Both are computed and printed side by side, labelled; for a plant
with an input ``delay`` only the sampled loop is (the continuous margins cannot represent it).

Beside the gates, two figures of the linear sampled loop are always computed, and gated on
request: the overshoot of its step ``r -> y``
(:func:`~atbmw_tool.analysis.step_response.sampled_overshoot`; the saturated steps of the
recovery check are another figure) and the rms of ``u`` that white measurement noise causes
(:func:`~atbmw_tool.analysis.step_response.noise_to_u_gain`, per unit of noise std, times the
noise std when one is known).

Each threshold can be overridden. The small-gain test (A.16) is a certificate only where
``M(s) = P/P_n - 1`` is stable (judged on its minimal realization): a violation there fails
the check, elsewhere it is reported and warned about only. PID specs have no nominal
observer model; for them the gates and the pole check decide.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import DesignError
from .margins import MarginsResult, loop_margins
from .robustness import RobustnessResult, check_robustness
from ..models import html_repr, short_repr

__all__ = ["CheckGates", "GateResult", "LoopCheck", "check_loop"]


@dataclass(frozen=True)
class CheckGates:
    """Thresholds of the practical gates.

    Parameters
    ----------
    min_phase_margin : float
        Degrees (default 30).
    min_gain_margin : float
        dB, required both upwards and downwards (default 6).
    max_sensitivity : float
        Largest admissible Ms (default 2).
    min_delay_margin : float or None
        Seconds; None means twice the controller's sample time.
    continuous : bool
        Judge the continuous loop instead of the sampled one.
    u_noise_rms : float or None
        Largest rms of ``u`` (input units) that the measurement noise may cause; needs a noise
        std (:func:`check_loop`'s ``noise_std``). None: not gated.
    overshoot : float or None
        Largest overshoot (%) of the linear sampled loop's step ``r -> y``. None: not gated.

    Examples
    --------
    >>> CheckGates().min_phase_margin
    30.0
    """

    min_phase_margin: float = 30.0
    min_gain_margin: float = 6.0
    max_sensitivity: float = 2.0
    min_delay_margin: float | None = None
    continuous: bool = False
    u_noise_rms: float | None = None
    overshoot: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "continuous", bool(self.continuous))
        for name in ("min_phase_margin", "min_gain_margin", "max_sensitivity", "min_delay_margin",
                     "u_noise_rms", "overshoot"):
            v = getattr(self, name)
            if v is None and name in ("min_delay_margin", "u_noise_rms", "overshoot"):
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise DesignError(f"must be a finite number >= 0, got {v!r}",
                                  field="--" + name.replace("_", "-"))
            object.__setattr__(self, name, float(v))


@dataclass(frozen=True)
class GateResult:
    """One gate: its name, the measured value, the requirement and whether it passed.

    ``other`` is the same figure on the loop that is not gated (continuous when the
    sampled loop is judged, and the reverse), printed beside it with its label; ``note``
    says what the value is of (printed after it, not repeated where it fails).
    """

    name: str
    value: str
    requirement: str
    passed: bool
    other: str = ""
    note: str = ""

    @property
    def line(self) -> str:
        extra = f" [{self.other}]" if self.other else ""
        note = f" ({self.note})" if self.note else ""
        return (f"{self.name}: {self.value}{note}{extra} (gate {self.requirement}): "
                f"{'ok' if self.passed else 'FAILS'}")


@dataclass(frozen=True, eq=False)
class LoopCheck:
    """The outcome of :func:`check_loop`.

    Attributes
    ----------
    stable : bool
        Closed loop stable on the actual plant (the gated loop).
    gates : list of GateResult
    margins : MarginsResult
        The gated loop's margins (the sampled loop unless ``continuous`` was asked).
    robustness : RobustnessResult or None
        None for controllers without a nominal observer model (PID).
    dt : float
        The controller's sample time (s).
    warnings : list of str
        Soft findings (an (A.16) violation where M(s) is unstable).
    other : MarginsResult or None
        The loop that is not gated (continuous, or sampled with ``continuous``).
    overshoot : float
        Overshoot (%) of the linear sampled loop's step ``r -> y``; nan when it is unstable.
    noise_gain : float
        rms of ``u`` per unit std of white measurement noise on the sampled loop (input unit
        per output unit); inf when it is unstable.
    noise_std : float or None
        The measurement noise std the rms is given for (output units), None when unknown.
    noise_source : str or None
        Where it comes from: ``"--noise-std"`` or ``"recorded in the spec"``.
    units : tuple of str
        ``(input unit, output unit)`` of the plant.
    figures : list of str
        The lines of the figures that are not gated (overshoot, noise).
    not_computed : str or None
        The line naming what a discrete plant leaves out (the continuous loop's margins and,
        with a nominal model, the small-gain test (A.16)); None for a continuous plant.
    """

    stable: bool
    gates: list
    margins: MarginsResult
    robustness: RobustnessResult | None
    dt: float
    warnings: list = field(default_factory=list)
    other: MarginsResult | None = None
    overshoot: float = math.nan
    noise_gain: float = math.nan
    noise_std: float | None = None
    noise_source: str | None = None
    units: tuple = ("", "")
    figures: list = field(default_factory=list)
    not_computed: str | None = None

    @property
    def u_noise_rms(self) -> float | None:
        """rms of ``u`` (input units) caused by the noise std; None when no std is known."""
        return None if self.noise_std is None else self.noise_std * self.noise_gain

    @property
    def sampled(self) -> MarginsResult | None:
        """The sampled loop's margins."""
        return self.margins if self.margins.domain == "sampled" else self.other

    @property
    def continuous(self) -> MarginsResult | None:
        """The continuous loop's margins."""
        return self.margins if self.margins.domain != "sampled" else self.other

    __repr__ = short_repr
    _repr_html_ = html_repr

    def _summary(self) -> dict:
        m = self.margins
        return {"kind": "check", "result": "passes" if self.success else f"fails: {', '.join(self.failed)}",
                "stable": str(self.stable), "phase margin": f"{m.phase_margin:.4g} deg",
                "gain margin": m.gain_margin_summary, "Ms": f"{m.Ms:.4g}", "dt": f"{self.dt:g} s",
                "judged on": self.judged}

    @property
    def failed(self) -> list:
        """Names of what failed: "closed-loop stability", a gate, or "small gain (A.16)"."""
        out = [] if self.stable else [("sampled " if self.margins.domain == "sampled" else "")
                                      + "closed-loop stability"]
        out += [f"{g.name} {g.value} (gate {g.requirement})" if self.stable else g.name
                for g in self.gates if not g.passed]
        r = self.robustness
        if r is not None and r.m_stable and not r.small_gain_holds:
            out.append("small gain (A.16)")
        return out

    @property
    def success(self) -> bool:
        return not self.failed

    @property
    def lines(self) -> list:
        out = []
        for m in (self.margins, self.other):
            if m is not None:
                out.append(f"{_label(m)}: closed loop {'stable' if m.stable else 'UNSTABLE'} "
                           f"on the plant ({m.pole_summary})")
        if self.other is not None:
            out.append(f"gates judged on the {_label(self.margins)}; the {_label(self.other)} "
                       "in brackets")
        out += [g.line for g in self.gates]
        out += self.figures
        if self.not_computed is not None:
            out.append(self.not_computed)
        r = self.robustness
        if r is not None:
            out.append(f"small gain (A.16): {'holds' if r.small_gain_holds else 'VIOLATED'}, margin "
                       f"{r.margin:.4g} at {r.worst_frequency:.4g} rad/s; M(s) "
                       + ("stable (a valid certificate)" if r.m_stable
                          else "unstable (indicative only)"))
        elif "(A.16)" not in (self.not_computed or ""):  # else said on the line above
            out.append("small gain (A.16): not applicable (no nominal observer model)")
        return out

    @property
    def message(self) -> str:
        return "\n".join(self.lines)

    @property
    def judged(self) -> str:
        """Which loop the gates judged: ``sampled loop (dt = ... s)`` or ``continuous loop``."""
        return _label(self.margins)


def _fmt(x: float, unit: str = "", scale: float = 1.0) -> str:
    return f"{x * scale:.4g}{unit}" if math.isfinite(x) else "none"


def _label(m: MarginsResult) -> str:
    if m.domain == "sampled":
        return f"sampled loop (dt = {m.dt:g} s)"
    return "continuous loop"


def _values(m: MarginsResult) -> dict:
    pm = _fmt(m.phase_margin, " deg") + (
        f" at {m.gain_crossover_frequency:.4g} rad/s" if m.gain_crossover_frequencies.size else "")
    return {"phase margin": pm, "gain margin": m.gain_margin_summary,
            "sensitivity peak Ms": _fmt(m.Ms), "delay margin": _fmt(m.delay_margin, " ms", 1e3)}


def _gates(m: MarginsResult, dt: float, gates: CheckGates, other: MarginsResult | None = None
           ) -> list:
    pm_ok = (not m.gain_crossover_frequencies.size) or abs(m.phase_margin) >= gates.min_phase_margin
    up, down = m.upward_gain_margin_db, m.downward_gain_margin_db
    gm = gates.min_gain_margin
    dm_min = gates.min_delay_margin if gates.min_delay_margin is not None else 2.0 * dt
    dm_req = (f">= {dm_min * 1e3:.4g} ms" + (f" = 2 dt" if gates.min_delay_margin is None else ""))
    v = _values(m)
    o = {k: f"{'continuous' if other.domain != 'sampled' else 'sampled'} {x}"
         for k, x in _values(other).items()} if other is not None else {}
    checks = (("phase margin", f">= {gates.min_phase_margin:g} deg", pm_ok),
              ("gain margin", f">= {gm:g} dB upward and downward", up >= gm and down >= gm),
              ("sensitivity peak Ms", f"<= {gates.max_sensitivity:g}", m.Ms <= gates.max_sensitivity),
              ("delay margin", dm_req, m.delay_margin >= dm_min))
    return [GateResult(name, v[name], req, bool(m.stable and ok), o.get(name, ""))
            for name, req, ok in checks]


OVERSHOOT_LOOP = "linear sampled loop, r -> y"


def _units(plant) -> tuple:
    """``(input unit, output unit)`` of the plant, each a placeholder when it records none."""
    u = getattr(getattr(plant, "input", None), "unit", "") or "input unit"
    y = getattr(getattr(plant, "output", None), "unit", "") or "output unit"
    return u, y


def _overshoot_value(overshoot: float) -> tuple:
    """``(value, note)`` of the overshoot as printed (below 1e-6 % it is 0)."""
    if not math.isfinite(overshoot):
        return "undefined", "the linear sampled loop is unstable"
    return f"{round(overshoot, 6):.4g} %", OVERSHOOT_LOOP


def _noise_value(gain: float, noise_std: float | None, source: str | None, units) -> tuple:
    """``(value, note)`` of the noise-to-u figure: the rms for the noise std, else per unit."""
    u, y = units
    if not math.isfinite(gain):
        return "inf", "the sampled loop is unstable"
    per = f"{gain:.4g} {u} per {y}"
    if noise_std is None:
        return per, "of noise std, sampled loop n -> u; give --noise-std for the rms"
    return (f"{noise_std * gain:.4g} {u}",
            f"noise std {noise_std:g} {y}, {source}; {per}, sampled loop n -> u")


def _figures(controller, plant, dt: float, gates: CheckGates, noise: tuple):
    """The overshoot and noise-to-u figures of the sampled loop: ``(overshoot, gain, gate
    results, lines of the figures not gated)``; ``noise`` is ``(std or None, source)``."""
    from .step_response import sampled_loop_figures

    noise_std, source = noise
    if gates.u_noise_rms is not None and noise_std is None:
        raise DesignError("the noise gate needs the measurement noise std: none given and none "
                          "recorded in the spec", field="--u-noise-rms", hint="give --noise-std")
    gain, overshoot = sampled_loop_figures(controller, plant, dt=dt)
    units = _units(plant)
    rms = math.nan if noise_std is None else noise_std * gain
    figures = (("overshoot", _overshoot_value(overshoot), gates.overshoot, "%", overshoot),
               ("u noise rms" if noise_std is not None else "u noise rms per unit noise",
                _noise_value(gain, noise_std, source, units), gates.u_noise_rms, units[0], rms))
    results, lines = [], []
    for name, (value, note), limit, unit, x in figures:
        if limit is None:
            lines.append(f"{name}: {value} ({note})")
        else:
            results.append(GateResult(name, value, f"<= {limit:g} {unit}",
                                      bool(math.isfinite(x) and x <= limit), note=note))
    return overshoot, gain, results, lines


def check_loop(controller, plant, *, gates: CheckGates | None = None,
               noise_std: float | None = None, noise_source: str = "--noise-std") -> LoopCheck:
    """Closed-loop stability, the practical gates and (A.16) of ``controller`` on ``plant``.

    Parameters
    ----------
    controller : UieLqgController or PidController
        Its ``dt`` attribute (default 0.001 s) sets the delay-margin gate.
    plant : StateSpaceModel
        The actual plant: SISO, the controller's units; continuous time, or discrete at the
        controller's ``dt`` (then the sampled loop only: the continuous margins and (A.16)
        are not computed, and ``not_computed`` says so).
    gates : CheckGates, optional
        Thresholds (and which loop is judged); the defaults of :class:`CheckGates` when
        omitted: the sampled loop at the controller's ``dt``.
    noise_std : float, optional
        Std of the white measurement noise per sample (output units): the noise-to-u figure
        is then the rms of ``u`` it causes; without it, the rms per unit of noise std.
    noise_source : str
        Where the noise std comes from, as printed: ``"--noise-std"`` or
        ``"recorded in the spec"``.

    Returns
    -------
    LoopCheck

    Examples
    --------
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> plant = StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])
    >>> res = check_loop(PidController(K_P=1.0, K_I=1.0, K_D=0.0, N=0.0, form="pi"), plant)
    >>> res.success, res.failed
    (True, [])
    >>> res.figures[0]
    'overshoot: 0 % (linear sampled loop, r -> y)'
    """
    gates = gates or CheckGates()
    if noise_std is not None and not (math.isfinite(noise_std) and noise_std >= 0):
        raise DesignError(f"must be a finite number >= 0, got {noise_std!r}", field="--noise-std")
    dt = float(controller.dt)
    nominal = getattr(controller, "nominal_model", None)
    # A plant with an input delay is exact on the sampled loop only: no small-gain test and
    # no continuous margins (loop_margins refuses it if the continuous loop is gated).
    delayed = bool(plant.delay)
    # A discrete plant has the sampled loop only: no continuous margins, no small-gain test.
    skipped = _discrete_skips(plant, nominal, gates)
    rob = check_robustness(controller, plant) if nominal is not None and not delayed \
        and skipped is None else None
    from .sampled import sampled_margins

    samp = sampled_margins(controller, plant, dt=dt)
    cont = None if (delayed or skipped is not None) and not gates.continuous \
        else loop_margins(controller, plant=plant)
    m, other = (cont, samp) if gates.continuous else (samp, cont)
    warn = []
    if delayed and nominal is not None:
        warn.append(f"small-gain condition (A.16) not tested: the plant's input delay of "
                    f"{plant.delay:g} s is exact on the sampled loop only, which is judged")
    if rob is not None and not rob.small_gain_holds and not rob.m_stable:
        warn.append(f"small-gain condition (A.16) violated (margin {rob.margin:.4g} at "
                    f"{rob.worst_frequency:.4g} rad/s) but M(s) is unstable, so it is no "
                    "certificate either way; the closed-loop poles decide")
    noise = (None if noise_std is None else float(noise_std), noise_source)
    overshoot, gain, extra, figures = _figures(controller, plant, dt, gates, noise)
    return LoopCheck(stable=bool(m.stable), gates=_gates(m, dt, gates, other) + extra, margins=m,
                     robustness=rob, dt=dt, warnings=warn, other=other, overshoot=overshoot,
                     noise_gain=gain, noise_std=noise[0],
                     noise_source=None if noise_std is None else noise_source,
                     units=_units(plant), figures=figures, not_computed=skipped)


def _discrete_skips(plant, nominal, gates: CheckGates) -> str | None:
    """The line naming what the check leaves out on a discrete plant (None: a continuous
    one); ``--continuous`` on a discrete plant is refused in one line."""
    dt = getattr(plant, "dt", None)
    if dt is None:
        return None
    if gates.continuous:
        raise DesignError(f"the continuous loop needs a continuous-time plant; this one is "
                          f"discrete (dt = {dt:g} s)", field="--continuous",
                          hint="drop --continuous (the sampled loop is judged), or give the "
                               "continuous plant")
    what = ("the continuous loop's margins and the small-gain test (A.16): each needs"
            if nominal is not None else "the continuous loop's margins: needs")
    return f"not computed: {what} a continuous-time plant (this one is discrete, dt = {dt:g} s)"
