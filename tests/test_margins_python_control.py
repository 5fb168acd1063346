"""python-control's own margin tests, run against this package's margins; degenerate loops.

Source: ``control/tests/margin_test.py`` of python-control
(https://github.com/python-control/python-control, BSD-3-Clause; the file at commit
e60e5ebc593bea2f8c1104ac51399452d33a759d, whose cases are those of the installed 0.10.2):
the ``tsys`` systems of ``test_stability_margins`` and ``test_margin_sys``, the systems of
``test_phase_crossover_frequencies``, ``test_mag_phase_omega``, the "tricky systems" of
``test_zmore_margin`` and ``test_zmore_stability_margins`` (and the fixture's systems that
python-control does not test yet), the ZOH loops of ``test_stability_margins_discrete``,
and the stability margin of ``test_siso_disk_margin``; each is checked against the
published reference values and against python-control computed here. Then the degenerate
loops: ``1/s^2`` (phase -180 deg at every frequency), the ZOH of a double integrator (its
zero at ``z = -1``), integrators (``s = 0``, ``z = 1``) and pole-zero pairs that nearly
cancel.

Mapping of python-control's figures to this package's (:class:`MarginsResult`):

* python-control takes the open loop ``L``; here ``loop_margins(L)`` (``plant=None``: unity
  negative feedback around ``L``, python-control's convention) and, at the plant input with
  a controller, ``at.margins(unity gain, plant=L)``: the loop ``L = C P`` with ``C = 1``.
* ``gm`` is a ratio in both (``gain_margin``; ``gain_margin_db = 20 log10 gm``); a ratio
  above 1 is an upward margin, below 1 a downward one (``check``'s two-sided gate).
* ``pm``: python-control's ``remainder(arg L, 360) - 180`` in [-180, 180), here
  ``180 + arg L`` in (-180, 180]: the same away from +-180.
* ``wpc`` (``wcg`` of ``margin``) is ``phase_crossover_frequency``, ``wgc`` (``wcp``)
  ``gain_crossover_frequency``.
* ``sm = min |1 + L|`` is ``1/Ms`` for a stable closed loop (``Ms`` is ``inf`` by convention
  for an unstable one, so ``sm`` is not compared there); python-control reports ``sm`` at
  interior local minima only, so where it has none (``sm = inf``) ``1/Ms`` is the infimum of
  ``|1 + L|`` at ``w -> 0`` or ``w -> inf``.
* ``returnall``: python-control keeps real-axis points where ``L = 0`` (``GM = inf``, e.g.
  ``w = 0`` of ``s/(s + 1)``); they are no crossing with a finite gain margin and are not
  listed here, so the finite ones are compared. ``phase_crossover_frequencies`` lists the
  positive real axis too (a DC gain): only its negative gains, as ``GM = -1/gain``, are
  phase crossovers.
* Discrete cases: python-control's ``TransferFunction(...).sample(dt)`` is the ZOH plant;
  here ``sampled_margins`` of a unity gain with that ``dt`` (the sampled loop uses the
  controller's ``dt``) on the continuous plant. A discrete ``L(z)`` given by its
  coefficients is the ``DiscreteLoop`` controller below (its sampled ``y -> u`` is
  ``-L(z)``) on a unit plant. python-control looks for phase crossovers below the Nyquist
  frequency only (its polynomial roots are kept for ``0 <= arg z < pi``, its frequency
  grid stops short of ``pi/dt``); this package also tests ``z = -1``, where ``L`` is real,
  so the gain margin is compared over the crossings below ``pi/dt``.

Not ported: the frequency-data tests (``*_omega``, ``*_3input``, ``test_frd*``: this package
computes on the exact response; their reference values are the ``tsys`` values checked
here), disk margins and MIMO loops (not computed by this package).
"""

import warnings

import control as ct
import numpy as np
import pytest
from numpy import inf, nan
from numpy.testing import assert_allclose

import atbmw_tool as at
from atbmw_tool.analysis.margins import loop_margins
from atbmw_tool.synthesis.pid import PidController
from atbmw_tool.analysis.sampled import sampled_margins
from atbmw_tool.models import StateSpaceModel
from atbmw_tool.lti.systems import LTISystem

s = ct.TransferFunction.s


