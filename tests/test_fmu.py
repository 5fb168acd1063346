"""``atbmw export --format fmu``: FMI 2.0 and 3.0 co-simulation FMUs, checked by FMPy.

FMPy validates every model description; its ``simulate_fmu`` drives the controller FMU with
B's Table IV high-lift run (r, y) open loop; two FMUs (controller and plant) are closed
with FMPy's low-level slave API and compared with ``atbmw simulate``.

Alignment of ``simulate_fmu`` (``output_interval = dt``): it applies the inputs of t_k,
calls ``doStep(t_k, dt)`` and records the outputs at t_(k+1) before setting the inputs of
t_(k+1). The FMU's outputs at a communication point, before new inputs are set, are those
of the step just taken (the u held over [t_k, t_(k+1))). So FMPy's u at t_0 is the run's
u_0 (the inputs of t_0 are applied during initialization) and its u at t_(k+1) is the
run's u_k: ``u_fmpy[0] = u_run[0]`` and ``u_fmpy[1:] = u_run`` with the FMU stepped one
sample past the run's end.
"""

from __future__ import annotations

import io
import re
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import atbmw_tool as at
from atbmw_tool.cli.app import app
from atbmw_tool.deploy.replay import run_controller
from atbmw_tool.tuning import tune_pid
from atbmw_tool.errors import DataError, SpecError
from atbmw_tool.io.convert import load, sha256_file
from atbmw_tool.models import StateSpaceModel
from atbmw_tool.simulation.metrics import nrte
from atbmw_tool.simulation.references import scenario
from atbmw_tool.workflows.cbuild import find_cc
from atbmw_tool.workflows.fmu import LTI_FIELDS, nonlinear_fields

from .conftest import PAPER, ROOT

fmpy = pytest.importorskip("fmpy", reason="the FMU tests need the extra atbmw_tool[fmu] "
                                          "(make venv installs it)")
from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

runner = CliRunner()
B_CATI = PAPER / "models" / "B_catI.yaml"
B_CATII = PAPER / "models" / "B_catII.yaml"
CONFIG_B = PAPER / "configs" / "table_II_B.yaml"
CYLINDER = ROOT / "configs" / "pneumatic_cylinder.yaml"
LIMITS = (-2.0, 2.0)   # B's high-lift run needs up to 2.35 V: saturated 12 % of the time
DT = 1e-3

needs_cc = pytest.mark.skipif(find_cc() is None, reason="no C compiler (.ci/run installs gcc)")


@pytest.fixture(scope="module")
def controllers():
    nominal = load(B_CATI)
    uie = at.design_uie_lqg(nominal, load(CONFIG_B))
    return {"uie_lqg": uie, "lqg": uie.without_uie(), "pid": tune_pid(nominal).controller}


@pytest.fixture(scope="module")
def high_lift():
    return scenario("high-lift", actuator="B")


def write_fmu(tmp_path, subject, name="b", **kw) -> Path:
    res = at.export(subject, format="fmu", name=name, **kw)
    path = tmp_path / f"{name}_{kw.get('fmi', 2)}.fmu"
    path.write_bytes(res.files[f"{name}.fmu"])
    return path


def run_open_loop(fmu: Path, r, y, **kw) -> dict:
    """FMPy's simulate_fmu over (r, y) at dt, one sample past the end (see the alignment)."""
    sig = np.zeros(r.size, dtype=[("time", float), ("r", float), ("y", float)])
    sig["time"], sig["r"], sig["y"] = np.arange(r.size) * DT, r, y
    out = simulate_fmu(str(fmu), start_time=0.0, stop_time=r.size * DT, output_interval=DT,
                       input=sig, **kw)
    assert out["time"].size == r.size + 1
    return out


def aligned_deviation(u_fmu, u_run) -> float:
    """max |u_fmpy - u_run| / max |u_run| under the alignment of the module docstring."""
    dev = max(abs(u_fmu[0] - u_run[0]), float(np.abs(u_fmu[1:] - u_run).max()))
    return dev / float(np.abs(u_run).max())


