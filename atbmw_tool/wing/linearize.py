"""The SISO model one strut's actuator sees inside the wing (voltage -> its stroke, mm).

:func:`strut_model` is the tool's Category II model of strut ``i``, computed from the drawing
(:meth:`Wing.plant <atbmw_tool.wing.section.Wing.plant>`, the loads ``f = alpha K_c delta``
at the actuators' inputs), with the other struts in one of three states:

* ``locked``: every other stroke held at its drawn length (``delta_j = 0``); the actuator is
  loaded by its own diagonal stiffness only, ``u_i - alpha K_c[i, i] delta_i / g_i``. The
  negative feedback of the actuator through that scalar; continuous.
* ``free``: the other actuators unpowered (``u_j = 0``), back-driven through the truss with
  their own dynamics: the ``(i, i)`` channel of the MIMO plant; continuous.
* ``closed``: the other actuators under their sampled controllers with ``r = 0`` (no
  saturation): the exact ZOH of the MIMO plant at the controllers' common ``dt``
  (:func:`atbmw_tool.lti.discretize.zoh`) with each other controller closed around its own
  channel (:func:`atbmw_tool.lti.connect.interconnect`); discrete at that ``dt``, the input
  ``u_i`` held over the sample. Strut ``i``'s own controller, broken at its input on this
  model, sees the loop of the full coupled sampled loop broken at ``u_i``.

At ``coupling = 0`` every mode is the actuator's own model (``closed``: its ZOH, with the
others' states unobservable).
"""

from __future__ import annotations

import numpy as np

from ..errors import WingError
from ..lti.connect import feedback, interconnect
from ..lti.discretize import zoh
from ..models import Signal, StateSpaceModel

__all__ = ["OTHERS", "strut_model"]

#: What the other struts do: held at their drawn length, unpowered, or under their controllers.
OTHERS = ("locked", "free", "closed")


def _locked(wing, i: int, alpha: float):
    name = wing.struts[i]
    act = wing.actuators[name]
    k = float(wing.condensed.at(alpha)[i, i]) / float(wing.force_gains[name])
    back = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[k]]))
    return feedback((act.A, act.B, act.C, act.D), back, sign=-1.0)


def _free(wing, i: int, alpha: float):
    P = wing.plant(alpha)
    return P.A, P.B[:, i:i + 1], P.C[i:i + 1], P.D[i:i + 1, i:i + 1]


def _common_dt(controllers: dict) -> float:
    first = None
    for name, ctrl in controllers.items():
        dt = float(ctrl.dt)
        if first is None:
            first = (name, dt)
        elif abs(dt - first[1]) > 1e-12 * first[1]:
            raise WingError(f"the controller of {name} runs at dt = {dt:g} s, the controller of "
                            f"{first[0]} at {first[1]:g} s", field=f"controllers.{name}.dt",
                            hint="design every strut's controller at the same sample time")
    return first[1]


def _closed(wing, i: int, alpha: float, controllers: dict):
    from ..simulation.mimo import block_lti

    struts = wing.struts
    others = [n for n in struts if n != struts[i]]
    missing = [n for n in others if n not in controllers]
    if missing:
        raise WingError(f"no controller for strut {missing[0]!r}", field="controllers",
                        hint=f"give a controller for every other strut ({', '.join(others)})")
    if not others:
        raise WingError("the wing has no other strut to close a controller around",
                        field="others", hint="use others='free'")
    dt = _common_dt({n: controllers[n] for n in others})
    P = wing.plant(alpha)
    n = len(struts)
    if np.any(P.D[:n]):
        raise WingError("the coupled plant must be strictly proper (D = 0) to be sampled",
                        field="members.actuator")
    Ad, Bd = zoh(P.A, P.B, dt)
    blocks = [((Ad, Bd, P.C[:n], np.zeros((n, n))), tuple(f"u.{s}" for s in struts),
               tuple(f"y.{s}" for s in struts))]
    for name in others:
        k, m = block_lti(controllers[name], dt)
        if m != 1:
            raise WingError(f"the controller of {name} holds {m} channels, a strut one",
                            field=f"controllers.{name}")
        y = k.input_names.index("y")
        blocks.append(((k.A, k.B[:, y:y + 1], k.C[:1], k.D[:1, y:y + 1]), (f"y.{name}",),
                       (f"u.{name}",)))
    me = struts[i]
    return (*interconnect(blocks, inputs=[f"u.{me}"], outputs=[f"y.{me}"]), dt)


def strut_model(wing, at: str, others: str = "free", controllers: dict | None = None,
                coupling: float = 1.0) -> StateSpaceModel:
    """The SISO model strut ``at``'s actuator sees inside the wing: ``u_at`` -> stroke (mm).

    Parameters
    ----------
    wing : Wing
    at : str
        The active strut.
    others : {"locked", "free", "closed"}
        The other struts held at their drawn length, unpowered, or under their controllers
        (see the module docstring).
    controllers : dict of str -> controller, optional
        ``closed`` only: a controller (with ``dt`` and ``as_lti(dt)``, SISO) for every other
        strut, all at one ``dt``; one for ``at`` itself is ignored.
    coupling : float
        The factor ``alpha`` on the passive members and the skin (0: none).

    Returns
    -------
    StateSpaceModel
        Continuous for ``locked`` and ``free``; discrete at the controllers' ``dt`` for
        ``closed``. Input and output signals the actuator's.

    Examples
    --------
    One strut, a lead screw ``40/(s (0.02 s + 1))`` mm/V against 37.5 N/mm at 100 N/V: locked
    and free coincide, the integrator is loaded into a double pole at -25.

    >>> from atbmw_tool.wing.section import Wing
    >>> from atbmw_tool.wing.truss import Member, Truss
    >>> t = Truss({"a": (0, 0), "b": (100, 0), "c": (0, 100), "d": (100, 100)},
    ...           fixed=["a", "b", "d"],
    ...           members=[Member("ac", ("a", "c"), 50.0), Member("cd", ("c", "d"), 30.0),
    ...                    Member("B", ("b", "c"))])
    >>> screw = StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [2000]], C=[[1, 0]])
    >>> m = strut_model(Wing(t, {"B": screw}, {"B": 100.0}), "B", "locked")
    >>> np.sort(m.poles.real).round(6).tolist(), m.dt
    ([-25.0, -25.0], None)
    """
    if at not in wing.struts:
        raise WingError(f"no active strut {at!r} in the wing", field="at",
                        hint=f"the active struts are {', '.join(wing.struts)}")
    if others not in OTHERS:
        raise WingError(f"others must be one of {', '.join(OTHERS)}, got {others!r}",
                        field="others")
    alpha = float(coupling)
    if not (np.isfinite(alpha) and alpha >= 0):
        raise WingError(f"the coupling must be a finite number >= 0, got {coupling!r}",
                        field="coupling")
    i = wing.struts.index(at)
    dt = None
    if others == "locked":
        A, B, C, D = _locked(wing, i, alpha)
    elif others == "free":
        A, B, C, D = _free(wing, i, alpha)
    else:
        A, B, C, D, dt = _closed(wing, i, alpha, dict(controllers or {}))
    act = wing.actuators[at]
    inp = act.input if act.input is not None else Signal("u", "V")
    out = Signal(act.output.name if act.output is not None else "y", "mm")
    return StateSpaceModel(A=A, B=B, C=C, D=D, dt=dt, name=f"{at}_in_wing_{others}",
                           input=inp, output=out)
