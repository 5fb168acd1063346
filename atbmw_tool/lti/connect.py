"""Interconnections of state-space systems: series, parallel, feedback, and interconnection by
named signals (MIMO), for one system or a stack of them over leading axes.

Every closed loop of the package is built here: the servo loop of a controller and a plant
(:func:`servo_loop`), the loop broken at the plant input (:func:`loop_at_input`), and the
unity feedback around a return ratio (:func:`feedback`). A system is an ``(A, B, C, D)``
tuple of arrays (``(..., n, n)``, ``(..., n, m)``, ``(..., p, n)``, ``(..., p, m)``), or
anything with those attributes (:class:`~atbmw_tool.lti.systems.LTISystem`, a model).
"""

from __future__ import annotations

import numpy as np

from ..errors import DesignError

__all__ = ["feedback", "interconnect", "loop_at_input", "parallel", "series", "servo_loop"]

#: ``|det(I - D F)|`` below this makes a loop's algebraic part ill-posed (unit loop gain).
_ILL_POSED = 1e-12


def _abcd(sys) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(sys, tuple):
        A, B, C, D = (np.asarray(x, dtype=float) for x in sys)
    else:
        A, B, C = (np.asarray(getattr(sys, k), dtype=float) for k in "ABC")
        D = getattr(sys, "D", None)
        D = np.zeros(C.shape[:-1] + B.shape[-1:]) if D is None else np.asarray(D, dtype=float)
    return A, B, C, D


def _lead(*arrays) -> tuple[int, ...]:
    return np.broadcast_shapes(*(a.shape[:-2] for a in arrays))


def _cat(arrays, axis: int, lead) -> np.ndarray:
    """Concatenate along ``axis`` (-1 or -2) after broadcasting the stack axes only."""
    return np.concatenate([np.broadcast_to(a, lead + a.shape[-2:]) for a in arrays], axis=axis)


def _block_diagonal(blocks, lead) -> np.ndarray:
    rows = sum(b.shape[-2] for b in blocks)
    cols = sum(b.shape[-1] for b in blocks)
    out = np.zeros(lead + (rows, cols))
    i = j = 0
    for b in blocks:
        out[..., i:i + b.shape[-2], j:j + b.shape[-1]] = b
        i, j = i + b.shape[-2], j + b.shape[-1]
    return out


def _close(A, B, C, D, F, G, H):
    """Close ``u = F y + G e`` around ``x' = A x + B u, y = C x + D u``; the output is ``H y``.

    The algebraic part ``(I - D F) y = C x + D G e`` is solved once; an ill-posed one
    (``det(I - D F)`` zero) raises :class:`~atbmw_tool.errors.DesignError`.
    """
    p = C.shape[-2]
    N = D @ F
    W = _neumann_inverse(N, p)
    if W is not None:  # no algebraic loop: the closed form is sums of products, exactly
        Wc, Wd = W @ C, W @ (D @ G)
    else:
        L = np.eye(p) - N
        if np.any(np.abs(np.linalg.det(L)) < _ILL_POSED):
            raise DesignError("the loop has an algebraic loop with unit gain (ill-posed)")
        Wc = np.linalg.solve(L, C)
        Wd = np.linalg.solve(L, D @ G)
    BF = B @ F
    return A + BF @ Wc, B @ G + BF @ Wd, H @ Wc, H @ Wd


def _neumann_inverse(N, p: int):
    """``(I - N)^-1 = I + N + N^2 + ...`` when ``N`` is nilpotent (the signals' direct paths
    form no loop, as when a strictly proper plant is in every loop), else ``None``."""
    W = np.broadcast_to(np.eye(p), N.shape).copy()
    term = W
    for _ in range(p):
        term = term @ N
        if not np.any(term):
            return W
        W = W + term
    return None


def series(first, second) -> tuple:
    """``second`` after ``first``: the system ``u -> second(first(u))``; states ``[first; second]``.

    Parameters
    ----------
    first, second : system
        ``first`` is ``m -> q``, ``second`` is ``q -> p`` (stacks broadcast).

    Returns
    -------
    (A, B, C, D) : arrays

    Examples
    --------
    ``1/s`` then a gain of 2:

    >>> A, B, C, D = series(([[0.0]], [[1.0]], [[1.0]], [[0.0]]), ([[-1.0]], [[0.0]], [[0.0]], [[2.0]]))
    >>> C, D
    (array([[2., 0.]]), array([[0.]]))
    """
    A1, B1, C1, D1 = _abcd(first)
    A2, B2, C2, D2 = _abcd(second)
    if C1.shape[-2] != B2.shape[-1]:
        raise DesignError(f"series: {C1.shape[-2]} outputs feed {B2.shape[-1]} inputs")
    lead = _lead(A1, B1, C1, D1, A2, B2, C2, D2)
    n1 = A1.shape[-1]
    A = _block_diagonal([A1, A2], lead)
    A[..., n1:, :n1] = B2 @ C1
    B = _cat([B1, B2 @ D1], -2, lead)
    C = _cat([D2 @ C1, C2], -1, lead)
    return A, B, C, np.broadcast_to(D2 @ D1, lead + (C2.shape[-2], B1.shape[-1])).copy()


