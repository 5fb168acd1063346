"""The default design does not depend on the state coordinates nor the output unit.

Three minimal realizations (companion form, the paper's (y, v) form with a zero, and a
random similarity transform) x two output units (mm and m) must give the same closed
loop r -> y and the same loop transfer broken at the plant input, with the default
config. Explicit paper configs keep pinv(B) and stay coordinate-dependent (documented).
"""

import numpy as np
import pytest

from atbmw_tool.synthesis import DesignConfig, UieWeights, design_uie_lqg
from atbmw_tool.analysis.margins import loop_margins
from atbmw_tool.lti.freqresp import siso_response
from atbmw_tool.analysis.robustness import closed_loop
from atbmw_tool.models import Signal, StateSpaceModel

# G(s) = (0.099 s + 12.82) / (s^2 + 14.75 s - 0.0006): paper actuator B, Category I, in mm/V.
A0 = np.array([[0.0, 1.0], [0.0006, -14.75]])
B0 = np.array([[0.099], [11.36]])
C0 = np.array([[1.0, 0.0]])


def realizations():
    num1 = B0[0, 0]
    num0 = B0[1, 0] + 14.75 * B0[0, 0]
    # Controllable canonical form of the same transfer function.
    Ac = np.array([[0.0, 1.0], [0.0006, -14.75]])
    Bc = np.array([[0.0], [1.0]])
    Cc = np.array([[num0, num1]])
    T = np.array([[2.0, -0.7], [0.3, 5.0]])  # an arbitrary well-conditioned similarity
    Ti = np.linalg.inv(T)
    return {"paper (y, v)": (A0, B0, C0), "canonical": (Ac, Bc, Cc),
            "transformed": (Ti @ A0 @ T, Ti @ B0, C0 @ T)}


def model(A, B, C, unit):
    scale = {"mm": 1.0, "m": 1e-3}[unit]
    return StateSpaceModel(A=A, B=B, C=scale * C, input=Signal("voltage", "V"),
                           output=Signal("displacement", unit))


def responses(ctrl, plant, w):
    cl = closed_loop(ctrl, plant)
    T = siso_response(cl.A, cl.B, cl.C[0:1], cl.D[0:1], 1j * w)
    from atbmw_tool.analysis.margins import _build_loop

    loop = _build_loop(ctrl, plant)
    return T, loop(w)


W = np.logspace(-3, 4, 300)


def test_three_realizations_two_units_give_one_loop():
    ref = None
    for name, (A, B, C) in realizations().items():
        for unit in ("mm", "m"):
            plant = model(A, B, C, unit)
            ctrl = design_uie_lqg(plant)
            assert ctrl.config.uie.resolved_projection == "invariant"
            T, L = responses(ctrl, plant, W)
            m = loop_margins(ctrl, plant=plant)
            if ref is None:
                ref = (T, L, m, ctrl)
                assert m.stable and np.all(np.isfinite(T))
                continue
            np.testing.assert_allclose(T, ref[0], rtol=1e-6, atol=1e-9, err_msg=f"{name} {unit}")
            np.testing.assert_allclose(L, ref[1], rtol=1e-6, atol=1e-9, err_msg=f"{name} {unit}")
            assert m.phase_margin == pytest.approx(ref[2].phase_margin, abs=1e-4)
            assert m.Ms == pytest.approx(ref[2].Ms, rel=1e-6)
            assert m.bandwidth == pytest.approx(ref[2].bandwidth, rel=1e-6)
            # Gains in output units scale with the unit; K_d is realization-independent.
            k = {"mm": 1.0, "m": 1e3}[unit]
            assert ctrl.gains.K_d[0, 0] == pytest.approx(k * ref[3].gains.K_d[0, 0], rel=1e-6)
            assert ctrl.gains.K_w[0, 0] == pytest.approx(k * ref[3].gains.K_w[0, 0], rel=1e-6)


def test_pinv_is_coordinate_dependent_and_selectable():
    """The paper's K_d = pinv(B) K_v' changes with the realization; the option selects it."""
    T = np.array([[1.0, 0.0], [40.0, 0.02]])  # strongly distorting coordinates
    Ti = np.linalg.inv(T)
    reals = {"paper (y, v)": (A0, B0, C0), "transformed": (Ti @ A0 @ T, Ti @ B0, C0 @ T)}
    kd = {}
    for name in reals:
        plant = model(*reals[name], "mm")
        for proj in ("pinv", "invariant"):
            cfg = DesignConfig(uie=UieWeights(projection=proj, qd_ratio=1e3))
            kd[name, proj] = design_uie_lqg(plant, cfg).gains.K_d[0, 0]
    assert kd["paper (y, v)", "invariant"] == pytest.approx(kd["transformed", "invariant"], rel=1e-7)
    assert abs(kd["paper (y, v)", "pinv"] - kd["transformed", "pinv"]) > 0.01 * abs(
        kd["paper (y, v)", "pinv"])


def test_explicit_paper_config_keeps_pinv(paper_dir):
    from atbmw_tool.io.convert import load

    cfg = load(paper_dir / "configs" / "table_II_B.yaml")
    assert cfg.uie.resolved_projection == "pinv"
    ctrl = design_uie_lqg(load(paper_dir / "models" / "B_catI.yaml"), cfg)
    # Table II, actuator B (paper): K_d printed to 0.5 % by design-weights.md.
    w = cfg.resolve(A0, B0, C0)
    assert w.G.shape == (2, 2) and ctrl.gains.L[0, 0] == pytest.approx(223.6, abs=0.05)
