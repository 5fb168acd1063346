"""Design numerics against independent python-control / scipy computations and the paper;
the controllers' default sample time."""

import control
import numpy as np
import pytest
import yaml

from atbmw_tool.synthesis import DesignConfig, KalmanWeights, LowPassFilter, LqiWeights, UieWeights, design_uie_lqg
from atbmw_tool.analysis import closed_loop
from atbmw_tool.synthesis.lqi import augment_integral, feedforward_gain
from atbmw_tool.errors import DesignError, DesignFailure
from atbmw_tool.io import load
from atbmw_tool.models import StateSpaceModel

from .conftest import PAPER, companion


def random_plant(rng, n, unstable):
    """A random controllable/observable SISO plant with n states and no zero near s = 0."""
    while True:
        A = rng.normal(size=(n, n))
        ev = np.linalg.eigvals(A)
        if unstable != bool(np.any(ev.real > 0.05)):
            continue
        if np.min(np.abs(ev.real)) < 0.05:
            continue
        B = rng.normal(size=(n, 1))
        C = rng.normal(size=(1, n))
        ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(n)])
        obsv = np.vstack([C @ np.linalg.matrix_power(A, k) for k in range(n)])
        if np.linalg.cond(ctrb) > 1e4 or np.linalg.cond(obsv) > 1e4:
            continue
        sys = control.ss(A, B, C, 0)
        z = control.zeros(sys)
        if z.size and np.min(np.abs(z.real)) < 0.05:
            continue
        return StateSpaceModel(A=A, B=B, C=C)


def random_design(rng, n, unstable):
    """A random plant, weights and design; redraws plants whose UIE loop (D_3 of A.12) is unstable."""
    for _ in range(50):
        model = random_plant(rng, n, unstable)
        cfg = random_config(rng, n)
        try:
            return model, cfg, design_uie_lqg(model, cfg)
        except DesignFailure as exc:
            assert "closed loop is unstable" in exc.message or "not Hurwitz" in exc.message
    raise AssertionError("no stabilizable random design found")


def random_config(rng, n):
    q = list(rng.uniform(0.5, 20, n)) + [float(rng.uniform(0.1, 5))]
    return DesignConfig(lqi=LqiWeights(q=q, r=float(rng.uniform(0.5, 2))),
                        kalman=KalmanWeights(qn=list(rng.uniform(1, 100, n)), rn=float(rng.uniform(0.5, 2))),
                        uie=UieWeights(qd=float(10 ** rng.uniform(1, 4)), rd=1.0, tau=0.01))


CASES = [(n, unstable, seed) for n in (2, 3, 4) for unstable in (False, True) for seed in range(4)]


@pytest.mark.parametrize("n,unstable,seed", CASES)
def test_design_matches_python_control(n, unstable, seed):
    """24 random plants: lqr on the augmented pair (sign mapped), lqe and the dual lqr."""
    rng = np.random.default_rng(1000 * n + 10 * seed + unstable)
    model, cfg, ctrl = random_design(rng, n, unstable)
    A, B, C = model.A, model.B, model.C
    w = cfg.resolve(A, B, C)

    # python-control's integral action integrates +C x: augment with +C, then K_w flips sign.
    A_plus = np.block([[A, np.zeros((n, 1))], [C, np.zeros((1, 1))]])
    B_plus = np.vstack([B, [[0.0]]])
    K, _, _ = control.lqr(A_plus, B_plus, w.Q, w.R)
    np.testing.assert_allclose(ctrl.gains.K_x, K[:, :n], rtol=1e-8)
    np.testing.assert_allclose(ctrl.gains.K_w, -K[:, n:], rtol=1e-8)

    K_r = -1.0 / (C @ np.linalg.inv(A - B @ K[:, :n]) @ B)
    np.testing.assert_allclose(ctrl.gains.K_r, K_r, rtol=1e-8)

    L, _, _ = control.lqe(A, np.eye(n), C, w.Qn, w.Rn)
    np.testing.assert_allclose(ctrl.gains.L, L, rtol=1e-8)

    K_v, _, _ = control.lqr((A - L @ C).T, C.T, w.Qd, w.Rd)
    np.testing.assert_allclose(ctrl.gains.K_d, np.linalg.pinv(B) @ K_v.T, rtol=1e-8)


