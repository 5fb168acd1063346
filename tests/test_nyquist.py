"""The Nyquist count against python-control's nyquist_response and the closed-loop poles."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest

import atbmw_tool as at
from atbmw_tool.synthesis import design_uie_lqg
from atbmw_tool.analysis.margins import loop_margins
from atbmw_tool.analysis.nyquist import INDENT_RADIUS, loop_state_space, nyquist
from atbmw_tool.synthesis.pid import PidController
from atbmw_tool.tuning.pid_tuning import tune_pid
from atbmw_tool.io.convert import load
from atbmw_tool.models import StateSpaceModel

from .conftest import PAPER

ACTS = ("B", "L", "M", "N", "O")


def _ct(controller, plant):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sys = control.ss(*loop_state_space(controller, plant))
        resp = control.nyquist_response(sys, indent_radius=INDENT_RADIUS)
    return sys, resp


def _cl_rhp(controller, plant) -> int:
    return int(np.sum(loop_margins(controller, plant=plant).closed_loop_poles.real > 0))


def test_indent_radius_is_python_controls_default():
    assert INDENT_RADIUS == control.config.defaults["nyquist.indent_radius"]


@pytest.mark.parametrize("act", ACTS)
def test_paper_loops_count_as_python_control_and_the_closed_loop_poles(act):
    plant = load(PAPER / "models" / f"{act}_catII.yaml")
    uie = design_uie_lqg(load(PAPER / "models" / f"{act}_catI.yaml"),
                         load(PAPER / "configs" / f"table_II_{act}.yaml"))
    pid = tune_pid(load(PAPER / "models" / f"{act}_catI.yaml")).controller
    for ctrl in (uie, uie.without_uie(), pid):
        res = nyquist(ctrl, plant)
        assert abs(res.encirclements_exact - res.encirclements) < 0.05
        assert res.open_loop_rhp_poles == 1  # the Category II plant's unstable pole
        # Z = N + P is the closed-loop right-half-plane pole count, computed independently.
        assert res.closed_loop_rhp_poles == _cl_rhp(ctrl, plant) == 0 and res.stable
        sys, ref = _ct(ctrl, plant)
        p_ct = int(np.sum(sys.poles().real > 0))
        if p_ct == res.open_loop_rhp_poles:  # python-control saw the integrators at s <= 0
            assert ref.count == res.encirclements


def test_an_unstable_loop_has_z_right_half_plane_poles():
    plant = StateSpaceModel(A=[[1.0]], B=[[1.0]], C=[[1.0]])  # 1/(s - 1)
    for pid in (PidController(K_P=0.5, K_I=0.0, K_D=0.0, N=0.0),     # too little gain
                PidController(K_P=0.5, K_I=2.0, K_D=0.0, N=0.0)):    # and an integrator
        res = nyquist(pid, plant)
        assert res.closed_loop_rhp_poles == _cl_rhp(pid, plant) > 0 and not res.stable
        _, ref = _ct(pid, plant)
        assert ref.count == res.encirclements


def test_a_double_integrator_is_indented_and_counted():
    # 1/s^2 with a PD: stable; the contour passes s = 0 on a quarter circle.
    plant = StateSpaceModel(A=[[0.0, 1.0], [0.0, 0.0]], B=[[0.0], [1.0]], C=[[1.0, 0.0]])
    pd = PidController(K_P=4.0, K_I=0.0, K_D=2.0, N=200.0)
    res = nyquist(pd, plant)
    assert res.imaginary_axis_poles.size == 2 and np.all(res.imaginary_axis_poles == 0)
    assert res.indented.any() and res.closed_loop_rhp_poles == 0 == _cl_rhp(pd, plant)
    on = res.contour[res.indented]
    assert np.allclose(np.abs(on), INDENT_RADIUS) and np.all(on.real >= -1e-18)
    _, ref = _ct(pd, plant)
    assert ref.count == res.encirclements


def test_the_loop_is_the_one_margins_breaks():
    ctrl = at.load(PAPER / "configs" / "table_II_B.yaml")
    uie = design_uie_lqg(load(PAPER / "models" / "B_catI.yaml"), ctrl)
    plant = load(PAPER / "models" / "B_catII.yaml")
    m = loop_margins(uie, plant=plant)
    A, B, C, D = loop_state_space(uie, plant)
    w = m.frequencies[::50]
    L = control.ss(A, B, C, D)(1j * w)
    np.testing.assert_allclose(np.asarray(L).ravel(), m.loop_response[::50], rtol=1e-9)