def ss_model(sys) -> StateSpaceModel:
    A, B, C, D = ct.ssdata(ct.ss(sys))
    return StateSpaceModel(A=A, B=B, C=C, D=D)


def unity(dt: float = 1e-3) -> PidController:
    """``C = 1``: the loop at the plant input is the plant itself."""
    return PidController(K_P=1.0, K_I=0.0, K_D=0.0, N=0.0, form="pd", dt=dt)


class DiscreteLoop:
    """A controller whose sampled ``y -> u`` channel is ``-L(z)``: on the unit plant the
    sampled loop at the plant input is ``L(z)`` (``L = -G_uy P``)."""

    def __init__(self, num, den, dt):
        self.dt = float(dt)
        self._A, self._B, self._C, self._D = ct.ssdata(ct.ss(ct.tf(num, den, dt)))

    def as_lti(self, dt=None):
        assert dt == self.dt
        n = self._A.shape[0]
        return LTISystem(self._A, np.hstack([np.zeros((n, 1)), self._B]), -self._C,
                         np.hstack([np.zeros((1, 1)), -self._D]), self.dt, ("r", "y"), ("u",),
                         tuple(f"x_{i + 1}" for i in range(n)))


#: ``P = 1`` (its one state is neither reachable nor seen; its ZOH is 1 at any dt).
UNIT_PLANT = StateSpaceModel(A=[[-1.0]], B=[[0.0]], C=[[0.0]], D=[[1.0]])


def pc_margins(sys, **kw):
    """python-control's ``stability_margins``, without its warnings (falling back to 'frd';
    comparing the nan of ``L`` on a pole with 0)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        return ct.stability_margins(sys, **kw)


def as_python_control(m) -> np.ndarray:
    """``(gm, pm, sm, wpc, wgc, wms)`` of a MarginsResult (``sm = 1/Ms``, nan if unstable);
    for a sampled loop, the gain margin over the crossings below the Nyquist frequency."""
    sm = 1.0 / m.Ms if m.stable else nan
    gm, wpc = m.gain_margin, m.phase_crossover_frequency
    if m.domain == "sampled":
        below = m.phase_crossover_frequencies < np.pi / m.dt * (1 - 1e-9)
        g, w = m.gain_margins[below], m.phase_crossover_frequencies[below]
        i = int(np.argmin(np.abs(np.log(g)))) if g.size else 0
        gm, wpc = (float(g[i]), float(w[i])) if g.size else (inf, nan)
    return np.array([gm, m.phase_margin, sm, wpc, m.gain_crossover_frequency,
                     m.Ms_frequency if m.stable else nan])


def assert_headline(m, ref, atol, sys=None):
    """The six figures against python-control's, with the ``sm`` mapping above."""
    ours = as_python_control(m)
    ref = np.asarray(ref, dtype=float)
    assert_allclose(ours[[0, 1, 3, 4]], ref[[0, 1, 3, 4]], atol=atol)
    if not m.stable:
        assert m.Ms == inf
    elif np.isfinite(ref[2]):
        assert_allclose(ours[[2, 5]], ref[[2, 5]], atol=atol)
    else:  # no interior minimum of |1 + L|: the infimum is at w -> 0 or w -> inf
        lp = ss_model(sys)
        L0 = abs(1 + complex(ct.ss(sys)(0))) if np.all(np.abs(lp.poles) > 1e-12) else inf
        assert 1.0 / m.Ms == pytest.approx(min(L0, abs(1 + float(lp.D[0, 0]))), rel=1e-6)


def assert_all_crossings(m, allref, atol, rtol=0.0):
    """Every crossing (``returnall``), the finite gain margins only (mapping above)."""
    GM, PM, SM, wpc, wgc, wms = (np.atleast_1d(np.asarray(x, dtype=float)) for x in allref)
    keep = np.isfinite(GM)
    assert_allclose(m.gain_margins, GM[keep], atol=atol, rtol=rtol)
    assert_allclose(m.phase_crossover_frequencies, wpc[keep], atol=atol, rtol=rtol)
    assert_allclose(m.phase_margins, PM, atol=atol, rtol=rtol)
    assert_allclose(m.gain_crossover_frequencies, wgc, atol=atol, rtol=rtol)
    if m.stable and SM.size:
        assert 1.0 / m.Ms == pytest.approx(SM.min(), abs=atol, rel=rtol)


