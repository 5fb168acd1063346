"""The compiled loop of a MIMO plant under controllers that each hold some of its channels.

A plant of ``n`` inputs and ``n`` outputs (channel ``c`` is input ``c`` and output ``c``: a
wing's strut voltage and stroke) is run under **blocks**: block ``b`` is one discrete
controller over the channels ``chan0[b] .. chan0[b] + m[b] - 1``, with inputs
``(r_1..r_m, y_1..y_m, aw_1..aw_m)`` and outputs whose first ``m`` rows are the commands
``u_1..u_m``. Decentralized control is ``n`` blocks of one channel (each actuator's own
SISO controller); a centralized controller is one block of ``n``. Per sample ``i``::

    y   = C_p x                                  (every channel)
    y_m = y + n_i
    o_b = C_b xi_b + D_br (r_i - y0) + D_by (y_m - y0)          (the block's channels)
    u   = o_b[:m] + u0,   u_s = min(max(u, lo), hi)            (per channel)
    xi_b' = A_b xi_b + B_br (r_i - y0) + B_by (y_m - y0) [+ B_baw (u_s - u)]
    x'  = A_d x + B_d (u_s + d_i)

The anti-windup term is added only when the block uses it and one of its channels is
clipped, as in :mod:`.kernel`'s SISO loop (each of whose pieces, for a block of one channel,
is the same arithmetic in the same order). The blocks' matrices are stored padded in 3-D
arrays (:class:`Blocks`); a block reads only its own ``n_k x n_k`` corner. With
``NUMBA_DISABLE_JIT=1`` the loop runs as plain Python.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .kernel_inputs import BLEW_UP, OK

__all__ = ["Blocks", "MimoPlant", "MimoLogs", "mimo_closed_loop"]


class Blocks(NamedTuple):
    """The controllers of a MIMO loop, padded to the largest block.

    Attributes
    ----------
    A : (n_b, n_k, n_k) array
        Each block's state matrix (upper-left ``n_k[b]`` corner used).
    B : (n_b, n_k, 3 m_max) array
        Input columns: ``r_1..r_m`` at ``0..m-1``, ``y_1..y_m`` at ``m_max..``, ``aw_1..aw_m``
        at ``2 m_max..``.
    C : (n_b, n_o, n_k) array
        Output rows; the first ``m[b]`` are the commands.
    D : (n_b, n_o, 2 m_max) array
        Feedthrough from ``r`` (columns ``0..``) and ``y`` (``m_max..``).
    n_k, n_o, m, chan0 : (n_b,) int arrays
        Each block's states, outputs, channels and first channel.
    use_aw : (n_b,) bool array
        The block has anti-windup inputs.
    xi0 : (n_b, n_k) array
        Initial states.
    u0, y0 : (n,) arrays
        Per channel: the command is ``o + u0``; ``r`` and ``y`` enter minus ``y0``.
    u_min, u_max : (n,) arrays
        Per channel saturation (``-inf, inf``: none).
    u_c_row, d_e_row : (n,) int arrays
        The row of the channel's ``u_c`` and ``d_e_hat`` in its block's outputs (-1: none).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    n_k: np.ndarray
    n_o: np.ndarray
    m: np.ndarray
    chan0: np.ndarray
    use_aw: np.ndarray
    xi0: np.ndarray
    u0: np.ndarray
    y0: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    u_c_row: np.ndarray
    d_e_row: np.ndarray


class MimoPlant(NamedTuple):
    """A sampled MIMO plant: ``A`` (n_x, n_x), ``B`` (n_x, n), ``C`` (n, n_x), ``x0`` (n_x,)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    x0: np.ndarray


class MimoLogs(NamedTuple):
    """Per sample and channel (N, n): ``y``, ``y_meas``, ``u`` (applied), ``u_c``, ``d_e_hat``;
    ``x`` (N, n_x) the plant's state before each sample, or (0, n_x) to log none."""

    y: np.ndarray
    y_meas: np.ndarray
    u: np.ndarray
    u_c: np.ndarray
    d_e_hat: np.ndarray
    x: np.ndarray


