"""The compiled closed-loop kernel: one per-sample loop over named, typed inputs.

Every discrete closed-loop run of :mod:`atbmw_tool.simulation.engine` goes through
:func:`closed_loop` (one run, every log channel in the same pass) or
:func:`closed_loop_metrics` (many LTI plants in parallel, running sums only). Both are
``numba.njit(cache=True)`` functions of the named tuples of :mod:`.kernel_inputs` (numba
compiles a named tuple as a struct, so a field keeps its name inside the loop); no other
Python object enters them. The single run and the batch share the layout:
:class:`Controller`, :class:`Plant`, :class:`Settings` and :class:`Signals` (the batch's
plants stacked plant-last in blocks). Noise and disturbances are evaluated with numpy before the call, so the results do not
depend on the JIT: with ``NUMBA_DISABLE_JIT=1`` the same functions run as plain Python
(the tests' oracle).

The compiled code is cached on disk. numba writes the cache into ``__pycache__`` next to
this file when that directory is writable and falls back to the user-wide cache directory
(``$NUMBA_CACHE_DIR`` when set, else ``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``) when
it is not, e.g. for a read-only site-packages.

Per sample ``i`` (and sub-sample ``j < fine``; the controller runs at ``h = dt / fine``)::

    y   = C_p x + y_p0                 (pneumatic: 1e3 x[0], the rod position in mm)
    y_m = Q(y + n_i)                   (quantization Q: q * rint(y / q), skipped when q = 0)
    o   = C_k xi + D_kr (r_i - y_c0) + D_ky (y_m - y_c0)     (+ C_x x in the closed-loop form)
    u   = o_0 + u_c0,   u_s = min(max(u, lo), hi)
    xi' = A_k xi + B_kr (r_i - y_c0) + B_ky (y_m - y_c0) [+ B_kaw (u_s - u) when u_s != u]
    x'  = A_d x + B_d (u_s - u_p0 + d_i)          (pneumatic: RK4 sub-steps with force d_i)

The plant kinds are :data:`LTI`, :data:`PNEUMATIC` (the cylinder of
:mod:`~atbmw_tool.simulation.pneumatic`, parameters from its ``kernel_parameters()``),
:data:`CLOSED_LOOP`: an already closed LTI loop (the exactly discretized continuous-time
loop), whose state carries plant and controller and whose inputs are ``(r, d, n)``, and
:data:`FRICTION`: an LTI model with friction at its input (RK4 sub-steps of the
continuous-time plant). The nonlinear plants' compiled models are in :mod:`.plant_kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .kernel_inputs import (BLEW_UP, CLOSED_LOOP, FRICTION, LTI, OK, PLANT_NON_FINITE, PNEUMATIC,
                            BlockState, Controller, Logs, Plant, Settings, Signals)
from .plant_kernels import friction_block_step, friction_step, pneumatic_step

__all__ = ["LTI", "PNEUMATIC", "CLOSED_LOOP", "FRICTION", "OK", "BLEW_UP", "PLANT_NON_FINITE",
           "Controller", "Plant", "Settings", "Signals", "Logs", "BlockState", "closed_loop",
           "closed_loop_metrics", "closed_loop_metrics_friction", "controller_replay",
           "pneumatic_step"]

# ------------------------------------------------------------------ per-sample pieces

@njit(cache=True, inline="always")
def _controller_output(Ck, Dk, xi, r, e, o):
    """``o = C_k xi + D_kr r + D_ky e`` into ``o`` (n_o,)."""
    for m in range(o.size):
        acc = 0.0
        for l in range(xi.size):
            acc += Ck[m, l] * xi[l]
        o[m] = acc + Dk[m, 0] * r + Dk[m, 1] * e


@njit(cache=True, inline="always")
def _controller_update(Ak, Bk, xi, r, e, aw, use_aw, nxt):
    """``xi <- A_k xi + B_kr r + B_ky e [+ B_kaw aw]`` (``nxt`` is scratch of xi's size)."""
    for m in range(xi.size):
        acc = 0.0
        for l in range(xi.size):
            acc += Ak[m, l] * xi[l]
        acc += Bk[m, 0] * r + Bk[m, 1] * e
        if use_aw:
            acc += Bk[m, 2] * aw
        nxt[m] = acc
    for m in range(xi.size):
        xi[m] = nxt[m]


@njit(cache=True)
def controller_replay(ctrl, settings, r, y, us, outs, states):
    """The controller of :func:`closed_loop` alone, over recorded ``r`` and ``y`` (y_meas).

    The same per-sample pieces in the same order as the closed loop, so replaying a
    simulation log reproduces its ``u`` bit for bit. Starts from the state ``ctrl.xi0``
    (n_k,) and saturates at ``settings.u_min``/``u_max`` (the other settings are not read);
    fills ``us`` (N,), ``outs`` (N, n_o) and ``states`` (N, n_k, the state before each
    sample).
    """
    xi = ctrl.xi0.copy()
    o = np.zeros(ctrl.C.shape[0])
    nxt = np.zeros(xi.size)
    lo, hi = settings.u_min, settings.u_max
    for i in range(r.size):
        r_i, e = r[i] - ctrl.y0, y[i] - ctrl.y0
        _controller_output(ctrl.C, ctrl.D, xi, r_i, e, o)
        u = o[0] + ctrl.u0
        u_s = min(max(u, lo), hi)
        us[i] = u_s
        for m in range(o.size):
            outs[i, m] = o[m]
        for m in range(xi.size):
            states[i, m] = xi[m]
        _controller_update(ctrl.A, ctrl.B, xi, r_i, e, u_s - u, ctrl.use_aw and u_s != u, nxt)


@njit(cache=True, inline="always")
def _lti_update(Ad, Bd, x, w, nxt):
    """``x <- A_d x + B_d w`` (``nxt`` is scratch of x's size)."""
    for m in range(x.size):
        acc = 0.0
        for l in range(x.size):
            acc += Ad[m, l] * x[l]
        nxt[m] = acc + Bd[m] * w
    for m in range(x.size):
        x[m] = nxt[m]


@njit(cache=True, inline="always")
def _closed_form_update(Ad, G, x, r, d, n, nxt):
    """``z <- A z + G[:, 0] r + G[:, 1] d + G[:, 2] n`` of an already closed loop."""
    for m in range(x.size):
        acc = 0.0
        for l in range(x.size):
            acc += Ad[m, l] * x[l]
        nxt[m] = acc + G[m, 0] * r + G[m, 1] * d + G[m, 2] * n
    for m in range(x.size):
        x[m] = nxt[m]


@njit(cache=True, inline="always")
def _delayed_input(u, i, lag, weight, rest):
    """The mean over sample ``i`` of the logged input ``u`` delayed by ``lag`` samples and the
    fraction ``weight`` of one (before the record: ``rest``, the plant's input at rest)."""
    a = u[i - lag] if i >= lag else rest
    if weight == 0.0:
        return a
    b = u[i - lag - 1] if i >= lag + 1 else rest
    return (1.0 - weight) * a + weight * b


@njit(cache=True, inline="always")
def _dot(c, x):
    acc = 0.0
    for l in range(x.size):
        acc += c[l] * x[l]
    return acc


@njit(cache=True, inline="always")
def _all_finite(x):
    for v in x:
        if not math.isfinite(v):
            return False
    return True


# ------------------------------------------------------------------ one run

@njit(cache=True, inline="always")
def _loop(kind, ctrl, plant, signals, settings, logs, status):  # noqa: C901
    """The body of :func:`closed_loop` for one plant ``kind``."""
    r, d, noise = signals.r, signals.d, signals.noise
    lo, hi, q, h = settings.u_min, settings.u_max, settings.quantum, settings.h
    fine, sub, check_every = settings.fine, settings.substeps, settings.check_every
    y_p0, y_c0, u_c0, u_p0 = plant.y0, ctrl.y0, ctrl.u0, plant.u0
    use_aw, i_uc, i_de = ctrl.use_aw, logs.u_c_row, logs.d_e_row
    N = r.size
    x = plant.x0.copy()
    xi = ctrl.xi0.copy()
    o = np.zeros(ctrl.C.shape[0])
    nxt_x = np.zeros(x.size)
    nxt_k = np.zeros(xi.size)
    K = np.zeros((5, x.size))
    countdown = check_every  # a counter, not i % check_every: no division per sample
    status[0], status[1] = OK, 0
    for i in range(N):
        r_i = r[i] - y_c0
        for j in range(fine):
            if kind == PNEUMATIC:
                y = 1e3 * x[0]
            else:
                y = _dot(plant.C, x) + y_p0
            ym = y + noise[i]
            if q > 0:
                ym = q * np.rint(ym / q)
            e = ym - y_c0
            _controller_output(ctrl.C, ctrl.D, xi, r_i, e, o)
            if kind == CLOSED_LOOP:
                for m in range(o.size):
                    o[m] += _dot(ctrl.Cx[m], x)
            u = o[0] + u_c0
            u_s = min(max(u, lo), hi)
            if j == 0:
                logs.y[i], logs.y_meas[i], logs.u[i] = y, ym, u_s
                logs.u_c[i] = (o[i_uc] if i_uc >= 0 else o[0]) + u_c0
                logs.d_e_hat[i] = o[i_de] if i_de >= 0 else 0.0
                for m in range(logs.x_hat_index.size):
                    logs.x_hat[i, m] = xi[logs.x_hat_index[m]]
                for m in range(x.size):
                    logs.plant_states[i, m] = x[m]
            _controller_update(ctrl.A, ctrl.B, xi, r_i, e, u_s - u, use_aw and u_s != u, nxt_k)
            if kind == LTI:
                _lti_update(plant.A, plant.B, x, u_s - u_p0 + d[i], nxt_x)
            elif kind == CLOSED_LOOP:
                _closed_form_update(plant.A, plant.G, x, r_i, d[i] + u_c0 - u_p0,
                                    noise[i] + y_p0 - y_c0, nxt_x)
            elif kind == FRICTION:
                w = u_s
                if settings.input_lag > 0 or settings.input_lag_weight > 0.0:
                    w = _delayed_input(logs.u, i, settings.input_lag, settings.input_lag_weight,
                                       u_p0)
                friction_step(plant, x, w - u_p0 + d[i], h, sub, K)
            elif not pneumatic_step(x, u_s, d[i], h, sub, plant.pneumatic):
                status[0], status[1] = PLANT_NON_FINITE, i
                return
        countdown -= 1
        if countdown == 0 or i == N - 1:
            countdown = check_every
            if not (_all_finite(x) and _all_finite(xi)):
                status[0], status[1] = BLEW_UP, i
                return


@njit(cache=True)
def _closed_loop_lti(ctrl, plant, signals, settings, logs, status):
    _loop(LTI, ctrl, plant, signals, settings, logs, status)


@njit(cache=True)
def _closed_loop_pneumatic(ctrl, plant, signals, settings, logs, status):
    _loop(PNEUMATIC, ctrl, plant, signals, settings, logs, status)


@njit(cache=True)
def _closed_loop_form(ctrl, plant, signals, settings, logs, status):
    _loop(CLOSED_LOOP, ctrl, plant, signals, settings, logs, status)


@njit(cache=True)
def _closed_loop_friction(ctrl, plant, signals, settings, logs, status):
    _loop(FRICTION, ctrl, plant, signals, settings, logs, status)


#: The compiled loop of each plant kind (index: LTI, PNEUMATIC, CLOSED_LOOP, FRICTION).
_ENTRIES = (_closed_loop_lti, _closed_loop_pneumatic, _closed_loop_form, _closed_loop_friction)


def closed_loop(ctrl, plant, signals, settings, logs, status):
    """Run one closed loop sample by sample and write every log channel.

    One loop body (``_loop``) compiled once per plant kind with the kind a constant, so each
    compiled loop carries only its own plant's branch (the pneumatic RK4 in the LTI loop
    slowed it by 25 %) and a first run compiles only the kind it needs.

    Parameters
    ----------
    ctrl : Controller
        The controller at ``settings.h`` (``Cx`` is read by :data:`CLOSED_LOOP` only).
    plant : Plant
        Its ``kind`` selects the compiled loop.
    signals : Signals
        ``r``, ``d`` and ``noise`` of (N,) samples (``y_ref``, ``first`` and ``tail`` are
        not read).
    settings : Settings
        ``blowup_limit`` is not read (a run stops at a non-finite state).
    logs : Logs
        Written in place.
    status : (2,) int array
        Set to ``(code, sample)``: :data:`OK`, :data:`BLEW_UP` (non-finite state seen at a
        check) or :data:`PLANT_NON_FINITE` (the pneumatic integration).

    Examples
    --------
    A pure gain ``u = r - y`` on ``x' = u`` (ZOH at 0.1 s), five samples:

    >>> import numpy as np
    >>> N, z = 5, lambda *shape: np.zeros(shape)
    >>> ctrl = Controller(A=z(0, 0), B=z(0, 3), C=z(1, 0), D=np.array([[1.0, -1.0]]), Cx=z(1, 0),
    ...                   xi0=z(0), use_aw=False, u0=0.0, y0=0.0)
    >>> plant = Plant(kind=LTI, A=np.array([[1.0]]), B=np.array([0.1]), C=np.array([1.0]),
    ...               G=z(1, 3), cv=z(1), friction=z(8), pneumatic=z(20), x0=z(1), u0=0.0, y0=0.0)
    >>> logs = Logs(z(N), z(N), z(N), z(N), z(N), x_hat=z(N, 0), plant_states=z(N, 1),
    ...             x_hat_index=np.zeros(0, np.int64), u_c_row=-1, d_e_row=-1)
    >>> status = np.zeros(2, np.int64)
    >>> closed_loop(ctrl, plant, Signals(np.ones(N), z(N), z(N), y_ref=z(0), first=0, tail=N),
    ...             Settings(-np.inf, np.inf, 0.0, 0.1, fine=1, substeps=1, check_every=1000,
    ...                      blowup_limit=np.inf), logs, status)
    >>> np.round(logs.y, 4).tolist()
    [0.0, 0.1, 0.19, 0.271, 0.3439]
    """
    _ENTRIES[int(plant.kind)](ctrl, plant, signals, settings, logs, status)


# ------------------------------------------------------------------ many plants

#: Plants advanced together by one task of :func:`closed_loop_metrics`, stored plant-last
#: so that the per-sample arithmetic runs as SIMD across them (3x faster than plant by plant).
BLOCK = 16


@njit(cache=True, inline="always")
def _block_output(Cp, X, y_p0, y):
    """``y[p] = C_p[:, p] . x[:, p] + y_p0`` for the block (same summation order as _dot)."""
    for p in range(y.size):
        y[p] = 0.0
    for l in range(X.shape[0]):
        for p in range(y.size):
            y[p] += Cp[l, p] * X[l, p]
    for p in range(y.size):
        y[p] += y_p0


@njit(cache=True, inline="always")
def _block_update(A, X, nxt):
    """``nxt[m, p] = sum_l A[m, l] X[l, p]`` (``A`` shared: the controller)."""
    for m in range(nxt.shape[0]):
        for p in range(nxt.shape[1]):
            nxt[m, p] = 0.0
        for l in range(X.shape[0]):
            a = A[m, l]
            for p in range(nxt.shape[1]):
                nxt[m, p] += a * X[l, p]


@njit(cache=True, inline="always")
def _advance(kind, ctrl, plant, signals, settings, state):  # noqa: C901
    """One block of plants over the chunk (arrays plant-last: X (n_x, B), sums (9, B), ...).

    ``kind`` LTI: ``plant.A``/``plant.B`` are the ZOH matrices; FRICTION: the continuous
    ``A`` and ``B`` with ``cv`` and ``friction``, the step ``settings.h`` and the RK4
    sub-steps ``settings.substeps``."""
    Ak, Bk, Ck, Dk = ctrl.A, ctrl.B, ctrl.C, ctrl.D
    Ad, Bd, Cp = plant.A, plant.B, plant.C
    r, d, noise, y_ref = signals.r, signals.d, signals.noise, signals.y_ref
    lo, hi, q = settings.u_min, settings.u_max, settings.quantum
    y_p0, y_c0, u_c0, u_p0, limit = plant.y0, ctrl.y0, ctrl.u0, plant.u0, settings.blowup_limit
    use_aw, check_every, start, tail = ctrl.use_aw, settings.check_every, signals.first, signals.tail
    X, XI, S, alive = state.X, state.XI, state.sums, state.alive
    n_x, B = X.shape
    y, e, u, us = np.empty(B), np.empty(B), np.empty(B), np.empty(B)
    nx, nk = np.empty((n_x, B)), np.empty((XI.shape[0], B))
    KS, vs = np.empty((5, n_x, B)), np.empty(B)  # FRICTION's scratch
    has_noise = noise.shape[0] > 0
    countdown = check_every
    seen = S[5].sum() > 0  # some plant of the block has saturated (in an earlier chunk)
    for i in range(r.size):
        in_tail = start + i >= tail
        r_i = r[i] - y_c0
        _block_output(Cp, X, y_p0, y)
        for p in range(B):
            ym = y[p] + noise[i, p] if has_noise else y[p]
            if q > 0:
                ym = q * np.rint(ym / q)
            e[p] = ym - y_c0
            u[p] = 0.0
        for l in range(XI.shape[0]):
            c = Ck[0, l]
            for p in range(B):
                u[p] += c * XI[l, p]
        for p in range(B):
            uu = u[p] + Dk[0, 0] * r_i + Dk[0, 1] * e[p] + u_c0
            u[p] = uu
            u_s = min(max(uu, lo), hi)
            us[p] = u_s
            er = y[p] - r[i]
            S[0, p] += er * er
            S[1, p] = max(S[1, p], abs(er))
            S[2, p] += abs(er)
            e_ref = y[p] - y_ref[i]
            S[3, p] += e_ref * e_ref
            S[4, p] = max(S[4, p], abs(u_s))
            S[5, p] += 1.0 if u_s != uu else 0.0
        now = False  # a plant saturates at this sample: per sample, so the loops below
        for p in range(B):  # keep their branch-free (vectorized) form otherwise
            now = now or us[p] != u[p]
        seen = seen or now
        if in_tail or seen:  # the wind-up sums: none before a first saturation
            _wind_up_sums(S, y, r[i], u, us, in_tail)
        _block_update(Ak, XI, nk)
        aw_now = use_aw and now
        for m in range(nk.shape[0]):
            for p in range(B):
                v = nk[m, p] + (Bk[m, 0] * r_i + Bk[m, 1] * e[p])
                if aw_now and us[p] != u[p]:
                    v += Bk[m, 2] * (us[p] - u[p])
                XI[m, p] = v
        if kind == FRICTION:
            for p in range(B):
                u[p] = us[p] - u_p0 + d[i]  # u is free again: the held plant input
            friction_block_step(plant, X, u, settings.h, settings.substeps, KS, vs)
        else:
            for m in range(n_x):
                for p in range(B):
                    nx[m, p] = 0.0
                for l in range(n_x):
                    for p in range(B):
                        nx[m, p] += Ad[m, l, p] * X[l, p]
            for m in range(n_x):
                for p in range(B):
                    X[m, p] = nx[m, p] + Bd[m, p] * (us[p] - u_p0 + d[i])
        countdown -= 1
        if countdown == 0 or i == r.size - 1:
            countdown = check_every
            _check_block(X, XI, limit, alive)


@njit(cache=True, inline="always")
def _block(kind, ctrl, plants, signals, settings, state, k):
    """:func:`_advance` on block ``k`` of the stacked plants, the chunk's noise and the state."""
    plant = Plant(plants.kind, plants.A[k], plants.B[k], plants.C[k], plants.G, plants.cv[k],
                  plants.friction[k], plants.pneumatic, plants.x0, plants.u0, plants.y0)
    chunk = Signals(signals.r, signals.d, signals.noise[k], signals.y_ref, signals.first,
                    signals.tail)
    block = BlockState(state.X[k], state.XI[k], state.sums[k], state.alive[k])
    _advance(kind, ctrl, plant, chunk, settings, block)


@njit(cache=True)
def _advance_block(ctrl, plants, signals, settings, state, k):
    _block(LTI, ctrl, plants, signals, settings, state, k)


@njit(cache=True)
def _advance_block_friction(ctrl, plants, signals, settings, state, k):
    _block(FRICTION, ctrl, plants, signals, settings, state, k)


@njit(cache=True, inline="always")
def _wind_up_sums(S, y, r, u, us, in_tail):
    """|e| at the first saturated sample (S[6], -1 until then) and, over the run's end, the
    largest |e| (S[7]) and the saturated samples (S[8])."""
    for p in range(y.size):
        if S[6, p] < 0 and us[p] != u[p]:
            S[6, p] = abs(y[p] - r)
    if in_tail:
        for p in range(y.size):
            S[7, p] = max(S[7, p], abs(y[p] - r))
            S[8, p] += 1.0 if us[p] != u[p] else 0.0


@njit(cache=True, inline="always")
def _check_block(X, XI, limit, alive):
    """Mark plants whose state is non-finite or beyond ``limit`` dead, and zero their state."""
    for p in range(X.shape[1]):
        ok = True
        for m in range(X.shape[0]):
            v = X[m, p]
            if not math.isfinite(v) or abs(v) > limit:
                ok = False
        for m in range(XI.shape[0]):
            if not math.isfinite(XI[m, p]):
                ok = False
        if not ok:
            alive[p] = False
            for m in range(X.shape[0]):
                X[m, p] = 0.0
            for m in range(XI.shape[0]):
                XI[m, p] = 0.0


@njit(cache=True, parallel=True)
def closed_loop_metrics(ctrl, plants, signals, settings, X, XI, sums, alive):
    """Advance many LTI plants in parallel over one chunk of samples, keeping running sums.

    Plants come in blocks of :data:`BLOCK`, stored plant-last; each block is one parallel
    task and independent of the others, so the results do not depend on the number of
    threads. Per plant the arithmetic is that of :func:`closed_loop`, in the same order.

    Parameters
    ----------
    ctrl : Controller
        ``Cx`` and ``xi0`` are not read (the states are ``XI``).
    plants : Plant
        Kind :data:`LTI`: ``A`` (n_blk, n_x, n_x, B), ``B``, ``C`` (n_blk, n_x, B) the ZOH
        matrices; ``cv`` and ``friction`` of any (n_blk, ., B) shape; ``G``,
        ``pneumatic`` and ``x0`` are not read.
    signals : Signals
        The chunk's samples: the reference ``r``, the input disturbance ``d``, each plant's
        sensor noise ``(n_blk, c, B)`` (``(n_blk, 0, B)`` for none), the reference run's
        output ``y_ref``, the chunk's first sample index in the run and the index where the
        run's end (its last 10 %, for the wind-up verdict) begins.
    settings : Settings
        ``check_every``: the samples between the blow-up checks; ``h``, ``fine`` and
        ``substeps`` are not read.
    X, XI : (n_blk, n_x, B), (n_blk, n_k, B) arrays
        Plant and controller states, carried from chunk to chunk (separate arguments:
        numba's parallel loops drop writes to arrays passed in a tuple).
    sums : (n_blk, 9, B) array
        Per plant: sum of e^2, max |e|, sum |e|, sum of (y - y_ref)^2, max |u_s|, the
        number of saturated samples (``u_s != u``), |e| at the first saturated sample
        (start it at -1: none yet), max |e| over the run's end and the number of saturated
        samples there; updated in place.
    alive : (n_blk, B) bool array
        A plant whose state turns non-finite or exceeds ``blowup_limit`` at a check is
        marked dead (its state is zeroed; its sums are meaningless from then on).

    Examples
    --------
    Two copies of the loop of :func:`closed_loop`'s example (``u = r - y`` on ``x' = u``,
    ZOH at 0.1 s), starting from 0 and 0.5, one sample:

    >>> import numpy as np
    >>> z = lambda *shape: np.zeros(shape)
    >>> ctrl = Controller(A=z(0, 0), B=z(0, 3), C=z(1, 0), D=np.array([[1.0, -1.0]]), Cx=z(1, 0),
    ...                   xi0=z(0), use_aw=False, u0=0.0, y0=0.0)
    >>> plants = Plant(kind=LTI, A=np.ones((1, 1, 1, 2)), B=np.full((1, 1, 2), 0.1),
    ...                C=np.ones((1, 1, 2)), G=z(1, 3), cv=z(1, 0, 2), friction=z(1, 0, 2),
    ...                pneumatic=z(20), x0=z(1), u0=0.0, y0=0.0)
    >>> X, XI = np.array([[[0.0, 0.5]]]), z(1, 0, 2)
    >>> sums, alive = z(1, 9, 2), np.ones((1, 2), np.bool_)
    >>> sums[:, 6] = -1.0
    >>> one = np.ones(1)
    >>> closed_loop_metrics(ctrl, plants, Signals(one, 0 * one, z(1, 0, 2), y_ref=one, first=0, tail=0),
    ...                     Settings(-np.inf, np.inf, 0.0, 0.1, fine=1, substeps=1, check_every=1000,
    ...                              blowup_limit=1e9), X, XI, sums, alive)
    >>> sums[0, 0].tolist(), np.round(X[0, 0], 3).tolist()
    ([1.0, 0.25], [0.1, 0.55])
    """
    state = BlockState(X, XI, sums, alive)
    for k in prange(X.shape[0]):
        _advance_block(ctrl, plants, signals, settings, state, k)


@njit(cache=True, parallel=True)
def closed_loop_metrics_friction(ctrl, plants, signals, settings, X, XI, sums, alive):
    """:func:`closed_loop_metrics` for LTI plants with friction at their input.

    ``plants`` (kind :data:`FRICTION`) holds the continuous-time ``A`` (n_blk, n_x, n_x, B),
    ``B``, ``C`` (n_blk, n_x, B), the velocity rows ``cv`` (n_blk, n_x, B) and the friction
    laws (n_blk, 8, B); ``settings.h`` is the step and ``settings.substeps`` the RK4
    sub-steps per sample (one for the whole batch). Per plant the arithmetic is that of
    :func:`closed_loop`'s FRICTION loop, in the same order.
    """
    state = BlockState(X, XI, sums, alive)
    for k in prange(X.shape[0]):
        _advance_block_friction(ctrl, plants, signals, settings, state, k)
