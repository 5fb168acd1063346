"""Logs: Parquet (native), CSV and MATLAB ``.mat``, with units.

A log written by the tool is a Parquet file whose schema metadata key ``atbmw`` holds JSON:
``{"units": {column: unit}, ...provenance...}``, or a CSV file whose header names the
columns ``name [unit]`` and whose leading comment block holds the same metadata, one line
per key: ``# atbmw KEY: JSON``. The format follows the extension (:func:`check_log_path`).

Units: a column named ``name [unit]`` (in Parquet, CSV or ``.mat``) is the column ``name``
with that unit; when a Parquet log also records the unit in its metadata, both must agree.
Time: :meth:`Log.time_seconds` converts ``ms``/``us``/``ns``/``min`` to seconds (an unknown unit
is refused) and warns when a unitless time column steps by 1.0 or more. Units are checked
against the known set of :mod:`atbmw_tool.io.units` (:meth:`Log.check_units`).
CSV dialect: the delimiter (``,``, ``;`` or tab) is sniffed from the header line; a
decimal comma needs ``decimal=","`` and is otherwise refused with a message saying so.

Reading returns a :class:`Log` of 1-D float arrays; validation of time grids lives in
:func:`atbmw_tool.timegrid.uniform_dt`.
"""

from __future__ import annotations

import json
import math
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import AtbmwWarning, DataError
from .atomic import atomic_path, write_with
from .units import check_unit, warn_implausible_sampling

__all__ = ["Log", "read_log", "write_log", "MAX_LOG_SAMPLES",
           "split_unit", "check_log_path", "TIME_UNITS", "LOG_FORMATS"]

META_KEY = b"atbmw"
#: Logs with more rows than this are refused up front (memory: ~8 bytes per value).
MAX_LOG_SAMPLES = 50_000_000
#: Time units read from a log, as the divisor that turns them into seconds (division, not
#: multiplication by 1e-3, so integer milliseconds convert to the same floats as decimal
#: seconds would read).
TIME_UNITS = {"s": 1.0, "ms": 1e3, "us": 1e6, "\u00b5s": 1e6, "\u03bcs": 1e6, "ns": 1e9,
              "min": 1 / 60}
#: Time units longer than a second, as the exact factor that turns them into seconds.
_TIME_FACTORS = {"min": 60.0}
#: Formats a log may be written in, by extension.
LOG_FORMATS = (".parquet", ".csv")
#: A unitless time column stepping by this much or more draws a warning (probably ms).
SUSPICIOUS_TIME_STEP = 1.0
#: The comment prefix of a metadata line in a CSV log.
CSV_META_PREFIX = "# atbmw "
_UNIT_NAME = re.compile(r"^(.*?)\s*\[([^\[\]]*)\]\s*$")


def split_unit(name: str) -> tuple[str, str | None]:
    """``"y [mm]"`` -> ``("y", "mm")``; a name without brackets -> ``(name, None)``.

    Parameters
    ----------
    name : str
        A column name, possibly ending in ``[unit]``.

    Returns
    -------
    (str, str or None)
        The bare name and the unit (``None`` when the name carries none).

    Examples
    --------
    >>> split_unit("t [ms]")
    ('t', 'ms')
    >>> split_unit(" u ")
    ('u', None)
    """
    key = str(name).strip()
    m = _UNIT_NAME.match(key)
    if m and m.group(1).strip() and m.group(2).strip():
        return m.group(1).strip(), m.group(2).strip()
    return key, None


def check_log_path(path: str | Path) -> str:
    """Refuse, before any work, a log output whose extension is not a format the tool writes.

    Parameters
    ----------
    path : str or Path
        The log to write.

    Returns
    -------
    str
        ``".parquet"`` or ``".csv"``.

    Raises
    ------
    DataError
        For any other extension.

    Examples
    --------
    >>> check_log_path("run.CSV")
    '.csv'
    """
    suffix = Path(path).suffix.lower()
    if suffix not in LOG_FORMATS:
        raise DataError(f"cannot write a log as '{Path(path).suffix or '(no extension)'}'",
                        source=str(path), hint="name the output .parquet or .csv")
    return suffix


