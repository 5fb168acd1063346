"""The compiled kernel's inputs: named tuples of arrays and numbers, and the plant kinds.

:mod:`.kernel` takes these (numba compiles a named tuple as a struct, so a field keeps its
name inside the loop); this module has no numba, so the simulator builds them without
importing it. The single run and the batch share the layout; the batch's plants are stacked
plant-last in blocks (see :class:`Plant`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["LTI", "PNEUMATIC", "CLOSED_LOOP", "FRICTION", "OK", "BLEW_UP", "PLANT_NON_FINITE",
           "Controller", "Plant", "Settings", "Signals", "Logs", "BlockState"]

#: Plant kinds.
LTI, PNEUMATIC, CLOSED_LOOP, FRICTION = 0, 1, 2, 3
#: Status codes written to ``status[0]``; ``status[1]`` is the sample index.
OK, BLEW_UP, PLANT_NON_FINITE = 0, 1, 2


class Controller(NamedTuple):
    """The sampled controller, as the kernels read it (float64 C-contiguous arrays).

    Attributes
    ----------
    A : (n_k, n_k) array
    B : (n_k, 3) array
        Input columns r, y and the anti-windup input (zeros when there is none).
    C : (n_o, n_k) array
        Output 0 is the command ``u`` (minus ``u0``).
    D : (n_o, 2) array
        Feedthrough of r and y.
    Cx : (n_o, n_x) array
        Output rows on the plant state: :data:`CLOSED_LOOP` only (``(n_o, 0)`` otherwise).
    xi0 : (n_k,) array
        The initial state (zeros, or a bumpless start); the batch starts from its ``XI``.
    use_aw : bool
        The controller has an anti-windup input.
    u0, y0 : float
        Operating point: the command is ``o_0 + u0``; r and y enter minus ``y0``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Cx: np.ndarray
    xi0: np.ndarray
    use_aw: bool
    u0: float
    y0: float


class Plant(NamedTuple):
    """The plant of one run, or the stacked plants of a batch (a leading block axis and the
    plants plant-last: ``A`` (n_blk, n_x, n_x, B), ``B``, ``C``, ``cv`` (n_blk, n_x, B),
    ``friction`` (n_blk, 8, B)).

    Attributes
    ----------
    kind : int
        :data:`LTI`, :data:`PNEUMATIC`, :data:`CLOSED_LOOP` or :data:`FRICTION`.
    A : (n_x, n_x) array
        LTI: the ZOH ``A_d``; CLOSED_LOOP: the loop's ``A_d``; FRICTION: the continuous ``A``.
    B : (n_x,) array
        LTI: ``B_d``; FRICTION: the continuous input column.
    C : (n_x,) array
        The output row (CLOSED_LOOP: the loop's y row).
    G : (n_x, 3) array
        CLOSED_LOOP: the loop's input columns r, d, n.
    cv : (n_x,) array
        FRICTION: the velocity row ``C A``.
    friction : (8,) array
        FRICTION: the law's ``kernel_parameters()``.
    pneumatic : (20,) array
        PNEUMATIC: the cylinder's ``kernel_parameters()``.
    x0 : (n_x,) array
        The initial state (the batch starts from its ``X``).
    u0, y0 : float
        Operating point: the plant receives ``u_s - u0 + d``; it outputs ``C x + y0``.

    The fields another kind does not read are zeros of the right rank.
    """

    kind: int
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    G: np.ndarray
    cv: np.ndarray
    friction: np.ndarray
    pneumatic: np.ndarray
    x0: np.ndarray
    u0: float
    y0: float


class Settings(NamedTuple):
    """The run's settings.

    Attributes
    ----------
    u_min, u_max : float
        The saturation (``-inf, inf``: none).
    quantum : float
        The sensor's resolution (0: no quantization).
    h : float
        The controller's step [s].
    fine : int
        Controller steps per sample.
    substeps : int
        RK4 sub-steps per step of the nonlinear plants.
    check_every : int
        Samples between the checks of the state (the batch: the chunk's length).
    blowup_limit : float
        The batch: a plant state beyond it marks the plant dead.
    input_lag : int
        FRICTION, one run with ``fine = 1``: the plant's input dead time, its whole samples.
    input_lag_weight : float
        ... and its fraction of a sample, in [0, 1): the plant receives the mean over the
        sample of the delayed held input, ``(1 - w) u[k - m] + w u[k - m - 1]`` (before the
        record, the plant at rest: ``u0``), which is exact for whole samples.
    """

    u_min: float
    u_max: float
    quantum: float
    h: float
    fine: int
    substeps: int
    check_every: int
    blowup_limit: float
    input_lag: int = 0
    input_lag_weight: float = 0.0


class Signals(NamedTuple):
    """The samples the loop runs over (one run: the whole run; the batch: one chunk).

    Attributes
    ----------
    r, d : (c,) arrays
        The reference (as given: the loop subtracts the controller's ``y0``) and the
        disturbance (LTI: at the plant input; pneumatic: the load force).
    noise : array
        The sensor noise: (c,) for one run; (n_blk, c, B) for the batch, ``(n_blk, 0, B)``
        for none.
    y_ref : (c,) array
        The batch: the reference run's output (``(0,)`` for one run).
    first : int
        The batch: the chunk's first sample index in the run.
    tail : int
        The batch: the index where the run's end (its last 10 %, for the wind-up verdict)
        begins.
    """

    r: np.ndarray
    d: np.ndarray
    noise: np.ndarray
    y_ref: np.ndarray
    first: int
    tail: int


class Logs(NamedTuple):
    """The log channels of one run, written in place.

    Attributes
    ----------
    y, y_meas, u, u_c, d_e_hat : (N,) arrays
    x_hat : (N, n_h) array
    plant_states : (N, n_x) array
    x_hat_index : (n_h,) int array
        The controller states logged in ``x_hat``.
    u_c_row, d_e_row : int
        The controller outputs logged as u_c and d_e_hat (-1: absent).
    """

    y: np.ndarray
    y_meas: np.ndarray
    u: np.ndarray
    u_c: np.ndarray
    d_e_hat: np.ndarray
    x_hat: np.ndarray
    plant_states: np.ndarray
    x_hat_index: np.ndarray
    u_c_row: int
    d_e_row: int


class BlockState(NamedTuple):
    """The batch's running state, written in place: every block's (a leading block axis),
    or one block's (plant-last, shapes below).

    Attributes
    ----------
    X : (n_x, B) array
        The plants' states.
    XI : (n_k, B) array
        The controllers' states.
    sums : (9, B) array
        The running sums (see :func:`.kernel.closed_loop_metrics`).
    alive : (B,) bool array
        False for a plant that blew up.
    """

    X: np.ndarray
    XI: np.ndarray
    sums: np.ndarray
    alive: np.ndarray
