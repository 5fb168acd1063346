"""CLI: identify and datasets generate, on synthetic truth and on the real EMPS data; the hints
identify prints on a poor fit."""

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from atbmw_tool import load
from atbmw_tool.cli.app import app
from atbmw_tool.io.logs import write_log

from .conftest import EMPS_DIR, PAPER
from .dc_motor_logs import dc_motor_logs

runner = CliRunner()
EMPS = EMPS_DIR


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    out = tmp_path_factory.mktemp("syn")
    r = invoke("datasets", "generate", "-o", out, "--model", "M_catI")
    assert r.exit_code == 0, r.output
    return out


def test_datasets_generate_writes_eight_logs(synthetic):
    files = sorted(p.name for p in synthetic.glob("*.parquet"))
    assert len(files) == 8 and "M_catI_prbs_40dB_estimation.parquet" in files


def test_identify_round_trip_and_spec(tmp_path, synthetic):
    out = tmp_path / "M.yaml"
    r = invoke("identify", synthetic / "M_catI_prbs_40dB_estimation.parquet", "--validation",
               synthetic / "M_catI_prbs_40dB_validation.parquet", "-o", out, "--plot", tmp_path / "plots")
    assert r.exit_code == 0, r.output
    model = load(out)
    truth = load(PAPER / "models" / "M_catI.yaml")
    spec = yaml.safe_load(out.read_text())
    ident = spec["identification"]
    for name, true in (("a21", truth.A[1, 0]), ("a22", truth.A[1, 1]), ("b1", truth.B[0, 0]),
                       ("b2", truth.B[1, 0])):
        p = ident["parameters"][name]
        assert abs(p["value"] - true) <= 3 * p["std"], name
    assert ident["fit_percent"]["validation"]["simulation"] > 95
    assert len(ident["estimation_log"]["sha256"]) == 64 and ident["sample_time"] == 1e-3
    assert {"loss", "fpe", "aic", "bic", "residual_tests"} <= set(ident)
    assert model.input.unit == "V" and model.output.unit == "mm"
    assert (tmp_path / "plots" / "fit.png").stat().st_size > 10_000
    # design reads the identified model directly
    assert invoke("design", out, "-o", tmp_path / "c.yaml").exit_code == 0


def test_identify_fixed_parameter(tmp_path, synthetic):
    out = tmp_path / "fixed.yaml"
    r = invoke("identify", synthetic / "M_catI_prbs_40dB_estimation.parquet", "--fix", "a21=0",
               "--focus", "simulation", "-o", out)
    assert r.exit_code == 0, r.output
    assert load(out).A[1, 0] == 0.0


def _log(tmp_path, name, **cols):
    p = tmp_path / name
    write_log(p, {k: np.asarray(v, float) for k, v in cols.items()}, units={"t": "s", "u": "V", "y": "mm"})
    return p


T = np.arange(0, 2.0, 1e-3)
U = np.sign(np.sin(7 * T))
Y = np.cumsum(U) * 1e-3

BAD = [
    ("missing column", lambda p: _log(p, "a.parquet", t=T, u=U), [], "column 'y' not found"),
    ("non-uniform", lambda p: _log(p, "b.parquet", t=np.r_[T[:5], T[5:] + 5e-4], u=U, y=Y), [],
     "sampling is not uniform"),
    ("non-monotonic", lambda p: _log(p, "c.parquet", t=np.r_[T[:5], T[6], T[5], T[7:]], u=U, y=Y), [],
     "time is not increasing at row 6"),
    ("duplicate", lambda p: _log(p, "c2.parquet", t=np.r_[T[:5], T[4], T[6:]], u=U, y=Y), [],
     "duplicate timestamp at row 5"),
    ("too few samples", lambda p: _log(p, "d.parquet", t=T[:5], u=U[:5], y=Y[:5]), [],
     "fewer samples than"),
    ("constant input", lambda p: _log(p, "e.parquet", t=T, u=np.ones_like(T), y=Y), [],
     "not persistently exciting"),
    ("NaN", lambda p: _log(p, "f.parquet", t=T, u=np.where(T > 1, np.nan, U), y=Y), [],
     "column 'u' has NaN or Inf (first at row 1001)"),
    ("Inf", lambda p: _log(p, "g.parquet", t=T, u=U, y=np.where(T > 1.5, np.inf, Y)), [],
     "column 'y' has NaN or Inf"),
    ("bad fix", lambda p: _log(p, "h.parquet", t=T, u=U, y=Y), ["--fix", "b1"], "--fix: 'b1': expected NAME=VALUE"),
    ("unit conflict", lambda p: _log(p, "i.parquet", t=T, u=U, y=Y), ["--output-unit", "m"],
     "the log records output unit 'mm'"),
]


@pytest.mark.parametrize("label,make,extra,match", BAD, ids=[b[0] for b in BAD])
def test_identify_bad_input(tmp_path, label, make, extra, match):
    log = make(tmp_path)
    out = tmp_path / "model.yaml"
    r = invoke("identify", log, *extra, "-o", out)
    assert r.exit_code == (2 if label == "bad fix" else 1), r.output  # an option's grammar: usage
    assert r.output.startswith("error: ") and match in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_identify_mat_without_variables(tmp_path):
    import scipy.io

    p = tmp_path / "log.mat"
    scipy.io.savemat(p, {"time": T[:, None], "volts": U[:, None]})
    r = invoke("identify", p, "--time", "time", "--input", "volts", "--y", "pos", "-o", tmp_path / "m.yaml")
    assert r.exit_code == 1 and "variable(s) pos not found in the .mat file" in r.output


