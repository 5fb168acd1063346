"""The stop request: a flag that SIGINT/SIGTERM set, which no swallowed exception can lose.

In-process checks use :func:`atbmw_tool.stop.request` (no real signal reaches pytest); the
signal paths run in a fresh interpreter each, with the real handlers installed. The CLI
checks run the real entry point in a subprocess with one function wrapped so that the
signal lands at a known place: swallowed on the way (as Arrow's C++ pandas import did),
inside the pandas import itself, or after the output is written.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from atbmw_tool import stop
from atbmw_tool.io.atomic import write_text_atomic
from atbmw_tool.io.logs import write_log

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX signals")

PREVIOUS = "output of a previous run\n"
PREVIOUS_NS = 10**18


@pytest.fixture
def clean_request():
    stop.reset()
    yield
    stop.reset()


def _previous(path: Path) -> Path:
    path.write_text(PREVIOUS)
    os.utime(path, ns=(PREVIOUS_NS, PREVIOUS_NS))
    return path


def _untouched(path: Path) -> bool:
    return path.read_text() == PREVIOUS and path.stat().st_mtime_ns == PREVIOUS_NS


def _no_temporaries(d: Path) -> list[str]:
    return [p.name for p in d.iterdir() if p.name.startswith(".") and p.name.endswith(".tmp")]


def test_a_request_aborts_every_later_write(tmp_path, clean_request):
    out = _previous(tmp_path / "model.yaml")
    stop.request(signal.SIGTERM)
    with pytest.raises(stop.StopRequested, match="SIGTERM"):
        write_text_atomic(out, "new\n")
    with pytest.raises(KeyboardInterrupt):
        write_text_atomic(tmp_path / "fresh.txt", "new\n")
    assert _untouched(out) and not (tmp_path / "fresh.txt").exists()
    assert not _no_temporaries(tmp_path)
    assert stop.exit_code() == 143 and stop.pending()
    with pytest.raises(stop.StopRequested):
        stop.check("a step")


def test_the_check_before_the_rename_removes_the_temporary(tmp_path, clean_request):
    from atbmw_tool.io.atomic import atomic_path

    out = _previous(tmp_path / "run.csv")
    with pytest.raises(stop.StopRequested):
        with atomic_path(out) as tmp:
            tmp.write_text("complete new content\n")
            stop.request(signal.SIGINT)  # arrives while the content is being written
    assert _untouched(out) and not _no_temporaries(tmp_path)
    assert stop.exit_code() == 130 and stop.written() == []


def test_without_a_request_writes_are_recorded(tmp_path, clean_request):
    stop.begin("test")
    write_text_atomic(tmp_path / "a.txt", "a\n")
    write_text_atomic(tmp_path / "b.txt", "b\n")
    assert stop.written() == [str(tmp_path / "a.txt"), str(tmp_path / "b.txt")]
    assert stop.requested() is None and not stop.pending()
    assert stop.finish() is False


SCENARIO = """
import os, signal, sys, time
from pathlib import Path
from atbmw_tool import stop
from atbmw_tool.io.atomic import write_text_atomic
d = Path(sys.argv[1])
stop.install()
stop.begin("scenario")

def kill(sig=signal.SIGTERM):
    os.kill(os.getpid(), sig)
    time.sleep(0.01)   # the handler runs here, in the main thread
"""


def _scenario(tmp_path, body: str) -> str:
    code = SCENARIO + textwrap.dedent(body) + "\nprint('ok')\n"
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stdout + r.stderr
    return r.stdout


def test_a_swallowed_interrupt_still_stops_the_write(tmp_path):
    _scenario(tmp_path, """
        try:
            kill()
        except KeyboardInterrupt:
            pass                      # swallowed on the way, as a dependency may do
        assert stop.requested() == signal.SIGTERM and stop.pending()
        (d / "out.txt").write_text("previous")
        try:
            write_text_atomic(d / "out.txt", "new")
            raise SystemExit("the write went through after the stop request")
        except stop.StopRequested:
            pass
        assert (d / "out.txt").read_text() == "previous"
        assert not [p for p in d.iterdir() if p.name.endswith(".tmp")]
        assert stop.exit_code() == 143
    """)


def test_a_request_after_the_last_write_lets_the_command_finish(tmp_path):
    _scenario(tmp_path, """
        write_text_atomic(d / "a.txt", "a")
        kill(signal.SIGINT)           # no exception: the output is complete and in place
        assert stop.requested() == signal.SIGINT and not stop.pending()
        assert stop.finish() is True  # came late: exit 0, nothing was left to stop
        os.kill(os.getpid(), signal.SIGTERM)   # after finish: ignored
        time.sleep(0.01)
    """)


def test_a_request_after_a_write_stops_the_next_write(tmp_path):
    _scenario(tmp_path, """
        write_text_atomic(d / "a.txt", "a")
        kill()
        try:
            write_text_atomic(d / "b.txt", "b")
            raise SystemExit("second output written after the stop request")
        except stop.StopRequested:
            pass
        assert not (d / "b.txt").exists() and stop.pending()
        assert stop.written() == [str(d / "a.txt")]
    """)


def test_a_request_after_a_write_interrupts_long_work_after_the_grace(tmp_path):
    _scenario(tmp_path, """
        write_text_atomic(d / "a.txt", "a")
        kill()
        t0 = time.monotonic()
        try:
            while time.monotonic() - t0 < 10 * stop.GRACE:
                sum(range(1000))      # long work without a check point
            raise SystemExit("not interrupted after the grace")
        except stop.StopRequested:
            waited = time.monotonic() - t0
        assert stop.GRACE * 0.9 <= waited < 5 * stop.GRACE, waited
        assert stop.pending()
    """)


def test_a_second_signal_interrupts_at_once(tmp_path):
    _scenario(tmp_path, """
        write_text_atomic(d / "a.txt", "a")
        kill(signal.SIGINT)
        try:
            kill(signal.SIGINT)
            raise SystemExit("the second signal did not raise")
        except stop.StopRequested:
            pass
        assert stop.pending() and stop.exit_code() == 130
    """)


# ------------------------------------------------------------------ the CLI boundary

WRAPPED = """
import os, signal, sys, time
import {module} as target
original = target.{name}