@pytest.mark.parametrize("n,unstable,seed", CASES[::3])
def test_closed_loop_poles_are_the_a12_factors(n, unstable, seed):
    """Nominal closed-loop poles = eig(A11) U eig(A22) of (A.11), and python-control's feedback."""
    rng = np.random.default_rng(1000 * n + 10 * seed + unstable)
    model, _, ctrl = random_design(rng, n, unstable)
    g = ctrl.gains
    A, B, C = model.A, model.B, model.C
    f = ctrl.filter
    A11 = np.block([[A - B @ g.K_x, -B @ g.K_w], [-C, np.zeros((1, 1))]])
    A22 = np.block([[A - g.L @ C - B @ g.K_d @ C, -B @ f.C_f],
                    [f.B_f @ g.K_d @ C, f.A_f + f.B_f @ f.C_f]])
    expected = np.sort_complex(np.concatenate([np.linalg.eigvals(A11), np.linalg.eigvals(A22)]))
    np.testing.assert_allclose(np.sort_complex(ctrl.checks.closed_loop_poles), expected,
                               rtol=1e-6, atol=1e-8)
    # Independent interconnection: u = K(r, y) output 0, plant in positive feedback on y.
    K = ctrl.to_control()
    P = model.to_control()
    cl = control.feedback(P * K[0, 1], 1, sign=+1)
    np.testing.assert_allclose(np.sort_complex(control.poles(cl)), expected, rtol=1e-6, atol=1e-6)


def test_controller_output_equations():
    """u = u_c - d_e_hat and the controller's steady state tracks r with zero error."""
    ctrl = design_uie_lqg(companion(0.0006, -14.75, 0.099, 11.36))
    k = ctrl.as_lti()
    np.testing.assert_allclose(k.C[0], k.C[1] - k.C[2])
    np.testing.assert_allclose(k.D[0], k.D[1] - k.D[2])
    cl = closed_loop(ctrl, ctrl.nominal_model)
    dc = -cl.C @ np.linalg.solve(cl.A, cl.B) + cl.D
    assert dc[0, 0] == pytest.approx(1.0, abs=1e-9)  # y/r
    assert dc[3, 0] == pytest.approx(0.0, abs=1e-9)  # d_e_hat is 0 without mismatch


def test_discretized_controller_is_blockwise_zoh():
    """Observer = ZOH model of the plant; integrator and filter exact for held inputs."""
    ctrl = design_uie_lqg(companion(0.0455, -23.65, 0.032, 19.11))
    dt = 1e-3
    kd = ctrl.as_lti(dt=dt)
    m, g = ctrl.nominal_model, ctrl.gains
    P = control.c2d(m.to_control(), dt, method="zoh")
    Gam = control.c2d(control.ss(m.A, np.eye(2), np.eye(2), 0), dt, method="zoh").B
    np.testing.assert_allclose(kd.A[:2, :2], P.A - P.B @ g.K_x - Gam @ g.L @ m.C, rtol=1e-10)
    np.testing.assert_allclose(kd.B[:2, 1:2], Gam @ g.L, rtol=1e-10)
    assert kd.A[2, 2] == 1.0 and kd.B[2, 0] == dt and kd.B[2, 1] == -dt
    # filter integrator stays exact: x_f+ = x_f + (1 - exp(-dt/tau)) K_d e_y
    assert kd.A[3, 3] == pytest.approx(1.0, abs=1e-14)
    tau = ctrl.filter.tau
    assert kd.B[3, 1] == pytest.approx((1 - np.exp(-dt / tau)) * g.K_d[0, 0], rel=1e-12)
    assert kd.dt == dt
    # and it converges to the continuous controller's frequency response as dt -> 0
    w = np.array([0.1, 1.0, 10.0])
    cont = ctrl.as_lti().frequency_response(w)
    errs = [np.abs(ctrl.as_lti(dt=h).frequency_response(w) - cont).max() for h in (1e-3, 1e-4)]
    assert errs[1] < 0.2 * errs[0]


