"""Closed-loop runs of a MIMO plant, each controller holding its own channels.

:func:`simulate_mimo` samples a continuous MIMO plant by ZOH (scipy's ``expm``, through
:func:`atbmw_tool.lti.discretize.zoh`) at the controllers' common ``dt`` and runs
:func:`~.mimo_kernel.mimo_closed_loop`. A controller is anything with ``as_lti(dt)``:

* a SISO controller of the tool (UIE-LQG, LQG, PID): inputs ``(r, y[, aw])``, outputs ``u``
  first (then ``u_c``, ``d_e_hat`` when it has them), one channel;
* a controller of ``m`` channels: inputs ``r.1..r.m``, ``y.1..y.m`` and optionally
  ``aw.1..aw.m``, outputs ``u.1..u.m`` first.

Channel ``c`` is the plant's input ``c`` and output ``c``; each controller takes the next
channels in order. Saturation is per channel; a clipped channel feeds its ``u_s - u`` to
its controller's anti-windup input, exactly as the SISO loop of :mod:`.engine`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import SimulationError, SimulationFailure
from ..linalg import single_blas_thread
from ..lti.connect import interconnect
from ..lti.discretize import zoh
from ..models import html_repr, short_repr

__all__ = ["MimoResult", "simulate_mimo", "PreparedLoop", "prepare_loop", "run_loop", "block_lti",
           "closed_loop_lti", "loop_radius"]

#: Samples between the checks for a non-finite state.
CHECK_EVERY = 1000


@dataclass(frozen=True, eq=False)
class MimoResult:
    """One run of a MIMO loop, every channel sampled at ``t``.

    Attributes
    ----------
    t : (N,) array
        Time [s].
    channels : tuple of str
        The channels' names: the plant's input names without their ``u.`` prefix.
    r, y, y_meas, u, u_c, d_e_hat : (N, n) arrays
        Per channel: reference, plant output, measured output, applied (saturated) input,
        the controller's command before its UIE correction (a PID's output), the UIE
        estimate (0 without one).
    outputs : (N, q) array
        The plant's outputs beyond the channels (``C x`` of its extra rows).
    output_names : tuple of str
        Their names.
    info : dict
        ``dt``, ``u_limits`` (per channel), ``spectral_radius`` of the linear sampled loop,
        ``noise_std`` and ``seed``.
    """

    t: np.ndarray
    channels: tuple
    r: np.ndarray
    y: np.ndarray
    y_meas: np.ndarray
    u: np.ndarray
    u_c: np.ndarray
    d_e_hat: np.ndarray
    outputs: np.ndarray
    output_names: tuple
    info: dict = field(default_factory=dict)

    __repr__ = short_repr
    _repr_html_ = html_repr

    def _summary(self) -> dict:
        e = self.y - self.r
        rms = np.sqrt(np.mean(e * e, axis=0))
        return {"kind": "mimo run", "samples": self.t.size, "channels": ", ".join(self.channels),
                "RMS error": ", ".join(f"{c} {v:.4g}" for c, v in zip(self.channels, rms))}

    def index(self, name: str) -> int:
        """The column of channel ``name``."""
        if name not in self.channels:
            raise SimulationError(f"no channel {name!r}", hint=f"one of: {', '.join(self.channels)}")
        return self.channels.index(name)


def _channels_of(k) -> int:
    names = k.input_names
    if names[:2] == ("r", "y"):
        return 1
    m = sum(1 for nm in names if nm.startswith("r."))
    if m == 0 or names[:2 * m] != tuple(f"r.{j}" for j in range(1, m + 1)) + tuple(
            f"y.{j}" for j in range(1, m + 1)):
        raise SimulationError("a controller must take inputs (r, y[, aw]) or r.1..r.m, y.1..y.m"
                              "[, aw.1..aw.m]")
    return m


def block_lti(controller, dt: float):
    """``(k, m)``: the controller at ``dt`` (an LTISystem) and the channels it holds."""
    try:
        k = controller.as_lti(dt)
    except AttributeError:
        raise SimulationError(f"{type(controller).__name__} is not a controller (no as_lti)") from None
    m = _channels_of(k)
    if k.output_names[0] not in ("u", "u.1"):
        raise SimulationError("a controller must give its commands u first")
    return k, m


def _aw_columns(k, m: int) -> list[int] | None:
    names = tuple(f"aw.{j}" for j in range(1, m + 1))
    if m == 1 and "aw" in k.input_names:
        names = ("aw",)
    if not all(n in k.input_names for n in names):
        return None
    return [k.input_names.index(n) for n in names]


def _blocks(controllers, dt: float, limits):
    """The kernel's :class:`~.mimo_kernel.Blocks` and the channels per controller."""
    from .mimo_kernel import Blocks

    lti = [block_lti(c, dt) for c in controllers]
    n = sum(m for _, m in lti)
    nk = max(1, max(k.A.shape[0] for k, _ in lti))
    no = max(k.C.shape[0] for k, _ in lti)
    mm = max(m for _, m in lti)
    nb = len(lti)
    A, B = np.zeros((nb, nk, nk)), np.zeros((nb, nk, 3 * mm))
    C, D = np.zeros((nb, no, nk)), np.zeros((nb, no, 2 * mm))
    ints = np.zeros((4, nb), dtype=np.int64)
    use_aw = np.zeros(nb, dtype=np.bool_)
    u_c_row, d_e_row = -np.ones(n, dtype=np.int64), -np.ones(n, dtype=np.int64)
    u0, y0 = np.zeros(n), np.zeros(n)
    c0 = 0
    for b, (k, m) in enumerate(lti):
        s, q = k.A.shape[0], k.C.shape[0]
        A[b, :s, :s] = k.A
        B[b, :s, :m], B[b, :s, mm:mm + m] = k.B[:, :m], k.B[:, m:2 * m]
        C[b, :q, :s] = k.C
        D[b, :q, :m], D[b, :q, mm:mm + m] = k.D[:, :m], k.D[:, m:2 * m]
        aw = _aw_columns(k, m)
        if aw is not None:
            use_aw[b] = True
            B[b, :s, 2 * mm:2 * mm + m] = k.B[:, aw]
        if m == 1:  # a SISO controller: its nominal model's operating point, its extra outputs
            nom = getattr(controllers[b], "nominal_model", None)
            u0[c0], y0[c0] = (nom.u0, nom.y0) if nom is not None else (0.0, 0.0)
            names = k.output_names
            u_c_row[c0] = names.index("u_c") if "u_c" in names else -1
            d_e_row[c0] = names.index("d_e_hat") if "d_e_hat" in names else -1
        ints[:, b] = (s, q, m, c0)
        c0 += m
    lo = np.array([-np.inf if lim is None else float(lim[0]) for lim in limits])
    hi = np.array([np.inf if lim is None else float(lim[1]) for lim in limits])
    blocks = Blocks(A, B, C, D, ints[0].copy(), ints[1].copy(), ints[2].copy(), ints[3].copy(),
                    use_aw, np.zeros((nb, nk)), u0, y0, lo, hi, u_c_row, d_e_row)
    return blocks, lti


