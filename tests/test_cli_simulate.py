"""CLI: simulate, nrte, linearize -- outputs, metadata, and bad input (exit 1, no file); a unit
mismatch names the file to convert (simulate, check, design --robust-to)."""

import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.io.logs import read_log, write_log

from .conftest import PAPER, ROOT

runner = CliRunner()
B_CATI = PAPER / "models" / "B_catI.yaml"
B_CATII = PAPER / "models" / "B_catII.yaml"
CONFIG_B = PAPER / "configs" / "table_II_B.yaml"


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def ctrl_B(tmp_path_factory):
    out = tmp_path_factory.mktemp("c") / "B.yaml"
    r = invoke("design", PAPER / "models" / "B_catI.yaml", "--config", PAPER / "configs" / "table_II_B.yaml",
               "-o", out)
    assert r.exit_code == 0, r.output
    return out


def test_simulate_writes_log_with_units_and_provenance(tmp_path, ctrl_B):
    out = tmp_path / "run.parquet"
    r = invoke("simulate", ctrl_B, "--plant", PAPER / "models" / "B_catII.yaml", "-r", "high-lift",
               "--actuator", "B", "--duration", "10", "-o", out)
    assert r.exit_code == 0, r.output
    log = read_log(out)
    assert {"t", "r", "y", "u", "u_c", "d_e_hat", "x_hat_1", "x_hat_2"} <= set(log.columns)
    assert log.units["y"] == "mm" and log.units["u"] == "V" and log.units["t"] == "s"
    meta = log.metadata
    assert len(meta["controller"]["sha256"]) == 64 and len(meta["plant"]["sha256"]) == 64
    assert meta["provenance"]["tool_version"] and "numpy" in meta["provenance"]["dependencies"]
    assert log.columns["t"][-1] == pytest.approx(10.0)


def test_simulate_is_reproducible(tmp_path, ctrl_B):
    args = [ctrl_B, "--plant", PAPER / "models" / "B_catII.yaml", "-r", "step", "--noise-std", "0.01",
            "--seed", "3", "--quantization", "0.1", "--u-limits", "-5", "5"]
    assert invoke("simulate", *args, "-o", tmp_path / "a.parquet").exit_code == 0
    assert invoke("simulate", *args, "-o", tmp_path / "b.parquet").exit_code == 0
    a = pq.read_table(tmp_path / "a.parquet")
    b = pq.read_table(tmp_path / "b.parquet")
    assert a.equals(b)


def test_nrte_command(tmp_path, ctrl_B):
    for cat in ("I", "II"):
        assert invoke("simulate", ctrl_B, "--plant", PAPER / "models" / f"B_cat{cat}.yaml", "-r",
                      "high-lift", "--actuator", "B", "-o", tmp_path / f"{cat}.parquet").exit_code == 0
    r = invoke("nrte", tmp_path / "I.parquet", tmp_path / "II.parquet")
    assert r.exit_code == 0
    value = float(r.output.split("NRTE     =")[1].split("%")[0])
    assert 0.1 < value < 6.0


def test_disturbance_expression_and_file(tmp_path, ctrl_B):
    out = tmp_path / "d.parquet"
    r = invoke("simulate", ctrl_B, "--plant", PAPER / "models" / "B_catII.yaml", "-r", "step",
               "--disturbance", "0.5*sin(2*pi*t)", "-o", out)
    assert r.exit_code == 0, r.output
    d = read_log(out).columns["d"]
    t = read_log(out).columns["t"]
    np.testing.assert_allclose(d, 0.5 * np.sin(2 * np.pi * t), atol=1e-12)
    src = tmp_path / "dist.parquet"
    write_log(src, {"t": t, "load": 0.2 * np.ones_like(t)}, units={"t": "s", "load": "V"})
    r = invoke("simulate", ctrl_B, "--plant", PAPER / "models" / "B_catII.yaml", "-r", "step",
               "--disturbance", f"{src}:load", "-o", tmp_path / "e.parquet")
    assert r.exit_code == 0, r.output
    np.testing.assert_allclose(read_log(tmp_path / "e.parquet").columns["d"], 0.2)


