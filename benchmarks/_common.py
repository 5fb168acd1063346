"""Shared helpers of the benchmarks: timing with repeats, paper fixtures."""

from __future__ import annotations

import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "datasets" / "paper"


def best_of(fn, repeat: int = 5) -> float:
    """Smallest wall time of ``repeat`` calls, in seconds (the least disturbed run)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def byte_compile_package() -> None:
    """Write atbmw_tool's byte code, as pip does when it installs a wheel.

    An editable install writes it at a module's first import, unless
    ``PYTHONDONTWRITEBYTECODE`` is set: then every run compiles the package from source
    (0.15-0.2 s of ``atbmw check``), which no installed user pays. ``compileall`` writes it
    whatever that variable says.
    """
    import compileall

    if not compileall.compile_dir(str(ROOT / "atbmw_tool"), quiet=1):
        raise SystemExit("could not byte-compile atbmw_tool")


def load_average() -> str:
    """The 1-, 5- and 15-minute load averages, as ``uptime`` prints them."""
    import os

    return ", ".join(f"{x:.2f}" for x in os.getloadavg())
