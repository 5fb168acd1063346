"""atbmw identify: structured continuous-time prediction-error identification.

Default run: round trips on three Table I models, EMPS real data, input validation,
non-convergence, the hint on a poor validation fit, and the building blocks. ``-m slow``: all
ten models, a reduced Monte Carlo efficiency check (the full one is
benchmarks/bench_identify_efficiency.py).
"""

from __future__ import annotations

from dataclasses import FrozenInstanceError

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hst

from atbmw_tool import api
from atbmw_tool.errors import DataError
from atbmw_tool.identification import (IdentResult, compare, d2c, information_criteria,
                                 nrmse_fit, prbs, residual_tests, simulate_pd_loop,
                                 synthetic_record)
from atbmw_tool.identification.known_loop import KnownLoop
from atbmw_tool.identification.predictor import Predictor as _Predictor
from atbmw_tool.identification.predictor import Unknowns
from atbmw_tool.identification.structures import (companion, discretize, free,
                                            transfer_coefficients)
from atbmw_tool.models import Signal, StateSpaceModel

from .conftest import EMPS_DIR

EMPS = EMPS_DIR


def identify(t, u, y, **kw):
    """``at.identify`` on this module's records, in V and mm unless a call gives its signals."""
    if "input" not in kw:
        kw.setdefault("input_unit", "V")
    if "output" not in kw:
        kw.setdefault("output_unit", "mm")
    return api.identify(t, u, y, **kw)

# Table I of the paper (shared/paper/tables.yaml): a21, a22, b1, b2
TABLE_I = {
    "I/B": (0.0006, -14.75, 0.099, 11.36),
    "I/L": (0.0251, -24.85, 0.036, 25.27),
    "I/M": (0.0455, -23.65, 0.032, 19.11),
    "I/N": (0.4543, -27.95, 0.138, 23.39),
    "I/O": (0.3867, -16.99, 0.217, 11.39),
    "II/B": (5.49, -59.61, 0.113, 26.70),
    "II/L": (3.34, -56.18, 0.048, 47.08),
    "II/M": (2.35, -40.27, 0.007, 31.53),
    "II/N": (0.37, -39.34, 0.004, 24.40),
    "II/O": (0.15, -19.33, 0.200, 8.55),
}
NAMES = ("a21", "a22", "b1", "b2")
DT, N60 = 1e-3, 60_000


def table_model(key: str) -> StateSpaceModel:
    a21, a22, b1, b2 = TABLE_I[key]
    return StateSpaceModel([[0, 1], [a21, a22]], [[b1], [b2]], [[1, 0]])


def drift_rate(model: StateSpaceModel) -> float:
    return max(0.0, float(np.max(model.poles.real)))


def record(model, n=N60, snr_db=40.0, seed=0, hold=0.05):
    t = np.arange(n) * DT
    u = prbs(n, DT, min_hold_s=hold, seed=seed, drift_rate=drift_rate(model))
    y, yc = synthetic_record(model, t, u, snr_db=snr_db, seed=seed + 100)
    return t, u, y, yc


def frf_error(true: StateSpaceModel, est: StateSpaceModel) -> float:
    w = np.logspace(-1, 2, 400)
    H = true.frequency_response(w)[:, 0, 0]
    Hh = est.frequency_response(w)[:, 0, 0]
    return float(np.max(np.abs(Hh - H) / np.abs(H)))


# --------------------------------------------------------------------------------------------
# 1. Round trip on the Table I models

def _round_trip(key: str, seed: int):
    model = table_model(key)
    t, u, y, _ = record(model, seed=seed)
    res = identify(t, u, y)
    assert res.success, res.message
    truth = dict(zip(NAMES, TABLE_I[key]))
    sig = {k: abs(res.parameters[k] - truth[k]) / res.std[k] for k in NAMES}
    assert max(sig.values()) < 3.0, (key, sig)
    err = frf_error(model, res.model)
    assert err < 0.01, (key, err)      # complex error bounds the magnitude error too
    assert res.model.input == Signal("u", "V") and res.model.output == Signal("y", "mm")
    return sig, err


@pytest.mark.parametrize("key", ["I/B", "II/B", "II/N"])
def test_round_trip_table_I(key):
    _round_trip(key, seed=list(TABLE_I).index(key))


