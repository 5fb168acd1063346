"""Design by targets -- bandwidth, margins, Ms and effort met on random plants,
the batched loop figures against loop_margins, the CLI (spec block, infeasible, best effort)."""


import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.synthesis import design_uie_lqg
from atbmw_tool.analysis import loop_margins
from atbmw_tool.analysis.sampled import sampled_margins
from atbmw_tool.tuning.target_eval import AnalysisPlant, ControllerStack, PlantSet, evaluate
from atbmw_tool.tuning.targets import DesignTargets, design_to_targets
from atbmw_tool.errors import DesignError
from atbmw_tool.io.convert import load
from atbmw_tool.models import Signal, StateSpaceModel

from .conftest import PAPER

runner = CliRunner()
B1, B2 = PAPER / "models" / "B_catI.yaml", PAPER / "models" / "B_catII.yaml"


def random_actuator(rng, unstable: bool):
    """k (s/z + 1) / ((s - p) (s/a + 1)) [(s/c + 1)] in a random realization; p slightly or
    clearly unstable, or stable; target bandwidth well above an unstable pole."""
    a = rng.uniform(8, 60)
    p = rng.uniform(0.3, 2.0) if unstable else -rng.uniform(0.05, 2.0)
    k = 10 ** rng.uniform(0, 3)
    num = np.array([1.0 / rng.uniform(60, 300), 1.0]) * k
    den = np.polymul([1.0, -p], [1.0 / a, 1.0])
    if rng.uniform() < 0.5:
        den = np.polymul(den, [1.0 / rng.uniform(80, 200), 1.0])
    n = den.size - 1
    num, den = num / den[0], den / den[0]
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1] = -den[1:][::-1]
    B = np.zeros((n, 1))
    B[-1, 0] = 1.0
    C = np.zeros((1, n))
    C[0, :num.size] = num[::-1]
    T = rng.normal(size=(n, n)) + 2 * np.eye(n)
    Ti = np.linalg.inv(T)
    model = StateSpaceModel(A=Ti @ A @ T, B=Ti @ B, C=C @ T, input=Signal("voltage", "V"),
                            output=Signal("position", "mm"))
    lo = max(3.0, 4 * abs(p))
    bandwidth = float(rng.uniform(lo, max(1.5 * lo, 0.6 * a)))
    return model, bandwidth


def check_met(model, res, t: DesignTargets):
    """The targets hold on the sampled loop (the loop that runs), which they are judged on."""
    m = sampled_margins(res.controller, model, dt=t.dt)
    assert m.stable
    assert abs(m.bandwidth / t.bandwidth - 1) <= t.bandwidth_tolerance + 1e-6
    assert m.phase_margin >= t.phase_margin - 0.05
    assert abs(m.gain_margin_db) >= t.gain_margin - 0.05
    assert m.Ms <= t.max_sensitivity * 1.005
    return m


@pytest.mark.slow  # 20 searches: about 20 s on CI's machine
def test_targets_met_on_20_random_stable_and_unstable_plants():
    rng = np.random.default_rng(12)
    met, infeasible = 0, []
    for i in range(20):
        model, bw = random_actuator(rng, unstable=i % 2 == 1)
        t = DesignTargets(bandwidth=bw, phase_margin=45, gain_margin=6, max_sensitivity=2)
        res = design_to_targets(model, t)
        if res.success:
            check_met(model, res, t)
            if res.controller.kind == "uie_lqg":
                assert res.controller.checks.nominal_stable
            else:  # a UIE that does nothing is written as the plain LQG it is, and says so
                assert any("plain LQG" in n for n in res.notes), res.notes
            met += 1
        else:
            assert res.binding and res.message.startswith("no design meets every target")
            assert f"{res.binding} binds" in res.message
            infeasible.append((i, res.binding))
    assert met >= 18, f"only {met}/20 met; infeasible: {infeasible}"


