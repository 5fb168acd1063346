"""PID controller realization and the pidtune-like tuner: MATLAB parity, paper models, bad input."""

import control
import numpy as np
import pytest
import yaml

from atbmw_tool.analysis.margins import loop_margins
from atbmw_tool.synthesis.pid import PidController
from atbmw_tool.tuning.pid_tuning import MS_MAX, PID_FILTER_FACTOR, crossover_limit, tune_pid
from atbmw_tool.errors import DesignError
from atbmw_tool.models import StateSpaceModel

from .conftest import PAPER, companion

PUBLISHED = yaml.safe_load((PAPER / "published.yaml").read_text())
ACTUATORS = PUBLISHED["actuators"]
TABLE_I = [(cat, act) for cat in ("category_I", "category_II") for act in ACTUATORS]


def table_i_model(cat, act):
    return companion(**PUBLISHED["table_I"][cat][act])


def cubic_lag():
    """1/(s + 1)^3, the plant of MATLAB's pidtune documentation."""
    return StateSpaceModel(A=[[0, 1, 0], [0, 0, 1], [-1, -3, -3]], B=[[0], [0], [1]], C=[[1, 0, 0]])


def crossover_gains(P_jwc, wc, pm, N, K_I):
    """Independent solution of C(j wc) P(j wc) = exp(j (pm - 180 deg)) for K_P, K_D given N, K_I."""
    target = np.exp(1j * np.radians(pm - 180.0)) / P_jwc
    g = N * 1j * wc / (1j * wc + N)  # derivative kernel at wc, per unit K_D
    # target = K_P + K_I/(j wc) + K_D g: real and imaginary parts, linear in K_P, K_D.
    rhs = target - K_I / (1j * wc)
    M = np.array([[1.0, g.real], [0.0, g.imag]])
    K_P, K_D = np.linalg.solve(M, [rhs.real, rhs.imag])
    return K_P, K_D


# ----------------------------------------------------------------- MATLAB documentation parity

def test_matlab_pi_example():
    # MATLAB doc (pidtune): C = pidtune(tf(1,[1 3 3 1]),'PI') gives Kp = 1.14, Ki = 0.454
    # at a crossover of 0.5205 rad/s and a 60 deg phase margin.
    res = tune_pid(cubic_lag(), phase_margin=60.0, wc=0.5205, form="pi")
    c = res.controller
    assert c.form == "pi" and c.K_D == 0
    assert c.K_P == pytest.approx(1.14, rel=0.01)
    assert c.K_I == pytest.approx(0.454, rel=0.01)
    assert res.phase_margin == pytest.approx(60.0, abs=1e-6)
    assert res.wc == pytest.approx(0.5205, rel=1e-6)
    assert res.success and res.margins.stable


def test_matlab_pidf_at_unit_crossover():
    res = tune_pid(cubic_lag(), phase_margin=60.0, wc=1.0, form="pidf")
    m = res.margins
    assert res.success and m.stable
    assert m.phase_margin == pytest.approx(60.0, abs=0.01)
    assert m.gain_crossover_frequency == pytest.approx(1.0, rel=1e-6)
    assert m.gain_crossover_frequencies.size == 1
    assert m.Ms <= MS_MAX
    assert abs(m.gain_margin_db) >= 6.0
    c = res.controller
    assert c.K_I > 0 and c.N > 0


def test_pidf_integral_gain_is_the_largest_at_its_filter():
    """The free parameter is used for the largest K_I: 2 % more (same N, same crossover) fails."""
    model = cubic_lag()
    res = tune_pid(model, wc=1.0)
    c = res.controller
    P1 = model.frequency_response([1.0])[0, 0, 0]
    K_P, K_D = crossover_gains(P1, 1.0, 60.0, c.N, c.K_I)
    assert (K_P, K_D) == pytest.approx((c.K_P, c.K_D), rel=1e-6)
    K_I = 1.02 * c.K_I
    K_P, K_D = crossover_gains(P1, 1.0, 60.0, c.N, K_I)
    m = loop_margins(PidController(K_P, K_I, K_D, c.N), plant=model)
    fails = (not m.stable or m.Ms > MS_MAX or m.gain_crossover_frequencies.size != 1
             or np.any(np.abs(20 * np.log10(m.gain_margins)) < 6.0))
    assert fails


