"""Recovery from saturation: steps of +A and -A under the actuator's limits, on each plant.

``--u-max`` bounds the peak ``|u|`` of the *linear* response to one step; it says nothing
about a loop that hits its limits. :func:`check_recovery` runs the sampled loop (``simulate``,
the controller's ``dt``) from rest with the limits, for a reference step of ``+A`` and one of
``-A`` from the controller's operating point, on every plant given, for ``2 T`` and fails a
case when

* ``|y - r| > 2 % |A|`` at any sample later than ``T`` after the step (settling is measured
  against ``r``, not against the last sample, so a loop that settles elsewhere fails), or
* ``y`` passes ``r`` by more than ``P %`` of ``|A|`` (overshoot in the direction of the step).

The defaults are ``T = 2.5 s`` and ``P = 25 %`` (:data:`SETTLING_TIME`,
:data:`MAX_OVERSHOOT`). A run that blows up fails. Each case also carries the wind-up
verdict of :mod:`~atbmw_tool.simulation.saturation`.

Numerics only: no file or terminal I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import AtbmwError, SimulationError
from ..models import html_repr, short_repr
from ..options import check_u_limits

__all__ = ["RecoveryTargets", "RecoveryCase", "RecoveryResult", "check_recovery", "GateVerdict",
           "recovery_gate", "SETTLING_TIME", "MAX_OVERSHOOT", "SETTLING_BAND"]

#: Default T [s]: |y - r| must stay within the band from T after the step on.
SETTLING_TIME = 2.5
#: Default P [%]: the largest admissible overshoot, in percent of |A|.
MAX_OVERSHOOT = 25.0
#: The settling band, as a fraction of |A|.
SETTLING_BAND = 0.02


def _positive(name: str, v, *, allow_zero: bool = False) -> float:
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise SimulationError(f"must be a number, got {v!r}", field=name) from None
    if not (math.isfinite(v) and (v >= 0 if allow_zero else v > 0)):
        raise SimulationError(f"must be a finite number {'>= 0' if allow_zero else '> 0'}, got {v}",
                              field=name)
    return v


@dataclass(frozen=True)
class RecoveryTargets:
    """What recovery from saturation must achieve.

    Parameters
    ----------
    u_limits : (lo, hi)
        The actuator's saturation (input units).
    max_step : float
        Step amplitude A (output units); ``+A`` and ``-A`` are run. ``|A|`` is used.
    settling_time : float
        T [s] after the step (default 2.5).
    max_overshoot : float
        P [% of |A|] (default 25).

    Examples
    --------
    >>> RecoveryTargets(u_limits=(-12, 12), max_step=200).settling_time
    2.5
    >>> RecoveryTargets(u_limits=(-12, 12), max_step=0)
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.SimulationError: --max-step: must be a finite nonzero step, got 0 (the step amplitude A of the recovery check, in output units)
    """

    u_limits: tuple[float, float]
    max_step: float
    settling_time: float = SETTLING_TIME
    max_overshoot: float = MAX_OVERSHOOT

    def __post_init__(self):
        object.__setattr__(self, "u_limits", check_u_limits(self.u_limits, field="--u-limits"))
        try:
            step = abs(float(self.max_step))
        except (TypeError, ValueError):
            step = math.nan
        if not (math.isfinite(step) and step > 0):
            raise SimulationError(f"must be a finite nonzero step, got {self.max_step!r}",
                                  field="--max-step", hint="the step amplitude A of the recovery "
                                                           "check, in output units")
        object.__setattr__(self, "max_step", step)
        object.__setattr__(self, "settling_time", _positive("--settling-time", self.settling_time))
        object.__setattr__(self, "max_overshoot",
                           _positive("--max-overshoot", self.max_overshoot, allow_zero=True))

    def as_dict(self) -> dict:
        """Plain numbers, as a spec records them."""
        return {"u_limits": list(self.u_limits), "max_step": self.max_step,
                "settling_time": self.settling_time, "max_overshoot": self.max_overshoot}


@dataclass(frozen=True)
class RecoveryCase:
    """One step on one plant.

    Attributes
    ----------
    plant : str
    step : float
        ``+A`` or ``-A``.
    settling_time : float
        Time after the step from which ``|y - r| <= 2 % |A|`` holds to the end of the run
        (``inf`` when the run blew up).
    overshoot : float
        Largest ``sign(A) (y - r)``, in % of ``|A|`` (0 when ``y`` never passes ``r``).
    max_error : float
        Largest ``|y - r|``.
    wound_up : bool
    passed : bool
    note : str
        Why it failed ("" when it passed).
    """

    plant: str
    step: float
    settling_time: float
    overshoot: float
    max_error: float
    wound_up: bool
    passed: bool
    note: str = ""

    @property
    def line(self) -> str:
        ts = ("does not settle (2 %)" if not math.isfinite(self.settling_time)
              else f"settles (2 %) after {self.settling_time:.3g} s")
        return (f"recovery {self.plant} step {self.step:+g}: {ts}, overshoot "
                f"{self.overshoot:.3g} %, max |e| {self.max_error:.4g}"
                + (", winds up" if self.wound_up else "")
                + (": ok" if self.passed else f": FAILS ({self.note})"))


@dataclass(frozen=True)
class RecoveryResult:
    """The outcome of :func:`check_recovery`: every case, and whether all passed."""

    targets: RecoveryTargets
    cases: tuple

    @property
    def success(self) -> bool:
        return all(c.passed for c in self.cases)

    @property
    def failed(self) -> list:
        """One item naming the recovery when a case fails (the first failing case)."""
        bad = [c for c in self.cases if not c.passed]
        if not bad:
            return []
        return [f"recovery ({len(bad)} of {len(self.cases)} steps; {bad[0].plant} "
                f"{bad[0].step:+g}: {bad[0].note})"]

    @property
    def lines(self) -> list:
        t = self.targets
        head = (f"recovery: steps of +/-{t.max_step:g} with u in [{t.u_limits[0]:g}, "
                f"{t.u_limits[1]:g}]: |y - r| <= {100 * SETTLING_BAND:g} % after "
                f"{t.settling_time:g} s, overshoot <= {t.max_overshoot:g} %")
        return [head] + [c.line for c in self.cases]

    @property
    def message(self) -> str:
        return "\n".join(self.lines)

    def _summary(self) -> dict:
        t = self.targets
        bad = [c for c in self.cases if not c.passed]
        return {"kind": "saturation recovery", "result": "passes" if not bad else
                f"FAILS ({len(bad)} of {len(self.cases)} steps)",
                "steps": f"+/-{t.max_step:g} with u in [{t.u_limits[0]:g}, {t.u_limits[1]:g}]",
                "settling": f"<= {t.settling_time:g} s", "overshoot": f"<= {t.max_overshoot:g} %"}

    __repr__ = short_repr
    _repr_html_ = html_repr

    def as_dict(self) -> dict:
        """Plain values for a spec's ``achieved`` block."""
        return {"passed": self.success, **self.targets.as_dict(),
                "worst_settling_time": _plain(max(c.settling_time for c in self.cases)),
                "worst_overshoot": _plain(max(c.overshoot for c in self.cases)),
                "cases": [{"plant": c.plant, "step": c.step,
                           "settling_time": _plain(c.settling_time),
                           "overshoot": _plain(c.overshoot), "passed": c.passed}
                          for c in self.cases]}