def test_linearize_and_pneumatic_run(tmp_path):
    lin = tmp_path / "lin.yaml"
    r = invoke("linearize", ROOT / "configs" / "pneumatic_cylinder.yaml", "-o", lin)
    assert r.exit_code == 0 and "4 states" in r.output
    ctrl = tmp_path / "c.yaml"
    assert invoke("design", lin, "--config", ROOT / "configs" / "pneumatic_design.yaml", "-o", ctrl).exit_code == 0
    out = tmp_path / "p.parquet"
    r = invoke("simulate", ctrl, "--plant", ROOT / "configs" / "pneumatic_cylinder.yaml", "-r",
               "high-lift-pneumatic", "--duration", "3", "-o", out)
    assert r.exit_code == 0, r.output
    log = read_log(out)
    assert log.units["d"] == "N"
    assert abs(log.columns["y"] - log.columns["r"]).max() < 0.5


def _ref_file(tmp_path, t, r, name="ref.parquet"):
    p = tmp_path / name
    write_log(p, {"t": np.asarray(t, float), "r": np.asarray(r, float)}, units={"t": "s", "r": "mm"})
    return p


BAD = [
    ("non-monotonic t", lambda p: _ref_file(p, [0, 0.002, 0.001, 0.003], [0, 0, 0, 0]), [],
     "not strictly increasing"),
    ("NaN in r", lambda p: _ref_file(p, [0, 0.001, 0.002], [0, np.nan, 0]), [], "column 'r' has NaN"),
    ("shorter than duration", lambda p: _ref_file(p, np.arange(0, 1.0, 0.001), np.zeros(1000)),
     ["--duration", "5"], "shorter than the requested duration"),
    ("unknown scenario", lambda p: "zigzag", [], "unknown scenario 'zigzag'"),
    ("bad expression", lambda p: "step", ["--disturbance", "t.__class__"], "at column 2"),
    ("bad u-limits", lambda p: "step", ["--u-limits", "5", "-5"], "u_limits must be two finite numbers"),
]


@pytest.mark.parametrize("label,ref,extra,match", BAD, ids=[b[0] for b in BAD])
def test_simulate_bad_input(tmp_path, ctrl_B, label, ref, extra, match):
    out = tmp_path / "out.parquet"
    r = invoke("simulate", ctrl_B, "--plant", PAPER / "models" / "B_catII.yaml", "-r", ref(tmp_path),
               *extra, "-o", out)
    assert r.exit_code == 1, r.output
    assert r.output.startswith("error: ") and match in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_simulate_unit_mismatch(tmp_path, ctrl_B):
    plant = tmp_path / "p.yaml"
    plant.write_text((PAPER / "models" / "B_catII.yaml").read_text().replace("unit: mm", "unit: m"))
    out = tmp_path / "out.parquet"
    r = invoke("simulate", ctrl_B, "--plant", plant, "-r", "step", "-o", out)
    assert r.exit_code == 1 and "output unit 'm' differs" in r.output and str(plant) in r.output
    assert not out.exists()


def test_unit_mismatch_names_the_file_to_convert(tmp_path):
    ctrl = tmp_path / "ctrl.yaml"
    assert invoke("design", B_CATI, "--config", CONFIG_B, "-o", ctrl).exit_code == 0
    plant = tmp_path / "plant_m.yaml"
    plant.write_text(B_CATII.read_text().replace("unit: mm", "unit: m"))
    for args in (["check", ctrl, "--plant", plant],
                 ["simulate", ctrl, "--plant", plant, "-r", "step", "-o", tmp_path / "r.parquet"]):
        r = invoke(*args)
        assert r.exit_code == 1
        assert f"(convert {plant} to mm, or redesign {ctrl} from a model in m)" in r.output, r.output
        assert f"the output unit of the model {ctrl} was designed from" in r.output
    r = invoke("design", B_CATI, "--bandwidth", "10", "--robust-to", plant, "-o", tmp_path / "x.yaml")
    assert r.exit_code == 1 and f"convert {plant} to mm" in r.output and str(B_CATI) in r.output


def test_simulate_metadata_is_json(tmp_path, ctrl_B):
    out = tmp_path / "run.parquet"
    invoke("simulate", ctrl_B, "--plant", PAPER / "models" / "B_catII.yaml", "-r", "step", "-o", out)
    meta = json.loads(pq.read_schema(out).metadata[b"atbmw"])
    assert meta["units"]["d_e_hat"] == "V" and meta["reference"] == "step"