@pytest.mark.slow
@pytest.mark.parametrize("key", list(TABLE_I))
def test_round_trip_all_ten(key):
    _round_trip(key, seed=10 + list(TABLE_I).index(key))


def test_result_contents():
    model = table_model("I/M")
    t, u, y, _ = record(model, n=20_000, seed=5)
    tv, uv, yv, _ = record(model, n=10_000, seed=6)
    res = identify(t, u, y, validation=(tv, uv, yv), input=Signal("vir", "V"),
                   output=Signal("q", "mm"))
    assert isinstance(res, IdentResult)
    assert set(res.parameters) == set(NAMES)
    assert set(res.std) == {*NAMES, "K1", "K2", "x0_1", "x0_2"}
    assert res.free_names == (*NAMES, "K1", "K2", "x0_1", "x0_2")
    assert res.covariance.shape == (8, 8)
    assert np.allclose(np.sqrt(np.diag(res.covariance)), [res.std[k] for k in res.free_names])
    assert res.n_samples == 20_000 and res.dt == pytest.approx(DT)
    assert res.model.dt is None and res.model.output.name == "q"
    # SISO: loss = det(cov) = mean squared residual; the criteria follow MATLAB's formulas
    d, n = 8, 20_000
    assert res.loss == res.mse
    assert res.fpe == pytest.approx(res.loss * (1 + d / n) / (1 - d / n))
    assert res.aic == pytest.approx(n * np.log(res.loss) + 2 * d + n * (np.log(2 * np.pi) + 1))
    assert res.bic == pytest.approx(n * np.log(res.loss) + d * np.log(n)
                                    + n * (np.log(2 * np.pi) + 1))
    for part in ("estimation", "validation"):
        assert set(res.fit[part]) == {"simulation", "one-step"}
        assert res.fit[part]["simulation"] > 98.0      # 40 dB SNR: the fit ceiling is 99 %
    rt = res.residual_tests
    assert rt.band == pytest.approx(2.576 / np.sqrt(n), rel=1e-3)
    assert rt.autocorr[0] == pytest.approx(1.0) and rt.lags_cross[0] == -25
    assert rt.passed, rt.as_dict()                     # white noise, open loop
    with pytest.raises(FrozenInstanceError):
        res.loss = 0.0


def test_fixed_parameters_simulation_focus_and_zero_state():
    model = table_model("II/N")
    t, u, y, _ = record(model, n=20_000, seed=7)
    res = identify(t, u, y, fix={"b1": 0.004, "a21": 0.37}, focus="simulation",
                   initial_state="zero", n_starts=1)
    assert res.success
    assert res.parameters["b1"] == 0.004 and res.parameters["a21"] == 0.37
    assert res.std["b1"] == 0.0 and res.std["a21"] == 0.0
    assert res.free_names == ("a22", "b2")
    assert np.all(res.K == 0) and np.all(res.x0 == 0)
    assert abs(res.parameters["a22"] + 39.34) < 3 * res.std["a22"]
    # output error: the one-step predictor is the simulation
    assert res.fit["estimation"]["one-step"] == pytest.approx(res.fit["estimation"]["simulation"])


@pytest.mark.parametrize("init, method, jac", [("arx", "lm", "sensitivity"),
                                               ("subspace", "trf", "fd")])
def test_options_agree(init, method, jac):
    model = table_model("I/N")
    t, u, y, _ = record(model, n=20_000, seed=8)
    ref = identify(t, u, y, n_starts=1)
    res = identify(t, u, y, init=init, method=method, jacobian=jac, n_starts=1)
    assert res.success, res.message
    for k in NAMES:
        assert abs(res.parameters[k] - ref.parameters[k]) < 0.1 * ref.std[k]


def test_keywords_build_the_fit_options():
    """``at.identify`` runs the numerics on the IdentifyOptions of its keywords: same numbers."""
    from atbmw_tool import identification
    from atbmw_tool.options import IdentifyOptions

    model = table_model("I/B")
    t, u, y, _ = record(model, n=5_000, seed=9)
    a = identify(t, u, y, fix={"b1": 0.0}, focus="simulation", n_starts=2)
    b = identification.identify(t, u, y, IdentifyOptions(fix={"b1": 0.0}, focus="simulation",
                                                         n_starts=2))
    assert a.parameters == b.parameters and a.std == b.std and a.starts == b.starts
    assert np.array_equal(a.covariance, b.covariance, equal_nan=True)


