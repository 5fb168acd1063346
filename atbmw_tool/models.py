"""Frozen dataclasses shared by the numerics: models, gains and results.

Arrays held by these objects are made read-only so a frozen object stays frozen.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import DesignError
from .linalg import as_matrix

__all__ = ["Signal", "StateSpaceModel"]


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Signal:
    """Name and unit of one input or output channel."""

    name: str
    unit: str


@dataclass(frozen=True, eq=False)
class StateSpaceModel:
    """A linear time-invariant model ``x' = A x + B u``, ``y = C x + D u``.

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array
    C : (p, n) array
    D : (p, m) array, optional (zeros by default)
    dt : float or None
        ``None`` for continuous time, the sample time in seconds for discrete time.
    name : str, optional
    input : Signal
        Name and unit of the input (default ``u`` in ``V``).
    output : Signal
        Name and unit of the output (default ``y`` in ``mm``).
    u0, y0 : float
        Operating point of a linearization: the model maps ``u - u0`` to ``y - y0``
        (both 0 for a model identified around zero).

    Examples
    --------
    Actuator B of the paper, Category I (Table I): a pole just right of the origin.

    >>> import atbmw_tool as at
    >>> model = at.StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    >>> model.n_states, model.is_siso, bool(model.poles.real.max() > 0)
    (2, True, True)
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray | None = None
    dt: float | None = None
    name: str | None = None
    input: Signal = field(default_factory=lambda: Signal("u", "V"))
    output: Signal = field(default_factory=lambda: Signal("y", "mm"))
    u0: float = 0.0
    y0: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.u0) and np.isfinite(self.y0)):
            raise DesignError("operating point must be finite", field="operating_point")
        A = as_matrix("A", self.A)
        n = A.shape[0]
        if A.shape != (n, n):
            raise DesignError(f"A must be square, got {A.shape}", field="A")
        if n == 0:
            raise DesignError("A must have at least one state", field="A")
        B = as_matrix("B", self.B, (n, None))
        C = as_matrix("C", self.C, (None, n))
        D = (np.zeros((C.shape[0], B.shape[1])) if self.D is None
             else as_matrix("D", self.D, (C.shape[0], B.shape[1])))
        if self.dt is not None and not (np.isfinite(self.dt) and self.dt > 0):
            raise DesignError(f"dt must be a positive number of seconds, got {self.dt}", field="dt")
        for key, val in (("A", A), ("B", B), ("C", C), ("D", D)):
            object.__setattr__(self, key, _frozen(val))

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C.shape[0]

    @property
    def is_siso(self) -> bool:
        return self.n_inputs == 1 and self.n_outputs == 1

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of A, sorted."""
        return np.sort_complex(np.linalg.eigvals(self.A))

    def frequency_response(self, w: np.ndarray) -> np.ndarray:
        """Complex response at angular frequencies ``w`` (rad/s), shape ``(len(w), p, m)``.

        Continuous models are evaluated at ``s = jw``; discrete ones at ``z = exp(jw dt)``.
        """
        w = np.asarray(w, dtype=float).ravel()
        s = np.exp(1j * w * self.dt) if self.dt else 1j * w
        return evaluate_transfer(self.A, self.B, self.C, self.D, s)

    def dcgain(self) -> np.ndarray:
        """Static gain ``C (-A)^-1 B + D`` (or its discrete analogue), ``(p, m)``."""
        s0 = np.array([1.0 if self.dt else 0.0])
        return evaluate_transfer(self.A, self.B, self.C, self.D, s0)[0].real

    def to_control(self):
        """The model as a python-control ``StateSpace``."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, self.dt if self.dt else 0,
                          inputs=[self.input.name], outputs=[self.output.name],
                          name=self.name or None)

    def replace(self, **changes) -> "StateSpaceModel":
        from dataclasses import replace

        return replace(self, **changes)