# ----------------------------------------------------------------- tsys

TSYS = [
    # sys, stability_margins(sys), stability_margins(sys, returnall=True)
    (ct.TransferFunction([1, 2], [1, 2, 3]),
     (inf, inf, inf, nan, nan, nan),
     ([], [], [], [], [], [])),
    (ct.TransferFunction([1], [1, 2, 3, 4]),
     (2., inf, 0.4170, 1.7321, nan, 1.6620),
     ([2.], [], [1.2500, 0.4170], [1.7321], [], [0.1690, 1.6620])),
    (ct.StateSpace([[1., 4.], [3., 2.]], [[1.], [-4.]], [[1., 0.]], [[0.]]),
     (inf, 147.0743, inf, nan, 2.5483, nan),
     ([], [147.0743], [], [], [2.5483], [])),
    ((8.75 * (4 * s**2 + 0.4 * s + 1)) / ((100 * s + 1) * (s**2 + 0.22 * s + 1))
     / (s**2 / 10.**2 + 2 * 0.04 * s / 10. + 1),
     (2.2716, 97.5941, 0.5591, 10.0053, 0.0850, 9.9918),
     ([2.2716], [97.5941, -157.7844, 134.7359], [1.0381, 0.5591],
      [10.0053], [0.0850, 0.9373, 1.0919], [0.4064, 9.9918])),
    (1 / (1 + s),  # no gain/phase crossovers
     (inf, inf, inf, nan, nan, nan),
     ([], [], [], [], [], [])),
    (3 * (10 + s) / (2 + s),  # no gain/phase crossovers
     (inf, inf, inf, nan, nan, nan),
     ([], [], [], [], [], [])),
    (0.01 * (10 - s) / (2 + s) / (1 + s),  # no phase crossovers
     (300.0, inf, 0.9917, 5.6569, nan, 2.3171),
     ([300.0], [], [0.9917], [5.6569], [], 2.3171)),
]
TSYS_IDS = ["(s+2)/(s2+2s+3)", "1/(s3+2s2+3s+4)", "ss unstable", "8.75(4s2+.4s+1)/...",
            "1/(1+s)", "3(10+s)/(2+s)", "0.01(10-s)/((2+s)(1+s))"]


@pytest.mark.parametrize("sys,refout,refoutall", TSYS, ids=TSYS_IDS)
def test_stability_margins(sys, refout, refoutall):
    """python-control's ``test_stability_margins``: the headline figures and every crossing
    (its tolerance, 1.5e-2), then the same against python-control computed here, closely."""
    m = loop_margins(ss_model(sys))
    assert_headline(m, refout, 1.5e-2, sys)
    assert_all_crossings(m, refoutall, 1.5e-2)
    assert_headline(m, pc_margins(sys), 1e-6, sys)
    assert_all_crossings(m, pc_margins(sys, returnall=True), 1e-7, rtol=1e-7)


@pytest.mark.parametrize("sys,refout,refoutall", TSYS, ids=TSYS_IDS)
def test_margin_sys(sys, refout, refoutall):
    """python-control's ``test_margin_sys``: ``margin(sys) = (gm, pm, wcg, wcp)`` at 1.5e-3,
    on ``L`` itself and on the loop of a unity controller broken at the plant input."""
    ref = np.array(refout)[[0, 1, 3, 4]]
    for m in (loop_margins(ss_model(sys)), at.margins(unity(), sys, continuous=True)):
        out = as_python_control(m)[[0, 1, 3, 4]]
        assert_allclose(out, ref, atol=1.5e-3)
        assert_allclose(out, ct.margin(sys), atol=1e-7)


# ----------------------------------------------------------------- phase crossovers