# ----------------------------------------------------------------- the paper's ten models

@pytest.mark.parametrize("cat,act", TABLE_I)
def test_tune_table_i_models(cat, act):
    model = table_i_model(cat, act)
    res = tune_pid(model)
    m = res.margins
    assert res.success, res.message
    assert m.stable and np.all(m.closed_loop_poles.real < 0)
    assert 60.0 - 1e-9 <= res.phase_margin <= 60.5
    assert abs(m.phase_margin - 60.0) <= 0.5
    assert m.Ms <= MS_MAX
    assert np.all(np.abs(20 * np.log10(m.gain_margins)) >= 6.0)
    # The crossover rule: as fast as the fastest plant pole (both categories are below 0.1 pi/dt).
    fastest = np.abs(np.linalg.eigvals(model.A)).max()
    assert res.wc_limit == pytest.approx(fastest, rel=1e-12)
    assert res.wc <= res.wc_limit * (1 + 1e-9)
    assert res.wc == pytest.approx(m.gain_crossover_frequency)


@pytest.mark.parametrize("form", ["pi", "pd", "pid"])
def test_tune_forms_on_category_i(form):
    model = table_i_model("category_I", "B")
    res = tune_pid(model, form=form)
    c = res.controller
    assert res.success and res.margins.stable
    assert res.phase_margin == pytest.approx(60.0, abs=0.5)
    assert c.form == form
    if form == "pi":
        assert c.K_D == 0 and c.K_I > 0
        # Without wc a PI keeps at least 10 % integral share at crossover (Ti <= ~10/wc).
        assert c.K_I / res.wc / abs(c.transfer([1j * res.wc])[0]) >= 0.1 - 1e-9
    elif form == "pd":
        assert c.K_I == 0 and c.K_D != 0
    else:
        assert c.N == pytest.approx(PID_FILTER_FACTOR * res.wc, rel=1e-9)


def test_crossover_limit_rule():
    assert crossover_limit(table_i_model("category_I", "B")) == pytest.approx(14.75004, rel=1e-5)
    fast = StateSpaceModel(A=[[-5000.0]], B=[[1.0]], C=[[1.0]])
    assert crossover_limit(fast) == pytest.approx(0.1 * np.pi / 1e-3)
    assert crossover_limit(fast, dt=1e-5) == pytest.approx(5000.0)
    unstable = StateSpaceModel(A=[[0, 1], [20.0, -1.0]], B=[[0], [1]], C=[[1, 0]])  # poles 4, -5
    assert crossover_limit(unstable) == pytest.approx(8.0, rel=1e-6)


def test_setpoint_weights_are_kept_and_do_not_change_the_loop():
    model = table_i_model("category_I", "O")
    a = tune_pid(model, wc=10.0)
    b = tune_pid(model, wc=10.0, b=0.5, c=0.0)
    assert (b.controller.b, b.controller.c) == (0.5, 0.0)
    assert b.controller.K_P == pytest.approx(a.controller.K_P)
    assert b.margins.phase_margin == pytest.approx(a.margins.phase_margin)
    assert b.margins.bandwidth != pytest.approx(a.margins.bandwidth)


# ----------------------------------------------------------------- PidController realization

CONTROLLERS = [
    PidController(10.57, 0.80, 0.26, 18.43),
    PidController(9.76, 0.81, -0.01, 9.51, b=0.7, c=0.3),
    PidController(2.0, 1.5, 0.0, 0.0, b=0.5, form="pi"),
    PidController(3.0, 0.0, -0.4, 40.0, c=2.0, form="pd"),
]


