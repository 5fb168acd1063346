"""A planar truss with active struts: direct stiffness and the condensation onto the struts.

Small displacements about the drawn configuration, in mm and N (stiffnesses in N/mm).

**Direct stiffness.** A passive member (or a skin spring) of axial stiffness ``k`` between
nodes ``i`` and ``j``, with ``e`` the unit vector from ``i`` to ``j``, adds
``k [[e e', -e e'], [-e e', e e']]`` on the displacements ``(u_i, u_j)``; the fixed nodes'
displacements are removed, the others are the free displacements ``x`` (``dx``, ``dy`` per
node, in node order). An active strut adds no stiffness: its elongation
``delta = e' (u_j - u_i)`` is its actuator's output, so ``delta = A' x`` with ``A`` the
struts' compatibility vectors (one column per strut).

**Condensation (KKT).** With the elongations ``delta`` imposed, the passive truss takes the
displacements of least strain energy ``1/2 x' K_p x`` subject to ``A' x = delta``::

    [K_p  A] [x ]   [0    ]
    [A'   0] [mu] = [delta]

The energy stored is ``1/2 delta' K_c delta``, and ``f = K_c delta`` is the load with which
the truss resists the elongations (the struts' axial forces, compression positive): ``K_c =
-S`` with ``S`` the lower-right block of the KKT matrix's inverse (``(A' K_p^-1 A)^-1`` when
``K_p`` is invertible), symmetric and positive semi-definite. ``K_p`` may be singular (a node
held by struts only) as long as the KKT matrix is not; a singular one is a **mechanism**, a
motion that no member resists with every elongation held (refused, naming the nodes that move),
or struts whose elongations are not independent. The displacements are ``x = X delta``: the
profile, which does not depend on a common factor of the passive stiffnesses.

**Coupling factor.** ``alpha`` scales the passive members and the skin: ``K_c(alpha) = alpha
K_c``; ``alpha = 0`` is the limit of no coupling (``K_c = 0``, no profile), not a truss.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import WingError

__all__ = ["Member", "Truss", "Condensed", "condense", "direct_stiffness", "compatibility"]

#: A KKT matrix whose smallest singular value is below this fraction of its largest is
#: singular: the truss is a mechanism (or its struts are dependent).
MECHANISM_TOLERANCE = 1e-10


@dataclass(frozen=True)
class Member:
    """An axial member between two nodes: ``stiffness`` in N/mm; ``None`` for an active strut."""

    name: str
    nodes: tuple[str, str]
    stiffness: float | None = None

    @property
    def active(self) -> bool:
        return self.stiffness is None


@dataclass(frozen=True, eq=False)
class Truss:
    """A planar truss: nodes, fixed nodes, passive members (and skin springs) and active struts.

    Parameters
    ----------
    nodes : dict of str -> (x, y)
        Coordinates in mm, in order.
    fixed : sequence of str
        The nodes held (both displacements zero).
    members : sequence of Member
        Passive members and skin springs (a stiffness), and active struts (none).

    Examples
    --------
    >>> t = Truss({"a": (0, 0), "b": (100, 0), "c": (0, 100), "d": (100, 100)},
    ...           fixed=["a", "b", "d"],
    ...           members=[Member("ac", ("a", "c"), 50.0), Member("cd", ("c", "d"), 30.0),
    ...                    Member("B", ("b", "c"))])
    >>> t.free_dofs, [m.name for m in t.struts]
    ((('c', 'dx'), ('c', 'dy')), ['B'])
    """

    nodes: dict
    fixed: tuple
    members: tuple

    def __init__(self, nodes, fixed, members):
        names = tuple(nodes)
        xy = np.array([nodes[n] for n in names], dtype=float).reshape(len(names), 2)
        if not np.all(np.isfinite(xy)):
            raise WingError("node coordinates must be finite numbers (mm)", field="nodes")
        object.__setattr__(self, "nodes", dict(zip(names, map(tuple, xy))))
        object.__setattr__(self, "fixed", tuple(fixed))
        object.__setattr__(self, "members", tuple(members))
        for n in self.fixed:
            if n not in self.nodes:
                raise WingError(f"names an unknown node {n!r}", field="fixed",
                                hint=f"the nodes are {', '.join(names)}")
        for m in self.members:
            self._check_member(m)

    def _check_member(self, m: Member) -> None:
        for n in m.nodes:
            if n not in self.nodes:
                raise WingError(f"member {m.name!r} names an unknown node {n!r}",
                                field=f"members.{m.name}.nodes",
                                hint=f"the nodes are {', '.join(self.nodes)}")
        if m.nodes[0] == m.nodes[1] or self.length(m) == 0.0:
            raise WingError(f"member {m.name!r} has zero length", field=f"members.{m.name}.nodes")
        if not m.active and not (math.isfinite(m.stiffness) and m.stiffness > 0):
            raise WingError(f"member {m.name!r}: stiffness must be > 0 N/mm, got {m.stiffness}",
                            field=f"members.{m.name}.stiffness")

    @property
    def struts(self) -> list:
        """The active members, in order."""
        return [m for m in self.members if m.active]

    @property
    def free_dofs(self) -> tuple:
        """``(node, "dx" | "dy")`` of every free displacement, in node order."""
        return tuple((n, d) for n in self.nodes if n not in self.fixed for d in ("dx", "dy"))

    def length(self, m: Member) -> float:
        (xi, yi), (xj, yj) = self.nodes[m.nodes[0]], self.nodes[m.nodes[1]]
        return math.hypot(xj - xi, yj - yi)

    def direction(self, m: Member) -> np.ndarray:
        """Unit vector from the member's first node to its second."""
        (xi, yi), (xj, yj) = self.nodes[m.nodes[0]], self.nodes[m.nodes[1]]
        return np.array([xj - xi, yj - yi]) / self.length(m)

    def _dof(self) -> dict:
        return {key: i for i, key in enumerate(self.free_dofs)}


