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

__all__ = ["CheckGates", "GateResult", "LoopCheck", "check_loop", "two_sided_gain_margins"]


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

    Examples
    --------
    >>> CheckGates().min_phase_margin
    30.0
    """

    min_phase_margin: float = 30.0
    min_gain_margin: float = 6.0
    max_sensitivity: float = 2.0
    min_delay_margin: float | None = None

    def __post_init__(self):
        for name in ("min_phase_margin", "min_gain_margin", "max_sensitivity", "min_delay_margin"):
            v = getattr(self, name)
            if v is None and name == "min_delay_margin":
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise DesignError(f"must be a finite number >= 0, got {v!r}",
                                  field="--" + name.replace("_", "-"))
            object.__setattr__(self, name, float(v))


@dataclass(frozen=True)
class GateResult:
    """One gate: its name, the measured value, the requirement and whether it passed."""

    name: str
    value: str
    requirement: str
    passed: bool

    @property
    def line(self) -> str:
        return f"{self.name}: {self.value} (gate {self.requirement}): {'ok' if self.passed else 'FAILS'}"


@dataclass(frozen=True, eq=False)
class LoopCheck:
    """The outcome of :func:`check_loop`.

    Attributes
    ----------
    stable : bool
        Closed loop stable on the actual plant.
    gates : list of GateResult
    margins : MarginsResult
    robustness : RobustnessResult or None
        None for controllers without a nominal observer model (PID).
    dt : float
        The controller's sample time (s).
    warnings : list of str
        Soft findings (an (A.16) violation where M(s) is unstable).
    """

    stable: bool
    gates: list
    margins: MarginsResult
    robustness: RobustnessResult | None
    dt: float
    warnings: list = field(default_factory=list)

    __repr__ = short_repr
    _repr_html_ = html_repr

    def _summary(self) -> dict:
        m = self.margins
        return {"kind": "check", "result": "passes" if self.success else f"fails: {', '.join(self.failed)}",
                "stable": str(self.stable), "phase margin": f"{m.phase_margin:.4g} deg",
                "gain margin": f"{m.gain_margin_db:.4g} dB", "Ms": f"{m.Ms:.4g}", "dt": f"{self.dt:g} s"}

    @property
    def failed(self) -> list:
        """Names of what failed: "closed-loop stability", a gate, or "small gain (A.16)"."""
        out = [] if self.stable else ["closed-loop stability"]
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
        most = float(self.margins.closed_loop_poles.real.max())
        out = [f"closed loop {'stable' if self.stable else 'UNSTABLE'} on the plant "
               f"(max Re pole {most:.4g})"]
        out += [g.line for g in self.gates]
        r = self.robustness
        if r is None:
            out.append("small gain (A.16): not applicable (no nominal observer model)")
        else:
            out.append(f"small gain (A.16): {'holds' if r.small_gain_holds else 'VIOLATED'}, margin "
                       f"{r.margin:.4g} at {r.worst_frequency:.4g} rad/s; M(s) "
                       + ("stable (a valid certificate)" if r.m_stable
                          else "unstable (indicative only)"))
        return out

    @property
    def message(self) -> str:
        return "\n".join(self.lines)


def two_sided_gain_margins(margins: MarginsResult) -> tuple[float, float]:
    """``(upper, lower)`` gain margins in dB: how far the loop gain may rise and fall.

    ``upper`` is the smallest phase-crossover ratio above 1 (``inf`` if none), ``lower`` the
    largest below 1 (``-inf`` if none), both as ``20 log10``. For a stable closed loop the
    gain may be scaled anywhere strictly between them.

    Parameters
    ----------
    margins : MarginsResult

    Returns
    -------
    (float, float)

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> from atbmw_tool.design.margins import loop_margins
    >>> L = StateSpaceModel(A=[[-1.0, 0, 0], [1, -1, 0], [0, 1, -1]], B=[[1.0], [0], [0]],
    ...                     C=[[0, 0, 4.0]])   # 4/(s+1)^3: GM = 2 (6.02 dB) upwards
    >>> up, down = two_sided_gain_margins(loop_margins(L))
    >>> round(up, 2), down
    (6.02, -inf)
    """
    g = np.asarray(margins.gain_margins, dtype=float)
    g = g[np.isfinite(g) & (g > 0)]
    above, below = g[g > 1.0], g[g < 1.0]
    up = float(20 * np.log10(above.min())) if above.size else math.inf
    down = float(20 * np.log10(below.max())) if below.size else -math.inf
    return up, down


def _fmt(x: float, unit: str = "", scale: float = 1.0, signed: bool = False) -> str:
    if not math.isfinite(x):
        return ("+" if x > 0 else "-") + "inf" if signed else "none"
    return f"{x * scale:+.4g}{unit}" if signed else f"{x * scale:.4g}{unit}"


def _gates(m: MarginsResult, dt: float, gates: CheckGates) -> list:
    pm_ok = (not m.gain_crossover_frequencies.size) or abs(m.phase_margin) >= gates.min_phase_margin
    up, down = two_sided_gain_margins(m)
    gm = gates.min_gain_margin
    dm_min = gates.min_delay_margin if gates.min_delay_margin is not None else 2.0 * dt
    dm_req = (f">= {dm_min * 1e3:.4g} ms" + (f" = 2 dt" if gates.min_delay_margin is None else ""))
    return [
        GateResult("phase margin", _fmt(m.phase_margin, " deg") + (
            f" at {m.gain_crossover_frequency:.4g} rad/s" if m.gain_crossover_frequencies.size else ""),
            f">= {gates.min_phase_margin:g} deg", bool(m.stable and pm_ok)),
        GateResult("gain margin", f"{_fmt(up, ' dB', signed=True)} / {_fmt(down, ' dB', signed=True)}",
                   f"+{gm:g} dB up and -{gm:g} dB down",
                   bool(m.stable and up >= gm and down <= -gm)),
        GateResult("sensitivity peak Ms", _fmt(m.Ms), f"<= {gates.max_sensitivity:g}",
                   bool(m.stable and m.Ms <= gates.max_sensitivity)),
        GateResult("delay margin", _fmt(m.delay_margin, " ms", 1e3), dm_req,
                   bool(m.stable and m.delay_margin >= dm_min)),
    ]


def check_loop(controller, plant, *, gates: CheckGates | None = None) -> LoopCheck:
    """Closed-loop stability, the practical gates and (A.16) of ``controller`` on ``plant``.

    Parameters
    ----------
    controller : UieLqgController or PidController
        Its ``dt`` attribute (default 0.001 s) sets the delay-margin gate.
    plant : StateSpaceModel
        The actual plant: continuous time, SISO, the controller's units.
    gates : CheckGates, optional
        Thresholds; the defaults of :class:`CheckGates` when omitted.

    Returns
    -------
    LoopCheck

    Examples
    --------
    >>> from atbmw_tool.design.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> plant = StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])
    >>> res = check_loop(PidController(K_P=1.0, K_I=1.0, K_D=0.0, N=0.0, form="pi"), plant)
    >>> res.success, res.failed
    (True, [])
    """
    gates = gates or CheckGates()
    dt = float(controller.dt)
    nominal = getattr(controller, "nominal_model", None)
    rob = check_robustness(controller, plant) if nominal is not None else None
    m = loop_margins(controller, plant=plant)
    warn = []
    if rob is not None and not rob.small_gain_holds and not rob.m_stable:
        warn.append(f"small-gain condition (A.16) violated (margin {rob.margin:.4g} at "
                    f"{rob.worst_frequency:.4g} rad/s) but M(s) is unstable, so it is no "
                    "certificate either way; the closed-loop poles decide")
    return LoopCheck(stable=bool(m.stable), gates=_gates(m, dt, gates), margins=m, robustness=rob,
                     dt=dt, warnings=warn)
