"""atbmw sweep: sampling, batched margins, the summary, the Dask engine, and a PID swept (on
the nominal model it records, or on the plant, with a warning, when it records none).

The engine tests run a real embedded LocalCluster and a real ``dask scheduler`` plus
``dask worker`` processes started here on 127.0.0.1 (and stopped): determinism across
worker counts, chunk sizes and an external scheduler; a worker killed mid-sweep; Ctrl-C and
``--resume``.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.stats import binom
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool.cli.app import app
from atbmw_tool.synthesis import design_uie_lqg
from atbmw_tool.analysis.margins import loop_margins
from atbmw_tool.analysis.robustness import check_robustness
from atbmw_tool.analysis.sampled import sampled_margins
from atbmw_tool.errors import DataError, DesignError
from atbmw_tool.io.convert import load, save
from atbmw_tool.simulation.engine import SimulationOptions, closed_loop_discrete, simulate
from atbmw_tool.simulation.metrics import nrte
from atbmw_tool.sweeps.loops import batch_margins, closed_loop_radius
from atbmw_tool.io.option_text import parse_perturbation, parse_spec
from atbmw_tool.sweeps.sampling import SamplingPlan, parameter_entry, sample_plants
from atbmw_tool.sweeps.summary import clopper_pearson_upper, summarize
from atbmw_tool.options import SweepOptions
from atbmw_tool.workflows.sweep import read_rows, sweep_file


def run_sweep(controller, plant, out, **options):
    """``sweep_file`` with the options given by keyword."""
    return sweep_file(controller, plant, out, SweepOptions(**options))

from .conftest import PAPER

B_CATI = PAPER / "models" / "B_catI.yaml"
B_CATII = PAPER / "models" / "B_catII.yaml"
CONFIG_B = PAPER / "configs" / "table_II_B.yaml"
PERTURB = ["a21=±20%", "a22=±20%", "b1=+-20%", "b2=±20%"]
VENV_BIN = Path(sys.executable).parent
runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def nominal():
    return load(B_CATI)


@pytest.fixture(scope="module")
def controller(nominal):
    return design_uie_lqg(nominal, load(CONFIG_B))


@pytest.fixture(scope="module")
def ctrl_path(tmp_path_factory, controller):
    p = tmp_path_factory.mktemp("ctrl") / "ctrl_B.yaml"
    save(controller, p)
    return p


def _plan(nominal, **kw):
    return SamplingPlan(nominal, perturbations=tuple(parse_perturbation(p, nominal) for p in PERTURB),
                        **kw)


# ----------------------------------------------------------------- sampling

def test_parameter_names_are_one_based(nominal):
    assert parameter_entry("a21", nominal) == ("A", 1, 0)
    assert parameter_entry("A[2,1]", nominal) == ("A", 1, 0)
    assert parameter_entry("b2", nominal) == ("B", 1, 0)
    assert parameter_entry("C[1,2]", nominal) == ("C", 0, 1)
    for bad in ("a31", "A[0,1]", "b3", "k1", "a2", "A[2]"):
        with pytest.raises(DataError, match="unknown parameter"):
            parameter_entry(bad, nominal)


def test_perturbation_syntax_and_sign_rule(nominal):
    assert parse_perturbation("a22=±20%", nominal) == parse_perturbation(" a22 = +-20 % ", nominal)
    with pytest.raises(DataError, match="expected NAME=±P%"):
        parse_perturbation("a22=20", nominal)
    with pytest.raises(DataError, match="is 0 in the nominal model"):
        parse_perturbation("A[1,1]=±10%", nominal)
    # a22 and a21 only move poles: allowed past 100 %; the gain entries are not.
    assert parse_perturbation("a22=±150%", nominal).percent == 150
    assert parse_perturbation("a21=±300%", nominal).percent == 300
    for text in ("b1=±100%", "b2=±150%", "A[1,2]=±150%", "c1=±100%"):
        with pytest.raises(DataError, match="flips the sign of the plant's gain"):
            parse_perturbation(text, nominal)
    # b2 reaching exactly 0 leaves b2 - a22 b1 > 0: the gain keeps its sign.
    assert parse_perturbation("b2=±100%", nominal).percent == 100


def test_each_plant_depends_only_on_seed_and_id(nominal):
    plan = _plan(nominal, seed=7, extra_lag=(1e-3, 4e-3), delay=(5e-4, 2e-3))
    _, all_values = sample_plants(plan, np.arange(50))
    _, some = sample_plants(plan, [41, 3])
    np.testing.assert_array_equal(some, all_values[[41, 3]])
    _, other_seed = sample_plants(_plan(nominal, seed=8), np.arange(50))
    assert not np.allclose(other_seed[:, :4], all_values[:, :4])
    # uniform within ±20 %, and filling it
    rel = all_values[:, :4] / np.array([0.0006, -14.75, 0.099, 11.36]) - 1
    assert np.abs(rel).max() <= 0.2 and np.abs(rel).max() > 0.17
    assert np.all((all_values[:, 4] >= 1e-3) & (all_values[:, 4] <= 4e-3))


def test_normal_reads_p_as_three_sigma(nominal):
    plan = SamplingPlan(nominal, perturbations=(parse_perturbation("a22=±30%", nominal),),
                        distribution="normal", seed=1)
    _, v = sample_plants(plan, np.arange(4000))
    rel = v[:, 0] / -14.75 - 1
    assert np.abs(rel).max() <= 0.3
    assert abs(rel.std() - 0.1) < 0.005      # sigma = P / 3 (truncation at 3 sigma: -1.4 %)


def test_appended_lag_and_pade_delay(nominal):
    tau, d = 3e-3, 2e-3
    aug = sample_plants(SamplingPlan(nominal, extra_lag=(tau, tau), delay=(d, d)), [0])[0][0]
    assert aug.n_states == nominal.n_states + 4
    w = np.array([1.0, 30.0, 200.0])
    from atbmw_tool.lti.freqresp import siso_response

    def resp(m):
        return siso_response(m.A, m.B, m.C, m.D, 1j * w)

    exact = np.exp(-1j * w * d) / (1j * w * tau + 1)
    # Padé (3,3): relative error (w d)^7 / 4.3e5 = 1.6e-8 at w d = 0.4
    np.testing.assert_allclose(resp(aug) / resp(nominal), exact, rtol=3e-8)


# ----------------------------------------------------------------- loops and margins

def test_closed_loop_radius_matches_the_sampled_closed_loop(controller, nominal):
    from atbmw_tool.lti.discretize import zoh

    plants, _ = sample_plants(_plan(nominal, seed=2, delay=(1e-3, 3e-3)), np.arange(6))
    radius = closed_loop_radius(controller, plants, 1e-3)
    k = controller.as_lti(1e-3)
    for p, rad in zip(plants, radius):
        Ad, Bd = zoh(p.A, p.B, 1e-3)
        ref = np.abs(np.linalg.eigvals(closed_loop_discrete(k, Ad, Bd, p.C).A)).max()
        assert rad == pytest.approx(ref, rel=1e-12)


def _same(a, b, tol=1e-6):
    """Equal to ``tol``, or both the same infinity."""
    return a == b if np.isinf(a) or np.isinf(b) else abs(a - b) <= tol


def test_batch_margins_match_sampled_margins_loop_margins_and_robustness(controller, nominal):
    plan = _plan(nominal, seed=4, extra_lag=(1e-3, 5e-3), delay=(5e-4, 2e-3))
    plants, _ = sample_plants(plan, np.arange(40))
    bare, _ = sample_plants(_plan(nominal, seed=4), np.arange(3))
    cat2 = load(B_CATII)
    for group in (plants[-3:], bare + [cat2, replace(cat2, delay=2.5e-3)]):
        bm = batch_margins(controller, nominal, group)
        for j, p in enumerate(group):
            sm = sampled_margins(controller, p)
            assert _same(bm.phase_margin[j], sm.phase_margin)
            assert _same(bm.gain_margin_db[j], sm.gain_margin_db)
            assert _same(bm.upward_gain_margin_db[j], sm.upward_gain_margin_db)
            assert _same(bm.downward_gain_margin_db[j], sm.downward_gain_margin_db)
            if p.delay:
                assert np.isnan(bm.small_gain_margin[j])
                continue
            assert bm.small_gain_margin[j] == pytest.approx(check_robustness(controller, p).margin,
                                                            abs=1e-6)
        group = [p for p in group if not p.delay]
        bc = batch_margins(controller, nominal, group, continuous=True)
        for j, p in enumerate(group):
            lm = loop_margins(controller, plant=p)
            assert _same(bc.phase_margin[j], lm.phase_margin)
            assert _same(bc.gain_margin_db[j], lm.gain_margin_db)
            assert _same(bc.downward_gain_margin_db[j], lm.downward_gain_margin_db)
    # B Cat II: the sampled loop's gain margin is two-sided (a lower one, and an upper one at
    # a phase crossover the sampling adds, which the continuous loop lacks), and its headline
    # margins are not the continuous loop's.
    gms = sampled_margins(controller, cat2).gain_margins
    assert (gms < 1).any() and (gms > 1).any()
    assert not (loop_margins(controller, plant=cat2).gain_margins > 1).any()
    sampled, continuous = (batch_margins(controller, nominal, [cat2], continuous=c)
                           for c in (False, True))
    assert abs(sampled.gain_margin_db[0] - continuous.gain_margin_db[0]) > 0.1
    assert abs(sampled.phase_margin[0] - continuous.phase_margin[0]) > 0.1


def test_batch_margins_no_crossover_is_infinite_as_sampled_margins():
    from atbmw_tool.models import StateSpaceModel
    from atbmw_tool.synthesis.pid import PidController

    low_gain = PidController(K_P=0.1, K_I=0.0, K_D=0.0, N=100.0, dt=1e-3)
    plant = StateSpaceModel([[-1.0]], [[1.0]], [[1.0]])
    bm = batch_margins(low_gain, plant, [plant])
    sm = sampled_margins(low_gain, plant)
    assert bm.phase_margin[0] == sm.phase_margin == np.inf       # |L| < 1 everywhere
    assert _same(bm.gain_margin_db[0], sm.gain_margin_db)        # z = -1 is a phase crossover
    bc = batch_margins(low_gain, plant, [plant], continuous=True)
    assert bc.phase_margin[0] == bc.gain_margin_db[0] == np.inf
    with pytest.raises(DesignError, match="delay"):
        batch_margins(low_gain, plant, [replace(plant, delay=1e-3)], continuous=True)


# ----------------------------------------------------------------- summary

def test_clopper_pearson_against_the_binomial():
    assert clopper_pearson_upper(0, 300) == pytest.approx(1 - 0.05 ** (1 / 300), rel=1e-12)
    for k, n in ((3, 100), (17, 400), (1, 10)):
        p = clopper_pearson_upper(k, n)
        assert binom.cdf(k, n, p) == pytest.approx(0.05, abs=1e-9)
    assert clopper_pearson_upper(5, 5) == 1.0


def test_spec_grammar_is_strict():
    assert parse_spec("nrte<=5").passes(np.array([5.0, 5.1])).tolist() == [True, False]
    assert parse_spec("phase_margin > 30").passes(np.array([30.0, 31.0])).tolist() == [False, True]
    for bad in ("nrte<=5; import os", "nrte == 5", "__import__('os')<=1", "nrte<=1e999", "foo<=1",
                "nrte<=x"):
        with pytest.raises(DataError):
            parse_spec(bad)


def test_summary_counts_yields_quantiles_worst():
    rng = np.random.default_rng(0)
    v = rng.uniform(0, 10, 1000)
    cols = {"id": np.arange(1000), "stable": np.ones(1000, bool), "nrte": v, "a": v * 2}
    cols["stable"][7] = False
    s = summarize(cols, [parse_spec("nrte<=5")], ["a"])
    fails = int(np.sum(~((v <= 5) & cols["stable"])))
    assert s["failures"] == fails and s["unstable"] == 1
    assert s["yield"]["nrte<=5"] == pytest.approx(1 - fails / 1000)
    assert s["quantiles"]["nrte"]["p95"] == pytest.approx(np.percentile(np.delete(v, []), 95))
    assert s["worst"]["nrte"]["id"] == 7 and s["worst"]["nrte"]["parameters"]["a"] == 2 * v[7]
    assert s["failure_probability_upper"] == pytest.approx(clopper_pearson_upper(fails, 1000))


# ----------------------------------------------------------------- the engine

DURATION = 2.0   # the step is at t = 1 s
COMMON = dict(reference="step", duration=DURATION, n=60, perturb=PERTURB, specs=["nrte<=6"],
              extra_lag="0.001:0.003")


def _rows(directory):
    return read_rows(directory)


def _same_rows(a, b):
    assert set(a) == set(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.fixture(scope="module")
def reference_sweep(tmp_path_factory, ctrl_path):
    out = tmp_path_factory.mktemp("ref") / "sweep"
    res = run_sweep(ctrl_path, B_CATI, out, seed=11, workers=1, chunk=60, margins=True, **COMMON)
    return out, res


def test_rows_are_real_simulations(reference_sweep, controller):
    out, res = reference_sweep
    rows = _rows(out)
    assert rows["id"].tolist() == list(range(60))
    assert res.summary["n"] == 60 and res.summary["failures"] == int(np.sum(
        ~(rows["stable"] & (rows["nrte"] <= 6))))
    # An independent single run of plant 5 gives the row's NRTE and error norms.
    plan = _plan(load(B_CATI), seed=11, extra_lag=(1e-3, 3e-3))
    plants, values = sample_plants(plan, [5])
    np.testing.assert_array_equal(values[0], [rows[c][5] for c in plan.columns])
    from atbmw_tool.simulation.references import scenario

    t, r = scenario("step", duration=DURATION, dt=1e-3)
    nom = simulate(controller, controller.nominal_model, t, r)
    run = simulate(controller, plants[0], t, r)
    assert rows["nrte"][5] > 0.1
    assert rows["nrte"][5] == pytest.approx(nrte(nom.y, run.y, nom.r), rel=1e-6)
    assert rows["rms_error"][5] == pytest.approx(np.sqrt(np.mean((run.y - run.r) ** 2)), rel=1e-6)
    assert rows["max_abs_u"][5] == pytest.approx(np.abs(run.u).max(), rel=1e-6)
    sm = sampled_margins(controller, plants[0], dt=1e-3)      # the loop that ran, as check
    assert rows["phase_margin"][5] == pytest.approx(sm.phase_margin, abs=1e-6)
    assert rows["gain_margin_db"][5] == pytest.approx(sm.gain_margin_db, abs=1e-6)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["yield"]["nrte<=6"] == pytest.approx(np.mean(rows["stable"] & (rows["nrte"] <= 6)))
    assert "Clopper-Pearson" in (out / "summary.md").read_text()


@pytest.mark.slow  # sweeps on one and on two workers, several chunk sizes: about 8 s
def test_deterministic_across_workers_and_chunks(reference_sweep, ctrl_path, tmp_path):
    ref = _rows(reference_sweep[0])
    run_sweep(ctrl_path, B_CATI, tmp_path / "w2", seed=11, workers=2, chunk=7, margins=True,
               **COMMON)
    _same_rows(_rows(tmp_path / "w2"), ref)
    assert len(list((tmp_path / "w2" / "runs").glob("part-*.parquet"))) == 9


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class DaskCluster:
    """A real ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1."""

    def __init__(self, n_workers: int, tmp: Path):
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        dask = str(VENV_BIN / "dask")
        self.log = open(tmp / "dask.log", "w")
        self.scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port",
                                           str(self.port), "--no-dashboard"], stdout=self.log,
                                          stderr=subprocess.STDOUT)
        self.workers = [subprocess.Popen([dask, "worker", self.address, "--nthreads", "1",
                                          "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"],
                                         stdout=self.log, stderr=subprocess.STDOUT)
                        for _ in range(n_workers)]
        from distributed import Client

        with Client(self.address, timeout="30s") as c:
            c.wait_for_workers(n_workers, timeout=60)

    def stop(self):
        for p in self.workers + [self.scheduler]:
            if p.poll() is None:
                p.terminate()
        for p in self.workers + [self.scheduler]:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        self.log.close()


@pytest.mark.slow  # starts `dask scheduler` and a `dask worker`: about 10 s
def test_external_scheduler_gives_the_same_rows(reference_sweep, ctrl_path, tmp_path):
    cluster = DaskCluster(1, tmp_path)
    try:
        run_sweep(ctrl_path, B_CATI, tmp_path / "ext", seed=11, scheduler=cluster.address,
                   chunk=25, margins=True, **COMMON)
    finally:
        cluster.stop()
    _same_rows(_rows(tmp_path / "ext"), _rows(reference_sweep[0]))


@pytest.mark.slow  # an external cluster of two workers, one killed: about 15 s
def test_worker_killed_mid_sweep(ctrl_path, tmp_path):
    kw = dict(COMMON, n=64, duration=30.0)
    run_sweep(ctrl_path, B_CATI, tmp_path / "ref", seed=3, workers=1, chunk=64, **kw)
    cluster = DaskCluster(2, tmp_path)
    out = tmp_path / "killed"
    errors = []

    def run():
        try:
            run_sweep(ctrl_path, B_CATI, out, seed=3, scheduler=cluster.address, chunk=4, **kw)
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    th = threading.Thread(target=run)
    try:
        th.start()
        deadline = time.time() + 120
        while time.time() < deadline and not list((out / "runs").glob("part-*.parquet")):
            time.sleep(0.05)
        at_kill = len(list((out / "runs").glob("part-*.parquet")))
        cluster.workers[0].send_signal(signal.SIGKILL)
        assert 1 <= at_kill < 16, at_kill      # killed while tasks were still running
        th.join(timeout=300)
        assert not th.is_alive()
    finally:
        cluster.stop()
    assert not errors, errors
    rows = _rows(out)
    assert rows["id"].tolist() == list(range(64))      # every plant exactly once
    _same_rows(rows, _rows(tmp_path / "ref"))
    assert cluster.workers[0].returncode == -signal.SIGKILL


@pytest.mark.slow  # three sweeps (signalled, resumed, reference): about 12 s
def test_ctrl_c_leaves_complete_parts_and_resume_finishes(ctrl_path, tmp_path):
    out = tmp_path / "sweep"
    args = [str(VENV_BIN / "atbmw"), "sweep", str(ctrl_path), "--plant", str(B_CATI), "-r", "step",
            "--duration", "5", "--n", "40", "--chunk", "2", "--seed", "5", "--workers", "1",
            "--quiet", "-o", str(out)] + sum((["--perturb", p] for p in PERTURB), [])
    # A child of a background job inherits SIGINT ignored (CI runs so); restore the default
    # so the child installs its handler, as in a terminal. The readiness marker: the sweep
    # prints "atbmw-trace: step sweep" before the first chunk and after each one.
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "ATBMW_TRACE": "1"},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    steps = 0
    for line in proc.stderr:
        steps += line.strip() == "atbmw-trace: step sweep"
        if steps == 3:  # two chunks done
            break
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, (stdout, stderr)
    assert "rerun with --resume" in stderr
    parts = sorted((out / "runs").glob("part-*.parquet"))
    assert 2 <= len(parts) < 20  # the signal comes well before the end
    assert not list((out / "runs").glob(".*.tmp"))
    import pyarrow.parquet as pq

    for p in parts:  # complete files only
        assert pq.read_table(p).num_rows == 2
    r = subprocess.run(args + ["--resume"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "of 20 chunks run" in r.stdout
    rows = _rows(out)
    assert rows["id"].tolist() == list(range(40))
    run_sweep(ctrl_path, B_CATI, tmp_path / "ref", seed=5, workers=1, chunk=40, reference="step",
               duration=5.0, n=40, perturb=PERTURB)
    _same_rows(rows, _rows(tmp_path / "ref"))


def test_cli_sweep_and_resume_refusals(ctrl_path, tmp_path):
    out = tmp_path / "s"
    r = runner.invoke(app, ["sweep", str(ctrl_path), "--plant", str(B_CATI), "-r", "step",
                            "--duration", "0.5", "--n", "8", "--seed", "1", "--perturb", "a22=±10%",
                            "-o", str(out)])
    assert r.exit_code == 1 and "alpha_I is 0, so NRTE" in r.output and not out.exists(), r.output
    base = ["sweep", str(ctrl_path), "--plant", str(B_CATI), "-r", "step", "--duration", "1.5",
            "--n", "8", "--seed", "1", "--perturb", "a22=±10%", "--workers", "1", "-o", str(out)]
    r = runner.invoke(app, base + ["--spec", "nrte<=50"])
    assert r.exit_code == 0, r.output
    assert "8 plants" in r.output and "yield nrte<=50: 100.00 %" in r.output
    r = runner.invoke(app, base + ["--resume", "--seed", "2"])
    assert r.exit_code == 1 and "differs from the one in the directory in key seed" not in r.output
    assert "--resume: this sweep differs from the one in the directory in seed" in r.output
    r = runner.invoke(app, base + ["--resume"])  # nothing left to run: just the summary again
    assert r.exit_code == 0 and "0 of 1 chunks run" in r.output, r.output


def test_plants_from_a_directory(ctrl_path, tmp_path, controller):
    d = tmp_path / "plants"
    d.mkdir()
    for name in ("B_catI", "B_catII"):
        (d / f"{name}.yaml").write_text((PAPER / "models" / f"{name}.yaml").read_text())
    run_sweep(ctrl_path, B_CATI, tmp_path / "out", seed=0, workers=1, reference="step",
               duration=DURATION, plants=d)
    rows = _rows(tmp_path / "out")
    assert rows["nrte"][0] == pytest.approx(0.0, abs=1e-9)   # the nominal plant itself
    from atbmw_tool.simulation.references import scenario

    t, r = scenario("step", duration=DURATION, dt=1e-3)
    nom = simulate(controller, controller.nominal_model, t, r)
    run = simulate(controller, load(B_CATII), t, r)
    assert rows["nrte"][1] > 1.0
    assert rows["nrte"][1] == pytest.approx(nrte(nom.y, run.y, nom.r), rel=1e-6)


def test_report_sweep(reference_sweep, tmp_path):
    out, _ = reference_sweep
    r = runner.invoke(app, ["report", "--sweep", str(out), "-o", str(tmp_path / "rep")])
    assert r.exit_code == 0, r.output
    figs = sorted(p.name for p in (tmp_path / "rep" / "figures").glob("*.png"))
    assert "parameters.png" in figs and "hist_nrte.png" in figs and "hist_phase_margin.png" in figs
    md = (tmp_path / "rep" / "report.md").read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert f"failures: {summary['failures']}" in md and "nrte<=6" in md
    assert "figures/parameters.png" in (tmp_path / "rep" / "report.html").read_text()
    # With runs, --sweep is a section of the report: a missing run is one line, nothing written.
    r = runner.invoke(app, ["report", "--sweep", str(out), str(out / "x.parquet"), "-o",
                            str(tmp_path / "rep2")])
    assert r.exit_code == 1 and "x.parquet" in r.output and not (tmp_path / "rep2").exists()


@pytest.mark.slow  # reads build/paper, which make paper builds before the slow suite
def test_paper_table_sweep_stage():
    from atbmw_tool.paper import check_existing

    from .paper_build import built_paper

    out = built_paper()
    res = check_existing(out, stages=("sweep",))
    assert res.success, [(g.item, g.describe()) for g in res.failures]
    gates = {g.item: g for g in res.gates if g.table == "table_sweep"}
    assert gates["worst NRTE [%]"].value <= 6.0
    assert gates["failure probability bound"].value == pytest.approx(
        clopper_pearson_upper(0, 300), rel=1e-12)
    summary = json.loads((out / "sweep_table_II_B" / "summary.json").read_text())
    assert summary["n"] == 300 and summary["yield"]["nrte<=6"] == 1.0


IDENT_BLOCK = """identification:
  structure: companion
  parameters:
    a21: {value: 0.0006, std: 0.0001, fixed: false}
    a22: {value: -14.75, std: 0.5, fixed: false}
    b1: {value: 0.099, std: 0.004, fixed: false}
    b2: {value: 11.36, std: 0.3, fixed: false}
  covariance:
    parameters: [a21, a22, b1, b2, K1]
    matrix:
      - [1.0e-8, 0, 0, 0, 0]
      - [0, 0.25, 0, 0.12, 0]
      - [0, 0, 1.6e-5, 0, 0]
      - [0, 0.12, 0, 0.09, 0]
      - [0, 0, 0, 0, 7.0]
