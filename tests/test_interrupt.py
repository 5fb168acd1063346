"""Interrupting a long command (SIGINT, SIGTERM) leaves no partial output behind.

The real entry point runs in a subprocess (``python -m atbmw_tool``, the same ``main()``
as the ``atbmw`` console script) with ``ATBMW_TRACE=1``: it prints ``atbmw-trace: step NAME``
on stderr at each step of its long work. The test waits for that readiness marker, not for
a fixed time, then signals; the run must exit 130 or 143 without a traceback, leave no
output and no ``.*.tmp`` file, and keep the bytes and mtime of the output a previous run
left at the same path. So the outcome does not depend on the machine's speed.

The random-time tests signal at uniform random times over a whole run (interpreter start,
imports, reading the log, the fit, the write, the exit): every run must either exit non-zero
with the previous output untouched, or exit 0 with a new output whose mtime is before the
signal.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from atbmw_tool.cli.app import app
from atbmw_tool.io.logs import write_log

from .conftest import ROOT

runner = CliRunner()
CYLINDER = ROOT / "configs" / "pneumatic_cylinder.yaml"
PNEUMATIC_DESIGN = ROOT / "configs" / "pneumatic_design.yaml"

PREVIOUS = b"output of a previous run: must keep these bytes\n"
PREVIOUS_MTIME_NS = 1_000_000_000 * 1_000_000_000
#: Seconds a run may take before the test gives up on it (a hung run, not a slow one).
HANG = 300

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX signals")


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def prbs_log(path: Path, seconds: float, seed: int = 7) -> Path:
    """A PRBS-like input through 50 / (s^2 + 14 s + 100) at 1 kHz, 40 dB SNR."""
    import scipy.signal

    rng = np.random.default_rng(seed)
    n = int(seconds * 1000)
    t = np.arange(n) * 1e-3
    u = np.repeat(np.sign(rng.standard_normal(n // 20 + 1)), 20)[:n]
    num, den, _ = scipy.signal.cont2discrete(([50.0], [1.0, 14.0, 100.0]), 1e-3)
    y = scipy.signal.lfilter(np.ravel(num), den, u)
    y = y + 0.01 * np.std(y) * rng.standard_normal(n)
    write_log(path, {"t": t, "u": u, "y": y}, units={"t": "s", "u": "V", "y": "mm"})
    return path


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("long_inputs")
    lin, ctrl = d / "lin.yaml", d / "pneumatic_ctrl.yaml"
    r = invoke("linearize", CYLINDER, "-o", lin)
    assert r.exit_code == 0, r.output
    r = invoke("design", lin, "--config", PNEUMATIC_DESIGN, "-o", ctrl)
    assert r.exit_code == 0, r.output
    return {"ctrl": ctrl, "log": prbs_log(d / "long.parquet", 120.0)}


COMMANDS = {
    # Ten minutes of the pneumatic cylinder over the high-lift-pneumatic reference; the
    # marker comes before the compiled kernel runs, the write after it.
    "simulate-pneumatic": lambda i, out: ["simulate", i["ctrl"], "--plant", CYLINDER, "-r",
                                          "high-lift-pneumatic", "--duration", "600", "-o", out],
    # A 120 s, 1 kHz log: the marker comes with the fit's first evaluation.
    "identify-120s": lambda i, out: ["identify", i["log"], "--quiet", "-o", out],
}
OUTPUT = {"simulate-pneumatic": "run.parquet", "identify-120s": "model.yaml"}
READY = {"simulate-pneumatic": "atbmw-trace: step simulate",
         "identify-120s": "atbmw-trace: step identify"}


def _child_signals():
    # A child started from a shell job may inherit SIGINT ignored; restore the defaults so
    # Python installs its own handler as it does in a terminal.
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _listing(d: Path) -> dict:
    return {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in d.iterdir()}


def _start(args, cwd: Path, trace: bool = True) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    if trace:
        env["ATBMW_TRACE"] = "1"
    return subprocess.Popen([sys.executable, "-m", "atbmw_tool", *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            preexec_fn=_child_signals)


def _wait_for(proc: subprocess.Popen, marker: str) -> list[str]:
    """The stderr lines up to and including ``marker``; fails if the run ends first."""
    seen = []
    for raw in proc.stderr:
        line = raw.decode().rstrip("\n")
        seen.append(line)
        if line == marker:
            return seen
    proc.wait()
    pytest.fail(f"the run ended (exit {proc.returncode}) without printing {marker!r}:\n"
                + "\n".join(seen))


def _previous_output(out: Path) -> None:
    out.write_bytes(PREVIOUS)
    os.utime(out, ns=(PREVIOUS_MTIME_NS, PREVIOUS_MTIME_NS))


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("command", list(COMMANDS))
def test_interrupted_run_leaves_no_output(tmp_path, inputs, command, sig):
    work = tmp_path / "out"
    work.mkdir()
    out = work / OUTPUT[command]
    _previous_output(out)
    before = _listing(work)

    proc = _start(COMMANDS[command](inputs, out), work)
    try:
        head = _wait_for(proc, READY[command])
        proc.send_signal(sig)
        stdout, rest = proc.communicate(timeout=HANG)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    stdout, stderr = stdout.decode(), "\n".join(head) + "\n" + rest.decode()

    assert proc.returncode == 128 + sig, (f"exit code {proc.returncode} after {sig.name} (expected "
                                          f"{128 + sig}): the run was not interrupted\n"
                                          f"{stdout}{stderr}")
    assert "Traceback" not in stderr, f"{sig.name} gave a traceback:\n{stderr}"
    lines = [ln for ln in stderr.strip().splitlines() if not ln.startswith("atbmw-trace: ")]
    assert len(lines) == 1 and lines[0].startswith("error: "), stderr
    assert f"interrupted by {sig.name}" in lines[0], stderr

    after = _listing(work)
    leftovers = [n for n in after if n.startswith(".") and n.endswith(".tmp")]
    assert not leftovers, f"temporary files left behind: {leftovers}"
    assert after == before, f"directory changed: {before} -> {after}"
    assert out.read_bytes() == PREVIOUS, "the previous output was overwritten by a partial one"
    assert out.stat().st_mtime_ns == PREVIOUS_MTIME_NS


# ------------------------------------------------------------ signals at random times

def _signalled_run(args, out: Path, delay: float, sig: int) -> dict:
    """Start a run, signal it ``delay`` s after the start, and judge the outcome."""
    _previous_output(out)
    t0 = time.monotonic()
    proc = _start(args, out.parent, trace=False)
    try:
        time.sleep(max(0.0, delay - (time.monotonic() - t0)))
        sent_ns = time.time_ns()
        ended_before = proc.poll() is not None
        if not ended_before:
            proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=HANG)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    rc = proc.returncode
    st = out.stat()
    untouched = out.read_bytes() == PREVIOUS and st.st_mtime_ns == PREVIOUS_MTIME_NS
    temporaries = [p.name for p in out.parent.iterdir() if p.name.endswith(".tmp")]
    if rc == 0:
        ok = not untouched and st.st_mtime_ns < sent_ns and not temporaries
        why = "exit 0 but the output is not a new one written before the signal"
    else:
        ok = untouched and not temporaries
        why = "non-zero exit but the previous output changed (or a temporary file stayed)"
    return {"delay": delay, "signal": signal.Signals(sig).name, "rc": rc, "ok": ok,
            "ended_before": ended_before, "why": None if ok else why,
            "stderr": stderr.decode()[-600:], "mtime_minus_signal_s": (st.st_mtime_ns - sent_ns) / 1e9}


def random_signal_campaign(tmp_path: Path, log: Path, n: int, seed: int) -> list[dict]:
    """``n`` runs of ``atbmw identify LOG``, each signalled at a uniform random time.

    The times span 0 to 1.15 times the duration of an unsignalled run, so they cover the
    interpreter's start, the imports, the fit, the write and the exit. They are stratified:
    that span is cut into ``n`` equal parts and each run's time is uniform in its own part,
    so that a few runs cover it as evenly as many. SIGINT and SIGTERM alternate. Two runs go
    at a time.
    """
    calib = tmp_path / "calibration"
    calib.mkdir()
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "atbmw_tool", "identify", str(log), "--quiet",
                        "-o", str(calib / "model.yaml")], capture_output=True, timeout=HANG,
                       preexec_fn=_child_signals)
    duration = time.monotonic() - t0
    assert r.returncode == 0, r.stderr.decode()
    rng = random.Random(seed)
    width = 1.15 * duration / n
    plan = [(rng.uniform(i * width, (i + 1) * width), (signal.SIGINT, signal.SIGTERM)[i % 2])
            for i in range(n)]
    rng.shuffle(plan)

    def one(i):
        d = tmp_path / f"run{i:03d}"
        d.mkdir()
        out = d / "model.yaml"
        delay, sig = plan[i]
        return _signalled_run(["identify", log, "--quiet", "-o", out], out, delay, sig)

    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(one, range(n)))
    return results


def _report(results: list[dict]) -> str:
    bad = [r for r in results if not r["ok"]]
    counts = {}
    for r in results:
        counts[r["rc"]] = counts.get(r["rc"], 0) + 1
    lines = [f"{len(results)} signals, exit codes {dict(sorted(counts.items()))}, {len(bad)} bad"]
    lines += [f"  at {r['delay']:.2f} s {r['signal']}: exit {r['rc']}: {r['why']} "
              f"(mtime - signal = {r['mtime_minus_signal_s']:+.3f} s)\n{r['stderr']}" for r in bad]
    return "\n".join(lines)


@pytest.fixture(scope="module")
def short_log(tmp_path_factory):
    return prbs_log(tmp_path_factory.mktemp("random_log") / "log10.parquet", 10.0, seed=5)


def test_signals_at_random_times_never_lose_a_stop_request(tmp_path, short_log):
    """Five signals over a run's whole life (the slow suite sends 30, and 200 to a long run)."""
    results = random_signal_campaign(tmp_path, short_log, n=5, seed=2024)
    assert all(r["ok"] for r in results), _report(results)
    assert any(r["rc"] in (130, 143) for r in results), _report(results)


@pytest.mark.slow  # 31 identify processes: 25 s
def test_thirty_signals_at_random_times(tmp_path, short_log):
    results = random_signal_campaign(tmp_path, short_log, n=30, seed=2024)
    assert all(r["ok"] for r in results), _report(results)
    assert any(r["rc"] in (130, 143) for r in results), _report(results)


@pytest.mark.slow  # 101 identify processes on a long log: 2 minutes
def test_a_hundred_signals_at_random_times_in_a_long_run(tmp_path):
    """A hundred signals over the life of a run with a long fit (a 300 s log), one in each
    hundredth of it (stratified: as even a cover as 200 uniform times, at half the cost)."""
    log = prbs_log(tmp_path / "log300.parquet", 300.0)
    results = random_signal_campaign(tmp_path, log, n=100, seed=26)
    print(_report(results))
    assert all(r["ok"] for r in results), _report(results)