@dataclass(frozen=True, eq=False)
class Log:
    """Columns of a log as 1-D float arrays, with their units and metadata.

    Parameters
    ----------
    columns : dict of str to (N,) float arrays
        By bare name (``"y"``, not ``"y [mm]"``).
    units : dict of str to str
        Unit of each column that records one.
    metadata : dict
        The tool's metadata (provenance, simulation options, ...).
    source : str, optional
        The file it was read from, for messages.

    Examples
    --------
    >>> import numpy as np
    >>> log = Log({"t": np.array([0.0, 5.0]), "y": np.zeros(2)}, units={"t": "ms"})
    >>> t, conversion = log.time_seconds("t")
    >>> t.tolist(), conversion["unit"]
    ([0.0, 0.005], 'ms')
    """

    columns: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)
    source: str | None = None

    def column(self, name: str) -> np.ndarray:
        """The column ``name`` (a bare name; ``"y [mm]"`` is also accepted)."""
        key, unit = split_unit(name)
        if key not in self.columns:
            raise DataError(f"column '{name}' not found", source=self.source, field=name,
                            hint=f"columns are: {', '.join(self.columns) or 'none'}")
        if unit is not None and self.units.get(key) not in (None, unit):
            raise DataError(f"column '{key}' records unit '{self.units[key]}', not '{unit}'",
                            source=self.source, field=key)
        return self.columns[key]

    def unit(self, name: str) -> str | None:
        """The unit the log records for ``name``, or ``None``."""
        return self.units.get(split_unit(name)[0])

    @property
    def n_rows(self) -> int:
        return next(iter(self.columns.values())).size if self.columns else 0

    def check_units(self, given: dict[str, tuple[str, str | None]]) -> None:
        """Check (:func:`~atbmw_tool.io.units.check_unit`) the units of the columns used and
        the units options give for them: ``given`` maps an option (``"--input-unit"``) to
        (its column, the unit it gives or None); each is named by the message.

        >>> Log({"y": np.zeros(2)}, units={"y": "mmm"}, source="flap.csv").check_units(
        ...     {"--output-unit": ("y", None)})
        Traceback (most recent call last):
        atbmw_tool.errors.DataError: flap.csv: y: unknown unit 'mmm' (did you mean 'mm'?)
        """
        for option, (column, unit) in given.items():
            recorded = self.unit(column)
            for value, name in ((recorded, split_unit(column)[0]), (unit, option)):
                if value is not None:
                    check_unit(value, source=self.source, field=name)

    def time_seconds(self, name: str = "t", unit: str | None = None) -> tuple[np.ndarray, dict | None]:
        """The time column in seconds, and the conversion made (``None`` when none was).

        Parameters
        ----------
        name : str
            The time column.
        unit : str, optional
            Its unit when the log records none (``--time-unit``); refused when the log
            records another.

        Returns
        -------
        t : (N,) float array
            Seconds.
        conversion : dict or None
            ``{"column", "unit", "divisor"}`` when the column was converted from another
            unit, ``{"column", "unit": "s", "divisor": 1.0}`` when it was already in seconds
            and None when no unit is known (then a step of 1.0 or more draws a warning).

        Examples
        --------
        >>> import numpy as np
        >>> Log({"t": np.arange(3.0)}, units={"t": "us"}).time_seconds()[0].tolist()
        [0.0, 1e-06, 2e-06]
        >>> Log({"t": np.arange(3.0)}, units={"t": "min"}).time_seconds()[0].tolist()
        [0.0, 60.0, 120.0]
        """
        t = self.column(name)
        key = split_unit(name)[0]
        recorded = self.unit(key)
        if recorded and unit and recorded != unit:
            raise DataError(f"the log records time unit '{recorded}' for '{key}', --time-unit "
                            f"says '{unit}'", source=self.source, field=key,
                            hint="drop --time-unit or convert the log")
        u = recorded or unit
        if u is None:
            steps = np.diff(t[: min(t.size, 10_001)])
            steps = steps[np.isfinite(steps)]
            if steps.size and float(np.median(steps)) >= SUSPICIOUS_TIME_STEP:
                warnings.warn(f"{self.source or 'log'}: time column '{key}' records no unit and "
                              f"steps by {float(np.median(steps)):g}; read as seconds (if it is "
                              f"in ms, give --time-unit ms or name the column '{key} [ms]')",
                              AtbmwWarning, stacklevel=2)
            return t, None
        u = check_unit(u, source=self.source, field=key if recorded else "--time-unit",
                       quantity="time", what="time unit")
        divisor = TIME_UNITS[u]
        if u in _TIME_FACTORS:
            seconds = t * _TIME_FACTORS[u]
        else:
            seconds = t / divisor if divisor != 1.0 else t
        return seconds, {"column": key, "unit": u, "divisor": divisor}

    def check_sampling(self, t: np.ndarray, name: str = "t", unit: str | None = None) -> None:
        """Warn when the record ``t`` (s) of column ``name`` read in ``unit`` is implausible for
        an actuator (:func:`~atbmw_tool.io.units.warn_implausible_sampling`)."""
        warn_implausible_sampling(t, source=self.source, name=split_unit(name)[0], unit=unit)


