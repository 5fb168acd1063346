"""A sweep whose disk fills up: atbmw's one line on stderr, the worker's report in DIR/worker.log.

The disk is real: a 640 KiB tmpfs mounted here (root only: elsewhere the test skips and says
why), nearly filled by a ballast file, so the sweep's part files fill it within a few chunks.
The worker's ``write_table`` then fails with ENOSPC inside a Dask task.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from atbmw_tool.synthesis import design_uie_lqg
from atbmw_tool.io.convert import load, save

from .conftest import PAPER

B_CATI = PAPER / "models" / "B_catI.yaml"
CONFIG_B = PAPER / "configs" / "table_II_B.yaml"
VENV_BIN = Path(sys.executable).parent
#: Room left on the small disk: the workers' log reserve (64 KiB) and a few part files.
ROOM = 112 * 1024


@pytest.fixture
def small_disk(tmp_path):
    mnt = tmp_path / "disk"
    mnt.mkdir()
    if os.name != "posix" or os.geteuid() != 0 or not shutil.which("mount"):
        pytest.skip("mounting a small tmpfs needs root (CI runs as root)")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=640k,mode=0755", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        st = os.statvfs(mnt)
        free = st.f_bavail * st.f_frsize
        with open(mnt / "ballast", "wb") as fh:
            fh.write(b"\0" * max(0, free - ROOM))
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


@pytest.mark.slow  # a real sweep until the disk is full: about 10 s
def test_sweep_on_a_full_disk_prints_one_line_and_logs_the_worker_report(tmp_path, small_disk):
    ctrl = tmp_path / "ctrl_B.yaml"
    save(design_uie_lqg(load(B_CATI), load(CONFIG_B)), ctrl)
    out = small_disk / "sweep"
    args = [str(VENV_BIN / "atbmw"), "sweep", str(ctrl), "--plant", str(B_CATI), "-r", "step",
            "--duration", "5", "--n", "400", "--chunk", "2", "--seed", "5", "--workers", "1",
            "--quiet", "-o", str(out), "--perturb", "a21=±20%", "--perturb", "b2=±20%"]
    r = subprocess.run(args, capture_output=True, text=True, timeout=600,
                       preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert r.returncode == 1, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, f"more than atbmw's one line on stderr:\n{r.stderr}"
    assert lines[0].startswith("error: a sweep task failed: OSError"), lines[0]
    assert "No space left on device" in lines[0] and "rerun with --resume" in lines[0]
    assert f"the workers' report is in {out / 'worker.log'}" in lines[0]
    assert "Traceback" not in r.stderr and "distributed" not in r.stderr

    report = (out / "worker.log").read_text()
    assert "distributed.worker" in report and "Compute Failed" in report, report
    assert "No space left on device" in report and "Traceback" in report, report
    parts = sorted((out / "runs").glob("part-*.parquet"))
    assert 1 <= len(parts) < 200, len(parts)  # the disk filled mid-sweep; complete parts stay
    assert not list((out / "runs").glob(".*.tmp"))