def test_plain_lqg_drops_filter_states():
    ctrl = design_uie_lqg(companion(0.0455, -23.65, 0.032, 19.11))
    lqg = ctrl.without_uie()
    assert lqg.kind == "lqg" and ctrl.kind == "uie_lqg"
    assert lqg.as_lti().A.shape == (3, 3)
    assert ctrl.as_lti().A.shape == (4, 4)
    assert np.all(np.linalg.eigvals(closed_loop(lqg, lqg.nominal_model).A).real < 0)


@pytest.mark.parametrize("n,unstable,seed", CASES[::4])
def test_a_plain_lqg_is_designed_with_its_own_checks(n, unstable, seed):
    """``uie=False``: the UIE design's LQI and Kalman gains, K_d = 0, and the checks of the LQG
    itself -- its closed-loop poles eig(A11) U eig(A - L C) (the separation principle) and
    python-control's feedback of the same loop, no UIE residual."""
    rng = np.random.default_rng(1000 * n + 10 * seed + unstable)
    model, cfg, ctrl = random_design(rng, n, unstable)
    lqg = design_uie_lqg(model, cfg, uie=False)
    assert lqg.kind == "lqg" and np.all(lqg.gains.K_d == 0)
    for name in ("K_x", "K_w", "K_r", "L"):
        np.testing.assert_array_equal(getattr(lqg.gains, name), getattr(ctrl.gains, name))
    g, A, B, C = lqg.gains, model.A, model.B, model.C
    A11 = np.block([[A - B @ g.K_x, -B @ g.K_w], [-C, np.zeros((1, 1))]])
    expected = np.sort_complex(np.concatenate([np.linalg.eigvals(A11),
                                               np.linalg.eigvals(A - g.L @ C)]))
    np.testing.assert_allclose(np.sort_complex(lqg.checks.closed_loop_poles), expected,
                               rtol=1e-6, atol=1e-8)
    cl = control.feedback(model.to_control() * lqg.to_control()[0, 1], 1, sign=+1)
    np.testing.assert_allclose(np.sort_complex(control.poles(cl)), expected, rtol=1e-6, atol=1e-6)
    assert set(lqg.checks.riccati_residuals) == {"lqi", "kalman"}


def test_feedforward_closed_form():
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    K_x = np.array([[4.0, 1.0]])
    # A - B K_x = [[0, 1], [-6, -4]] -> C (A-BK)^-1 B = -1/6
    assert feedforward_gain(A, B, C, K_x)[0, 0] == pytest.approx(6.0)


def test_augmentation_sign_convention():
    A_a, B_a = augment_integral(np.zeros((2, 2)), np.ones((2, 1)), np.array([[1.0, 0.0]]))
    assert A_a[2, 0] == -1.0 and B_a[2, 0] == 0.0


def test_k_w_negative_for_paper_models():
    for act in "BLMNO":
        ctrl = design_uie_lqg(load(PAPER / "models" / f"{act}_catI.yaml"),
                              load(PAPER / "configs" / f"table_II_{act}.yaml"))
        assert ctrl.gains.K_w[0, 0] < 0


PUBLISHED = yaml.safe_load((PAPER / "published.yaml").read_text())


@pytest.mark.parametrize("table,cat", [("II", "I"), ("V", "II")])
@pytest.mark.parametrize("act", "BLMNO")
def test_paper_gain_tables_regenerate(table, cat, act):
    ctrl = design_uie_lqg(load(PAPER / "models" / f"{act}_cat{cat}.yaml"),
                          load(PAPER / "configs" / f"table_{table}_{act}.yaml"))
    g = ctrl.gains.as_dict()
    p = PUBLISHED[f"table_{table}"][act]
    np.testing.assert_allclose(g["K_x"], p["K_x"], atol=0.011, rtol=0)
    np.testing.assert_allclose(g["L"], p["L"], atol=0.011, rtol=0)
    assert g["K_w"] == pytest.approx(p["K_w"], abs=0.011)
    assert g["K_r"] == pytest.approx(p["K_r"], abs=0.011)
    assert g["K_d"] == pytest.approx(p["K_d"], rel=0.005)
    # The stiff UIE equation is checked, not trusted.
    assert max(ctrl.checks.riccati_residuals.values()) < 1e-12
    assert np.all(ctrl.checks.estimator_poles.real < 0)
    assert ctrl.checks.nominal_stable