def _finite_columns(cols: dict[str, np.ndarray], source: str, names=None) -> None:
    for name in (names or cols):
        a = cols[name]
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise DataError(f"column '{name}' has NaN or Inf (first at row {bad[0]})", source=source,
                            field=name, hint="remove or interpolate the dropout first")


def read_log(path: str | Path, *, mat_variables: tuple[str, ...] | None = None,
             decimal: str = ".") -> Log:
    """Read a Parquet, CSV or ``.mat`` log.

    Numeric columns only; a column of non-numbers is an error naming it. For ``.mat``
    files, every 1-D (or N x 1) numeric variable becomes a column and scalars go to
    ``metadata['scalars']``. Column names ``name [unit]`` give the column ``name`` that
    unit, in every format.

    Parameters
    ----------
    path : str or Path
        ``.parquet``, ``.csv`` or ``.mat``.
    mat_variables : tuple of str, optional
        Variables a ``.mat`` file must hold (bare names).
    decimal : {".", ","}
        The decimal separator of a CSV file.

    Returns
    -------
    Log

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> p = os.path.join(d, "log.csv")
    >>> _ = open(p, "w").write("t [ms];u [V]\\n0;1,5\\n1;2,5\\n")
    >>> log = read_log(p, decimal=",")
    >>> log.units, log.column("u").tolist()
    ({'t': 'ms', 'u': 'V'}, [1.5, 2.5])
    """
    p = Path(path)
    src = str(path)
    if decimal not in (".", ","):
        raise DataError(f"decimal separator must be '.' or ',', got {decimal!r}", field="decimal")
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
        return _read_csv(p, src, decimal)
    if suffix == ".mat":
        return _read_mat(p, src, mat_variables)
    raise DataError(f"unknown log format '{p.suffix}'", source=src,
                    hint="use .parquet, .csv or .mat")


def _named_units(names, recorded: dict, source: str) -> tuple[dict[str, str], dict[str, str]]:
    """``(bare name of each raw name, units)``: names' ``[unit]`` merged with recorded units.

    A unit in the name and another in the metadata for the same column is refused, and so
    are two columns with the same bare name.
    """
    keys, units = {}, {}
    for raw in names:
        key, unit = split_unit(raw)
        if key in keys.values():
            raise DataError(f"two columns are named '{key}'", source=source, field=key,
                            hint="rename one of them")
        keys[raw] = key
        meta = recorded.get(raw, recorded.get(key))
        if unit and meta and str(meta) != unit:
            raise DataError(f"column '{raw}' names unit '{unit}' but the log's metadata records "
                            f"'{meta}'", source=source, field=key,
                            hint="make the name and the metadata agree")
        if unit or meta:
            units[key] = unit or str(meta)
    return keys, units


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
    recorded = meta.get("units") if isinstance(meta.get("units"), dict) else {}
    keys, units = _named_units(table.column_names, recorded, src)
    cols = {}
    for name in table.column_names:
        col = table.column(name)
        if not (pa.types.is_floating(col.type) or pa.types.is_integer(col.type)):
            raise DataError(f"column '{name}' is not numeric ({col.type})", source=src, field=name)
        cols[keys[name]] = _float_column(col)
    if not cols or table.num_rows == 0:
        raise DataError("log has no rows", source=src)
    return Log(columns=cols, units=units, metadata=meta, source=src)


