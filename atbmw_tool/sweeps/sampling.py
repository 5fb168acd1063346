"""Plant populations of a sweep: each plant drawn from its own seed, ``SeedSequence([seed, id])``.

A population is a :class:`SamplingPlan`: the nominal model, how its parameters are
perturbed (``NAME=±P%`` intervals, the identification covariance, or a given list of
plants), and the un-modelled dynamics appended at the plant input (a first-order lag
``1 / (tau s + 1)`` and a Padé approximation of a delay ``exp(-D s)``). Plant ``id``
depends only on ``(seed, id)``, so any chunking or worker count gives the same plants.

Parameter names (1-based, like the paper's ``a21``): ``aIJ`` or ``A[I,J]`` is ``A[I-1, J-1]``,
``bI`` or ``B[I,1]`` an entry of the input matrix, ``cJ`` or ``C[1,J]`` of the output row;
``friction.coulomb`` (``viscous``, ``offset``, ``static``, ``smoothing``) a coefficient of the
plant's friction block (:mod:`atbmw_tool.friction`), which must stay >= 0 (below 100 %).

Sampling: ``uniform`` over ``value * (1 ± P/100)``; ``normal`` with ``P`` as 3 sigma,
truncated at ``±3 sigma`` (the same interval, so the sign checks below hold for both).
From an identification: a multivariate normal with the stored covariance, truncated
at ``sigma_limit`` standard deviations per parameter (rejection, per plant).

A perturbation of 100 % or more lets an entry pass through zero. Where that flips the sign
of a coefficient of the plant's transfer-function numerator (its gain direction: any entry
of ``B`` or ``C``, the companion form's ``A[1,2]``), the loop's sign would flip: refused.
Entries that only move poles (``a21``, ``a22`` of the companion form) may cross zero.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass, field

import numpy as np

from ..errors import DataError
from ..lti.connect import series
from ..models import StateSpaceModel

__all__ = ["Perturbation", "SamplingPlan", "perturbation", "parameter_entry",
           "sample_plants", "plant_rng", "plant_uniforms", "DISTRIBUTIONS", "PADE_ORDER"]

DISTRIBUTIONS = ("uniform", "normal")
#: Order of the Padé approximation of ``--delay``.
PADE_ORDER = 3
#: Rejection-sampling attempts per plant for a truncated normal before giving up.
_MAX_TRIES = 10_000

_NAME_RE = re.compile(r"^(?:([abc])(\d+)|([ABC])\[\s*(\d+)\s*,\s*(\d+)\s*\])$")


@dataclass(frozen=True)
class Perturbation:
    """One perturbed entry: ``matrix[row, col]`` (0-based) within ``±percent`` of its value.

    Attributes
    ----------
    name : str
        As given, e.g. ``"a22"`` or ``"A[2,1]"``.
    matrix : {"A", "B", "C"}
    row, col : int
        0-based indices.
    percent : float
        Half-width of the interval in percent of the nominal value (3 sigma for normal).
    """

    name: str
    matrix: str
    row: int
    col: int
    percent: float

    @property
    def column(self) -> str:
        """The column name of the sampled value in the sweep's rows, e.g. ``"A[2,1]"``."""
        if self.matrix == "friction":
            return self.name
        return f"{self.matrix}[{self.row + 1},{self.col + 1}]"


#: Friction coefficients ``--perturb`` can scale (``friction.NAME``).
FRICTION_PARAMETERS = ("coulomb", "viscous", "offset", "static", "smoothing")


def _friction_perturbation(name: str, percent: float, model: StateSpaceModel) -> Perturbation:
    key = name.split(".", 1)[1]
    if key not in FRICTION_PARAMETERS:
        raise DataError(f"unknown parameter {name!r}", field="--perturb",
                        hint=f"friction.{', friction.'.join(FRICTION_PARAMETERS)}")
    if model.friction is None:
        raise DataError(f"{name}: the plant has no friction block", field="--perturb",
                        hint="add friction: {coulomb: ..., smoothing: ...} to the model spec")
    value = getattr(model.friction, key)
    if not value:
        raise DataError(f"{name} is {value} in the plant: a relative perturbation leaves it there",
                        field="--perturb", hint="perturb a nonzero coefficient")
    if percent >= 100.0 and key != "offset":
        raise DataError(f"{name}=±{percent:g}% lets {name} reach 0 or below; it must stay positive",
                        field="--perturb", hint="use a perturbation below 100 %")
    return Perturbation(name=name, matrix="friction", row=0, col=0, percent=percent)


