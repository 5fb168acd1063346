"""Path-in, path-out steps of identification: logs to model specs, synthetic datasets.

Kept apart from :mod:`atbmw_tool.workflows` because identification has its own options
(columns, units, range, detrending) and its own outputs (the ``identification`` block).
"""

from __future__ import annotations
from pathlib import Path
import numpy as np
from .. import stop
from ..errors import DataError
from ..io.atomic import check_output_dir
from ..io.convert import load, provenance, sha256_file
from ..io.logs import write_log


#: Seeds of the synthetic records: (excitation, snr, role) -> seed offset.
DATASET_SNRS = (40.0, 20.0)


DATASET_KINDS = ("prbs", "chirp")


DATASET_DURATION = 60.0


DATASET_DT = 1e-3


def generate_datasets(models_dir: Path, out_dir: Path, *, only: list[str] | None = None,
                      progress=None) -> list[Path]:
    """Synthetic PRBS and chirp logs for every model spec in ``models_dir``.

    For each model, excitation (PRBS, chirp), SNR (40, 20 dB) and role (estimation,
    validation) one Parquet log of 60 s at 1 kHz: columns t [s], u [input unit],
    y [output unit] (noisy) and y_clean. Seeds are derived from the file name, the
    excitation, the SNR and the role, so the logs are reproducible.

    Parameters
    ----------
    models_dir : Path
        Directory of model specs (``datasets/paper/models``).
    out_dir : Path
        Where the logs are written.
    only : list of str, optional
        Model file stems to generate (all by default).
    progress : callable, optional
        ``progress(done, total)`` after each log written.

    Returns
    -------
    list of Path
        The logs written.

    Examples
    --------
    >>> from pathlib import Path
    >>> import atbmw_tool as at
    >>> at.generate_datasets(Path("datasets/paper/models"), Path("synthetic"),
    ...                      only=["B_catI"])  # doctest: +SKIP
    """
    import zlib

    from ..identification.excitation import chirp, prbs, synthetic_record

    models = sorted(Path(models_dir).glob("*.yaml"))
    if only:
        missing = sorted(set(only) - {m.stem for m in models})
        if missing:
            raise DataError(f"no model spec named {missing[0]!r}", source=str(models_dir))
        models = [m for m in models if m.stem in set(only)]
    if not models:
        raise DataError("no model specs (*.yaml) found", source=str(models_dir))
    out_dir = check_output_dir(out_dir, "dataset")
    # Every spec is read before anything is written: a bad one leaves no half-made set.
    loaded = [(path, load(path, expect=("state_space",))) for path in models]
    out_dir.mkdir(exist_ok=True)
    n = int(round(DATASET_DURATION / DATASET_DT)) + 1
    t = np.arange(n) * DATASET_DT
    written = []
    total = len(models) * len(DATASET_KINDS) * len(DATASET_SNRS) * 2
    for path, model in loaded:
        unstable = max(0.0, float(np.max(np.linalg.eigvals(model.A).real)))
        for kind in DATASET_KINDS:
            for snr in DATASET_SNRS:
                for role in ("estimation", "validation"):
                    seed = zlib.crc32(f"{path.stem}/{kind}/{snr:g}/{role}".encode())
                    if kind == "prbs":
                        u = prbs(n, DATASET_DT, amplitude=1.0, seed=seed, max_integral_s=0.5,
                                 drift_rate=unstable)
                    elif role == "estimation":
                        u = chirp(n, DATASET_DT, amplitude=1.0)
                    else:  # a different sweep, so validation is not the estimation input again
                        u = chirp(n, DATASET_DT, amplitude=1.0, f0_hz=0.2, f1_hz=10.0,
                                  method="linear")
                    stop.check("datasets")
                    y, y_clean = synthetic_record(model, t, u, snr_db=snr, seed=seed + 1)
                    name = f"{path.stem}_{kind}_{snr:g}dB_{role}.parquet"
                    meta = {"kind": "synthetic", "model": {"path": str(path), "sha256": sha256_file(path)},
                            "excitation": kind, "snr_db": snr, "role": role, "seed": seed,
                            "provenance": provenance([path])}
                    written.append(write_log(out_dir / name, {"t": t, "u": u, "y": y, "y_clean": y_clean},
                                             units={"t": "s", "u": model.input.unit,
                                                    "y": model.output.unit, "y_clean": model.output.unit},
                                             metadata=meta))
                    if progress is not None:
                        progress(len(written), total)
    return written



#: File names of the lead-screw logs, by excitation.
LEAD_SCREW_LOGS = {"prbs": "lead_screw_prbs.parquet", "chirp": "lead_screw_chirp.parquet"}


def generate_lead_screw_datasets(out_dir: Path, *, seed: int = 0, duration: float = 40.0,
                                 truth=None, progress=None) -> list[Path]:
    """PRBS and chirp logs of a lead-screw actuator with a known truth, for trying the tool.

    Writes ``lead_screw_prbs.parquet`` and ``lead_screw_chirp.parquet`` (columns t [s], u [V],
    y [mm], y_clean [mm]; 1 kHz) with the truth's parameters, their units and the seed in the
    metadata. The model and the excitations are those of
    ``atbmw_tool.identification.synthetic_actuator``. Both logs are computed before either
    is written.

    Parameters
    ----------
    out_dir : Path
        Directory of the logs (made if missing; its parent must exist).
    seed : int
        Non-negative seed of the excitation and the noise.
    duration : float
        Length of each log, s.
    truth : LeadScrew, optional
        The actuator (default ``atbmw_tool.identification.synthetic_actuator.LeadScrew()``).
    progress : callable, optional
        ``progress(done, total)`` after each log.

    Returns
    -------
    list of Path
        The logs written (PRBS, then chirp).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import atbmw_tool as at
    >>> paths = at.generate_lead_screw_datasets(Path(tempfile.mkdtemp()) / "logs", seed=1,
    ...                                         duration=1.0)
    >>> [p.name for p in paths]
    ['lead_screw_prbs.parquet', 'lead_screw_chirp.parquet']
    """
    import dataclasses

    from ..identification import synthetic_actuator as sa

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise DataError(f"must be a non-negative integer, got {seed!r}", field="--seed")
    if not (np.isfinite(duration) and duration > 0):
        raise DataError(f"must be a positive number of seconds, got {duration!r}", field="--duration")
    truth = sa.LeadScrew() if truth is None else truth
    out_dir = check_output_dir(out_dir, "dataset")
    records = {}
    for kind in LEAD_SCREW_LOGS:
        stop.check("datasets")
        records[kind] = sa.lead_screw_record(truth, kind, duration=duration, dt=DATASET_DT, seed=int(seed))
    out_dir.mkdir(exist_ok=True)
    written = []
    for kind, rec in records.items():
        meta = {"kind": "synthetic", "actuator": "lead_screw", "excitation": kind, "seed": int(seed),
                "excitation_parameters": sa.EXCITATION_PARAMETERS[kind],
                "truth": dataclasses.asdict(truth), "truth_units": dict(sa.TRUTH_UNITS),
                "dt": DATASET_DT, "duration": float(duration)}
        columns = {"t": rec.t, "u": rec.u, "y": rec.y, "y_clean": rec.y_clean}
        written.append(write_log(out_dir / LEAD_SCREW_LOGS[kind], columns, metadata=meta,
                                 units={"t": "s", "u": "V", "y": "mm", "y_clean": "mm"}))
        if progress is not None:
            progress(len(written), len(records))
    return written
