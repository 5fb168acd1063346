"""The package's matrix exponential, logarithm, Frechet derivative and zeros on the cases their
references test them on.

Sources of the cases:

* scipy's ``TestExpM``, ``TestExpmFrechet`` and ``TestLogM``
  (``scipy/linalg/tests/test_matfuncs.py``) and the dense ``TestExpM`` of
  ``scipy/sparse/linalg/tests/test_matfuncs.py`` (scipy commit 3dbf660a, August 2026), run
  against :func:`atbmw_tool.lti.discretize.expm` and the identification's discretisation and ``d2c``;
* John Burkardt's ``test_matrix_exponential`` collection (tests 1-14, exact values as scipy
  ports them; test 14 is Moler's badly scaled matrix, Cleve's Corner "A Balancing Act for the
  Matrix Exponential", 2012);
* Al-Mohy and Higham, "Improved inverse scaling and squaring algorithms for the matrix
  logarithm", SIAM J. Sci. Comput. 34(4), 2012, Experiment 1 (the triangular matrix whose
  logarithm has entries up to 3e14; scipy's ``test_triangularity_perturbation``);
* zeros: the Rosenbrock pencil's finite eigenvalues as python-control's ``StateSpace.zeros``
  computes them (scipy's QZ without slycot), ``scipy.signal.butter`` and ``control.pade`` for
  systems whose zeros are known, and Emami-Naeini and Van Dooren (1982) for the invariance
  under diagonal scaling of the states.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import control
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal
from scipy.special import binom, factorial

from atbmw_tool.analysis import small_gain
from atbmw_tool.errors import DesignError
from atbmw_tool.identification.init import d2c
from atbmw_tool.identification.structures import (companion, discretize,
                                                  discretize_with_derivatives, free)
from atbmw_tool.lti.discretize import expm
from atbmw_tool.lti.zeros import transmission_zeros
from atbmw_tool.lti.discretize import zoh

from .realistic_actuators import _series as series_blocks

# ============================================================================ expm

E = np.e


def test_scipy_zero_single_element_and_empty():
    np.testing.assert_allclose(expm(np.zeros((2, 2))), np.eye(2), atol=0)
    np.testing.assert_allclose(expm([[1.0]]), [[E]], rtol=1e-15)
    for dt in (int, float, complex):
        for shape in ((0, 0), (1, 1), (3, 0, 0)):
            out = expm(np.zeros(shape, dtype=dt))
            assert out.shape == shape
            assert out.dtype == (np.complex128 if dt is complex else np.float64)


def test_scipy_2x2_and_nx2x2_closed_forms():
    """Integer matrices with integer eigenvalues, exact exponentials (scipy's symbolic values),
    one at a time and as a Fortran-ordered stack."""
    a = np.array([[[1, 4], [1, 1]], [[1, 3], [1, -1]], [[1, 3], [4, 5]], [[1, 3], [5, 3]],
                  [[4, 5], [-3, -4]]], order="F")
    a_res = np.array([
        [[(E**4 + 1) / (2 * E), (E**4 - 1) / E], [(E**4 - 1) / 4 / E, (E**4 + 1) / (2 * E)]],
        [[1 / (4 * E**2) + (3 * E**2) / 4, (3 * E**2) / 4 - 3 / (4 * E**2)],
         [E**2 / 4 - 1 / (4 * E**2), 3 / (4 * E**2) + E**2 / 4]],
        [[3 / (4 * E) + E**7 / 4, -3 / (8 * E) + (3 * E**7) / 8],
         [-1 / (2 * E) + E**7 / 2, 1 / (4 * E) + (3 * E**7) / 4]],
        [[5 / (8 * E**2) + (3 * E**6) / 8, -3 / (8 * E**2) + (3 * E**6) / 8],
         [-5 / (8 * E**2) + (5 * E**6) / 8, 3 / (8 * E**2) + (5 * E**6) / 8]],
        [[-3 / (2 * E) + (5 * E) / 2, -5 / (2 * E) + (5 * E) / 2],
         [3 / (2 * E) - (3 * E) / 2, 5 / (2 * E) - (3 * E) / 2]]])
    np.testing.assert_allclose(expm(a), a_res, rtol=1e-12)
    for ai, ri in zip(a, a_res):
        np.testing.assert_allclose(expm(ai), ri, rtol=1e-12)


def test_scipy_stack_member_does_not_change_another():
    """scipy's gh-25924 case: the first matrix needs scaling and squaring, the others do not;
    the stack equals the matrices one at a time, real and complex."""
    rng = np.random.default_rng(1234)
    for cplx in (False, True):
        A = rng.standard_normal((4, 6, 6))
        if cplx:
            A = A + 1j * rng.standard_normal((4, 6, 6))
        A[0] *= 8
        A[1:] /= np.abs(A[1:]).sum(axis=1).max(axis=-1)[:, None, None]
        one_at_a_time = np.stack([expm(x) for x in A])
        np.testing.assert_allclose(expm(A), one_at_a_time, rtol=1e-14, atol=0)
        # and a (2, 2, 6, 6) stack keeps its shape
        np.testing.assert_allclose(expm(A.reshape(2, 2, 6, 6)).reshape(4, 6, 6), one_at_a_time,
                                   rtol=1e-14, atol=0)


def test_scipy_readonly_and_integer_input():
    a = np.ones((7, 7))
    a.flags.writeable = False
    expm(a)
    Q = np.array([[-500, 500, 0, 0], [0, -550, 360, 190], [0, 630, -630, 0], [0, 0, 0, 0]],
                 dtype=np.int16)
    np.testing.assert_allclose(expm(Q), sla.expm(1.0 * Q), rtol=1e-15)


def test_scipy_bidiagonal_and_pade_cases():
    e1, e2 = math.exp(1), math.exp(2)
    A = np.array([[1, 3, 0], [0, 1, 5], [0, 0, 2]], dtype=float)
    np.testing.assert_allclose(
        expm(A), [[e1, 3 * e1, 15 * (e2 - 2 * e1)], [0, e1, 5 * (e2 - e1)], [0, 0, e2]],
        rtol=1e-13)
    for scale in (1e-2, 1e-1, 5e-1, 1, 10):
        for dt in (float, complex):
            np.testing.assert_array_almost_equal_nulp(expm(scale * np.eye(3, dtype=dt)),
                                                      np.exp(scale) * np.eye(3), nulp=100)


def test_al_mohy_higham_triangular_matrix():
    """expm of the logarithm of Al-Mohy and Higham's Experiment 1 matrix (entries up to 3e14)
    returns the matrix (entries 3e4) to 1e-4; the Taylor sum without the exact triangular
    squarings returned -2.95e11 for an entry of 3e4."""
    A = np.array([[3.2346e-1, 3e4, 3e4, 3e4], [0, 3.0089e-1, 3e4, 3e4],
                  [0, 0, 3.221e-1, 3e4], [0, 0, 0, 3.0744e-1]])
    A_logm = np.array([
        [-1.12867982029050462e+00, 9.61418377142025565e+04,
         -4.52485573953179264e+09, 2.92496941103871812e+14],
        [0.0, -1.20101052953082288e+00, 9.63469687211303099e+04, -4.68104828911105442e+09],
        [0.0, 0.0, -1.13289322264498393e+00, 9.53249183094775653e+04],
        [0.0, 0.0, 0.0, -1.17947533272554850e+00]])
    np.testing.assert_allclose(expm(A_logm), A, rtol=1e-4)


def _burkardt_13_power(n, p):
    """``A^p`` of Burkardt's test 13 (Ward's example 4, a Forsythe matrix), exactly."""
    if n != int(n) or n < 2 or p != int(p) or p < 0:
        raise ValueError("n >= 2 and p >= 0 must be integers")
    a, b = divmod(p, n)
    large = np.power(10.0, -n * a)
    small = large * np.power(10.0, -n)
    return np.diag([large] * (n - b), b) + np.diag([small] * b, b - n)


BURKARDT = {
    1: ([[1, 0], [0, 2]], [[E, 0], [0, E**2]]),
    2: ([[1, 3], [3, 2]], [[39.322809708033859, 46.166301438885753],
                           [46.166301438885768, 54.711576854329110]]),
    3: ([[0, 1], [-39, -40]],
        [[39 / (38 * E) - 1 / (38 * np.exp(39)), -np.expm1(-38) / (38 * E)],
         [39 * np.expm1(-38) / (38 * E), -1 / (38 * E) + 39 / (38 * np.exp(39))]]),
    4: ([[-49, 24], [-64, 31]],
        np.dot(np.array([[3.0, 1], [4, 2]]) * np.exp([-17.0, -1]), [[1, -0.5], [-2, 1.5]])),
    5: ([[0, 6, 0, 0], [0, 0, 6, 0], [0, 0, 0, 6], [0, 0, 0, 0]],
        [[1, 6, 18, 36], [0, 1, 6, 18], [0, 0, 1, 6], [0, 0, 0, 1]]),
    6: ([[1, 1], [0, 1]], [[E, E], [0, E]]),
    7: ([[1 + np.spacing(1), 1], [0, 1 - np.spacing(1)]], [[E, E], [0, E]]),
    8: ([[21, 17, 6], [-5, -1, -6], [4, 4, 16]],
        np.array([[13 * np.exp(16) - np.exp(4), 13 * np.exp(16) - 5 * np.exp(4),
                   2 * np.exp(16) - 2 * np.exp(4)],
                  [-9 * np.exp(16) + np.exp(4), -9 * np.exp(16) + 5 * np.exp(4),
                   -2 * np.exp(16) + 2 * np.exp(4)],
                  [16 * np.exp(16), 16 * np.exp(16), 4 * np.exp(16)]]) * 0.25),
    9: ([[1, 2, 2, 2], [3, 1, 1, 2], [3, 2, 1, 2], [3, 3, 3, 1]],
        [[740.7038, 610.8500, 542.2743, 549.1753], [731.2510, 603.5524, 535.0884, 542.2743],
         [823.7630, 679.4257, 603.5524, 610.8500], [998.4355, 823.7630, 731.2510, 740.7038]]),
    10: ([[4, 2, 0], [1, 4, 1], [1, 1, 4]],
         [[147.8666224463699, 183.7651386463682, 71.79703239999647],
          [127.7810855231823, 183.7651386463682, 91.88256932318415],
          [127.7810855231824, 163.6796017231806, 111.9681062463718]]),
    11: ([[29.87942128909879, 0.7815750847907159, -2.289519314033932],
          [0.7815750847907159, 25.72656945571064, 8.680737820540137],
          [-2.289519314033932, 8.680737820540137, 34.39400925519054]],
         [[5.496313853692378E+15, -1.823188097200898E+16, -3.047577080858001E+16],
          [-1.823188097200899E+16, 6.060522870222108E+16, 1.012918429302482E+17],
          [-3.047577080858001E+16, 1.012918429302482E+17, 1.692944112408493E+17]]),
    12: ([[-131, 19, 18], [-390, 56, 54], [-387, 57, 52]],
         [[-1.509644158793135, 0.3678794391096522, 0.1353352811751005],
          [-5.632570799891469, 1.471517758499875, 0.4060058435250609],
          [-4.934938326088363, 1.103638317328798, 0.5413411267617766]]),
    14: ([[0, 1e-8, 0], [-(2e10 + 4e8 / 6.), -3, 2e10], [200. / 3., 0, -200. / 3.]],
         [[0.446849468283175, 1.54044157383952e-09, 0.462811453558774],
          [-5743067.77947947, -0.0152830038686819, -4526542.71278401],
          [0.447722977849494, 1.54270484519591e-09, 0.463480648837651]]),
}


@pytest.mark.parametrize("test", sorted(BURKARDT))
def test_burkardt(test):
    """Burkardt's tests 1-12 and 14 at scipy's tolerance (7 digits; test 9's exact values
    have 7), test 14 (badly scaled: entries from 1e-9 to 6e6) entry by entry to 1e-12."""
    A, desired = (np.array(v, dtype=float) for v in BURKARDT[test])
    actual = expm(A)
    np.testing.assert_allclose(actual, desired, rtol=1e-7)
    if test == 14:
        np.testing.assert_allclose(actual, desired, rtol=1e-12, atol=0)


def test_burkardt_13_forsythe():
    for n in (2, 3, 4, 10):
        k = max(1, int(np.ceil(16 / n)))
        desired = sum(_burkardt_13_power(n, p) / factorial(p) for p in range(n * k))
        np.testing.assert_allclose(expm(_burkardt_13_power(n, 1)), desired, rtol=1e-13)


def test_scipy_pascal_nilpotent():
    for scale in (1.0, 1e-3, 1e-6):
        for n in range(0, 80, 3):
            sc = scale ** np.arange(n, -1, -1)
            if np.any(sc < 1e-300):
                break
            A = np.diag(np.arange(1, n + 1), -1) * scale
            expected = binom(np.arange(n + 1)[:, None],
                             np.arange(n + 1)[None, :]) * sc[None, :] / sc[:, None]
            np.testing.assert_allclose(expm(A), expected, atol=1e-13 * abs(expected).max())


def test_scipy_exp_sinch_overflow():
    L = np.zeros((7, 7))
    L[:3, :3] = np.eye(3)
    L[0, 1:3] = L[1, 3:5] = L[2, 5:7] = -0.5
    E2 = expm(-L)
    for _ in range(11):
        E2 = E2 @ E2
    np.testing.assert_allclose(expm(-2**11 * L), E2, rtol=1e-7)


def test_complex_input_keeps_its_imaginary_part():
    """scipy's Euler identity: exp(i a) = cos(a) + i sin(a); and a rotation generator."""
    a = np.array([[1.0, 2.0], [-1.0, 3.0]])
    np.testing.assert_allclose(expm(1j * a), sla.cosm(a) + 1j * sla.sinm(a), rtol=1e-13)
    np.testing.assert_allclose(expm(np.array([[1j]])), [[np.exp(1j)]], rtol=1e-15)
    Ei = expm(np.array([[0.0, 1j * np.pi / 2], [1j * np.pi / 2, 0.0]]))
    np.testing.assert_allclose(Ei, [[0, 1j], [1j, 0]], atol=1e-15)
    assert expm(1j * a).dtype == np.complex128 and expm(a).dtype == np.float64