@pytest.mark.parametrize("ctrl", CONTROLLERS)
def test_as_lti_matches_the_formula(ctrl):
    k = ctrl.as_lti()
    assert k.input_names == ("r", "y", "aw") and k.output_names == ("u",)
    expected_states = (("x_i",) if ctrl.K_I else ()) + (("x_d",) if ctrl.K_D else ())
    assert k.state_names == expected_states
    w = np.logspace(-2, 3, 40)
    s = 1j * w
    G = k.frequency_response(w)[:, 0, :]
    C = ctrl.K_P + ctrl.K_I / s + ctrl.K_D * ctrl.N * s / (s + ctrl.N)
    Cr = ctrl.b * ctrl.K_P + ctrl.K_I / s + ctrl.c * ctrl.K_D * ctrl.N * s / (s + ctrl.N)
    np.testing.assert_allclose(G[:, 1], -C, rtol=1e-12)
    np.testing.assert_allclose(G[:, 0], Cr, rtol=1e-12)
    np.testing.assert_allclose(ctrl.transfer(s), C, rtol=1e-12)
    np.testing.assert_allclose(ctrl.reference_transfer(s), Cr, rtol=1e-12)
    # Anti-windup input: into the integrator only, with the back-calculation gain.
    np.testing.assert_allclose(G[:, 2], ctrl.anti_windup_gain / s if ctrl.K_I else 0 * s,
                               rtol=1e-12, atol=0)