# ----------------------------------------------------------------- validation

@needs_cc
@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("limits", [LIMITS, None], ids=["limits", "no-limits"])
@pytest.mark.parametrize("kind", ["uie_lqg", "lqg", "pid"])
def test_fmpy_validates_every_controller_kind(tmp_path, controllers, kind, limits, fmi):
    fmu = write_fmu(tmp_path, controllers[kind], fmi=fmi, u_limits=limits)
    problems = validate_fmu(str(fmu))
    print(f"validate_fmu({kind}, limits={limits}, FMI {fmi}.0): {problems}")
    assert problems == []
    md = read_model_description(str(fmu))
    names = [v.name for v in md.modelVariables if v.name != "time"]
    assert names == ["r", "y", "u"] + (["d_e_hat"] if kind == "uie_lqg" else []) + ["u_min", "u_max"]
    starts = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    if limits:
        assert (starts["u_min"], starts["u_max"]) == limits
    else:
        assert starts["u_min"] < -1e300 and starts["u_max"] > 1e300
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert float(md.defaultExperiment.stepSize) == DT
    units = {v.name: v.unit for v in md.modelVariables if v.name in ("r", "u")}
    # a PID object records no nominal model (its spec file does): no units then
    assert units == ({"r": None, "u": None} if kind == "pid" else {"r": "mm", "u": "V"})


@needs_cc
@pytest.mark.parametrize("fmi", [2, 3])
def test_fmpy_validates_the_plant_fmu(tmp_path, fmi):
    fmu = write_fmu(tmp_path, B_CATII, name="plant", fmi=fmi, dt=DT)
    problems = validate_fmu(str(fmu))
    print(f"validate_fmu(B_catII plant, FMI {fmi}.0): {problems}")
    assert problems == []
    md = read_model_description(str(fmu))
    assert [(v.name, v.causality) for v in md.modelVariables if v.name != "time"] == [
        ("u", "input"), ("y", "output")]
    assert md.outputs[0].dependencies == []  # D = 0: y does not depend on the current u


# ----------------------------------------------------------------- open loop

#: The UIE-LQG with and without saturation in both FMI versions; LQG and PID saturated in one
#: version each by default, in the other in the slow suite (1.5 CPU-s per 60 s run).
OPEN_LOOP = [(c, f) for c in ("uie_lqg", "uie_lqg-saturated") for f in (2, 3)] + [
    ("lqg-saturated", 2), ("pid-saturated", 3),
    pytest.param("lqg-saturated", 3, marks=pytest.mark.slow),
    pytest.param("pid-saturated", 2, marks=pytest.mark.slow)]


@needs_cc
@pytest.mark.parametrize("case, fmi", OPEN_LOOP)
def test_simulate_fmu_reproduces_the_high_lift_run(tmp_path, controllers, high_lift, case, fmi):
    kind, _, sat = case.partition("-")
    limits = LIMITS if sat else None
    t, r = high_lift
    run = at.simulate(controllers[kind], load(B_CATII), t, r, u_limits=limits, quantization=0.01)
    if sat:
        assert np.mean(np.abs(run.u) >= LIMITS[1]) > 0.1
    fmu = write_fmu(tmp_path, controllers[kind], fmi=fmi, u_limits=limits)
    out = run_open_loop(fmu, run.r, run.y_meas)
    dev = aligned_deviation(out["u"], run.u)
    print(f"open loop {case} FMI {fmi}.0: max |u_FMU - u_run| / max |u| = {dev:.3g} over "
          f"{r.size} samples; FMU {fmu.stat().st_size} bytes")
    assert dev <= 1e-10
    if kind == "uie_lqg":
        assert np.abs(out["d_e_hat"][1:] - run.d_e_hat).max() <= 1e-10 * np.abs(run.u).max()


