"""Design weights of the UIE-integrated LQG, with their documented defaults.

Defaults (chosen to follow the pattern that regenerates the paper's Table II):

* ``lqi.q``: ``Q = blkdiag(300 C'C, 9e-4 I)`` over ``[x; x_w]``, ``lqi.r = 1``.
* ``kalman.qn = 5e4`` on every state (G = I), ``kalman.rn = 1``.
* ``uie.qd = 1e9`` (``Q_d = qd I``), ``uie.rd = 1``, ``uie.tau = 0.01`` s.

Every weight accepts a scalar (times the identity, where that makes sense), a
list (a diagonal) or a nested list (a full matrix).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import DesignError
from ..linalg import weight_matrix
from .uie import LowPassFilter

__all__ = ["LqiWeights", "KalmanWeights", "UieWeights", "DesignConfig", "ResolvedWeights"]

DEFAULT_Q_OUTPUT = 300.0
DEFAULT_Q_INTEGRAL = 9e-4
DEFAULT_QN = 5e4
DEFAULT_QD = 1e9
DEFAULT_TAU = 0.01


def _freeze(value, name: str):
    try:
        if value is None or np.isscalar(value):
            return None if value is None else float(value)
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise DesignError(f"{name} must be a number, a list of numbers or a rectangular matrix, "
                          f"got {value!r:.80}", field=name) from None
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class LqiWeights:
    """``Q`` over ``[x; x_w]`` (None: the default) and ``R`` of the integral-action LQR."""

    q: object = None
    r: object = 1.0

    def __post_init__(self):
        object.__setattr__(self, "q", _freeze(self.q, "lqi.q"))
        object.__setattr__(self, "r", _freeze(self.r, "lqi.r"))


@dataclass(frozen=True, eq=False)
class KalmanWeights:
    """Process-noise ``Qn`` (every state, G = I) and measurement-noise ``Rn``."""

    qn: object = DEFAULT_QN
    rn: object = 1.0

    def __post_init__(self):
        object.__setattr__(self, "qn", _freeze(self.qn, "kalman.qn"))
        object.__setattr__(self, "rn", _freeze(self.rn, "kalman.rn"))


@dataclass(frozen=True, eq=False)
class UieWeights:
    """``Q_d``, ``R_d`` of the dual LQR and the UIE filter (``tau`` or a general filter)."""

    qd: object = DEFAULT_QD
    rd: object = 1.0
    tau: float | None = DEFAULT_TAU
    filter: LowPassFilter | None = None

    def __post_init__(self):
        object.__setattr__(self, "qd", _freeze(self.qd, "uie.qd"))
        object.__setattr__(self, "rd", _freeze(self.rd, "uie.rd"))
        if self.filter is None and self.tau is None:
            raise DesignError("the UIE needs a filter: give uie.tau or uie.filter", field="uie")

    def make_filter(self) -> LowPassFilter:
        return self.filter if self.filter is not None else LowPassFilter.first_order(self.tau)


@dataclass(frozen=True, eq=False)
class ResolvedWeights:
    """Weights as matrices sized for one model."""

    Q: np.ndarray
    R: np.ndarray
    Qn: np.ndarray
    Rn: np.ndarray
    Qd: np.ndarray
    Rd: np.ndarray
    filter: LowPassFilter


def _positive_definite(name: str, M: np.ndarray) -> np.ndarray:
    if np.linalg.eigvalsh(M).min() <= 0:
        raise DesignError("must be positive definite (all weights > 0)", field=name,
                          hint=f"give {name.split('.')[-1]} > 0")
    return M


@dataclass(frozen=True, eq=False)
class DesignConfig:
    """All weights of one UIE-LQG design.

    Parameters
    ----------
    lqi : LqiWeights
        ``Q`` over ``[x; x_w]`` and ``R`` of the integral-action LQR.
    kalman : KalmanWeights
        Process and measurement noise intensities of the Kalman filter.
    uie : UieWeights
        ``Q_d``, ``R_d`` of the dual LQR of the unknown-input estimator and its filter.

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.design import LqiWeights, UieWeights
    >>> cfg = at.DesignConfig(lqi=LqiWeights(q=[350, 0, 9e-4]), uie=UieWeights(qd=2e8))
    >>> w = cfg.resolve(2, C=np.array([[1.0, 0.0]]))
    >>> w.Q.diagonal().tolist(), float(w.Qd[0, 0])
    ([350.0, 0.0, 0.0009], 200000000.0)
    """

    lqi: LqiWeights = field(default_factory=LqiWeights)
    kalman: KalmanWeights = field(default_factory=KalmanWeights)
    uie: UieWeights = field(default_factory=UieWeights)

    def resolve(self, n: int, C: np.ndarray) -> ResolvedWeights:
        """Matrices for a model with ``n`` states and output matrix ``C`` (p, n)."""
        p = C.shape[0]
        m = 1
        if self.lqi.q is None:
            Q = np.zeros((n + p, n + p))
            Q[:n, :n] = DEFAULT_Q_OUTPUT * C.T @ C
            Q[n:, n:] = DEFAULT_Q_INTEGRAL * np.eye(p)
        else:
            q = np.asarray(self.lqi.q)
            if q.ndim == 0:
                raise DesignError("must be a list (diagonal) or a matrix over [x; x_w]",
                                  field="lqi.q")
            Q = weight_matrix("lqi.q", q, n + p)
        R = _positive_definite("lqi.r", weight_matrix("lqi.r", self.lqi.r, m))
        Qn = _positive_definite("kalman.qn", weight_matrix("kalman.qn", self.kalman.qn, n))
        Rn = _positive_definite("kalman.rn", weight_matrix("kalman.rn", self.kalman.rn, p))
        Qd = _positive_definite("uie.qd", weight_matrix("uie.qd", self.uie.qd, n))
        Rd = _positive_definite("uie.rd", weight_matrix("uie.rd", self.uie.rd, p))
        if np.all(np.diag(Q)[:n] == 0) and not np.any(Q[:n, :n]):
            raise DesignError("puts no weight on the plant states", field="lqi.q")
        return ResolvedWeights(Q=Q, R=R, Qn=Qn, Rn=Rn, Qd=Qd, Rd=Rd,
                               filter=self.uie.make_filter())
