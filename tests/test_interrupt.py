"""Interrupting a long command (SIGINT, SIGTERM) leaves no partial output behind.

The real entry point runs in a subprocess (``python -m atbmw_tool``, the same ``main()``
as the ``atbmw`` console script, which turns SIGTERM into a clean interruption). Each run
is long (the pneumatic cylinder simulated for an hour over the high-lift-pneumatic reference,
several seconds; a 600 s, 1 kHz log identified, over ten seconds); it is signalled mid-way and must
exit non-zero without a traceback, leave no output and no ``.*.tmp`` file, and keep the
bytes and mtime of the output a previous run left at the same path.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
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

#: Seconds between start and signal: past the imports and input checks, well before the end.
WAIT = 2.5
PREVIOUS = b"output of a previous run: must keep these bytes\n"
PREVIOUS_MTIME_NS = 1_000_000_000 * 1_000_000_000

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX signals")


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("long_inputs")
    lin, ctrl = d / "lin.yaml", d / "pneumatic_ctrl.yaml"
    r = invoke("linearize", CYLINDER, "-o", lin)
    assert r.exit_code == 0, r.output
    r = invoke("design", lin, "-c", PNEUMATIC_DESIGN, "-o", ctrl)
    assert r.exit_code == 0, r.output
    # 600 s at 1 kHz of a PRBS-like input through 50 / (s^2 + 14 s + 100), 40 dB SNR
    import scipy.signal

    rng = np.random.default_rng(7)
    n = 600_000
    t = np.arange(n) * 1e-3
    u = np.repeat(np.sign(rng.standard_normal(n // 20)), 20)
    num, den, _ = scipy.signal.cont2discrete(([50.0], [1.0, 14.0, 100.0]), 1e-3)
    y = scipy.signal.lfilter(np.ravel(num), den, u)
    y = y + 0.01 * np.std(y) * rng.standard_normal(n)
    log = d / "long.parquet"
    write_log(log, {"t": t, "u": u, "y": y}, units={"t": "s", "u": "V", "y": "mm"})
    return {"ctrl": ctrl, "log": log}


COMMANDS = {
    # One hour of the pneumatic cylinder: the compiled kernel runs 60 s in about 0.1 s, so a
    # run long enough to be signalled mid-way is this long (about 8 s, 0.8 GB here).
    "simulate-pneumatic": lambda i, out: ["simulate", i["ctrl"], "--plant", CYLINDER, "-r",
                                          "high-lift-pneumatic", "--duration", "3600", "-o", out],
    "identify-600s": lambda i, out: ["identify", i["log"], "--quiet", "-o", out],
}
OUTPUT = {"simulate-pneumatic": "run.parquet", "identify-600s": "model.yaml"}


def _child_signals():
    # A child started from a shell job may inherit SIGINT ignored; restore the defaults so
    # Python installs its own handler as it does in a terminal.
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _listing(d: Path) -> dict:
    return {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in d.iterdir()}


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("command", list(COMMANDS))
def test_interrupted_run_leaves_no_output(tmp_path, inputs, command, sig):
    work = tmp_path / "out"
    work.mkdir()
    out = work / OUTPUT[command]
    out.write_bytes(PREVIOUS)
    os.utime(out, ns=(PREVIOUS_MTIME_NS, PREVIOUS_MTIME_NS))
    before = _listing(work)

    args = [sys.executable, "-m", "atbmw_tool", *map(str, COMMANDS[command](inputs, out))]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(args, cwd=work, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=env, preexec_fn=_child_signals)
    try:
        time.sleep(WAIT)
        if proc.poll() is not None:
            stdout, stderr = proc.communicate()
            pytest.fail(f"{command} finished (exit {proc.returncode}) before the signal was sent "
                        f"after {WAIT} s: lengthen the run so the interruption is tested.\n"
                        f"stdout: {stdout.decode()}\nstderr: {stderr.decode()}")
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    stdout, stderr = stdout.decode(), stderr.decode()

    assert proc.returncode != 0, (f"exit code 0 after {sig.name}: the run was not interrupted\n"
                                  f"{stdout}{stderr}")
    assert "Traceback" not in stderr, (
        f"{sig.name} gave a traceback (if it points into an import, the signal came before the "
        f"command started: raise WAIT):\n{stderr}")
    assert proc.returncode > 0, (f"killed by {signal.Signals(-proc.returncode).name}: the tool did not "
                                 "handle the signal, so it could not clean up its temporary file")
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), stderr
    assert "interrupted" in lines[0], stderr

    after = _listing(work)
    leftovers = [n for n in after if n.startswith(".") and n.endswith(".tmp")]
    assert not leftovers, f"temporary files left behind: {leftovers}"
    assert after == before, f"directory changed: {before} -> {after}"
    assert out.read_bytes() == PREVIOUS, "the previous output was overwritten by a partial one"
    assert out.stat().st_mtime_ns == PREVIOUS_MTIME_NS
