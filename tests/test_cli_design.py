"""CLI tests of design, check, paper, schema: exit codes, one-line messages, no partial outputs."""

import json
import re

import pytest
from typer.testing import CliRunner

from atbmw_tool import __version__, load
from atbmw_tool.cli.app import app

from .conftest import CONFIG, MODEL, PAPER

runner = CliRunner()



def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_version():
    r = invoke("--version")
    assert r.exit_code == 0 and __version__ in r.output


def test_design_writes_controller(tmp_path):
    m = tmp_path / "m.yaml"
    m.write_text(MODEL)
    c = tmp_path / "c.yaml"
    c.write_text(CONFIG)
    out = tmp_path / "ctrl.yaml"
    r = invoke("design", m, "--config", c, "-o", out)
    assert r.exit_code == 0, r.output
    ctrl = load(out)
    assert ctrl.gains.K_d[0, 0] == pytest.approx(52.12, rel=0.005)
    text = out.read_text()
    assert "sha256" in text and "tool_version" in text
    r = invoke("design", m, "--config", c, "--kind", "lqg", "-o", tmp_path / "lqg.yaml")
    assert r.exit_code == 0 and load(tmp_path / "lqg.yaml").kind == "lqg"


BAD_MODELS = [
    ("wrong shape", MODEL.replace("B: [[0.099], [11.36]]", "B: [[0.099]]"), "B must have 2 rows"),
    ("NaN", MODEL.replace("C: [[1, 0]]", "C: [[1, .nan]]"), "C.0.1: Input should be a finite number"),
    ("Inf", MODEL.replace("A: [[0, 1]", "A: [[-.inf, 1]"), "A.0.0: Input should be a finite number"),
    ("unknown key", MODEL + "gain: 3\n", "gain: unknown key"),
    ("not YAML", "A: [[0, 1\n  B: }", "not valid YAML"),
    ("uncontrollable", MODEL.replace("A: [[0, 1], [0.0006, -14.75]]", "A: [[-1, 0], [0, -2]]")
     .replace("B: [[0.099], [11.36]]", "B: [[1], [0]]").replace("C: [[1, 0]]", "C: [[1, 1]]"),
     "not controllable"),
    ("unobservable", MODEL.replace("A: [[0, 1], [0.0006, -14.75]]", "A: [[-1, 0], [0, -2]]")
     .replace("B: [[0.099], [11.36]]", "B: [[1], [1]]"), "not observable"),
]


@pytest.mark.parametrize("label,text,match", BAD_MODELS, ids=[b[0] for b in BAD_MODELS])
def test_design_bad_model(tmp_path, label, text, match):
    m = tmp_path / "m.yaml"
    m.write_text(text)
    out = tmp_path / "ctrl.yaml"
    r = invoke("design", m, "-o", out)
    assert r.exit_code == 1, r.output
    line = r.output.strip()
    assert line.startswith(f"error: {m}: ") and match in line
    assert len(line.splitlines()) == 1 and "Traceback" not in r.output
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [m]  # no temporary leftovers either


BAD_CONFIGS = [
    ("negative weight", CONFIG.replace("qn: [5e4, 5e4]", "qn: [5e4, -5e4]"), "kalman.qn"),
    ("zero weight", CONFIG.replace("qd: 2e8", "qd: 0"), "uie.qd: must be positive definite"),
    ("zero r", CONFIG.replace("q: [350, 0, 9e-4], r: 1", "q: [350, 0, 9e-4], r: 0"),
     "lqi.r: must be positive definite"),
    ("tau zero", CONFIG.replace("tau: 0.01", "tau: 0"), "uie.tau: Input should be greater than 0"),
    ("tau negative", CONFIG.replace("tau: 0.01", "tau: -1"), "uie.tau: Input should be greater than 0"),
    ("string for number", CONFIG.replace("rd: 1", "rd: one"), "uie.rd"),
]


@pytest.mark.parametrize("label,text,match", BAD_CONFIGS, ids=[b[0] for b in BAD_CONFIGS])
def test_design_bad_config(tmp_path, label, text, match):
    m = tmp_path / "m.yaml"
    m.write_text(MODEL)
    c = tmp_path / "c.yaml"
    c.write_text(text)
    out = tmp_path / "ctrl.yaml"
    r = invoke("design", m, "--config", c, "-o", out)
    assert r.exit_code == 1, r.output
    assert r.output.startswith(f"error: {c}: ") and match in r.output
    assert not out.exists()


def test_design_missing_file_and_existing_output_kept(tmp_path):
    out = tmp_path / "ctrl.yaml"
    out.write_text("precious")
    r = invoke("design", tmp_path / "missing.yaml", "-o", out)
    assert r.exit_code == 1
    assert "missing.yaml: file not found" in r.output
    assert out.read_text() == "precious"