def _channel_names(plant, n: int) -> tuple:
    """The channels' names: the plant's input names without their ``u.`` prefix."""
    given = getattr(plant, "input_names", ()) or tuple(f"c{c}" for c in range(n))
    return tuple(nm[2:] if nm.startswith("u.") else nm for nm in given)


def loop_radius(lti, Ad, Bd, Cd) -> float:
    """The spectral radius of the linear sampled loop (:func:`closed_loop_lti`)."""
    Acl, _ = closed_loop_lti(lti, Ad, Bd, Cd)
    return float(np.max(np.abs(np.linalg.eigvals(Acl)))) if Acl.size else 0.0


def closed_loop_lti(lti, Ad, Bd, Cd):
    """``(A, B)`` of the linear sampled loop (no saturation) from the references to the state.

    ``lti``: the controllers at ``dt`` with their channel counts (:func:`block_lti`); the
    plant ``(Ad, Bd, Cd)`` maps the channels' inputs to their outputs. States: the plant's,
    then each controller's in order; inputs: one reference per channel.
    """
    n = Bd.shape[1]
    chans = [f"c{c}" for c in range(n)]
    blocks = [((Ad, Bd, Cd, np.zeros((n, n))), tuple(f"u.{c}" for c in chans),
               tuple(f"y.{c}" for c in chans))]
    c0 = 0
    for k, m in lti:
        mine = chans[c0:c0 + m]
        sysk = (k.A, k.B[:, :2 * m], k.C[:m], k.D[:m, :2 * m])
        blocks.append((sysk, tuple(f"r.{c}" for c in mine) + tuple(f"y.{c}" for c in mine),
                       tuple(f"u.{c}" for c in mine)))
        c0 += m
    A, B, _, _ = interconnect(blocks, inputs=[f"r.{c}" for c in chans],
                              outputs=[f"y.{c}" for c in chans])
    return A, B


