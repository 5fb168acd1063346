"""Replay: run a sampled controller over recorded (r, y) and compare with the recorded u.

Numerics only (arrays in, arrays out). The per-sample arithmetic is the simulator's own
(:mod:`atbmw_tool.simulation.engine`, per-sample loop) operation for operation, so
replaying a ``simulate`` log on the controller that produced it reproduces its ``u``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DataError
from .realization import DiscreteController
from ..models import html_repr, short_repr

__all__ = ["ReplayResult", "run_controller", "compare_inputs"]


@dataclass(frozen=True, eq=False)
class ReplayResult:
    """A controller run over recorded inputs.

    Attributes
    ----------
    u, u_c, d_e_hat : (N,) arrays
        Applied (saturated) input, effort before the UIE (PID: before saturation), and the
        UIE estimate.
    states : (N, n) array
        Controller states at each sample (before the update).
    max_deviation : float or None
        ``max |u - u_log|`` when a recorded ``u`` was given.
    index_max_deviation : int or None
        Sample where it occurs.
    """

    u: np.ndarray
    u_c: np.ndarray
    d_e_hat: np.ndarray
    states: np.ndarray
    max_deviation: float | None = None
    index_max_deviation: int | None = None

    def _summary(self) -> dict:
        d = {"kind": "replay", "samples": str(self.u.size)}
        if self.max_deviation is not None:
            d["max |u - u_log|"] = f"{self.max_deviation:.3g} at sample {self.index_max_deviation}"
        return d

    __repr__ = short_repr
    _repr_html_ = html_repr


def run_controller(k: DiscreteController, r, y, x0=None) -> ReplayResult:
    """Run ``k`` over references ``r`` and measurements ``y``.

    Parameters
    ----------
    k : DiscreteController
    r, y : (N,) arrays
        Reference and measured output (``y_meas`` of a simulation log), one per sample.
    x0 : (n,) array, optional
        Initial controller state (zeros by default; a bumpless start:
        :func:`~atbmw_tool.synthesis.bumpless.bumpless_state`).

    Returns
    -------
    ReplayResult

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> from atbmw_tool.deploy.realization import discrete_controller
    >>> k = discrete_controller(PidController(K_P=2.0, K_I=100.0, K_D=0.0, N=0.0), u_limits=(-1, 1))
    >>> run_controller(k, [1.0, 1.0, 1.0], [0.0, 0.0, 0.0]).u.tolist()
    [1.0, 1.0, 1.0]
    """
    r = np.asarray(r, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if r.size != y.size:
        raise DataError(f"r and y differ in length ({r.size} and {y.size})", field="y")
    # The simulator's own controller pieces (simulation.kernel), so the order of every
    # floating-point operation is the closed loop's and a simulate log replays exactly.
    from ..simulation.kernel import Controller, Settings, controller_replay

    n_out = k.n_outputs
    N = r.size
    Ak = np.ascontiguousarray(k.A, dtype=float)
    Bk = np.ascontiguousarray(k.B[:, :3], dtype=float)
    Ck = np.ascontiguousarray(k.C[:n_out], dtype=float)
    Dk = np.ascontiguousarray(k.D[:n_out, :2], dtype=float)
    lo, hi = k.u_limits if k.u_limits is not None else (-np.inf, np.inf)
    us, out, states = np.empty(N), np.empty((N, n_out)), np.empty((N, k.n_states))
    xi0 = np.zeros(k.n_states) if x0 is None else np.array(x0, dtype=float).ravel()
    if xi0.size != k.n_states or not np.isfinite(xi0).all():
        raise DataError(f"the initial state must be {k.n_states} finite numbers", field="x0")
    ctrl = Controller(Ak, Bk, Ck, Dk, np.zeros((n_out, 0)), xi0, bool(k.has_aw), float(k.u0),
                      float(k.y0))
    limits = Settings(float(lo), float(hi), 0.0, float(k.dt), 1, 1, 1000, np.inf)
    controller_replay(ctrl, limits, r, y, us, out, states)
    u_c = out[:, 1] if n_out > 1 else out[:, 0]
    d_e_hat = out[:, 2] if n_out > 2 else np.zeros(N)
    return ReplayResult(u=us, u_c=u_c + k.u0, d_e_hat=d_e_hat, states=states)


def compare_inputs(result: ReplayResult, u_log) -> ReplayResult:
    """``result`` with ``max |u - u_log|`` and where it occurs.

    Parameters
    ----------
    result : ReplayResult
    u_log : (N,) array
        The recorded input.

    Returns
    -------
    ReplayResult

    Examples
    --------
    >>> import numpy as np
    >>> res = ReplayResult(u=np.array([0.0, 1.0]), u_c=np.zeros(2), d_e_hat=np.zeros(2),
    ...                    states=np.zeros((2, 0)))
    >>> out = compare_inputs(res, [0.0, 0.5])
    >>> out.max_deviation, out.index_max_deviation
    (0.5, 1)
    """
    from dataclasses import replace

    u_log = np.asarray(u_log, dtype=float).ravel()
    if u_log.size != result.u.size:
        raise DataError(f"u has {u_log.size} samples, the replay {result.u.size}", field="u")
    dev = np.abs(result.u - u_log)
    i = int(np.argmax(dev))
    return replace(result, max_deviation=float(dev[i]), index_max_deviation=i)