def parameter_entry(name: str, model: StateSpaceModel) -> tuple[str, int, int]:
    """``(matrix, row, col)`` (0-based) of a parameter name of ``model``.

    Parameters
    ----------
    name : str
        ``aIJ`` / ``A[I,J]``, ``bI`` / ``B[I,1]`` or ``cJ`` / ``C[1,J]`` (1-based).
    model : StateSpaceModel

    Returns
    -------
    (str, int, int)

    Examples
    --------
    >>> m = StateSpaceModel([[0, 1], [0.0006, -14.75]], [[0.099], [11.36]], [[1, 0]])
    >>> parameter_entry("a22", m), parameter_entry("A[2,1]", m), parameter_entry("b2", m)
    (('A', 1, 1), ('A', 1, 0), ('B', 1, 0))
    """
    n = model.n_states
    valid = (f"a11..a{n}{n}, b1..b{n}, c1..c{n} or A[i,j], B[i,1], C[1,j] with i, j in 1..{n}")
    m = _NAME_RE.match(name.strip())
    if m is None:
        raise DataError(f"unknown parameter {name!r}", field="--perturb", hint=f"use {valid}")
    if m.group(1):
        letter, digits = m.group(1), m.group(2)
        if letter == "a":
            if len(digits) != 2:
                raise DataError(f"unknown parameter {name!r}", field="--perturb",
                                hint=f"use {valid}")
            mat, i, j = "A", int(digits[0]), int(digits[1])
        elif letter == "b":
            mat, i, j = "B", int(digits), 1
        else:
            mat, i, j = "C", 1, int(digits)
    else:
        mat, i, j = m.group(3), int(m.group(4)), int(m.group(5))
    shape = getattr(model, mat).shape
    if not (1 <= i <= shape[0] and 1 <= j <= shape[1]):
        raise DataError(f"unknown parameter {name!r}: {mat} is {shape[0]}x{shape[1]}",
                        field="--perturb", hint=f"use {valid}")
    return mat, i - 1, j - 1


def perturbation(name: str, percent: float, model: StateSpaceModel) -> Perturbation:
    """The perturbation ``NAME=±P%`` of ``model``'s entry (or friction coefficient) ``name``,
    refused when the entry does not exist, is zero, or would change the plant's gain sign.

    Parameters
    ----------
    name : str
        ``a22``, ``A[2,1]``, ``b2``, ``c1`` (1-based) or ``friction.coulomb``, ...
    percent : float
        ``P > 0``.
    model : StateSpaceModel
        The nominal model whose entries are perturbed.

    Returns
    -------
    Perturbation

    Examples
    --------
    >>> m = StateSpaceModel([[0, 1], [0.0006, -14.75]], [[0.099], [11.36]], [[1, 0]])
    >>> perturbation("A[2,2]", 20.0, m).matrix
    'A'
    """
    if name.startswith("friction."):
        return _friction_perturbation(name, percent, model)
    mat, i, j = parameter_entry(name, model)
    value = float(getattr(model, mat)[i, j])
    if value == 0.0:
        raise DataError(f"{name} is 0 in the nominal model: a relative perturbation leaves it at 0",
                        field="--perturb", hint="perturb a nonzero entry")
    if percent >= 100.0 and _flips_gain_sign(model, mat, i, j, 1.0 - percent / 100.0):
        raise DataError(f"{name}=±{percent:g}% lets {name} = {value:g} reach 0 and change sign, which "
                        "flips the sign of the plant's gain (a numerator coefficient of its transfer "
                        "function) that the loop needs", field="--perturb",
                        hint="use a perturbation below 100 %")
    return Perturbation(name=name, matrix=mat, row=i, col=j, percent=percent)


def _numerator(A, B, C) -> np.ndarray:
    import scipy.signal as ss

    num, _ = ss.ss2tf(A, B, C, np.zeros((1, 1)))
    return np.atleast_2d(num)[0]