def test_expm_errors():
    with pytest.raises(ValueError, match="square"):
        expm(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="square"):
        expm(np.zeros(3))
    with pytest.raises(ValueError, match="NaN or Inf"):
        expm(np.array([[np.nan, 0.0], [0.0, 1.0]]))
    with pytest.raises(DesignError, match="not representable"):
        expm(np.array([[-1e200, 1e200], [0.0, -1.0]]))


def test_zoh_of_a_badly_scaled_model_is_scipy_s_block_exponential():
    """The ZOH of Burkardt's test 14 as a plant (dt = 1 ms) equals scipy's block expm."""
    A = np.array(BURKARDT[14][0])
    B = np.array([[0.0], [1.0], [0.0]])
    M = np.zeros((4, 4))
    M[:3, :3], M[:3, 3:] = A, B
    ref = sla.expm(M * 1e-3)
    Ad, Bd = zoh(A, B, 1e-3)
    np.testing.assert_allclose(Ad, ref[:3, :3], rtol=1e-14, atol=0)
    np.testing.assert_allclose(Bd, ref[:3, 3:], rtol=1e-14, atol=0)


# ============================================================ Frechet derivative, logarithm


def _block_frechet(M, dM):
    """scipy's identity: the upper-right block of ``expm([[M, dM], [0, M]])``."""
    n = M.shape[0]
    Z = np.block([[M, dM], [np.zeros((n, n)), M]])
    return sla.expm(Z)[:n, n:]


