"""Tables VII and VIII: the wind-tunnel experiments of Section V and Appendix B, in simulation.

For every actuator and test (A: UIE-LQG of Table II, B: UIE-LQG of Table V, C: PID of Table VI's
printed gains), Case 1 (the high-lift reference) runs on the actuator's Category II model with
the scenario of :mod:`atbmw_tool.simulation.scenarios`, four repeats, each in Group 1 (no wind)
and Group 2 (the aerodynamic load) with the same seed.

* Table VII: NRTE of Group 2 against Group 1 (eq. 17-18), averaged over the repeats.
* Table VIII: NRTE between repeats of Group 1, averaged over the 12 ordered pairs (Appendix B).

Case 2 (B out to 6 mm and back while N and O flap) runs for actuator B under the three tests,
with and without wind (repeat 0), for the figures.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import permutations

import numpy as np

from .. import (SimulationOptions, WindTunnelScenario, aerodynamic_load, rms, run_seed,
                simulate_wind_tunnel, wind_reference)
from .gates import Gate, Table

#: Repeats of every test (paper Section V: "repeated for four times").
REPEATS = 4
#: Table VII gate: the NRTE of Tests A and B at most this fraction of Test C's.
UIE_OVER_PID_MAX = 0.5
#: Table VII gate: Test A within this factor of Test B (either way).
A_OVER_B_FACTOR = 2.0
#: Test labels as the rows of the tables.
TEST_LABELS = {"A": "Test A: UIE-LQG (Table II, actuator dynamics)",
               "B": "Test B: UIE-LQG (Table V, wing dynamics)",
               "C": "Test C: PID (Table VI, printed gains)"}
#: The name of each test's controller in its spec (and so in reports); Test A's is the Table IV
#: run's controller itself (the same file).
TEST_CONTROLLER_NAMES = {"A": "UIE-LQG (Table II)", "B": "UIE-LQG (Table V)",
                         "C": "PID (Table VI, printed gains)"}
CASE1_DURATION = 60.0
CASE2_DURATION = 30.0


@dataclass(frozen=True)
class Case1Runs:
    """Positions of every Case 1 run: ``y[group][test][actuator]`` is ``(REPEATS, N)``; ``r[a]`` (N,)."""

    t: np.ndarray
    r: dict
    y: dict


def _grid(duration: float, dt: float) -> np.ndarray:
    return np.arange(int(round(duration / dt)) + 1) * dt


def case1_runs(controllers: dict, plants: dict, scenario: WindTunnelScenario, *,
               repeats: int = REPEATS, dt: float = 1e-3, duration: float = CASE1_DURATION) -> Case1Runs:
    """Run Case 1 for every test and actuator: ``repeats`` seeds, Groups 1 and 2 each.

    Parameters
    ----------
    controllers : dict
        ``{test: {actuator: controller}}``, tests among A, B, C.
    plants : dict
        ``{actuator: StateSpaceModel}``, the Category II models.
    scenario : WindTunnelScenario
        Group 2's wind; Group 1 is the same scenario at zero wind speed.
    repeats : int
    dt, duration : float
        Sample time and run length in s.

    Returns
    -------
    Case1Runs
    """
    t = _grid(duration, dt)
    calm = scenario.replace(wind_speed=0.0)
    y: dict = {1: {}, 2: {}}
    refs = {a: wind_reference("high-lift", a, t) for a in plants}
    for test, ctrls in controllers.items():
        for g in (1, 2):
            y[g][test] = {}
        for a, plant in plants.items():
            load = {1: aerodynamic_load(calm, "high-lift", a, t),
                    2: aerodynamic_load(scenario, "high-lift", a, t)}
            for g in (1, 2):
                rows = [simulate_wind_tunnel(ctrls[a], plant, t, refs[a], load=load[g], scenario=scenario,
                                             seed=run_seed(scenario, a, test, k),
                                             options=SimulationOptions(dt=dt)).y
                        for k in range(repeats)]
                y[g][test][a] = np.vstack(rows)
    return Case1Runs(t=t, r=refs, y=y)


def pair_nrte(ys: np.ndarray, r: np.ndarray) -> tuple[float, np.ndarray, float]:
    """Appendix B: mean NRTE (%) over the ordered pairs of repeats, each run's RMS error, and the
    mean RMS difference between repeats.

    Parameters
    ----------
    ys : (n_repeats, N) array
    r : (N,) array

    Returns
    -------
    mean_nrte : float
        Mean over ``i != j`` of ``RMS(y_j - y_i) / RMS(y_i - r) * 100``.
    alpha_I : (n_repeats,) array
        ``RMS(y_i - r)``, the denominators.
    mean_difference : float
        Mean over the pairs of ``RMS(y_j - y_i)``, the numerators.

    Examples
    --------
    >>> import numpy as np
    >>> r = np.zeros(4)
    >>> ys = np.array([[1.0, 1, 1, 1], [1.0, 1, 1, 1], [2.0, 2, 2, 2]])
    >>> m, a, d = pair_nrte(ys, r)
    >>> round(m, 3), a.tolist(), round(d, 3)
    (50.0, [1.0, 1.0, 2.0], 0.667)
    """
    alpha = np.array([rms(y - r) for y in ys])
    pairs = list(permutations(range(len(ys)), 2))
    diffs = np.array([rms(ys[j] - ys[i]) for i, j in pairs])
    vals = [diffs[k] / alpha[i] * 100.0 for k, (i, _) in enumerate(pairs)]
    return float(np.mean(vals)), alpha, float(np.mean(diffs))


def _table(name: str, title: str, acts: list[str], extra: list[str]) -> Table:
    return Table(name=name, title=title,
                 header=["test"] + [f"{a} [%]" for a in acts] + [f"{a} printed [%]" for a in acts] + extra)


def table_viii(runs: Case1Runs, published: dict) -> Table:
    """Table VIII: NRTE between repeats of Group 1, mean of the 12 ordered pairs, with RMS errors."""
    acts = list(runs.r)
    printed = published["table_VIII_percent"]
    t = _table("table_VIII", "Table VIII: NRTE (%) between repeated runs (0.1 mm precision, Case 1, "
               "Group 1)", acts, [f"{a} RMS error [mm]" for a in acts]
               + [f"{a} RMS(y_j - y_i) [mm]" for a in acts])
    implied = {}
    for test, by_act in runs.y[1].items():
        vals, alphas, diffs = {}, {}, {}
        for a in acts:
            vals[a], alpha, diffs[a] = pair_nrte(by_act[a], runs.r[a])
            alphas[a] = float(np.mean(alpha))
        t.rows.append([TEST_LABELS[test]] + [vals[a] for a in acts]
                      + [printed[test][a] for a in acts] + [alphas[a] for a in acts]
                      + [diffs[a] for a in acts])
        others = max(vals[a] for a in acts if a != "O")
        t.gates.append(Gate("table_VIII", f"Test {test}: O / largest other NRTE", vals["O"] / others, 1.0,
                            mode="at_least", group="O has the largest NRTE"))
        implied[test] = {a: diffs[a] / (printed[test][a] / 100.0) for a in acts}
    ranges = {a: float(np.ptp(runs.r[a])) for a in acts}
    mean_printed = {a: np.mean([printed[x][a] for x in runs.y[1]]) for a in acts}
    first = acts[0]
    from_printed = ", ".join(f"{a} {ranges[first] * mean_printed[first] / mean_printed[a]:.3g} mm"
                             for a in acts)
    hw = "; ".join(f"Test {x}: " + ", ".join(f"{a} {v:.3g} mm" for a, v in d.items())
                   for x, d in implied.items())
    t.notes += [
        f"Each value: mean over the {REPEATS * (REPEATS - 1)} ordered pairs (i, j) of the {REPEATS} "
        "repeats of RMS(y_j - y_i) / RMS(y_i - r) x 100 (Appendix B); the RMS columns are the means of "
        "the denominators RMS(y_i - r) and of the numerators RMS(y_j - y_i).",
        f"Reference ranges of the Fig. 4 reconstruction: "
        + ", ".join(f"{a} {v:g} mm" for a, v in ranges.items()) + ".",
        f"The printed values at these numerators would need RMS tracking errors of {hw} "
        "(the hardware's denominators; the ideal simulation's are in the RMS error columns).",
        f"Appendix B's range argument (NRTE inversely proportional to the range at a given "
        f"precision), applied to the printed values averaged over the tests with {first} at "
        f"{ranges[first]:g} mm, implies ranges of {from_printed}.",
        "Gate (Appendix B): for each test, O (the smallest range) has the largest NRTE.",
    ]
    return t


def table_vii(runs: Case1Runs, published: dict) -> Table:
    """Table VII: NRTE of Group 2 (wind) against Group 1, averaged over the repeats."""
    acts = list(runs.r)
    printed = published["table_VII_percent"]
    t = _table("table_VII", "Table VII: NRTE (%) of Group 2 (20 m/s, 8 deg) against Group 1, Case 1",
               acts, [f"{a} RMS error [mm]" for a in acts] + [f"{a} RMS(y_II - y_I) [mm]" for a in acts])
    vals: dict = {}
    for test in runs.y[1]:
        vals[test], a1, a2 = {}, {}, {}
        for a in acts:
            y1, y2 = runs.y[1][test][a], runs.y[2][test][a]
            alpha_I = np.array([rms(y - runs.r[a]) for y in y1])
            alpha_II = np.array([rms(y2[k] - y1[k]) for k in range(len(y1))])
            vals[test][a] = float(np.mean(alpha_II / alpha_I * 100.0))
            a1[a], a2[a] = float(np.mean(alpha_I)), float(np.mean(alpha_II))
        t.rows.append([TEST_LABELS[test]] + [vals[test][a] for a in acts]
                      + [printed[test][a] for a in acts] + [a1[a] for a in acts] + [a2[a] for a in acts])
    if {"A", "B", "C"} <= set(vals):
        for a in acts:
            for test in ("A", "B"):
                t.gates.append(Gate("table_VII", f"{a} Test {test} / Test C", vals[test][a] / vals["C"][a],
                                    UIE_OVER_PID_MAX, mode="at_most", group=f"Test {test} / Test C"))
            ratio = vals["A"][a] / vals["B"][a]
            t.gates.append(Gate("table_VII", f"{a} Test A / Test B", ratio, A_OVER_B_FACTOR,
                                mode="at_most", group="Test A / Test B <= 2"))
            t.gates.append(Gate("table_VII", f"{a} Test A / Test B >= 1/2", ratio, 1.0 / A_OVER_B_FACTOR,
                                mode="at_least", group="Test A / Test B >= 1/2"))
    t.notes += [
        "Each value: mean over the repeats of RMS(y_II - y_I) / RMS(y_I - r) x 100, Groups 1 and 2 "
        "of a repeat sharing its seed (grid offset and dither), so the difference is the wind's alone.",
        f"Gates: Tests A and B at most {UIE_OVER_PID_MAX:g} x Test C; A within a factor "
        f"{A_OVER_B_FACTOR:g} of B. The load's size is an assumption (configs/wind_tunnel.yaml), "
        "so the gate is the paper's ordering, not its magnitudes.",
    ]
    return t


def case2_runs(controllers: dict, plant, scenario: WindTunnelScenario, *, actuator: str = "B",
               dt: float = 1e-3, duration: float = CASE2_DURATION) -> dict:
    """Case 2 runs of ``actuator`` (repeat 0): ``{(test, group): SimResult}``.

    Parameters
    ----------
    controllers : dict
        ``{test: controller}`` for this actuator.
    plant : StateSpaceModel
        Its Category II model.
    scenario : WindTunnelScenario
    actuator : str
    dt, duration : float

    Returns
    -------
    dict
    """
    t = _grid(duration, dt)
    r = wind_reference("case2", actuator, t, scenario)
    out = {}
    for test, ctrl in controllers.items():
        for g, s in ((1, scenario.replace(wind_speed=0.0)), (2, scenario)):
            out[(test, g)] = simulate_wind_tunnel(ctrl, plant, t, r,
                                                  load=aerodynamic_load(s, "case2", actuator, t),
                                                  scenario=scenario, seed=run_seed(scenario, actuator,
                                                                                   test, 0),
                                                  options=SimulationOptions(dt=dt))
    return out


def wind_tunnel_stage(ctx) -> list[Table]:
    """The paper stage ``wind-tunnel``: Tables VII and VIII, and the Case 2 runs of actuator B.

    ``ctx`` is the paper context of :func:`~atbmw_tool.paper.check.run_paper` (output and data
    directories, published values, file-backed controllers). The Case 2 runs are written to
    ``runs/wind_tunnel_case2_B_test_<X>_group_<g>.parquet`` for the figures.
    """
    from .. import RunRecord, RunSources, load_model, load_wind_tunnel_scenario
    from .pid_tables import pid_from_printed_gains
    from .simulation_tables import slug, write_run

    spec = ctx.config_dir / "wind_tunnel.yaml"
    scenario = load_wind_tunnel_scenario(spec)
    acts = ctx.actuators
    controllers = {"A": ctx.table_controllers("II"), "B": ctx.table_controllers("V")}
    controllers["C"] = {a: pid_from_printed_gains(ctx.published["table_VI"][a]) for a in acts}
    plant_paths = {a: ctx.data_dir / "models" / f"{a}_catII.yaml" for a in acts}
    plants = {a: load_model(p) for a, p in plant_paths.items()}
    case1 = case1_runs(controllers, plants, scenario)
    runs_dir = ctx.out / "runs"
    runs_dir.mkdir(exist_ok=True)
    case2 = case2_runs({k: v["B"] for k, v in controllers.items()}, plants["B"], scenario)
    for (test, group), res in case2.items():
        label = f"{TEST_LABELS[test].split(':')[0]}, Group {group} ({'wind' if group == 2 else 'no wind'})"
        name = TEST_CONTROLLER_NAMES[test]
        file = f"{slug(name)}_B.yaml" if test == "A" else \
            f"wind_tunnel_{slug(TEST_LABELS[test].split(':')[0])}_B.yaml"
        write_run(runs_dir / f"wind_tunnel_case2_B_test_{test}_group_{group}.parquet", res,
                  controllers[test]["B"], RunSources(ctx.controllers / file, plant_paths["B"]),
                  RunRecord("case2 (wind-tunnel)", actuator="B", label=label,
                            disturbance=f"wind-tunnel scenario {spec.name}" if group == 2
                            else None),
                  controller_name=name)
    return [table_vii(case1, ctx.published), table_viii(case1, ctx.published)]


__all__ = ["REPEATS", "TEST_CONTROLLER_NAMES", "Case1Runs", "case1_runs", "pair_nrte", "table_vii",
           "table_viii", "case2_runs", "wind_tunnel_stage"]
