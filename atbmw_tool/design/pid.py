"""PID controllers (MATLAB parallel PIDF with 2-DOF setpoint weights) and a loop-shaping tuner.

Controller (MATLAB ``pid2``, parallel form, first-order derivative filter ``N = 1/Tf``)::

    u = K_P (b r - y) + (K_I / s) (r - y) + K_D N s / (s + N) (c r - y)

so the feedback controller of the loop is ``C(s) = u / (-y) = K_P + K_I/s + K_D N s/(s + N)``
and the loop broken at the plant input is ``L(s) = C(s) P(s)``.

Forms (the label a controller carries and the structure :func:`tune_pid` searches):

``"pidf"``
    All four parameters; the tuner searches the filter ``N`` and the integral gain.
``"pid"``
    MATLAB's ideal ``pid`` (``Tf = 0``) is improper and cannot be realized, so here
    ``"pid"`` is a PIDF whose filter the tuner fixes high, ``N = 10 wc``
    (:data:`PID_FILTER_FACTOR`), i.e. nearly ideal derivative up to a decade above
    the crossover.
``"pi"``
    ``K_D = 0`` (``N`` is unused; the tuner stores 0).
``"pd"``
    ``K_I = 0``, filtered derivative.

Negative ``K_D`` is allowed (the paper's Tables III and VI have it): the "derivative"
term is then a first-order lag.

Tuning rule (:func:`tune_pid`)
------------------------------
Hard requirements: a stable closed loop (from its poles) and exactly one gain
crossover, at ``wc``, where ``|L(j wc)| = 1`` and ``arg L(j wc) = -180 deg + PM``
(so the reported phase margin is the target). One crossover is required because
pushing ``K_I`` up otherwise makes ``|L|`` touch 1 again near ``wc`` or cross it
elsewhere, and the margin then sits at a crossover nobody designed. Soft
requirements: ``Ms <= 2`` (:data:`MS_MAX`) and every gain margin at least 6 dB away
from 0 dB (:data:`GM_MIN_DB`; open-loop unstable plants have a *lower* gain margin
``GM < 1`` at low frequency, which must then be below -6 dB).

* PI at a given ``wc``: the two crossover equations fix ``K_P`` and ``K_I``.
* PIDF at a given ``wc``: for each filter ``N`` on ``[1, 10] wc`` (the derivative
  filter within a decade above the crossover, as MATLAB's tables in the paper have it)
  the crossover equations leave ``K_I`` free (``K_P`` and ``K_D`` follow from it,
  linearly); the tuner takes the largest low-frequency gain -- the largest ``K_I``
  (``K_P`` for a PD), signed by the plant's high-frequency gain -- that meets all
  requirements (Astrom-Hagglund's MIGO idea: best load-disturbance rejection under
  a robustness bound). Setpoint overshoot is then reduced with ``b`` and ``c``.
* Without ``wc``: the largest crossover that meets all requirements, searched
  downwards (20 steps a decade, then bisection) from the limit of
  :func:`crossover_limit`:
  ``wc <= min(max(w_fast, 2 p_rhp), 0.1 pi / dt)`` with ``w_fast`` the magnitude of
  the fastest plant pole, ``p_rhp`` the largest real part of an unstable pole and
  ``dt = 1 ms`` the simulation/implementation sample time. Rationale: a loop faster
  than the fastest mode the identified model describes relies on dynamics the model
  does not contain (and asks the actuator to move faster than it can); an unstable
  pole needs a crossover of about twice its rate; and at a tenth of the Nyquist
  frequency the zero-order hold of a 1 ms implementation costs at most 9 deg of phase.
  The integral term must then also keep at least 10 % of ``|C(j wc)|``
  (:data:`MIN_INTEGRAL_SHARE`), otherwise a PI would "reach" the largest crossover
  with a vanishing ``K_I``.

If only the soft requirements (or the integral share) cannot be met, the
hard-feasible controller with the smallest ``Ms`` is returned with ``success = False``
and the message names what failed; if no controller of the form meets the hard ones,
:class:`~atbmw_tool.errors.DesignError` is raised, reporting the reachable phase
margin closest to the target ("best phase margin found ...").

The search screens candidates on a 100-points-a-decade grid of the exact plant
response (vectorized; closed-loop poles by batched eigenvalues) and verifies the
chosen controller with :func:`~atbmw_tool.design.margins.loop_margins`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..linalg import transmission_zeros
from ..models import LTISystem, StateSpaceModel, require_siso_continuous
from .margins import MarginsResult, frequency_grid, loop_margins, siso_response

__all__ = ["PidController", "PidTuneResult", "tune_pid", "crossover_limit", "PID_FORMS",
           "MS_MAX", "GM_MIN_DB", "MIN_INTEGRAL_SHARE", "PID_FILTER_FACTOR", "SIMULATION_DT",
           "NYQUIST_FRACTION"]

PID_FORMS = ("pidf", "pid", "pi", "pd")
#: Upper bound on the sensitivity peak max |1/(1 + L)|.
MS_MAX = 2.0
#: Every gain margin must be at least this far from 0 dB (either sign).
GM_MIN_DB = 6.0
#: Without ``wc``, the integral term must be at least this share of ``|C(j wc)|``
#: (for a PI: ``Ti <= ~10/wc``, i.e. at least 5.7 deg of integral lag at crossover).
MIN_INTEGRAL_SHARE = 0.1
#: ``N = PID_FILTER_FACTOR * wc`` for the form ``"pid"``.
PID_FILTER_FACTOR = 10.0
#: Sample time (s) the crossover limit assumes for the implementation (paper: 1 ms).
SIMULATION_DT = 1e-3
#: The crossover stays below this fraction of the Nyquist frequency pi/dt.
NYQUIST_FRACTION = 0.1

# Search grids: filter N / wc, and K_I / (|C(j wc)| wc).
_N_RATIOS = np.logspace(0.0, 1.0, 11)
_KI_RATIOS = np.logspace(-4.0, 2.0, 37)
# Screening is done on a grid; keep a little away from the limits so the exact check passes.
_SCREEN_MS = MS_MAX * (1 - 2e-3)
_SCREEN_GM_DB = GM_MIN_DB + 0.05
_PM_TOL = 1e-9


def _number(name: str, value, *, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    if isinstance(value, bool):
        raise DesignError(f"must be a number, got {value!r}", field=name)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise DesignError(f"must be a number, got {value!r}", field=name) from None
    if not np.isfinite(v):
        raise DesignError(f"must be finite, got {v}", field=name)
    return v


# ============================================================== controller

@dataclass(frozen=True)
class PidController:
    """A 2-DOF parallel PIDF ``u = K_P (b r - y) + K_I/s (r - y) + K_D N s/(s+N) (c r - y)``.

    Parameters
    ----------
    K_P, K_I, K_D : float
        Proportional (V/mm), integral (V/(mm s)) and derivative (V s/mm) gains.
    N : float
        Derivative filter bandwidth in rad/s (``N = 1/Tf``); must be positive when
        ``K_D != 0`` and is unused otherwise.
    b, c : float
        Setpoint weights of the proportional and derivative terms (1 = error feedback).
    form : {"pidf", "pid", "pi", "pd"}
        Structure label; ``"pi"`` requires ``K_D = 0`` and ``"pd"`` ``K_I = 0``.
    aw_gain : float, optional
        Gain (1/s) of the anti-windup back-calculation input ``aw`` into the
        integrator. Default ``1/Tt`` with ``Tt = sqrt(Ti Td)`` (``Ti = K_P/K_I``,
        ``Td = K_D/K_P``) when both are positive, ``Tt = Ti`` otherwise (PI, negative
        ``K_D``); 0 if ``Ti`` is not positive either (no back-calculation).

    Examples
    --------
    >>> import atbmw_tool as at
    >>> pi = at.PidController(K_P=2.0, K_I=4.0, K_D=0.0, N=0.0, form="pi")
    >>> k = pi.as_lti(dt=None)
    >>> k.input_names, k.output_names[0]
    (('r', 'y', 'aw'), 'u')
    """

    K_P: float
    K_I: float
    K_D: float
    N: float
    b: float = 1.0
    c: float = 1.0
    form: str = "pidf"
    aw_gain: float | None = None

    def __post_init__(self) -> None:
        for name in ("K_P", "K_I", "K_D", "N", "b", "c"):
            object.__setattr__(self, name, _number(name, getattr(self, name)))
        object.__setattr__(self, "aw_gain", _number("aw_gain", self.aw_gain, allow_none=True))
        if self.form not in PID_FORMS:
            raise DesignError(f"must be one of {', '.join(PID_FORMS)}, got {self.form!r}",
                              field="form")
        if self.N < 0:
            raise DesignError(f"the derivative filter N must be >= 0 rad/s, got {self.N}",
                              field="N")
        if self.K_D != 0 and self.N == 0:
            raise DesignError("a derivative term needs a filter N > 0 (N = 1/Tf)", field="N",
                              hint="an unfiltered derivative is not realizable")
        if self.form == "pi" and self.K_D != 0:
            raise DesignError(f"a PI has K_D = 0, got {self.K_D}", field="K_D")
        if self.form == "pd" and self.K_I != 0:
            raise DesignError(f"a PD has K_I = 0, got {self.K_I}", field="K_I")
        if self.aw_gain is not None and self.aw_gain < 0:
            raise DesignError(f"must be >= 0, got {self.aw_gain}", field="aw_gain")

    # ---- derived quantities
    @property
    def kind(self) -> str:
        return "pid"

    @property
    def has_integrator(self) -> bool:
        return self.K_I != 0

    @property
    def has_derivative(self) -> bool:
        return self.K_D != 0

    @property
    def Ti(self) -> float:
        """Integral time ``K_P / K_I`` (s); ``inf`` without integral action."""
        return self.K_P / self.K_I if self.K_I != 0 else float("inf")

    @property
    def Td(self) -> float:
        """Derivative time ``K_D / K_P`` (s); ``nan`` if ``K_P = 0``."""
        return self.K_D / self.K_P if self.K_P != 0 else float("nan")

    @property
    def anti_windup_gain(self) -> float:
        """The gain actually used for the ``aw`` input (see ``aw_gain``)."""
        if self.aw_gain is not None:
            return self.aw_gain
        Ti, Td = self.Ti, self.Td
        if not (np.isfinite(Ti) and Ti > 0):
            return 0.0
        Tt = np.sqrt(Ti * Td) if (self.has_derivative and np.isfinite(Td) and Td > 0) else Ti
        return float(1.0 / Tt)

    # ---- responses
    def transfer(self, s) -> np.ndarray:
        """Feedback controller ``C(s) = u/(-y) = K_P + K_I/s + K_D N s/(s+N)`` at complex ``s``.

        Parameters
        ----------
        s : complex array_like, shape (k,)

        Returns
        -------
        (k,) complex array
        """
        return self._eval(np.asarray(s, dtype=complex), 1.0, 1.0)

    def reference_transfer(self, s) -> np.ndarray:
        """Setpoint path ``u/r = b K_P + K_I/s + c K_D N s/(s+N)`` at complex ``s``, shape (k,)."""
        return self._eval(np.asarray(s, dtype=complex), self.b, self.c)

    def _eval(self, s, wb, wd):
        s = np.atleast_1d(s)
        with np.errstate(divide="ignore", invalid="ignore"):
            out = wb * self.K_P + np.zeros_like(s)
            if self.has_integrator:
                out = out + self.K_I / s
            if self.has_derivative:
                out = out + wd * self.K_D * self.N * s / (s + self.N)
        return out

    def as_lti(self, dt: float | None = None) -> LTISystem:
        """The controller as an LTI system with inputs ``(r, y, aw)`` and output ``u``.

        States are ``x_i`` (the integral term, in volts) and ``x_d`` (the
        derivative-filtered error ``N/(s+N) (c r - y)``), each only when its gain is
        nonzero::

            x_i' = K_I (r - y) + aw_gain aw
            x_d' = N (c r - y - x_d)
            u    = x_i + K_D N (c r - y - x_d) + K_P (b r - y)

        ``aw`` is the back-calculation signal ``u_applied - u`` fed by the simulator.

        Parameters
        ----------
        dt : float, optional
            Sample time; the system is then discretized by exact zero-order hold on
            all inputs (as ``c2d(..., 'zoh')``).
        """
        rows_A, rows_B, C, names = [], [], [], []
        kdn = self.K_D * self.N
        if self.has_integrator:
            rows_B.append([self.K_I, -self.K_I, self.anti_windup_gain])
            C.append(1.0)
            names.append("x_i")
        if self.has_derivative:
            rows_B.append([self.N * self.c, -self.N, 0.0])
            C.append(-kdn)
            names.append("x_d")
        n = len(names)
        A = np.zeros((n, n))
        if self.has_derivative:
            A[-1, -1] = -self.N
        B = np.array(rows_B, dtype=float).reshape(n, 3)
        Cm = np.array(C, dtype=float).reshape(1, n)
        D = np.array([[self.K_P * self.b + kdn * self.c, -(self.K_P + kdn), 0.0]])
        sys = LTISystem(A, B, Cm, D, None, ("r", "y", "aw"), ("u",), tuple(names))
        return sys.discretize(dt) if dt is not None else sys

    def to_control(self, dt: float | None = None):
        """The controller as a python-control ``StateSpace`` (inputs r, y, aw; output u)."""
        return self.as_lti(dt).to_control()

    def as_dict(self) -> dict:
        """Plain values: the gains as floats, ``form``, and ``aw_gain`` (None = default)."""
        return {"form": self.form, "K_P": float(self.K_P), "K_I": float(self.K_I),
                "K_D": float(self.K_D), "N": float(self.N), "b": float(self.b),
                "c": float(self.c),
                "aw_gain": None if self.aw_gain is None else float(self.aw_gain)}

    @classmethod
    def from_dict(cls, data: dict) -> "PidController":
        """Inverse of :meth:`as_dict` (``b``, ``c``, ``form``, ``aw_gain`` optional)."""
        if not isinstance(data, dict):
            raise DesignError("PID gains must be a mapping")
        missing = [k for k in ("K_P", "K_I", "K_D", "N") if k not in data]
        if missing:
            raise DesignError("is required", field=missing[0])
        unknown = sorted(set(data) - {"K_P", "K_I", "K_D", "N", "b", "c", "form", "aw_gain"})
        if unknown:
            raise DesignError("unknown PID parameter", field=unknown[0])
        return cls(**data)


# ============================================================== tuner result

@dataclass(frozen=True, eq=False)
class PidTuneResult:
    """Outcome of :func:`tune_pid`.

    Attributes
    ----------
    controller : PidController
    phase_margin : float
        Achieved phase margin (deg), the smallest over all gain crossovers.
    wc : float
        Its gain-crossover frequency (rad/s).
    margins : MarginsResult
        Full margins of the tuned loop on the model.
    success : bool
        All requirements met: stable, the target PM at the one crossover, ``Ms <= 2``,
        gain margins >= 6 dB from 0 dB and, without ``wc``, the 10 % integral share.
    message : str
    target_phase_margin : float
    wc_limit : float or None
        The crossover limit used when ``wc`` was not given.
    """

    controller: PidController
    phase_margin: float
    wc: float
    margins: MarginsResult
    success: bool
    message: str
    target_phase_margin: float = 60.0
    wc_limit: float | None = None

    def as_dict(self) -> dict:
        return {"controller": self.controller.as_dict(), "phase_margin": float(self.phase_margin),
                "wc": float(self.wc), "target_phase_margin": float(self.target_phase_margin),
                "wc_limit": None if self.wc_limit is None else float(self.wc_limit),
                "success": bool(self.success), "message": self.message,
                "margins": self.margins.as_dict()}


# ============================================================== helpers

def _hf_sign(model: StateSpaceModel) -> int:
    """Sign of the first nonzero Markov parameter ``D, CB, CAB, ...``; 0 if all vanish."""
    A, B, C, D = model.A, model.B, model.C, model.D
    if D[0, 0] != 0:
        return 1 if D[0, 0] > 0 else -1
    nA, nB, nC = (max(float(np.linalg.norm(M)), 1e-300) for M in (A, B, C))
    v = B
    for k in range(model.n_states):
        h = float((C @ v)[0, 0])
        if abs(h) > 1e-12 * nC * nB * nA ** k:  # relative to the term's natural scale
            return 1 if h > 0 else -1
        v = A @ v
    return 0


def _dc_numerator_sign(model: StateSpaceModel) -> int:
    """Sign of ``n(0)`` for ``P = n(s)/det(sI - A)``; 0 for a zero at the origin.

    With a monic closed-loop characteristic polynomial, integral action needs
    ``K_I n(0) > 0`` (its constant term is ``K_I N n(0)``), whatever the open-loop
    poles -- the DC gain's sign alone is wrong for plants with an unstable pole.
    ``n(0) = det([[-A, B], [-C, D]])`` holds even when ``A`` is singular.
    """
    A, B, C, D = model.A, model.B, model.C, model.D
    z = transmission_zeros(A, B, C, D)
    z = z[np.isfinite(z)]
    scale = max(1.0, float(np.abs(np.linalg.eigvals(A)).max()))
    if z.size and np.abs(z).min() <= 1e-9 * scale:
        return 0
    n0 = np.linalg.det(np.block([[-A, B], [-C, D]]))
    return 1 if n0 > 0 else (-1 if n0 < 0 else 0)


def crossover_limit(model: StateSpaceModel, dt: float = SIMULATION_DT) -> float:
    """Largest crossover frequency (rad/s) :func:`tune_pid` considers without ``wc``.

    ``min(max(w_fast, 2 p_rhp), NYQUIST_FRACTION * pi / dt)``: ``w_fast`` is the
    magnitude of the fastest plant pole (of the fastest zero for a pure integrator
    chain; ``0.1 pi/dt`` if neither exists), ``p_rhp`` the largest real part of an
    unstable pole.

    Parameters
    ----------
    model : StateSpaceModel
        Continuous-time SISO plant.
    dt : float
        Sample time (s) of the implementation.
    """
    nyq = NYQUIST_FRACTION * np.pi / dt
    poles = np.linalg.eigvals(model.A)
    mags = np.abs(poles)
    scale = max(1.0, mags.max(initial=0.0))
    nz = mags[mags > 1e-12 * scale]
    if nz.size:
        w_fast = float(nz.max())
    else:
        z = transmission_zeros(model.A, model.B, model.C, model.D)
        z = np.abs(z[np.isfinite(z)])
        z = z[z > 1e-12]
        w_fast = float(z.max()) if z.size else nyq
    rhp = poles.real[poles.real > 0]
    if rhp.size:
        w_fast = max(w_fast, 2.0 * float(rhp.max()))
    return float(min(w_fast, nyq))


@dataclass
class _Cand:
    KP: float
    KI: float
    KD: float
    N: float
    objective: float
    soft: bool
    Ms: float


@dataclass
class _Screen:
    """Screened candidates at one crossover (arrays over candidates)."""

    KP: np.ndarray
    KI: np.ndarray
    KD: np.ndarray
    N: np.ndarray
    hard: np.ndarray
    soft: np.ndarray
    Ms: np.ndarray
    share_ok: np.ndarray
    objective: np.ndarray


class _Tuner:
    """Grid screening of PID candidates on one plant (vectorized over candidates).

    ``sigma`` orients every gain: ``sigma K_I > 0`` and ``sigma K_P >= 0`` are required
    (a conventional controller whose integral action has the stabilizing sign), and
    the objective is ``sigma K_I`` (``sigma K_P`` for a PD).
    """

    def __init__(self, model: StateSpaceModel, form: str, b: float, c: float, w_top: float):
        self.model, self.form, self.b, self.c = model, form, b, c
        self.has_i = form in ("pidf", "pid", "pi")
        self.has_d = form in ("pidf", "pid", "pd")
        self.sigma = _dc_numerator_sign(model) or _hf_sign(model)
        A, B, C, D = model.A, model.B, model.C, model.D
        pz = np.concatenate([np.linalg.eigvals(A), transmission_zeros(A, B, C, D)])
        # The grid must reach well above the fastest derivative filter (10 wc).
        self.w = frequency_grid(pz, w_max=max(1e5, 1e3 * w_top), points_per_decade=100)
        self.jw = 1j * self.w
        self.Pw = siso_response(A, B, C, D, self.jw)
        self.dlog = float(np.max(np.diff(np.log(self.w))))
        self.P0 = complex(siso_response(A, B, C, D, np.array([0.0]))[0])

    def P(self, w: float) -> complex:
        m = self.model
        return complex(siso_response(m.A, m.B, m.C, m.D, np.array([1j * w]))[0])

    # ---- crossover equations
    def gains(self, wc: float, pm: float, N, KI):
        """``(K_P, K_I, K_D)`` arrays putting ``C(j wc) P(j wc) = exp(j(pm - 180 deg))``.

        ``N`` and ``KI`` broadcast; for a PI, ``KI`` is ignored; for a PD it must be 0.
        """
        c = np.exp(1j * (np.radians(pm) - np.pi)) / self.P(wc)
        N = np.atleast_1d(np.asarray(N, dtype=float))
        KI = np.atleast_1d(np.asarray(KI, dtype=float))
        if self.form == "pi":
            KI = np.full(np.broadcast(N, KI).shape, -wc * c.imag)
            return np.full(KI.shape, c.real), KI, np.zeros(KI.shape)
        # Re C = K_P + K_D N wc^2/(wc^2+N^2),  Im C = -K_I/wc + K_D N^2 wc/(wc^2+N^2)
        KD = (c.imag + KI / wc) * (wc ** 2 + N ** 2) / (N ** 2 * wc)
        KP = c.real - KD * N * wc ** 2 / (wc ** 2 + N ** 2)
        KP, KI, KD = np.broadcast_arrays(KP, KI, KD)
        return KP.astype(float), KI.astype(float), KD.astype(float)

    # ---- closed-loop poles, batched
    def stable(self, KP, KI, KD, N) -> np.ndarray:
        m = self.model
        Ap, Bp, Cp, Dp = m.A, m.B, m.C, float(m.D[0, 0])
        n = Ap.shape[0]
        k = KP.size
        nc = int(self.has_i) + int(self.has_d)
        Ac = np.zeros((k, nc, nc))
        Bc = np.zeros((k, nc, 1))
        Cc = np.zeros((k, 1, nc))
        j = 0
        if self.has_i:
            Bc[:, j, 0] = -KI
            Cc[:, 0, j] = 1.0
            j += 1
        if self.has_d:
            Ac[:, j, j] = -N
            Bc[:, j, 0] = -N
            Cc[:, 0, j] = -KD * N
        Dc = -(KP + (KD * N if self.has_d else 0.0))
        g = 1.0 - Dc * Dp
        g = np.where(np.abs(g) < 1e-12, np.nan, g)
        # u = (Cc xc + Dc Cp xp)/g ; y = Cp xp + Dp u
        Acl = np.zeros((k, n + nc, n + nc))
        Acl[:, :n, :n] = Ap + (Dc / g)[:, None, None] * (Bp @ Cp)
        Acl[:, :n, n:] = Bp[None] @ Cc / g[:, None, None]
        Acl[:, n:, :n] = Bc @ Cp[None] * (1.0 + Dp * Dc / g)[:, None, None]
        Acl[:, n:, n:] = Ac + Dp * (Bc @ Cc) / g[:, None, None]
        ok = np.all(np.isfinite(Acl), axis=(1, 2))
        out = np.zeros(k, dtype=bool)
        if ok.any():
            ev = np.linalg.eigvals(Acl[ok])
            scale = np.maximum(1.0, np.abs(ev).max(axis=1))
            out[ok] = ev.real.max(axis=1) < -1e-9 * scale
        return out

    # ---- screening
    def screen(self, KP, KI, KD, N, wc, pm):
        """Hard and soft feasibility and the grid ``Ms`` of each candidate (arrays)."""
        KP, KI, KD, N = (np.atleast_1d(np.asarray(v, dtype=float))
                         for v in np.broadcast_arrays(KP, KI, KD, N))
        k = KP.size
        finite = np.isfinite(KP) & np.isfinite(KI) & np.isfinite(KD) & np.isfinite(N)
        KP, KI, KD, N = (np.where(finite, v, 0.0) for v in (KP, KI, KD, N))
        jw = self.jw[None, :]
        Cw = KP[:, None] + np.zeros_like(jw)
        if self.has_i:
            Cw = Cw + KI[:, None] / jw
        if self.has_d:
            Cw = Cw + KD[:, None] * N[:, None] * jw / (jw + N[:, None])
        L = Cw * self.Pw[None, :]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            Ms = 1.0 / np.nanmin(np.abs(1.0 + L), axis=1)
            absL = np.abs(L)
            lm = np.log(absL)
            lw = np.log(self.w)
            # Exactly one gain crossover, the design one: |L| > 1 below wc, < 1 above.
            # (Maximizing K_I otherwise drives |L| to touch 1 near wc or to cross
            # again elsewhere, and the design crossover stops being the margin.)
            pos = lm > 0
            flips = pos[:, 1:] != pos[:, :-1]
            n_cross = flips.sum(axis=1)
            rows, idx = np.nonzero(flips)
            design = np.zeros(k, dtype=bool)
            if rows.size:
                a, b_ = lm[rows, idx], lm[rows, idx + 1]
                t = np.clip(a / (a - b_), 0.0, 1.0)
                wx = lw[idx] + t * (lw[idx + 1] - lw[idx])
                near = np.abs(wx - np.log(wc)) < 1.5 * self.dlog
                design[rows[near]] = True
            pm_ok = (n_cross == 1) & design & (lm[:, 0] > 0)
            gm_ok = np.ones(k, dtype=bool)
            im = L.imag
            neg = L.real < 0
            up = im > 0
            rows, idx = np.nonzero((up[:, 1:] != up[:, :-1]) & neg[:, 1:] & neg[:, :-1])
            if rows.size:
                a, b_ = im[rows, idx], im[rows, idx + 1]
                t = np.clip(a / (a - b_), 0.0, 1.0)
                mag = np.abs(L[rows, idx] + t * (L[rows, idx + 1] - L[rows, idx]))
                bad = np.abs(20 * np.log10(mag)) < _SCREEN_GM_DB
                gm_ok[np.unique(rows[bad])] = False
            if not self.has_i and np.isfinite(self.P0):
                L0 = (KP * self.P0).real  # a phase crossover at w = 0
                gm_ok &= ~((L0 < 0) & (np.abs(20 * np.log10(np.abs(L0))) < _SCREEN_GM_DB))
        stable = self.stable(KP, KI, KD, N)
        finite &= self.sigma * KP >= 0
        if self.has_i:
            finite &= self.sigma * KI > 0
        hard = finite & stable & pm_ok
        soft = hard & (Ms <= _SCREEN_MS) & gm_ok
        return hard, soft, np.where(hard, Ms, np.inf)

    def objective(self, KP, KI):
        return self.sigma * (KI if self.has_i else KP)

    def at(self, wc: float, pm: float, coarse: bool = False) -> _Screen | None:
        """Screen the form's candidate set at ``wc`` (None if ``P(j wc)`` is 0 or inf)."""
        Pc = self.P(wc)
        if not (np.isfinite(abs(Pc)) and abs(Pc) > 0):
            return None
        n_ratios = _N_RATIOS[::2] if coarse else _N_RATIOS
        ki_ratios = _KI_RATIOS[::3] if coarse else _KI_RATIOS
        if self.form == "pi":
            N = np.zeros(1)
            KI = np.zeros(1)
        elif self.form == "pd":
            N = n_ratios * wc
            KI = np.zeros_like(N)
        else:
            N0 = np.array([PID_FILTER_FACTOR]) if self.form == "pid" else n_ratios
            Ng, Xg = np.meshgrid(N0 * wc, ki_ratios, indexing="ij")
            N = Ng.ravel()
            KI = self.sigma * Xg.ravel() * wc / abs(Pc)
        KP, KI, KD = self.gains(wc, pm, N, KI)
        hard, soft, Ms = self.screen(KP, KI, KD, N, wc, pm)
        # |C(j wc)| = 1/|P(j wc)| for every candidate, by construction.
        share = self.sigma * KI * abs(Pc) / wc if self.has_i else np.ones(KP.shape)
        return _Screen(KP, KI, KD, N, hard, soft, Ms, share >= MIN_INTEGRAL_SHARE,
                       self.objective(KP, KI))

    def flags(self, wc: float, pm: float, coarse: bool = False):
        """``(soft with share, hard with share, hard)``: is any candidate at ``wc`` so feasible."""
        sc = self.at(wc, pm, coarse)
        if sc is None:
            return False, False, False
        return (bool(np.any(sc.soft & sc.share_ok)), bool(np.any(sc.hard & sc.share_ok)),
                bool(np.any(sc.hard)))

    def candidates(self, wc: float, pm: float, min_share: bool) -> list[_Cand]:
        """Candidates at ``wc``, best first: soft-feasible by objective, then hard by Ms."""
        sc = self.at(wc, pm)
        if sc is None:
            return []
        keep = sc.share_ok if min_share else np.ones(sc.hard.shape, dtype=bool)
        hard, soft, obj = sc.hard & keep, sc.soft & keep, sc.objective
        out = []
        if self.form in ("pidf", "pid") and soft.any():
            out += self._refine(wc, pm, min_share)
        for i in np.flatnonzero(soft)[np.argsort(-obj[soft])][:6]:
            out.append(_Cand(sc.KP[i], sc.KI[i], sc.KD[i], sc.N[i], obj[i], True, sc.Ms[i]))
        weak = hard & ~soft
        for i in np.flatnonzero(weak)[np.argsort(sc.Ms[weak])][:3]:
            out.append(_Cand(sc.KP[i], sc.KI[i], sc.KD[i], sc.N[i], obj[i], False, sc.Ms[i]))
        soft_c = sorted([c for c in out if c.soft], key=lambda c: -c.objective)
        return soft_c + [c for c in out if not c.soft]

    def _largest_ki(self, wc: float, pm: float, N: np.ndarray) -> np.ndarray:
        """Largest soft-feasible ``K_I / (|C(j wc)| wc)`` for each filter ``N`` (nan if none).

        A grid scan finds the last feasible ratio; a bisection (vectorized over the
        filters) then pushes it to the boundary.
        """
        scale = wc / abs(self.P(wc))
        Ng, Xg = np.meshgrid(N, _KI_RATIOS, indexing="ij")
        kp, ki, kd = self.gains(wc, pm, Ng.ravel(), self.sigma * Xg.ravel() * scale)
        feas = self.screen(kp, ki, kd, Ng.ravel(), wc, pm)[1].reshape(Ng.shape)
        found = feas.any(axis=1)
        last = feas.shape[1] - 1 - np.argmax(feas[:, ::-1], axis=1)
        lo = _KI_RATIOS[last]
        hi = lo * (_KI_RATIOS[1] / _KI_RATIOS[0])
        for _ in range(30):
            mid = np.sqrt(lo * hi)
            kp, ki, kd = self.gains(wc, pm, N, self.sigma * mid * scale)
            ok = self.screen(kp, ki, kd, N, wc, pm)[1]
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        return np.where(found, lo, np.nan)

    def _refine(self, wc: float, pm: float, min_share: bool) -> list[_Cand]:
        """The largest K_I over the filter range (for "pid": at its fixed filter)."""
        if self.form == "pid":
            N = np.array([PID_FILTER_FACTOR * wc])
            x = self._largest_ki(wc, pm, N)
        else:
            N = _N_RATIOS * wc
            x = self._largest_ki(wc, pm, N)
            if np.any(np.isfinite(x)):
                # Local refinement of the filter between the best one's neighbours.
                j = int(np.nanargmax(x))
                extra = np.geomspace(N[max(j - 1, 0)], N[min(j + 1, N.size - 1)], 9)[1:-1]
                extra = extra[~np.isin(extra, N)]
                if extra.size:
                    N = np.concatenate([N, extra])
                    x = np.concatenate([x, self._largest_ki(wc, pm, extra)])
        if min_share:
            x = np.where(x >= MIN_INTEGRAL_SHARE, x, np.nan)
        scale = wc / abs(self.P(wc))
        out = []
        order = [i for i in np.argsort(-np.nan_to_num(x, nan=-np.inf)) if np.isfinite(x[i])][:3]
        for i in order:
            for frac in (1.0, 0.99, 0.95):
                kp, ki, kd = self.gains(wc, pm, N[i], self.sigma * x[i] * frac * scale)
                _, s, ms = self.screen(kp, ki, kd, N[i], wc, pm)
                if s[0]:
                    out.append(_Cand(float(kp[0]), float(ki[0]), float(kd[0]), float(N[i]),
                                     float(self.objective(kp, ki)[0]), True, float(ms[0])))
        return out

    # ---- exact verification
    def controller(self, cand: _Cand) -> PidController:
        if self.form == "pi":
            return PidController(cand.KP, cand.KI, 0.0, 0.0, self.b, self.c, "pi")
        if self.form == "pd":
            return PidController(cand.KP, 0.0, cand.KD, cand.N, self.b, self.c, "pd")
        return PidController(cand.KP, cand.KI, cand.KD, cand.N, self.b, self.c, self.form)

    def verify(self, cand: _Cand, wc: float, pm: float):
        """Exact margins of a candidate: ``(controller, margins, hard_ok, soft_ok)``."""
        ctrl = self.controller(cand)
        m = loop_margins(ctrl, plant=self.model)
        wgc = m.gain_crossover_frequencies
        hard = bool(m.stable and wgc.size == 1 and abs(wgc[0] / wc - 1) < 1e-6
                    and m.phase_margins[0] >= pm - _PM_TOL)
        gm_db = np.abs(20 * np.log10(m.gain_margins))
        soft = bool(hard and m.Ms <= MS_MAX and np.all(gm_db >= GM_MIN_DB))
        return ctrl, m, hard, soft

    def pick(self, wc: float, pm: float, need_soft: bool, min_share: bool):
        """The best exactly verified controller at ``wc`` as ``(ctrl, margins, soft)``, or None."""
        fallback = None
        for cand in self.candidates(wc, pm, min_share)[:10]:
            if need_soft and not cand.soft:
                break
            ctrl, m, hard, soft = self.verify(cand, wc, pm)
            if soft:
                return ctrl, m, True
            if hard and fallback is None:
                fallback = (ctrl, m, False)
        return None if need_soft else fallback


