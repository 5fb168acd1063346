"""The part files of a sweep directory: ``DIR/runs/part-<chunk>.parquet``, one row per plant.

Each part is written once, atomically (temporary file, then rename), by the worker that ran
the chunk; a rerun of the chunk overwrites it. This module reads and writes them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import DataError
from .atomic import write_with

__all__ = ["part_path", "write_part", "read_rows", "read_summary"]


def part_path(runs_dir: str | Path, chunk: int) -> Path:
    """``runs_dir/part-<chunk, 6 digits>.parquet``.

    Parameters
    ----------
    runs_dir : str or Path
    chunk : int

    Examples
    --------
    >>> part_path("out/runs", 3).name
    'part-000003.parquet'
    """
    return Path(runs_dir) / f"part-{int(chunk):06d}.parquet"


def write_part(path: str | Path, columns: dict, meta: dict) -> Path:
    """Write one part atomically.

    Parameters
    ----------
    path : str or Path
    columns : dict of str to (k,) array
    meta : dict
        Stored as JSON under the Parquet key ``atbmw``.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp(); os.mkdir(f"{d}/runs")
    >>> _ = write_part(part_path(f"{d}/runs", 0), {"id": np.arange(2), "stable": np.ones(2, bool)}, {})
    >>> read_rows(d)["id"].tolist()
    [0, 1]
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({k: np.asarray(v) for k, v in columns.items()})
    table = table.replace_schema_metadata({"atbmw": json.dumps(meta)})
    return write_with(path, lambda tmp: pq.write_table(table, tmp))


def read_rows(directory: str | Path) -> dict:
    """Every row of a sweep directory as ``{column: (n,) array}``, sorted by id.

    Parameters
    ----------
    directory : str or Path
        A sweep output directory (with ``runs/part-*.parquet``).

    Returns
    -------
    dict of str to (n,) array

    Examples
    --------
    >>> read_rows("no/such/sweep")
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.DataError: no/such/sweep/runs: no part files (run `atbmw sweep ... -o DIR` first)
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    runs = Path(directory) / "runs"
    parts = sorted(runs.glob("part-*.parquet"))
    if not parts:
        raise DataError("no part files", source=str(runs), hint="run `atbmw sweep ... -o DIR` first")
    tables = []
    for p in parts:
        try:
            tables.append(pq.read_table(p))
        except (OSError, pa.ArrowException) as exc:
            raise DataError(f"not a readable Parquet part ({' '.join(str(exc).split())[:120]})",
                            source=str(p), hint="rerun the sweep with --resume after deleting it") from None
    try:
        table = pa.concat_tables(tables)
    except pa.ArrowException:
        raise DataError("the part files have different columns", source=str(runs),
                        hint="the directory mixes sweeps; rerun into a new directory") from None
    import pandas  # noqa: F401 - before Arrow's C++ import of it, which drops a KeyboardInterrupt

    cols = {name: table.column(name).to_numpy() for name in table.column_names}
    order = np.argsort(cols["id"], kind="stable")
    return {k: v[order] for k, v in cols.items()}


def read_summary(directory: str | Path) -> dict:
    """``DIR/summary.json`` of a sweep.

    Parameters
    ----------
    directory : str or Path

    Examples
    --------
    >>> read_summary("no/such/sweep")
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.DataError: no/such/sweep/summary.json: not found (is this a sweep directory? run `atbmw sweep ... -o DIR`)
    """
    p = Path(directory) / "summary.json"
    if not p.is_file():
        raise DataError("not found", source=str(p),
                        hint="is this a sweep directory? run `atbmw sweep ... -o DIR`")
    try:
        return json.loads(p.read_text())
    except ValueError:
        raise DataError("not valid JSON", source=str(p)) from None
