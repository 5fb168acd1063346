"""CLI tests of design, paper, schema: exit codes, one-line messages, no partial outputs, warnings
that name their model, the controller's sample time, "did you mean"."""

import json
import re
import warnings

import pytest
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool import __version__, load
from atbmw_tool.cli.app import app
from atbmw_tool.errors import AtbmwWarning
from atbmw_tool.io.logs import read_log

from .conftest import CONFIG, MODEL, PAPER, ROOT, invoke, ok

runner = CliRunner()
MODELS = PAPER / "models"
CONFIGS = PAPER / "configs"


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


def test_the_uncontrollability_warning_names_its_model(tmp_path):
    lin = tmp_path / "lin.yaml"
    assert invoke("linearize", ROOT / "configs" / "pneumatic_cylinder.yaml", "-o", lin).exit_code == 0
    r = invoke("design", lin, "--config", ROOT / "configs" / "pneumatic_design.yaml", "-o", tmp_path / "c.yaml")
    assert r.exit_code == 0
    assert "warning: the model 'lin_linearized' is nearly uncontrollable" in r.output or \
        "warning: the model 'pneumatic_cylinder_linearized' is nearly uncontrollable" in r.output, r.output
    unnamed = tmp_path / "unnamed.yaml"
    unnamed.write_text("\n".join(ln for ln in lin.read_text().splitlines() if not ln.startswith("name:")))
    r = invoke("design", unnamed, "--config", ROOT / "configs" / "pneumatic_design.yaml", "-o", tmp_path / "d.yaml")
    assert "warning: the model 'unnamed' is nearly uncontrollable" in r.output, r.output
    # the paper's pneumatic case (atbmw paper --check) designs on the in-memory linearization
    cyl = at.load(ROOT / "configs" / "pneumatic_cylinder.yaml")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        at.design_uie_lqg(cyl.linearize(cyl.initial_state()), at.load(ROOT / "configs" / "pneumatic_design.yaml"))
    texts = [str(w.message) for w in caught if issubclass(w.category, AtbmwWarning)]
    assert any("the model 'pneumatic_cylinder' is nearly uncontrollable" in t for t in texts), texts


def test_debug_flag_shows_the_traceback(tmp_path):
    from atbmw_tool.errors import SpecError

    r = runner.invoke(app, ["--debug", "design", str(tmp_path / "missing.yaml"), "-o", str(tmp_path / "c.yaml")])
    assert r.exit_code != 0 and isinstance(r.exception, SpecError)
    r = runner.invoke(app, ["design", str(tmp_path / "missing.yaml"), "-o", str(tmp_path / "c.yaml")])
    assert r.exit_code == 1 and r.exception is None or isinstance(r.exception, SystemExit)


# ----------------------------------------------------------------- dt of the controller

def test_controller_spec_records_dt(tmp_path):
    ok("design", MODELS / "B_catI.yaml", "--dt", "0.002", "-o", tmp_path / "c.yaml")
    ok("design", MODELS / "B_catI.yaml", "--kind", "pid", "--dt", "0.0005", "-o", tmp_path / "p.yaml")
    ok("tune-pid", MODELS / "B_catI.yaml", "--dt", "0.004", "-o", tmp_path / "q.yaml")
    assert load(tmp_path / "c.yaml").dt == 0.002
    assert load(tmp_path / "p.yaml").dt == 0.0005
    assert load(tmp_path / "q.yaml").dt == 0.004
    # an old spec without dt reads as 0.001 s
    old = tmp_path / "old.yaml"
    old.write_text(re.sub(r"\ndt: [^\n]+\n", "\n", (tmp_path / "c.yaml").read_text(), count=1))
    assert "\ndt:" not in old.read_text()
    assert load(old).dt == 0.001
    # simulate runs at the spec's dt by default
    ok("simulate", tmp_path / "c.yaml", "-p", MODELS / "B_catII.yaml", "-r", "step", "--duration",
       "1", "-o", tmp_path / "run.parquet")
    log = read_log(tmp_path / "run.parquet")
    assert log.metadata["options"]["dt"] == 0.002 and log.n_rows == 501


# ----------------------------------------------------------------- did you mean

def test_did_you_mean_in_nested_blocks(tmp_path):
    cfg = (CONFIGS / "table_II_B.yaml").read_text()
    assert "\n  tau:" in cfg or "tau:" in cfg
    bad = tmp_path / "cfg.yaml"
    bad.write_text(cfg.replace("tau:", "tua:", 1))
    r = invoke("design", MODELS / "B_catI.yaml", "--config", bad, "-o", tmp_path / "c.yaml")
    assert r.exit_code == 1
    assert re.search(r"uie\.tua: unknown key \(did you mean `tau`\?\)", r.output), r.output
    bad.write_text(cfg.replace("kalman:", "kalmann:", 1))
    r = invoke("design", MODELS / "B_catI.yaml", "--config", bad, "-o", tmp_path / "c.yaml")
    assert "kalmann: unknown key (did you mean `kalman`?)" in r.output
    assert not (tmp_path / "c.yaml").exists()
