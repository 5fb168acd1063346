"""The loop analysis of a report: each given controller on the plants it is analysed on.

With one ``--plant``, every controller is analysed on it. With several, a controller is
analysed on the given plants its runs were simulated on (matched by sha256); a controller
without such a run is left out with a note. For each (controller, plant):

* the margins of the sampled loop broken at the plant input, the loop that runs and that
  ``atbmw check`` judges (`sampled_margins`: the
  controller at its ``dt``, the plant by exact ZOH behind its input delay) and, when the
  plant is open-loop unstable, the Nyquist count of the continuous loop
  (`nyquist`);
* for UIE-LQG and LQG, the small-gain test (A.16) as its infimum over ``[0, inf)``
  (`check_robustness`);
* the step response of the sampled loop (`sampled_step`)
  and its ``stepinfo`` characteristics;
* the rms of ``u`` per unit of white measurement noise on the sampled loop
  (`noise_to_u_gain`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import AtbmwError, SpecError
from .figures import plant_label

__all__ = ["LoopAnalysis", "PlantInput", "analyse_loops", "OBSERVER_KINDS"]

#: Kinds of controller that the small-gain test (A.16) applies to.
OBSERVER_KINDS = ("uie_lqg", "lqg")


@dataclass(frozen=True, eq=False)
class PlantInput:
    """A plant given with ``--plant``: its file, model, sha256 and display name."""

    path: Path
    model: object
    sha256: str

    @property
    def label(self) -> str:
        return plant_label(str(self.path))


@dataclass(frozen=True, eq=False)
class LoopAnalysis:
    """One controller on one plant: margins, Nyquist, small gain, step response."""

    ref: object  # ControllerRef
    plant: PlantInput
    margins: object
    nyquist: object | None
    robustness: object | None
    step: object
    step_metrics: object | None
    sampled_radius: float
    actuator: str | None = None
    noise_gain: float = float("nan")  # rms of u per unit noise std (sampled loop n -> u)


def _units_agree(c, plant: PlantInput) -> None:
    m = plant.model
    if c.nominal_units is not None and c.nominal_units != (m.input.unit, m.output.unit):
        raise SpecError(f"plant units ({m.input.unit} -> {m.output.unit}) differ from the "
                        f"controller's nominal model ({c.nominal_units[0]} -> {c.nominal_units[1]})",
                        source=str(plant.path), field="input.unit",
                        hint="give a plant in the controller's units")


def _one(ref, plant: PlantInput) -> LoopAnalysis:
    from ..analysis.nyquist import nyquist
    from ..analysis.robustness import check_robustness
    from ..analysis.step_response import noise_to_u_gain, sampled_step, step_horizon
    from ..analysis.sampled import sampled_margins, sampled_plant
    from ..lti.connect import servo_loop
    from ..simulation.step_metrics import stepinfo

    c = ref.given
    _units_agree(c, plant)
    # An input delay is exact on the sampled loop only: no continuous Nyquist count or
    # small-gain test (analyse_loops says so in a note).
    delayed = bool(plant.model.delay)
    try:
        m = sampled_margins(c.obj, plant.model)
        unstable = bool(np.any(np.linalg.eigvals(plant.model.A).real > 0))
        ny = nyquist(c.obj, plant.model) if unstable and not delayed else None
        rob = (check_robustness(c.obj, plant.model)
               if c.kind in OBSERVER_KINDS and not delayed else None)
        step = sampled_step(c.obj, plant.model,
                            t_end=step_horizon(m.bandwidth, m.gain_crossover_frequency))
        dt = float(getattr(c.obj, "dt", None) or 1e-3)
        k = c.obj.as_lti(dt)
        Acl = servo_loop(k, sampled_plant(plant.model, dt))[0]
        radius = float(np.abs(np.linalg.eigvals(Acl)).max())
        noise_gain = noise_to_u_gain(c.obj, plant.model, dt=dt)
    except AtbmwError as exc:
        raise exc.with_context(source=str(c.path)) from None
    metrics = stepinfo(step.t, step.y, step.r) if m.stable else []
    return LoopAnalysis(ref=ref, plant=plant, margins=m, nyquist=ny, robustness=rob, step=step,
                        step_metrics=metrics[0] if metrics else None, sampled_radius=radius,
                        noise_gain=noise_gain)


def analyse_loops(refs, plants: list[PlantInput], notes: list) -> list[LoopAnalysis]:
    """Every (controller, plant) loop of the report, in the order of the controllers.

    Parameters
    ----------
    refs : iterable of ControllerRef
        Only those given with ``--controller`` (``ref.given``) are analysed.
    plants : list of PlantInput
    notes : list of str
        Receives a line per controller left out.

    Returns
    -------
    list of LoopAnalysis
    """
    out = []
    for ref in refs:
        if ref.given is None or not plants:
            continue
        if len(plants) == 1:
            chosen = plants
        else:
            used = {r.plant_sha for r in ref.runs}
            chosen = [p for p in plants if p.sha256 in used]
            if not chosen:
                notes.append(f"{ref.label}: none of its runs used a given --plant, so its loop "
                             "is not analysed (give one --plant, or a run on one of them).")
        out += [_one(ref, p) for p in chosen]
        notes += [f"{ref.label} on {p.path.name}: the plant has an input delay of "
                  f"{p.model.delay * 1e3:g} ms, exact on the sampled loop only: no continuous Nyquist count or "
                  "small-gain test."
                  for p in chosen if p.model.delay]
    return out