def _common_dt(controllers, names, dt):
    dts = [getattr(c, "dt", None) for c in controllers]
    if dt is not None:
        return float(dt)
    given = [(nm, float(d)) for nm, d in zip(names, dts) if d is not None]
    if not given:
        raise SimulationError("no controller records its dt", hint="pass dt")
    first = given[0][1]
    for nm, d in given[1:]:
        if abs(d - first) > 1e-12 * first:
            raise SimulationError(f"controller {nm!r} runs at dt = {d:g} s, the others at {first:g} s",
                                  field=f"{nm}.dt",
                                  hint="design every controller at the same sample time")
    return first


@single_blas_thread
def simulate_mimo(controllers, plant, t, r, *, u_limits=None, dt=None, noise_std: float = 0.0,
                  seed=None) -> MimoResult:
    """Run ``controllers`` together on the MIMO ``plant``, tracking ``r``.

    Parameters
    ----------
    controllers : sequence
        Each with ``as_lti(dt)`` (see the module docstring); they hold the channels in order.
    plant : LTISystem or StateSpaceModel
        Continuous; inputs = the channels; its first ``n`` outputs are the channels' outputs,
        any further ones are logged as ``outputs``. ``D`` must be zero.
    t : (N,) array
        A uniform grid of step ``dt``.
    r : (N, n) array
        One reference per channel.
    u_limits : sequence of (lo, hi) or None, optional
        Per channel (None: no saturation on that channel).
    dt : float, optional
        The sample time; by default the controllers' common ``dt`` (they must agree).
    noise_std : float or (n,) array
        Sensor noise std per channel (output units); ``seed`` draws it, one stream per
        channel from ``SeedSequence(seed).spawn(n)``.

    Returns
    -------
    MimoResult

    Examples
    --------
    Two PIs, each on its own first-order lag, coupled by a weak cross term:

    >>> import numpy as np
    >>> from atbmw_tool.lti.systems import LTISystem
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> P = LTISystem(np.array([[-1.0, 0.1], [0.1, -2.0]]), np.eye(2), np.eye(2), np.zeros((2, 2)),
    ...               None, ("u.a", "u.b"), ("a", "b"), ("x1", "x2"))
    >>> pis = [PidController(K_P=2.0, K_I=4.0, K_D=0.0, N=100.0, form="pi", dt=1e-3) for _ in range(2)]
    >>> t = np.arange(5001) * 1e-3
    >>> run = simulate_mimo(pis, P, t, np.ones((t.size, 2)))
    >>> np.round(run.y[-1], 3).tolist()
    [1.0, 1.0]
    """
    n = np.asarray(plant.B).shape[1]
    names = _channel_names(plant, n)
    loop = prepare_loop(controllers, n, u_limits=u_limits, dt=_common_dt(controllers, names, dt))
    t = np.asarray(t, dtype=float)
    std = np.broadcast_to(np.asarray(noise_std, dtype=float), (n,))
    noise = None
    if np.any(std > 0):
        noise = np.zeros((t.size, n))
        for c, child in enumerate(np.random.SeedSequence(seed).spawn(n)):
            noise[:, c] = np.random.default_rng(child).standard_normal(t.size) * std[c]
    res = run_loop(loop, plant, t, r, noise=noise)
    res.info.update(noise_std=std.tolist(), seed=seed)
    return res


@dataclass(frozen=True, eq=False)
class PreparedLoop:
    """Controllers laid out for the MIMO kernel once, to run on many plants (:func:`run_loop`).

    Attributes
    ----------
    blocks : Blocks
        The kernel's controllers.
    lti : list of (LTISystem, int)
        Each controller at ``dt`` and the channels it holds.
    dt : float
    limits : list of (lo, hi) or None
        Per channel.
    """

    blocks: object
    lti: list
    dt: float
    limits: list


def prepare_loop(controllers, n: int, *, u_limits=None, dt: float) -> PreparedLoop:
    """The controllers at ``dt`` over ``n`` channels with their saturation (per channel)."""
    limits = [None] * n if u_limits is None else list(u_limits)
    if len(limits) != n:
        raise SimulationError(f"u_limits has {len(limits)} entries, the plant {n} channels")
    blocks, lti = _blocks(controllers, dt, limits)
    if sum(m for _, m in lti) != n:
        raise SimulationError(f"the controllers hold {sum(m for _, m in lti)} channels, the plant has {n}")
    return PreparedLoop(blocks, lti, float(dt), limits)


