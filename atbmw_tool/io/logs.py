"""Logs: Parquet (native), CSV and MATLAB ``.mat``, with units.

A log written by the tool is a Parquet file whose schema metadata key ``atbmw`` holds JSON:
``{"units": {column: unit}, ...provenance...}``. Reading returns a :class:`Log` of 1-D
float arrays; validation of time grids lives in :func:`require_uniform_time`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError
from .atomic import atomic_path

__all__ = ["Log", "read_log", "write_log", "require_uniform_time", "MAX_LOG_SAMPLES"]

META_KEY = b"atbmw"
#: Logs with more rows than this are refused up front (memory: ~8 bytes per value).
MAX_LOG_SAMPLES = 50_000_000


@dataclass(frozen=True, eq=False)
class Log:
    """Columns of a log as 1-D float arrays, with their units and metadata."""

    columns: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)
    source: str | None = None

    def column(self, name: str) -> np.ndarray:
        if name not in self.columns:
            raise DataError(f"column '{name}' not found", source=self.source, field=name,
                            hint=f"columns are: {', '.join(self.columns) or 'none'}")
        return self.columns[name]

    def unit(self, name: str) -> str | None:
        return self.units.get(name)

    @property
    def n_rows(self) -> int:
        return next(iter(self.columns.values())).size if self.columns else 0


def _finite_columns(cols: dict[str, np.ndarray], source: str, names=None) -> None:
    for name in (names or cols):
        a = cols[name]
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise DataError(f"column '{name}' has NaN or Inf (first at row {bad[0]})", source=source,
                            field=name, hint="remove or interpolate the dropout first")


def read_log(path: str | Path, *, mat_variables: tuple[str, ...] | None = None) -> Log:
    """Read a Parquet, CSV or ``.mat`` log.

    Numeric columns only; a column of non-numbers is an error naming it. For ``.mat``
    files, every 1-D (or N x 1) numeric variable becomes a column and scalars go to
    ``metadata['scalars']``.
    """
    p = Path(path)
    src = str(path)
    if not p.exists():
        raise DataError("file not found", source=src)
    if p.is_dir():
        raise DataError("is a directory, expected a log file", source=src)
    if p.stat().st_size == 0:
        raise DataError("file is empty", source=src)
    suffix = p.suffix.lower()
    if suffix == ".parquet":
        return _read_parquet(p, src)
    if suffix == ".csv":
        return _read_csv(p, src)
    if suffix == ".mat":
        return _read_mat(p, src, mat_variables)
    raise DataError(f"unknown log format '{p.suffix}'", source=src,
                    hint="use .parquet, .csv or .mat")


def _numeric(name: str, values, source: str) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise DataError(f"column '{name}' is not numeric", source=source, field=name) from None
    return a


def _read_parquet(p: Path, src: str) -> Log:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        pf = pq.ParquetFile(p)
        if pf.metadata.num_rows > MAX_LOG_SAMPLES:
            raise DataError(f"log has {pf.metadata.num_rows} rows; the limit is {MAX_LOG_SAMPLES} "
                            f"(~{pf.metadata.num_rows * pf.metadata.num_columns * 8 / 1e9:.1f} GB "
                            "as float64)", source=src, hint="cut it with --range or downsample")
        table = pf.read()
    except DataError:
        raise
    except Exception as exc:  # noqa: BLE001 - a corrupt file can make the parser raise anything
        if isinstance(exc, MemoryError):
            raise
        raise DataError(f"not a readable Parquet file ({str(exc).splitlines()[0][:120]})",
                        source=src) from None
    meta = {}
    raw = (table.schema.metadata or {}).get(META_KEY)
    if raw:
        try:
            meta = json.loads(raw)
        except ValueError:
            meta = {}
    cols = {}
    for name in table.column_names:
        col = table.column(name)
        if not (pa.types.is_floating(col.type) or pa.types.is_integer(col.type)):
            raise DataError(f"column '{name}' is not numeric ({col.type})", source=src, field=name)
        cols[name] = np.asarray(col.to_numpy(zero_copy_only=False), dtype=float)
    if not cols or table.num_rows == 0:
        raise DataError("log has no rows", source=src)
    units = {k: str(v) for k, v in (meta.get("units") or {}).items()}
    return Log(columns=cols, units=units, metadata=meta, source=src)


def _read_csv(p: Path, src: str) -> Log:
    import pandas as pd

    try:
        df = pd.read_csv(p)
    except pd.errors.EmptyDataError:
        raise DataError("CSV file has no header or data", source=src) from None
    except Exception as exc:  # noqa: BLE001 - the CSV parser raises many types on bad input
        if isinstance(exc, MemoryError):
            raise
        raise DataError(f"not a readable CSV file ({str(exc).splitlines()[0][:120]})",
                        source=src) from None
    if df.shape[0] == 0:
        raise DataError("CSV file has a header but no data rows", source=src)
    if df.shape[0] > MAX_LOG_SAMPLES:
        raise DataError(f"log has {df.shape[0]} rows; the limit is {MAX_LOG_SAMPLES}", source=src)
    cols = {}
    units = {}
    for name in df.columns:
        key = str(name).strip()
        # "y [mm]" headers carry units
        if key.endswith("]") and "[" in key:
            key, unit = key[:-1].split("[", 1)
            key = key.strip()
            units[key] = unit.strip()
        series = pd.to_numeric(df[name], errors="coerce")
        if series.isna().any() and not df[name].isna().any():
            row = int(np.flatnonzero(series.isna().to_numpy())[0])
            raise DataError(f"column '{key}' has a non-number at row {row}: {df[name].iloc[row]!r}",
                            source=src, field=key)
        cols[key] = series.to_numpy(dtype=float)
    return Log(columns=cols, units=units, metadata={}, source=src)


def _read_mat(p: Path, src: str, names) -> Log:
    import scipy.io

    try:
        mat = scipy.io.loadmat(p, squeeze_me=False)
    except Exception as exc:  # noqa: BLE001 - scipy's parser raises anything on a corrupt file
        if isinstance(exc, MemoryError):
            raise
        raise DataError(f"not a readable .mat file ({str(exc).splitlines()[0][:120]})",
                        source=src) from None
    cols, scalars = {}, {}
    for key, val in mat.items():
        if key.startswith("__") or not isinstance(val, np.ndarray) or val.dtype.kind not in "fiu":
            continue
        if val.size == 1:
            scalars[key] = float(val.ravel()[0])
        elif val.ndim == 2 and min(val.shape) == 1:
            cols[key] = val.astype(float).ravel()
    if names:
        missing = [n for n in names if n not in cols]
        if missing:
            raise DataError(f"variable(s) {', '.join(missing)} not found in the .mat file", source=src,
                            field=missing[0], hint=f"vector variables are: {', '.join(cols) or 'none'}")
    if not cols:
        raise DataError("the .mat file holds no vector variables", source=src)
    lengths = {k: v.size for k, v in cols.items()}
    return Log(columns=cols, units={}, metadata={"scalars": scalars, "lengths": lengths}, source=src)


def require_uniform_time(t: np.ndarray, *, source: str | None = None, name: str = "t") -> float:
    """Check ``t`` is finite, strictly increasing and uniformly sampled; return dt."""
    from ..timegrid import uniform_dt

    return uniform_dt(t, name=name, source=source)


def write_log(path: str | Path, columns: dict[str, np.ndarray], *, units: dict[str, str] | None = None,
              metadata: dict | None = None) -> Path:
    """Write columns as Parquet with units and metadata in the schema, atomically.

    Output is deterministic: fixed column order, no timestamps, no statistics that vary.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = list(columns)
    n = {np.asarray(columns[k]).size for k in names}
    if len(n) != 1:
        raise DataError(f"columns differ in length: {({k: np.asarray(columns[k]).size for k in names})}")
    # From the buffer, not pa.array(): that one imports pandas (0.6 s) to check array types.
    arrays = [pa.Array.from_buffers(pa.float64(), len(col), [None, pa.py_buffer(col)])
              for col in (np.ascontiguousarray(np.asarray(columns[k], dtype=float)).ravel()
                          for k in names)]
    meta = {"units": dict(units or {}), **(metadata or {})}
    text = json.dumps(meta, sort_keys=True, default=_json_default)
    schema = pa.schema([pa.field(k, pa.float64()) for k in names], metadata={META_KEY: text.encode()})
    table = pa.Table.from_arrays(arrays, schema=schema)
    with atomic_path(path) as tmp:
        # Floats barely compress as they are; byte-stream split halves them, and skipping
        # the dictionary attempt (useless for floats) makes writing 10x faster.
        pq.write_table(table, tmp, compression="zstd", use_dictionary=False,
                       use_byte_stream_split=True)
    return Path(path)


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        v = o.item()
        return v if not (isinstance(v, float) and not math.isfinite(v)) else str(v)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serializable: {type(o).__name__}")