@njit(cache=True, inline="always")
def _plant_output(plant, x, noise, i, y, ym):
    """``y = C_p x`` and ``y_m = y + n_i`` (every channel)."""
    for c in range(y.size):
        acc = 0.0
        for l in range(x.size):
            acc += plant.C[c, l] * x[l]
        y[c] = acc
        ym[c] = acc + noise[i, c]


@njit(cache=True, inline="always")
def _plant_update(plant, x, w, nxt):
    """``x <- A_d x + B_d w`` (``nxt`` is scratch of x's size)."""
    for row in range(x.size):
        acc = 0.0
        for l in range(x.size):
            acc += plant.A[row, l] * x[l]
        for c in range(w.size):
            acc += plant.B[row, c] * w[c]
        nxt[row] = acc
    for row in range(x.size):
        x[row] = nxt[row]


@njit(cache=True)
def mimo_closed_loop(blocks, plant, r, d, noise, logs, check_every, status):  # noqa: C901
    """Run the MIMO loop over ``r``, ``d`` and ``noise`` (N, n) and fill ``logs``.

    ``status`` (2,) is set to ``(OK, 0)``, or ``(BLEW_UP, i)`` at the first check (every
    ``check_every`` samples and at the end) that sees a non-finite state.
    """
    N, n = r.shape
    n_b = blocks.n_k.size
    x = plant.x0.copy()
    nxt_x = np.zeros(x.size)
    xi = blocks.xi0.copy()
    nk_max = xi.shape[1]
    nxt_k = np.zeros(nk_max)
    o = np.zeros(blocks.C.shape[1])
    y = np.zeros(n)
    ym = np.zeros(n)
    w = np.zeros(n)
    aw = np.zeros(n)
    m_max = blocks.B.shape[2] // 3
    countdown = check_every
    keep_x = logs.x.shape[0] > 0
    status[0], status[1] = OK, 0
    for i in range(N):
        _plant_output(plant, x, noise, i, y, ym)
        if keep_x:
            for l in range(x.size):
                logs.x[i, l] = x[l]
        for b in range(n_b):
            nk, no, m, c0 = blocks.n_k[b], blocks.n_o[b], blocks.m[b], blocks.chan0[b]
            for row in range(no):
                acc = 0.0
                for l in range(nk):
                    acc += blocks.C[b, row, l] * xi[b, l]
                for j in range(m):
                    c = c0 + j
                    acc += (blocks.D[b, row, j] * (r[i, c] - blocks.y0[c])
                            + blocks.D[b, row, m_max + j] * (ym[c] - blocks.y0[c]))
                o[row] = acc
            clipped = False
            for j in range(m):
                c = c0 + j
                u = o[j] + blocks.u0[c]
                u_s = min(max(u, blocks.u_min[c]), blocks.u_max[c])
                aw[c] = u_s - u
                if u_s != u:
                    clipped = True
                w[c] = u_s + d[i, c]
                logs.y[i, c], logs.y_meas[i, c], logs.u[i, c] = y[c], ym[c], u_s
                k = blocks.u_c_row[c]
                logs.u_c[i, c] = (o[k] if k >= 0 else o[j]) + blocks.u0[c]
                k = blocks.d_e_row[c]
                logs.d_e_hat[i, c] = o[k] if k >= 0 else 0.0
            with_aw = blocks.use_aw[b] and clipped
            for row in range(nk):
                acc = 0.0
                for l in range(nk):
                    acc += blocks.A[b, row, l] * xi[b, l]
                for j in range(m):
                    c = c0 + j
                    acc += (blocks.B[b, row, j] * (r[i, c] - blocks.y0[c])
                            + blocks.B[b, row, m_max + j] * (ym[c] - blocks.y0[c]))
                    if with_aw:
                        acc += blocks.B[b, row, 2 * m_max + j] * aw[c]
                nxt_k[row] = acc
            for row in range(nk):
                xi[b, row] = nxt_k[row]
        _plant_update(plant, x, w, nxt_x)
        countdown -= 1
        if countdown == 0 or i == N - 1:
            countdown = check_every
            finite = True
            for v in x:
                if not math.isfinite(v):
                    finite = False
            for b in range(n_b):
                for l in range(blocks.n_k[b]):
                    if not math.isfinite(xi[b, l]):
                        finite = False
            if not finite:
                status[0], status[1] = BLEW_UP, i
                return
