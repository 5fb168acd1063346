"""The coupled plant of a quasi-static wing: every strut's actuator, loaded through the truss.

Each active strut ``i`` follows its own actuator model (voltage ``u_i`` to stroke
``delta_i``, in mm). The truss resists the strokes with the loads ``f = alpha K_c delta``
(:func:`~atbmw_tool.wing.truss.condense`), which act at the actuator's input channel: the
actuator extends with the force ``g_i u_i`` (``g_i`` its force gain, N per input unit), so it
sees ``u_i - f_i / g_i``. With the actuators stacked block-diagonally (``P``), the plant is
the negative feedback of ``P`` through the static gain ``G^-1 alpha K_c`` (``G = diag g``)::

    u -> [ P ] -> delta        v = u - G^-1 alpha K_c delta

one MIMO LTI system (:func:`atbmw_tool.lti.connect.feedback`) with N voltage inputs and N
stroke outputs, followed by the profile: the free node displacements ``x = X delta``. At
``alpha = 0`` it is the actuators side by side, exactly.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import WingError
from ..lti.connect import feedback, interconnect
from ..lti.systems import LTISystem

__all__ = ["coupled_plant"]


def _checked(name: str, model, gain: float):
    if model.n_inputs != 1 or model.n_outputs != 1 or model.dt is not None:
        raise WingError(f"strut {name!r}: its actuator model must be continuous and SISO "
                        "(voltage -> stroke)", field=f"members.{name}.actuator")
    unit = getattr(getattr(model, "output", None), "unit", "") or ""
    if unit not in ("", "mm"):
        raise WingError(f"strut {name!r}: its actuator's output is in {unit}, the truss in mm",
                        field=f"members.{name}.actuator",
                        hint="give the actuator model's stroke in mm")
    if not (isinstance(gain, (int, float)) and math.isfinite(gain) and gain > 0):
        raise WingError(f"strut {name!r}: force_gain must be > 0 (N per input unit), got {gain}",
                        field=f"members.{name}.force_gain")


def coupled_plant(condensed, actuators: dict, force_gains: dict, coupling: float = 1.0
                  ) -> LTISystem:
    """The wing's MIMO plant: voltages to strokes, then the profile.

    Parameters
    ----------
    condensed : Condensed
        The truss condensed onto its struts (:func:`~atbmw_tool.wing.truss.condense`).
    actuators : dict of str -> StateSpaceModel
        Each strut's actuator model (continuous SISO, stroke in mm), by strut name.
    force_gains : dict of str -> float
        Each strut's force gain (N of axial force per unit of its input).
    coupling : float
        The factor ``alpha`` on the passive members and the skin (0: none).

    Returns
    -------
    LTISystem
        Continuous; inputs ``u.NAME``; outputs ``NAME`` (the strokes, mm), then
        ``profile.NODE.dx`` and ``profile.NODE.dy`` (mm) of every free node; states the
        actuators' in strut order.

    Examples
    --------
    One strut, a lead screw ``40/(s (0.02 s + 1))`` mm/V, against 37.5 N/mm at 100 N/V: the
    truss adds a stable pole (the integrator is loaded).

    >>> from atbmw_tool.models import StateSpaceModel
    >>> from atbmw_tool.wing.truss import Condensed
    >>> c = Condensed(np.array([[37.5]]), np.array([[1.0], [0.0]]), ("B",), (("c", "dx"), ("c", "dy")))
    >>> m = StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [2000]], C=[[1, 0]])
    >>> P = coupled_plant(c, {"B": m}, {"B": 100.0})
    >>> np.sort(np.linalg.eigvals(P.A).real).round(3).tolist(), P.output_names
    ([-25.0, -25.0], ('B', 'profile.c.dx', 'profile.c.dy'))
    """
    names = list(condensed.struts)
    missing = [n for n in names if n not in actuators or n not in force_gains]
    if missing:
        raise WingError(f"strut {missing[0]!r} has no actuator model or force_gain",
                        field=f"members.{missing[0]}")
    for n in names:
        _checked(n, actuators[n], force_gains[n])
    blocks = [((actuators[n].A, actuators[n].B, actuators[n].C, actuators[n].D), (f"u.{n}",),
               (n,)) for n in names]
    stacked = interconnect(blocks, inputs=[f"u.{n}" for n in names], outputs=names)
    load = np.diag([1.0 / force_gains[n] for n in names]) @ condensed.at(coupling)
    back = (np.zeros((0, 0)), np.zeros((0, len(names))), np.zeros((len(names), 0)), load)
    A, B, C, D = feedback(stacked, back, sign=-1.0)
    X = condensed.profile
    profile = [f"profile.{node}.{d}" for node, d in condensed.free_dofs]
    states = tuple(f"{n}.x{k + 1}" for n in names for k in range(actuators[n].n_states))
    return LTISystem(A, B, np.vstack([C, X @ C]), np.vstack([D, X @ D]), None,
                     tuple(f"u.{n}" for n in names), tuple(names) + tuple(profile), states)