@needs_cc
@pytest.mark.parametrize("fmi", [pytest.param(2, marks=pytest.mark.slow), 3])
def test_float_fmu_keeps_the_c_exports_float_tolerance(tmp_path, controllers, high_lift, fmi):
    t, r = high_lift
    run = at.simulate(controllers["uie_lqg"], load(B_CATII), t, r, u_limits=LIMITS,
                      quantization=0.01)
    fmu = write_fmu(tmp_path, controllers["uie_lqg"], fmi=fmi, u_limits=LIMITS,
                    precision="float")
    dev = aligned_deviation(run_open_loop(fmu, run.r, run.y_meas)["u"], run.u)
    print(f"open loop uie_lqg float FMI {fmi}.0: {dev:.3g} x max|u|")
    assert 1e-9 < dev <= 5e-3  # float arithmetic, within export --check's float limit


@needs_cc
def test_u_limits_are_parameters(tmp_path, controllers, high_lift):
    """An FMU exported without limits, given u_min/u_max as start values, runs the saturated
    controller (anti-windup included) exactly."""
    t, r = high_lift
    ctrl = controllers["uie_lqg"]
    run = at.simulate(ctrl, load(B_CATII), t, r, u_limits=(-1.8, 0.8))
    fmu = write_fmu(tmp_path, ctrl, fmi=3)
    out = run_open_loop(fmu, run.r, run.y_meas, start_values={"u_min": -1.8, "u_max": 0.8})
    assert out["u"].min() == -1.8 and out["u"].max() == 0.8  # both limits reached
    assert aligned_deviation(out["u"], run.u) <= 1e-10
    with pytest.raises(Exception, match="fmi3ExitInitializationMode"):
        run_open_loop(fmu, run.r[:10], run.y_meas[:10], start_values={"u_min": 2.0, "u_max": 1.0})


@needs_cc
@pytest.mark.parametrize("fmi", [2, 3])
def test_the_plant_fmu_is_scipys_exact_zoh(tmp_path, fmi):
    """The plant FMU driven open loop by a 5 s input (steps and a chirp) is scipy's
    cont2discrete(zoh) + dlsim of B Cat II: simulate_fmu records at t_(k+1) the y_(k+1) of the
    u_k applied over the step (y at t_0 is the start at rest)."""
    from scipy.signal import cont2discrete, dlsim

    model = load(B_CATII)
    n = 5_000
    t = np.arange(n) * DT
    u = np.where(t >= 1.0, 0.8, 0.0) - np.where(t >= 3.0, 1.5, 0.0) + 0.3 * np.sin(
        2 * np.pi * (0.5 + 2.0 * t) * t)
    ad, bd, cd, dd, _ = cont2discrete((model.A, model.B, model.C, model.D), DT, method="zoh")
    _, y_ref, _ = dlsim((ad, bd, cd, dd, DT), np.append(u, 0.0))
    fmu = write_fmu(tmp_path, B_CATII, name="plant", fmi=fmi, dt=DT)
    sig = np.zeros(n, dtype=[("time", float), ("u", float)])
    sig["time"], sig["u"] = t, u
    out = simulate_fmu(str(fmu), start_time=0.0, stop_time=n * DT, output_interval=DT,
                       input=sig)
    y_ref = y_ref[:, 0] + model.y0
    dev = np.abs(out["y"] - y_ref).max() / np.ptp(y_ref)
    print(f"plant FMI {fmi}.0 vs scipy ZOH: max |y_FMU - y_scipy| / range = {dev:.3g}; "
          f"FMU {fmu.stat().st_size} bytes")
    assert out["y"][0] == model.y0 and dev <= 1e-9


# ----------------------------------------------------------------- closed loop of two FMUs

