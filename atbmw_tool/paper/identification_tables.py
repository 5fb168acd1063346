"""The paper's identification stage: Table I identified back from the synthetic logs.

For each Table I model, the 40 dB PRBS estimation log (and its validation log) is
identified with the companion structure; the result is written to
``OUT/identified/<model>.yaml`` and compared parameter by parameter with the printed
values. The identified Category I / II models are then used to redesign Tables II / V.
"""

from __future__ import annotations
from pathlib import Path
import numpy as np
from .. import design_uie_lqg, load, load_model, load_spec


#: Every identified parameter within this many reported standard deviations of the truth.
SIGMA_GATE = 3.0


#: Relative frequency-response error over 0.1..100 rad/s at most this.
FRF_GATE = 0.01


ESTIMATION = "prbs_40dB_estimation"


VALIDATION = "prbs_40dB_validation"


def ensure_identified(model_path: Path, syn: Path, out_dir: Path) -> Path:
    """Identify ``model_path``'s synthetic log into ``out_dir`` unless already there."""
    from .. import LogSelection, generate_datasets, identify_file

    name = model_path.stem
    target = out_dir / f"{name}.yaml"
    if target.exists():
        return target
    est = syn / f"{name}_{ESTIMATION}.parquet"
    if not est.exists():
        generate_datasets(model_path.parent, syn, only=[name])
    out_dir.mkdir(parents=True, exist_ok=True)
    identify_file(est, target, LogSelection(), validation=syn / f"{name}_{VALIDATION}.parquet",
                  command="atbmw paper --stage identify")
    return target


def frf_error(truth, model, w=np.logspace(-1, 2, 200)) -> float:
    """Max relative error of the complex frequency response over ``w``."""
    a = truth.frequency_response(w)[:, 0, 0]
    b = model.frequency_response(w)[:, 0, 0]
    return float(np.max(np.abs(b - a) / np.abs(a)))


def identified_tables(ctx) -> list:
    from .gates import GAIN_ABS_TOL, KD_REL_TOL, Gate, Table

    syn = ctx.synthetic_dir
    ident_dir = ctx.out / "identified"
    t1 = Table(name="table_I_identified",
               title="Table I identified back from the synthetic logs (PRBS, 40 dB SNR, 60 s at 1 kHz)",
               header=["model", "parameter", "printed", "identified", "std", "deviation [std]",
                       "fit sim. [%]", "fit val. [%]", "FRF error [%]"])
    identified = {}
    for path in sorted((ctx.data_dir / "models").glob("*.yaml")):
        truth = load_model(path)
        ident_path = ensure_identified(path, syn, ident_dir)
        model = load_model(ident_path)
        identified[path.stem] = ident_path
        _, spec = load_spec(ident_path)
        block = spec.identification or {}
        params = block.get("parameters", {})
        fit = block.get("fit_percent", {})
        frf = frf_error(truth, model)
        true_values = {"a21": truth.A[1, 0], "a22": truth.A[1, 1], "b1": truth.B[0, 0],
                       "b2": truth.B[1, 0]}
        for name, true in true_values.items():
            p = params.get(name, {})
            value, std = p.get("value", float("nan")), p.get("std") or float("nan")
            dev = (value - true) / std if std and std > 0 else float("inf")
            t1.rows.append([path.stem, name, true, value, std, dev,
                            fit.get("estimation", {}).get("simulation", float("nan")),
                            (fit.get("validation") or {}).get("simulation", float("nan")), frf * 100])
            t1.gates.append(Gate("table_I_identified", f"{path.stem} {name} [std]", abs(dev), SIGMA_GATE,
                                 mode="at_most", group="parameter within 3 std"))
        t1.gates.append(Gate("table_I_identified", f"{path.stem} FRF error", frf, FRF_GATE,
                             mode="at_most", group="FRF error <= 1 % (0.1-100 rad/s)"))
    t1.notes.append("Companion structure, prediction focus, x0 estimated; std from the sandwich "
                    "covariance with the residual autocovariance (Gauss-Newton's when the "
                    "residuals are white).")
    tables = [t1]
    # Tables II and V redesigned on the identified models (informational: the identified
    # models differ from the printed ones within their uncertainty).
    for table, cat in (("II", "I"), ("V", "II")):
        tmp = Table(name=f"table_{table}_identified",
                    title=f"Table {table} from the identified Category {cat} models",
                    header=["actuator", "gain", "printed", "from identified model", "deviation"])
        for act in ctx.actuators:
            model = load_model(identified[f"{act}_cat{cat}"])
            cfg = load(ctx.data_dir / "configs" / f"table_{table}_{act}.yaml", expect=("design_config",))
            g = design_uie_lqg(model, cfg).gains.as_dict()
            p = ctx.published[f"table_{table}"][act]
            for key in ("K_x", "K_w", "K_r", "L", "K_d"):
                vals = g[key] if isinstance(g[key], list) else [g[key]]
                refs = p[key] if isinstance(p[key], list) else [p[key]]
                for i, (v, ref) in enumerate(zip(vals, refs)):
                    name = f"{key}[{i + 1}]" if len(vals) > 1 else key
                    dev = f"{(v - ref) / abs(ref) * 100:+.2f} %" if key == "K_d" else f"{v - ref:+.4f}"
                    tmp.rows.append([act, name, ref, v, dev])
        tmp.notes.append(f"Not gated: the printed-model tables are gated at {GAIN_ABS_TOL} and "
                         f"{KD_REL_TOL * 100:.1f} %; these show how far identification moves the gains.")
        tables.append(tmp)
    return tables

