"""The Python API does what the commands do: the sample time, the new functions, python-control
systems (duck typed, never importing control for it), units as keywords, reprs and plots."""

import subprocess
import sys
import warnings
from dataclasses import replace

import control
import numpy as np
import pytest
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool.cli.app import app
from atbmw_tool.errors import AtbmwWarning, DesignError, SimulationError
from atbmw_tool.io.logs import read_log, write_log

from .conftest import PAPER, ROOT

runner = CliRunner()
B_CATI = PAPER / "models" / "B_catI.yaml"
B_CATII = PAPER / "models" / "B_catII.yaml"
CONFIG_B = PAPER / "configs" / "table_II_B.yaml"


@pytest.fixture(scope="module")
def ctrl_2ms():
    return replace(at.design_uie_lqg(at.load(B_CATI), at.load(CONFIG_B)), dt=0.002)


# ----------------------------------------------------------------- the sample time

def test_a_2ms_controller_on_a_1ms_grid_is_refused_with_one_line(ctrl_2ms):
    t = np.arange(0, 2, 1e-3)
    with pytest.raises(SimulationError) as exc:
        at.simulate(ctrl_2ms, at.load(B_CATII), t, np.ones_like(t))
    text = exc.value.one_line()
    assert "\n" not in text
    assert "t steps by 0.001 s" in text and "the controller's dt is 0.002 s" in text
    # an explicit dt is the grid it must match
    with pytest.raises(SimulationError, match=r"t steps by 0.001 s, dt is 0.0005 s"):
        at.simulate(ctrl_2ms, at.load(B_CATII), t, np.ones_like(t), dt=5e-4)
    # a grid that is not uniform is refused too, never resampled
    with pytest.raises(SimulationError, match=r"not uniformly sampled"):
        at.simulate(ctrl_2ms, at.load(B_CATII), np.array([0.0, 0.002, 0.01]), np.ones(3))


def test_a_2ms_grid_gives_the_cli_run_exactly(tmp_path, ctrl_2ms):
    at.save(ctrl_2ms, tmp_path / "c.yaml")
    out = tmp_path / "run.parquet"
    r = runner.invoke(app, ["simulate", str(tmp_path / "c.yaml"), "--plant", str(B_CATII), "-r",
                            "step", "--duration", "2", "-o", str(out)])
    assert r.exit_code == 0, r.output
    log = read_log(out)
    t = log.column("t")
    assert t.size == 1001
    run = at.simulate(ctrl_2ms, at.load(B_CATII), t, log.column("r"))
    assert run.t.size == 1001 and run.info["dt"] == 0.002
    assert np.array_equal(run.y, log.column("y")) and np.array_equal(run.u, log.column("u"))
    # simulate_batch follows the controller's dt as well
    batch = at.simulate_batch(ctrl_2ms, [at.load(B_CATII)], t, log.column("r"))
    rms = np.sqrt(np.mean((log.column("y") - log.column("r")) ** 2))
    assert batch.rms_error[0] == pytest.approx(rms, rel=1e-9)


def test_the_cli_resamples_a_reference_log_at_another_rate_and_says_so(tmp_path, ctrl_2ms):
    at.save(ctrl_2ms, tmp_path / "c.yaml")
    t = np.arange(0, 1.0 + 1e-9, 1e-3)
    ref = tmp_path / "ref.parquet"
    write_log(ref, {"t": t, "r": np.where(t >= 0.2, 1.0, 0.0)}, units={"t": "s", "r": "mm"})
    out = tmp_path / "run.parquet"
    r = runner.invoke(app, ["simulate", str(tmp_path / "c.yaml"), "--plant", str(B_CATII), "-r",
                            str(ref), "-o", str(out)])
    assert r.exit_code == 0, r.output
    notes = [ln for ln in r.output.splitlines() if ln.startswith("warning:")]
    assert len(notes) == 1 and "t steps by 0.001 s" in notes[0] and "0.002 s grid" in notes[0], r.output
    assert read_log(out).column("t").size == 501


# ----------------------------------------------------------------- python-control interop

def _catI_tf():
    m = at.load(B_CATI)
    return control.ss2tf(control.ss(m.A, m.B, m.C, m.D))