def parallel(one, other) -> tuple:
    """``one + other`` (same inputs, outputs summed); states ``[one; other]``.

    Examples
    --------
    >>> A, B, C, D = parallel(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), ([[-2.0]], [[1.0]], [[1.0]], [[1.0]]))
    >>> A.diagonal(), D
    (array([-1., -2.]), array([[1.]]))
    """
    A1, B1, C1, D1 = _abcd(one)
    A2, B2, C2, D2 = _abcd(other)
    lead = _lead(A1, B1, C1, D1, A2, B2, C2, D2)
    return (_block_diagonal([A1, A2], lead),
            _cat([B1, B2], -2, lead),
            _cat([C1, C2], -1, lead), D1 + D2)


def feedback(forward, back=None, *, sign: float = -1.0) -> tuple:
    """The closed loop ``e -> y`` of ``y = forward(u)``, ``u = e + sign * back(y)``.

    Parameters
    ----------
    forward : system, ``m -> p``
    back : system, ``p -> m``, optional
        The identity (unity feedback) by default.
    sign : float
        ``-1`` for negative feedback.

    Returns
    -------
    (A, B, C, D) : arrays; states ``[forward; back]``

    Examples
    --------
    ``1/s`` in unity negative feedback is ``1/(s + 1)``:

    >>> A, B, C, D = feedback(([[0.0]], [[1.0]], [[1.0]], [[0.0]]))
    >>> A
    array([[-1.]])
    """
    A1, B1, C1, D1 = _abcd(forward)
    p, m = C1.shape[-2], B1.shape[-1]
    if back is None:
        A2, B2, C2, D2 = np.zeros((0, 0)), np.zeros((0, p)), np.zeros((m, 0)), np.eye(m, p)
    else:
        A2, B2, C2, D2 = _abcd(back)
    lead = _lead(A1, B1, C1, D1, A2, B2, C2, D2)
    # the stacked open system [forward; back]: inputs (u, y_in), outputs (y, v)
    A = _block_diagonal([A1, A2], lead)
    B = _block_diagonal([B1, B2], lead)
    C = _block_diagonal([C1, C2], lead)
    D = _block_diagonal([D1, D2], lead)
    F = np.zeros((m + p, p + m))
    F[:m, p:] = sign * np.eye(m)  # u = e + sign v
    F[m:, :p] = np.eye(p)  # the feedback system reads y
    G = np.vstack([np.eye(m), np.zeros((p, m))])
    H = np.hstack([np.eye(p), np.zeros((p, m))])
    return _close(A, B, C, D, F, G, H)


def interconnect(blocks, inputs, outputs) -> tuple:
    """Connect systems by the names of their signals (MIMO), as python-control's ``interconnect``.

    Each block's input named like some block's output is driven by that output; the inputs
    listed in ``inputs`` are the interconnection's inputs (an input named there and not
    produced by any block). The states are the blocks' in order.

    Parameters
    ----------
    blocks : sequence of (system, input_names, output_names)
        ``system`` as for :func:`series`; the names are tuples of str, one per channel.
    inputs, outputs : sequence of str
        The external inputs, and the signals (block outputs) to return.

    Returns
    -------
    (A, B, C, D) : arrays

    Raises
    ------
    DesignError
        A name is produced twice, an input is neither produced nor external, an output is
        not produced, or the algebraic loop is ill-posed.

    Examples
    --------
    A PI controller around ``1/(s + 1)``:

    >>> plant = (([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), ("u",), ("y",))
    >>> pi = (([[0.0]], [[1.0, -1.0]], [[1.0]], [[1.0, -1.0]]), ("r", "y"), ("u",))
    >>> A, B, C, D = interconnect([plant, pi], inputs=["r"], outputs=["y", "u"])
    >>> sorted(np.linalg.eigvals(A).real.round(6).tolist())
    [-1.0, -1.0]
    """
    systems = [_abcd(sys) for sys, _, _ in blocks]
    ins = [name for _, names, _ in blocks for name in names]
    outs = [name for _, _, names in blocks for name in names]
    for sys, (_, i_names, o_names) in zip(systems, blocks):
        if len(i_names) != sys[1].shape[-1] or len(o_names) != sys[2].shape[-2]:
            raise DesignError("interconnect: each block needs one name per input and per output")
    twice = sorted({n for n in outs if outs.count(n) > 1})
    if twice:
        raise DesignError(f"interconnect: signals produced twice: {twice}")
    missing = [n for n in ins if n not in outs and n not in inputs]
    if missing or any(n not in outs for n in outputs):
        raise DesignError(f"interconnect: signals neither produced nor external: "
                          f"{missing + [n for n in outputs if n not in outs]}")
    lead = _lead(*(x for sys in systems for x in sys))
    A, B, C, D = (_block_diagonal([sys[k] for sys in systems], lead) for k in range(4))
    F = np.zeros((len(ins), len(outs)))
    G = np.zeros((len(ins), len(inputs)))
    for i, name in enumerate(ins):
        if name in outs:
            F[i, outs.index(name)] = 1.0
        else:
            G[i, list(inputs).index(name)] = 1.0
    H = np.zeros((len(outputs), len(outs)))
    for i, name in enumerate(outputs):
        H[i, outs.index(name)] = 1.0
    return _close(A, B, C, D, F, G, H)