# ============================================================== tune_pid

_FORM_LABEL = {"pidf": "PIDF", "pid": "PID", "pi": "PI", "pd": "PD"}


def _validate(model, phase_margin, wc, form, b, c, dt):
    require_siso_continuous(model, "tuning")
    dt = _number("dt", dt)
    if dt <= 0:
        raise DesignError(f"dt must be a positive sample time (s), got {dt:g}", field="dt")
    pm = _number("phase_margin", phase_margin)
    if not 0 < pm < 90:
        raise DesignError(f"phase_margin must be strictly between 0 and 90 degrees, got {pm:g}",
                          field="phase_margin")
    if wc is not None:
        wc = _number("wc", wc)
        if wc <= 0:
            raise DesignError(f"the crossover frequency wc must be positive (rad/s), got {wc:g}",
                              field="wc")
        # A crossover at or above Nyquist cannot be realised by the sampled controller.
        if wc >= np.pi / dt:
            raise DesignError(f"wc = {wc:g} rad/s is not below the Nyquist frequency pi/dt = "
                              f"{np.pi / dt:.4g} rad/s of the {dt:g} s controller sample time",
                              field="wc", hint=f"choose wc below {NYQUIST_FRACTION * np.pi / dt:.4g} "
                              "rad/s, or omit it to let the tuner pick")
    if form not in PID_FORMS:
        raise DesignError(f"form must be one of {', '.join(PID_FORMS)}, got {form!r}", field="form")
    b, c = _number("b", b), _number("c", c)
    if _hf_sign(model) == 0:
        raise DesignError("the model has no input-output path: its transfer function is zero",
                          field="C", hint="check that B reaches the states C measures")
    if form != "pd" and _dc_numerator_sign(model) == 0:
        raise DesignError("the model has a zero at s = 0, which cancels integral action",
                          field="form", hint="use form pd")
    return pm, wc, b, c