@pytest.mark.parametrize("target_norm", [0.01, 0.1, 0.5, 1.5, 3.0, 6.0, 40.0])
def test_discretize_derivatives_are_the_frechet_derivatives(target_norm):
    """scipy's ``test_small_norm_expm_frechet`` and ``test_expm_frechet`` for the blocks the fit
    differentiates: ``d/dp exp(M)`` with ``M = [[A dt, I dt], [0, 0]]`` in the direction
    ``[[dA_i dt, 0], [0, 0]]``, at 1-norms of ``A dt`` around each Pade degree's threshold,
    against the block identity and against central differences."""
    rng = np.random.default_rng(int(target_norm * 100))
    for structure in (companion(), free(3)):
        n = structure.order
        p = rng.normal(size=structure.n_params)
        A, B, _ = structure.matrices(p)
        dt = target_norm / np.abs(A).sum(axis=0).max()
        K = rng.normal(size=(n, 1))
        Ad, Bd, Kd, G, dAd, dBd, dKd = discretize_with_derivatives(A, B, K, dt, structure.dA,
                                                                   structure.dB)
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n], M[:n, n:] = A * dt, np.eye(n) * dt
        for i in range(structure.n_params):
            dM = np.zeros((2 * n, 2 * n))
            dM[:n, :n] = structure.dA[i] * dt
            ref = _block_frechet(M, dM)
            scale = np.abs(ref).max() + 1e-300
            np.testing.assert_allclose(dAd[i], ref[:n, :n], rtol=1e-10, atol=1e-12 * scale)
            np.testing.assert_allclose(dBd[i], ref[:n, n:] @ B + G @ structure.dB[i],
                                       rtol=1e-10, atol=1e-12 * max(scale, np.abs(dBd[i]).max()))
            h = 1e-6 * max(1.0, abs(p[i]))
            plus, minus = p.copy(), p.copy()
            plus[i] += h
            minus[i] -= h
            Ap, Bp, _ = structure.matrices(plus)
            Am, Bm, _ = structure.matrices(minus)
            (Adp, Bdp, _, _), (Adm, Bdm, _, _) = discretize(Ap, Bp, K, dt), discretize(Am, Bm, K, dt)
            np.testing.assert_allclose(dAd[i], (Adp - Adm) / (2 * h), rtol=1e-5,
                                       atol=1e-7 * np.abs(Ad).max())
            np.testing.assert_allclose(dBd[i], (Bdp - Bdm) / (2 * h), rtol=1e-5,
                                       atol=1e-7 * np.abs(Bd).max())


