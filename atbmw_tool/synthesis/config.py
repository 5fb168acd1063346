"""Design weights of the UIE-integrated LQG, with their documented defaults.

The defaults do not depend on the output unit nor on the state coordinates: the same
transfer function in any minimal realization, with its output in mm or in m, gives
the same closed loop (``r -> y`` and the loop broken at the plant input). They are
built from invariant quantities only:

* a reference frequency ``w0`` (``frequency``; default: the largest plant-pole
  magnitude, 1 rad/s when every pole is at the origin) and the plant gain
  ``g0 = |G(j w0)|`` there (an output unit per input unit);
* **LQI (Bryson's rule)**: ``Q = (output_weight / g0^2) blkdiag(C'C, (integral_ratio w0)^2)``
  over ``[x; x_w]``, ``R = r`` — the output is weighed against ``y_max = g0`` per unit
  input, and ``x_w = int(r - y)`` against ``y_max / (integral_ratio w0)``;
* **Kalman**: process noise entering through ``B`` (``G = B``),
  ``Qn = noise_ratio rn / g0^2``, ``Rn = rn``;
* **UIE**: ``Q_d = (qd_ratio rd / g0^2) B B'`` (the unknown input enters through ``B``),
  ``R_d = rd``, filter ``tau = tau_ratio / w0``; ``K_d`` is the coordinate-free
  projection ``(B' W B)^-1 B' W K_v'`` with ``W = P^-1``, the inverse of the Kalman
  error covariance (``P`` maps like a covariance, so ``W`` like a quadratic form on
  states, and ``K_d`` is the same in every realization).

Explicit weights keep their meaning (the paper's): ``lqi.q`` over ``[x; x_w]``,
``kalman.qn`` on every state (``G = I``), ``uie.qd`` per state and ``K_d = pinv(B) K_v'``.
``uie.projection`` (``"pinv"`` or ``"invariant"``) overrides the choice of ``K_d``;
by default it is ``"pinv"`` when ``uie.qd`` is given and ``"invariant"`` otherwise.

Every explicit weight accepts a scalar (times the identity, where that makes sense), a
list (a diagonal) or a nested list (a full matrix).

Examples
--------
>>> import numpy as np
>>> cfg = DesignConfig()
>>> w = cfg.resolve(np.array([[0.0, 1.0], [0.0, -50.0]]), np.array([[0.0], [2000.0]]),
...                 np.array([[1.0, 0.0]]))
>>> round(w.frequency, 6), w.projection, round(w.filter.tau, 6)
(50.0, 'invariant', 0.002)
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ..errors import DesignError
from ..linalg import weight_matrix
from ..lti.freqresp import siso_response
from .uie import LowPassFilter

__all__ = ["LqiWeights", "KalmanWeights", "UieWeights", "DesignConfig", "ResolvedWeights",
           "reference_frequency", "PROJECTIONS"]

#: Default knobs of the invariant design (see the module docstring).
DEFAULT_OUTPUT_WEIGHT = 0.25
DEFAULT_INTEGRAL_RATIO = 0.1
DEFAULT_NOISE_RATIO = 1000.0
DEFAULT_QD_RATIO = 10.0
DEFAULT_TAU_RATIO = 0.1
#: How ``K_d`` is obtained from the dual-LQR gain ``K_v'``.
PROJECTIONS = ("pinv", "invariant")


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


def _positive(value, name: str, default: float) -> float:
    value = default if value is None else value
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise DesignError(f"must be a positive number, got {value!r:.40}", field=name) from None
    if not (np.isfinite(value) and value > 0):
        raise DesignError(f"must be a positive number, got {value}", field=name)
    return value


def _check_block(weights, block: str) -> None:
    """Freeze the explicit weights of a block and check its knobs (the positive numbers
    beside an explicit weight; None is the default), by the fields' ``spec`` metadata."""
    for f in fields(weights):
        value, name = getattr(weights, f.name), f"{block}.{f.name}"
        if f.metadata.get("spec") in ("diagonal", "weight", "scalar_or_matrix"):
            object.__setattr__(weights, f.name, _freeze(value, name))
        elif f.metadata.get("unless") and f.metadata.get("spec") == "positive":
            object.__setattr__(weights, f.name, _positive(value, name, f.default))


@dataclass(frozen=True, eq=False)
class LqiWeights:
    """Integral-action LQR weights.

    Parameters
    ----------
    q : None, (n + 1,) or (n + 1, n + 1) array_like
        Explicit ``Q`` over ``[x; x_w]``; None: Bryson-scaled from the two knobs below.
    r : float or (1, 1) array_like
        ``R``.
    output_weight : float
        Weight on ``(y / g0)^2`` (invariant default only).
    integral_ratio : float
        Corner of the integral weight as a fraction of ``w0`` (invariant default only).

    Examples
    --------
    >>> LqiWeights(output_weight=2.0).output_weight
    2.0
    """

    # metadata: each weight's spec form; a knob is not written beside its explicit weight
    q: object = field(default=None, metadata={"spec": "diagonal"})
    r: object = field(default=1.0, metadata={"spec": "scalar_or_matrix"})
    output_weight: float = field(default=DEFAULT_OUTPUT_WEIGHT,
                                 metadata={"spec": "positive", "unless": ("q",)})
    integral_ratio: float = field(default=DEFAULT_INTEGRAL_RATIO,
                                  metadata={"spec": "positive", "unless": ("q",)})

    def __post_init__(self):
        _check_block(self, "lqi")