def _closest_margin(tuner: _Tuner, pm: float, wcs, min_share: bool) -> float | None:
    """The phase margin in (0, 90) closest to ``pm`` that the form reaches at some ``wcs``."""
    def ok(p):
        return any(tuner.flags(w, p, coarse=True)[1 if min_share else 2] for w in wcs)

    levels = sorted(np.arange(2.5, 90.0, 2.5), key=lambda p: (abs(p - pm), p))
    found = next((p for p in levels if abs(p - pm) > 1e-9 and ok(p)), None)
    if found is None:
        return None
    lo, hi = found, pm  # reachable ... unreachable
    for _ in range(8):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _search_wc(tuner: _Tuner, pm: float, scan: list[float]):
    """Largest crossover on ``scan`` (descending) with a verified controller.

    Preference: all requirements with the integral share; then stability and phase
    margin only, with the share; then without the share. The first crossover found is
    refined upwards by bisection towards the next (infeasible) scan point.
    """
    hard_share = hard_any = None
    for k, w in enumerate(scan):
        soft_ok, hard_ok, hard_no_share = tuner.flags(w, pm)
        if hard_ok and hard_share is None:
            hard_share = w
        if hard_no_share and hard_any is None:
            hard_any = w
        if not soft_ok:
            continue
        lo, hi = w, (scan[k - 1] if k > 0 else None)
        if hi is not None:
            for _ in range(10):
                mid = np.sqrt(lo * hi)
                lo, hi = (mid, hi) if tuner.flags(mid, pm)[0] else (lo, mid)
        for w_try in (lo, w):
            got = tuner.pick(w_try, pm, need_soft=True, min_share=True)
            if got is not None:
                return got
    for w, share in ((hard_share, True), (hard_any, False)):
        if w is not None:
            got = tuner.pick(w, pm, need_soft=False, min_share=share)
            if got is not None:
                return got
    return None


