"""The Nyquist criterion for the loop broken at the plant input, as python-control counts it.

The loop is ``L = -G_uy P`` (see :mod:`atbmw_tool.analysis.margins`). The contour runs up the
imaginary axis from ``s = 0`` to ``j w_max``; open-loop poles on the imaginary axis (within
``indent_radius`` of it) are passed on a circle of radius ``indent_radius``: to their right
when ``Re p <= 0`` (so a pole on the axis, an integrator, counts as stable) and to their left
when ``Re p > 0``, as python-control's ``nyquist_response`` does by default
(``indent_direction='right'``, ``indent_radius=1e-4``). The mirror image gives the negative
frequencies and, for a proper ``L``, the arc at infinity maps to a point.

Convention (python-control's ``count``): ``N`` is the number of *clockwise* encirclements of
``-1`` by ``L`` along the whole contour, ``P`` the number of open-loop poles with positive
real part (the indented ones excluded), and ``Z = N + P`` the number of closed-loop poles in
the right half-plane: the loop is stable when ``Z = 0``, i.e. an open-loop-unstable loop must
encircle ``-1`` ``P`` times counter-clockwise (``N = -P``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..lti.connect import loop_at_input
from ..lti.freqresp import siso_response
from ..lti.zeros import transmission_zeros
from .margins import frequency_grid, refuse_delay

__all__ = ["NyquistResult", "nyquist", "loop_state_space", "INDENT_RADIUS"]

#: python-control's default ``indent_radius`` (``config.defaults['nyquist.indent_radius']``).
INDENT_RADIUS = 1e-4
#: Refine the contour until the angle of 1 + L turns by less than this between samples.
MAX_ANGLE_STEP = np.pi / 8
#: ... and L moves by less than this, relative to 1 + |L|.
MAX_STEP = 0.1
_INDENT_POINTS = 50


def loop_state_space(controller, plant) -> tuple:
    """``(A, B, C, D)`` of ``L = -G_uy P``: the plant, then the controller's y -> u, negated
    (:func:`~atbmw_tool.lti.connect.loop_at_input`), for continuous-time systems.

    Parameters
    ----------
    controller : UieLqgController or PidController
        ``as_lti()`` with inputs ``(r, y, ...)`` and ``u`` as output 0.
    plant : StateSpaceModel
        Continuous-time SISO.

    Returns
    -------
    tuple of arrays
    """
    k = controller.as_lti()
    if k.dt is not None or plant.dt is not None:
        raise DesignError("the Nyquist criterion here needs continuous-time systems", field="domain")
    refuse_delay(plant, "the continuous Nyquist count")
    return loop_at_input(k, plant)


@dataclass(frozen=True, eq=False)
class NyquistResult:
    """The Nyquist contour of a loop and its encirclement count.

    Attributes
    ----------
    contour : (K,) complex array
        Points of the contour's upper half, from ``s = 0`` (or its indentation) up.
    response : (K,) complex array
        ``L`` on the contour.
    indented : (K,) bool array
        Points on an indentation around an imaginary-axis pole.
    encirclements : int
        ``N``, clockwise encirclements of ``-1`` over the whole contour (python-control's
        ``count``).
    encirclements_exact : float
        The unrounded count; it is within 0.05 of an integer when the contour is resolved.
    open_loop_rhp_poles : int
        ``P``, the open-loop poles with ``Re p > 0`` (an integrator, rounded to 0, is not one).
    closed_loop_rhp_poles : int
        ``Z = N + P``.
    imaginary_axis_poles : complex array
        The open-loop poles indented around.
    indent_radius : float
    """

    contour: np.ndarray
    response: np.ndarray
    indented: np.ndarray
    encirclements: int
    encirclements_exact: float
    open_loop_rhp_poles: int
    closed_loop_rhp_poles: int
    imaginary_axis_poles: np.ndarray
    indent_radius: float

    @property
    def stable(self) -> bool:
        """``Z = 0``: no closed-loop pole in the right half-plane."""
        return self.closed_loop_rhp_poles == 0

    @property
    def convention(self) -> str:
        """The count and its convention in one line (for a figure or a table)."""
        return (f"N = {self.encirclements} clockwise encirclements of -1, P = "
                f"{self.open_loop_rhp_poles} open-loop RHP poles, Z = N + P = "
                f"{self.closed_loop_rhp_poles}")


def _indent(contour: np.ndarray, on_axis: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """python-control's indentation: contour points within ``r`` of a pole pushed onto the
    circle of radius ``r`` around it, to the right of a pole with ``Re p <= 0`` and to the left
    of an unstable one (which then lies inside the contour and counts in ``P``)."""
    pts = [contour]
    for p in on_axis[on_axis.imag >= 0]:
        lo = max(p.imag - r, 0.0)
        pts.append(1j * np.linspace(lo, p.imag + r, _INDENT_POINTS))
    s = np.unique(np.concatenate(pts))
    s = s[np.argsort(s.imag)]
    mark = np.zeros(s.size, dtype=bool)
    for p in on_axis:
        d = s - p
        near = np.abs(d) < r
        offset = np.sqrt(r ** 2 - d[near].imag ** 2)
        s[near] += (offset - d[near].real) if p.real <= 0 else (-offset - d[near].real)
        mark |= near
    return s, mark


def _refine(A, B, C, D, s: np.ndarray, L: np.ndarray, mark: np.ndarray, passes: int = 12):
    """Insert midpoints (on the imaginary axis) where the angle of 1 + L jumps."""
    for _ in range(passes):
        step = np.abs(np.diff(np.unwrap(np.angle(1.0 + L))))
        # ... and, so the plotted curve is smooth, where L itself jumps (relative to |L| or 1).
        jump = np.abs(np.diff(L)) > MAX_STEP * (1.0 + np.minimum(np.abs(L[:-1]), np.abs(L[1:])))
        bad = np.flatnonzero(((step > MAX_ANGLE_STEP) | jump) & ~mark[:-1] & ~mark[1:])
        if not bad.size:
            break
        mid = np.where(s[bad].imag > 0, 1j * np.sqrt(np.abs(s[bad].imag * s[bad + 1].imag)),
                       0.5 * (s[bad] + s[bad + 1]))
        s = np.insert(s, bad + 1, mid)
        with np.errstate(all="ignore"):
            L = np.insert(L, bad + 1, siso_response(A, B, C, D, mid))
        mark = np.insert(mark, bad + 1, False)
    return s, L, mark


def nyquist(controller, plant, *, indent_radius: float = INDENT_RADIUS) -> NyquistResult:
    """The Nyquist count of the loop broken at the plant input (see the module docstring).

    Parameters
    ----------
    controller : UieLqgController or PidController
    plant : StateSpaceModel
        Continuous-time SISO.
    indent_radius : float
        Radius of the indentation around imaginary-axis poles (python-control's default).

    Returns
    -------
    NyquistResult

    Examples
    --------
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> from atbmw_tool.models import StateSpaceModel
    >>> plant = StateSpaceModel(A=[[1.0]], B=[[1.0]], C=[[1.0]])      # 1/(s - 1): P = 1
    >>> res = nyquist(PidController(K_P=3.0, K_I=1.0, K_D=0.0, N=0.0), plant)
    >>> res.convention
    'N = -1 clockwise encirclements of -1, P = 1 open-loop RHP poles, Z = N + P = 0'
    """
    if not indent_radius > 0:
        raise DesignError("indent_radius must be positive", field="indent_radius")
    A, B, C, D = loop_state_space(controller, plant)
    poles = np.linalg.eigvals(A) if A.size else np.zeros(0, complex)
    zeros = transmission_zeros(A, B, C, D) if A.size else np.zeros(0, complex)
    scale = max([1.0] + list(np.abs(poles)))
    poles = np.where(np.abs(poles) <= 1e-9 * scale, 0.0, poles)  # rounding of an integrator
    on_axis = poles[np.abs(poles.real) <= indent_radius]
    w = frequency_grid(np.concatenate([poles, zeros]), points_per_decade=60)
    s, mark = _indent(np.concatenate([[0j], 1j * w]), on_axis, indent_radius)
    with np.errstate(all="ignore"):
        L = siso_response(A, B, C, D, s)
    s, L, mark = _refine(A, B, C, D, s, L, mark)
    exact = float(-np.sum(np.diff(np.unwrap(np.angle(1.0 + L)))) / np.pi)
    n_cw = int(np.round(exact))
    p_rhp = int(np.sum(poles.real > 0))
    return NyquistResult(contour=s, response=L, indented=mark, encirclements=n_cw,
                         encirclements_exact=exact, open_loop_rhp_poles=p_rhp,
                         closed_loop_rhp_poles=n_cw + p_rhp, imaginary_axis_poles=on_axis,
                         indent_radius=float(indent_radius))
