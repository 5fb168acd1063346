"""The compiled closed-loop kernel: oracle (NUMBA_DISABLE_JIT), determinism, cache, imports."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from .conftest import ROOT

CASES = ROOT / "tests" / "kernel_cases.py"


def run_cases(tmp: Path, name: str, **env) -> dict[str, np.ndarray]:
    out = tmp / f"{name}.npz"
    full = {**os.environ, **env}
    subprocess.run([sys.executable, str(CASES), str(out)], check=True, env=full, cwd=ROOT,
                   timeout=600)
    with np.load(out) as f:
        return {k: f[k] for k in f.files}


@pytest.fixture(scope="module")
def jitted(tmp_path_factory):
    return run_cases(tmp_path_factory.mktemp("jit"), "jit", NUMBA_DISABLE_JIT="0")


@pytest.mark.slow  # every case through the pure Python oracle (NUMBA_DISABLE_JIT): about 6 s
def test_kernel_matches_pure_python_oracle(jitted, tmp_path):
    """The same kernel run as plain Python (NUMBA_DISABLE_JIT=1), every case."""
    oracle = run_cases(tmp_path, "oracle", NUMBA_DISABLE_JIT="1")
    assert set(oracle) == set(jitted)
    cases = {k.split("/")[0] for k in jitted}
    assert cases == {"lti", "lqg", "saturation", "quantization_noise", "pid_anti_windup",
                     "continuous_exact", "continuous_substeps", "pneumatic", "batch", "bumpless",
                     "friction", "friction_batch"}
    for key, ref in oracle.items():
        got = jitted[key]
        assert got.shape == ref.shape, key
        scale = max(float(np.nanmax(np.abs(ref))) if ref.size else 0.0, 1e-300)
        dev = np.nanmax(np.abs(got.astype(float) - ref.astype(float))) / scale if ref.size else 0.0
        assert dev <= 1e-12, f"{key}: relative deviation {dev:.3g}"
        np.testing.assert_array_equal(np.isnan(got.astype(float)), np.isnan(ref.astype(float)))


def test_cases_exercise_what_they_claim(jitted):
    u, u_c = jitted["saturation/u"], jitted["saturation/u_c"]
    assert np.abs(u).max() == 10.0 and np.abs(u_c).max() > 10.0
    q = jitted["quantization_noise/y_meas"] / 0.1
    np.testing.assert_allclose(q, np.round(q), atol=1e-9)
    # back-calculation: the PID's unsaturated output returns from beyond the limit
    pid_u, pid_uc = jitted["pid_anti_windup/u"], jitted["pid_anti_windup/u_c"]
    assert np.mean(pid_u != pid_uc) > 0.05 and np.abs(pid_u).max() == 5.0
    assert jitted["pneumatic/plant_states"].shape == (400, 4)
    stable = jitted["batch/stable"]
    assert stable[:-1].all() and not stable[-1] and np.isnan(jitted["batch/nrte"][-1])
    frac = jitted["batch/saturated_fraction"][:-1]
    assert ((frac > 0) & (frac < 1)).all()
    assert not jitted["batch/wound_up"][-1]  # the unstable member is not counted as wound up
    # the bumpless start: the LQG's observer and integral state start at rest at 10 mm
    assert jitted["bumpless/y"][0] == 10.0  # B Cat II is held at 10 mm by -1.642 V
    a21, a22, b1, b2 = 5.49, -59.61, 0.113, 26.7  # A x + B u = 0 with x1 = 10
    assert jitted["bumpless/u"][0] == pytest.approx(-a21 * 10 / (b2 - a22 * b1), rel=1e-9)
    assert np.mean(np.abs(jitted["bumpless/u"]) == 3.0) > 0.05  # and the chirp saturates it
    # the 10 s friction run saturates and reverses its velocity at the triangle's corners
    assert jitted["friction/t"].size == 10000 and np.abs(jitted["friction/u"]).max() == 4.0
    assert np.sum(np.diff(np.sign(jitted["friction/plant_states"][:, 1])) != 0) >= 10


@pytest.mark.slow  # the kernels in two fresh processes (1 and 2 threads): about 5 s
def test_byte_identical_across_runs_and_thread_counts(jitted, tmp_path):
    one = run_cases(tmp_path, "one", NUMBA_NUM_THREADS="1")
    two = run_cases(tmp_path, "two", NUMBA_NUM_THREADS="2")
    for key in jitted:
        assert one[key].tobytes() == jitted[key].tobytes(), key
        assert two[key].tobytes() == jitted[key].tobytes(), key


def test_batch_matches_single_runs_with_noise_and_quantization():
    import atbmw_tool as at
    from atbmw_tool.simulation.engine import SimulationOptions, StartState, simulate, simulate_batch
    from atbmw_tool.simulation.references import scenario

    from .conftest import PAPER

    ctrl = at.design_uie_lqg(at.load(PAPER / "models" / "L_catI.yaml"),
                             at.load(PAPER / "configs" / "table_II_L.yaml"))
    plant = at.load(PAPER / "models" / "L_catII.yaml")
    t, r = scenario("step:5", duration=2.5)
    plants = [plant.replace(A=plant.A * s) for s in (1.0, 0.95)]
    res = simulate_batch(ctrl, plants, t, r, options=SimulationOptions(u_limits=(-2.0, 2.0), quantization=0.1))
    for j, p in enumerate(plants):
        single = simulate(ctrl, p, t, r, options=SimulationOptions(u_limits=(-2.0, 2.0), quantization=0.1))
        e = single.y - single.r
        assert res.rms_error[j] == pytest.approx(np.sqrt(np.mean(e * e)), rel=1e-12)
        assert res.iae[j] == pytest.approx(np.abs(e).sum() * 1e-3, rel=1e-12)
        assert res.saturated_fraction[j] == np.mean(single.u != single.u_c)
        assert res.max_abs_u[j] == np.abs(single.u).max()


# ----------------------------------------------------------------- JIT cache and imports

SNIPPET = """
import numpy as np
from atbmw_tool.models import StateSpaceModel
from atbmw_tool.synthesis.pid import PidController
from atbmw_tool.simulation.engine import SimulationOptions, simulate
from atbmw_tool.simulation import kernel
t = np.linspace(0, 1, 1001)
simulate(PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=1.0), StateSpaceModel(A=[[-1.0]], B=[[1.0]],
         C=[[1.0]]), t, np.ones_like(t), options=SimulationOptions(u_limits=(-1, 1)))
