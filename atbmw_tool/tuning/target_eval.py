"""Figures of candidate controllers on every plant of a design-by-targets problem, batched.

A :class:`ControllerStack` holds ``K`` candidate controllers of one structure (their
continuous and discrete ``(r, y) -> u`` realizations); a :class:`PlantSet` holds every
plant the targets must hold on, each with its sampled model at ``dt`` (the model's own input
delay plus the plant's extra one, exact: :func:`atbmw_tool.lti.discretize.delayed_zoh`).
:func:`evaluate` returns ``(K, n_plants)`` arrays of the figures the targets and the implicit
guards read, in the judged domain (the sampled loop by default, the continuous one on request):

* ``stable`` (the judged loop), ``radius`` (spectral radius of the sampled loop);
* ``phase_margin``, ``gain_margin_db`` (two-sided), ``Ms``, ``delay_margin`` (s),
  ``bandwidth``, ``crossover`` (highest gain crossover), ``peak_u`` (reference step);
* ``roll_off`` (dB): ``|K|`` at the highest gain crossover over ``|K|`` at the Nyquist
  frequency, ``K`` the sampled controller's feedback path ``y -> u``;
* on the sampled loop whichever loop is judged (the loop that runs), when asked:
  ``noise_gain``, the H2 norm of the closed loop from white measurement noise (one
  unit of standard deviation per sample, read by the controller with ``y``) to ``u``
  (:func:`~atbmw_tool.lti.norms.discrete_h2_norm`), and ``overshoot`` (%), the largest
  excess of the step response ``r -> y`` over its final value, at every sample;
* ``moved_pole``: the fastest continuous closed-loop pole that the feedback moved -- a
  pole ``lam`` is *unmoved* when a stable open-loop plant pole ``p`` has
  ``|lam - p| <= UNMOVED_TOLERANCE |p|`` (a drive lag or a Pade pair the loop barely
  touches); nan for a plant known only by its sampled model (an exact delay);
* ``controller_pole`` (``(K,)``): the fastest eigenvalue of the controller itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..analysis.loop_batch import frequency_figures, step_peak
from ..analysis.step_response import overshoot_percent, sampled_step_extremes
from ..lti.connect import servo_loop
from ..lti.discretize import delayed_zoh
from ..lti.freqresp import evaluation_points, frequency_response, siso_response
from ..lti.norms import discrete_h2_norm

__all__ = ["ControllerStack", "PlantSet", "AnalysisPlant", "evaluate", "UNMOVED_TOLERANCE",
           "Figures", "SAMPLE_RATE_LIMIT", "CROSSOVER_RATIO", "USER_TARGETS", "UIE_EFFECT_DB",
           "uie_effect_db", "overshoot_slack", "roll_off_slack", "roll_off"]

#: A closed-loop pole within this relative distance of a stable open-loop plant pole is
#: one that the feedback did not move (it never counts against the sample rate).
UNMOVED_TOLERANCE = 0.05
#: Implicit guard: what the controller places within ``SAMPLE_RATE_LIMIT / dt`` rad/s.
SAMPLE_RATE_LIMIT = 0.5
#: Implicit guard: the loop crosses over below ``CROSSOVER_RATIO`` times the bandwidth.
CROSSOVER_RATIO = 6.0
#: A UIE that changes ``|S|`` at a tenth of the bandwidth by less than this (dB), against
#: the same design with ``K_d = 0``, is not a UIE: the design is written as a plain LQG.
UIE_EFFECT_DB = 1.0
#: The targets a user sets (the others are implicit guards).
USER_TARGETS = ("bandwidth", "phase_margin", "gain_margin", "max_sensitivity",
                "delay_margin", "u_max", "u_noise_rms", "overshoot", "roll_off")


def overshoot_slack(overshoot, limit: float):
    """Normalized slack of an overshoot (%) against its limit (a 0 % limit counts per 1 %)."""
    return (limit - np.asarray(overshoot, dtype=float)) / max(limit, 1.0)


def roll_off_slack(roll_off, limit: float):
    """Normalized slack of a roll-off (dB) against its minimum (counted per 3 dB at least)."""
    return (np.asarray(roll_off, dtype=float) - limit) / max(abs(limit), 3.0)


@dataclass(frozen=True, eq=False)
class AnalysisPlant:
    """One plant of the problem: a continuous model and an input delay (s) added to its own."""

    name: str
    model: object
    delay: float = 0.0
    group: str = "named"   # "named", "identified", "delay" or "lag"


@dataclass(frozen=True, eq=False)
class ControllerStack:
    """``K`` controllers of one structure: ``(r, y) -> u`` continuous and discrete.

    Arrays ``Ac (K, nk, nk)``, ``Bc (K, nk, 2)``, ``Cc (K, 1, nk)``, ``Dc (K, 1, 2)`` and the
    same with ``d`` for the discrete realization at ``dt``.
    """

    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    Cd: np.ndarray
    Dd: np.ndarray
    dt: float
    pid: tuple | None = None   # (KP, KI, KD, N, b, c) arrays of a PID stack

    @property
    def K(self) -> int:
        return self.Ac.shape[0]

    @classmethod
    def of(cls, controllers, dt: float) -> "ControllerStack":
        """Stack controller objects of one structure (``as_lti()`` and ``as_lti(dt)``)."""
        def st(systems):
            return (np.stack([s.A for s in systems]), np.stack([s.B[:, :2] for s in systems]),
                    np.stack([s.C[:1] for s in systems]), np.stack([s.D[:1, :2] for s in systems]))

        (Ac, Bc, Cc, Dc), (Ad, Bd, Cd, Dd) = (st([c.as_lti(d) for c in controllers])
                                              for d in (None, dt))
        return cls(Ac=Ac, Bc=Bc, Cc=Cc, Dc=Dc, Ad=Ad, Bd=Bd, Cd=Cd, Dd=Dd, dt=float(dt))

    @classmethod
    def pid_gains(cls, KP, KI, KD, N, dt: float, b=1.0, c=1.0) -> "ControllerStack":
        """PIDF candidates ``u = K_P (b r - y) + K_I/s (r - y) + K_D N s/(s+N) (c r - y)``.

        States ``[x_i, x_d]`` as :meth:`PidController.as_lti`; the discrete realization
        is its exact ZOH. ``b`` and ``c`` (the set-point weights) broadcast.
        """
        KP, KI, KD, N = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (KP, KI, KD, N))
        K = KP.size
        b, c = (np.broadcast_to(np.asarray(v, dtype=float), (K,)) for v in (b, c))
        a = np.exp(-N * dt)
        Ac = np.zeros((K, 2, 2))
        Ac[:, 1, 1] = -N
        Bc = np.zeros((K, 2, 2))
        Bc[:, 0, 0], Bc[:, 0, 1] = KI, -KI
        Bc[:, 1, 0], Bc[:, 1, 1] = c * N, -N
        Cc = np.zeros((K, 1, 2))
        Cc[:, 0, 0], Cc[:, 0, 1] = 1.0, -KD * N
        Dc = np.zeros((K, 1, 2))
        Dc[:, 0, 0], Dc[:, 0, 1] = b * KP + c * KD * N, -(KP + KD * N)
        Ad = np.zeros((K, 2, 2))
        Ad[:, 0, 0], Ad[:, 1, 1] = 1.0, a
        Bd = np.zeros((K, 2, 2))
        Bd[:, 0, 0], Bd[:, 0, 1] = KI * dt, -KI * dt
        Bd[:, 1, 0], Bd[:, 1, 1] = c * (1 - a), -(1 - a)
        return cls(Ac=Ac, Bc=Bc, Cc=Cc, Dc=Dc, Ad=Ad, Bd=Bd, Cd=Cc.copy(), Dd=Dc.copy(),
                   dt=float(dt), pid=(KP, KI, KD, N, b.copy(), c.copy()))

    def response(self, w, sampled: bool):
        """``G_ur, G_uy`` on the grid, ``(K, N)`` each."""
        if self.pid is not None:
            KP, KI, KD, N, b, c = (v[:, None] for v in self.pid)
            bI, bD = self.pid_basis(w[None, :], N, self.dt, sampled)
            return b * KP + KI * bI + c * KD * bD, -(KP + KI * bI + KD * bD)
        G = frequency_response(*self.realization(sampled),
                               evaluation_points(w, self.dt if sampled else None))[:, :, 0, :]
        return G[..., 0], G[..., 1]

    @staticmethod
    def pid_basis(w, N, dt: float, sampled: bool) -> tuple:
        """``(b_I, b_D)`` of a PIDF at the frequencies ``w`` for filters ``N`` (broadcast):
        ``1/s`` and ``N s/(s + N)``, or their exact ZOH, ``dt/(z - 1)`` and
        ``N (z - 1)/(z - e^{-N dt})``."""
        if sampled:
            z = np.exp(1j * w * dt)
            return dt / (z - 1.0), N * (z - 1.0) / (z - np.exp(-N * dt))
        s = 1j * w
        return 1.0 / s, N * s / (s + N)

    def realization(self, sampled: bool) -> tuple:
        """``(A, B, C, D)`` of the discrete (``sampled``) or the continuous controllers."""
        return (self.Ad, self.Bd, self.Cd, self.Dd) if sampled else \
            (self.Ac, self.Bc, self.Cc, self.Dc)


@dataclass(eq=False)
class _Group:
    """Plants of one state dimension (continuous or sampled), stacked."""

    index: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray               # (k, 1, 1)
    P: np.ndarray               # response on the grid, (k, N)
    stable_poles: np.ndarray | None = None   # (k, m) stable open-loop poles, nan padded


def _stack_group(index, mats, points=None, poles=None):
    """Stack plants of one dimension; their responses at the complex ``points`` if given."""
    A = np.stack([m[0] for m in mats])
    B = np.stack([m[1] for m in mats])
    C = np.stack([m[2] for m in mats])
    D = np.stack([np.asarray(m[3], dtype=float).reshape(1, 1) for m in mats])
    P = None if points is None else siso_response(A, B, C, D, points)
    return _Group(np.asarray(index), A, B, C, D, P, poles)


def _grid(plants, bandwidth, dt, sampled: bool) -> np.ndarray:
    lo, hi = np.log10(bandwidth) - 3, np.log10(bandwidth) + 3
    nyq = np.pi / dt
    if sampled:
        hi = min(hi, np.log10(nyq))
    w = [np.logspace(lo, hi, int(round(100 * (hi - lo))) + 1)]
    for p in plants:
        for lam in np.linalg.eigvals(p.model.A):
            wn, sig = abs(lam), abs(lam.real)
            if abs(lam.imag) > 0 and sig < 0.3 * wn:
                c = abs(lam.imag)
                w.append(np.linspace(max(c - 6 * sig, 10 ** lo), c + 6 * sig, 41))
    w = np.unique(np.concatenate(w))
    w = w[(w >= 10 ** lo) & (w <= 10 ** hi)]
    if sampled:
        w = w[w < nyq * (1 - 1e-6)]
        w = np.unique(np.concatenate([w, nyq * (1 - np.geomspace(3e-2, 1e-6, 12)), [nyq]]))
    return w


class PlantSet:
    """Every plant of a problem, grouped by state dimension, with responses on the grids.

    Parameters
    ----------
    plants : list of AnalysisPlant
        The nominal model first.
    dt : float
    bandwidth : float
        Centre of the frequency grids (rad/s).
    sampled : bool
        The judged domain: the sampled loop (True) or the continuous one.
    """

    def __init__(self, plants, dt: float, bandwidth: float, sampled: bool = True):
        self.plants, self.dt, self.sampled = list(plants), float(dt), bool(sampled)
        self.w = _grid(self.plants, bandwidth, dt, sampled)
        z = evaluation_points(self.w, dt) if sampled else None
        by_n: dict = {}
        zoh = []
        delays = [p.delay + p.model.delay for p in self.plants]
        for i, p in enumerate(self.plants):
            m = p.model
            zoh.append(delayed_zoh(m.A, m.B, m.C, m.D, dt, delays[i]))
            by_n.setdefault(zoh[-1][0].shape[0], []).append(i)
        self.dgroups = [_stack_group(idx, [zoh[i] for i in idx], z) for idx in by_n.values()]
        by_c: dict = {}
        for i, p in enumerate(self.plants):
            if delays[i] == 0:
                by_c.setdefault(p.model.n_states, []).append(i)
        self.cgroups = []
        for idx in by_c.values():
            models = [self.plants[i].model for i in idx]
            stab = [lam[lam.real < 0] for lam in (np.linalg.eigvals(m.A) for m in models)]
            pad = np.full((len(idx), max([len(q) for q in stab] + [1])), np.nan + 0j)
            for j, q in enumerate(stab):
                pad[j, :len(q)] = q
            self.cgroups.append(_stack_group(idx, [(m.A, m.B, m.C, m.D) for m in models],
                                             None if sampled else evaluation_points(self.w),
                                             pad))

    @property
    def n(self) -> int:
        return len(self.plants)


@dataclass(frozen=True, eq=False)
class Figures:
    """``(K, n_plants)`` arrays (``controller_pole`` ``(K,)``); see the module docstring."""

    stable: np.ndarray
    radius: np.ndarray
    phase_margin: np.ndarray
    gain_margin_db: np.ndarray
    Ms: np.ndarray
    delay_margin: np.ndarray
    bandwidth: np.ndarray
    crossover: np.ndarray
    peak_u: np.ndarray
    moved_pole: np.ndarray
    controller_pole: np.ndarray
    roll_off: np.ndarray
    noise_gain: np.ndarray
    overshoot: np.ndarray

    def row(self, k: int) -> "Figures":
        """Candidate ``k`` alone, as ``(1, n_plants)`` arrays."""
        return Figures(**{f: getattr(self, f)[k:k + 1] for f in self.__dataclass_fields__})


def _loops(stack: ControllerStack, g: _Group, sampled: bool) -> tuple:
    """The servo loops of every candidate on every plant of ``g``, candidate-major: ``(K k,
    ...)`` arrays ``(A, B, C, D)`` with inputs ``(r, n)`` (``n`` the measurement noise) and
    outputs ``(y, u)``."""
    ctrl = tuple(M[:, None] for M in stack.realization(sampled))
    cl = servo_loop(ctrl, (g.A[None], g.B[None], g.C[None], g.D[None]), measurement_noise=True)
    return tuple(M.reshape((-1,) + M.shape[2:]) for M in cl)


def _moved(poles, stable_poles):
    """Largest ``|pole|`` among those no stable open-loop pole is within tolerance of."""
    d = np.abs(poles[:, :, None] - stable_poles[:, None, :])
    near = d <= UNMOVED_TOLERANCE * np.abs(stable_poles)[:, None, :]
    moved = ~np.any(np.where(np.isnan(d), False, near), axis=2)
    return np.max(np.where(moved, np.abs(poles), 0.0), axis=1)


def evaluate(stack: ControllerStack, pset: PlantSet, *, step: float | None = None,
             t_end: float | None = None, sampled_figures: bool = False,
             with_roll_off: bool = False) -> Figures:
    """The figures of every candidate of ``stack`` on every plant of ``pset``.

    Parameters
    ----------
    stack : ControllerStack
    pset : PlantSet
    step : float, optional
        Reference step amplitude for ``peak_u`` (nan when not given).
    t_end : float, optional
        Horizon of the step responses (s); by default 60 over the grid's centre frequency.
    sampled_figures : bool
        Also compute ``noise_gain`` and ``overshoot`` (nan otherwise).
    with_roll_off : bool
        Also compute ``roll_off`` (:func:`roll_off`; nan otherwise).

    Returns
    -------
    Figures
    """
    K, n = stack.K, pset.n
    out = {k: np.full((K, n), np.nan) for k in (
        "radius", "phase_margin", "gain_margin_db", "Ms", "delay_margin", "bandwidth",
        "crossover", "peak_u", "moved_pole", "noise_gain", "overshoot")}
    cont_stable = np.ones((K, n), dtype=bool)
    ctrl_pole = np.abs(np.linalg.eigvals(stack.Ac)).max(axis=1) if stack.Ac.shape[1] else \
        np.zeros(K)
    sampled = pset.sampled
    resp = stack.response(pset.w, sampled)
    t_end = t_end if t_end is not None else 60.0 / np.sqrt(pset.w[0] * pset.w[-1])
    for g in pset.cgroups:
        k = g.index.size
        cl = _loops(stack, g, False)
        poles = np.linalg.eigvals(cl[0])
        sp = np.tile(g.stable_poles, (K, 1))
        out["moved_pole"][:, g.index] = _moved(poles, sp).reshape(K, k)
        cont_stable[:, g.index] = (poles.real.max(axis=1) < 0).reshape(K, k)
        if not sampled:
            _fill(out, g, cl, resp, pset, K, step=_StepRun(step, t_end),
                  stable=cont_stable[:, g.index].ravel())
    for g in pset.dgroups:
        k = g.index.size
        cl = _loops(stack, g, True)
        radius = np.abs(np.linalg.eigvals(cl[0])).max(axis=1)
        out["radius"][:, g.index] = radius.reshape(K, k)
        run = _StepRun(step, t_end, sampled_figures)
        if sampled:
            _fill(out, g, cl, resp, pset, K, step=run, stable=radius < 1.0)
        if sampled_figures:
            _fill_sampled(out, g, cl, K, radius < 1.0, pset.dt,
                          run if sampled else run._replace(amplitude=None))
    stable = out["radius"] < 1.0 if sampled else cont_stable
    return Figures(stable=stable, controller_pole=ctrl_pole, roll_off=(
        roll_off(stack, out["crossover"]) if with_roll_off else np.full((K, n), np.nan)), **out)


def roll_off(stack: ControllerStack, crossover) -> np.ndarray:
    """``20 log10 |K(w_c)| / |K(pi/dt)|`` of each candidate's sampled path ``y -> u``.

    Parameters
    ----------
    stack : ControllerStack
    crossover : (K, n) array
        Each plant's highest gain crossover (rad/s) under each candidate; nan or 0 where
        there is none (the roll-off is then nan).

    Returns
    -------
    (K, n) array, dB
    """
    crossover = np.asarray(crossover, dtype=float)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(crossover) & (crossover > 0)
    rows, _ = np.nonzero(ok)
    points = np.concatenate([[np.pi / stack.dt], crossover[ok]])
    gain = np.abs(stack.response(points, True)[1])           # (K, 1 + crossovers)
    at = np.full(crossover.shape, np.nan)
    at[ok] = gain[rows, 1 + np.arange(rows.size)]
    with np.errstate(divide="ignore", invalid="ignore"):
        return 20.0 * np.log10(at / gain[:, :1])


def _fill_sampled(out, g, cl, K, stable, dt, step: _StepRun):
    """The noise gain (n -> u), the step overshoot (r -> y) and, with ``step.amplitude``, the
    step's peak ``|u|``, of the sampled loops of one plant group (stable loops only; nan
    elsewhere), into ``out[:, g.index]``."""
    A, B, C, D = cl
    k = g.index.size
    flat = {key: np.full(K * k, np.nan) for key in ("noise_gain", "overshoot", "peak_u")}
    s = np.flatnonzero(stable)
    if s.size:
        flat["noise_gain"][s] = discrete_h2_norm(A[s], B[s][:, :, 1:2], C[s][:, 1:2],
                                                 D[s][:, 1:2, 1:2])
        dc = siso_response(A[s], B[s][:, :, :1], C[s][:, :1], D[s][:, :1, :1], [1.0])[:, 0].real
        high, low = sampled_step_extremes(A[s], B[s][:, :, :1], C[s][:, :2], D[s][:, :2, :1],
                                          int(np.ceil(step.t_end / dt)))
        flat["overshoot"][s] = overshoot_percent(high[:, 0], low[:, 0], dc)
        flat["peak_u"][s] = abs(step.amplitude or np.nan) * np.maximum(np.abs(high[:, 1]),
                                                                        np.abs(low[:, 1]))
    for key, v in flat.items():
        if key != "peak_u" or step.amplitude is not None:
            out[key][:, g.index] = v.reshape(K, k)


class _StepRun(NamedTuple):
    """The reference step whose peak ``|u|`` is ``peak_u``."""

    amplitude: float | None  #: the step (None: no ``peak_u``)
    t_end: float  #: horizon in s
    with_overshoot: bool = False  #: the sampled peak comes with the overshoot's step


def _fill(out, g, cl, resp, pset, K, *, step: _StepRun, stable):
    """Frequency figures and step peaks of one plant group, into ``out[:, g.index]``, on the
    loop ``pset`` judges (sampled or continuous)."""
    sampled = pset.sampled
    amplitude, t_end = step.amplitude, step.t_end
    k = g.index.size
    A, Br, Ccl, Dcl = cl[0], cl[1][:, :, :1], cl[2], cl[3][:, :, :1]   # input r
    Ux, Ur = Ccl[:, 1:2], Dcl[:, 1:2]
    gr, gy = resp
    L = (-gy[:, None, :] * g.P[None]).reshape(K * k, -1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        T = (g.P[None] * gr[:, None, :]).reshape(K * k, -1) / (1.0 + L)
        # DC of r -> y: the response at z = 1 (sampled) or s = 0; on a pole there, T's first point
        dc = np.abs(siso_response(A, Br, Ccl[:, :1], Dcl[:, :1], [1.0 if sampled else 0.0])[:, 0])
        dc = np.where(np.isfinite(dc), dc, np.abs(T[:, 0]))
    fr = frequency_figures(L, T, dc, pset.w, stable, nyquist=sampled)
    for key, v in fr.items():
        out[key][:, g.index] = v.reshape(K, k)
    if amplitude is not None and np.any(stable) and not (sampled and step.with_overshoot):
        s = np.flatnonzero(stable)
        if sampled:
            hi, lo = sampled_step_extremes(A[s], Br[s], Ux[s], Ur[s], int(np.ceil(t_end / pset.dt)))
            pk = np.maximum(np.abs(hi[:, 0]), np.abs(lo[:, 0]))
        else:
            pk = step_peak(A[s], Br[s], Ux[s], Ur[s], np.linspace(0.0, t_end, 1500))
        flat = np.full(K * k, np.nan)
        flat[s] = abs(amplitude) * pk
        out["peak_u"][:, g.index] = flat.reshape(K, k)
    st = stable.reshape(K, k)
    out["phase_margin"][:, g.index] = np.where(st, out["phase_margin"][:, g.index], -np.inf)
    out["gain_margin_db"][:, g.index] = np.where(st, out["gain_margin_db"][:, g.index], 0.0)


def uie_effect_db(ctrl, model, targets) -> float:
    """How much the UIE changes ``|S|`` at a tenth of the bandwidth on the nominal loop (dB),
    against the same design with ``K_d = 0`` (positive: the UIE lowers the sensitivity)."""
    w = np.array([targets.bandwidth / 10.0])
    m, sampled = model, not targets.continuous
    plant = delayed_zoh(m.A, m.B, m.C, m.D, targets.dt, m.delay) if sampled else \
        (m.A, m.B, m.C, m.D)
    P = siso_response(*plant, evaluation_points(w, targets.dt if sampled else None))[0]
    vals = []
    for c in (ctrl, ctrl.without_uie()):
        gr, gy = ControllerStack.of([c], targets.dt).response(w, sampled)
        vals.append(abs(1.0 / (1.0 - gy[0, 0] * P)))
    return float(20 * np.log10(vals[1] / vals[0]))
