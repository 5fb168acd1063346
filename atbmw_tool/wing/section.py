"""A wing section: its truss, and each active strut's actuator, force gain and saturation.

:class:`Wing` is what a ``kind: wing`` spec loads as (:func:`atbmw_tool.io.wing_spec.load_wing`).
It condenses its truss once (:func:`~atbmw_tool.wing.truss.condense`) and gives the coupled
MIMO plant at any coupling factor (:func:`~atbmw_tool.wing.plant.coupled_plant`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

from ..errors import WingError
from ..lti.systems import LTISystem
from .plant import coupled_plant
from .truss import Condensed, Truss, condense

__all__ = ["Wing"]


@dataclass(frozen=True, eq=False)
class Wing:
    """A planar truss section whose active struts are actuators.

    Parameters
    ----------
    truss : Truss
        Nodes (mm), fixed nodes, passive members and skin springs (N/mm), active struts.
    actuators : dict of str -> StateSpaceModel
        Each strut's Category I model (continuous SISO, voltage -> stroke in mm).
    force_gains : dict of str -> float
        Each strut's force gain (N of axial force per unit of its input, > 0).
    u_limits : dict of str -> (lo, hi) or None
        Each strut's saturation (input units), None for none.
    name, description : str, optional
    masses : dict of str -> float, optional
        Node masses in kg (free nodes): the truss's modes become states
        (:mod:`~atbmw_tool.wing.dynamics`); none: the quasi-static wing.
    damping : float
        With masses, the modal damping ratio of the truss's first internal mode
        (stiffness-proportional damping; 0.02 by default).

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> from atbmw_tool.wing.truss import Member
    >>> t = Truss({"a": (0, 0), "b": (100, 0), "c": (0, 100), "d": (100, 100)},
    ...           fixed=["a", "b", "d"],
    ...           members=[Member("ac", ("a", "c"), 50.0), Member("cd", ("c", "d"), 30.0),
    ...                    Member("B", ("b", "c"))])
    >>> screw = StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [2000]], C=[[1, 0]])
    >>> w = Wing(t, {"B": screw}, {"B": 100.0})
    >>> w.struts, w.plant(0.0).output_names
    (('B',), ('B', 'profile.c.dx', 'profile.c.dy'))
    """

    truss: Truss
    actuators: dict
    force_gains: dict
    u_limits: dict = field(default_factory=dict)
    name: str | None = None
    description: str | None = None
    masses: dict = field(default_factory=dict)
    damping: float = 0.02

    def __post_init__(self):
        struts = tuple(m.name for m in self.truss.struts)
        if not struts:
            raise WingError("the wing has no active strut (a member with an actuator)",
                            field="members")
        for n in struts:
            if n not in self.actuators:
                raise WingError(f"strut {n!r} has no actuator model", field=f"members.{n}.actuator")
            if n not in self.force_gains:
                raise WingError(f"strut {n!r} has no force_gain", field=f"members.{n}.force_gain",
                                hint="give the N of axial force per unit of its input")

    @property
    def struts(self) -> tuple:
        """The active struts' names, in member order (the plant's channels)."""
        return tuple(m.name for m in self.truss.struts)

    @functools.cached_property
    def condensed(self) -> Condensed:
        """The truss condensed onto its struts (raises a :class:`WingError` on a mechanism)."""
        return condense(self.truss)

    @functools.cached_property
    def modes(self):
        """The truss's internal modes with its masses (:func:`~atbmw_tool.wing.dynamics.truss_modes`)."""
        from .dynamics import truss_modes

        return truss_modes(self.truss, self.condensed, self.masses)

    def plant(self, coupling: float = 1.0) -> LTISystem:
        """The coupled MIMO plant at the coupling factor ``coupling`` (voltages -> strokes,
        then the profile): quasi-static (:func:`~atbmw_tool.wing.plant.coupled_plant`), or
        with the truss's inertia when it has masses (:func:`~atbmw_tool.wing.dynamics.massed_plant`;
        ``coupling = 0`` is then too the actuators side by side)."""
        self.condensed.at(coupling)  # checks the factor
        if not self.masses or coupling == 0:
            return coupled_plant(self.condensed, self.actuators, self.force_gains, coupling)
        from .dynamics import massed_plant

        return massed_plant(self.condensed, self.modes, self.actuators, self.force_gains,
                            coupling, self.damping)

    def limits(self) -> list:
        """Each strut's ``(lo, hi)`` or None, in strut order."""
        return [self.u_limits.get(n) for n in self.struts]