def test_python_control_systems_are_models_with_units_as_keywords():
    G = _catI_tf()
    ctrl_tf = at.design_uie_lqg(G, at.load(CONFIG_B), input_unit="V", output_unit="mm")
    ss = control.ss(at.load(B_CATI).A, at.load(B_CATI).B, at.load(B_CATI).C, 0)
    ctrl_ss = at.design_uie_lqg(ss, at.load(CONFIG_B), input_unit="V", output_unit="mm")
    paper = at.design_uie_lqg(at.load(B_CATI), at.load(CONFIG_B))
    # the StateSpace keeps its realization: the paper's weights give the paper's gains exactly
    for k, v in paper.gains.as_dict().items():
        assert np.allclose(ctrl_ss.gains.as_dict()[k], v, rtol=1e-12, atol=0), k
    # the transfer function is another realization: same loop, checked on its frequency response
    w = np.logspace(-1, 3, 30)
    assert np.allclose(ctrl_tf.nominal_model.frequency_response(w)[:, 0, 0], G(1j * w), rtol=1e-10)
    assert (ctrl_tf.nominal_model.input.unit, ctrl_tf.nominal_model.output.unit) == ("V", "mm")
    # margins, check and simulate on a python-control plant (units given): as on the spec
    cat_ii = at.load(B_CATII)
    P = control.ss(cat_ii.A, cat_ii.B, cat_ii.C, 0)
    m_obj = at.margins(paper, cat_ii)
    m_ctl = at.margins(paper, P, input_unit="V", output_unit="mm")
    assert m_ctl.phase_margin == pytest.approx(m_obj.phase_margin, abs=1e-9)
    assert at.check(paper, P, input_unit="V", output_unit="mm").success
    t = np.arange(2001) * 1e-3
    r = np.where(t >= 0.5, 5.0, 0.0)
    assert np.array_equal(at.simulate(paper, P, t, r, input_unit="V", output_unit="mm").y,
                          at.simulate(paper, cat_ii, t, r).y)
    # tune_pid and design_to_targets take them too
    assert at.tune_pid(G, input_unit="V", output_unit="mm").controller.K_P > 0


def test_a_unitless_plant_is_not_checked_and_the_check_says_so_once():
    paper = at.design_uie_lqg(at.load(B_CATI), at.load(CONFIG_B))
    cat_ii = at.load(B_CATII)
    P = control.ss(cat_ii.A, cat_ii.B, cat_ii.C, 0)
    t = np.arange(1001) * 1e-3
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        at.simulate(paper, P, t, np.ones_like(t))
    notes = [str(w.message) for w in caught if issubclass(w.category, AtbmwWarning)]
    assert len(notes) == 1 and "units not checked" in notes[0] and "unitless" in notes[0], notes
    # at.check runs two unit checks; under the default filter the user sees one warning, on
    # their own line (the warning points past the library's frames)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        at.check(paper, P)
    units = [w for w in caught if "units not checked" in str(w.message)]
    assert len(units) == 1 and units[0].filename == __file__, [(w.filename, w.lineno) for w in units]
    # with units that differ, it is refused, naming what to convert
    with pytest.raises(SimulationError, match=r"plant output unit 'm' differs from 'mm'.*convert"):
        at.simulate(paper, P, t, np.ones_like(t), input_unit="V", output_unit="m")


def test_units_of_a_model_are_never_relabelled():
    with pytest.raises(DesignError, match=r"output_unit='m', but the model records output unit 'mm'"):
        at.design_uie_lqg(at.load(B_CATI), output_unit="m")


def test_python_control_bad_systems_are_one_line_errors():
    with pytest.raises(DesignError, match="improper"):
        at.design_uie_lqg(control.tf([1, 0, 0], [1, 1]))
    with pytest.raises(DesignError, match="unspecified sample time"):
        at.design_uie_lqg(control.tf([1], [1, -0.5], True))
    with pytest.raises(DesignError, match="continuous-time"):
        at.design_uie_lqg(control.tf([1], [1, -0.5], 0.01))
    with pytest.raises(DesignError, match="single-input single-output"):
        at.design_uie_lqg(control.tf([[[1], [1]]], [[[1, 1], [1, 2]]]))


