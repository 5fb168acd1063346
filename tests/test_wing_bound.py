"""The centralized MIMO LQG bound of a wing, against python-control, scipy and numpy loops."""

import control
import numpy as np
import pytest
from scipy.signal import cont2discrete

from atbmw_tool.errors import DesignError
from atbmw_tool.lti.systems import LTISystem
from atbmw_tool.models import StateSpaceModel
from atbmw_tool.synthesis.config import DesignConfig
from atbmw_tool.synthesis.controller import design_uie_lqg
from atbmw_tool.wing.bound import design_centralized

DT = 1e-3
#: three actuators b2 / (s (s + a)) mm/V and the strut stiffness matrix coupling them
POLES, GAINS = (50.0, 40.0, 65.0), (2000.0, 1500.0, 2600.0)
KC = np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 2.0]])


def coupled(alpha=0.15, poles=POLES, gains=GAINS):
    """The three actuators in feedback through ``alpha K_c``, strokes then their mean."""
    n = 2 * len(poles)
    A, B, C = np.zeros((n, n)), np.zeros((n, 3)), np.zeros((3, n))
    for i, (a, b) in enumerate(zip(poles, gains)):
        A[2 * i, 2 * i + 1], A[2 * i + 1, 2 * i + 1] = 1.0, -a
        B[2 * i + 1, i], C[i, 2 * i] = b, 1.0
    A = A - B @ (alpha * KC) @ C
    Cf = np.vstack([C, C.mean(axis=0)])
    return LTISystem(A, B, Cf, np.zeros((4, 3)), None, ("u.s1", "u.s2", "u.s3"),
                     ("s1", "s2", "s3", "profile.tip.dy"), tuple(f"x{i}" for i in range(n)))


def bryson(A, B, C, q=0.25, ratio=0.1, noise=1000.0):
    """The documented weights, computed here from the resolvent."""
    w0 = np.abs(np.linalg.eigvals(A)).max()
    G = C @ np.linalg.solve(1j * w0 * np.eye(A.shape[0]) - A, B)
    S = np.diag(q / np.abs(np.diag(G)) ** 2)
    n, N = B.shape
    Q = np.block([[C.T @ S @ C, np.zeros((n, N))], [np.zeros((N, n)), (ratio * w0) ** 2 * S]])
    return w0, Q, np.eye(N), B @ (noise * np.diag(1 / np.abs(np.diag(G)) ** 2)) @ B.T


def rel(a, b):
    return np.linalg.norm(np.asarray(a) - b) / np.linalg.norm(b)


def servo(plant, k):
    """The loop ``r -> strokes`` with aw = 0, by python-control's interconnect (which
    takes no dots in signal names)."""
    N = plant.B.shape[1]
    P = control.ss(plant.A, plant.B, plant.C[:N], plant.D[:N], k.dt or 0,
                   inputs=[f"u_{i}" for i in range(1, N + 1)],
                   outputs=[f"y_{i}" for i in range(1, N + 1)])
    K = control.ss(k.A, k.B[:, :2 * N], k.C, k.D[:, :2 * N], k.dt or 0,
                   inputs=[s.replace(".", "_") for s in k.input_names[:2 * N]],
                   outputs=[s.replace(".", "_") for s in k.output_names])
    return control.interconnect([P, K], inplist=[f"r_{i}" for i in range(1, N + 1)],
                                outlist=[f"y_{i}" for i in range(1, N + 1)])


def zoh_plant(plant):
    Ad, Bd, *_ = cont2discrete((plant.A, plant.B, plant.C, plant.D), DT, method="zoh")
    return LTISystem(Ad, Bd, plant.C, plant.D, DT, plant.input_names, plant.output_names,
                     plant.state_names)


def test_gains_match_python_control_lqr_and_lqe():
    plant = coupled()
    ctrl = design_centralized(plant, dt=DT)
    A, B, C = plant.A, plant.B, plant.C[:3]
    n = A.shape[0]
    _, Q, R, W = bryson(A, B, C)
    # python-control's integral state integrates +C x: the same cost, K_w of opposite sign
    A_plus = np.block([[A, np.zeros((n, 3))], [C, np.zeros((3, 3))]])
    K, _, _ = control.lqr(A_plus, np.vstack([B, np.zeros((3, 3))]), Q, R)
    assert rel(ctrl.K_x, K[:, :n]) < 1e-8
    assert rel(ctrl.K_w, -K[:, n:]) < 1e-8
    assert np.all(np.diag(ctrl.K_w) < 0)
    K_r = -np.linalg.inv(C @ np.linalg.solve(A - B @ K[:, :n], B))
    assert rel(ctrl.K_r, K_r) < 1e-8
    L, _, _ = control.lqe(A, np.eye(n), C, W, np.eye(3))
    assert rel(ctrl.L, L) < 1e-8
    assert ctrl.channel_names == ("s1", "s2", "s3") and ctrl.C.shape == (3, n)
    assert np.abs(ctrl.K_x).max() > 0 and np.abs(ctrl.K_w - np.diag(np.diag(ctrl.K_w))).max() > 1e-3