def _float_column(col) -> np.ndarray:
    """A numeric Arrow column as a float64 array.

    float64 chunks without nulls (every log atbmw writes) are read from their buffer:
    ``to_numpy`` imports pandas (0.3-0.6 s) to look for extension types. Other types and
    nulls (NaN, refused later) take ``to_numpy``.
    """
    import pyarrow as pa

    parts = []
    for chunk in col.chunks:
        if chunk.type == pa.float64() and chunk.null_count == 0:
            parts.append(np.frombuffer(chunk.buffers()[1], dtype=np.float64, count=len(chunk),
                                       offset=chunk.offset * 8))
        else:
            # Arrow's C++ converter imports pandas on first use and drops any Python error of
            # that import, a KeyboardInterrupt included: a stop request landing there vanished
            # and the command went on. Imported here, in Python, the interrupt propagates.
            import pandas  # noqa: F401

            parts.append(np.asarray(chunk.to_numpy(zero_copy_only=False), dtype=float))
    if len(parts) == 1:
        return parts[0]
    return np.concatenate(parts) if parts else np.zeros(0)


def _csv_preamble(p: Path, src: str) -> tuple[dict, int, str]:
    """The metadata of the leading ``# atbmw KEY: JSON`` lines, their count, the header line."""
    meta, n = {}, 0
    with open(p, encoding="utf-8-sig", errors="replace", newline="") as fh:
        for line in fh:
            if not line.startswith("#"):
                return meta, n, line.rstrip("\r\n")
            n += 1
            if line.startswith(CSV_META_PREFIX):
                key, sep, text = line[len(CSV_META_PREFIX):].partition(":")
                try:
                    meta[key.strip()] = json.loads(text) if sep else None
                except ValueError:
                    raise DataError(f"metadata line {n} ('{key.strip()}') is not valid JSON",
                                    source=src, hint="fix or delete the line") from None
    return meta, n, ""


def _sniff_delimiter(header: str, decimal: str, src: str) -> str:
    """``;``, tab or ``,``: the candidate that occurs most in the header line."""
    counts = {d: header.count(d) for d in (";", "\t", ",")}
    best = max(counts, key=lambda d: counts[d])
    delim = best if counts[best] else ","
    if decimal == "," and delim == ",":
        raise DataError("a decimal comma needs ';' or tab between the columns, and this file "
                        "separates them with ','", source=src, hint="drop --decimal ,")
    return delim


def _read_csv(p: Path, src: str, decimal: str = ".") -> Log:
    import pandas as pd

    meta, n_comments, header = _csv_preamble(p, src)
    if not header.strip():
        raise DataError("CSV file has no header or data", source=src)
    delim = _sniff_delimiter(header, decimal, src)
    try:
        df = pd.read_csv(p, sep=delim, skiprows=n_comments, decimal=decimal, skipinitialspace=True)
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
    recorded = meta.pop("units", None) or {}
    keys, units = _named_units([str(c) for c in df.columns], recorded, src)
    cols = {}
    for name in df.columns:
        key = keys[str(name)]
        series = pd.to_numeric(df[name], errors="coerce")
        if series.isna().any() and not df[name].isna().any():
            row = int(np.flatnonzero(series.isna().to_numpy())[0])
            value = df[name].iloc[row]
            comma = decimal == "." and isinstance(value, str) and re.fullmatch(
                r"\s*[-+]?\d*,\d+(?:[eE][-+]?\d+)?\s*", value)
            raise DataError(f"column '{key}' has a non-number at row {row}: {value!r}"
                            + (" (a decimal comma?)" if comma else ""), source=src, field=key,
                            hint="pass --decimal , for decimal commas" if comma else None)
        cols[key] = series.to_numpy(dtype=float)
    return Log(columns=cols, units=units, metadata=meta, source=src)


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
    keys, units = _named_units(list(cols), {}, src)
    cols = {keys[k]: v for k, v in cols.items()}
    if names:
        missing = [n for n in names if split_unit(n)[0] not in cols]
        if missing:
            raise DataError(f"variable(s) {', '.join(missing)} not found in the .mat file", source=src,
                            field=missing[0], hint=f"vector variables are: {', '.join(cols) or 'none'}")
    if not cols:
        raise DataError("the .mat file holds no vector variables", source=src)
    lengths = {k: v.size for k, v in cols.items()}
    return Log(columns=cols, units=units, metadata={"scalars": scalars, "lengths": lengths}, source=src)


