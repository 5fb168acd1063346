"""Formulas computed with numpy in the commands, against the library each one replaces.

Importing scipy.signal (0.5 s) or python-control (2 s) for one formula costs more than the
command's work; the commands compute it with numpy and these tests keep the library as the
oracle.
"""

import numpy as np
import pytest
from scipy.signal import ss2tf

from atbmw_tool.analysis.robustness import _tf, mismatch_poles
from atbmw_tool.io.convert import load
from atbmw_tool.models import StateSpaceModel

from .conftest import PAPER


def _scipy_tf(model):
    D = model.D if model.D is not None else np.zeros((1, 1))
    num, den = ss2tf(model.A, model.B, model.C, D)
    num = np.trim_zeros(np.atleast_1d(num[0]), "f")
    return (num if num.size else np.zeros(1)), np.atleast_1d(den)


MODELS = [PAPER / "models" / f"{a}_cat{c}.yaml" for a in "BLMNO" for c in ("I", "II")]


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_transfer_function_equals_scipy_ss2tf(path):
    model = load(path)
    num, den = _tf(model)
    ref_num, ref_den = _scipy_tf(model)
    np.testing.assert_array_equal(num, ref_num)
    np.testing.assert_array_equal(den, ref_den)


def test_transfer_function_with_feedthrough_and_random_models():
    rng = np.random.default_rng(3)
    for n in (1, 2, 4, 6):
        A = rng.standard_normal((n, n))
        model = StateSpaceModel(A=A, B=rng.standard_normal((n, 1)), C=rng.standard_normal((1, n)),
                                D=[[0.7]])
        for ours, ref in zip(_tf(model), _scipy_tf(model)):
            np.testing.assert_allclose(ours, ref, rtol=1e-12, atol=1e-12)


def test_mismatch_poles_of_the_paper_plants_unchanged():
    """M(s) poles of B (Category II against I) from the numpy polynomials."""
    poles = mismatch_poles(load(PAPER / "models" / "B_catI.yaml"), load(PAPER / "models" / "B_catII.yaml"))
    nP, dP = _scipy_tf(load(PAPER / "models" / "B_catII.yaml"))
    nN, dN = _scipy_tf(load(PAPER / "models" / "B_catI.yaml"))
    den = np.polymul(dP, nN)
    assert np.all(np.min(np.abs(poles[:, None] - np.roots(den)[None, :]), axis=1) < 1e-9)


def test_stacked_frequency_response_equals_the_point_loop():
    """frequency_response's stacked solves give a plain per-point loop's values to the bit, for
    one system and for a stack of them, and a singular point (a pole on the grid) is inf
    without disturbing the others."""
    from atbmw_tool.lti.freqresp import frequency_response

    rng = np.random.default_rng(11)
    for n, p, m in ((1, 1, 1), (2, 1, 1), (6, 3, 2), (9, 1, 2)):
        A, B = rng.standard_normal((n, n)) * 20, rng.standard_normal((n, m))
        C, D = rng.standard_normal((p, n)), rng.standard_normal((p, m))
        s = 1j * np.logspace(-3, 4, 5000)
        loop = np.array([C @ np.linalg.solve(sk * np.eye(n) - A, B) + D for sk in s])
        np.testing.assert_array_equal(frequency_response(A, B, C, D, s), loop)
        stack = np.stack([A, 2 * A, -A])
        out = frequency_response(stack, B, C, D, s[:50])
        for j, Aj in enumerate(stack):
            np.testing.assert_array_equal(
                out[j], [C @ np.linalg.solve(sk * np.eye(n) - Aj, B) + D for sk in s[:50]])
    A = np.diag([0.0, -2.0])
    out = frequency_response(A, np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)), [1j, 0.0, 2j])
    assert np.isinf(out[1, 0, 0]) and np.all(np.isfinite(out[[0, 2], 0, 0]))
    assert out[0, 0, 0] == pytest.approx(1 / 1j + 1 / (1j + 2))


def test_modal_frequency_response_equals_the_point_loop_and_falls_back_on_a_jordan_block():
    """The modal expansion (the sweep's many plants on one grid) against a plain per-point
    numpy solve: stable, unstable and lightly damped systems to 1e-10; a Jordan block
    (eigenvectors singular) is solved instead, to the bit; a pole on the grid is inf."""
    from atbmw_tool.lti.freqresp import modal_frequency_response

    rng = np.random.default_rng(4)
    s = 1j * np.logspace(-2, 3, 300)
    stack = [rng.standard_normal((4, 4)) * 10 for _ in range(5)]
    stack.append(np.array([[-1.0, 1.0, 0, 0], [0, -1.0, 1.0, 0], [0, 0, -1.0, 0], [0, 0, 0, -3.0]]))
    A = np.stack(stack)
    B, C, D = rng.standard_normal((4, 2)), rng.standard_normal((3, 4)), rng.standard_normal((3, 2))
    out = modal_frequency_response(A, B, C, D, s)
    for j, Aj in enumerate(A):
        loop = np.array([C @ np.linalg.solve(sk * np.eye(4) - Aj, B) + D for sk in s])
        if j < 5:
            np.testing.assert_allclose(out[j], loop, rtol=1e-10, atol=1e-12 * np.abs(loop).max())
        else:
            np.testing.assert_array_equal(out[j], loop)
    single = modal_frequency_response(np.diag([0.0, -2.0]), np.ones((2, 1)), np.ones((1, 2)),
                                      np.zeros((1, 1)), [1j, 0.0])
    assert np.isinf(single[1, 0, 0]) and single[0, 0, 0] == pytest.approx(1 / 1j + 1 / (1j + 2))