print(sum(kernel._closed_loop_lti.stats.cache_hits.values()), sum(kernel._closed_loop_lti.stats.cache_misses.values()))
"""


@pytest.mark.slow
@pytest.mark.parametrize("how", ["user-wide", "NUMBA_CACHE_DIR"])
def test_jit_cache_falls_back_to_a_user_directory_when_the_package_is_read_only(how):
    base = Path(tempfile.mkdtemp(prefix="atbmw-ro-"))
    try:
        os.chmod(base, 0o755)
        pkg = base / "site"
        shutil.copytree(ROOT / "atbmw_tool", pkg / "atbmw_tool",
                        ignore=shutil.ignore_patterns("__pycache__"))
        cache = base / "cache"
        cache.mkdir()
        # Read-only for a normal user; root ignores the mode bits, so a plain file where
        # numba would create the in-tree cache directory makes that location unwritable too.
        (pkg / "atbmw_tool" / "simulation" / "__pycache__").write_text("read-only\n")
        for d, _, files in os.walk(pkg):
            os.chmod(d, 0o555)
        env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
        env.update(PYTHONPATH=str(pkg), HOME=str(cache), PYTHONDONTWRITEBYTECODE="1")
        if how == "user-wide":
            env["XDG_CACHE_HOME"] = str(cache)
        else:
            env["NUMBA_CACHE_DIR"] = str(cache / "numba-dir")
        runs = [subprocess.run([sys.executable, "-c", SNIPPET], env=env, capture_output=True,
                               text=True, timeout=300, cwd=base)
                for _ in range(2)]
        for p in runs:
            assert p.returncode == 0, p.stderr
        (hits0, misses0), (hits1, misses1) = (map(int, p.stdout.split()) for p in runs)
        assert misses0 == 1 and hits0 == 0      # compiled and written to the fallback
        assert hits1 == 1 and misses1 == 0      # loaded from it by a fresh process
        index = list(cache.rglob("kernel._closed_loop_lti-*.nbi"))
        assert index, "no cache index in the user directory"
        if how == "NUMBA_CACHE_DIR":
            assert all("numba-dir" in str(p) for p in index)
        assert not list(pkg.rglob("*.nbi")), "wrote into the read-only package"
        assert all(str(p).startswith(str(cache)) for p in cache.rglob("*.nbc"))
    finally:
        for d, _, _ in os.walk(base):
            os.chmod(d, 0o755)
        shutil.rmtree(base, ignore_errors=True)


IMPORT_PROBE = """
import sys
from typer.testing import CliRunner
from atbmw_tool.cli.app import app
r = CliRunner().invoke(app, sys.argv[1:])
assert r.exit_code == 0, r.output
print("numba" in sys.modules)
"""


@pytest.mark.parametrize("args,imports_numba", [
    (["--help"], False),
    (["design", "{models}/B_catI.yaml", "--config", "{configs}/table_II_B.yaml", "-o", "{tmp}/c.yaml"], False),
    (["linearize", "{root}/configs/pneumatic_cylinder.yaml", "-o", "{tmp}/lin.yaml"], False),
    (["simulate", "{tmp}/c.yaml", "--plant", "{models}/B_catII.yaml", "-r", "step", "--duration", "1",
      "-o", "{tmp}/run.parquet"], True),
])
def test_commands_that_do_not_simulate_never_import_numba(tmp_path, args, imports_numba):
    from .conftest import PAPER

    if args[0] == "simulate":  # needs the controller of the design row
        subprocess.run([sys.executable, "-c", IMPORT_PROBE, "design", str(PAPER / "models" / "B_catI.yaml"),
                        "--config", str(PAPER / "configs" / "table_II_B.yaml"), "-o", str(tmp_path / "c.yaml")],
                       check=True, capture_output=True, cwd=ROOT)
    fmt = {"models": PAPER / "models", "configs": PAPER / "configs", "tmp": tmp_path, "root": ROOT}
    p = subprocess.run([sys.executable, "-c", IMPORT_PROBE] + [a.format(**fmt) for a in args],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().splitlines()[-1] == str(imports_numba)