def _plain(x: float):
    return float(x) if math.isfinite(x) else "inf"


def _case(controller, plant, name: str, step: float, targets: RecoveryTargets, dt: float):
    from .engine import SimulationOptions, simulate
    from .saturation import saturation_summary

    T = targets.settling_time
    nominal = getattr(controller, "nominal_model", None)
    y_c0 = float(nominal.y0) if nominal is not None else 0.0
    n = int(round(2 * T / dt)) + 1
    t = np.arange(n) * dt
    r = np.full(n, y_c0 + step)
    A = abs(step)
    try:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # an unstable loop fails below, not as a warning
            res = simulate(controller, plant, t, r, options=SimulationOptions(dt=dt, u_limits=targets.u_limits))
    except AtbmwError as exc:
        return RecoveryCase(plant=name, step=step, settling_time=math.inf, overshoot=math.inf,
                            max_error=math.inf, wound_up=True, passed=False,
                            note=f"the run failed: {exc.message}")
    e = res.y - res.r
    out = np.flatnonzero(np.abs(e) > SETTLING_BAND * A)
    ts = (math.inf if out.size and out[-1] == n - 1  # still outside the band at the end
          else float(t[out[-1]] + dt) if out.size else 0.0)
    over = max(0.0, float(np.max(np.sign(step) * e)) / A * 100.0)
    late = ts > T + 1e-12
    notes = ([f"|y - r| > {100 * SETTLING_BAND:g} % of {A:g} "
              + (f"until {ts:.3g} s, after {T:g} s" if math.isfinite(ts)
                 else f"at the end of the {2 * T:g} s run")] if late else [])
    if over > targets.max_overshoot:
        notes.append(f"overshoot {over:.3g} % > {targets.max_overshoot:g} %")
    sat = saturation_summary(res.t, e, res.u, targets.u_limits)
    return RecoveryCase(plant=name, step=step, settling_time=ts, overshoot=over,
                        max_error=float(np.abs(e).max()), wound_up=sat.wound_up,
                        passed=not notes, note="; ".join(notes))


