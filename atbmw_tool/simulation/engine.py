"""The closed-loop simulator: a sampled controller on an LTI or nonlinear plant.

Sampling (``mode="discrete"``, the default): the controller runs at ``dt`` (default 1 ms)
as its exact ZOH discretization; the plant input is held over each sample (ZOH). For LTI
plants the plant discretization is exact (matrix exponential); nonlinear plants are
integrated by fixed-step RK4 with ``substeps`` sub-steps per sample. ``mode="continuous"``
runs the continuous-time controller instead: for an LTI plant without saturation or
quantization the continuous closed loop is discretized exactly; otherwise both run at
``dt / substeps`` (an approximation of continuous time that converges as substeps grows).

Per sample k: ``y_k = C x_k``; ``y_meas = Q(y_k + n_k)`` (noise, then quantization);
the controller maps ``(r_k, y_meas)`` to ``u_k``; the plant receives
``sat(u_k) + d_k`` (LTI: disturbance at the input channel; pneumatic: ``d`` is a force).
When the controller has an anti-windup input (``aw``), it receives ``sat(u_k) - u_k``.

Linear runs (LTI plant, no saturation, no quantization) take a fast path: the closed loop
is one discrete LTI system, simulated mode by mode (diagonalization, with a Schur-form
fallback when the eigenvectors are ill conditioned), each mode a first-order recursion run
by ``scipy.signal.lfilter``. Everything else runs a per-sample loop, vectorized over a batch
of plants in :func:`simulate_batch`.

Signals are 1-D arrays over time; ``x_hat`` is ``(n_samples, n_states)``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.linalg as sla
from scipy.signal import lfilter

from ..errors import SimulationError, SimulationFailure
from ..options import check_simulation_options
from ..models import LTISystem, StateSpaceModel, zoh
from ..timegrid import check_run_length
from .metrics import rms
from .stability import warn_if_unstable

__all__ = ["SimResult", "BatchResult", "simulate", "simulate_batch", "closed_loop_discrete",
           "simulate_lti", "DEFAULT_DT"]

DEFAULT_DT = 1e-3
#: Eigenvector condition number above which the modal fast path falls back to Schur form.
MODAL_COND_LIMIT = 1e6


def _single_blas_thread(fn):
    """Run ``fn`` with BLAS limited to one thread.

    The simulator multiplies small matrices (a few states) or skinny ones (states x time);
    for those, OpenBLAS's thread pool costs far more than it gains (measured 10x slower on
    a loaded 2-core machine).
    """

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with _blas_controller().limit(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return wrapper


@functools.cache
def _blas_controller():
    # Inspecting the loaded libraries is the slow part of threadpoolctl; do it once.
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


# ------------------------------------------------------------------ results

@dataclass(frozen=True, eq=False)
class SimResult:
    """One simulated run, every signal sampled at ``t``.

    Attributes
    ----------
    t, r, y, y_meas, u, u_c, d_e_hat, d : (N,) arrays
        Time [s], reference, true plant output, measured output, applied input (after
        saturation), LQG effort, UIE estimate and the disturbance (units of the plant's
        output, input, input, input, and the disturbance's own). For a PID controller
        ``u_c`` is the PID output before saturation and ``d_e_hat`` is 0.
    x_hat : (N, n) array or None
        Observer states of an LQG/UIE-LQG controller.
    plant_states : (N, n_p) array
    info : dict
        Units, options, and the names of the columns.

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.design import KalmanWeights, LqiWeights, UieWeights
    >>> paper_B = at.DesignConfig(lqi=LqiWeights(q=[350, 0, 9e-4]), kalman=KalmanWeights(qn=[5e4, 5e4]),
    ...                           uie=UieWeights(qd=2e8, tau=0.01))
    >>> cat_I = at.StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    >>> cat_II = at.StateSpaceModel(A=[[0, 1], [5.49, -59.61]], B=[[0.113], [26.7]], C=[[1, 0]])
    >>> ctrl = at.design_uie_lqg(cat_I, paper_B)
    >>> t = np.arange(0, 2, 1e-3); r = np.where(t >= 0.5, 5.0, 0.0)
    >>> run = at.simulate(ctrl, cat_I, t, r)
    >>> sorted(run.columns())[:4], run.y.shape
    (['d', 'd_e_hat', 'r', 't'], (2000,))
    """

    t: np.ndarray
    r: np.ndarray
    y: np.ndarray
    y_meas: np.ndarray
    u: np.ndarray
    u_c: np.ndarray
    d_e_hat: np.ndarray
    d: np.ndarray
    x_hat: np.ndarray | None
    plant_states: np.ndarray
    info: dict = field(default_factory=dict)

    def columns(self) -> dict[str, np.ndarray]:
        """The log columns: t, r, y, y_meas, u, u_c, d_e_hat, d, x_hat_1..n."""
        cols = {"t": self.t, "r": self.r, "y": self.y, "y_meas": self.y_meas, "u": self.u,
                "u_c": self.u_c, "d_e_hat": self.d_e_hat, "d": self.d}
        if self.x_hat is not None:
            for i in range(self.x_hat.shape[1]):
                cols[f"x_hat_{i + 1}"] = self.x_hat[:, i]
        return cols

    def to_dataframe(self):
        """The columns as a pandas DataFrame (pandas imported lazily)."""
        import pandas as pd

        return pd.DataFrame(self.columns())

    @property
    def error(self) -> np.ndarray:
        return self.y - self.r


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Metrics of many runs, without their traces.

    Attributes
    ----------
    rms_error, max_error, iae : (n_plants,) arrays
        Of ``y - r``.
    alpha_II : (n_plants,) array
        ``RMS(y - y_reference)`` against the reference run's output.
    nrte : (n_plants,) array
        ``alpha_II / alpha_I * 100`` with alpha_I of the reference run, in percent.
    alpha_I : float
    stable : (n_plants,) bool array
        False where the run blew up (non-finite or beyond ``blowup_limit``).
    max_abs_u : (n_plants,) array
    """

    rms_error: np.ndarray
    max_error: np.ndarray
    iae: np.ndarray
    alpha_II: np.ndarray
    nrte: np.ndarray
    alpha_I: float
    stable: np.ndarray
    max_abs_u: np.ndarray


# ------------------------------------------------------------------ helpers

def _index(names, name):
    return names.index(name) if name in names else None


def _controller_lti(controller, dt: float | None) -> LTISystem:
    try:
        k = controller.as_lti(dt)
    except AttributeError:
        raise SimulationError(f"{type(controller).__name__} is not a controller (no as_lti)") from None
    if k.input_names[:2] != ("r", "y") or k.output_names[0] != "u":
        raise SimulationError("controller must take inputs (r, y) and give u first")
    return k


def _grid(t, r, dt):
    t = np.asarray(t, dtype=float).ravel()
    r = np.asarray(r, dtype=float).ravel()
    if t.size != r.size:
        raise SimulationError(f"t and r differ in length ({t.size} and {r.size})", field="reference")
    if t.size < 2:
        raise SimulationError("the reference needs at least two samples", field="reference")
    if not np.isfinite(t).all():
        raise SimulationError("t contains NaN or Inf", field="reference.t")
    if not np.isfinite(r).all():
        bad = np.flatnonzero(~np.isfinite(r))
        raise SimulationError(f"r contains NaN or Inf (first at t = {t[bad[0]]:.6g} s)",
                              field="reference.r")
    steps = np.diff(t)
    if steps.min() <= 0:
        k = int(np.flatnonzero(steps <= 0)[0])
        raise SimulationError(f"t is not strictly increasing (at sample {k + 1}, t = {t[k + 1]:.6g} s)",
                              field="reference.t")
    if not (np.isfinite(dt) and dt > 0):
        raise SimulationError(f"dt must be a positive sample time, got {dt}", field="dt")
    check_run_length(float(t[-1] - t[0]), dt, field="reference.t")
    n = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    grid = t[0] + np.arange(n) * dt
    if t.size == n:
        off = t - grid
        np.abs(off, out=off)
        if off.max() <= 1e-9 * max(1.0, abs(t[-1])):
            return grid, r
    return grid, np.interp(grid, t, r)


def _disturbance(disturbance, t_grid, t_ref):
    if disturbance is None:
        return np.zeros_like(t_grid)
    if callable(disturbance):
        evaluate = getattr(disturbance, "evaluate", None)
        d = np.asarray(evaluate(t_grid) if evaluate else disturbance(t_grid), dtype=float)
        d = np.broadcast_to(d, t_grid.shape).astype(float)
    else:
        d = np.asarray(disturbance, dtype=float).ravel()
        if d.size == t_grid.size:
            pass
        elif d.size == np.asarray(t_ref).size:
            d = np.interp(t_grid, np.asarray(t_ref, dtype=float).ravel(), d)
        else:
            raise SimulationError(f"disturbance has {d.size} samples, the reference {np.size(t_ref)}",
                                  field="disturbance")
    bad = np.flatnonzero(~np.isfinite(d))
    if bad.size:
        raise SimulationError(f"disturbance is NaN or Inf at t = {t_grid[bad[0]]:.6g} s",
                              field="disturbance")
    return d


def _is_lti(plant) -> bool:
    return isinstance(plant, StateSpaceModel)


def _check_plant(plant):
    if _is_lti(plant):
        if plant.dt is not None:
            raise SimulationError("the plant must be a continuous-time model", field="domain")
        if not plant.is_siso:
            raise SimulationError("the plant must be SISO", field="B")
        if np.any(plant.D):
            raise SimulationError("the plant must be strictly proper (D = 0)", field="D")
    elif not all(hasattr(plant, a) for a in ("step", "output", "initial_state")):
        raise SimulationError(f"{type(plant).__name__} is not a plant")


def _offsets(controller, plant) -> tuple[float, float, float, float]:
    """``(u_c0, y_c0, u_p0, y_p0)``: operating points of the controller's nominal model and of
    an LTI plant (a linearization maps ``u - u0`` to ``y - y0``); zeros otherwise."""
    nom = getattr(controller, "nominal_model", None)
    u_c0, y_c0 = (nom.u0, nom.y0) if nom is not None else (0.0, 0.0)
    u_p0, y_p0 = (plant.u0, plant.y0) if _is_lti(plant) else (0.0, 0.0)
    return u_c0, y_c0, u_p0, y_p0


def plant_units(plant) -> tuple[str, str]:
    """(input unit, output unit) of an LTI model or a nonlinear plant."""
    if _is_lti(plant):
        return plant.input.unit, plant.output.unit
    return plant.input_unit, plant.output_unit


def _check_units(controller, plant):
    nominal = getattr(controller, "nominal_model", None)
    if nominal is None:
        return
    for what, a, b in zip(("input", "output"), (nominal.input.unit, nominal.output.unit),
                          plant_units(plant)):
        if a != b:
            raise SimulationError(f"plant {what} unit '{b}' differs from the controller's "
                                  f"nominal model '{a}'", field=f"{what}.unit",
                                  hint="convert the plant to the controller's units")


# ------------------------------------------------------------------ linear fast path

def closed_loop_discrete(k: LTISystem, Ad, Bd, Cp) -> LTISystem:
    """Discrete closed loop of controller ``k`` and ZOH plant ``(Ad, Bd, Cp)``.

    Inputs ``(r, d, n)`` (reference, input disturbance, measurement noise); outputs
    ``(y, y_meas, <controller outputs>)``; states ``[x_plant; x_controller]``.
    """
    n_p, n_k = Ad.shape[0], k.A.shape[0]
    ir, iy = 0, 1
    Bkr, Bky = k.B[:, ir:ir + 1], k.B[:, iy:iy + 1]
    Dkr, Dky = k.D[:, ir:ir + 1], k.D[:, iy:iy + 1]
    # u = Ck xi + Dkr r + Dky (Cp x + n)
    Cu_x, Cu_k = Dky[0:1] @ Cp, k.C[0:1]
    A = np.block([[Ad + Bd @ Cu_x, Bd @ Cu_k], [Bky @ Cp, k.A]])
    B = np.block([[Bd @ Dkr[0:1], Bd, Bd @ Dky[0:1]], [Bkr, np.zeros((n_k, 1)), Bky]])
    C = np.vstack([np.hstack([Cp, np.zeros((1, n_k))]), np.hstack([Cp, np.zeros((1, n_k))]),
                   np.hstack([Dky @ Cp, k.C])])
    D = np.vstack([np.zeros((1, 3)), [[0.0, 0.0, 1.0]],
                   np.hstack([Dkr, np.zeros((k.C.shape[0], 1)), Dky])])
    states = tuple(f"x_{i + 1}" for i in range(n_p)) + k.state_names
    return LTISystem(A, B, C, D, k.dt, ("r", "d", "n"), ("y", "y_meas") + k.output_names, states)


def simulate_lti(A, B, C, D, W, z0=None, state_index=None) -> tuple[np.ndarray, np.ndarray]:
    """Outputs and states of ``z[k+1] = A z[k] + B w[k]``, ``o[k] = C z[k] + D w[k]``.

    Parameters
    ----------
    A : (n, n), B : (n, m), C : (p, n), D : (p, m) arrays
    W : (N, m) array
        Inputs over time.
    z0 : (n,) array, optional
    state_index : sequence of int, optional
        States to return (all by default).

    Returns
    -------
    outputs : (N, p) array
    states : (N, len(state_index)) array

    Notes
    -----
    Each mode of ``A`` is a recursion solved by ``scipy.signal.lfilter`` in real
    arithmetic: a first-order filter per real eigenvalue, two second-order filters per
    complex pair (exact up to rounding). When the eigenvector matrix is ill conditioned,
    the complex Schur form is used instead and the triangular recursion is solved from
    the last state up.
    """
    n = A.shape[0]
    z0 = np.zeros(n) if z0 is None else np.asarray(z0, dtype=float)
    idx = np.arange(n) if state_index is None else np.asarray(state_index, dtype=int)
    WT = np.ascontiguousarray(np.asarray(W, dtype=float).T)  # (m, N): time along rows
    lam, V = np.linalg.eig(A)
    p = C.shape[0]
    if np.linalg.cond(V) < MODAL_COND_LIMIT:
        QT, Vq = _modal_coordinates(lam, V, B, WT, z0)
        # (p + k, N) with time contiguous: skinny products are far faster in this layout
        M = np.vstack([C @ Vq.T, Vq.T[idx]]) @ QT
        M[:p] += D @ WT
        return M[:p].T, M[p:].T
    Z = _schur_states(A, B, W, z0)
    return Z @ C.T + W @ D.T, Z[:, idx]


def _modal_coordinates(lam, V, B, WT, z0):
    """Real modal coordinates ``QT`` (n, N) and ``Vq`` (n, n) with ``z = Vq.T @ QT``.

    A real eigenvalue gives one coordinate ``q[k+1] = lam q[k] + drive[k]``, one first-order
    ``lfilter``. A complex pair is run once as the upper mode's real part (a second-order
    real filter); its imaginary part follows algebraically from
    ``Re q[k+1] = sig Re q[k] - om Im q[k] + Re drive[k]``. The pair contributes
    ``2 (Re q Re v' - Im q Im v')``.
    """
    Vi = np.linalg.inv(V)
    m, N = WT.shape
    n = V.shape[0]
    is_real = np.abs(lam.imag) <= 1e-12 * np.maximum(1.0, np.abs(lam))
    G = Vi @ B  # (n, m) modal input gains
    q0 = Vi @ z0
    QT = np.empty((n, N))
    rows = []
    r = 0
    k = None
    for i in np.flatnonzero(is_real):
        lr = lam[i].real
        g = G[i].real
        QT[r] = lfilter([0.0, 1.0], [1.0, -lr], g @ WT if m > 1 else g[0] * WT[0])
        if q0[i].real:
            k = np.arange(N) if k is None else k
            QT[r] += q0[i].real * lr ** k
        rows.append(V[:, i].real)
        r += 1
    for i in np.flatnonzero(~is_real & (lam.imag > 0)):
        sig, om = lam[i].real, lam[i].imag
        # Re q = z^-1 [(1 - sig z^-1) dr - om z^-1 di] / (1 - 2 sig z^-1 + |lam|^2 z^-2),
        # with dr + j di = g @ w; one filter per input signal.
        den = [1.0, -2.0 * sig, sig * sig + om * om]
        qr = np.zeros(N)
        for j in range(m):
            gr, gi = G[i, j].real, G[i, j].imag
            if gr or gi:
                qr += lfilter([0.0, gr, -gr * sig - gi * om], den, WT[j])
        dr = G[i].real @ WT if m > 1 else G[i, 0].real * WT[0]
        di = G[i].imag @ WT if m > 1 else G[i, 0].imag * WT[0]
        if q0[i]:
            k = np.arange(N) if k is None else k
            free = q0[i] * lam[i] ** k
            qr = qr + free.real
        if om > 1e-4 * abs(lam[i]):
            # Im q[k] = (sig Re q[k] + Re d[k] - Re q[k+1]) / om, in place: no temporaries
            qi = np.multiply(qr, sig)
            head = qi[:-1]
            head += dr[:-1]
            head -= qr[1:]
            head /= om
            qi[-1] = _last_imag(lam[i], qr, dr, di, qi)
        else:  # nearly real pair: dividing by om would amplify rounding, filter instead
            qi = lfilter([0.0, 1.0, -sig], den, di) + lfilter([0.0, 0.0, om], den, dr)
            if q0[i]:
                qi = qi + free.imag
        QT[r], QT[r + 1] = qr, qi
        rows += [2.0 * V[:, i].real, -2.0 * V[:, i].imag]
        r += 2
    return QT, np.vstack(rows)


def _last_imag(lam, qr, dr, di, qi):
    """Im q at the last sample, propagated from the one before (q[k+1] = lam q[k] + d[k])."""
    if qr.size < 2:
        return 0.0
    prev = complex(qr[-2], qi[-2])
    return (lam * prev + complex(dr[-2], di[-2])).imag


def _schur_states(A, B, W, z0):
    """States by the complex Schur form, solved from the last state up (any A)."""
    n = A.shape[0]
    T, U = sla.schur(A.astype(complex), output="complex")
    drive = W @ (U.conj().T @ B).T
    q0 = U.conj().T @ z0
    Q = np.empty((W.shape[0], n), dtype=complex)
    for i in range(n - 1, -1, -1):
        coupling = Q[:, i + 1:] @ T[i, i + 1:] if i < n - 1 else 0.0
        Q[:, i] = _first_order(T[i, i], drive[:, i] + coupling, q0[i])
    return (Q @ U.T).real


def _first_order(lam, drive, q0):
    """``q[k+1] = lam q[k] + drive[k]``, ``q[0] = q0``; returns q[0..N-1]."""
    out = np.empty(drive.shape[0], dtype=np.result_type(lam, drive))
    out[0] = q0
    if drive.shape[0] > 1:
        out[1:] = lfilter([1.0], [1.0, -lam], drive[:-1], zi=[lam * q0])[0]
    return out


# ------------------------------------------------------------------ main entry

@_single_blas_thread
def simulate(controller, plant, t, r, *, disturbance=None, dt: float = DEFAULT_DT,
             u_limits: tuple[float, float] | None = None, quantization: float | None = None,
             noise_std: float = 0.0, seed: int | None = None, mode: str = "discrete",
             substeps: int = 10, x0=None, check_every: int = 1000) -> SimResult:
    """Simulate ``controller`` on ``plant`` tracking ``r``.

    Parameters
    ----------
    controller : UieLqgController or PidController
        Anything whose ``as_lti(dt)`` has inputs ``(r, y[, aw])`` and ``u`` as output 0.
    plant : StateSpaceModel or PneumaticCylinder
        Continuous-time LTI model, or a nonlinear plant with ``step``/``output``.
    t, r : (N,) arrays
        Reference samples; resampled linearly onto a grid of step ``dt`` from ``t[0]``.
    disturbance : callable, (N,) array or None
        ``d(t)``: at the plant input (LTI, input units) or the load force (pneumatic, N).
        An :class:`~atbmw_tool.simulation.expressions.Expression` is evaluated with checks.
    dt : float
        Controller sample time in s.
    u_limits : (lo, hi), optional
        Actuator saturation in input units.
    quantization : float, optional
        Sensor resolution in output units (the paper's actuators: 0.1 mm).
    noise_std : float
        Standard deviation of white sensor noise (output units), seeded by ``seed``.
    mode : {"discrete", "continuous"}
    substeps : int
        RK4 sub-steps per sample for nonlinear plants (and continuous mode with nonlinearities).
    x0 : array, optional
        Initial plant state (LTI: zeros; pneumatic: rest at its ``initial_state()``).

    seed : int, optional
        Seed of the sensor noise (a non-negative integer).
    check_every : int
        The nonlinear loop checks for a blow-up every this many samples.

    Returns
    -------
    SimResult

    Examples
    --------
    Actuator B's UIE-LQG of Table II on its nominal model: no mismatch, so the unknown-input
    estimate stays at zero (the paper's Fig. 7), and y settles on the 5 mm step.

    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.design import KalmanWeights, LqiWeights, UieWeights
    >>> paper_B = at.DesignConfig(lqi=LqiWeights(q=[350, 0, 9e-4]), kalman=KalmanWeights(qn=[5e4, 5e4]),
    ...                           uie=UieWeights(qd=2e8, tau=0.01))
    >>> cat_I = at.StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    >>> cat_II = at.StateSpaceModel(A=[[0, 1], [5.49, -59.61]], B=[[0.113], [26.7]], C=[[1, 0]])
    >>> ctrl = at.design_uie_lqg(cat_I, paper_B)
    >>> t = np.arange(0, 2, 1e-3); r = np.where(t >= 0.5, 5.0, 0.0)
    >>> run = at.simulate(ctrl, cat_I, t, r)
    >>> round(float(run.y[-1]), 3), bool(np.abs(run.d_e_hat).max() < 1e-9)
    (5.001, True)
    """
    opts = check_simulation_options(mode=mode, u_limits=u_limits, quantization=quantization,
                                    noise_std=noise_std, substeps=substeps, seed=seed)
    mode, u_limits, quantization, noise_std = opts.mode, opts.u_limits, opts.quantization, opts.noise_std
    _check_plant(plant)
    _check_units(controller, plant)
    warn_if_unstable(controller, plant, dt=dt, mode=mode)  # the library runs it anyway
    t_grid, r_grid = _grid(t, r, dt)
    d = _disturbance(disturbance, t_grid, t)
    N = t_grid.size
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal(N) * noise_std if noise_std > 0 else np.zeros(N)
    info = {"dt": dt, "mode": mode, "u_limits": u_limits, "quantization": quantization,
            "noise_std": noise_std, "seed": seed, "substeps": substeps}

    linear = _is_lti(plant) and u_limits is None and quantization is None
    offsets = _offsets(controller, plant)
    if linear:
        res = _run_linear(controller, plant, r_grid, d, noise, dt, mode, x0, offsets)
    else:
        fine = mode == "continuous"
        with np.errstate(over="ignore", invalid="ignore"):  # blow-ups are detected and reported
            res = _run_loop(controller, plant, r_grid, d, noise, dt, u_limits, quantization,
                            substeps if fine else 1, int(substeps), x0, check_every, t_grid,
                            offsets)
    y, y_meas, u, u_c, de, x_hat, xp = res
    return SimResult(t=t_grid, r=r_grid, y=y, y_meas=y_meas, u=u, u_c=u_c, d_e_hat=de, d=d,
                     x_hat=x_hat, plant_states=xp, info={**info, "path": "linear" if linear else "loop"})


def _split_outputs(k: LTISystem, O: np.ndarray, offset: int):
    u = O[:, offset]
    iuc, ide = _index(k.output_names, "u_c"), _index(k.output_names, "d_e_hat")
    u_c = O[:, offset + iuc] if iuc is not None else u.copy()
    de = O[:, offset + ide] if ide is not None else np.zeros_like(u)
    return u, u_c, de


def _xhat_cols(k: LTISystem):
    return [i for i, s in enumerate(k.state_names) if s.startswith("x_hat_")]


def _closed_loop(controller, plant, dt, mode):
    """The sampled closed loop (inputs r, d, n) and the controller's LTI form."""
    if mode == "discrete":
        k = _controller_lti(controller, dt)
        Ad, Bd = zoh(plant.A, plant.B, dt)
        cl = closed_loop_discrete(k, Ad, Bd, plant.C)
    else:
        k = _controller_lti(controller, None)
        clc = closed_loop_discrete(k, plant.A, plant.B, plant.C)  # continuous: same algebra
        Ad, Bd = zoh(clc.A, clc.B, dt)
        cl = LTISystem(Ad, Bd, clc.C, clc.D, dt, clc.input_names, clc.output_names, clc.state_names)
    return cl, k


def _run_linear(controller, plant, r, d, noise, dt, mode, x0, offsets):
    u_c0, y_c0, u_p0, y_p0 = offsets
    # In deviation coordinates the offsets are constant inputs: the controller sees r - y_c0
    # and y - y_c0, the plant receives u + u_c0 - u_p0.
    if y_c0:
        r = r - y_c0
    if u_c0 - u_p0:
        d = d + (u_c0 - u_p0)
    if y_p0 - y_c0:
        noise = noise + (y_p0 - y_c0)
    n_p = plant.n_states
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below
        cl, k = _closed_loop(controller, plant, dt, mode)
    _require_finite_step(cl, plant, dt)
    # Only the inputs that are present: most runs have no disturbance and no noise.
    used = [0] + [j for j, w in ((1, d), (2, noise)) if np.any(w)]
    W = np.column_stack([(r, d, noise)[j] for j in used])
    z0 = np.zeros(cl.A.shape[0])
    if x0 is not None:
        z0[:n_p] = np.asarray(x0, dtype=float)
    xh = _xhat_cols(k)
    keep = list(range(n_p)) + [n_p + i for i in xh]
    O, Z = simulate_lti(cl.A, cl.B[:, used], cl.C, cl.D[:, used], W, z0, state_index=keep)
    if not np.isfinite(O).all():
        bad = int(np.flatnonzero(~np.all(np.isfinite(O), axis=1))[0])
        raise SimulationFailure(f"simulation blew up: non-finite state at t = {bad * dt:.6g} s")
    u, u_c, de = _split_outputs(k, O, 2)
    x_hat = Z[:, n_p:] if xh else None
    y, y_meas = O[:, 0], O[:, 1]
    if y_p0 or y_c0 or u_c0:
        y, y_meas, u, u_c = y + y_p0, y_meas + y_c0, u + u_c0, u_c + u_c0
    return y, y_meas, u, u_c, de, x_hat, Z[:, :n_p]


def _require_finite_step(cl: LTISystem, plant: StateSpaceModel, dt: float) -> None:
    """The one-sample transition must be finite, or the run blows up at the first step."""
    if np.all(np.isfinite(cl.A)) and np.all(np.isfinite(cl.B)):
        return
    growth = float(np.max(np.linalg.eigvals(plant.A).real)) if np.isfinite(plant.A).all() else np.inf
    raise SimulationFailure(f"simulation blew up: non-finite state at t = {dt:.6g} s (the one-sample "
                          f"transition overflows; the plant has a pole with real part {growth:.3g} "
                          "rad/s)", field="A", hint="check the plant's A matrix and its units")


def _run_loop(controller, plant, r, d, noise, dt, u_limits, quantization, fine, substeps, x0,
              check_every, t_grid, offsets):
    """Per-sample loop; ``fine > 1`` runs the controller at dt/fine (continuous mode)."""
    h = dt / fine
    k = _controller_lti(controller, h)
    iaw = _index(k.input_names, "aw")
    Ak, Ck = k.A, k.C
    Bkr, Bky = k.B[:, 0].copy(), k.B[:, 1].copy()
    Bkaw = k.B[:, iaw].copy() if iaw is not None else None
    Dkr, Dky = k.D[:, 0].copy(), k.D[:, 1].copy()
    lo, hi = u_limits if u_limits is not None else (-np.inf, np.inf)
    q = quantization
    lti = _is_lti(plant)
    if lti:
        Ad, Bd = zoh(plant.A, plant.B, h)
        Bd = Bd[:, 0]
        Cp = plant.C[0]
        x = np.zeros(plant.n_states) if x0 is None else np.asarray(x0, dtype=float).copy()
    else:
        x = plant.initial_state() if x0 is None else np.asarray(x0, dtype=float).copy()
    N = r.size
    xi = np.zeros(Ak.shape[0])
    n_out = Ck.shape[0]
    out = np.empty((N, n_out))
    ys = np.empty(N)
    yms = np.empty(N)
    us = np.empty(N)
    xh = _xhat_cols(k)
    xhat = np.empty((N, len(xh))) if xh else None
    xp = np.empty((N, x.size))
    plant_sub = max(1, substeps // fine) if not lti else 1
    u_c0, y_c0, u_p0, y_p0 = offsets
    r = r - y_c0
    for i in range(N):
        for j in range(fine):
            y = float(Cp @ x) + y_p0 if lti else float(plant.output(x))
            ym = y + noise[i]
            if q is not None:
                ym = q * np.round(ym / q)
            o = Ck @ xi + Dkr * r[i] + Dky * (ym - y_c0)
            u = o[0] + u_c0
            us_ = min(max(u, lo), hi)
            if j == 0:
                ys[i], yms[i], out[i], us[i], xp[i] = y, ym, o, us_, x
                if xhat is not None:
                    xhat[i] = xi[xh]
            nxt = Ak @ xi + Bkr * r[i] + Bky * (ym - y_c0)
            if Bkaw is not None and us_ != u:
                nxt = nxt + Bkaw * (us_ - u)
            xi = nxt
            if lti:
                x = Ad @ x + Bd * (us_ - u_p0 + d[i])
            else:
                x = plant.step(x, us_, d[i], h, plant_sub)
        if (i + 1) % check_every == 0 or i == N - 1:
            if not (np.all(np.isfinite(x)) and np.all(np.isfinite(xi))):
                seen = np.flatnonzero(~np.isfinite(ys[: i + 1]) | ~np.isfinite(us[: i + 1]))
                when = t_grid[seen[0]] if seen.size else t_grid[i]
                raise SimulationFailure(f"simulation blew up: non-finite state at t = {when:.6g} s",
                                      hint="the loop is unstable on this plant; check the controller")
    iuc, ide = _index(k.output_names, "u_c"), _index(k.output_names, "d_e_hat")
    u_c = (out[:, iuc] if iuc is not None else out[:, 0]) + u_c0
    de = out[:, ide] if ide is not None else np.zeros(N)
    return ys, yms, us, u_c, de, xhat, xp


# ------------------------------------------------------------------ batch

@_single_blas_thread
def simulate_batch(controller, plants, t, r, *, disturbance=None, dt: float = DEFAULT_DT,
                   u_limits: tuple[float, float] | None = None, quantization: float | None = None,
                   noise_std: float = 0.0, seed: int | None = None, reference_output=None,
                   blowup_limit: float = 1e9, progress: Callable[[int, int], None] | None = None
                   ) -> BatchResult:
    """Run one controller on many LTI plants at once and return their metrics.

    The loop over time is vectorized over the batch and keeps only running sums, so memory
    is O(n_plants), not O(n_plants * N).

    Parameters
    ----------
    controller : UieLqgController or PidController
    plants : sequence of StateSpaceModel
        All with the same number of states (continuous, SISO, D = 0).
    t, r : (N,) arrays
    reference_output : (N,) array, optional
        ``y_I`` for alpha_II and NRTE; by default the run on the controller's nominal model
        (same options, no noise).
    blowup_limit : float
        A run whose plant state exceeds this magnitude is marked unstable and frozen.
    progress : callable(done, total), optional
        Called as the run advances.
    disturbance : callable, (N,) array or None
        As in :func:`simulate`.
    dt : float
        Controller sample time in s.
    u_limits : (lo, hi), optional
        Actuator saturation in input units.
    quantization : float, optional
        Sensor resolution in output units.
    noise_std : float
        Standard deviation of white sensor noise.
    seed : int, optional
        Noise seed.

    Returns
    -------
    BatchResult

    Examples
    --------
    The nominal model and the Category II plant (the wing's un-modelled dynamics) in one
    call; NRTE is against the nominal run, so it is 0 for the first plant.

    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.design import KalmanWeights, LqiWeights, UieWeights
    >>> paper_B = at.DesignConfig(lqi=LqiWeights(q=[350, 0, 9e-4]), kalman=KalmanWeights(qn=[5e4, 5e4]),
    ...                           uie=UieWeights(qd=2e8, tau=0.01))
    >>> cat_I = at.StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    >>> cat_II = at.StateSpaceModel(A=[[0, 1], [5.49, -59.61]], B=[[0.113], [26.7]], C=[[1, 0]])
    >>> ctrl = at.design_uie_lqg(cat_I, paper_B)
    >>> t = np.arange(0, 2, 1e-3); r = np.where(t >= 0.5, 5.0, 0.0)
    >>> batch = at.simulate_batch(ctrl, [cat_I, cat_II], t, r)
    >>> np.round(batch.nrte, 2).tolist(), batch.stable.tolist()
    ([0.0, 17.17], [True, True])
    """
    opts = check_simulation_options(u_limits=u_limits, quantization=quantization,
                                    noise_std=noise_std, seed=seed)
    u_limits, quantization, noise_std = opts.u_limits, opts.quantization, opts.noise_std
    plants = list(plants)
    if not plants:
        raise SimulationError("simulate_batch needs at least one plant")
    for p in plants:
        if not _is_lti(p):
            raise SimulationError("simulate_batch takes LTI plants (StateSpaceModel)")
        _check_plant(p)
        _check_units(controller, p)
    n_p = plants[0].n_states
    if any(p.n_states != n_p for p in plants):
        raise SimulationError("all plants of a batch must have the same number of states")
    t_grid, r_grid = _grid(t, r, dt)
    d = _disturbance(disturbance, t_grid, t)
    N = t_grid.size
    if reference_output is None:
        nominal = getattr(controller, "nominal_model", None)
        if nominal is None:
            raise SimulationError("give reference_output (y_I) for a controller without a nominal model")
        ref = simulate(controller, nominal, t_grid, r_grid, disturbance=d, dt=dt, u_limits=u_limits,
                       quantization=quantization)
        y_I = ref.y
    else:
        y_I = np.asarray(reference_output, dtype=float).ravel()
        if y_I.size != N:
            raise SimulationError(f"reference_output has {y_I.size} samples, the grid {N}")
    alpha_I = rms(y_I - r_grid)

    k = _controller_lti(controller, dt)
    iaw = _index(k.input_names, "aw")
    b = len(plants)
    AdT = np.empty((b, n_p, n_p))
    Bd = np.empty((b, n_p))
    Cp = np.empty((b, n_p))
    for j, p in enumerate(plants):
        A_, B_ = zoh(p.A, p.B, dt)
        AdT[j], Bd[j], Cp[j] = A_.T, B_[:, 0], p.C[0]
    AkT = k.A.T
    Ck0 = k.C[0]
    Bkr, Bky = k.B[:, 0], k.B[:, 1]
    Bkaw = k.B[:, iaw] if iaw is not None else None
    Dkr0, Dky0 = k.D[0, 0], k.D[0, 1]
    lo, hi = u_limits if u_limits is not None else (-np.inf, np.inf)
    rng = np.random.default_rng(seed)
    x = np.zeros((b, n_p))
    xi = np.zeros((b, k.A.shape[0]))
    sse = np.zeros(b)
    sse_I = np.zeros(b)
    emax = np.zeros(b)
    iae = np.zeros(b)
    umax = np.zeros(b)
    alive = np.ones(b, dtype=bool)
    chunk = 1000
    for c0 in range(0, N, chunk):
        c1 = min(N, c0 + chunk)
        noise = rng.standard_normal((c1 - c0, b)) * noise_std if noise_std > 0 else None
        for i in range(c0, c1):
            y = np.einsum("bj,bj->b", Cp, x)
            ym = y if noise is None else y + noise[i - c0]
            if quantization is not None:
                ym = quantization * np.round(ym / quantization)
            u = xi @ Ck0 + Dkr0 * r_grid[i] + Dky0 * ym
            us = np.clip(u, lo, hi)
            e = y - r_grid[i]
            sse += e * e
            eI = y - y_I[i]
            sse_I += eI * eI
            np.maximum(emax, np.abs(e), out=emax)
            iae += np.abs(e)
            np.maximum(umax, np.abs(us), out=umax)
            xi_new = xi @ AkT + np.outer(ym, Bky) + r_grid[i] * Bkr
            if Bkaw is not None and u_limits is not None:
                xi_new += np.outer(us - u, Bkaw)
            xi = xi_new
            x = np.einsum("bij,bi->bj", AdT, x) + Bd * (us + d[i])[:, None]
        bad = ~np.isfinite(x).all(axis=1) | (np.abs(x).max(axis=1) > blowup_limit)
        if bad.any():
            alive &= ~bad
            x[bad] = 0.0
            xi[bad] = 0.0
        if progress is not None:
            progress(c1, N)
    nan = np.where(alive, 1.0, np.nan)
    a2 = np.sqrt(sse_I / N) * nan
    return BatchResult(rms_error=np.sqrt(sse / N) * nan, max_error=emax * nan, iae=iae * dt * nan,
                       alpha_II=a2, nrte=100.0 * a2 / alpha_I if alpha_I > 0 else a2 * np.nan,
                       alpha_I=alpha_I, stable=alive, max_abs_u=umax * nan)