def _flips_gain_sign(model: StateSpaceModel, mat: str, i: int, j: int, factor: float) -> bool:
    """Whether scaling ``mat[i, j]`` by ``factor`` (and by 0 on the way) changes the sign of,
    or zeroes, a numerator coefficient that is nonzero in the nominal model."""
    ref = _numerator(model.A, model.B, model.C)
    tol = 1e-9 * max(np.abs(ref).max(), 1e-300)
    for f in (0.0, factor):
        mats = {"A": np.array(model.A), "B": np.array(model.B), "C": np.array(model.C)}
        mats[mat][i, j] *= f
        num = _numerator(mats["A"], mats["B"], mats["C"])
        keep = np.abs(ref) > tol
        if np.any(np.sign(num[keep]) != np.sign(ref[keep])):
            return True
    return False


@dataclass(frozen=True, eq=False)
class SamplingPlan:
    """How plant ``id`` is drawn.

    Attributes
    ----------
    nominal : StateSpaceModel
        The plant every sample starts from (``--plant``).
    perturbations : tuple of Perturbation
    distribution : {"uniform", "normal"}
    covariance_entries : tuple of (name, matrix, row, col, sign)
        With ``--from-identification``: the sampled parameters and where they go
        (``sign`` -1 for the free structure's ``A[i,1] = -a_i``).
    mean, covariance : (k,), (k, k) arrays, optional
        Of those parameters.
    sigma_limit : float
        Truncation of the identification normal, in standard deviations.
    plants : tuple of StateSpaceModel
        Given plants (``--plants``); plant ``id`` is ``plants[id]``.
    extra_lag, delay : (lo, hi) or None
        Uniform ranges of the lag time constant and the delay (s).
    seed : int
    """

    nominal: StateSpaceModel
    perturbations: tuple = ()
    distribution: str = "uniform"
    covariance_entries: tuple = ()
    mean: np.ndarray | None = None
    covariance: np.ndarray | None = None
    sigma_limit: float = 3.0
    plants: tuple = ()
    extra_lag: tuple | None = None
    delay: tuple | None = None
    seed: int = 0
    _chol: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        if getattr(self.nominal, "friction", None) is not None and (self.extra_lag or self.delay):
            raise DataError("--extra-lag and --delay are not available on a plant with friction "
                            "(the appended dynamics would come between the friction and the "
                            "plant)", field="--extra-lag")
        if self.distribution not in DISTRIBUTIONS:
            raise DataError(f"unknown distribution {self.distribution!r}", field="--distribution",
                            hint="uniform or normal")
        if self.covariance is not None:
            cov = np.asarray(self.covariance, dtype=float)
            w, V = np.linalg.eigh(cov)
            if w.min() < -1e-9 * max(w.max(), 1e-300):
                raise DataError("the identification covariance is not positive semi-definite",
                                field="identification.covariance")
            object.__setattr__(self, "_chol", V * np.sqrt(np.clip(w, 0.0, None)))

    @property
    def columns(self) -> tuple[str, ...]:
        """Names of the sampled-parameter columns, in order."""
        cols = tuple(p.column for p in self.perturbations)
        cols += tuple(f"{m}[{i + 1},{j + 1}]" for _, m, i, j, _ in self.covariance_entries)
        cols += ("extra_lag",) if self.extra_lag else ()
        cols += ("delay",) if self.delay else ()
        return cols


def plant_rng(seed: int, plant_id: int) -> np.random.Generator:
    """The generator of plant ``plant_id``: ``default_rng(SeedSequence([seed, plant_id]))``.

    Used where a plant needs an open-ended stream (rejection sampling of the identification
    normal); the fixed draws come from :func:`plant_uniforms`, of the same seed sequence.

    Parameters
    ----------
    seed, plant_id : int

    Examples
    --------
    >>> float(plant_rng(1, 5).random()) == float(plant_rng(1, 5).random())
    True
    """
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(plant_id)]))


