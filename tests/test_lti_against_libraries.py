"""Linear-systems numerics against scipy, python-control and plain numpy on random systems.

The systems are drawn by hypothesis from their eigenvalues (real ones and complex pairs,
stable or unstable, with ``|Re| >= 0.1`` so no pole is near the imaginary axis) in a random
orthogonal basis, so ``A`` is a normal matrix: its eigenvalues have condition number 1 and
``||(jw I - A)^-1|| <= 10``. Orders 1-6, SISO and 2x2. Each such system is also compared
with its badly scaled twin ``(T^-1 A T, T^-1 B, C T, D)``, ``T = diag(10^0, ..., 10^(n-1))``
(capped at ``10^9``), which has the same transfer matrix, poles and zeros.

ATBMW_FUZZ_EXAMPLES sets the number of examples per test for a long campaign; the default
keeps the file at a few seconds. ``derandomize=True`` and no database make CI reproducible.
"""

import os

import control
import numpy as np
import scipy.signal
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from atbmw_tool.lti.zeros import transmission_zeros
from atbmw_tool.models import StateSpaceModel
from atbmw_tool.lti.freqresp import frequency_response
from atbmw_tool.lti.discretize import zoh

EXAMPLES = int(os.environ.get("ATBMW_FUZZ_EXAMPLES", "40"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
EPS = np.finfo(float).eps
W = np.logspace(-2, 2, 25)  # rad/s


# ------------------------------------------------------------------------------ the systems

@st.composite
def eigenvalues(draw, n: int) -> list[complex]:
    """``n`` eigenvalues closed under conjugation, ``0.1 <= |Re| <= 5``, ``|Im| <= 8``."""
    out: list[complex] = []
    while len(out) < n:
        re = draw(st.floats(0.1, 5.0)) * draw(st.sampled_from([-1.0, 1.0]))
        if n - len(out) >= 2 and draw(st.booleans()):
            im = draw(st.floats(0.05, 8.0))
            out += [complex(re, im), complex(re, -im)]
        else:
            out.append(complex(re, 0.0))
    return out


def _block_diagonal(lams) -> np.ndarray:
    n = len(lams)
    A = np.zeros((n, n))
    k = 0
    while k < n:
        lam = lams[k]
        if lam.imag == 0.0:
            A[k, k] = lam.real
            k += 1
        else:  # a normal 2x2 block with eigenvalues re +- j im
            A[k:k + 2, k:k + 2] = [[lam.real, lam.imag], [-lam.imag, lam.real]]
            k += 2
    return A


@st.composite
def systems(draw, *, square_d: bool = False, stable: bool | None = None):
    """``(A, B, C, D, lams)``: a normal ``A`` in a random orthogonal basis, random B, C, D."""
    n = draw(st.integers(1, 6))
    m = draw(st.sampled_from([1, 2]))
    lams = draw(eigenvalues(n))
    if stable is not None:
        lams = [complex(-abs(z.real) if stable else abs(z.real), z.imag) for z in lams]
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    Q, R = np.linalg.qr(rng.standard_normal((n, n)))
    Q = Q * np.sign(np.diag(R))
    A = Q @ _block_diagonal(lams) @ Q.T
    B = rng.uniform(-1, 1, (n, m))
    C = rng.uniform(-1, 1, (m, n))
    if square_d:  # well away from singular: sigma_min(D) >= 0.5
        U, _, Vt = np.linalg.svd(rng.standard_normal((m, m)))
        D = U @ np.diag(rng.uniform(0.5, 2.0, m)) @ Vt
    else:
        D = rng.uniform(-1, 1, (m, m)) * draw(st.sampled_from([0.0, 1.0]))
    return A, B, C, D, np.array(lams)


def scaling(n: int) -> np.ndarray:
    """The diagonal of ``T = diag(10^0, ..., 10^(n-1))``, capped at ``10^9``."""
    return 10.0 ** np.minimum(np.arange(n), 9)


def scaled(A, B, C, t):
    """``(T^-1 A T, T^-1 B, C T)`` for ``T = diag(t)``: the same transfer matrix."""
    return A * t[None, :] / t[:, None], B / t[:, None], C * t[None, :]


def numpy_response(A, B, C, D, s) -> np.ndarray:
    n = A.shape[0]
    return np.array([C @ np.linalg.solve(z * np.eye(n) - A, B) + D for z in s])


def response_bound(A, B, C, D, s) -> np.ndarray:
    """``||C|| ||(sI - A)^-1|| ||B|| + ||D||`` per point: the scale of an error in ``G(s)``."""
    n = A.shape[0]
    res = np.array([1.0 / np.linalg.svd(z * np.eye(n) - A, compute_uv=False)[-1] for z in s])
    return np.linalg.norm(C, 2) * np.linalg.norm(B, 2) * res + np.linalg.norm(D, 2)


def assert_response_close(got, ref, bound, rtol, what):
    """``|got - ref| <= rtol * bound`` per point and entry (``bound`` bounds ``|G|``)."""
    err = np.abs(got - ref).max(axis=(1, 2))
    worst = int(np.argmax(err / bound))
    assert np.all(err <= rtol * bound), (
        f"{what}: error {err[worst]:.3e} at point {worst} > {rtol:.0e} x {bound[worst]:.3e}")


def assert_same_set(got, ref, rtol, what):
    """Greedy matching of two sets of complex numbers, ``|a - b| <= rtol * max(1, |b|)``."""
    got, ref = list(np.asarray(got, complex)), list(np.asarray(ref, complex))
    assert len(got) == len(ref), f"{what}: {len(got)} values vs {len(ref)}: {got} vs {ref}"
    for b in sorted(ref, key=abs):
        k = int(np.argmin([abs(a - b) for a in got]))
        assert abs(got[k] - b) <= rtol * max(1.0, abs(b)), f"{what}: {b} unmatched in {got}"
        got.pop(k)


# ------------------------------------------------------------------- frequency response

# Well-conditioned: the resolvent norm is at most 10 and ||A|| <= ~10, so a backward-stable
# solve errs by about n eps ||A|| ||(sI - A)^-1|| <= ~1e-13 relative to the bound on |G|
# (observed: 5e-15 over 1500 draws); 1e-12. The badly scaled twin is reduced to Hessenberg
# form by orthogonal transformations whose backward error is norm-wise, eps ||T^-1 A T||,
# i.e. up to cond(T) = 1e5 times larger relative to the original system's entries: a priori
# eps cond(T) ||A|| ||(sI - A)^-1|| ~ 2e-9 (observed: 3e-13); 1e-8.
RTOL_RESPONSE = 1e-12
RTOL_RESPONSE_SCALED = 1e-8


@FUZZ
@given(systems())
def test_continuous_response_matches_numpy_and_python_control(system):
    A, B, C, D, _ = system
    s = 1j * W
    got = frequency_response(A, B, C, D, s)
    assert got.shape == (W.size, C.shape[0], B.shape[1])
    bound = response_bound(A, B, C, D, s)
    assert_response_close(got, numpy_response(A, B, C, D, s), bound, RTOL_RESPONSE, "numpy")
    sys = control.ss(A, B, C, D)
    ref = np.moveaxis(np.asarray(sys(s, squeeze=False)), -1, 0)
    assert_response_close(got, ref, bound, RTOL_RESPONSE, "control StateSpace(s)")
    fr = sys.frequency_response(W, squeeze=False)
    ref = np.moveaxis(np.asarray(fr.complex), -1, 0)
    assert_response_close(got, ref, bound, RTOL_RESPONSE, "control frequency_response")
    np.testing.assert_array_equal(StateSpaceModel(A=A, B=B, C=C, D=D).frequency_response(W), got)
    As, Bs, Cs = scaled(A, B, C, scaling(A.shape[0]))
    assert_response_close(frequency_response(As, Bs, Cs, D, s), got, bound,
                          RTOL_RESPONSE_SCALED, "badly scaled twin")


@FUZZ
@given(systems(), st.floats(0.01, 0.5))
def test_discrete_response_matches_numpy_and_python_control(system, dt):
    A, B, C, D, _ = system
    Ad, Bd = zoh(A, B, dt)
    w = W[W * dt < np.pi]  # up to the Nyquist frequency
    z = np.exp(1j * w * dt)
    got = frequency_response(Ad, Bd, C, D, z)
    # The discrete poles are exp(lam dt), 1 - exp(-0.1 dt) >= 1e-3 from the unit circle, and
    # Ad is normal too: the resolvent is at most ~1e3, hence the error scale response_bound.
    bound = response_bound(Ad, Bd, C, D, z)
    assert_response_close(got, numpy_response(Ad, Bd, C, D, z), bound, RTOL_RESPONSE, "numpy")
    sys = control.ss(Ad, Bd, C, D, dt)
    fr = sys.frequency_response(w, squeeze=False)
    ref = np.moveaxis(np.asarray(fr.complex), -1, 0)
    assert_response_close(got, ref, bound, RTOL_RESPONSE, "control frequency_response")
    model = StateSpaceModel(A=Ad, B=Bd, C=C, D=D, dt=dt)
    np.testing.assert_array_equal(model.frequency_response(w), got)


# -------------------------------------------------------------------------------- ZOH

# Both are an expm of the same block matrix [[A, B], [0, 0]] dt (scaling and squaring,
# Pade 13): they agree to a few eps of ||exp(M dt)|| (observed: bit for bit); 1e-12. The
# scaled twin's expm works on entries spanning cond(T) = 1e5; mapped back by T its error is
# up to eps cond(T) ||exp(M dt)|| times the squarings' growth, a priori ~1e-10 (observed:
# 2e-13); 1e-8 relative to ||[Ad, Bd]||.
RTOL_ZOH = 1e-12
RTOL_ZOH_SCALED = 1e-8


@FUZZ
@given(systems(), st.floats(0.01, 1.0))
def test_zoh_matches_scipy_cont2discrete(system, dt):
    A, B, C, D, _ = system
    Ad, Bd = zoh(A, B, dt)
    Ar, Br, Cr, Dr, dtr = scipy.signal.cont2discrete((A, B, C, D), dt, method="zoh")
    scale = np.linalg.norm(np.block([[Ar, Br]]), 2)
    np.testing.assert_allclose(Ad, Ar, rtol=0, atol=RTOL_ZOH * scale)
    np.testing.assert_allclose(Bd, Br, rtol=0, atol=RTOL_ZOH * scale)
    assert np.array_equal(Cr, C) and np.array_equal(Dr, D) and dtr == dt
    t = scaling(A.shape[0])
    As, Bs, _ = scaled(A, B, C, t)
    Ads, Bds = zoh(As, Bs, dt)
    np.testing.assert_allclose(Ads * t[:, None] / t[None, :], Ar, rtol=0,
                               atol=RTOL_ZOH_SCALED * scale)
    np.testing.assert_allclose(Bds * t[:, None], Br, rtol=0, atol=RTOL_ZOH_SCALED * scale)


# ------------------------------------------------------------------------------ poles

# A is normal: each eigenvalue moves by at most ||dA|| ~ n eps ||A|| ~ 1e-14 under rounding.
RTOL_POLES = 1e-12


@FUZZ
@given(systems())
def test_poles_match_python_control_and_the_drawn_eigenvalues(system):
    A, B, C, D, lams = system
    got = StateSpaceModel(A=A, B=B, C=C, D=D).poles
    assert np.all(np.diff(got.real) >= 0)
    assert_same_set(got, control.ss(A, B, C, D).poles(), RTOL_POLES, "control poles")
    assert_same_set(got, lams, RTOL_POLES, "drawn eigenvalues")
    As, Bs, Cs = scaled(A, B, C, scaling(A.shape[0]))
    # eig balances (LAPACK gebal), which undoes the diagonal similarity up to powers of two,
    # leaving the elementwise rounding of T^-1 A T (observed: 3e-15); 1e-10.
    assert_same_set(StateSpaceModel(A=As, B=Bs, C=Cs, D=D).poles, lams, 1e-10, "scaled twin")


# ------------------------------------------------------------------------------ zeros

def zero_condition(A, B, C, D) -> float:
    """The largest eigenvalue condition number of ``A - B D^-1 C`` (D invertible)."""
    Az = A - B @ np.linalg.solve(D, C)
    _, V = np.linalg.eig(Az)
    return float(np.linalg.cond(V))  # bounds every eigenvalue's condition number


@FUZZ
@given(systems(square_d=True))
def test_transmission_zeros_match_python_control(system):
    A, B, C, D, _ = system
    # D invertible: the zeros are exactly the eigenvalues of A - B D^-1 C (all n finite),
    # a third reference. Only well-conditioned zeros are compared: an eigenvalue with
    # condition number kappa moves by about kappa * eps * ||pencil|| under rounding, so the
    # tolerance is 1e3 * kappa * eps * 10 (relative to max(1, |z|), ||pencil|| ~ 10), with
    # kappa = cond(eigenvectors) <= 1e4 (observed: below 15 kappa eps over 1500 draws).
    kappa = zero_condition(A, B, C, D)
    assume(kappa <= 1e4)
    rtol = max(1e3 * kappa * EPS * 10, 1e-11)
    got = transmission_zeros(A, B, C, D)
    ref = np.linalg.eigvals(A - B @ np.linalg.solve(D, C))
    assert_same_set(got, ref, rtol, "eig(A - B D^-1 C)")
    ctl = control.ss(A, B, C, D).zeros()
    # python-control without slycot keeps every QZ eigenvalue that is not exactly inf, so a
    # rounding-level nonzero beta can leave a spurious huge "zero": those beyond 1e8 are
    # dropped (the genuine ones are below ~1e3 here).
    assert_same_set(got, ctl[np.abs(ctl) < 1e8], rtol, "control zeros")


@FUZZ
@given(systems(square_d=True))
def test_transmission_zeros_invariant_under_similarity(system):
    A, B, C, D, _ = system
    kappa = zero_condition(A, B, C, D)
    assume(kappa <= 1e4)
    n = A.shape[0]
    got = transmission_zeros(A, B, C, D)
    # A random well-conditioned (non-orthogonal) similarity, cond(V) <= ~10 ...
    rng = np.random.default_rng(n)
    V = np.eye(n) + 0.3 * rng.uniform(-1, 1, (n, n)) / np.sqrt(n)
    Vi = np.linalg.inv(V)
    cond_v = np.linalg.cond(V)
    assert_same_set(transmission_zeros(Vi @ A @ V, Vi @ B, C @ V, D), got,
                    max(1e3 * kappa * cond_v**2 * EPS * 10, 1e-11), "similarity")
    # ... and the badly scaled twin: balancing (powers of two) undoes most of T, so only
    # the rounding of T^-1 A T itself (elementwise eps) remains, times kappa.
    As, Bs, Cs = scaled(A, B, C, scaling(n))
    assert_same_set(transmission_zeros(As, Bs, Cs, D), got,
                    max(1e4 * kappa * EPS * 10, 1e-10), "badly scaled twin")


@FUZZ
@given(systems(stable=True))
def test_strictly_proper_siso_zeros_match_python_control(system):
    A, B, C, _, _ = system
    B, C = B[:, :1], C[:1]
    D = np.zeros((1, 1))
    n = A.shape[0]
    # Relative degree 1 (CB well away from 0): n - 1 finite zeros, the eigenvalues of
    # (I - B C / (C B)) A restricted to ker C (the zero dynamics), a third reference. The
    # (n+1)-pencil's two infinite eigenvalues form a Jordan block of order 2, which a plain
    # QZ (python-control without slycot) may return as huge finite values: those beyond 1e6
    # (genuine zeros here are below ~1e3) are dropped from its output. Tolerance as above,
    # kappa <= 1e3, divided by |CB| (the zero dynamics' matrix carries 1 / CB).
    cb = float((C @ B)[0, 0])
    assume(abs(cb) >= 0.2)
    P = np.eye(n) - B @ C / cb
    N = np.linalg.svd(C)[2][1:].T  # orthonormal basis of ker C
    Az = N.T @ P @ A @ N
    if n > 1:
        _, V = np.linalg.eig(Az)
        kappa = float(np.linalg.cond(V))
    else:
        kappa = 1.0
    assume(kappa <= 1e3)
    rtol = max(1e4 * kappa * EPS * 10 / abs(cb), 1e-10)
    got = transmission_zeros(A, B, C, D)
    ref = np.linalg.eigvals(Az) if n > 1 else np.array([], complex)
    assert_same_set(got, ref, rtol, "eig on ker C")
    ctl = control.ss(A, B, C, D).zeros()
    assert_same_set(got, ctl[np.abs(ctl) < 1e6], rtol, "control zeros")
