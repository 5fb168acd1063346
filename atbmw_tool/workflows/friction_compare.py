"""A UIE-LQG against a plain LQG of the same targets on a plant with friction.

Both are designed from the plant's linear part (:func:`atbmw_tool.tuning.targets.design_to_targets`)
and simulated on the friction plant; the reference :func:`reversal_reference` is a step
followed by a triangle wave (velocity reversals, where Coulomb friction bites).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["reversal_reference", "compare_on_friction", "FrictionCompareResult"]


def reversal_reference(t, *, step: float = 5.0, amplitude: float = 5.0, frequency: float = 0.5,
                       hold: float = 2.0) -> np.ndarray:
    """A ``step`` held for ``hold`` s, then a ±``amplitude`` triangle wave of ``frequency`` Hz.

    The triangle starts at ``+amplitude`` (continuous with the step when they are equal).

    Examples
    --------
    >>> r = reversal_reference(np.array([0.0, 2.0, 3.0, 4.0, 2.5]))
    >>> r.tolist()
    [5.0, 5.0, -5.0, 5.0, 0.0]
    """
    t = np.asarray(t, dtype=float)
    ph = frequency * (t - hold)
    tri = amplitude * (4.0 * np.abs(ph - np.floor(ph + 0.5)) * -1.0 + 1.0)
    return np.where(t < hold, step, tri)


@dataclass(frozen=True)
class FrictionCompareResult:
    """RMS tracking errors of the two designs on the friction plant, and their ratio."""

    rms_uie_lqg: float
    rms_lqg: float
    ratio: float
    uie_lqg: object
    lqg: object


def compare_on_friction(plant, targets, t=None, r=None) -> FrictionCompareResult:
    """Design both controllers from ``plant.linear_part`` and simulate them on ``plant``.

    Parameters
    ----------
    plant : StateSpaceModel
        With a friction law.
    targets : DesignTargets
    t, r : (N,) arrays, optional
        Time and reference; default 6 s at the targets' ``dt`` of :func:`reversal_reference`.

    Returns
    -------
    FrictionCompareResult
    """
    from ..tuning.targets import design_to_targets
    from ..errors import DesignError
    from ..simulation.engine import simulate

    if plant.friction is None:
        raise DesignError("the plant has no friction to compare against", field="friction")
    if t is None:
        t = np.arange(0.0, 6.0, targets.dt)
        r = reversal_reference(t)
    rms, ctrls = {}, {}
    for kind in ("uie-lqg", "lqg"):
        res = design_to_targets(plant.linear_part, targets, kind=kind)
        if not res.success:
            raise DesignError(f"the {kind} design misses its targets: {res.message}", field="targets")
        run = simulate(res.controller, plant, t, r)
        rms[kind] = float(np.sqrt(np.mean((r - run.y) ** 2)))
        ctrls[kind] = res.controller
    return FrictionCompareResult(rms_uie_lqg=rms["uie-lqg"], rms_lqg=rms["lqg"],
                                 ratio=rms["uie-lqg"] / rms["lqg"], uie_lqg=ctrls["uie-lqg"],
                                 lqg=ctrls["lqg"])