@dataclass(frozen=True, eq=False)
class KalmanWeights:
    """Kalman observer weights.

    Parameters
    ----------
    qn : None, float, (n,) or (n, n) array_like
        Explicit process noise on every state (``G = I``); None: noise through ``B``
        of intensity ``noise_ratio rn / g0^2``.
    rn : float or (1, 1) array_like
        Measurement-noise intensity.
    noise_ratio : float
        Process-to-measurement noise ratio in plant-gain units (invariant default only).

    Examples
    --------
    >>> KalmanWeights(qn=5e4).qn
    50000.0
    """

    qn: object = field(default=None, metadata={"spec": "weight"})
    rn: object = field(default=1.0, metadata={"spec": "scalar_or_matrix"})
    noise_ratio: float = field(default=DEFAULT_NOISE_RATIO,
                               metadata={"spec": "positive", "unless": ("qn",)})

    def __post_init__(self):
        _check_block(self, "kalman")


@dataclass(frozen=True, eq=False)
class UieWeights:
    """Dual-LQR weights of the UIE and its filter.

    Parameters
    ----------
    qd : None, float, (n,) or (n, n) array_like
        Explicit ``Q_d`` per state; None: ``(qd_ratio rd / g0^2) B B'``.
    rd : float or (1, 1) array_like
        ``R_d``.
    tau : float, optional
        Filter time constant (s) of ``1/(tau s + 1)``; None: ``tau_ratio / w0``.
    filter : LowPassFilter, optional
        A general filter instead of ``tau``.
    qd_ratio, tau_ratio : float
        Knobs of the invariant default.
    projection : {"pinv", "invariant"}, optional
        How ``K_d`` is fitted to ``K_v'``; None: ``"pinv"`` with an explicit ``qd``,
        ``"invariant"`` otherwise.

    Examples
    --------
    >>> UieWeights(qd=2e8, tau=0.01).make_filter(1.0).tau
    0.01
    """

    qd: object = field(default=None, metadata={"spec": "weight"})
    rd: object = field(default=1.0, metadata={"spec": "scalar_or_matrix"})
    tau: float | None = field(default=None, metadata={"spec": "positive"})
    filter: LowPassFilter | None = None
    qd_ratio: float = field(default=DEFAULT_QD_RATIO,
                            metadata={"spec": "positive", "unless": ("qd",)})
    tau_ratio: float = field(default=DEFAULT_TAU_RATIO,
                             metadata={"spec": "positive", "unless": ("tau", "filter")})
    projection: str | None = field(default=None, metadata={
        "choices": PROJECTIONS, "written_as": "resolved_projection"})

    def __post_init__(self):
        _check_block(self, "uie")
        if self.projection is not None and self.projection not in PROJECTIONS:
            raise DesignError(f"must be one of {', '.join(PROJECTIONS)}, got {self.projection!r}",
                              field="uie.projection")
        if self.filter is not None and self.tau is not None:
            raise DesignError("give either uie.tau or uie.filter, not both", field="uie")

    def make_filter(self, frequency: float) -> LowPassFilter:
        """The filter ``G_f``; ``frequency`` is ``w0`` (rad/s) for the relative ``tau``."""
        if self.filter is not None:
            return self.filter
        tau = self.tau if self.tau is not None else self.tau_ratio / frequency
        return LowPassFilter.first_order(tau)

    @property
    def resolved_projection(self) -> str:
        """``"pinv"`` or ``"invariant"`` (see ``projection``)."""
        if self.projection is not None:
            return self.projection
        return "invariant" if self.qd is None else "pinv"


@dataclass(frozen=True, eq=False)
class ResolvedWeights:
    """Weights as matrices sized for one model (``G`` is the process-noise input)."""

    Q: np.ndarray
    R: np.ndarray
    Qn: np.ndarray
    Rn: np.ndarray
    G: np.ndarray
    Qd: np.ndarray
    Rd: np.ndarray
    filter: LowPassFilter
    projection: str
    frequency: float
    plant_gain: float


def _positive_definite(name: str, M: np.ndarray) -> np.ndarray:
    if np.linalg.eigvalsh(M).min() <= 0:
        raise DesignError("must be positive definite (all weights > 0)", field=name,
                          hint=f"give {name.split('.')[-1]} > 0")
    return M