def test_progress_callback():
    model = table_model("I/B")
    t, u, y, _ = record(model, n=10_000, seed=9)
    calls = []
    res = identify(t, u, y, n_starts=2, progress=lambda i, c: calls.append((i, c)))
    assert [i for i, _ in calls] == list(range(1, len(calls) + 1))
    assert len(calls) == res.nfev and all(np.isfinite(c) for _, c in calls)


def test_free_structure_third_order():
    st = free(3)
    p = st.from_transfer([0.0, 500.0, 20000.0], np.polymul([1, 20], [1, 18, 900]))
    model = StateSpaceModel(*st.matrices(p))
    t, u, y, _ = record(model, n=20_000, seed=11, hold=0.01)
    res = identify(t, u, y, structure="free", order=3)
    assert res.success
    assert list(res.parameters) == ["a1", "a2", "a3", "b1", "b2", "b3"]
    for k, v in zip(res.parameters, p):
        assert abs(res.parameters[k] - v) < 4 * res.std[k], k
    assert frf_error(model, res.model) < 0.01


# --------------------------------------------------------------------------------------------
# 2. Efficiency (reduced; the full Monte Carlo is the benchmark)

@pytest.mark.slow
def test_efficiency_reduced_monte_carlo():
    model = table_model("I/M")
    p = np.array(TABLE_I["I/M"])
    t, u, _, yc = record(model, n=30_000, seed=1)
    sigma2 = np.var(yc) / 1e4
    pred = _Predictor(companion(), p, Unknowns(np.arange(4), K=False, x0=True), DT, u, yc)
    crb = np.sqrt(np.diag(sigma2 * np.linalg.inv(pred.gram(pred.pack(p)))))[:4]
    est, rep = [], []
    for seed in range(20):
        y = yc + np.sqrt(sigma2) * np.random.default_rng(seed).standard_normal(yc.size)
        r = identify(t, u, y, focus="simulation", n_starts=1)
        est.append([r.parameters[k] for k in NAMES])
        rep.append([r.std[k] for k in NAMES])
    emp = np.std(est, axis=0, ddof=1)
    assert np.all(emp / crb < 1.6) and np.all(emp / crb > 0.6), emp / crb
    assert np.all(np.abs(np.mean(rep, axis=0) / emp - 1) < 0.4)


# --------------------------------------------------------------------------------------------
# 3. Analytic sensitivities (what makes the 1 s budget possible) match finite differences

def test_sensitivities_match_finite_differences():
    model = table_model("II/B")
    t, u, y, _ = record(model, n=3000, seed=12)
    p = np.array(TABLE_I["II/B"]) * 1.05
    pred = _Predictor(companion(), p, Unknowns(np.arange(4), K=True, x0=True), DT, u, y)
    theta = pred.pack(p, [40.0, 900.0], [0.01, -0.2])
    S = pred.sensitivities(theta).copy()
    for i in range(theta.size):
        h = 1e-4 * max(1.0, abs(theta[i]))      # central differences: O(h^2) error
        a, b = theta.copy(), theta.copy()
        a[i] += h
        b[i] -= h
        ea = _Predictor(companion(), p, Unknowns(np.arange(4), K=True, x0=True), DT, u, y).residuals(a)
        eb = _Predictor(companion(), p, Unknowns(np.arange(4), K=True, x0=True), DT, u, y).residuals(b)
        fd = (eb - ea) / (2 * h)
        assert np.linalg.norm(fd - S[i]) < 1e-5 * np.linalg.norm(S[i]), i