def test_frechet_fuzz_on_the_fit_blocks():
    """scipy's ``test_fuzz`` (uniform, normal, Cauchy and exponential entries, exponential
    1-norm) on the discretisation's block matrices of free models of order 1-6."""
    rng = np.random.default_rng(1726500908359153)
    rfuncs = (rng.uniform, rng.normal, rng.standard_cauchy, rng.exponential)
    for _ in range(60):
        rfunc = rfuncs[rng.choice(4)]
        n = int(rng.integers(1, 7))
        structure = free(n)
        A, B, _ = structure.matrices(rfunc(size=structure.n_params))
        dt = rng.exponential() / max(np.abs(A).sum(axis=0).max(), 1e-12)
        _, _, _, G, dAd, dBd, _ = discretize_with_derivatives(
            A, B, np.zeros((n, 1)), dt, structure.dA, structure.dB)
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n], M[:n, n:] = A * dt, np.eye(n) * dt
        for i in range(n):                     # the a_i: dA_i != 0
            dM = np.zeros((2 * n, 2 * n))
            dM[:n, :n] = structure.dA[i] * dt
            ref = _block_frechet(M, dM)
            np.testing.assert_allclose(dAd[i], ref[:n, :n], atol=1e-9 * max(1, np.abs(ref).max()))


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_d2c_round_trip_over_norm_scales(n):
    """scipy's ``test_round_trip_random_float`` as the identification uses the logarithm: the
    continuous model of a ZOH model, for ``||A dt||`` from 1e-4 to 1 (logarithms of matrices
    near and far from I), is the model."""
    rng = np.random.default_rng(1738098768840254 + n)
    for scale in np.logspace(-4, 0, 5):
        G = rng.normal(size=(n, n))
        A = -(G @ G.T + 0.5 * np.eye(n)) + (G - G.T)   # stable, complex poles for n >= 2
        B = rng.normal(size=(n, 1))
        dt = scale / np.abs(A).sum(axis=0).max()
        Ad, Bd = zoh(A, B, dt)
        A2, B2 = d2c(Ad, Bd, dt)
        assert A2.dtype == np.float64 and B2.dtype == np.float64
        np.testing.assert_allclose(A2, A, rtol=1e-6, atol=1e-8 * np.abs(A).max())
        np.testing.assert_allclose(B2, B, rtol=1e-6, atol=1e-8 * np.abs(B).max())