def wrapped(*args, **kwargs):
{body}

target.{name} = wrapped
sys.argv = ["atbmw", *sys.argv[1:]]
from atbmw_tool.cli.entry import main
main()
"""


@pytest.fixture(scope="module")
def short_log(tmp_path_factory):
    import scipy.signal

    rng = np.random.default_rng(3)
    n = 5000
    t = np.arange(n) * 1e-3
    u = np.repeat(np.sign(rng.standard_normal(n // 20)), 20)
    num, den, _ = scipy.signal.cont2discrete(([50.0], [1.0, 14.0, 100.0]), 1e-3)
    y = scipy.signal.lfilter(np.ravel(num), den, u) + 1e-3 * rng.standard_normal(n)
    p = tmp_path_factory.mktemp("stop_log") / "log.parquet"
    write_log(p, {"t": t, "u": u, "y": y}, units={"t": "s", "u": "V", "y": "mm"})
    return p


def _identify_wrapped(tmp_path, log, module, name, body, env=None):
    out = _previous(tmp_path / "model.yaml")
    code = WRAPPED.format(module=module, name=name, body=textwrap.indent(textwrap.dedent(body), "    "))
    r = subprocess.run([sys.executable, "-c", code, "identify", str(log), "--quiet", "-o", str(out)],
                       capture_output=True, text=True, timeout=120, env={**os.environ, **(env or {})})
    return r, out


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)],
                         ids=["SIGTERM", "SIGINT"])
def test_cli_exits_with_the_signal_even_when_the_interrupt_was_swallowed(tmp_path, short_log,
                                                                         sig, code):
    r, out = _identify_wrapped(tmp_path, short_log, "atbmw_tool.workflows.identify", "read_record",
                               f"""
        record = original(*args, **kwargs)
        try:
            os.kill(os.getpid(), {int(sig)})
            time.sleep(0.05)
        except KeyboardInterrupt:
            pass          # swallowed: the command goes on to identify and to save
        return record
    """)
    assert r.returncode == code, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "interrupted by " + sig.name in lines[0], r.stderr
    assert "no output was written" in lines[0]
    assert _untouched(out) and not _no_temporaries(tmp_path) and "wrote" not in r.stdout


def test_cli_signal_inside_the_pandas_import_of_the_log_reader(tmp_path, short_log):
    # The import that Arrow's C++ converter does (and whose interrupt it dropped). float64
    # columns are read from their buffers; a float32 column still takes Arrow's converter.
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(short_log)
    i = table.column_names.index("u")
    table = table.set_column(i, table.schema.field(i).with_type(pa.float32()),
                             table.column("u").cast(pa.float32()))
    short_log = tmp_path / "log_f32.parquet"
    pq.write_table(table, short_log)
    code = """
import os, signal, sys, time
class SignalInPandas:
    def find_spec(self, name, path=None, target=None):
        if name == "pandas.core.frame":
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)
        return None
sys.meta_path.insert(0, SignalInPandas())
sys.argv = ["atbmw", *sys.argv[1:]]
from atbmw_tool.cli.entry import main
main()
"""
    out = _previous(tmp_path / "model.yaml")
    r = subprocess.run([sys.executable, "-c", code, "identify", str(short_log), "--quiet", "-o",
                        str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 143, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and "interrupted by SIGTERM" in r.stderr, r.stderr
    assert _untouched(out) and not _no_temporaries(tmp_path)


def test_cli_signal_after_the_output_was_written_exits_0(tmp_path, short_log):
    r, out = _identify_wrapped(tmp_path, short_log, "atbmw_tool.workflows.identify", "save", """
        result = original(*args, **kwargs)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)
        return result
    """, env={"ATBMW_TRACE": "1"})
    assert r.returncode == 0, r.stdout + r.stderr
    assert "wrote" in r.stdout and not _untouched(out)
    trace = r.stderr.splitlines()
    assert trace.index(f"atbmw-trace: wrote {out}") < trace.index("atbmw-trace: signal SIGTERM in written")
    assert "note: SIGTERM came after the output was written; nothing was left to stop" in r.stderr


def test_cli_stopped_between_two_outputs_names_the_complete_ones(tmp_path):
    """A signal after the second of eight logs: the loop's next check stops the command."""
    out = tmp_path / "logs"
    code = WRAPPED.format(module="atbmw_tool.workflows.datasets", name="write_log", body=textwrap.indent(
        textwrap.dedent("""
        path = original(*args, **kwargs)
        if len(list(path.parent.glob("*.parquet"))) == 2:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)
        return path
        """), "    "))
    r = subprocess.run([sys.executable, "-c", code, "datasets", "generate", "--model", "B_catI",
                        "-o", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 143, r.stdout + r.stderr
    written = sorted(p.name for p in out.glob("*.parquet"))
    assert len(written) == 2 and not _no_temporaries(out), written
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "interrupted by SIGTERM after writing" in lines[0], r.stderr
    assert all(name in lines[0] for name in written) and "nothing else was written" in lines[0]
