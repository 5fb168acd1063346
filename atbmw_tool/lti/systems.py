"""State-space systems with named channels, continuous or discrete, p x m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from .discretize import zoh
from .freqresp import evaluation_points, frequency_response

__all__ = ["LTISystem", "frozen_array"]


def frozen_array(a) -> np.ndarray:
    """A read-only float copy of ``a``, so that a frozen object holding it stays frozen."""
    a = np.array(a, dtype=float, copy=True)
    a.setflags(write=False)
    return a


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
            object.__setattr__(self, key, frozen_array(getattr(self, key)))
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
        return frequency_response(self.A, self.B, self.C, self.D, evaluation_points(w, self.dt))
