r"""The wing with masses: the truss's own modes as states, and the inertia the struts feel.

Units: displacements in mm, forces in N, stiffnesses in N/mm, masses in kg, so a mass ``m``
resists an acceleration ``a`` (mm/s²) with ``1e-3 m a`` N.

**Equations.** With node masses ``M`` (on both displacements of each massed node) and the
passive stiffness ``K_p`` on the free displacements ``x``, the struts' elongations
``delta = A' x`` imposed and their axial loads ``mu`` (Lagrange multipliers)::

    M x'' + D x' + K_p x + A mu = 0,        A' x = delta

Write ``x = X delta + Z q``: ``X`` is the quasi-static profile of
:func:`~atbmw_tool.wing.truss.condense` (``A' X = I``, ``Z' K_p X = 0``) and ``Z`` a basis of the
motions with every elongation held (``A' Z = 0``). The damping is stiffness-proportional,
``D = beta K_p``, with ``beta = 2 zeta / omega_1``: the truss's first internal mode (every
strut held) has the modal ratio ``zeta`` (the spec's ``damping``), a higher mode ``k`` the
ratio ``zeta omega_k / omega_1``. Then ``Z' D X = 0`` and, in the internal modes ``q = Phi
eta`` (``Phi' Z' K_p Z Phi = I``, ``Phi' Z' M Z Phi = Lambda = diag(1 / omega_k^2)``; a
massless internal motion is static and, unforced, stays at rest)::

    Lambda eta'' + alpha (beta eta' + eta) = -G delta''            (G = Phi' Z' M X)
    f = -mu = alpha K_c (delta + beta delta') + M_s delta'' - alpha G' Lambda^-1 (beta eta' + eta)

with ``M_s = X' M X - G' Lambda^-1 G`` (positive semi-definite) the mass the struts carry
directly (``Lambda``, ``Phi``, ``G`` and ``M_s`` at ``alpha = 1``; ``alpha`` scales the
stiffnesses, not the masses). ``f`` is the load with which the truss resists the elongations,
fed back at each actuator's input as in the quasi-static wing: ``v = u - Gf^-1 f`` (``Gf =
diag`` of the force gains). ``omega_k`` scales with ``sqrt(alpha)``, and ``beta`` with it so that the first mode
keeps the ratio ``zeta``; ``alpha = 0`` is the limit of no truss at all, masses included.

**The algebraic loop.** ``f`` holds ``delta''``, which holds the actuator's input ``v`` when
its model has relative degree 2 (``C B = 0``): ``delta'' = C A^2 x_a + C A B v``. So
``v = u - Gf^-1 (... + M_s H v + beta K_c H_1 v)`` (``H = diag(C_i A_i B_i)``, ``H_1 = diag(C_i
B_i)``: the damping's ``delta'``), well posed when ``I + Gf^-1 (M_s H + beta K_c H_1)`` is
invertible, which holds whenever every ``C_i A_i B_i / g_i >= 0`` and ``C_i B_i / g_i >= 0``
(the matrix is then similar to ``I`` plus a positive semi-definite one). An actuator of relative degree 1 (its
stroke follows the voltage at once, ``C B != 0``) cannot drive a strut that carries mass: the
plant would need ``u'``, and it is refused.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import block_diag, null_space

from ..errors import WingError
from ..lti.systems import LTISystem
from .truss import compatibility, direct_stiffness

__all__ = ["TrussModes", "truss_modes", "massed_plant", "MASS_UNIT"]

#: N per (kg mm/s²).
MASS_UNIT = 1e-3


class TrussModes:
    """The truss's internal modes and the inertia at its struts, at coupling factor 1.

    Attributes
    ----------
    struts_mass : (m, m) array
        ``M_s`` (N s²/mm): the mass the struts carry directly.
    G : (n_d, m) array
        The modes' forcing by the struts' accelerations.
    lam : (n_d,) array
        ``1 / omega_k^2`` (s²) at ``alpha = 1``, ascending frequency.
    shapes : (2 n_free, n_d) array
        ``Z Phi``: the free displacements of each mode (mm per unit of ``eta``).
    """

    def __init__(self, struts_mass, G, lam, shapes):
        self.struts_mass, self.G, self.lam, self.shapes = struts_mass, G, lam, shapes

    @property
    def frequencies(self) -> np.ndarray:
        """``omega_k`` (rad/s) at ``alpha = 1``."""
        return 1.0 / np.sqrt(self.lam)


def _mass_matrix(truss, masses: dict) -> np.ndarray:
    dofs = truss.free_dofs
    diag = np.zeros(len(dofs))
    for node, kg in masses.items():
        if node not in truss.nodes:
            raise WingError(f"names an unknown node {node!r}", field=f"masses.{node}")
        if node in truss.fixed:
            raise WingError(f"node {node!r} is fixed: its mass moves nothing", field=f"masses.{node}",
                            hint="give masses at free nodes only")
        for k, (n, _) in enumerate(dofs):
            if n == node:
                diag[k] = MASS_UNIT * float(kg)
    return np.diag(diag)


def truss_modes(truss, condensed, masses: dict) -> TrussModes:
    """The modes of the truss with every elongation held, and ``M_s`` and ``G`` (module docstring).

    Examples
    --------
    A 1 kg node held by a vertical 50 N/mm member and a diagonal strut: with the strut held,
    the node swings across it against the member's 50 / 2 = 25 N/mm, so one mode at
    ``sqrt(25 / 1e-3) = 158.1`` rad/s.

    >>> from atbmw_tool.wing.truss import Member, Truss, condense
    >>> t = Truss({"a": (0, 0), "b": (100, 0), "c": (0, 100)}, fixed=["a", "b"],
    ...           members=[Member("ac", ("a", "c"), 50.0), Member("B", ("b", "c"))])
    >>> m = truss_modes(t, condense(t), {"c": 1.0})
    >>> m.frequencies.round(1).tolist()
    [158.1]
    """
    M = _mass_matrix(truss, masses)
    Kp, A = direct_stiffness(truss), compatibility(truss)
    X = condensed.profile
    Z = null_space(A.T) if A.size else np.eye(Kp.shape[0])
    if Z.shape[1] == 0:
        return TrussModes(X.T @ M @ X, np.zeros((0, X.shape[1])), np.zeros(0), np.zeros((X.shape[0], 0)))
    Kq, Mq = Z.T @ Kp @ Z, Z.T @ M @ Z
    L = np.linalg.cholesky(0.5 * (Kq + Kq.T))
    Li = np.linalg.inv(L)
    mu, V = np.linalg.eigh(Li @ Mq @ Li.T)
    dynamic = mu > 1e-12 * max(float(mu.max(initial=0.0)), 1e-300)
    Phi = Li.T @ V[:, dynamic]
    lam = mu[dynamic]
    order = np.argsort(-lam)  # ascending frequency
    Phi, lam = Phi[:, order], lam[order]
    G = Phi.T @ Z.T @ M @ X
    Ms = X.T @ M @ X - G.T @ (G / lam[:, None])
    return TrussModes(0.5 * (Ms + Ms.T), G, lam, Z @ Phi)


def _relative_degree_two(names, actuators, carries):
    for j, n in enumerate(names):
        a = actuators[n]
        cb = float((a.C @ a.B).item())
        if carries[j] and abs(cb) > 1e-12 * (np.abs(a.C).max() * np.abs(a.B).max()):
            raise WingError(f"strut {n!r} carries mass, and its actuator's stroke follows the "
                            f"voltage at once (C B = {cb:.4g}, relative degree 1): it cannot drive "
                            "a mass", field=f"members.{n}.actuator",
                            hint="give a model of relative degree 2 (a force or a velocity drive "
                                 "behind the stroke), or leave the masses out")


def massed_plant(condensed, modes: TrussModes, actuators: dict, force_gains: dict,
                 coupling: float, damping: float) -> LTISystem:
    """The wing's MIMO plant with the truss's inertia (module docstring), at ``coupling``.

    States: the actuators' (strut order), then the modes' ``eta`` and ``eta'``. Outputs: the
    strokes, then the profile ``X delta + Z Phi eta``.
    """
    names = list(condensed.struts)
    acts = [actuators[n] for n in names]
    m = len(names)
    Ms, G = modes.struts_mass, modes.G
    carries = np.abs(Ms).sum(axis=1) + np.abs(G).sum(axis=0) > 0
    _relative_degree_two(names, actuators, carries)
    alpha = float(coupling)
    lam = modes.lam  # at alpha = 1: the modes' stiffness scales with alpha, their mass does not
    nd = lam.size
    beta = 2.0 * damping * np.sqrt(lam[0] / alpha) if nd else 0.0  # omega_1 ~ sqrt(alpha)
    Kc = alpha * condensed.stiffness
    Aa, Ba, Ca = (block_diag(*(getattr(a, key) for a in acts)) for key in ("A", "B", "C"))
    n_a = Aa.shape[0]
    CA, CA2 = Ca @ Aa, Ca @ Aa @ Aa
    H = np.diag([float((a.C @ a.A @ a.B).item()) for a in acts])    # delta'' from v
    H1 = np.diag([float((a.C @ a.B).item()) for a in acts])         # delta' from v
    Gf_inv = np.diag([1.0 / force_gains[n] for n in names])
    W = np.linalg.inv(np.eye(m) + Gf_inv @ (Ms @ H + beta * Kc @ H1))
    Gl = G.T / lam if nd else np.zeros((m, 0))      # G' Lambda^-1
    # f = Fx x + Fe eta + Fd eta' + (Ms H + beta Kc H1) v ;  v = W (u - Gf^-1 (Fx x + ...))
    Fx = Kc @ Ca + beta * Kc @ CA + Ms @ CA2
    Fe, Fd = -alpha * Gl, -alpha * beta * Gl
    Vz = -W @ Gf_inv @ np.hstack([Fx, Fe, Fd])       # v = Vz z + W u
    n = n_a + 2 * nd
    A = np.zeros((n, n))
    B = np.zeros((n, m))
    A[:n_a] = np.hstack([Aa, np.zeros((n_a, 2 * nd))]) + Ba @ Vz
    B[:n_a] = Ba @ W
    if nd:
        A[n_a:n_a + nd, n_a + nd:] = np.eye(nd)
        acc = np.hstack([CA2, np.zeros((m, 2 * nd))]) + H @ Vz   # delta'' = acc z + H W u
        A[n_a + nd:] = -(alpha * np.hstack([np.zeros((nd, n_a)), np.eye(nd), beta * np.eye(nd)])
                         + G @ acc) / lam[:, None]
        B[n_a + nd:] = -(G @ H @ W) / lam[:, None]
    C = np.hstack([Ca, np.zeros((m, 2 * nd))])
    prof = np.hstack([condensed.profile @ Ca, modes.shapes, np.zeros((modes.shapes.shape[0], nd))])
    outs = tuple(names) + tuple(f"profile.{node}.{d}" for node, d in condensed.free_dofs)
    states = tuple(f"{nm}.x{k + 1}" for nm, a in zip(names, acts) for k in range(a.n_states)) + \
        tuple(f"mode{k + 1}" for k in range(nd)) + tuple(f"mode{k + 1}.rate" for k in range(nd))
    return LTISystem(A, B, np.vstack([C, prof]), np.zeros((C.shape[0] + prof.shape[0], m)), None,
                     tuple(f"u.{nm}" for nm in names), outs, states)