class Slave:
    """One FMU instance through FMPy's low-level API (FMI 2 or 3), initialized on demand."""

    def __init__(self, path: Path, fmi: int, name: str):
        md = read_model_description(str(path))
        cls = FMU2Slave if fmi == 2 else FMU3Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=extract(str(path)), instanceName=name,
                       modelIdentifier=md.coSimulation.modelIdentifier)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu.instantiate()
        if fmi == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
            self.get, self.set = self.fmu.getReal, self.fmu.setReal
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
            self.get, self.set = self.fmu.getFloat64, self.fmu.setFloat64

    def value(self, name):
        return self.get([self.vr[name]])[0]

    def put(self, **values):
        self.set([self.vr[k] for k in values], list(values.values()))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def close_loop(controller_fmu: Path, plant_fmu: Path, r, fmi: int):
    """At each t_k: y_k from the plant, (r_k, y_k) into the controller, u_k out of it (direct
    feedthrough: no delay), u_k into the plant, then both step by dt."""
    c, p = Slave(controller_fmu, fmi, "controller"), Slave(plant_fmu, fmi, "plant")
    c.put(r=r[0], y=p.value("y"))
    c.fmu.exitInitializationMode()
    p.fmu.exitInitializationMode()
    y, u = np.empty(r.size), np.empty(r.size)
    for k, rk in enumerate(r.tolist()):
        y[k] = p.value("y")
        c.put(r=rk, y=y[k])
        u[k] = c.value("u")
        p.put(u=u[k])
        c.fmu.doStep(k * DT, DT)
        p.fmu.doStep(k * DT, DT)
    c.close()
    p.close()
    return y, u


@needs_cc
@pytest.mark.parametrize("fmi", [2, pytest.param(3, marks=pytest.mark.slow)])  # 3 CPU-s each
def test_two_fmus_close_the_table_iv_loop(tmp_path, controllers, high_lift, fmi):
    """B's Table II UIE-LQG and B's Cat I and Cat II plants as FMUs, over the high-lift run."""
    t, r = high_lift
    ctrl = controllers["uie_lqg"]
    c_fmu = write_fmu(tmp_path, ctrl, fmi=fmi)
    ys, ys_sim = {}, {}
    for cat, spec in (("I", B_CATI), ("II", B_CATII)):
        p_fmu = write_fmu(tmp_path, spec, name=f"plant_{cat}", fmi=fmi, dt=DT)
        sim = at.simulate(ctrl, load(spec), t, r)
        ys[cat], u = close_loop(c_fmu, p_fmu, r, fmi)
        ys_sim[cat] = sim.y
        dev = np.abs(ys[cat] - sim.y).max() / np.ptp(sim.y)
        print(f"closed loop FMI {fmi}.0, Cat {cat}: max |y_FMU - y_simulate| / range = {dev:.3g}"
              f", u {np.abs(u - sim.u).max() / np.abs(sim.u).max():.3g} x max|u|")
        assert dev <= 1e-9
    nrte_fmu, nrte_sim = nrte(ys["I"], ys["II"], r), nrte(ys_sim["I"], ys_sim["II"], r)
    print(f"NRTE Cat I vs Cat II: FMUs {nrte_fmu:.12g} %, simulate {nrte_sim:.12g} %")
    assert abs(nrte_fmu - nrte_sim) <= 1e-9 * nrte_sim


# ----------------------------------------------------------------- the FMI semantics

@needs_cc
@pytest.mark.parametrize("fmi", [2, 3])
def test_feedthrough_and_steps(tmp_path, controllers, fmi):
    """u follows the inputs without a step; the state advances only in doStep, once; before
    new inputs, u is the last step's; a step other than dt is refused."""
    ctrl = controllers["pid"]
    c = Slave(write_fmu(tmp_path, ctrl, fmi=fmi), fmi, "c")
    c.fmu.exitInitializationMode()
    k = at.export(ctrl, "c").realization
    gain_r, gain_y = k.D[0, 0], k.D[0, 1]
    c.put(r=1.0, y=0.0)
    u0 = c.value("u")
    assert u0 == pytest.approx(gain_r) and c.value("u") == u0  # reading twice changes nothing
    c.put(y=0.5)
    assert c.value("u") == pytest.approx(gain_r + 0.5 * gain_y)  # the current y, same state
    c.fmu.doStep(0.0, DT)
    assert c.value("u") == pytest.approx(gain_r + 0.5 * gain_y)  # held until new inputs
    # three samples of (r, y) = (1, 0.5), u read three times per sample: the state advanced
    # once per doStep, as the sampled controller's own recursion says
    ref = run_controller(k, np.ones(4), np.full(4, 0.5)).u
    for i in range(1, 4):
        c.put(r=1.0, y=0.5)
        assert [c.value("u") for _ in range(3)] == [pytest.approx(ref[i], rel=1e-12)] * 3
        c.fmu.doStep(i * DT, DT)
    assert c.value("u") == pytest.approx(ref[3], rel=1e-12)
    with pytest.raises(Exception, match="DoStep"):
        c.fmu.doStep(2 * DT, 2 * DT)
    with pytest.raises(Exception):
        c.put(y=float("nan"))
    c.close()