def evaluate_transfer(A, B, C, D, s) -> np.ndarray:
    """``C (sI - A)^-1 B + D`` at each complex point of ``s``; shape ``(len(s), p, m)``.

    Uses a Hessenberg reduction once, so many frequencies cost O(n^2) each. The points
    are solved in stacked blocks (one LAPACK solve per point, as a loop would, so the
    values are the loop's to the bit, 5-18x faster); a block with a singular point is
    redone point by point, and that point is ``inf``.
    """
    import scipy.linalg as sla

    s = np.atleast_1d(np.asarray(s, dtype=complex))
    H, Q = sla.hessenberg(A, calc_q=True)
    Bq = Q.T @ B
    Cq = C @ Q
    n = A.shape[0]
    out = np.empty((s.size, C.shape[0], B.shape[1]), dtype=complex)
    eye = np.eye(n)
    for k0 in range(0, s.size, _TRANSFER_BLOCK):
        sk = s[k0:k0 + _TRANSFER_BLOCK]
        try:
            X = np.linalg.solve(sk[:, None, None] * eye - H, np.broadcast_to(Bq, (sk.size,) + Bq.shape))
            out[k0:k0 + sk.size] = Cq @ X + D
        except np.linalg.LinAlgError:
            for k in range(k0, k0 + sk.size):
                try:
                    out[k] = Cq @ np.linalg.solve(s[k] * eye - H, Bq) + D
                except np.linalg.LinAlgError:
                    out[k] = np.inf
    return out


#: Frequency points per stacked solve of :func:`evaluate_transfer` (bounds its memory).
_TRANSFER_BLOCK = 2048


@dataclass(frozen=True, eq=False)
class LTISystem:
    """A multi-input multi-output LTI system with named channels.

    Used for controllers, whose inputs are ``(r, y)`` and outputs ``(u, u_c, d_e_hat)``.

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array
    C : (p, n) array
    D : (p, m) array
    dt : float or None
        ``None`` for continuous time.
    input_names, output_names, state_names : tuple of str
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float | None
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    state_names: tuple[str, ...]

    def __post_init__(self) -> None:
        for key in ("A", "B", "C", "D"):
            object.__setattr__(self, key, _frozen(getattr(self, key)))
        n, m, p = self.A.shape[0], self.B.shape[1], self.C.shape[0]
        if (self.A.shape != (n, n) or self.B.shape != (n, m) or self.C.shape != (p, n)
                or self.D.shape != (p, m) or len(self.input_names) != m
                or len(self.output_names) != p or len(self.state_names) != n):
            raise DesignError("inconsistent LTI system dimensions")

    def discretize(self, dt: float) -> "LTISystem":
        """Exact zero-order-hold discretization (inputs held over each sample)."""
        from dataclasses import replace

        if self.dt is not None:
            raise DesignError("system is already discrete")
        Ad, Bd = zoh(self.A, self.B, dt)
        return replace(self, A=Ad, B=Bd, dt=float(dt))

    def to_control(self):
        """The system as a python-control ``StateSpace`` with named signals."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, self.dt if self.dt else 0,
                          inputs=list(self.input_names), outputs=list(self.output_names),
                          states=list(self.state_names))

    def frequency_response(self, w: np.ndarray) -> np.ndarray:
        """Complex response ``(len(w), p, m)`` at angular frequencies ``w``."""
        w = np.asarray(w, dtype=float).ravel()
        s = np.exp(1j * w * self.dt) if self.dt else 1j * w
        return evaluate_transfer(self.A, self.B, self.C, self.D, s)


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretization ``(exp(A dt), int_0^dt exp(A s) ds B)`` by one block expm."""
    import scipy.linalg as sla

    if not (np.isfinite(dt) and dt > 0):
        raise DesignError(f"dt must be a positive sample time in seconds, got {dt}", field="dt")
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = sla.expm(M * dt)
    return E[:n, :n], E[:n, n:]


def require_siso_continuous(model, what: str, *, error=DesignError, strictly_proper: bool = False,
                            field: str | None = None) -> StateSpaceModel:
    """Check ``model`` is a continuous-time SISO :class:`StateSpaceModel` for ``what``.

    ``what`` completes the messages ("the design", "tuning", "loop margins"); ``error`` is
    the exception class to raise.
    """
    if not isinstance(model, StateSpaceModel):
        raise error(f"{what} needs a state-space model, got {type(model).__name__}", field=field)
    if model.dt is not None:
        raise error(f"{what} needs a continuous-time model (domain: continuous)", field="domain",
                    hint="convert the model with d2c first")
    if not model.is_siso:
        raise error(f"{what} supports single-input single-output models; this one has "
                    f"{model.n_inputs} inputs and {model.n_outputs} outputs", field="B")
    if strictly_proper and np.any(model.D):
        raise error(f"{what} needs a strictly proper model (D = 0)", field="D")
    return model