def run_loop(loop: PreparedLoop, plant, t, r, *, noise=None, sampled=None,
             outputs: bool = True, radius: float | None = None) -> MimoResult:
    """Run a :class:`PreparedLoop` on the continuous MIMO ``plant`` (see :func:`simulate_mimo`).

    ``noise`` (N, n) is added to the measured outputs (zeros by default); ``sampled`` is the
    plant's ZOH ``(Ad, Bd)`` at ``loop.dt`` when the caller holds it; ``outputs=False``
    leaves the extra outputs out (an empty array); ``radius`` is the loop's spectral radius
    (:func:`loop_radius`) when the caller holds it.
    """
    from .kernel_inputs import BLEW_UP
    from .mimo_kernel import MimoLogs, MimoPlant, mimo_closed_loop

    A, Bp, Cp, Dp = (np.asarray(getattr(plant, k), dtype=float) for k in ("A", "B", "C", "D"))
    n, dt = Bp.shape[1], loop.dt
    names = _channel_names(plant, n)
    if getattr(plant, "dt", None) is not None:
        raise SimulationError("the MIMO plant must be continuous (it is sampled at dt here)")
    if Cp.shape[0] < n or np.any(Dp != 0):
        raise SimulationError(f"the plant needs at least {n} outputs and D = 0")
    t = np.asarray(t, dtype=float)
    r = np.asarray(r, dtype=float).reshape(t.size, n)
    if t.size > 1 and np.max(np.abs(np.diff(t) - dt)) > 1e-9 * max(1.0, dt):
        raise SimulationError(f"t is not a uniform grid of step dt = {dt:g} s", field="t")
    if sampled is None:
        with np.errstate(over="ignore", invalid="ignore"):
            sampled = zoh(A, Bp, dt)
    Ad, Bd = sampled
    if not (np.all(np.isfinite(Ad)) and np.all(np.isfinite(Bd))):
        raise SimulationFailure("the plant's one-sample transition overflows", field="A")
    rho = loop_radius(loop.lti, Ad, Bd, Cp[:n]) if radius is None else float(radius)
    N = t.size
    coef = _combination(Cp[n:], Cp[:n]) if outputs else np.zeros((n, 0))
    keep_x = coef is None  # extra outputs beyond the channels' span: from the logged states
    logs = MimoLogs(*(np.empty((N, n)) for _ in range(5)),
                    np.empty((N if keep_x else 0, A.shape[0])))
    status = np.zeros(2, dtype=np.int64)
    mplant = MimoPlant(np.ascontiguousarray(Ad), np.ascontiguousarray(Bd),
                       np.ascontiguousarray(Cp[:n]), np.zeros(A.shape[0]))
    zeros = np.zeros((N, n))
    with np.errstate(over="ignore", invalid="ignore"):
        mimo_closed_loop(loop.blocks, mplant, np.ascontiguousarray(r), zeros,
                         zeros if noise is None else np.ascontiguousarray(noise), logs,
                         CHECK_EVERY, status)
    if status[0] == BLEW_UP:
        raise SimulationFailure(f"simulation blew up: non-finite state at t = {t[status[1]]:.6g} s "
                                f"(the linear sampled loop's spectral radius is {rho:.6g})")
    extra = logs.x @ Cp[n:].T if keep_x else logs.y @ coef
    out_names = tuple(getattr(plant, "output_names", ()) or ())[n:] if outputs else ()
    info = {"dt": dt, "u_limits": [None if lim is None else [float(lim[0]), float(lim[1])]
                                   for lim in loop.limits],
            "spectral_radius": rho, "noise_std": [0.0] * n, "seed": None}
    return MimoResult(t=t, channels=names, r=r, y=logs.y, y_meas=logs.y_meas, u=logs.u,
                      u_c=logs.u_c, d_e_hat=logs.d_e_hat, outputs=extra,
                      output_names=out_names, info=info)


def _combination(extra, Cy):
    """``coef`` with ``extra = coef' Cy`` when every extra output row is a combination of the
    channel rows (a quasi-static wing's profile ``X delta``), else None."""
    if extra.shape[0] == 0:
        return np.zeros((Cy.shape[0], 0))
    coef, *_ = np.linalg.lstsq(Cy.T, extra.T, rcond=None)
    if not np.allclose(Cy.T @ coef, extra.T, rtol=0, atol=1e-12 * max(1.0, np.abs(extra).max())):
        return None
    return coef