def test_first_order_filter_structure():
    f = LowPassFilter.first_order(0.01)
    assert (f.A_f + f.B_f @ f.C_f)[0, 0] == 0.0
    assert f.dcgain() == pytest.approx(1.0)
    with pytest.raises(DesignError, match="tau must be a positive"):
        LowPassFilter.first_order(0.0)
    with pytest.raises(DesignError, match="stable"):
        LowPassFilter(A_f=[[1.0]], B_f=[[1.0]], C_f=[[1.0]])


def test_design_rejects_violated_assumptions():
    # Uncontrollable: B only excites a stable decoupled mode.
    m = StateSpaceModel(A=np.diag([-1.0, -2.0]), B=[[1.0], [0.0]], C=[[1.0, 1.0]])
    with pytest.raises(DesignError, match="not controllable"):
        design_uie_lqg(m)
    m = StateSpaceModel(A=np.diag([-1.0, -2.0]), B=[[1.0], [1.0]], C=[[1.0, 0.0]])
    with pytest.raises(DesignError, match="not observable"):
        design_uie_lqg(m)
    # Zero at s = 0 (differentiator-like numerator): integral action impossible.
    m = StateSpaceModel(A=[[0.0, 1.0], [-2.0, -3.0]], B=[[1.0], [-3.0]], C=[[1.0, 0.0]])
    # numerator: b1 s + (b2 - a22 b1) = s + 0 -> zero at 0
    with pytest.raises(DesignError, match="imaginary axis"):
        design_uie_lqg(m)
    with pytest.raises(DesignError, match="single-input single-output"):
        design_uie_lqg(StateSpaceModel(A=-np.eye(2), B=np.eye(2), C=[[1.0, 0.0]]))
    with pytest.raises(DesignError, match="continuous-time"):
        design_uie_lqg(companion(0.0, -1.0, 0.0, 1.0, dt=0.01))


@pytest.mark.parametrize("cfg,match", [
    (DesignConfig(lqi=LqiWeights(r=0.0)), "lqi.r: must be positive definite"),
    (DesignConfig(lqi=LqiWeights(q=[1.0, -1.0, 1.0])), "lqi.q: must be positive semi-definite"),
    (DesignConfig(kalman=KalmanWeights(qn=-5.0)), "kalman.qn"),
    (DesignConfig(uie=UieWeights(qd=0.0)), "uie.qd: must be positive definite"),
    (DesignConfig(lqi=LqiWeights(q=[1.0, 1.0])), "needs 3 entries"),
])
def test_design_rejects_bad_weights(cfg, match):
    with pytest.raises(DesignError, match=match):
        design_uie_lqg(companion(0.0455, -23.65, 0.032, 19.11), cfg)


def test_ragged_weight_is_a_design_error():
    with pytest.raises(DesignError, match=r"lqi.q must be a number, a list of numbers or a rectangular"):
        LqiWeights(q=[[1.0, 0.0, 0.0], [0.0, 1.0], [0.0, 0.0, 1.0]])
    with pytest.raises(DesignError, match=r"uie.qd must be"):
        UieWeights(qd="big")


def test_full_matrix_weights_equal_diagonal():
    m = companion(0.0455, -23.65, 0.032, 19.11)
    a = design_uie_lqg(m, DesignConfig(lqi=LqiWeights(q=[210, 0, 9e-4]),
                                       kalman=KalmanWeights(qn=5e4), uie=UieWeights(qd=1e9)))
    b = design_uie_lqg(m, DesignConfig(lqi=LqiWeights(q=np.diag([210, 0, 9e-4]).tolist()),
                                       kalman=KalmanWeights(qn=[[5e4, 0], [0, 5e4]]),
                                       uie=UieWeights(qd=[1e9, 1e9])))
    for k in ("K_x", "K_w", "K_r", "L", "K_d"):
        np.testing.assert_allclose(getattr(a.gains, k), getattr(b.gains, k), rtol=1e-12)


def test_dataclasses_have_dt():
    from atbmw_tool.synthesis.controller import UieLqgController
    from atbmw_tool.synthesis.pid import PidController

    assert PidController(K_P=1.0, K_I=0.0, K_D=0.0, N=0.0).dt == 0.001
    assert UieLqgController.__dataclass_fields__["dt"].default == 0.001