@pytest.mark.parametrize("kind", ["lqg", "pid"])
def test_other_kinds_meet_targets(kind):
    model = load(B1)
    t = DesignTargets(bandwidth=12.0, phase_margin=45, gain_margin=6, max_sensitivity=2)
    res = design_to_targets(model, t, kind=kind)
    assert res.success, res.message
    check_met(model, res, t)
    assert ("K_I" if kind == "pid" else "|K_w|") in res.objective


def test_effort_target_holds_in_simulation():
    """Peak |u| for a 1 mm step <= 20 V, checked by the sampled simulation itself."""
    from atbmw_tool.simulation.engine import simulate

    model = load(B1)
    t = DesignTargets(bandwidth=12.0, u_max=20.0, step=1.0)
    res = design_to_targets(model, t)
    assert res.success, res.message
    tt = np.arange(0, 5, 1e-3)
    run = simulate(res.controller, model, tt, np.where(tt >= 0.1, 1.0, 0.0))
    assert np.abs(run.u).max() <= 20.0 * 1.02
    assert res.achieved["nominal"]["peak_u"] <= 20.0


def test_robust_to_plants_hold_there_too():
    model, plant = load(B1), load(B2)
    t = DesignTargets(bandwidth=12.0, phase_margin=45, gain_margin=6)
    res = design_to_targets(model, t, robust_to={"B_catII": plant})
    assert res.success, res.message
    m2 = sampled_margins(res.controller, plant)
    assert m2.stable and m2.phase_margin >= 44.95 and abs(m2.gain_margin_db) >= 5.95
    assert set(res.achieved) == {"nominal", "B_catII"}


def test_infeasible_names_the_binding_target():
    res = design_to_targets(load(B1), DesignTargets(bandwidth=60.0, u_max=1.0, step=1.0))
    assert not res.success and res.binding == "u_max"
    assert "peak |u|" in res.message and "u_max binds" in res.message


def test_batched_figures_match_loop_margins():
    """The grid figures of the search agree with the exact loop_margins (the reference)."""
    rng = np.random.default_rng(3)
    cases = []
    for act in "BLMNO":
        m1, m2 = load(PAPER / "models" / f"{act}_catI.yaml"), load(PAPER / "models" / f"{act}_catII.yaml")
        cases.append((design_uie_lqg(m1, load(PAPER / "configs" / f"table_II_{act}.yaml")), [m1, m2]))
    for i in range(4):
        model, bw = random_actuator(rng, unstable=i % 2 == 0)
        cases.append((design_to_targets(model, DesignTargets(bandwidth=bw)).controller, [model]))
    for ctrl, plants in cases:
        wb = loop_margins(ctrl, plant=plants[0]).bandwidth
        # the continuous loops on the search's grid: +-3 decades about wb, 100 points a decade
        pset = PlantSet([AnalysisPlant(str(j), p) for j, p in enumerate(plants)], 1e-3, wb,
                        sampled=False)
        fig = evaluate(ControllerStack.of([ctrl], 1e-3), pset)
        for j, p in enumerate(plants):
            m = loop_margins(ctrl, plant=p)
            assert fig.stable[0, j] == m.stable
            assert fig.phase_margin[0, j] == pytest.approx(m.phase_margin, abs=0.05)
            # crossings beyond the +-3 decade grid have |GM| far above any target: clip at 40 dB
            assert min(fig.gain_margin_db[0, j], 40) == pytest.approx(
                min(abs(m.gain_margin_db), 40), abs=0.05)
            assert fig.Ms[0, j] == pytest.approx(m.Ms, rel=5e-3)
            assert fig.bandwidth[0, j] == pytest.approx(m.bandwidth, rel=2e-3)


def test_targets_validation():
    with pytest.raises(DesignError, match="positive frequency"):
        DesignTargets(bandwidth=0.0)
    with pytest.raises(DesignError, match="Nyquist"):
        DesignTargets(bandwidth=4000.0)
    with pytest.raises(DesignError, match="needs u_max"):
        DesignTargets(bandwidth=10.0, step=1.0)
    with pytest.raises(DesignError, match="needs step"):
        DesignTargets(bandwidth=10.0, u_max=1.0)


# ----------------------------------------------------------------- CLI

