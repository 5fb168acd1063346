"""Case 2 figures of the wind-tunnel scenario: analogues of the paper's Figs 10 to 13.

* ``fig10_case2_load.png``: the quasi-steady lift coefficient and the load on actuator B;
* ``fig11_case2_test_A.png``, ``fig12_case2_test_B.png``, ``fig13_case2_test_C.png``: B's tracking
  under Tests A, B and C with and without wind, and the wind's effect ``y_II - y_I``.

They read the runs the paper stage ``wind-tunnel`` writes
(``runs/wind_tunnel_case2_B_test_<X>_group_<g>.parquet``) and the scenario spec.
"""

from __future__ import annotations

from pathlib import Path


from ..errors import DataError
from ..io.logs import read_log
from ..io.scenario_spec import default_wind_tunnel_spec, load_wind_tunnel_scenario
from ..simulation.scenarios import lift_coefficient
from .figures import envelope, report_style, save_figure

__all__ = ["CASE2_RUN", "FIGURE_NAMES", "case2_figures"]

#: File name of a Case 2 run of actuator B, by test and group.
CASE2_RUN = "wind_tunnel_case2_B_test_{test}_group_{group}.parquet"
#: The figures, in the paper's order.
FIGURE_NAMES = ("fig10_case2_load.png", "fig11_case2_test_A.png", "fig12_case2_test_B.png",
                "fig13_case2_test_C.png")
_TITLES = {"A": "Test A: UIE-LQG of Table II (actuator dynamics)",
           "B": "Test B: UIE-LQG of Table V (wing dynamics)",
           "C": "Test C: PID of Table VI (printed gains)"}


def _run(runs_dir: Path, test: str, group: int):
    path = runs_dir / CASE2_RUN.format(test=test, group=group)
    if not path.exists():
        raise DataError("Case 2 run is missing", source=str(path),
                        hint="run the paper stage first: atbmw paper --stage wind-tunnel")
    return read_log(path)


def _load_figure(path: Path, t, cl, d):
    with report_style() as plt:
        fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 5.0))
        ax1.plot(*envelope(t, cl), color="C0")
        ax1.set_ylabel("C_L (quasi-steady)")
        ax1.set_title("Case 2: lift coefficient (B out to 6 mm and back, N and O flapping)")
        ax1.grid(True, alpha=0.3)
        ax2.plot(*envelope(t, d), color="C3")
        ax2.set_ylabel("load on B [V]")
        ax2.set_xlabel("t [s]")
        ax2.grid(True, alpha=0.3)
        return save_figure(fig, path)


def _tracking_figure(path: Path, test: str, calm, windy):
    t = calm.column("t")
    with report_style() as plt:
        fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 5.5),
                                       gridspec_kw={"height_ratios": [2, 1]})
        ax1.plot(t, calm.column("r"), color="0.4", ls="--", lw=1.0, label="reference r")
        ax1.plot(*envelope(t, calm.column("y")), color="C0", lw=1.0, label="Group 1 (no wind)")
        ax1.plot(*envelope(t, windy.column("y")), color="C3", lw=1.0, label="Group 2 (20 m/s, 8 deg)")
        ax1.set_ylabel("B position [mm]")
        ax1.set_title(f"Case 2, actuator B: {_TITLES[test]}")
        ax1.legend(loc="upper right", fontsize=8)
        ax1.grid(True, alpha=0.3)
        ax2.plot(*envelope(t, windy.column("y") - calm.column("y")), color="C2", lw=1.0)
        ax2.set_ylabel("y_II - y_I [mm]")
        ax2.set_xlabel("t [s]")
        ax2.grid(True, alpha=0.3)
        return save_figure(fig, path)


def case2_figures(runs_dir: str | Path, out_dir: str | Path, spec: str | Path | None = None) -> list[Path]:
    """Write the four Case 2 figures into ``out_dir`` and return their paths.

    Parameters
    ----------
    runs_dir : str or Path
        Directory with the Case 2 runs of the paper stage ``wind-tunnel``.
    out_dir : str or Path
        Where the PNG files go (created if missing).
    spec : str or Path, optional
        The scenario spec (``configs/wind_tunnel.yaml`` by default), for the lift coefficient.

    Returns
    -------
    list of Path
        In the order of :data:`FIGURE_NAMES`.

    Examples
    --------
    >>> case2_figures("/nonexistent", "/tmp")
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.DataError: /nonexistent/wind_tunnel_case2_B_test_A_group_2.parquet: Case 2 run is missing (run the paper stage first: atbmw paper --stage wind-tunnel)
    """
    runs_dir, out = Path(runs_dir), Path(out_dir)
    scenario = load_wind_tunnel_scenario(spec or default_wind_tunnel_spec())
    runs = {(test, g): _run(runs_dir, test, g) for test in ("A", "B", "C") for g in (2, 1)}
    out.mkdir(parents=True, exist_ok=True)
    windy = runs[("A", 2)]
    t = windy.column("t")
    paths = [_load_figure(out / FIGURE_NAMES[0], t, lift_coefficient(scenario, "case2", t),
                          windy.column("d"))]
    for name, test in zip(FIGURE_NAMES[1:], ("A", "B", "C")):
        paths.append(_tracking_figure(out / name, test, runs[(test, 1)], runs[(test, 2)]))
    return paths