@pytest.mark.parametrize("ctrl", CONTROLLERS)
def test_discrete_as_lti_equals_c2d_zoh(ctrl):
    dt = 1e-3
    kd = ctrl.as_lti(dt)
    ref = control.c2d(ctrl.as_lti().to_control(), dt, "zoh")
    assert kd.dt == dt
    np.testing.assert_allclose(kd.A, ref.A, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(kd.B, ref.B, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(kd.C, ref.C)
    np.testing.assert_allclose(kd.D, ref.D)
    w = np.logspace(-1, np.log10(np.pi / dt) - 0.01, 25)
    ours = kd.frequency_response(w)[:, 0, :]
    theirs = np.moveaxis(ref.frequency_response(w).complex, -1, 0)[:, 0, :]
    np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-12)


def test_anti_windup_default_gain():
    pid = PidController(10.57, 0.80, 0.26, 18.43)
    Ti, Td = 10.57 / 0.80, 0.26 / 10.57
    assert pid.anti_windup_gain == pytest.approx(1 / np.sqrt(Ti * Td))
    assert PidController(2.0, 0.5, 0.0, 0.0, form="pi").anti_windup_gain == pytest.approx(0.25)
    # Negative K_D: Td < 0, so Tt = Ti.
    assert PidController(9.76, 0.81, -0.01, 9.51).anti_windup_gain == pytest.approx(0.81 / 9.76)
    assert PidController(1.0, 1.0, 0.0, 0.0, aw_gain=3.0).as_lti().B[0, 2] == 3.0
    assert PidController(3.0, 0.0, 0.4, 40.0, form="pd").anti_windup_gain == 0.0


def test_as_dict_round_trip():
    pid = PidController(9.76, 0.81, -0.01, 9.51, b=0.7)
    d = pid.as_dict()
    assert d == {"form": "pidf", "K_P": 9.76, "K_I": 0.81, "K_D": -0.01, "N": 9.51, "b": 0.7,
                 "c": 1.0, "aw_gain": None}
    assert all(type(v) is float for k, v in d.items() if k not in ("form", "aw_gain"))
    assert PidController.from_dict(d) == pid
    with pytest.raises(DesignError, match="unknown PID parameter"):
        PidController.from_dict({**d, "Kp": 1.0})


@pytest.mark.parametrize("kwargs,match", [
    (dict(K_P=1, K_I=1, K_D=0.1, N=0.0), "needs a filter N > 0"),
    (dict(K_P=1, K_I=1, K_D=0.1, N=-1.0), "N must be >= 0"),
    (dict(K_P=1, K_I=1, K_D=0.1, N=10, form="pi"), "a PI has K_D = 0"),
    (dict(K_P=1, K_I=1, K_D=0.1, N=10, form="pd"), "a PD has K_I = 0"),
    (dict(K_P=1, K_I=1, K_D=0.1, N=10, form="ideal"), "must be one of"),
    (dict(K_P=float("nan"), K_I=1, K_D=0, N=0), "must be finite"),
    (dict(K_P="x", K_I=1, K_D=0, N=0), "must be a number"),
    (dict(K_P=1, K_I=1, K_D=0, N=0, aw_gain=-1), "must be >= 0"),
])
def test_controller_validation(kwargs, match):
    with pytest.raises(DesignError, match=match):
        PidController(**kwargs)


# ----------------------------------------------------------------- bad input to the tuner

@pytest.mark.parametrize("pm", [0.0, 90.0, -5.0, 120.0])
def test_phase_margin_out_of_range(pm):
    with pytest.raises(DesignError, match="phase_margin must be strictly between 0 and 90") as exc:
        tune_pid(cubic_lag(), phase_margin=pm)
    assert exc.value.field == "phase_margin"


@pytest.mark.parametrize("wc", [-1.0, 0.0])
def test_nonpositive_crossover(wc):
    with pytest.raises(DesignError, match="crossover frequency wc must be positive") as exc:
        tune_pid(cubic_lag(), wc=wc)
    assert exc.value.field == "wc"


def test_no_input_output_path():
    # B drives state 1 only, C reads state 2 only, and nothing couples them.
    model = StateSpaceModel(A=[[-1.0, 0.0], [0.0, -2.0]], B=[[1.0], [0.0]], C=[[0.0, 1.0]])
    with pytest.raises(DesignError, match="no input-output path"):
        tune_pid(model)


def test_bad_form_and_model():
    with pytest.raises(DesignError, match="form must be one of"):
        tune_pid(cubic_lag(), form="pidd")
    with pytest.raises(DesignError, match="continuous-time"):
        tune_pid(cubic_lag().replace(dt=0.01))
    with pytest.raises(DesignError, match="single-input single-output"):
        tune_pid(StateSpaceModel(A=[[-1.0]], B=[[1.0, 1.0]], C=[[1.0]]))


def test_unreachable_target_reports_best_margin():
    # At 5 rad/s the cubic lag has -236 deg of phase; a PIDF cannot add 116 deg of lead.
    with pytest.raises(DesignError, match=r"no PIDF reaches a 60 deg phase margin.*"
                                          r"best phase margin found (\d+\.\d+) deg") as exc:
        tune_pid(cubic_lag(), wc=5.0)
    best = float(exc.value.message.split("best phase margin found ")[1].split(" ")[0])
    assert 0 < best < 60
    # ... and the margin reported is reachable.
    res = tune_pid(cubic_lag(), phase_margin=best, wc=5.0)
    assert res.phase_margin == pytest.approx(best, abs=1e-6)


def test_unreachable_for_a_pi_at_all():
    with pytest.raises(DesignError, match="no phase margin between 0 and 90 deg is reachable"):
        tune_pid(cubic_lag(), wc=5.0, form="pi")


def test_requested_crossover_must_be_below_nyquist():
    model = companion(0.0006, -14.75, 0.099, 11.36)
    with pytest.raises(DesignError, match=r"wc = 1e\+09 rad/s is not below the Nyquist frequency "
                                          r"pi/dt = 3142 rad/s"):
        tune_pid(model, wc=1e9)
    with pytest.raises(DesignError, match=r"Nyquist frequency pi/dt = 31.42 rad/s"):
        tune_pid(model, wc=40.0, dt=0.1)
    with pytest.raises(DesignError, match="dt must be a positive sample time"):
        tune_pid(model, dt=0.0)