def test_predictor_matches_a_plain_loop():
    model = table_model("I/O")
    t, u, y, _ = record(model, n=2000, seed=13)
    p = np.array(TABLE_I["I/O"])
    K, x0 = np.array([[30.0], [400.0]]), np.array([0.01, -0.3])
    pred = _Predictor(companion(), p, Unknowns(np.arange(4), K=True, x0=True), DT, u, y)
    e = pred.residuals(pred.pack(p, K, x0))
    Ad, Bd, Kd, _ = discretize(model.A, model.B, K, DT)
    x, ref = x0.copy(), np.empty(u.size)
    for k in range(u.size):
        ref[k] = y[k] - x[0]
        x = Ad @ x + Bd[:, 0] * u[k] + Kd[:, 0] * ref[k]
    assert np.allclose(e, ref, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------------
# 4. EMPS real data

def _load(name):
    sio = pytest.importorskip("scipy.io")
    d = sio.loadmat(EMPS / name)
    return {k: np.asarray(v, dtype=float).ravel() for k, v in d.items() if not k.startswith("__")}


@pytest.mark.skipif(not (EMPS / "DATA_EMPS.mat").exists(),
                    reason=f"EMPS data not found at {EMPS} (shared/datasets/emps next to the repo)")
def test_emps_double_integrator_and_pd_loop_validation():
    est = _load("DATA_EMPS.mat")
    val = _load("DATA_EMPS_PULSES.mat")
    gtau, kp, kv = est["gtau"][0], est["kp"][0], est["kv"][0]
    # The logged time stamps jitter by ~2e-8 s (2e-5 relative) around the 1 ms dSPACE
    # period; the log is sampled at exactly 1 kHz, so use the nominal grid.
    t = np.arange(est["t"].size) * 1e-3
    res = identify(t, est["vir"], est["qm"], fix={"b1": 0.0, "a21": 0.0},
                   input=Signal("vir", "V"), output=Signal("qm", "m"))
    assert res.success, res.message
    M = gtau / res.parameters["b2"]
    Fv = -res.parameters["a22"] * M
    # Published IDIM-LS: M = 95.1089 kg, Fv = 203.5034 N s/m, Fc = 20.3935 N. A linear model
    # cannot hold Coulomb friction: its least-squares viscous equivalent on this trajectory
    # is Fv + Fc sum|v| / sum v^2, which the identified Fv must match.
    v = np.gradient(est["qm"], 1e-3)
    kernel = np.ones(21) / 21
    v = np.convolve(v, kernel, mode="same")
    fv_equivalent = 203.5034 + 20.3935 * np.sum(np.abs(v)) / np.sum(v * v)
    assert abs(M - 95.1089) / 95.1089 < 0.10, M
    assert abs(Fv - fv_equivalent) / fv_equivalent < 0.05, (Fv, fv_equivalent)
    assert res.fit["estimation"]["one-step"] > 99.9

    # Closed-loop check, driven by the reference. The recorded vir jumps by exactly the
    # pulse value at each pulse edge, so pulses_N is added to the drive signal in volts:
    # as a force it is gtau * pulses_N.
    loop = KnownLoop(kp, kv, (-10.0, 10.0), dt=1e-3)
    y_est, _ = simulate_pd_loop(res.model, t, est["qg"], loop, gtau)
    err_est = 100 * np.linalg.norm(est["qm"] - y_est) / np.linalg.norm(est["qm"])
    y_val, u_val = simulate_pd_loop(res.model, t, val["qg"], loop, gtau,
                                    force=gtau * val["pulses_N"])
    err_val = 100 * np.linalg.norm(val["qm"] - y_val) / np.linalg.norm(val["qm"])
    # published IDIM-LS (with Coulomb friction and offset): 0.0138 % and 0.0080 %
    assert err_est < 0.0138, err_est
    assert err_val < 0.0160, err_val
    assert np.max(np.abs(u_val)) <= 10.0


# --------------------------------------------------------------------------------------------
# 5. Bad input

@pytest.fixture
def good():
    model = table_model("I/B")
    t, u, y, _ = record(model, n=2000, seed=3)
    return t, u, y


def test_bad_lengths(good):
    t, u, y = good
    with pytest.raises(DataError, match="lengths differ"):
        identify(t, u[:-1], y)


def test_bad_too_few_samples(good):
    t, _, y = good
    u = np.random.default_rng(0).standard_normal(t.size)
    with pytest.raises(DataError, match="fewer samples than parameters: 15 samples for 8"):
        identify(t[:15], u[:15], y[:15])
    identify(t[:16], u[:16], y[:16], n_starts=1, max_nfev=2)      # 2 x 8 is enough


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_bad_nan_inf(good, bad):
    t, u, y = good
    y = y.copy()
    y[123] = bad
    with pytest.raises(DataError, match=r"y contains NaN or Inf \(first at index 123\)"):
        identify(t, u, y)


def test_bad_magnitude_beyond_float_range(good):
    t, u, y = good
    with pytest.raises(DataError, match=r"y reaches 1e\+300, beyond 1e\+100 where sums of squares "
                                        r"overflow \(check the log's scale and unit\)"):
        identify(t, u, y * 1e300 / np.max(np.abs(y)))
    identify(t, u, y * 1e90, n_starts=1, max_nfev=2)  # large but representable: no error


def test_bad_non_monotonic(good):
    t, u, y = good
    t = t.copy()
    t[50] = t[49]
    with pytest.raises(DataError, match="duplicate timestamp at row 50"):
        identify(t, u, y)
    t[50] = t[49] - 1e-4
    with pytest.raises(DataError, match="time is not increasing at row 50"):
        identify(t, u, y)


def test_bad_non_uniform(good):
    t, u, y = good
    t = t.copy()
    t[500:] += 2e-6  # one step 2e-3 of dt too long (a stamp tolerance is 1e-3)
    with pytest.raises(DataError, match="sampling is not uniform: step .* at row 500"):
        identify(t, u, y)


def test_bad_constant_input(good):
    t, _, y = good
    with pytest.raises(DataError, match="constant: not persistently exciting"):
        identify(t, np.ones_like(t), y)


@pytest.mark.parametrize("kw, msg", [
    ({"structure": "tf"}, "unknown structure 'tf'"),
    ({"focus": "both"}, "unknown focus 'both'"),
    ({"init": "n4sid"}, "unknown init 'n4sid'"),
    ({"method": "dogbox"}, "unknown method"),
    ({"jacobian": "cs"}, "unknown jacobian"),
    ({"initial_state": "backcast"}, "unknown initial_state"),
    ({"fix": {"a12": 0.0}}, "unknown parameter 'a12'.*a21, a22, b1, b2"),
    ({"fix": {"a21": float("nan")}}, "must be a finite number"),
    ({"structure": "companion", "order": 3}, "order 2"),
    ({"n_starts": 0}, "n_starts"),
    ({"validation": (1, 2)}, "validation must be a"),
])
def test_bad_options(good, kw, msg):
    t, u, y = good
    with pytest.raises(DataError, match=msg):
        identify(t, u, y, **kw)


def test_bad_validation_record_names_its_source(good):
    t, u, y = good
    with pytest.raises(DataError, match="lengths differ") as info:
        identify(t, u, y, validation=(t, u, y[:-2]))
    assert info.value.source == "validation"


def test_errors_are_one_line(good):
    t, u, y = good
    with pytest.raises(DataError) as info:
        identify(t, np.zeros_like(u), y)
    assert "\n" not in info.value.one_line()


# --------------------------------------------------------------------------------------------
# 6. Non-convergence is a result, not an exception

def test_max_nfev_reached_returns_failure(good):
    t, u, y = good
    res = identify(t, u, y, max_nfev=1)
    assert res.success is False
    assert res.status == 0 and "max_nfev=1" in res.message
    assert np.isfinite(res.loss)


def test_divergence_returns_status_minus_2():
    truth = StateSpaceModel(A=[[0, 1], [-100, -14]], B=[[0], [50]], C=[[1, 0]])
    t = np.arange(20_000) * 1e-3
    u = prbs(t.size, 1e-3, seed=1)
    y, _ = synthetic_record(truth, t, u, snr_db=40, seed=2)
    # a21 = 1e4 puts a pole at +50..+100 rad/s: over 20 s the output-error simulation overflows
    res = identify(t, u, y, focus="simulation", fix={"a21": 1e4})
    assert res.success is False and res.status == -2
    assert res.message == "fit blew up: the predicted output is not finite or diverges"


# --------------------------------------------------------------------------------------------
# Building blocks

def test_compare_horizons():
    model = table_model("I/L")
    t, u, y, yc = record(model, n=5000, seed=14)
    yhat, fit = compare(model, t, u, y)                  # simulation, x0 estimated
    assert fit == pytest.approx(nrmse_fit(y, yhat)) and fit > 98.5
    K = np.array([50.0, 800.0])
    y1, f1 = compare(model, t, u, y, 1, K=K, x0=np.zeros(2))
    Ad, Bd, Kd, _ = discretize(model.A, model.B, K.reshape(2, 1), DT)
    x, ref = np.zeros(2), np.empty(u.size)
    for k in range(u.size):                              # one-step predictor by hand
        ref[k] = x[0]
        x = Ad @ x + Bd[:, 0] * u[k] + Kd[:, 0] * (y[k] - x[0])
    assert np.allclose(y1, ref, atol=1e-12)
    # k steps ahead: predictor state at t-k+1, then k-1 steps of pure simulation
    k = 5
    y5, _ = compare(model, t, u, y, k, K=K, x0=np.zeros(2))
    tt = 300
    x, xs = np.zeros(2), []
    for j in range(tt - k + 1):
        x = Ad @ x + Bd[:, 0] * u[j] + Kd[:, 0] * (y[j] - x[0])
    for j in range(tt - k + 1, tt):
        x = Ad @ x + Bd[:, 0] * u[j]
    assert y5[tt] == pytest.approx(x[0], abs=1e-12)
    # a horizon beyond the record is a simulation
    ylong, _ = compare(model, t, u, y, 10 * u.size, K=K, x0=np.zeros(2))
    ysim, _ = compare(model, t, u, y, "simulation", x0=np.zeros(2))
    assert np.allclose(ylong, ysim)
    with pytest.raises(DataError, match="horizon"):
        compare(model, t, u, y, 0)


def test_nrmse_fit():
    y = np.sin(np.linspace(0, 10, 500))
    assert nrmse_fit(y, y) == 100.0
    assert nrmse_fit(y, np.full_like(y, y.mean())) == pytest.approx(0.0)


def test_residual_tests_detect_colour():
    rng = np.random.default_rng(0)
    e = rng.standard_normal(20_000)
    u = rng.standard_normal(20_000)
    assert residual_tests(e, u).passed
    coloured = np.convolve(e, np.ones(5) / 5, mode="same")
    assert not residual_tests(coloured, u).auto_passed
    leaky = e + 0.2 * np.roll(u, 3)
    rt = residual_tests(leaky, u)
    assert not rt.cross_passed and rt.max_cross > rt.band


def test_information_criteria_formulas():
    c = information_criteria(2.0, 1000, 6)
    assert c["fpe"] == pytest.approx(2.0 * (1 + 0.006) / (1 - 0.006))
    assert c["aic"] - c["bic"] == pytest.approx(2 * 6 - 6 * np.log(1000))


def test_prbs_is_binary_and_drift_bounded():
    u = prbs(60_000, DT, amplitude=2.0, min_hold_s=0.05, seed=1)
    assert set(np.unique(u)) == {-2.0, 2.0}
    integral = np.cumsum(u) * DT / 2.0
    assert np.max(np.abs(integral)) <= 4 * 0.05 + 0.05 + 1e-9
    # holds are whole multiples of the minimum hold
    edges = np.flatnonzero(np.diff(u)) + 1
    assert np.all(edges % 50 == 0)
    # a plain random binary signal drifts much further
    free_u = prbs(60_000, DT, min_hold_s=0.05, seed=1, max_integral_s=np.inf)
    assert np.max(np.abs(np.cumsum(free_u) * DT)) > 1.0


def test_prbs_keeps_an_unstable_mode_bounded():
    model = table_model("II/B")
    t = np.arange(N60) * DT
    _, y_plain = synthetic_record(model, t, prbs(N60, DT, seed=2), snr_db=40)
    _, y_bound = synthetic_record(model, t, prbs(N60, DT, seed=2, drift_rate=drift_rate(model)),
                                  snr_db=40)
    assert np.max(np.abs(y_bound)) < 0.5 < np.max(np.abs(y_plain))


def test_synthetic_record_snr():
    model = table_model("I/M")
    t = np.arange(20_000) * DT
    y, yc = synthetic_record(model, t, prbs(20_000, DT, seed=4), snr_db=20, seed=5)
    assert 10 * np.log10(np.var(yc) / np.var(y - yc)) == pytest.approx(20, abs=0.2)


def test_d2c_inverts_zoh_and_rejects_negative_real_poles():
    A = np.array([[0.0, 1.0], [0.37, -39.34]])
    B = np.array([[0.004], [24.4]])
    Ad, Bd, _, _ = discretize(A, B, None, 0.01)
    A2, B2 = d2c(Ad, Bd, 0.01)
    assert np.allclose(A2, A, atol=1e-9) and np.allclose(B2, B, atol=1e-9)
    Adn = np.diag([0.9, -0.5])
    with pytest.raises(ValueError, match="negative real axis"):
        d2c(Adn, np.ones((2, 1)), 0.01, repair=False)
    A3, _ = d2c(Adn, np.ones((2, 1)), 0.01)           # mirrored to +0.5
    assert np.allclose(np.sort(np.linalg.eigvals(A3).real), np.log([0.5, 0.9]) / 0.01)


@settings(max_examples=40, deadline=None)
@given(a21=hst.floats(-50, 50), a22=hst.floats(-100, 5), b1=hst.floats(-1, 1),
       b2=hst.floats(0.1, 50))
def test_companion_is_its_own_canonical_form(a21, a22, b1, b2):
    st = companion()
    p = np.array([a21, a22, b1, b2])
    A, B, C = st.matrices(p)
    assert np.allclose(st.from_transfer(*transfer_coefficients(A, B, C)), p, rtol=1e-9, atol=1e-9)
    T = st.similarity_to(p, A, C)
    assert np.allclose(T, np.eye(2))


def test_simulate_pd_loop_tracks_and_saturates():
    model = StateSpaceModel([[0, 1], [0, -2.14]], [[0], [0.37]], [[1, 0]])
    t = np.arange(3000) * DT
    qg = np.where(t > 0.5, 0.01, 0.0)
    loop = KnownLoop(kp=160.18, kv=243.45, u_limits=(-10.0, 10.0), dt=DT)
    y, u = simulate_pd_loop(model, t, qg, loop, gtau=35.15)
    assert abs(y[-1] - 0.01) < 1e-4
    assert np.max(np.abs(u)) == pytest.approx(10.0)   # the step saturates the drive
    # a constant force offsets the position by force / (gtau kp kv)
    y2, _ = simulate_pd_loop(model, t, qg, loop, 35.15, force=np.full(t.size, 20.0))
    assert y2[-1] - y[-1] == pytest.approx(20.0 / (35.15 * 160.18 * 243.45), rel=0.02)


def test_subspace_and_arx_recover_a_discrete_model():
    from atbmw_tool.identification import arx, subspace
    from atbmw_tool.identification.structures import simulate_discrete

    model = table_model("II/N")
    dt = 0.01                                   # well sampled for these dynamics
    Ad, Bd, _, _ = discretize(model.A, model.B, None, dt)
    u = prbs(5000, dt, min_hold_s=0.02, seed=3)
    y = simulate_discrete(Ad, Bd, model.C, u)
    for fit in (subspace, arx):                 # noise-free: both are exact
        A2, B2, C2 = fit(u, y, 2)
        A, B = d2c(A2, B2, dt)
        num, den = transfer_coefficients(A, B, C2)
        assert np.allclose(companion().from_transfer(num, den), TABLE_I["II/N"], rtol=1e-5,
                           atol=1e-6), fit.__name__


def test_chirp_sweeps_from_zero():
    from atbmw_tool.identification import chirp

    u = chirp(10_000, DT, amplitude=3.0, f0_hz=0.5, f1_hz=20.0)
    assert u[0] == pytest.approx(0.0, abs=1e-12) and np.max(np.abs(u)) <= 3.0
    zero_crossings = np.flatnonzero(np.diff(np.sign(u)) != 0)
    assert np.diff(zero_crossings)[-1] < np.diff(zero_crossings)[0]    # rising frequency


def test_validation_gap_hint():
    from atbmw_tool.identification.hints import FIT_GAP, identification_hints

    t = np.arange(1000) * 1e-3
    u = np.sin(40 * t)
    fit = {"estimation": {"simulation": 87.0}, "validation": {"simulation": -44.0}}
    hints = identification_hints(t, u, u, np.array([-3.0]), fit)
    assert len(hints) == 1 and "validation fit (-44.0 %) is far below the estimation fit (87.0 %)" in hints[0]
    fit["validation"]["simulation"] = 87.0 - FIT_GAP + 0.1
    assert identification_hints(t, u, u, np.array([-3.0]), fit) == []