@needs_cc
@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("kind", ["uie_lqg", "lqg", "pid"])
def test_model_structure_lists_what_the_binary_depends_on(tmp_path, controllers, kind, fmi):
    """ModelStructure's output dependencies are the inputs whose current value moves the
    output in the compiled FMU (perturbed one at a time, mid-run, without a step)."""
    fmu = write_fmu(tmp_path, controllers[kind], fmi=fmi)
    declared = {o.variable.name: sorted(d.name for d in o.dependencies)
                for o in read_model_description(str(fmu)).outputs}
    c = Slave(fmu, fmi, "c")
    c.fmu.exitInitializationMode()
    for k in range(50):
        c.put(r=5.0, y=4.0 * (1 - np.exp(-k / 10)))
        c.fmu.doStep(k * DT, DT)
    base = {"r": 5.0, "y": 3.0}
    c.put(**base)
    ref = {o: c.value(o) for o in declared}
    moved = {o: [] for o in declared}
    for name in ("r", "y"):
        c.put(**{**base, name: base[name] + 1.0})
        for o in declared:
            if c.value(o) != ref[o]:
                moved[o].append(name)
        c.put(**base)
    c.close()
    assert moved == declared
    # the LQG's y enters through its observer and integrator states only (no feedthrough)
    assert declared["u"] == (["r"] if kind == "lqg" else ["r", "y"])
    assert declared.get("d_e_hat", ["y"]) == ["y"]


@needs_cc
def test_bumpless_start_at_the_input_y(tmp_path, controllers):
    """Initialized at r = y = 10 mm, the UIE-LQG FMU starts at NAME_init_at(10, hold(10)):
    u stays at the holding input while r = y = 10 is held."""
    ctrl = controllers["uie_lqg"]
    hold = at.hold_input(ctrl.nominal_model, 10.0)
    c = Slave(write_fmu(tmp_path, ctrl, fmi=2), 2, "c")
    c.put(r=10.0, y=10.0)
    c.fmu.exitInitializationMode()
    us = []
    for k in range(200):
        c.put(r=10.0, y=10.0)
        us.append(c.value("u"))
        c.fmu.doStep(k * DT, DT)
    c.close()
    assert np.abs(np.array(us) - hold).max() <= 1e-9 * max(1.0, abs(hold))


# ----------------------------------------------------------------- the archive

@needs_cc
def test_two_exports_are_byte_identical(tmp_path):
    """Two real processes, each from its own directory with its own -o and hash seed: the same
    bytes (FMI 3, limits); two exports in this process too (FMI 2, sources only)."""
    spec = tmp_path / "B.yaml"
    assert runner.invoke(app, ["design", str(B_CATI), "--config", str(CONFIG_B), "-o", str(spec)]
                         ).exit_code == 0
    for kw in ({"fmi": 2}, {"sources_only": True}):
        assert at.export(spec, format="fmu", **kw).files == at.export(spec, format="fmu",
                                                                      **kw).files
    for args in (["--fmi", "3", "--u-limits", "-2", "2"],):
        blobs = []
        for i, seed in ((1, "1"), (2, "2")):
            work = tmp_path / f"w{i}_{len(args)}"
            work.mkdir()
            cmd = [sys.executable, "-m", "atbmw_tool", "export", str(spec), "--format", "fmu",
                   *args, "-o", f"out{i}"]
            p = subprocess.run(cmd, cwd=work, capture_output=True, text=True,
                               env={"PATH": "/usr/bin:/bin", "PYTHONHASHSEED": seed})
            assert p.returncode == 0, p.stderr
            blobs.append((work / f"out{i}" / "B.fmu").read_bytes())
        assert blobs[0] == blobs[1], args