def test_duck_typing_does_not_import_python_control():
    code = ("import sys, numpy as np\n"
            "from atbmw_tool.models import as_model\n"
            "class TF:\n"
            "    num = [[np.array([2.0])]]; den = [[np.array([1.0, 3.0])]]; dt = 0\n"
            "m = as_model(TF(), input_unit='V', output_unit='mm')\n"
            "assert m.poles.tolist() == [-3.0] and float(m.dcgain()[0, 0]) == 2 / 3\n"
            "print('control' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


# ----------------------------------------------------------------- the new functions

def test_check_nrte_linearize_report_and_stepinfo_match_the_commands(tmp_path):
    c = tmp_path / "c.yaml"
    assert runner.invoke(app, ["design", str(B_CATI), "--config", str(CONFIG_B), "-o", str(c)]).exit_code == 0
    r = runner.invoke(app, ["check", str(c), "--plant", str(B_CATII)])
    res = at.check(str(c), str(B_CATII))
    assert res.success and r.exit_code == 0 and res.message.strip() in r.output
    assert at.check(at.load(c), at.load(B_CATII)).message == res.message
    # a failing gate: the same failure as the command's
    strict = at.check(c, B_CATII, min_phase_margin=89.0)
    assert not strict.success and "phase margin" in " ".join(strict.failed)
    runs = []
    for name, plant in (("I", B_CATI), ("II", B_CATII)):
        out = tmp_path / f"run_{name}.parquet"
        assert runner.invoke(app, ["simulate", str(c), "--plant", str(plant), "-r", "step", "--duration",
                                   "2", "-o", str(out)]).exit_code == 0
        runs.append(out)
    cli = runner.invoke(app, ["nrte", *map(str, runs)])
    m_files = at.nrte(*runs)
    assert f"NRTE     = {m_files.nrte_percent:.4f} %" in cli.output
    t = read_log(runs[0]).column("t")
    m_runs = at.nrte(*(at.simulate(at.load(c), at.load(p), t, read_log(runs[0]).column("r"))
                       for p in (B_CATI, B_CATII)))
    assert m_runs.nrte_percent == pytest.approx(m_files.nrte_percent, rel=1e-12)
    steps = at.stepinfo(runs[1])
    assert len(steps) == 1 and steps[0].rise_time > 0
    run = at.simulate(at.load(c), at.load(B_CATII), t, read_log(runs[0]).column("r"))
    assert run.stepinfo()[0].rise_time == pytest.approx(steps[0].rise_time, rel=1e-12)
    rep = at.report(runs, tmp_path / "report", controllers=[c], plant=B_CATII)
    assert rep.html.exists()
    lin_cli = tmp_path / "lin.yaml"
    assert runner.invoke(app, ["linearize", str(ROOT / "configs" / "pneumatic_cylinder.yaml"),
                               "--position", "60", "-o", str(lin_cli)]).exit_code == 0
    lin = at.linearize(ROOT / "configs" / "pneumatic_cylinder.yaml", position=60.0)
    assert np.array_equal(lin.A, at.load(lin_cli).A) and np.array_equal(lin.B, at.load(lin_cli).B)


def test_report_is_the_function_after_the_report_package_is_imported():
    import atbmw_tool.reports.build  # noqa: F401

    assert callable(at.report) and at.report.__module__ == "atbmw_tool.api_runs"


# ----------------------------------------------------------------- reprs and plots

def test_short_reprs_and_html():
    paper = at.design_uie_lqg(at.load(B_CATI), at.load(CONFIG_B))
    text = repr(paper)
    assert text.startswith("<UIE-LQG controller: dt 0.001 s") and "K_d 52.16" in text
    assert "closed-loop poles" in text and len(text) < 400
    pid = at.tune_pid(at.load(B_CATI)).controller
    assert repr(pid).startswith("<PIDF controller: dt 0.001 s, gains K_P") and "poles [0," in repr(pid)
    model = at.load(B_CATI)
    assert repr(model) == ("<state-space model 'B_catI': dt continuous, states 2, input voltage [V], "
                           "output displacement [mm], poles [4.068e-05, -14.75]>")
    t = np.arange(2001) * 1e-3
    run = at.simulate(paper, at.load(B_CATII), t, np.ones_like(t), u_limits=(-30, 30))
    assert repr(run).startswith("<simulation: samples 2001 (2 s), dt 0.001 s") and "u in [-30, 30] V" in repr(run)
    tuned = at.tune_pid(at.load(B_CATI))
    checked = at.check(paper, at.load(B_CATII))
    margins = at.margins(paper, at.load(B_CATII))
    batch = at.simulate_batch(paper, [at.load(B_CATI), at.load(B_CATII)], t, np.ones_like(t))
    assert repr(tuned).startswith("<PID tuning: success True, phase margin 60 deg")
    # check gates the sampled loop (68.93 deg on the continuous one)
    assert repr(checked).startswith("<check: result passes, stable True, phase margin 68.64 deg")
    assert "judged on sampled loop (dt = 0.001 s)" in repr(checked)
    # margins, like check, are those of the sampled loop by default
    assert repr(margins).startswith("<loop margins: stable True, gain margin upward 50.37 dB, downward 43.1 dB, "
                                    "phase margin 68.64 deg")
    assert repr(batch).startswith("<batch: plants 2 (2 stable), NRTE [%] p5")
    for obj in (paper, pid, model, run, tuned, checked, margins, batch):
        assert len(repr(obj)) < 400 and "\n" not in repr(obj)
        html = obj._repr_html_()
        assert html.startswith("<table>") and "</table>" in html and "<script" not in html


def test_simresult_plot_draws_tracking_and_effort(tmp_path):
    paper = at.design_uie_lqg(at.load(B_CATI), at.load(CONFIG_B))
    t = np.arange(2001) * 1e-3
    run = at.simulate(paper, at.load(B_CATII), t, np.where(t > 0.5, 1.0, 0.0), u_limits=(-30, 30))
    fig = run.plot(tmp_path / "run.png")
    ax_y, ax_u = fig.axes
    assert [ln.get_label() for ln in ax_y.get_lines()] == ["r", "y"]
    assert np.array_equal(ax_y.get_lines()[1].get_ydata(), run.y)
    assert ax_y.get_ylabel() == "output [mm]" and ax_u.get_ylabel() == "input [V]"
    assert sorted(ln.get_ydata()[0] for ln in ax_u.get_lines()[1:]) == [-30, 30]
    assert (tmp_path / "run.png").stat().st_size > 10_000
