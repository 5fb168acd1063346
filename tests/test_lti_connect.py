"""The core's interconnections against python-control's (``series``, ``parallel``, ``feedback``,
``interconnect``) on random MIMO systems, one at a time and stacked, compared by their
frequency responses (a realization is only defined up to a similarity) and their poles.

The reference responses are python-control's ``frequency_response`` of its own
interconnection; the core's are read with :func:`atbmw_tool.lti.freqresp.frequency_response`,
which ``tests/test_numpy_formulas.py`` and ``tests/test_lti_against_libraries.py`` compare
with plain numpy and scipy.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from atbmw_tool.errors import DesignError
from atbmw_tool.lti.connect import (feedback, interconnect, loop_at_input, parallel, series,
                                    servo_loop)
from atbmw_tool.lti.freqresp import frequency_response

W = np.logspace(-2, 3, 40)
S = 1j * W


def _random(rng, n, p, m, *, strictly_proper=False):
    A = rng.standard_normal((n, n)) - 2.0 * np.eye(n)
    B, C = rng.standard_normal((n, m)), rng.standard_normal((p, n))
    D = np.zeros((p, m)) if strictly_proper else 0.3 * rng.standard_normal((p, m))
    return A, B, C, D


def _reference(sys) -> np.ndarray:
    """python-control's response of ``sys``, as ``(k, p, m)``."""
    fr = control.frequency_response(sys, W, squeeze=False)
    return np.moveaxis(fr.complex, -1, 0)


def _close(ours, theirs, rtol=1e-10):
    got = frequency_response(*ours, S)
    ref = _reference(theirs)
    scale = np.abs(ref).max()
    np.testing.assert_allclose(got, ref, rtol=0, atol=rtol * scale)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(ours[0])),
                               np.sort_complex(control.poles(theirs)), rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("seed", range(6))
def test_series_and_parallel_equal_python_control(seed):
    rng = np.random.default_rng(seed)
    g1, g2 = _random(rng, 3, 2, 2), _random(rng, 2, 3, 2)
    _close(series(g1, g2), control.series(control.ss(*g1), control.ss(*g2)))
    g3 = _random(rng, 4, 2, 2)
    _close(parallel(g1, g3), control.parallel(control.ss(*g1), control.ss(*g3)))


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_feedback_equals_python_control(seed, sign):
    rng = np.random.default_rng(100 + seed)
    g, k = _random(rng, 3, 2, 2), _random(rng, 2, 2, 2)
    _close(feedback(g, k, sign=sign), control.feedback(control.ss(*g), control.ss(*k), sign=sign))
    _close(feedback(g, sign=sign), control.feedback(control.ss(*g), np.eye(2), sign=sign))


def test_interconnect_by_named_signals_equals_python_control():
    """Two plants coupled through a static spring-like matrix, each under its own controller:
    the shape of the wing's loops (2 x 2 plant, 2 SISO controllers)."""
    rng = np.random.default_rng(7)
    P = _random(rng, 4, 2, 2, strictly_proper=True)
    K1, K2 = _random(rng, 2, 1, 2), _random(rng, 2, 1, 2)
    blocks = [(P, ("u1", "u2"), ("y1", "y2")), (K1, ("r1", "y1"), ("u1",)),
              (K2, ("r2", "y2"), ("u2",))]
    ours = interconnect(blocks, inputs=["r1", "r2"], outputs=["y1", "y2", "u1"])
    theirs = control.interconnect(
        [control.ss(*P, inputs=["u1", "u2"], outputs=["y1", "y2"], name="P"),
         control.ss(*K1, inputs=["r1", "y1"], outputs=["u1"], name="K1"),
         control.ss(*K2, inputs=["r2", "y2"], outputs=["u2"], name="K2")],
        inplist=["r1", "r2"], outlist=["y1", "y2", "u1"])
    _close(ours, theirs)


def test_servo_loop_and_loop_at_input_equal_python_control():
    rng = np.random.default_rng(3)
    P = _random(rng, 3, 1, 1, strictly_proper=True)
    K = _random(rng, 2, 3, 2)  # inputs (r, y), outputs (u, two others)
    cp = control.ss(*P, inputs=["u"], outputs=["y"])
    ck = control.ss(*K, inputs=["r", "y"], outputs=["u", "v", "w"])
    theirs = control.interconnect([cp, ck], inplist=["r"], outlist=["y", "u", "v", "w"])
    _close(servo_loop(K, P), theirs)
    # broken at the plant input: L = -K_uy P
    L = -control.series(cp, control.ss(K[0], K[1][:, 1:2], K[2][0:1], K[3][0:1, 1:2]))
    _close(loop_at_input(K, P), L)


def test_stacks_broadcast_and_equal_one_at_a_time():
    rng = np.random.default_rng(5)
    plants = [_random(rng, 3, 1, 1, strictly_proper=True) for _ in range(4)]
    K = _random(rng, 2, 2, 2)
    stack = tuple(np.stack([p[i] for p in plants]) for i in range(4))
    loops = servo_loop(K, stack)
    assert loops[0].shape == (4, 5, 5)
    for j, p in enumerate(plants):
        one = servo_loop(K, p)
        for a, b in zip(loops, one):
            np.testing.assert_allclose(a[j], b, rtol=1e-13, atol=1e-13)


def test_ill_posed_and_unnamed_signals_are_refused():
    unit = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1)))
    with pytest.raises(DesignError, match="algebraic loop with unit gain"):
        feedback(unit, sign=1.0)
    with pytest.raises(DesignError, match="neither produced nor external: \\['e'\\]"):
        interconnect([(unit, ("e",), ("y",))], inputs=["r"], outputs=["y"])
    with pytest.raises(DesignError, match="produced twice: \\['y'\\]"):
        interconnect([(unit, ("r",), ("y",)), (unit, ("y",), ("y",))], inputs=["r"], outputs=["y"])
    with pytest.raises(DesignError, match="2 outputs feed 1 inputs"):
        series((np.zeros((1, 1)), np.ones((1, 1)), np.ones((2, 1)), np.zeros((2, 1))), unit)