def test_continuous_loop_is_stable_with_unit_dc_gain():
    plant = coupled()
    cl = servo(plant, design_centralized(plant, dt=DT).as_lti(None))
    assert np.linalg.eigvals(cl.A).real.max() < -1e-3
    dc = cl.D - cl.C @ np.linalg.solve(cl.A, cl.B)
    np.testing.assert_allclose(dc, np.eye(3), atol=1e-9)


def test_discrete_loop_is_stable_with_unit_dc_gain_and_tracks_a_step():
    plant = coupled()
    k = design_centralized(plant, dt=DT).as_lti(DT)
    pd = zoh_plant(plant)
    cl = servo(pd, k)
    assert np.abs(np.linalg.eigvals(cl.A)).max() < 1 - 1e-4
    dc = cl.D + cl.C @ np.linalg.solve(np.eye(cl.A.shape[0]) - cl.A, cl.B)
    np.testing.assert_allclose(dc, np.eye(3), atol=1e-9)
    r = np.array([1.0, -0.5, 0.3])
    x, xk = np.zeros(pd.A.shape[0]), np.zeros(k.A.shape[0])
    for _ in range(2000):
        y = pd.C[:3] @ x
        v = np.concatenate([r, y, np.zeros(3)])
        u = k.C @ xk + k.D @ v
        xk, x = k.A @ xk + k.B @ v, pd.A @ x + pd.B @ u
    np.testing.assert_allclose(pd.C[:3] @ x, r, atol=1e-3)
    assert abs(float(pd.C[3] @ x) - r.mean()) < 1e-3  # the profile output follows


def test_saturated_loop_keeps_the_observer_exact_and_settles():
    """Fed ``aw = u_s - u``, the observer of the ZOH plant stays on the plant's state."""
    plant = coupled()
    ctrl = design_centralized(plant, dt=DT, u_limits=(-0.4, 0.4))
    k, pd = ctrl.as_lti(DT), zoh_plant(plant)
    assert ctrl.u_limits == ((-0.4, 0.4),) * 3
    np.testing.assert_allclose(k.B[-3:, -3:], DT * np.linalg.inv(ctrl.K_r), rtol=1e-12)
    r = np.array([1.0, -0.5, 0.3])
    x, xk, clipped = np.zeros(pd.A.shape[0]), np.zeros(k.A.shape[0]), 0
    for _ in range(3000):
        y = pd.C[:3] @ x
        u = k.C @ xk + k.D @ np.concatenate([r, y, np.zeros(3)])
        u_s = np.clip(u, -0.4, 0.4)
        clipped += np.any(u_s != u)
        xk = k.A @ xk + k.B @ np.concatenate([r, y, u_s - u])
        x = pd.A @ x + pd.B @ u_s
        assert np.abs(xk[:6] - x).max() < 1e-9 * max(1.0, np.abs(x).max())
    assert clipped > 10
    np.testing.assert_allclose(pd.C[:3] @ x, r, atol=1e-3)


def test_uncoupled_design_is_the_siso_lqg_per_channel():
    plant = coupled(alpha=0.0, poles=(50.0,) * 3)
    ctrl = design_centralized(plant, dt=DT)
    big = ctrl.as_lti(DT).frequency_response([0.7, 30.0])
    for i, b in enumerate(GAINS):
        siso = design_uie_lqg(StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [b]], C=[[1, 0]]),
                              DesignConfig(frequency=50.0), uie=False)
        ref = siso.as_lti(DT).frequency_response([0.7, 30.0])[:, 0, :]  # u from (r, y, aw)
        np.testing.assert_allclose(big[:, i, [i, 3 + i, 6 + i]], ref, rtol=1e-7)
        assert float(ctrl.K_w[i, i]) == pytest.approx(float(siso.gains.K_w[0, 0]), rel=1e-8)
        off = np.delete(big[:, i, :], [i, 3 + i, 6 + i], axis=1)
        assert np.abs(off).max() < 1e-9 * np.abs(ref).max()


@pytest.mark.parametrize("change, match", [
    (dict(dt=0.0), r"dt must be a positive number"),
    (dict(plant="discrete"), r"plant must be continuous"),
    (dict(plant="short C"), r"plant\.C must have n = 6 columns and at least N = 3 rows"),
    (dict(plant="feedthrough"), r"plant\.D must be 4x3 and zero on the strokes"),
    (dict(plant="non-square A"), r"plant\.A must be square"),
    (dict(q_output=[1.0, -1.0, 1.0]), r"q_output must be a positive number or 3"),
    (dict(noise_ratio=0), r"noise_ratio must be a positive number"),
    (dict(u_limits=(1, -1)), r"u_limits must be one \(lo, hi\) or 3"),
    (dict(frequency=-2.0), r"frequency must be a positive number"),
])
def test_bad_input_raises_design_error(change, match):
    from dataclasses import replace

    plant = coupled()
    variants = {"discrete": replace(plant, dt=DT),
                "short C": replace(plant, C=plant.C[:2], D=plant.D[:2],
                                   output_names=plant.output_names[:2]),
                "feedthrough": replace(plant, D=np.ones((4, 3))),
                "non-square A": type("P", (), dict(A=np.zeros((6, 5)), B=plant.B, C=plant.C,
                                                    D=plant.D, dt=None))()}
    kwargs = dict(dt=DT) | change
    target = variants.get(kwargs.pop("plant", None), plant)
    with pytest.raises(DesignError, match=match):
        design_centralized(target, **kwargs)
