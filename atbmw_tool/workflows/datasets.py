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