@pytest.mark.parametrize("tfargs,omega_ref,gain_ref", [
    (([1], [1, 2, 3, 4]), [1.7325, 0.], [-0.5, 0.25]),
    (([1], [1, 1]), [0.], [1.]),
    (([2], [1, 3, 3, 1]), [1.732, 0.], [-0.25, 2.]),
    ((np.array([3, 11, 3]) * 1e-4, [1., -2.7145, 2.4562, -0.7408], .1),
     [1.6235, 0.], [-0.28598, 1.88889]),
    (([200.0], [1.0, 21.0, 20.0, 0.0]), [4.47213595, 0], [-0.47619048, inf]),
])
def test_phase_crossover_frequencies(tfargs, omega_ref, gain_ref):
    """python-control's ``test_phase_crossover_frequencies``: its negative real gains are
    the phase crossovers, ``GM = -1/gain`` (1.5e-3, and python-control computed here)."""
    sys = ct.TransferFunction(*tfargs)
    if sys.isdtime():
        m = sampled_margins(DiscreteLoop(*tfargs), UNIT_PLANT)
    else:
        m = loop_margins(ss_model(sys))
    for omega, gain, tol in ((omega_ref, gain_ref, 1.5e-3),
                             (*ct.phase_crossover_frequencies(sys), 1e-6)):
        omega, gain = np.asarray(omega, dtype=float), np.asarray(gain, dtype=float)
        neg = gain < 0
        order = np.argsort(omega[neg])
        assert_allclose(m.phase_crossover_frequencies, omega[neg][order], atol=tol)
        assert_allclose(1.0 / m.gain_margins, -gain[neg][order], atol=tol)


def test_mag_phase_omega():
    """python-control's ``test_mag_phase_omega`` (gh-58): ``15/(s^3 + 6 s^2 + 11 s + 6)``."""
    sys = ct.TransferFunction(15, [1, 6, 11, 6])
    m = loop_margins(ss_model(sys))
    assert_allclose(as_python_control(m)[[0, 1, 3, 4]], np.array(pc_margins(sys))[[0, 1, 3, 4]],
                    rtol=1e-8)


# ----------------------------------------------------------------- tricky systems

ZMORE = {
    'typem1': s / (s + 1),
    'type0': 1 / (s + 1)**3,
    'type1': (s + 0.1) / s / (s + 1),
    'type2': (s + 0.1) / s**2 / (s + 1),
    'type3': (s + 0.1) * (s + 0.1) / s**3 / (s + 1),
    'example21': 0.002 * (s + 0.02) * (s + 0.05) * (s + 5) * (s + 10) / (
        (s - 0.0005) * (s + 0.0001) * (s + 0.01) * (s + 0.2) * (s + 1) * (s + 100)**2),
    'example23': ((s + 0.1)**2 + 1) * (s - 0.1) / (((s + 0.1)**2 + 4) * (s + 1)),
    'example25a': s / (s**2 + 2 * s + 2)**4,
    'example26a': ((s - 0.1)**2 + 1) / ((s + 0.1) * ((s - 0.2)**2 + 4)),
    'example26b': ((s - 0.1)**2 + 1) / ((s - 0.3) * ((s - 0.2)**2 + 4)),
}
ZMORE['example24'] = ZMORE['example21'] * 20000
ZMORE['example25b'] = ZMORE['example25a'] * 100
ZMORE['example22'] = ZMORE['example21'] * (s**2 - 2 * s + 401)


@pytest.mark.parametrize("name,K,atol,result", [
    ('typem1', 2.0, 1.5e-3, (inf, -120.0007, nan, 0.5774)),
    ('type0', 0.8, 1.5e-3, (10.0014, inf, 1.7322, nan)),
    ('type0', 2.0, 1e-2, (4.000, 67.6058, 1.7322, 0.7663)),
    ('type1', 1.0, 1e-4, (inf, 144.9032, nan, 0.3162)),
    ('type2', 1.0, 1e-4, (inf, 44.4594, nan, 0.7907)),
    ('type3', 1.0, 1.5e-3, (0.0626, 37.1748, 0.1119, 0.7951)),
    ('example21', 1.0, 1e-2, (0.0100, -14.5640, 0, 0.0022)),
    ('example21', 1000.0, 1e-2, (0.1793, 22.5215, 0.0243, 0.0630)),
    ('example21', 5000.0, 1.5e-3, (4.5596, 21.2101, 0.4385, 0.1868)),
])
def test_zmore_margin(name, K, atol, result):
    """python-control's ``test_zmore_margin`` (Bavafi-Toosi's examples): integrators of type
    1 to 3, a differentiator, an unstable pole with the gain margin at ``w = 0``."""
    sys = ZMORE[name] * K
    m = loop_margins(ss_model(sys))
    out = as_python_control(m)[[0, 1, 3, 4]]
    assert_allclose(out, result, atol=atol)
    assert_allclose(out, ct.margin(sys), rtol=1e-7, atol=1e-9)