def _member_vector(truss: Truss, m: Member, dof: dict) -> np.ndarray:
    """``b`` with ``b' x`` the member's elongation (free displacements only)."""
    b = np.zeros(len(dof))
    e = truss.direction(m)
    for node, sign in ((m.nodes[0], -1.0), (m.nodes[1], 1.0)):
        for axis, d in enumerate(("dx", "dy")):
            if (node, d) in dof:
                b[dof[(node, d)]] += sign * e[axis]
    return b


def direct_stiffness(truss: Truss) -> np.ndarray:
    """The passive stiffness ``K_p`` (N/mm) on the free displacements: ``sum k b b'``.

    Examples
    --------
    >>> t = Truss({"a": (0, 0), "c": (0, 100)}, fixed=["a"],
    ...           members=[Member("ac", ("a", "c"), 50.0)])
    >>> direct_stiffness(t).tolist()
    [[0.0, 0.0], [0.0, 50.0]]
    """
    dof = truss._dof()
    K = np.zeros((len(dof), len(dof)))
    for m in truss.members:
        if not m.active:
            b = _member_vector(truss, m, dof)
            K += m.stiffness * np.outer(b, b)
    return K


def compatibility(truss: Truss) -> np.ndarray:
    """``A`` (free displacements x struts): the struts' elongations are ``A' x``."""
    dof = truss._dof()
    cols = [_member_vector(truss, m, dof) for m in truss.struts]
    return np.column_stack(cols) if cols else np.zeros((len(dof), 0))


@dataclass(frozen=True, eq=False)
class Condensed:
    """The truss condensed onto its struts, at coupling factor 1.

    Attributes
    ----------
    stiffness : (m, m) array
        ``K_c`` (N/mm): the struts' resisting loads ``f = K_c delta`` for elongations
        ``delta`` (mm).
    profile : (2 n_free, m) array
        ``X``: the free displacements ``x = X delta`` (mm per mm).
    struts : tuple of str
    free_dofs : tuple of (node, "dx" | "dy")
    """

    stiffness: np.ndarray
    profile: np.ndarray
    struts: tuple
    free_dofs: tuple

    def at(self, coupling: float) -> np.ndarray:
        """``K_c`` at the coupling factor ``alpha`` (``alpha K_c``; zero at 0).

        Examples
        --------
        >>> c = Condensed(np.array([[2.0]]), np.zeros((2, 1)), ("B",), ())
        >>> c.at(0.5).tolist(), c.at(0.0).tolist()
        ([[1.0]], [[0.0]])
        """
        if not (math.isfinite(coupling) and coupling >= 0):
            raise WingError(f"must be a finite number >= 0, got {coupling}", field="--coupling")
        return coupling * self.stiffness


def condense(truss: Truss) -> Condensed:
    """Condense the truss onto its struts by the KKT system (see the module docstring).

    Raises
    ------
    WingError
        A mechanism (a motion no member resists with every elongation held: the nodes that
        move are named), or struts whose elongations are not independent.

    Examples
    --------
    A node held by a vertical member (50 N/mm) and a horizontal one (30 N/mm), moved along
    the diagonal by a strut: ``K_c = 2 / (1/50 + 1/30) = 37.5`` N/mm.

    >>> t = Truss({"a": (0, 0), "b": (100, 0), "c": (0, 100), "d": (100, 100)},
    ...           fixed=["a", "b", "d"],
    ...           members=[Member("ac", ("a", "c"), 50.0), Member("cd", ("c", "d"), 30.0),
    ...                    Member("B", ("b", "c"))])
    >>> round(float(condense(t).stiffness[0, 0]), 9)
    37.5
    """
    Kp, A = direct_stiffness(truss), compatibility(truss)
    n, m = A.shape
    M = np.block([[Kp, A], [A.T, np.zeros((m, m))]])
    scale = max(float(np.abs(M).max()), 1e-300)
    U, sv, Vt = np.linalg.svd(M / scale)
    if n + m and sv[-1] < MECHANISM_TOLERANCE * sv[0]:
        _refuse_singular(truss, Vt[-1], n)
    # the struts' columns of M^-1, from the same decomposition: M = scale U diag(sv) Vt
    sol = Vt.T @ (U.T[:, n:] / sv[:, None]) / scale
    Kc = -sol[n:]
    return Condensed(stiffness=0.5 * (Kc + Kc.T), profile=sol[:n], struts=tuple(
        s.name for s in truss.struts), free_dofs=truss.free_dofs)


def _refuse_singular(truss: Truss, null: np.ndarray, n: int):
    x = null[:n]
    if np.abs(x).max() <= 1e-6 * max(np.abs(null).max(), 1e-300):
        names = [s.name for s, v in zip(truss.struts, null[n:]) if abs(v) > 1e-6]
        raise WingError(f"the struts {', '.join(names)} are not independent: their elongations "
                        "cannot all be set at once", field="members",
                        hint="remove a redundant strut or make it a passive member")
    mag = np.hypot(x[0::2], x[1::2])
    nodes = [k[0] for k in truss.free_dofs[0::2]]
    moving = [nodes[i] for i in np.argsort(-mag) if mag[i] > 0.1 * mag.max()]
    raise WingError(f"the truss is a mechanism: nodes {', '.join(moving)} can move with every "
                    "elongation held and no member resisting", field="members",
                    hint="add a member or a skin spring that braces those nodes, or fix one")