@needs_cc
@pytest.mark.parametrize("fmi", [2, 3])
def test_archive_contents_and_metadata(tmp_path, fmi):
    spec = tmp_path / "B.yaml"
    assert runner.invoke(app, ["design", str(B_CATI), "--config", str(CONFIG_B), "-o", str(spec)]
                         ).exit_code == 0
    r = runner.invoke(app, ["export", str(spec), "--format", "fmu", "--fmi", str(fmi), "-o",
                            str(tmp_path / "out")])
    assert r.exit_code == 0, r.output
    assert re.search(rf"wrote .*B\.fmu: uie_lqg, 4 states, dt = 0\.001 s, double, FMI {fmi}\.0 "
                     r"co-simulation, binary \S+, \d+ bytes", r.output), r.output
    with zipfile.ZipFile(tmp_path / "out" / "B.fmu") as z:
        names = z.namelist()
        md = z.read("modelDescription.xml").decode()
        c_text = z.read("sources/B.c").decode()
        infos = z.infolist()
    binary = [n for n in names if n.startswith("binaries/")]
    assert names[0] == "modelDescription.xml" and len(binary) == 1
    assert binary[0] == ("binaries/linux64/B.so" if fmi == 2 else "binaries/x86_64-linux/B.so") \
        or not sys.platform.startswith("linux")
    assert {"sources/B.c", "sources/B.h", "sources/B_fmu.c"} <= set(names)
    assert ("sources/buildDescription.xml" in names) == (fmi == 3)
    assert not any(n.endswith("Functions.h") for n in names)  # the FMI headers are the importer's
    assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in infos)
    assert "generationDateAndTime" not in md
    assert sha256_file(spec) in md and f'generationTool="atbmw {at.__version__}"' in md
    # the sources are the C export's code, byte for byte (the comment names the spec file and
    # the equivalent command rather than the paths typed)
    exported = at.export(spec, "c", name="B").files
    assert c_text.split(" */\n", 1)[1] == exported["B.c"].split(" */\n", 1)[1]
    assert "spec: B.yaml" in c_text and "command: atbmw export B.yaml --format fmu" in c_text
    # the GUID follows the options: another dt, another GUID
    other = at.export(spec, format="fmu", fmi=fmi, dt=5e-4, sources_only=True).files["B.fmu"]
    with zipfile.ZipFile(io.BytesIO(other)) as z:
        md2 = z.read("modelDescription.xml").decode()
    key = "guid" if fmi == 2 else "instantiationToken"
    g1, g2 = (re.search(rf'{key}="(\{{[0-9a-f-]+\}})"', m).group(1) for m in (md, md2))
    assert g1 != g2


@needs_cc
@pytest.mark.parametrize("fmi", [2, 3])
def test_a_sources_only_fmu_is_rebuilt_by_fmpy(tmp_path, controllers, fmi):
    """No binary inside; FMPy's own CMake build of sources/ gives a working FMU."""
    from fmpy.build import build_platform_binary

    ctrl = controllers["uie_lqg"]
    fmu = write_fmu(tmp_path, ctrl, fmi=fmi, sources_only=True)
    with zipfile.ZipFile(fmu) as z:
        assert not [n for n in z.namelist() if n.startswith("binaries/")]
        z.extractall(tmp_path / "unzipped")
    assert validate_fmu(str(fmu)) == []
    (tmp_path / "build").mkdir()
    build_platform_binary(tmp_path / "unzipped", build_dir=tmp_path / "build")
    t = np.arange(2000) * DT
    run = at.simulate(ctrl, load(B_CATII), t, np.where(t >= 0.2, 5.0, 0.0))
    out = run_open_loop(tmp_path / "unzipped", run.r, run.y_meas)
    assert aligned_deviation(out["u"], run.u) <= 1e-10