def write_log(path: str | Path, columns: dict[str, np.ndarray], *, units: dict[str, str] | None = None,
              metadata: dict | None = None) -> Path:
    """Write columns as a log, atomically, in the format of the extension.

    ``.parquet``: units and metadata in the schema metadata (key ``atbmw``). ``.csv``:
    ``name [unit]`` headers and the metadata in ``# atbmw KEY: JSON`` comment lines before
    the header, which :func:`read_log` reads back; values round-trip exactly. Any other
    extension is refused (:func:`check_log_path`). Output is deterministic: fixed column
    order, no timestamps.

    Parameters
    ----------
    path : str or Path
        ``.parquet`` or ``.csv``.
    columns : dict of str to (N,) arrays
        Equal lengths.
    units : dict of str to str, optional
    metadata : dict, optional
        JSON-serializable (numpy scalars and arrays are converted).

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile, os, numpy as np
    >>> p = os.path.join(tempfile.mkdtemp(), "run.csv")
    >>> _ = write_log(p, {"t": np.array([0.0, 0.001]), "y": np.array([1.0, 2.5])},
    ...               units={"t": "s", "y": "mm"}, metadata={"kind": "simulation"})
    >>> print(open(p).read().splitlines()[-3])
    t [s],y [mm]
    >>> read_log(p).metadata["kind"]
    'simulation'
    """
    suffix = check_log_path(path)
    names = list(columns)
    n = {np.asarray(columns[k]).size for k in names}
    if len(n) != 1:
        raise DataError(f"columns differ in length: {({k: np.asarray(columns[k]).size for k in names})}")
    if suffix == ".csv":
        return _write_csv(path, columns, dict(units or {}), dict(metadata or {}))
    import pyarrow as pa
    import pyarrow.parquet as pq

    # From the buffer, not pa.array(): that one imports pandas (0.6 s) to check array types.
    arrays = [pa.Array.from_buffers(pa.float64(), len(col), [None, pa.py_buffer(col)])
              for col in (np.ascontiguousarray(np.asarray(columns[k], dtype=float)).ravel()
                          for k in names)]
    meta = {"units": dict(units or {}), **(metadata or {})}
    text = json.dumps(meta, sort_keys=True, default=_json_default)
    schema = pa.schema([pa.field(k, pa.float64()) for k in names], metadata={META_KEY: text.encode()})
    table = pa.Table.from_arrays(arrays, schema=schema)
    # Floats barely compress as they are; byte-stream split halves them, and skipping the
    # dictionary attempt (useless for floats) makes writing 10x faster.
    return write_with(path, lambda tmp: pq.write_table(table, tmp, compression="zstd",
                                                       use_dictionary=False,
                                                       use_byte_stream_split=True))


def _write_csv(path, columns: dict, units: dict, metadata: dict) -> Path:
    import pandas as pd

    lines = ["# written by atbmw; columns are 'name [unit]'; each '# atbmw KEY: JSON' line is metadata"]
    for key in sorted(metadata):
        if key == "units":
            continue
        lines.append(f"{CSV_META_PREFIX}{key}: " + json.dumps(metadata[key], sort_keys=True,
                                                               default=_json_default))
    header = {k: f"{k} [{units[k]}]" if units.get(k) else k for k in columns}
    df = pd.DataFrame({header[k]: np.asarray(columns[k], dtype=float) for k in columns})
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write("\n".join(lines) + "\n")
            # repr-precision floats: the values read back bit for bit.
            df.to_csv(fh, index=False, lineterminator="\n", float_format=_repr_float)
    return Path(path)


class _ReprFloat(str):
    """A ``float_format`` for pandas that writes the shortest round-tripping repr."""

    def __mod__(self, value):
        return repr(float(value))


_repr_float = _ReprFloat("%r")


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        v = o.item()
        return v if not (isinstance(v, float) and not math.isfinite(v)) else str(v)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serializable: {type(o).__name__}")