def test_d2c_complex_spectrum_gives_a_real_model():
    """scipy's ``test_complex_spectrum_real_logm``: [[1, 1, 2], [2, 1, 1], [1, 2, 1]] has complex
    eigenvalues and a real logarithm; a ZOH model with a lightly damped pair converts to a real
    continuous model."""
    X = np.array([[1.0, 1, 2], [2, 1, 1], [1, 2, 1]])
    assert np.abs(np.linalg.eigvals(X).imag).sum() > 1e-2
    Y = sla.logm(X)
    assert not np.iscomplexobj(Y)
    np.testing.assert_allclose(sla.expm(Y), X, rtol=1e-12)
    A = np.array([[0.0, 1.0], [-(600.0**2), -2 * 0.01 * 600.0]])
    B = np.array([[0.0], [600.0**2]])
    A2, B2 = d2c(*zoh(A, B, 1e-3), 1e-3)
    assert A2.dtype == np.float64
    np.testing.assert_allclose(A2, A, rtol=1e-8, atol=1e-8 * np.abs(A).max())
    np.testing.assert_allclose(B2, B, rtol=1e-8, atol=1e-8 * np.abs(B).max())


def test_d2c_al_mohy_higham_round_trip():
    """scipy's ``test_al_mohy_higham_2012_experiment_1_logm`` through ``d2c``: the triangular
    matrix's leading 3 x 3 block as ``Ad`` and its last column as ``Bd`` (``[[Ad, Bd], [0, 1]]``
    has eigenvalues 0.32, 0.30, 0.32 and 1 and off-diagonal entries 3e4); the ZOH of the
    continuous model returns them to scipy's 5e-5."""
    T = np.array([[3.2346e-1, 3e4, 3e4, 3e4], [0, 3.0089e-1, 3e4, 3e4],
                  [0, 0, 3.2210e-1, 3e4]])
    Ad, Bd = T[:, :3], T[:, 3:]
    A, B = d2c(Ad, Bd, 1.0)
    Ad2, Bd2 = zoh(A, B, 1.0)
    np.testing.assert_allclose(Ad2, Ad, rtol=5e-5, atol=1e-14)
    np.testing.assert_allclose(Bd2, Bd, rtol=5e-5, atol=1e-14)


