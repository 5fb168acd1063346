"""scipy's own ZOH cases of ``cont2discrete``, ported against the core's discretization.

Source: ``scipy/signal/tests/test_cont2discrete.py`` (Jeffrey Armstrong, 2011; scipy 1.15),
classes ``TestC2D`` (``test_zoh``, ``test_transferfunction``, ``test_zerospolesgain``),
``TestC2dLti`` (``test_c2d_ss``) and ``TestC2dInvariants`` (``test_step_invariant``). Their
expected values (MATLAB's, where the source says so) are copied as printed; scipy's
``assert_array_almost_equal`` is ``decimal=6``, kept here. The other methods of that file
(FOH, impulse, bilinear, Euler, GBT) are not the core's: the controller runs a zero-order hold.

The delayed ZOH (an exact input delay) has no scipy counterpart; python-control's ZOH times
``z^-m`` is its reference for whole samples, and a plain numpy simulation on a 100x finer
ZOH grid for a fraction of a sample.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.signal

from atbmw_tool.lti.discretize import delayed_zoh, zoh
from atbmw_tool.lti.freqresp import evaluation_points, siso_response
from atbmw_tool.lti.zeros import transmission_zeros

AC = np.eye(2)
BC = np.full((2, 1), 0.5)


def test_zoh():
    ad, bd = zoh(AC, BC, 0.5)
    np.testing.assert_array_almost_equal(ad, 1.648721270700128 * np.eye(2))
    np.testing.assert_array_almost_equal(bd, np.full((2, 1), 0.324360635350064))


def test_c2d_ss():
    A = np.array([[-0.3, 0.1], [0.2, -0.7]])
    ad, bd = zoh(A, np.array([[0.0], [1.0]]), 0.05)
    np.testing.assert_allclose(ad, [[0.985136404135682, 0.004876671474795],
                                    [0.009753342949590, 0.965629718236502]], rtol=1e-7)
    np.testing.assert_allclose(bd, [[0.000122937599964], [0.049135527547844]], rtol=1e-7)


def _realization(num, den):
    A, B, C, D = scipy.signal.tf2ss(num, den)
    return A, B, C, D


def test_transferfunction():
    """(0.25 s^2 + 0.25 s + 0.5) / (0.75 s^2 + 0.75 s + 1) at 0.5 s: the discrete numerator
    and denominator, read as the ZOH system's zeros, poles and high-frequency gain."""
    A, B, C, D = _realization([0.25, 0.25, 0.5], [0.75, 0.75, 1.0])
    ad, bd = zoh(A, B, 0.5)
    numd = np.array([1.0 / 3.0, -0.427419169438754, 0.221654141101125])
    dend = np.array([1.0, -1.351394049721225, 0.606530659712634])
    np.testing.assert_array_almost_equal(np.sort_complex(np.linalg.eigvals(ad)),
                                         np.sort_complex(np.roots(dend)))
    np.testing.assert_array_almost_equal(np.sort_complex(transmission_zeros(ad, bd, C, D)),
                                         np.sort_complex(np.roots(numd)))
    np.testing.assert_array_almost_equal(D, [[numd[0]]])


def test_zerospolesgain():
    """(s - 0.5)(s + 0.5) / (s^2 + 1/2) at 0.5 s, in a realization of its zpk."""
    A, B, C, D = _realization(np.poly([0.5, -0.5]), np.poly([1j / np.sqrt(2), -1j / np.sqrt(2)]))
    ad, bd = zoh(A, B, 0.5)
    zeros_d = [1.23371727305860, 0.735356894461267]
    poles_d = [0.938148335039729 + 0.346233593780536j, 0.938148335039729 - 0.346233593780536j]
    np.testing.assert_array_almost_equal(np.sort(transmission_zeros(ad, bd, C, D).real),
                                         np.sort(zeros_d))
    np.testing.assert_array_almost_equal(np.sort_complex(np.linalg.eigvals(ad)),
                                         np.sort_complex(poles_d))
    np.testing.assert_almost_equal(D[0, 0], 1.0)


CASES = [(scipy.signal.tf2ss([1, 1], [1, 1.5, 1]), 0.25, 10),
         (scipy.signal.tf2ss([1, 2], [1, 1.5, 3, 1]), 0.5, 10),
         (scipy.signal.tf2ss(0.1, [1, 1, 2, 1]), 0.5, 10)]


@pytest.mark.parametrize("sys,sample_time,samples_number", CASES)
def test_step_invariant(sys, sample_time, samples_number):
    """A ZOH system's step response equals the continuous one at the samples (scipy's
    ``step`` of the continuous system, the discrete one stepped by a plain loop)."""
    A, B, C, D = sys
    time = np.arange(samples_number) * sample_time
    _, y_cont = scipy.signal.step((A, B, C, D), T=time)
    ad, bd = zoh(A, B, sample_time)
    x, y = np.zeros((A.shape[0], 1)), []
    for _ in time:
        y.append((C @ x + D)[0, 0])
        x = ad @ x + bd
    np.testing.assert_allclose(y_cont.ravel(), y, rtol=1e-7, atol=1e-12)


PLANT = (np.array([[0.0, 1.0], [0.0, -14.75]]), np.array([[0.099], [11.36]]),
         np.array([[1.0, 0.0]]), np.zeros((1, 1)))


@pytest.mark.parametrize("m", [1, 3])
def test_delayed_zoh_of_whole_samples_is_the_zoh_times_z_to_the_minus_m(m):
    dt = 1e-3
    Ad, Bd, Cd, Dd = delayed_zoh(*PLANT, dt, m * dt)
    P = control.sample_system(control.ss(*PLANT), dt, "zoh")
    z = control.tf([1, 0], [1], dt)
    ref = P * z ** -m
    w = np.logspace(-1, np.log10(np.pi / dt) - 1e-3, 60)
    ours = siso_response(Ad, Bd, Cd, Dd, evaluation_points(w, dt))
    theirs = control.frequency_response(ref, w).complex.ravel()
    np.testing.assert_allclose(ours, theirs, rtol=1e-9)


def test_delayed_zoh_of_a_fraction_equals_a_fine_simulation():
    """3.4 samples of delay: the delayed ZOH steps equal a plain simulation of the continuous
    plant on a grid 10x finer than the 0.1-sample fraction, the input shifted in time."""
    dt, delay, fine = 1e-3, 3.4e-3, 100
    Ad, Bd, Cd, Dd = delayed_zoh(*PLANT, dt, delay)
    rng = np.random.default_rng(2)
    u = rng.standard_normal(40)
    z, y = np.zeros((Ad.shape[0], 1)), []
    for uk in u:
        y.append((Cd @ z + Dd * uk)[0, 0])
        z = Ad @ z + Bd * uk
    h = dt / fine
    Af, Bf = zoh(PLANT[0], PLANT[1], h)
    x, y_ref = np.zeros((2, 1)), []
    for k in range(u.size * fine):
        t = k * h
        if k % fine == 0:
            y_ref.append((PLANT[2] @ x)[0, 0])
        j = int(np.floor((t - delay) / dt + 1e-9))
        x = Af @ x + Bf * (u[j] if j >= 0 else 0.0)
    np.testing.assert_allclose(y, y_ref, rtol=1e-9, atol=1e-12 * np.abs(y_ref).max())
