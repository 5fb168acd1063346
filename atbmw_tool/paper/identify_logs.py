"""``make paper``'s identifications: several models' synthetic logs identified in one process.

Each model is identified exactly as ``atbmw identify EST --validation VAL --quiet -o OUT``
would (the same defaults, and that command recorded in the spec's provenance), so the specs
are those of one ``atbmw identify`` per model; one process pays for the imports (scipy's
signal, stats and optimize: about 1.2 s of CPU) once instead of ten times. ``make`` passes
only the models whose spec is missing or older than their logs.

Run: ``python -m atbmw_tool.paper.identify_logs OUT_DIR SYN/NAME_prbs_40dB_estimation.parquet ...``
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

__all__ = ["identify_logs"]


def identify_logs(out_dir, estimation_logs) -> list[Path]:
    """Identify each ``DIR/NAME_prbs_40dB_estimation.parquet`` (validated on
    ``DIR/NAME_prbs_40dB_validation.parquet``) into ``out_dir/NAME.yaml``; return the specs.

    Paths are used as given, as ``make`` gives them to ``atbmw identify``.
    """
    from .. import LogSelection, identify_file
    from .check import record_computation

    suffix = "_prbs_40dB_estimation.parquet"
    written = []
    for est in estimation_logs:
        if not est.endswith(suffix):
            raise ValueError(f"{est}: expected a file named NAME{suffix}")
        val = est[: -len(suffix)] + "_prbs_40dB_validation.parquet"
        out = f"{out_dir}/{Path(est).name[: -len(suffix)]}.yaml"
        argv = ["identify", est, "--validation", val, "--quiet", "-o", out]
        command = "atbmw " + " ".join(shlex.quote(a) for a in argv)
        identify_file(Path(est), Path(out), LogSelection(), validation=Path(val),
                      command=command)
        written.append(Path(out))
        record_computation(f"identify_logs {Path(out).stem}", out_dir)
    return written


if __name__ == "__main__":
    from .. import AtbmwError

    try:
        for path in identify_logs(sys.argv[1], sys.argv[2:]):
            print(f"wrote {path}")
    except AtbmwError as exc:
        print(f"error: {exc.one_line()}", file=sys.stderr)
        raise SystemExit(1) from None