# ----------------------------------------------------------------- refusals

def test_a_nonlinear_plant_is_refused_in_one_line(tmp_path):
    with pytest.raises(SpecError, match=r"'pneumatic_cylinder' spec is not an LTI model") as e:
        at.export(CYLINDER, format="fmu", dt=DT)
    assert "\n" not in e.value.one_line() and e.value.source == str(CYLINDER)
    friction = tmp_path / "B_friction.yaml"
    friction.write_text(B_CATII.read_text() + "friction: {coulomb: 0.1}\n")
    with pytest.raises(SpecError, match=r"friction block is nonlinear") as e:
        at.export(friction, format="fmu", dt=DT)
    assert e.value.field == "friction"
    with pytest.raises(SpecError, match="not a controller or an LTI plant"):
        at.export(load(CYLINDER), format="fmu", dt=DT)


@dataclass(frozen=True, eq=False)
class _Backlashed(StateSpaceModel):
    """A model class that carries one more (non-linear) block than the LTI fields."""

    backlash: float | None = None


def test_any_nonlinear_block_of_a_model_is_refused():
    """Not a list of known blocks: any field of a model beyond the LTI ones, when set, is
    refused by name (in memory; a spec's blocks load into such fields)."""
    lti = load(B_CATII)
    assert nonlinear_fields(lti) == []
    same = _Backlashed(**{f: getattr(lti, f) for f in LTI_FIELDS})
    assert nonlinear_fields(same) == []
    assert at.export(same, format="fmu", dt=DT, sources_only=True).files  # unset: LTI
    with pytest.raises(SpecError, match=r"a plant with a backlash block is nonlinear") as e:
        at.export(same.replace(backlash=0.05), format="fmu", dt=DT, sources_only=True)
    assert e.value.field == "backlash" and "\n" not in e.value.one_line()


def test_without_fmpy_the_export_names_the_extra(monkeypatch, tmp_path, controllers):
    monkeypatch.setitem(sys.modules, "fmpy", None)  # importlib.util.find_spec then finds none
    with pytest.raises(DataError, match=r"atbmw_tool\[fmu\]"):
        at.export(controllers["pid"], format="fmu", sources_only=True)
    spec = tmp_path / "pid.yaml"
    at.save(controllers["pid"], spec)
    r = runner.invoke(app, ["export", str(spec), "--format", "fmu", "-o", str(tmp_path / "o")])
    assert r.exit_code == 1 and len(r.output.strip().splitlines()) == 1, r.output
    assert "atbmw_tool[fmu]" in r.output and not (tmp_path / "o").exists()


def test_a_plant_needs_dt_and_has_no_limits(controllers):
    with pytest.raises(ValueError, match=r"--dt: a continuous-time plant needs the sample time"):
        at.export(B_CATII, format="fmu", sources_only=True)
    with pytest.raises(DataError, match=r"--u-limits: a plant has no saturation"):
        at.export(B_CATII, format="fmu", dt=DT, u_limits=LIMITS, sources_only=True)
    with pytest.raises(DataError, match=r"--fmi: applies to --format fmu"):
        at.export(controllers["pid"], "c", fmi=3)


# ----------------------------------------------------------------- the docs page

@needs_cc
@pytest.mark.slow  # 5 CPU-s: re-runs the open and closed loops checked above, as a user would
def test_the_docs_python_examples_run(tmp_path):
    """docs/fmu.md's Python blocks, run in order from a directory that sees datasets/."""
    text = (ROOT / "docs" / "fmu.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 2
    (tmp_path / "datasets").symlink_to(ROOT / "datasets")
    code = "\n".join(blocks)
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["[]", "0.0", "0.0"], p.stdout