"""


def test_from_identification_samples_the_covariance(tmp_path, ctrl_path):
    from atbmw_tool.workflows.sweep import _build_plan

    spec = tmp_path / "ident.yaml"
    spec.write_text(B_CATI.read_text().rstrip() + "\n" + IDENT_BLOCK)
    nominal = load(spec)
    plan, _ = _build_plan(spec, nominal, SweepOptions(seed=4, reference="step",
                                                      from_identification=True))
    assert plan.columns == ("A[2,1]", "A[2,2]", "B[1,1]", "B[2,1]")   # K1 is not a plant entry
    _, v = sample_plants(plan, np.arange(3000))
    std = np.array([1e-4, 0.5, 4e-3, 0.3])
    z = (v - [0.0006, -14.75, 0.099, 11.36]) / std
    assert np.abs(z).max() <= 3.0
    assert np.abs(v.std(axis=0) / std - 1).max() < 0.06            # truncation at 3 sigma: -1.4 %
    assert np.corrcoef(v[:, 1], v[:, 3])[0, 1] == pytest.approx(0.8, abs=0.03)
    # and the command runs on it
    run_sweep(ctrl_path, spec, tmp_path / "out", seed=4, workers=1, reference="step",
               duration=DURATION, n=6, from_identification=True)
    rows = _rows(tmp_path / "out")
    _, v6 = sample_plants(plan, np.arange(6))
    np.testing.assert_array_equal(rows["A[2,2]"], v6[:, 1])


@pytest.mark.slow  # several noisy and saturated sweeps: about 8 s
def test_noise_groups_and_saturation(ctrl_path, tmp_path, controller):
    kw = dict(reference="step", duration=DURATION, n=40, perturb=PERTURB, workers=1,
              noise_std=0.002, u_limits=(-6.0, 6.0))
    with pytest.warns(Warning, match="--chunk 10 rounded up to 16"):
        run_sweep(ctrl_path, B_CATI, tmp_path / "a", seed=9, chunk=10, **kw)
    run_sweep(ctrl_path, B_CATI, tmp_path / "b", seed=9, chunk=48, **kw)
    a, b = _rows(tmp_path / "a"), _rows(tmp_path / "b")
    _same_rows(a, b)
    assert np.all(a["saturated_fraction"] > 0) and np.all(a["max_abs_u"] <= 6.0)
    # saturated_fraction against an independent single run (no noise, to compare exactly)
    kw.update(noise_std=0.0, n=3)
    run_sweep(ctrl_path, B_CATI, tmp_path / "c", seed=9, chunk=3, **kw)
    c = _rows(tmp_path / "c")
    plants, _ = sample_plants(_plan(load(B_CATI), seed=9), [2])
    from atbmw_tool.simulation.references import scenario

    t, r = scenario("step", duration=DURATION, dt=1e-3)
    run = simulate(controller, plants[0], t, r, options=SimulationOptions(u_limits=(-6.0, 6.0)))
    frac = np.mean((run.u <= -6.0) | (run.u >= 6.0))
    assert frac > 0 and c["saturated_fraction"][2] == pytest.approx(frac, abs=2e-4)


def test_unreachable_scheduler_is_one_line_within_ten_seconds(ctrl_path, tmp_path):
    port = _free_port()
    out = tmp_path / "never"
    t0 = time.perf_counter()
    r = runner.invoke(app, ["sweep", str(ctrl_path), "--plant", str(B_CATI), "-r", "step",
                            "--duration", "2", "--n", "10", "--seed", "1", "--perturb", "a22=±10%",
                            "--scheduler", f"tcp://127.0.0.1:{port}", "-o", str(out)])
    elapsed = time.perf_counter() - t0
    assert r.exit_code == 1 and elapsed < 10.0, (elapsed, r.output)
    assert r.output.count("\n") == 1 and "cannot reach the Dask scheduler" in r.output
    assert not out.exists()


def test_from_identification_on_an_identified_model(tmp_path, ctrl_path):
    """Round trip with the identification block that `atbmw identify` writes."""
    from atbmw_tool.identification import prbs, synthetic_record
    from atbmw_tool.io.logs import write_log
    from atbmw_tool.io.yamlio import read_yaml

    truth = load(B_CATI)
    t = np.arange(0, 30, 1e-3)
    u = prbs(t.size, 1e-3, seed=1, max_integral_s=0.2)
    y, _ = synthetic_record(truth, t, u, snr_db=40, seed=2)
    log = tmp_path / "ident.parquet"
    write_log(log, {"t": t, "u": u, "y": y}, units={"t": "s", "u": "V", "y": "mm"})
    model = tmp_path / "identified.yaml"
    r = runner.invoke(app, ["identify", str(log), "--quiet", "-o", str(model)])
    assert r.exit_code == 0, r.output
    block = read_yaml(model)["identification"]
    res = run_sweep(ctrl_path, model, tmp_path / "out", seed=2, workers=1, reference="step",
                     duration=DURATION, n=200, chunk=200, from_identification=True,
                     sigma_limit=2.0)
    rows = _rows(tmp_path / "out")
    names = block["covariance"]["parameters"]
    cov = np.array(block["covariance"]["matrix"], dtype=float)
    for name, col in (("a22", "A[2,2]"), ("b2", "B[2,1]")):
        k = names.index(name)
        sd = np.sqrt(cov[k, k])
        z = (rows[col] - block["parameters"][name]["value"]) / sd
        assert np.abs(z).max() <= 2.0 and 0.7 < z.std() < 1.0   # truncated at 2 sigma: 0.77
    assert res.summary["n"] == 200


# ----------------------------------------------------------------- a PID swept

@pytest.mark.parametrize("make_pid", [["tune-pid", B_CATI], ["design", B_CATI, "--kind", "pid"]],
                         ids=["tune-pid", "design-kind-pid"])
def test_sweep_takes_a_pid_with_its_recorded_nominal_model(tmp_path, make_pid):
    pid = tmp_path / "pid.yaml"
    assert invoke(*make_pid, "-o", pid).exit_code == 0
    out = tmp_path / "sweep"
    r = invoke("sweep", pid, "--plant", B_CATI, "--perturb", "a22=±10%", "--n", "16", "-r", "step",
               "--duration", "2", "--seed", "1", "--margins", "--workers", "1", "-o", out)
    assert r.exit_code == 0, r.output
    assert "warning" not in r.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n"] == 16 and summary["unstable"] == 0
    rows = pq.read_table(sorted((out / "runs").glob("part-*.parquet"))[0]).to_pydict()
    # the nominal run is on the PID's recorded model: plant 0's NRTE, recomputed from two single
    # runs (the PID on its nominal model and on plant 0) with the same reference
    from atbmw_tool.simulation.references import scenario

    ctrl, nominal = at.load(pid), at.load(B_CATI)
    t, ref = scenario("step", duration=2.0, dt=1e-3)
    y_I = at.simulate(ctrl, nominal, t, ref).y
    A = nominal.A.copy()
    A[1, 1] = rows["A[2,2]"][0]
    y_II = at.simulate(ctrl, nominal.replace(A=A), t, ref).y
    e = np.sqrt(np.mean((y_II - y_I) ** 2)) / np.sqrt(np.mean((y_I - ref) ** 2)) * 100
    assert rows["nrte"][0] == pytest.approx(e, rel=1e-6)
    assert all(np.isfinite(rows["phase_margin"])) and all(np.isfinite(rows["small_gain_margin"]))


def test_sweep_of_a_pid_without_nominal_model_uses_the_plant_and_says_so(tmp_path):
    pid = tmp_path / "pid.yaml"
    pid.write_text("schema_version: 1\nkind: pid\nform: pi\ngains: {K_P: 5.0, K_I: 2.0, K_D: 0.0, "
                   "N: 0.0}\n")
    out = tmp_path / "sweep"
    r = invoke("sweep", pid, "--plant", B_CATI, "--perturb", "a22=±10%", "--n", "16", "-r", "step",
               "--duration", "2", "--seed", "1", "--workers", "1", "-o", out)
    assert r.exit_code == 0, r.output
    assert re.search(r"warning: .*pid\.yaml records no nominal model: .*--plant model", r.output)