def plant_uniforms(seed: int, ids, k: int) -> np.ndarray:
    """``k`` uniforms in [0, 1) per plant, from ``SeedSequence([seed, id]).generate_state(k)``.

    Each 64-bit word keeps its top 53 bits (``(w >> 11) * 2**-53``), as numpy's own doubles.

    Parameters
    ----------
    seed : int
    ids : (b,) int array
    k : int

    Returns
    -------
    (b, k) array

    Examples
    --------
    >>> u = plant_uniforms(1, [3, 4], 2)
    >>> u.shape, bool(np.all(plant_uniforms(1, [4], 2)[0] == u[1]))
    ((2, 2), True)
    """
    ids = np.asarray(ids, dtype=np.int64).ravel()
    words = np.empty((ids.size, k), dtype=np.uint64)
    for j, pid in enumerate(ids):
        words[j] = np.random.SeedSequence([int(seed), int(pid)]).generate_state(k, np.uint64)
    return (words >> np.uint64(11)).astype(float) * 2.0 ** -53


def _perturbation_factors(plan: SamplingPlan, u: np.ndarray) -> np.ndarray:
    """``(b, k)`` relative deviations ``x`` in [-1, 1] (value * (1 + x P/100))."""
    if plan.distribution == "uniform":
        return 2.0 * u - 1.0
    from scipy.special import ndtr, ndtri

    # Inverse CDF of the normal truncated at ±3 sigma: exact, no rejection, one word each.
    lo, hi = ndtr(-3.0), ndtr(3.0)
    return np.clip(ndtri(lo + u * (hi - lo)), -3.0, 3.0) / 3.0


def _identified(plan: SamplingPlan, ids) -> np.ndarray:
    """``(b, k)`` identified parameters, truncated at ``sigma_limit`` sigma (rejection)."""
    std = np.sqrt(np.clip(np.diag(plan.covariance), 0.0, None))
    out = np.empty((len(ids), plan.mean.size))
    for j, pid in enumerate(ids):
        rng = plant_rng(plan.seed, int(pid))
        for _ in range(_MAX_TRIES):
            theta = plan.mean + plan._chol @ rng.standard_normal(plan.mean.size)
            if np.all(np.abs(theta - plan.mean) <= plan.sigma_limit * std):
                break
        out[j] = theta
    return out


@functools.cache
def _pade_unit(order: int = PADE_ORDER):
    """Padé approximant of ``exp(-x)`` in ``x = s D`` as a balanced state space (A0, B0, C0, D0);
    a delay D scales it to ``(A0 / D, B0 / D, C0, D0)``."""
    import scipy.signal as ss
    from scipy.linalg import matrix_balance

    num, den = _pade(1.0, order)
    Af, Bf, Cf, Df = ss.tf2ss(num, den)
    Af, (scale, _) = matrix_balance(Af, permute=False, separate=True)
    return Af, Bf / scale[:, None], Cf * scale[None, :], Df


def _with_dynamics(A, B, C, D, tau=None, delay=None):
    """Stacks ``(b, ...)`` with the lag and the Padé delay put before each plant's input."""
    b = A.shape[0]
    blocks = []
    if tau is not None:
        t = np.asarray(tau, dtype=float).reshape(b, 1, 1)
        blocks.append((-1.0 / t, 1.0 / t, np.ones((b, 1, 1)), np.zeros((b, 1, 1))))
    if delay is not None:
        d = np.asarray(delay, dtype=float).reshape(b, 1, 1)
        A0, B0, C0, D0 = _pade_unit()
        blocks.append((A0[None] / d, B0[None] / d, np.broadcast_to(C0, (b,) + C0.shape),
                       np.broadcast_to(D0, (b,) + D0.shape)))
    sys_ = (A, B, C, D)
    for blk in reversed(blocks):
        sys_ = series(blk, sys_)
    return sys_


def _models(template: StateSpaceModel, A, B, C, D) -> list[StateSpaceModel]:
    """StateSpaceModels from stacks, without re-validating each (the template was validated,
    and sampled entries are finite by construction): a sweep builds 10^5 of them."""
    from dataclasses import fields

    keep = {f.name: getattr(template, f.name) for f in fields(StateSpaceModel)}
    out = []
    for j in range(A.shape[0]):
        m = object.__new__(StateSpaceModel)
        for key, val in keep.items():
            object.__setattr__(m, key, val)
        for key, val in (("A", A[j]), ("B", B[j]), ("C", C[j]), ("D", D[j])):
            arr = np.array(val, dtype=float)
            arr.setflags(write=False)
            object.__setattr__(m, key, arr)
        out.append(m)
    return out