def test_d2c_refuses_a_pole_without_a_real_logarithm():
    with pytest.raises(ValueError, match="negative real axis"):
        d2c(np.diag([0.9, -0.5]), np.ones((2, 1)), 0.01, repair=False)
    with pytest.raises(ValueError, match="z = 0"):
        d2c(np.diag([0.9, 0.0]), np.ones((2, 1)), 0.01)


# ============================================================================ zeros


def _series(*blocks):
    """``blocks[-1] ... blocks[0]`` in series (the first block is driven by u), SISO."""
    return series_blocks([tuple(np.asarray(M, dtype=float) for M in blk) for blk in blocks])


def _first_order(pole, gain):
    """``gain / (s - pole)`` as ``x' = pole x + gain u``, ``y = x``."""
    return [[pole]], [[gain]], [[1.0]], [[0.0]]


def _second_order(w, zeta, gain=None):
    """``gain / (s^2 + 2 zeta w s + w^2)`` in scaled form (states ``w x1``, ``x1'``); default
    gain ``w^2`` (unit DC gain)."""
    gain = w * w if gain is None else gain
    return ([[0.0, w], [-w, -2 * zeta * w]], [[0.0], [gain / w]], [[1.0, 0.0]], [[0.0]])


def _tf_block(num, den):
    """A SISO block from its transfer function (scipy's controllable canonical form)."""
    return scipy.signal.tf2ss(num, den)


def _relative_error(z, truth):
    z, truth = np.sort_complex(np.asarray(z, complex)), np.sort_complex(np.asarray(truth, complex))
    assert z.size == truth.size, (z, truth)
    worst = 0.0
    left = list(z)
    for t in truth:
        k = int(np.argmin(np.abs(np.array(left) - t)))
        worst = max(worst, abs(left.pop(k) - t) / max(abs(t), 1.0))
    return worst


def _lag_realizations():
    """1e16 / (s + 100)^8: eight first-order sections 100 / (s + 100) (balanced), the same in
    random orthogonal coordinates, sections with the gain all on the last one, and the
    controllable canonical (companion) form, coefficients up to 1e16."""
    sections = _series(*[_first_order(-100.0, 100.0)] * 8)
    Q, _ = np.linalg.qr(np.random.default_rng(8).normal(size=(8, 8)))
    A, B, C, D = sections
    uneven = _series(*[_first_order(-100.0, 1.0)] * 7, _first_order(-100.0, 1e16))
    return {"sections": sections, "rotated": (Q.T @ A @ Q, Q.T @ B, C @ Q, D),
            "uneven gains": uneven,
            "companion": scipy.signal.tf2ss([1e16], np.poly([-100.0] * 8))}


@pytest.mark.parametrize("form", ["sections", "rotated", "uneven gains", "companion"])
def test_eighth_order_lag_has_no_finite_zero_and_its_asymptote(form):
    """No finite zero, and small_gain's asymptote at infinity is 1e16 s^-8 (the deflation with
    a fixed 1e-10 tolerance found four zeros in the companion form, and small_gain then
    reported s^-4 with gain -4.4e7)."""
    sys = _lag_realizations()[form]
    assert transmission_zeros(*sys).size == 0
    k, c = small_gain.asymptote(*sys, at="infinity")
    assert k == -8
    assert c == pytest.approx(1e16, rel=1e-6)
    k0, c0 = small_gain.asymptote(*sys, at="zero")
    assert k0 == 0 and c0 == pytest.approx(1.0, rel=1e-9)


@pytest.mark.parametrize("order", [6, 7, 8, 9, 10])
@pytest.mark.parametrize("cutoff", [1.0, 10.0, 2 * np.pi * 50, 2e3, 1e4])
def test_analog_butterworth_has_no_finite_zeros(order, cutoff):
    """scipy.signal.butter(N, wc, analog=True) as a cascade of second-order sections (and a
    first-order one for odd N), and in scipy's zpk2ss (companion) form: no finite zero,
    relative degree N, gain wc^N. The fixed-tolerance deflation found 3 to 8 zeros in the
    companion forms of wc >= 2 pi 50."""
    z, p, k = scipy.signal.butter(order, cutoff, analog=True, output="zpk")
    assert z.size == 0
    blocks = []
    upper = p[p.imag > 0]
    for pole in upper:
        w = abs(pole)
        blocks.append(_second_order(w, -pole.real / w))
    for pole in p[np.abs(p.imag) <= 1e-12 * cutoff]:
        blocks.append(_first_order(pole.real, -pole.real))
    sections = _series(*blocks)
    assert sections[0].shape == (order, order)
    for sys in (sections, scipy.signal.zpk2ss(z, p, k)):
        sys = tuple(np.atleast_2d(M) for M in sys)
        assert transmission_zeros(*sys).size == 0
        kinf, c = small_gain.asymptote(*sys, at="infinity")
        assert kinf == -order
        assert c == pytest.approx(k, rel=1e-6)


