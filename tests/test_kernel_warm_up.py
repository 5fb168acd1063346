"""The install-time warm-up caches the signatures real runs use, so a first run compiles
nothing: after ``precompile`` into an empty cache directory, ``atbmw simulate`` of a UIE-LQG
(another controller kind than the warm-up's PID), plain and saturated with quantization and
noise, adds no cache entry."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from atbmw_tool.cli.app import app

from .conftest import PAPER, ROOT


def _entries(cache: Path) -> list[str]:
    return sorted(p.name for p in cache.rglob("*.nbc"))


def _atbmw() -> list[str]:
    exe = Path(sys.executable).with_name("atbmw")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "atbmw_tool"]


HIGH_LIFT = ["-r", "high-lift", "--actuator", "B", "--duration", "2"]
SATURATED = ["-r", "step", "--duration", "1", "--u-limits", "-5", "5", "--quantization", "0.1",
             "--noise-std", "0.01", "--seed", "3"]


def test_warm_up_caches_the_signature_of_a_real_simulate(tmp_path):
    """The README's simulate, a high-lift run, compiles nothing after the warm-up."""
    _first_runs_compile_nothing(tmp_path, [HIGH_LIFT])


@pytest.mark.slow  # a second process, saturated, quantized and noisy (6 s)
def test_warm_up_caches_the_signatures_of_saturated_and_noisy_runs(tmp_path):
    _first_runs_compile_nothing(tmp_path, [HIGH_LIFT, SATURATED])


def _first_runs_compile_nothing(tmp_path, runs):
    ctrl = tmp_path / "B.yaml"
    r = CliRunner().invoke(app, ["design", str(PAPER / "models" / "B_catI.yaml"), "--config",
                                 str(PAPER / "configs" / "table_II_B.yaml"), "-o", str(ctrl)])
    assert r.exit_code == 0, r.output
    cache = tmp_path / "numba-cache"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    warm = subprocess.run([sys.executable, "-m", "atbmw_tool.simulation.warm", "lti"], env=env,
                          capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert warm.returncode == 0, warm.stderr
    before = _entries(cache)
    assert any(n.startswith("kernel._closed_loop_lti") for n in before), before
    for reference in runs:
        run = subprocess.run(_atbmw() + ["simulate", str(ctrl), "--plant",
                                         str(PAPER / "models" / "B_catII.yaml"), *reference,
                                         "-o", str(tmp_path / "run.parquet")],
                             env=env, capture_output=True, text=True, cwd=ROOT, timeout=600)
        assert run.returncode == 0, run.stderr
    assert _entries(cache) == before, "the first real run compiled a signature the warm-up missed"


def test_unknown_kernel_name_is_refused():
    from atbmw_tool.simulation.warm import precompile

    with pytest.raises(ValueError, match="unknown kernel 'gpu'"):
        precompile(("gpu",))