def reference_frequency(A: np.ndarray, B: np.ndarray, C: np.ndarray,
                        frequency: float | None = None) -> tuple[float, float]:
    """The reference frequency ``w0`` (rad/s) and the plant gain ``g0 = |G(j w0)|``.

    Parameters
    ----------
    A : (n, n) array
    B : (n, 1) array
    C : (1, n) array
    frequency : float, optional
        ``w0`` itself; default: the largest pole magnitude (1 rad/s if all are ~0).

    Returns
    -------
    w0, g0 : float
        Both invariant under a change of state coordinates; ``g0`` scales with the
        output unit.

    Examples
    --------
    >>> import numpy as np
    >>> w0, g0 = reference_frequency(np.array([[-2.0]]), np.array([[2.0]]), np.array([[1.0]]))
    >>> w0, round(g0, 6)
    (2.0, 0.707107)
    """
    if frequency is None:
        mag = np.abs(np.linalg.eigvals(A))
        frequency = float(mag.max()) if mag.size and mag.max() > 1e-9 else 1.0
    w0 = float(frequency)
    for w in (w0, 1.1 * w0, 0.9 * w0):
        g0 = float(abs(siso_response(A, B, C, np.zeros((1, 1)), [1j * w])[0]))
        if np.isfinite(g0) and g0 > 0:
            return w0, g0
    raise DesignError(f"the plant gain at the reference frequency {w0:.4g} rad/s is 0 or "
                      "infinite", field="frequency", hint="give frequency: explicitly")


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
    frequency : float, optional
        Reference frequency ``w0`` (rad/s) of the invariant defaults.

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.synthesis import LqiWeights, UieWeights
    >>> cfg = at.DesignConfig(lqi=LqiWeights(q=[350, 0, 9e-4]), uie=UieWeights(qd=2e8))
    >>> w = cfg.resolve(np.array([[0.0, 1.0], [0.0, -14.75]]), np.array([[0.1], [11.4]]),
    ...                 np.array([[1.0, 0.0]]))
    >>> w.Q.diagonal().tolist(), float(w.Qd[0, 0]), w.projection
    ([350.0, 0.0, 0.0009], 200000000.0, 'pinv')
    >>> DesignConfig(frequency=10.0).uie.resolved_projection
    'invariant'
    """

    lqi: LqiWeights = field(default_factory=LqiWeights)
    kalman: KalmanWeights = field(default_factory=KalmanWeights)
    # metadata "order": the keys a spec's uie block begins with
    uie: UieWeights = field(default_factory=UieWeights,
                            metadata={"order": ("rd", "projection", "qd", "qd_ratio")})
    frequency: float | None = field(default=None, metadata={
        "spec": "positive", "description": "reference frequency w0 [rad/s] of the invariant defaults"})

    def __post_init__(self):
        if self.frequency is not None:
            object.__setattr__(self, "frequency", _positive(self.frequency, "frequency", 1.0))

    def resolve(self, A: np.ndarray, B: np.ndarray, C: np.ndarray) -> ResolvedWeights:
        """Matrices for the model ``(A (n, n), B (n, 1), C (1, n))``; see the module docstring."""
        n, p, m = A.shape[0], C.shape[0], 1
        w0, g0 = reference_frequency(A, B, C, self.frequency)
        if self.lqi.q is None:
            scale = self.lqi.output_weight / g0 ** 2
            Q = np.zeros((n + p, n + p))
            Q[:n, :n] = scale * C.T @ C
            Q[n:, n:] = scale * (self.lqi.integral_ratio * w0) ** 2 * np.eye(p)
        else:
            q = np.asarray(self.lqi.q)
            if q.ndim == 0:
                raise DesignError("must be a list (diagonal) or a matrix over [x; x_w]",
                                  field="lqi.q")
            Q = weight_matrix("lqi.q", q, n + p)
        R = _positive_definite("lqi.r", weight_matrix("lqi.r", self.lqi.r, m))
        Rn = _positive_definite("kalman.rn", weight_matrix("kalman.rn", self.kalman.rn, p))
        if self.kalman.qn is None:
            G = np.array(B, dtype=float)
            Qn = self.kalman.noise_ratio * float(Rn[0, 0]) / g0 ** 2 * np.eye(m)
        else:
            G = np.eye(n)
            Qn = _positive_definite("kalman.qn", weight_matrix("kalman.qn", self.kalman.qn, n))
        Rd = _positive_definite("uie.rd", weight_matrix("uie.rd", self.uie.rd, p))
        if self.uie.qd is None:
            Qd = self.uie.qd_ratio * float(Rd[0, 0]) / g0 ** 2 * (B @ B.T)
        else:
            Qd = _positive_definite("uie.qd", weight_matrix("uie.qd", self.uie.qd, n))
        if np.all(np.diag(Q)[:n] == 0) and not np.any(Q[:n, :n]):
            raise DesignError("puts no weight on the plant states", field="lqi.q")
        return ResolvedWeights(Q=Q, R=R, Qn=Qn, Rn=Rn, G=G, Qd=Qd, Rd=Rd,
                               filter=self.uie.make_filter(w0),
                               projection=self.uie.resolved_projection, frequency=w0,
                               plant_gain=g0)