def test_zmore_stability_margins():
    """python-control's ``test_zmore_stability_margins``: every crossing of example 21."""
    m = loop_margins(ss_model(ZMORE['example21']))
    ref = ([0.01, 179.2931, 2.2798e+4, 1.5946e+07, 7.2477e+08], [-14.5640], [0.2496],
           [0, 0.0243, 0.4385, 6.8640, 84.9323], [0.0022], [0.0022])
    assert_all_crossings(m, ref, atol=1e-3, rtol=1e-3)
    assert not m.stable  # its sm (0.2496) is python-control's local minimum; Ms is inf here


@pytest.mark.parametrize("name", sorted(ZMORE))
def test_every_tricky_system_matches_python_control(name):
    """The fixture's systems python-control does not test yet ("TODO: ... fix margin to
    handle also these torture cases"), against python-control computed here: every phase
    and gain crossover and the headline figures."""
    sys = ZMORE[name]
    m = loop_margins(ss_model(sys))
    assert_all_crossings(m, pc_margins(sys, returnall=True), atol=1e-9, rtol=1e-7)
    assert_headline(m, pc_margins(sys), 1e-6, sys)


# ----------------------------------------------------------------- discrete time

@pytest.mark.parametrize("cnum,cden,dt,ref,rtol", [
    ([2], [1, 3, 2, 0], 1e-2,  # gh-465
     [2.955761, 32.398492, 0.429535, 1.403725, 0.749367, 0.923898], 1e-5),
    ([2], [1, 3, 3, 1], .1,  # 2/(s+1)**3
     [3.4927, 65.4212, 0.5763, 1.6283, 0.76625, 1.2019], 1e-4),
    ([1.1 * 4 * np.pi**2], [1, 2 * 0.2 * 2 * np.pi, 4 * np.pi**2], .05,  # gh-523 a
     [2.3842, 18.161, 0.26953, 11.712, 8.7478, 9.1504], 1e-4),
    ([5e4], [1., 101., 10101., 10100., 10000.], 1e-3,  # gh-523 b
     [18.8766, 26.3564, 0.406841, 9.76358, 2.32933, 2.55986], 1e-5),
])
def test_stability_margins_discrete(cnum, cden, dt, ref, rtol):
    """python-control's ``test_stability_margins_discrete``: the ZOH plant at ``dt`` under a
    unity controller with that ``dt``, at python-control's tolerance against the published
    values and closely against python-control computed here."""
    sys = ct.TransferFunction(cnum, cden)
    m = sampled_margins(unity(dt), ss_model(sys))
    assert m.domain == "sampled" and m.dt == dt and m.stable
    assert_allclose(as_python_control(m), ref, rtol=rtol)
    assert_allclose(as_python_control(m), pc_margins(sys.sample(dt)), rtol=1e-6)


def test_siso_disk_margin_stability_margin():
    """``test_siso_disk_margin``: ``L = 25/(s^3 + 10 s^2 + 10 s + 10)``; its S-based disk
    margin is python-control's ``sm``, here ``1/Ms``."""
    L = ct.tf(25, [1, 10, 10, 10])
    m = loop_margins(ss_model(L))
    assert m.stable
    assert 1.0 / m.Ms == pytest.approx(pc_margins(L)[2], rel=1e-7)
    assert m.Ms_frequency == pytest.approx(pc_margins(L)[5], rel=1e-6)


# ----------------------------------------------------------------- degenerate loops

def double_integrator(b: float = 1.0) -> StateSpaceModel:
    return StateSpaceModel(A=[[0.0, 1.0], [0.0, 0.0]], B=[[0.0], [b]], C=[[1.0, 0.0]])