def check_recovery(controller, plants: dict, targets: RecoveryTargets, *,
                   dt: float | None = None) -> RecoveryResult:
    """Steps of ``+A`` and ``-A`` with the limits on every plant (module docstring).

    Parameters
    ----------
    controller : UieLqgController or PidController
        The controller under test.
    plants : dict of str to StateSpaceModel (or another plant ``simulate`` takes)
        Named plants, e.g. ``{"nominal": model, "true": plant}``; each starts at rest.
    targets : RecoveryTargets
        The saturation, the step amplitude and the settling time and overshoot each step
        must meet.
    dt : float, optional
        Sample time; the controller's own by default.

    Returns
    -------
    RecoveryResult

    Examples
    --------
    A PI on a first-order lag, limits at 1.5 times the holding input of the step:

    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> plant = StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])
    >>> res = check_recovery(PidController(K_P=2.0, K_I=2.0, K_D=0.0, N=0.0, form="pi"),
    ...                      {"lag": plant}, RecoveryTargets(u_limits=(-1.5, 1.5), max_step=1.0))
    >>> res.success, [round(c.overshoot, 1) for c in res.cases]
    (True, [0.0, 0.0])
    """
    if not plants:
        raise SimulationError("the recovery check needs at least one plant", field="--plant")
    dt = float(controller.dt) if dt is None else float(dt)
    cases = [_case(controller, p, name, s * targets.max_step, targets, dt)
             for name, p in plants.items() for s in (1.0, -1.0)]
    return RecoveryResult(targets=targets, cases=tuple(cases))


@dataclass(frozen=True)
class GateVerdict:
    """A final gate's verdict on one design (see ``design_to_targets(final_gates=[verdict_gate(gate)])``).

    Attributes
    ----------
    name : str
        What binds when it fails (``"recovery"``).
    success : bool
    figures : dict
        Plain values for the spec.
    summary : str
        The worst figures, for the message.
    """

    name: str
    success: bool
    figures: dict
    summary: str


def recovery_gate(plants: dict, targets: RecoveryTargets, *, dt: float | None = None):
    """The recovery check as a final gate of design by targets.

    Parameters
    ----------
    plants : dict of str to StateSpaceModel
        The nominal model and the named robust-to plants.
    targets : RecoveryTargets
    dt : float, optional
        The sample time the design is for.

    Returns
    -------
    callable
        ``gate(controller) -> GateVerdict``.

    Examples
    --------
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> gate = recovery_gate({"lag": StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])},
    ...                      RecoveryTargets(u_limits=(-1.5, 1.5), max_step=1.0))
    >>> gate(PidController(K_P=2.0, K_I=2.0, K_D=0.0, N=0.0, form="pi")).success
    True
    """
    def gate(controller) -> GateVerdict:
        res = check_recovery(controller, plants, targets, dt=dt)
        ts = max(c.settling_time for c in res.cases)
        over = max(c.overshoot for c in res.cases)
        ts_text = "no settling" if not math.isfinite(ts) else f"settling {ts:.3g} s"
        summary = (f"{ts_text} (max {targets.settling_time:g} s), overshoot {over:.3g} % (max "
                   f"{targets.max_overshoot:g} %) for steps of +/-{targets.max_step:g} within "
                   f"[{targets.u_limits[0]:g}, {targets.u_limits[1]:g}]")
        return GateVerdict(name="recovery", success=res.success, figures=res.as_dict(),
                           summary=summary)

    return gate