def tune_pid(model: StateSpaceModel, phase_margin: float = 60.0, wc: float | None = None,
             form: str = "pidf", b: float = 1.0, c: float = 1.0, *,
             dt: float = SIMULATION_DT) -> PidTuneResult:
    """Tune a PID for a target phase margin (MATLAB ``pidtune``-like); see the module notes.

    Parameters
    ----------
    model : StateSpaceModel
        Continuous-time SISO plant (may be unstable or integrating).
    phase_margin : float
        Target phase margin in degrees, strictly between 0 and 90.
    wc : float, optional
        Gain-crossover frequency (rad/s). When omitted, the largest crossover up to
        :func:`crossover_limit` that meets the requirements.
    form : {"pidf", "pid", "pi", "pd"}
    b, c : float
        Setpoint weights stored in the controller (they do not change the loop).
    dt : float
        Implementation sample time (s) used by the crossover limit.

    Returns
    -------
    PidTuneResult
        ``success`` is False when only ``Ms <= 2`` / the 6 dB gain margins (or, without
        ``wc``, the 10 % integral share) could not be met; the message says which.

    Raises
    ------
    DesignError
        Invalid arguments, a model without input-output path, or a target phase
        margin no controller of the form reaches with a stable loop (the message
        gives the closest margin that is reachable).

    Examples
    --------
    MATLAB's ``pidtune(tf(1, [1 3 3 1]), 'PI', 0.5205)`` gives K_P = 1.14, K_I = 0.454:

    >>> import atbmw_tool as at
    >>> plant = at.StateSpaceModel(A=[[0, 1, 0], [0, 0, 1], [-1, -3, -3]], B=[[0], [0], [1]],
    ...                            C=[[1, 0, 0]])
    >>> res = at.tune_pid(plant, phase_margin=60, wc=0.5205, form="pi")
    >>> round(res.controller.K_P, 3), round(res.controller.K_I, 3), round(res.phase_margin, 6)
    (1.137, 0.454, 60.0)
    """
    pm, wc_req, b, c = _validate(model, phase_margin, wc, form, b, c, dt)
    label = _FORM_LABEL[form]
    limit = None if wc_req is not None else crossover_limit(model, dt)
    tuner = _Tuner(model, form, b, c, wc_req if wc_req is not None else limit)

    if wc_req is not None:
        picked = tuner.pick(wc_req, pm, need_soft=False, min_share=False)
    else:
        scan = list(limit * 10.0 ** (-np.arange(0, 61) / 20.0))  # 3 decades, 20 a decade
        picked = _search_wc(tuner, pm, scan)

    if picked is None:
        if wc_req is not None:
            where, wcs, share = f"at wc = {wc_req:.4g} rad/s", [wc_req], False
        else:
            where, wcs, share = f"at any crossover up to {limit:.4g} rad/s", scan[::6], True
        best = _closest_margin(tuner, pm, wcs, share)
        best_txt = (f"best phase margin found {best:.2f} deg" if best is not None else
                    "no phase margin between 0 and 90 deg is reachable with a stable loop")
        raise DesignError(f"no {label} reaches a {pm:g} deg phase margin with a stable closed loop "
                          f"{where}; {best_txt}", field="phase_margin",
                          hint="change the target phase margin, wc or form")

    ctrl, m, soft = picked
    w_used = m.gain_crossover_frequency
    pm_used = float(np.min(m.phase_margins))
    why = f"wc limit {limit:.4g} rad/s" if limit is not None else "requested wc"
    msg = (f"{label} K_P={ctrl.K_P:.5g} K_I={ctrl.K_I:.5g} K_D={ctrl.K_D:.5g} N={ctrl.N:.5g}: "
           f"PM {pm_used:.2f} deg at {w_used:.4g} rad/s ({why}), GM {m.gain_margin_db:.2f} dB, "
           f"Ms {m.Ms:.3f}, Mt {m.Mt:.3f}")
    problems = []
    if not soft:
        problems.append(f"Ms <= {MS_MAX:g} and |GM| >= {GM_MIN_DB:g} dB not met")
    if limit is not None and ctrl.has_integrator:
        share = abs(ctrl.K_I / w_used) * abs(tuner.P(w_used))
        if share < MIN_INTEGRAL_SHARE * (1 - 1e-9):
            problems.append(f"integral share {share:.3f} < {MIN_INTEGRAL_SHARE:g} at crossover")
    if problems:
        msg += "; NOT all requirements met: " + ", ".join(problems)
    return PidTuneResult(controller=ctrl, phase_margin=pm_used, wc=float(w_used), margins=m,
                         success=not problems, message=msg, target_phase_margin=pm,
                         wc_limit=limit)