@pytest.mark.parametrize("K", [1.0, 0.5, 3.0])
def test_double_integrator_has_no_phase_crossover(K):
    """``K/s^2``: the phase is -180 deg at every frequency, which is no crossing (the search
    used to report one at every grid point, 1801, and a gain margin of 1). python-control:
    no phase crossover, ``gm = inf``, ``pm = 0`` at ``sqrt(K)``."""
    sys = K / s**2
    ref = ct.margin(sys)
    assert ref[0] == inf and np.isnan(ref[2])
    for m in (loop_margins(ss_model(sys)), loop_margins(double_integrator(K)),
              at.margins(unity(), sys, continuous=True),
              at.margins(PidController(K, 0.0, 0.0, 0.0), 1 / s**2, continuous=True)):
        assert m.phase_crossover_frequencies.size == 0 and m.gain_margins.size == 0
        assert m.gain_margin == inf and m.gain_margin_db == inf
        assert np.isnan(m.phase_crossover_frequency)
        assert (m.upward_gain_margin_db, m.downward_gain_margin_db) == (inf, inf)
        assert m.phase_margin == pytest.approx(ref[1], abs=1e-9)
        assert m.gain_crossover_frequency == pytest.approx(np.sqrt(K), rel=1e-12)
        assert not m.stable and "GM upward inf, downward inf" in m.message


@pytest.mark.parametrize("sys", [1 / (s**2 * (s**2 + 1)), 4 / (s**2 * (s**2 + 1)),
                                 (s**2 + 1) / s**4], ids=["1/(s2(s2+1))", "4/(s2(s2+1))",
                                                          "(s2+1)/s4"])
def test_real_loops_have_no_phase_crossover(sys):
    """``L(jw)`` real at every frequency, negative on one side of an imaginary-axis pole or
    zero: python-control finds no phase crossover, nor does the search."""
    m = loop_margins(ss_model(sys))
    assert m.gain_margins.size == 0 and m.gain_margin == inf
    assert_all_crossings(m, pc_margins(sys, returnall=True), atol=1e-9, rtol=1e-7)


def test_a_zero_on_the_imaginary_axis_is_no_crossing():
    """``(s^2 + 1)/(s (s + 1)(s + 2))`` is zero at ``w = 1``, where its phase jumps by 180 deg:
    no crossing (python-control's polynomial test reports ``gm = 2e15`` there, the inverse of
    its rounding of ``|L(j)| = 0``); the rest is python-control's."""
    sys = (s**2 + 1) / (s * (s + 1) * (s + 2))
    m = loop_margins(ss_model(sys))
    ref = pc_margins(sys, returnall=True)
    assert ref[3] == pytest.approx([1.0]) and ref[0][0] > 1e12
    assert m.gain_margins.size == 0 and m.gain_margin == inf
    assert_allclose(m.phase_margins, ref[1], rtol=1e-7)
    assert_allclose(m.gain_crossover_frequencies, ref[4], rtol=1e-7)


def pid_tf(ctrl):
    """The PIDF ``K_P + K_I/s + K_D N s/(s + N)`` as a python-control transfer function."""
    C = ct.tf(ctrl.K_P, 1) + (ctrl.K_I / s if ctrl.K_I else 0)
    return C + ctrl.K_D * ctrl.N * s / (s + ctrl.N) if ctrl.K_D else C


def sampled_loop(ctrl, plant_tf):
    """``L(z)`` from python-control: the controller and the plant, each ZOH-sampled as a
    state space (``c2d(ss(.), dt, 'zoh')``, accurate next to ``z = 1``, where a transfer
    function's expanded polynomials are not)."""
    dt = ctrl.dt
    return ct.sample_system(ct.ss(pid_tf(ctrl)), dt) * ct.sample_system(ct.ss(plant_tf), dt)


def assert_crossings_on(m, Ld):
    """Every crossing reported is one of python-control's response ``Ld``: real and negative
    with ``|L| = 1/GM`` at the phase crossovers, ``|L| = 1`` with that phase margin at the
    gain crossovers."""
    for w, g in zip(m.phase_crossover_frequencies, m.gain_margins):
        v = complex(Ld(-1.0 if w == np.pi / m.dt else np.exp(1j * w * m.dt)))
        assert v.real < 0 and abs(v.imag) <= 1e-8 * abs(v), (w, v)
        assert 1.0 / abs(v) == pytest.approx(g, rel=1e-6)
    for w, pm in zip(m.gain_crossover_frequencies, m.phase_margins):
        v = complex(Ld(np.exp(1j * w * m.dt)))
        assert abs(v) == pytest.approx(1.0, rel=1e-8)
        assert pm == pytest.approx(np.degrees(np.angle(-v)), abs=1e-6)