def _actuator_chain(delay=0.003, pade_order=4, w_res=600.0, zeta_res=0.01):
    """Lead screw 40 / (s (0.02 s + 1)) x Pade delay x drive pole 150 / (s + 150) x resonance
    w^2 / (s^2 + 2 zeta w s + w^2), each block in its own state-space form in series."""
    num, den = control.pade(delay, pade_order)
    blocks = [_tf_block([40.0], [0.02, 1.0, 0.0]), _tf_block(num, den),
              _first_order(-150.0, 150.0), _second_order(w_res, zeta_res)]
    return _series(*blocks), np.roots(num), num[0] / den[0]


def test_actuator_chain_zeros_are_the_pade_zeros():
    """The chain's only finite zeros are the Pade(4) numerator's roots (to 1e-8 relative), and
    its asymptote at infinity is the blocks' leading coefficients' product times s^-5."""
    sys, pade_zeros, pade_lead = _actuator_chain()
    z = transmission_zeros(*sys)
    assert _relative_error(z, pade_zeros) < 1e-8
    k, c = small_gain.asymptote(*sys, at="infinity")
    assert k == -5                                   # 4 zeros, 9 poles
    assert c == pytest.approx(40.0 / 0.02 * pade_lead * 150.0 * 600.0**2, rel=1e-6)


@pytest.mark.parametrize("pade_order", [1, 2, 3, 5, 6, 8])
def test_actuator_chain_other_pade_orders(pade_order):
    sys, pade_zeros, _ = _actuator_chain(pade_order=pade_order)
    assert _relative_error(transmission_zeros(*sys), pade_zeros) < 1e-8


def _python_control_zeros(A, B, C, D, bound):
    """python-control's zeros (scipy's QZ without slycot), those below ``bound``: its
    infinite eigenvalues are inf or scattered far out."""
    z = np.asarray(control.ss(A, B, C, D).zeros(), complex)
    return z[np.isfinite(z) & (np.abs(z) < bound)]


def test_random_siso_and_2x2_match_python_control(rng):
    """Well-conditioned random systems (entries of order one, relative degree 0 or 1, every
    true zero within 1e3): our zeros are python-control's finite ones to 1e-9 relative."""
    checked = 0
    for trial in range(120):
        m = 1 if trial % 2 else 2
        n = int(rng.integers(1, 7))
        A = rng.normal(size=(n, n)) - 2 * np.eye(n)
        B = rng.normal(size=(n, m))
        C = rng.normal(size=(m, n))
        D = rng.normal(size=(m, m)) if trial % 3 else np.zeros((m, m))
        ours = transmission_zeros(A, B, C, D)
        if ours.size and np.abs(ours).max() > 1e3:
            continue                       # a zero near infinity: ill-conditioned, skipped
        theirs = _python_control_zeros(A, B, C, D, 1e6)
        assert _relative_error(ours, theirs) < 1e-9
        checked += 1
    assert checked > 80


def _known_zeros_system(rng, n, rel_degree):
    """A random SISO system of order n with known zeros: a series of sections
    ``(s^2 + a s + b) / (s^2 + c s + d)`` and ``(s - z) / (s - p)`` (zeros and poles of
    magnitude 1 to 30 in both half-planes), then ``rel_degree`` lags ``1 / (s - p)``, in
    random orthogonal coordinates; the gain is 1 to 1e3."""
    blocks, zeros = [], []
    left = n - rel_degree
    while left >= 2 and rng.uniform() < 0.5:
        zr, pr = rng.uniform(1, 30, size=2) * np.exp(1j * rng.uniform(0.05, np.pi - 0.05, 2))
        zeros += [zr, np.conj(zr)]
        a, b = -2 * zr.real, abs(zr) ** 2
        c, d = -2 * pr.real, abs(pr) ** 2
        blocks.append(([[0.0, 1.0], [-d, -c]], [[0.0], [1.0]], [[b - d, a - c]], [[1.0]]))
        left -= 2
    for _ in range(left):
        z, p = rng.uniform(1, 30, size=2) * rng.choice([-1, 1], size=2)
        zeros.append(z)
        blocks.append(([[p]], [[1.0]], [[p - z]], [[1.0]]))
    for _ in range(rel_degree):
        p = -rng.uniform(1, 30)
        blocks.append(([[p]], [[-p]], [[1.0]], [[0.0]]))
    A, B, C, D = _series(*blocks)
    gain = rng.uniform(1, 1e3)
    B, D = B * gain, D * gain
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (Q.T @ A @ Q, Q.T @ B, C @ Q, D), np.array(zeros, complex)