def test_design_output_dir_missing(tmp_path):
    m = tmp_path / "m.yaml"
    m.write_text(MODEL)
    r = invoke("design", m, "-o", tmp_path / "nodir" / "c.yaml")
    assert r.exit_code == 1 and "does not exist" in r.output


def test_usage_error_exit_2():
    r = invoke("design")
    assert r.exit_code == 2


def test_check_exit_codes(tmp_path):
    ctrl = tmp_path / "c.yaml"
    assert invoke("design", PAPER / "models" / "B_catI.yaml", "--config",
                  PAPER / "configs" / "table_II_B.yaml", "-o", ctrl).exit_code == 0
    r = invoke("check", ctrl, "--plant", PAPER / "models" / "B_catII.yaml")
    assert r.exit_code == 0 and "stable" in r.output and "holds" in r.output
    # actuator O's Table II design violates (A.16) at low frequency on its Category II plant,
    # where M(s) is unstable: no certificate either way, so a warning, exit 0
    octrl = tmp_path / "o.yaml"
    invoke("design", PAPER / "models" / "O_catI.yaml", "--config", PAPER / "configs" / "table_II_O.yaml",
           "-o", octrl)
    r = invoke("check", octrl, "--plant", PAPER / "models" / "O_catII.yaml")
    assert r.exit_code == 0 and "VIOLATED" in r.output and "warning:" in r.output
    assert "error:" not in r.output
    # a practical gate that fails exits 1 naming it
    r = invoke("check", octrl, "--plant", PAPER / "models" / "O_catII.yaml", "--min-phase-margin", "60")
    assert r.exit_code == 1 and "check fails: phase margin 50.96 deg" in r.output  # sampled
    r = invoke("check", octrl, "--plant", PAPER / "models" / "O_catII.yaml", "--min-phase-margin",
               "60", "--continuous")
    assert r.exit_code == 1 and "check fails: phase margin 51.24 deg" in r.output
    # unit mismatch
    plant = tmp_path / "p.yaml"
    plant.write_text(MODEL.replace("unit: mm", "unit: m"))
    r = invoke("check", ctrl, "--plant", plant)
    assert r.exit_code == 1 and "output unit 'm' differs" in r.output
    # a model given where a controller is expected
    r = invoke("check", plant, "--plant", plant)
    assert r.exit_code == 1 and "expected 'uie_lqg' or 'lqg'" in r.output


def test_schema_writes_json(tmp_path):
    r = invoke("schema", "-o", tmp_path)
    assert r.exit_code == 0
    doc = json.loads((tmp_path / "model.schema.json").read_text())
    assert "A" in doc["properties"] and doc["additionalProperties"] is False
    assert {p.name for p in tmp_path.iterdir()} >= {"model.schema.json", "design_config.schema.json",
                                                     "controller.schema.json"}


def test_python_m_entry_point():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "atbmw_tool", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and __version__ in r.stdout


def test_nearly_uncontrollable_model_warns_with_condition_number(tmp_path):
    # two modes 1e-9 apart in the input direction: controllable, but barely
    m = tmp_path / "m.yaml"
    m.write_text(MODEL.replace("A: [[0, 1], [0.0006, -14.75]]", "A: [[-1, 0], [0, -1.0001]]")
                 .replace("B: [[0.099], [11.36]]", "B: [[1], [1.0e-5]]").replace("C: [[1, 0]]", "C: [[1, 1]]"))
    r = runner.invoke(app, ["design", str(m), "-o", str(tmp_path / "c.yaml")])
    # the warning names the model (an unnamed spec by its file)
    assert "warning: the model 'm' is nearly uncontrollable: condition number" in r.output


def test_nearly_unobservable_model_warns_with_condition_number(tmp_path):
    # the dual case: two modes the output barely tells apart
    m = tmp_path / "m.yaml"
    m.write_text(MODEL.replace("A: [[0, 1], [0.0006, -14.75]]", "A: [[-1, 0], [0, -1.0001]]")
                 .replace("B: [[0.099], [11.36]]", "B: [[1], [1]]").replace("C: [[1, 0]]", "C: [[1, 1.0e-5]]"))
    r = runner.invoke(app, ["design", str(m), "-o", str(tmp_path / "c.yaml")])
    assert re.search(r"warning: the model 'm' is nearly unobservable: condition number 2e\+09 "
                     r"\(above 1e\+08\)", r.output), r.output


def test_debug_flag_shows_the_traceback(tmp_path):
    from atbmw_tool.errors import SpecError

    r = runner.invoke(app, ["--debug", "design", str(tmp_path / "missing.yaml"), "-o", str(tmp_path / "c.yaml")])
    assert r.exit_code != 0 and isinstance(r.exception, SpecError)
    r = runner.invoke(app, ["design", str(tmp_path / "missing.yaml"), "-o", str(tmp_path / "c.yaml")])
    assert r.exit_code == 1 and r.exception is None or isinstance(r.exception, SystemExit)