@pytest.mark.parametrize("b,ctrl,frd", [
    (1.0, PidController(K_P=1.0, K_I=5.0, K_D=0.0, N=0.0, dt=1e-3), False),
    (2.5, PidController(K_P=1.0, K_I=0.5, K_D=0.0, N=0.0, dt=1e-2), True),
    (2.5, PidController(K_P=1.0, K_I=0.0, K_D=0.3, N=100.0, form="pd", dt=1e-3), True),
    (1.0, unity(0.1), True),
], ids=["PI 1 ms", "PI 10 ms", "PD 1 ms", "P 100 ms"])
def test_zoh_zero_at_minus_one_is_no_crossing(b, ctrl, frd):
    """The ZOH of ``b/s^2`` has its zero at ``z = -1``: ``|L|`` is zero there (to rounding),
    no crossing with a finite gain margin (the search used to take the rounding of
    ``L(-1)``, when negative, for one: gain margins of 2e25 (PI at 1 ms), 3e23 (PI at 10 ms),
    1e23 beside the PD's true 2384). python-control's FRD method (its own fallback for such
    loops, which leaves ``pi/dt`` out) has the same figures; it fails on the 1 ms PI loop
    (its spline fit raises), and its polynomial method finds crossings next to the double
    pole at ``z = 1`` that python-control's own response does not have (``gm = 7e-10`` at
    2e-5 rad/s for the P loop at 0.1 s)."""
    dt = ctrl.dt
    plant = double_integrator(b)
    assert_allclose(ct.zeros(ct.sample_system(ct.ss(ct.tf(b, [1, 0, 0])), dt)), [-1.0],
                    atol=1e-6)
    m = sampled_margins(ctrl, plant)
    Ld = sampled_loop(ctrl, ct.tf(b, [1, 0, 0]))
    assert abs(complex(Ld(-1.0))) < 1e-15
    assert np.all(m.phase_crossover_frequencies < np.pi / dt * (1 - 1e-7))
    assert np.all(np.isfinite(m.gain_margins)) and np.all(m.gain_margins < 1e6)
    assert_crossings_on(m, Ld)
    if frd:
        ref = pc_margins(ct.tf(Ld), method="frd")
        assert_allclose(as_python_control(m)[[0, 1, 3, 4]], np.array(ref)[[0, 1, 3, 4]],
                        rtol=1e-5)
    if ctrl.K_D == 0:
        assert m.gain_margin == inf and np.isnan(m.phase_crossover_frequency)
        assert m.gain_margins.size == 0 and (m.upward_gain_margin_db, m.downward_gain_margin_db) == (inf, inf)


def test_zoh_of_an_integrator_keeps_its_nyquist_crossing():
    """``L(-1)`` truly negative real is a crossing: ``K dt/(z - 1)`` at ``z = -1`` is
    ``-K dt/2``, gain margin ``2/(K dt)`` (python-control leaves ``z = -1`` out); the pole
    at ``z = 1`` is not tested."""
    for K, dt in ((1.0, 1e-3), (4.0, 1e-2)):
        ctrl = PidController(K_P=K, K_I=0.0, K_D=0.0, N=0.0, form="pd", dt=dt)
        m = sampled_margins(ctrl, ss_model(1 / s))
        assert_allclose(m.phase_crossover_frequencies, [np.pi / dt], rtol=1e-12)
        assert_allclose(m.gain_margins, [2.0 / (K * dt)], rtol=1e-9)
        assert_crossings_on(m, sampled_loop(ctrl, 1 / s))


@pytest.mark.parametrize("name", ["type1", "type2", "type3"])
@pytest.mark.parametrize("dt", [1e-2, 0.1])
def test_sampled_integrators_match_python_control(name, dt):
    """Integrators at ``z = 1`` (types 1 to 3 of ``test_zmore_margin``, ZOH at ``dt``): every
    crossing is one of python-control's response, and the headline figures are those of
    python-control's FRD method (to its interpolation, 1e-4: for type 3 at 10 ms it misses
    the crossover by 6e-5, evaluating the transfer function's ``(z - 1)^3`` from expanded
    coefficients). Its default polynomial method gives ``gm = 1.4e-11`` at ``w = 0`` for
    type 1 at 0.1 s (the inverse of ``L`` at a rounded root next to the pole ``z = 1``) and
    a phase crossover at 1.88 rad/s for type 3 at 10 ms that its response does not have;
    ``w = 0`` is never a crossing here."""
    sys = ZMORE[name]
    ctrl = unity(dt)
    m = sampled_margins(ctrl, ss_model(sys))
    assert m.phase_crossover_frequencies.size == 0 or m.phase_crossover_frequencies[0] > 0
    assert_crossings_on(m, sampled_loop(ctrl, sys))
    assert_allclose(as_python_control(m)[[0, 1, 3, 4]],
                    np.array(pc_margins(sys.sample(dt), method="frd"))[[0, 1, 3, 4]], rtol=1e-4)