@pytest.mark.parametrize("rel_degree", [0, 1, 2, 3, 4, 6])
def test_badly_scaled_states_give_the_same_zeros(rel_degree):
    """x = diag(10^0 .. 10^(n-1)) z (condition up to 1e8): the same number of zeros, equal to
    the unscaled system's and to the known ones."""
    rng = np.random.default_rng(31 + rel_degree)
    for _ in range(40):
        n = int(rng.integers(max(rel_degree, 1), 10))
        (A, B, C, D), zeros = _known_zeros_system(rng, n, rel_degree)
        z = transmission_zeros(A, B, C, D)
        S = np.diag(10.0 ** np.arange(n))
        zs = transmission_zeros(np.linalg.solve(S, A @ S), np.linalg.solve(S, B), C @ S, D)
        assert z.size == zs.size == zeros.size == n - rel_degree
        assert _relative_error(z, zeros) < 1e-8
        assert _relative_error(zs, zeros) < 1e-8


def test_scaled_actuator_chain_keeps_the_pade_zeros():
    """The actuator chain with its states scaled by 10^0 .. 10^8: the same Pade zeros."""
    (A, B, C, D), pade_zeros, _ = _actuator_chain()
    S = np.diag(10.0 ** np.arange(A.shape[0]))
    z = transmission_zeros(np.linalg.solve(S, A @ S), np.linalg.solve(S, B), C @ S, D)
    assert _relative_error(z, pade_zeros) < 1e-8


def test_zeros_of_degenerate_and_empty_systems():
    # identically zero transfer: the mode neither reachable nor observable is the only zero
    A = np.diag([-1.0, -2.0, -5.0])
    z = transmission_zeros(A, np.eye(3, 1), np.eye(3)[1:2], np.zeros((1, 1)))
    np.testing.assert_allclose(z, [-5.0])
    assert transmission_zeros(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                              np.ones((1, 1))).size == 0
    with pytest.raises(DesignError, match="square"):
        transmission_zeros(np.eye(2), np.ones((2, 2)), np.ones((1, 2)), np.zeros((1, 2)))


def test_plain_qz_of_the_pencil_cannot_classify_infinite_eigenvalues():
    """Why the pencil is compressed first: for the 8th-order lag in rotated coordinates, scipy's
    QZ of the Rosenbrock pencil returns finite eigenvalues 10 to 1000 times ||A|| (about
    ||A|| eps^(-1/9)) for most of the nine infinite ones (python-control's zeros without
    slycot keep them), where zeros of a plant with poles at 100 rad/s could well lie."""
    A, B, C, D = _lag_realizations()["rotated"]
    spurious = _python_control_zeros(A, B, C, D, np.inf)
    norm = np.linalg.norm(A, 2)
    assert spurious.size >= 4
    assert np.all((np.abs(spurious) > 10 * norm) & (np.abs(spurious) < 1000 * norm))
    assert transmission_zeros(A, B, C, D).size == 0


# ============================================================================ one CARE solver


def test_search_candidates_use_the_checked_riccati_solutions():
    """The target search's candidate controller has the gains of the checked design
    (:func:`design_uie_lqg`) at the same knobs, to rounding: one Riccati solver."""
    from atbmw_tool.synthesis import design_uie_lqg
    from atbmw_tool.tuning.target_search import _fast_controller, uie_config
    from atbmw_tool.models import StateSpaceModel

    model = StateSpaceModel(A=[[0, 1], [0.0006, -14.75]], B=[[0.099], [11.36]], C=[[1, 0]])
    knobs = {"frequency": 12.0, "output_weight": 300.0, "integral_ratio": 0.25,
             "noise_ratio": 300.0, "qd_ratio": 10.0, "tau_ratio": 0.15}
    fast = _fast_controller(SimpleNamespace(model=model, cache={}), knobs, lqg=False)
    full = design_uie_lqg(model, uie_config(knobs))
    for name in ("K_x", "K_w", "K_r", "L", "K_d"):
        np.testing.assert_allclose(getattr(fast.gains, name), getattr(full.gains, name),
                                   rtol=1e-9, err_msg=name)