def _pade(delay: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of the [order/order] Padé approximant of ``exp(-delay s)``."""
    n = order
    c = [math.factorial(2 * n - k) * math.factorial(n) / (math.factorial(2 * n) * math.factorial(k)
         * math.factorial(n - k)) for k in range(n + 1)]
    den = np.array([c[k] * delay ** k for k in range(n, -1, -1)])
    num = np.array([c[k] * (-delay) ** k for k in range(n, -1, -1)])
    return num / den[0], den / den[0]


def sample_plants(plan: SamplingPlan, ids) -> tuple[list[StateSpaceModel], np.ndarray]:
    """The plants of ``ids`` and their sampled values.

    Plant ``id`` takes its draws from ``SeedSequence([plan.seed, id])`` only, so it does not
    depend on which other ids are drawn with it.

    Parameters
    ----------
    plan : SamplingPlan
    ids : (k,) int array

    Returns
    -------
    plants : list of StateSpaceModel
        With the lag and delay appended.
    values : (k, len(plan.columns)) array
        The sampled parameters, lag and delay.

    Examples
    --------
    >>> m = StateSpaceModel([[0, 1], [0.0006, -14.75]], [[0.099], [11.36]], [[1, 0]])
    >>> plan = SamplingPlan(m, perturbations=(perturbation("a22", 20.0, m),), seed=3)
    >>> plants, values = sample_plants(plan, [0, 1])
    >>> bool(abs(values[0, 0] / -14.75 - 1) <= 0.2), values.shape
    (True, (2, 1))
    >>> bool(sample_plants(plan, [1])[1][0, 0] == values[1, 0])
    True
    """
    ids = np.asarray(ids, dtype=np.int64).ravel()
    b = ids.size
    k_p = len(plan.perturbations)
    n_extra = bool(plan.extra_lag) + bool(plan.delay)
    u = plant_uniforms(plan.seed, ids, k_p + n_extra)
    base = [plan.plants[int(i)] for i in ids] if plan.plants else [plan.nominal] * b
    mats = {k: np.stack([getattr(p, k) for p in base]) if b else
            np.zeros((0,) + getattr(plan.nominal, k).shape) for k in "ABC"}
    values, friction = [], {}
    if k_p:
        x = _perturbation_factors(plan, u[:, :k_p])
        for j, p in enumerate(plan.perturbations):
            if p.matrix == "friction":
                key = p.name.split(".", 1)[1]
                friction[key] = getattr(plan.nominal.friction, key) * (1.0 + x[:, j] * p.percent / 100.0)
                values.append(friction[key])
                continue
            v = mats[p.matrix][:, p.row, p.col] * (1.0 + x[:, j] * p.percent / 100.0)
            mats[p.matrix][:, p.row, p.col] = v
            values.append(v)
    if plan.covariance_entries:
        theta = _identified(plan, ids)
        for j, (_, mat, i, jj, sign) in enumerate(plan.covariance_entries):
            mats[mat][:, i, jj] = sign * theta[:, j]
            values.append(sign * theta[:, j])
    extra = u[:, k_p:]
    tau = delay = None
    if plan.extra_lag:
        lo, hi = plan.extra_lag
        tau = lo + extra[:, 0] * (hi - lo)
        values.append(tau)
    if plan.delay:
        lo, hi = plan.delay
        delay = lo + extra[:, -1] * (hi - lo)
        values.append(delay)
    D = np.zeros((b, 1, 1))
    A, B, C, D = _with_dynamics(mats["A"], mats["B"], mats["C"], D, tau, delay)
    plants = _models(plan.nominal, A, B, C, D)
    if friction:
        from dataclasses import replace

        for j, m in enumerate(plants):
            law = replace(plan.nominal.friction, **{k: float(v[j]) for k, v in friction.items()})
            object.__setattr__(m, "friction", law)
    cols = np.column_stack(values) if values else np.zeros((b, 0))
    return plants, cols
