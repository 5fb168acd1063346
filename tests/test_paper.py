import shutil

import yaml
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.paper import GAIN_ABS_TOL, KD_REL_TOL, run_paper

from .conftest import PAPER

runner = CliRunner()


def test_paper_tables_within_tolerance(tmp_path):
    res = run_paper(tmp_path)
    assert res.success, [(g.item, g.deviation) for g in res.failures]
    kd = [g for g in res.gates if g.item.endswith("K_d")]
    assert len(kd) == 10 and all(abs(g.deviation) <= KD_REL_TOL for g in kd)
    assert len([g for g in res.gates if not g.relative]) == 60
    for name in ("table_II", "table_V", "robustness_table_II"):
        assert (tmp_path / f"{name}.csv").stat().st_size > 100
        assert (tmp_path / f"{name}.md").read_text().startswith("# ")
    assert (tmp_path / "controllers" / "table_II_B.yaml").exists()
    assert all(abs(g.deviation) <= GAIN_ABS_TOL for g in res.gates if not g.relative)


def test_paper_tables_are_deterministic(tmp_path):
    run_paper(tmp_path / "a")
    run_paper(tmp_path / "b")
    for name in ("table_II.csv", "table_V.csv", "robustness_table_II.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_check_gate_fails_on_drift(tmp_path):
    data = tmp_path / "paper"
    shutil.copytree(PAPER, data)
    pub = yaml.safe_load((data / "published.yaml").read_text())
    pub["table_II"]["M"]["K_d"] = 38.0  # 1.4 % away from the regenerated 37.47
    (data / "published.yaml").write_text(yaml.safe_dump(pub))
    r = runner.invoke(app, ["paper", "--check", "-o", str(tmp_path / "out"), "--data", str(data)])
    assert r.exit_code == 1
    assert "M K_d" in r.output and "NO" in r.output
    r = runner.invoke(app, ["paper", "--check", "-o", str(tmp_path / "out2")])
    assert r.exit_code == 0, r.output
