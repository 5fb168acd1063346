"""Case 2 figures of the wind-tunnel scenario: analogues of the paper's Figs 10 to 13.

* ``fig10_case2_load.png``: the quasi-steady lift coefficient and the load on actuator B;
* ``fig11_case2_test_A.png``, ``fig12_case2_test_B.png``, ``fig13_case2_test_C.png``: B's tracking
  under Tests A, B and C, Group 1 (no wind) and Group 2 (wind) both visible, their errors and
  the wind's effect ``y_II - y_I``. The three figures share their y-limits panel by panel, so
  the tenfold gap between the UIE-LQG tests (A, B) and the PID (C) shows.

The report's wind-tunnel section reads the runs the paper stage ``wind-tunnel`` writes
(``runs/wind_tunnel_case2_B_test_<X>_group_<g>.parquet``) and the scenario spec, and passes
their signals here. Colours follow `visual`: one per test's controller; Group 1 is drawn
like a Category I run (solid, wide and light underneath) and Group 2 like Category II (dashed).
"""

from __future__ import annotations

import numpy as np

from .figures import envelope, report_style, save_column
from .visual import CATEGORY_STYLES, NEUTRAL_COLOUR, REFERENCE_COLOUR, data_line, ref_hline, ref_line

__all__ = ["CASE2_RUN", "FIGURE_NAMES", "FIGURE_CAPTIONS", "TEST_CONTROLLERS", "case2_load_figure",
           "case2_test_figure", "shared_limits"]

#: File name of a Case 2 run of actuator B, by test and group.
CASE2_RUN = "wind_tunnel_case2_B_test_{test}_group_{group}.parquet"
#: The figures, in the paper's order.
FIGURE_NAMES = ("fig10_case2_load.png", "fig11_case2_test_A.png", "fig12_case2_test_B.png",
                "fig13_case2_test_C.png")
#: What each figure shows.
FIGURE_CAPTIONS = {
    FIGURE_NAMES[0]: "Case 2 (Fig. 10): the quasi-steady lift coefficient and the load it puts "
                     "on actuator B while B moves out to 6 mm and back and N and O flap.",
    FIGURE_NAMES[1]: "Case 2, Test A (Fig. 11): B tracking with the UIE-LQG of Table II, without "
                     "and with wind, the errors and the wind's effect y_II - y_I.",
    FIGURE_NAMES[2]: "Case 2, Test B (Fig. 12): the same with the UIE-LQG of Table V (wing "
                     "dynamics), on the y-limits of Figs. 11 and 13.",
    FIGURE_NAMES[3]: "Case 2, Test C (Fig. 13): the same with the PID of Table VI's printed "
                     "gains, on the y-limits of Figs. 11 and 12.",
}
#: The controller of each test: (kind, label), as the paper stage names them.
TEST_CONTROLLERS = {"A": ("uie_lqg", "UIE-LQG (Table II)"), "B": ("uie_lqg", "UIE-LQG (Table V)"),
                    "C": ("pid", "PID (Table VI, printed gains)")}
_TITLES = {"A": "Test A: UIE-LQG of Table II (actuator dynamics)",
           "B": "Test B: UIE-LQG of Table V (wing dynamics)",
           "C": "Test C: PID of Table VI (printed gains)"}


def shared_limits(tests: dict) -> dict:
    """Panel y-limits shared by Figs. 11-13: ``{"y": (lo, hi), "e": ..., "d": ...}``.

    ``tests`` maps a test to ``(t, r, y1, y2)``; the error panels are symmetric about 0.
    """
    ys = np.concatenate([np.concatenate([r, y1, y2]) for _, r, y1, y2 in tests.values()])
    e = max(float(np.max(np.abs(np.concatenate([y1 - r, y2 - r])))) for _, r, y1, y2 in tests.values())
    d = max(float(np.max(np.abs(y2 - y1))) for _, _, y1, y2 in tests.values())
    pad = 0.05 * float(np.ptp(ys) or 1.0)
    return {"y": (float(ys.min()) - pad, float(ys.max()) + pad), "e": (-1.1 * e, 1.1 * e),
            "d": (-1.1 * d, 1.1 * d)}


def case2_load_figure(path, *, t, cl, d, unit: str = "V"):
    """Fig. 10: the lift coefficient (top) and the load on actuator B (bottom)."""
    with report_style() as plt:
        fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True)
        data_line(ax1, *envelope(t, cl), key="other:lift coefficient", colour=NEUTRAL_COLOUR,
                  label="C_L (quasi-steady)")
        ax1.set_ylabel("C_L [-]")
        ax1.set_title("Case 2: lift coefficient (B out to 6 mm and back, N and O flapping)")
        data_line(ax2, *envelope(t, d), key="other:load", colour=NEUTRAL_COLOUR, label="load on B")
        ax2.set_ylabel(f"load on B [{unit}]")
        ax2.set_xlabel("time t [s]")
        return save_column(fig, (ax1, ax2), path, width=6.4, heights=[2.0, 2.0], title_lines=1)


def case2_test_figure(path, *, test, colour: str, key: str, title: str, limits: dict,
                      unit: str = "mm"):
    """Figs. 11-13: y of Groups 1 and 2 with r, their errors, and y_II - y_I, on shared limits.

    ``test`` is ``(t, r, y1, y2)``: the time, the reference and the outputs of the Group 1
    and Group 2 runs on that time grid (what `shared_limits` reads); ``limits`` is
    `shared_limits`'s result, ``colour`` and ``key`` the controller's visual language.
    """
    t, r, y1, y2 = test
    g1 = {"color": colour, "ls": CATEGORY_STYLES["I"], "lw": 2.6, "alpha": 0.45}
    g2 = {"color": colour, "ls": CATEGORY_STYLES["II"], "lw": 1.0}
    with report_style() as plt:
        fig, (ax1, ax2, ax3) = plt.subplots(3, 1, sharex=True)
        ref_line(ax1, *envelope(t, r), what="reference", colour=REFERENCE_COLOUR, lw=0.9,
                 label="reference r")
        for ax, a, b, what in ((ax1, y1, y2, "y"), (ax2, y1 - r, y2 - r, "e")):
            data_line(ax, *envelope(t, a), key=key, label=f"Group 1 (no wind): {what}", **_kw(g1))
            data_line(ax, *envelope(t, b), key=key, label=f"Group 2 (wind): {what}", **_kw(g2))
        data_line(ax3, *envelope(t, y2 - y1), key=key, label="y_II - y_I", **_kw(g2))
        for ax in (ax2, ax3):
            ref_hline(ax, 0.0, what="zero")
        ax1.set_ylim(*limits["y"])
        ax2.set_ylim(*limits["e"])
        ax3.set_ylim(*limits["d"])
        ax1.set_ylabel(f"B position [{unit}]")
        ax2.set_ylabel(f"e = y - r [{unit}]")
        ax3.set_ylabel(f"y_II - y_I [{unit}]")
        ax3.set_xlabel("time t [s]")
        ax1.set_title(f"Case 2, actuator B: {title}\n(y-limits shared by Figs. 11-13)")
        return save_column(fig, (ax1, ax2, ax3), path, width=6.4, heights=[2.3, 1.4, 1.4],
                           title_lines=2)


def _kw(style: dict) -> dict:
    return {"colour": style["color"], "ls": style["ls"], "lw": style["lw"],
            **({"alpha": style["alpha"]} if "alpha" in style else {})}