def servo_loop(controller, plant, *, measurement_noise: bool = False) -> tuple:
    """The closed loop of a controller and a SISO plant: input ``r``, outputs ``(y, u, ...)``.

    Parameters
    ----------
    controller : system
        Inputs ``(r, y)`` (columns 0 and 1), outputs ``u`` first, then any others.
    plant : system, ``u -> y`` (a stack broadcasts)
    measurement_noise : bool
        Add an input ``n`` (the last one) that the controller reads with ``y``: it sees
        ``y + n``, as a sensor's noise enters the loop.

    Returns
    -------
    (A, B, C, D) : arrays
        States ``[x_plant; x_controller]``; inputs ``r``, the controller's extra inputs and
        ``n`` (with ``measurement_noise``); outputs ``y``, then the controller's outputs in
        order.

    Examples
    --------
    A proportional gain of 2 (``u = 2 (r - y)``) around ``1/s``: the loop pole is ``-2``.

    >>> k = (np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[2.0, -2.0]])
    >>> A, B, C, D = servo_loop(k, ([[0.0]], [[1.0]], [[1.0]], [[0.0]]))
    >>> A.item(), C.ravel()
    (-2.0, array([ 1., -2.]))

    Noise at the sensor reaches ``u`` as ``-2 n`` at once, then through the loop:

    >>> A, B, C, D = servo_loop(k, ([[0.0]], [[1.0]], [[1.0]], [[0.0]]), measurement_noise=True)
    >>> B.ravel(), D[1].ravel()
    (array([ 2., -2.]), array([ 2., -2.]))
    """
    k = _abcd(controller)
    if measurement_noise:  # the y column once more, as the input n
        k = (k[0], np.concatenate([k[1], k[1][..., 1:2]], axis=-1), k[2],
             np.concatenate([k[3], k[3][..., 1:2]], axis=-1))
    q = k[2].shape[-2]
    k_out = ("u",) + tuple(f"_k{j}" for j in range(1, q))
    k_in = ("r", "y") + tuple(f"_in{j}" for j in range(2, k[1].shape[-1]))
    return interconnect([(plant, ("u",), ("y",)), (k, k_in, k_out)],
                        inputs=("r",) + k_in[2:], outputs=("y",) + k_out)


def loop_at_input(controller, plant) -> tuple:
    """The loop broken at the plant input, ``L = -K_uy P``: the plant, then the controller's
    ``y -> u`` channel negated (states ``[x_plant; x_controller]``).

    Parameters
    ----------
    controller : system with inputs ``(r, y)`` and ``u`` as output 0
    plant : system, ``u -> y``

    Returns
    -------
    (A, B, C, D) : arrays of the SISO return ratio

    Examples
    --------
    >>> k = (np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[2.0, -2.0]])
    >>> A, B, C, D = loop_at_input(k, ([[0.0]], [[1.0]], [[1.0]], [[0.0]]))
    >>> C.item(), D.item() + 0.0
    (2.0, 0.0)
    """
    Ak, Bk, Ck, Dk = _abcd(controller)
    A, B, C, D = series(plant, (Ak, Bk[..., 1:2], Ck[..., 0:1, :], Dk[..., 0:1, 1:2]))
    return A, B, -C, -D