@pytest.mark.slow  # two fits that run out of evaluations (600 each): about 6 s
def test_identify_poor_fit_writes_model_and_exits_1(tmp_path, synthetic):
    """White noise as output: the fit runs out of evaluations; the model is kept, marked."""
    rng = np.random.default_rng(0)
    p = _log(tmp_path, "noise.parquet", t=T, u=U, y=rng.normal(size=T.size))
    out = tmp_path / "m.yaml"
    r = invoke("identify", p, "-o", out)
    assert r.exit_code == 1, r.output
    assert "the fit did not converge" in r.output and "--allow-poor-fit" in r.output
    assert out.exists() and "success: false" in out.read_text()
    r = invoke("identify", p, "-o", tmp_path / "m2.yaml", "--allow-poor-fit")
    assert r.exit_code == 0, r.output
    assert "success: false" in (tmp_path / "m2.yaml").read_text()


def test_identify_divergence_is_reported(tmp_path):
    """Every candidate model is unstable (a21 fixed at 1e4): the simulated output overflows.

    Like any non-converged fit the model is kept with ``success: false`` and exit 1.
    """
    from atbmw_tool.identification import prbs, synthetic_record
    from atbmw_tool.models import StateSpaceModel

    truth = StateSpaceModel(A=[[0, 1], [-100, -14]], B=[[0], [50]], C=[[1, 0]])
    t = np.arange(20_000) * 1e-3
    u = prbs(t.size, 1e-3, seed=1)
    y, _ = synthetic_record(truth, t, u, snr_db=40, seed=2)
    p = _log(tmp_path, "log.parquet", t=t, u=u, y=y)
    out = tmp_path / "m.yaml"
    r = invoke("identify", p, "--focus", "simulation", "--fix", "a21=1e4", "--quiet", "-o", out)
    assert r.exit_code == 1, r.output
    assert r.output.startswith(f"error: {p}: identification diverged: fit blew up: the predicted "
                               "output is not finite or diverges (try --focus prediction"), r.output
    block = yaml.safe_load(out.read_text())["identification"]
    assert block["success"] is False and block["status"] == -2


@pytest.mark.skipif(not (EMPS / "DATA_EMPS.mat").exists(), reason="../shared/datasets/emps not present")
def test_identify_emps_from_the_cli(tmp_path):
    out = tmp_path / "emps.yaml"
    r = invoke("identify", EMPS / "DATA_EMPS.mat", "--input", "vir", "--y", "qm", "--input-unit", "V",
               "--output-unit", "m", "--fix", "a21=0", "--fix", "b1=0", "-o", out, "--allow-poor-fit")
    assert r.exit_code == 0, r.output
    model = load(out)
    gtau = 35.15
    M = gtau / model.B[1, 0]
    assert 85 < M < 115  # published IDIM-LS 95.1 kg; the linear model also absorbs Coulomb friction


def test_identify_refuses_up_front_with_the_memory_estimate(tmp_path, synthetic):
    out = tmp_path / "m.yaml"
    r = invoke("identify", synthetic / "M_catI_prbs_40dB_estimation.parquet", "--max-memory", "0.001",
               "-o", out)
    assert r.exit_code == 1 and "needs about 0.0 GB" in r.output and "--max-memory" in r.output
    assert not out.exists()


@pytest.mark.slow
def test_ten_million_samples_fit_within_memory(tmp_path):
    """Limits: a 10-million-sample log is identified (about 5 GB, a few minutes)."""
    import resource

    from atbmw_tool.identification import prbs, synthetic_record

    truth = load(PAPER / "models" / "M_catI.yaml")
    n = 10_000_000
    t = np.arange(n) * 1e-3
    # M's slow pole is unstable (+0.0019 rad/s): over 10^4 s the PRBS must steer against its
    # drift, as `datasets generate` does, or y grows by e^19 and the noise swamps the start.
    slow = float(np.max(np.linalg.eigvals(truth.A).real))
    u = prbs(n, 1e-3, seed=5, max_integral_s=0.5, drift_rate=slow)
    y, _ = synthetic_record(truth, t, u, snr_db=40, seed=6)
    log = tmp_path / "big.parquet"
    write_log(log, {"t": t, "u": u, "y": y}, units={"t": "s", "u": "V", "y": "mm"})
    del t, u, y
    r = invoke("identify", log, "--quiet", "-o", tmp_path / "big.yaml")
    assert r.exit_code == 0, r.output
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss < 24e6  # KiB: under 24 GB
    assert load(tmp_path / "big.yaml").A[1, 1] == pytest.approx(truth.A[1, 1], rel=1e-3)


# ----------------------------------------------------------------- hints

@pytest.fixture(scope="module")
def dc_motor(tmp_path_factory):
    return dc_motor_logs(tmp_path_factory.mktemp("dc"))


def test_identify_hints_on_a_non_integrating_fit(dc_motor, tmp_path):
    r = invoke("identify", dc_motor["est"], "--validation", dc_motor["val"], "--fix", "a21=-1.44",
               "-q", "-o", tmp_path / "m.yaml")
    assert r.exit_code == 0, r.output
    hints = [x for x in r.output.splitlines() if x.startswith("warning: hint: ")]
    assert len(hints) == 1, r.output
    assert "looks integrating" in hints[0] and "none within 0.01 rad/s of 0" in hints[0]
    for option in ("--fix a21=0", "--focus simulation", "--structure free --order 3"):
        assert option in hints[0]
    r = invoke("identify", dc_motor["est"], "--validation", dc_motor["val"], "-q",
               "-o", tmp_path / "good.yaml")
    assert r.exit_code == 0 and "hint:" not in r.output, r.output