@pytest.mark.parametrize("dt", [1e-3, 1e-2])
def test_pi_integrator_at_z_equal_one(dt):
    """A PI (pole exactly at ``z = 1``) on ``1/(s + 1)``: python-control's FRD figures (its
    polynomial method gives ``gm = 1.8e-11`` at ``w = 0`` at 10 ms, next to the pole)."""
    plant = 1 / (s + 1)
    pi = PidController(K_P=2.0, K_I=3.0, K_D=0.0, N=0.0, form="pi", dt=dt)
    m = sampled_margins(pi, ss_model(plant))
    assert m.phase_crossover_frequencies.size == 0 or m.phase_crossover_frequencies[0] > 0
    assert_crossings_on(m, sampled_loop(pi, plant))
    L = ct.sample_system(2 + 3 / s, dt) * plant.sample(dt)
    assert_allclose(as_python_control(m)[[0, 1, 3, 4]],
                    np.array(pc_margins(L, method="frd"))[[0, 1, 3, 4]], rtol=1e-5)


NEAR = [(s + 1 + d) / (s + 1) / s**2 for d in (1e-2, 1e-3, 1e-6, 1e-9, 1e-12, -1e-3, -1e-9)] + [
    (s + d) / s**3 for d in (1e-3, 1e-6, 1e-9, 1e-12)] + [
    s / (s + d) / s**2 for d in (1e-6, 1e-12)] + [
    2 * (s + 2 + d) / (s + 2) / (s + 1)**3 for d in (1e-3, 1e-6, 1e-9)] + [
    (s + 1) / (s + 1 + d) / (s * (s + 1) * (s + 2)) for d in (1e-6, 1e-12)]


@pytest.mark.parametrize("sys", NEAR, ids=[str(i) for i in range(len(NEAR))])
def test_near_cancelling_pairs_match_python_control(sys):
    """A pole-zero pair cancelling to 1e-2 .. 1e-12 (beside a double integrator, whose phase
    it moves off -180 deg by as little; an integrator; a type-0 loop): python-control."""
    m = loop_margins(ss_model(sys))
    assert_all_crossings(m, pc_margins(sys, returnall=True), atol=1e-9, rtol=1e-6)
    out, ref = as_python_control(m), np.array(pc_margins(sys))
    assert_allclose(out[[0, 3, 4]], ref[[0, 3, 4]], rtol=1e-6)
    assert_allclose(out[1], ref[1], atol=1e-9, rtol=1e-6)


@pytest.mark.parametrize("dt", [1e-3, 1e-2, 0.1])
def test_sampled_near_cancelling_pair_matches_python_control(dt):
    """A PD on ``(s + 1)/(s^2 (s + 1 + 1e-9))``: a double integrator to 1e-9, whose ZOH zero
    sits at ``z = -1`` to that order; every crossing is one of python-control's response,
    and the headline figures are its FRD method's."""
    plant = (s + 1) / (s**2 * (s + 1 + 1e-9))
    pd = PidController(K_P=1.0, K_I=0.0, K_D=0.5, N=50.0, form="pd", dt=dt)
    m = sampled_margins(pd, ss_model(plant))
    assert_crossings_on(m, sampled_loop(pd, plant))
    L = ct.sample_system(pid_tf(pd), dt) * ct.sample_system(plant, dt)
    assert_allclose(as_python_control(m)[[0, 1, 3, 4]],
                    np.array(pc_margins(L, method="frd"))[[0, 1, 3, 4]], rtol=1e-5)
    assert np.all(np.isfinite(m.gain_margins)) and m.gain_margins.min() < 1e4