def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_cli_writes_spec_block_and_table(tmp_path):
    out = tmp_path / "c.yaml"
    r = invoke("design", B1, "--bandwidth", 12, "--gain-margin", 6, "--max-sensitivity", 2,
               "--u-max", 30, "--step", 1, "--robust-to", B2, "-o", out)
    assert r.exit_code == 0, r.output
    assert "target" in r.output and "B_catII" in r.output and "UIE integral gain" in r.output
    doc = yaml.safe_load(out.read_text())
    spec = doc["spec"]
    assert spec["targets"]["bandwidth"] == 12 and spec["feasible"] is True
    assert set(spec["achieved"]) == {"nominal", "B_catII"}
    assert {"output_weight", "integral_ratio", "noise_ratio", "qd_ratio", "tau_ratio"} <= set(spec["weights"])
    ctrl = load(out)  # the spec loads back, and its config reproduces the gains
    again = design_uie_lqg(ctrl.nominal_model, ctrl.config)
    np.testing.assert_allclose(again.gains.K_d, ctrl.gains.K_d, rtol=1e-9)
    m = sampled_margins(ctrl, ctrl.nominal_model)
    assert m.phase_margin == pytest.approx(spec["achieved"]["nominal"]["phase_margin"], abs=1e-6)


def test_cli_pid_by_targets(tmp_path):
    out = tmp_path / "pid.yaml"
    r = invoke("design", B1, "--kind", "pid", "--bandwidth", 10, "-o", out)
    assert r.exit_code == 0, r.output
    doc = yaml.safe_load(out.read_text())
    assert doc["kind"] == "pid" and doc["spec"]["weights"]["K_I"] == doc["gains"]["K_I"]


def test_cli_infeasible_exit_1_nothing_written_and_best_effort(tmp_path):
    out = tmp_path / "c.yaml"
    args = ["design", B1, "--bandwidth", 60, "--u-max", 1, "--step", 1, "-o", out]
    r = invoke(*args)
    assert r.exit_code == 1 and not out.exists()
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and "u_max binds" in lines[0] and "best reached" in lines[0]
    r = invoke(*args, "--best-effort")
    assert r.exit_code == 0 and out.exists()
    assert "warning: " in r.output and "targets not met" in r.output
    assert yaml.safe_load(out.read_text())["spec"]["feasible"] is False


@pytest.mark.parametrize("extra,match", [
    (["--wc", "5"], "--wc and --bandwidth exclude each other"),
    (["--step", "1"], "--step needs --u-max"),
    (["--u-max", "1"], "--u-max needs --step"),
])
def test_cli_usage_errors_exit_2(tmp_path, extra, match):
    out = tmp_path / "c.yaml"
    r = invoke("design", B1, "--bandwidth", 10, *extra, "-o", out)
    assert r.exit_code == 2 and not out.exists()
    assert match in " ".join(r.output.replace("│", " ").split())


def test_paper_spec_design_stage_gate_for_one_actuator(tmp_path):
    from atbmw_tool.paper.spec_design_tables import NRTE_FACTOR, spec_design_table

    t = spec_design_table(PAPER, ["N"], tmp_path)
    assert all(g.ok for g in t.gates), [(g.item, g.value) for g in t.gates]
    (row,) = t.rows
    assert row[6] <= NRTE_FACTOR and row[7] == "yes"
    assert (tmp_path / "spec_design_N.yaml").exists()


def test_a_refusal_names_values_it_never_reached_in_words():
    from types import SimpleNamespace

    from atbmw_tool.tuning.target_verify import best_values

    t = SimpleNamespace(bandwidth=12.0, phase_margin=45.0,
                        active=lambda: {"max_sensitivity": 2.0, "gain_margin": 6.0})
    achieved = {"nominal": {"bandwidth": float("nan"), "phase_margin": float("-inf"),
                            "gain_margin": float("inf"), "Ms": float("inf"), "stable": False}}
    text = best_values(achieved, t)
    assert "nan" not in text and "inf" not in text.replace("infinite", ""), text
    assert text.startswith("bandwidth not reached (target 12)")
    assert "Ms unbounded (max 2)" in text and "GM without a phase crossover" in text
