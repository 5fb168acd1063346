"""Path-in, path-out identification with friction: ``atbmw identify --friction ...``.

Reads the record as :func:`.identify.read_record` does (plus the known loop's reference
column), runs :func:`atbmw_tool.identification.friction_fit.identify_friction` and writes the
model spec with its ``friction`` block, the σ of every friction term in the
``identification`` block and, with ``--physical gtau=G``, a ``physical`` block.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DataError, IdentificationError
from ..io.atomic import check_output_path
from ..io.convert import provenance, save
from ..io.logs import read_log
from ..io.yamlio import plain
from .identify import DIVERGED, LogSelection, check_memory, identification_block, read_record

__all__ = ["identify_friction_file", "FrictionOptions"]


class FrictionOptions:
    """The friction options of ``atbmw identify``, checked together before anything runs."""

    def __init__(self, friction: str, *, loop: str | None = None, reference: str | None = None,
                 physical: str | None = None, smoothing: float | None = None):
        from ..identification.known_loop import parse_friction_terms, parse_physical

        self.terms, self.stribeck_velocity = parse_friction_terms(friction)
        if (loop is None) != (reference is None):
            raise DataError("--loop and --reference go together: a closed-loop record is simulated "
                            "from its reference through the known loop", field="--loop",
                            hint="e.g. --loop pd:kp=160.18,kv=243.45,u_limits=-10:10 --reference qg")
        self.loop_text, self.reference = loop, reference
        self.gtau = None if physical is None else parse_physical(physical)
        if smoothing is not None and not smoothing > 0:
            raise DataError(f"the smoothing v_s must be > 0, got {smoothing:g}",
                            field="--friction-smoothing", hint="a speed in output units per second")
        self.smoothing = smoothing


def _reference(path, sel: LogSelection, name: str, n: int) -> np.ndarray:
    mat = (name,) if str(path).lower().endswith(".mat") else None
    r = read_log(path, mat_variables=mat, decimal=sel.decimal).column(name)
    if r.size != n:
        raise DataError(f"reference '{name}' has {r.size} samples, the signals {n}",
                        source=str(path), field="--reference")
    if not np.all(np.isfinite(r)):
        raise DataError(f"reference '{name}' has NaN or Inf", source=str(path), field="--reference")
    return r


def _record(path, sel, opts):
    t, u, y, sig_in, sig_out, info = read_record(path, sel)
    if opts.reference is None:
        return t, u, y, sig_in, sig_out, info, None
    if sel.t_range is not None or sel.detrend != "none":
        raise DataError("--loop takes the whole record as logged (no --range or --detrend): the "
                        "loop's memory starts at its first sample", source=str(path), field="--loop")
    r = _reference(path, sel, opts.reference, t.size)
    return t, u, y, sig_in, sig_out, dict(info, reference=opts.reference), r


def _block(res, info, val_info, options, opts) -> dict:
    block = identification_block(res, info, val_info, options)
    block["method"] = ("output error with friction at the input (smooth Coulomb sign), "
                       "least-squares on the compiled simulation")
    if "viscous" in opts.terms and "a22" in block["parameters"] and "a22" not in options["fix"]:
        block["parameters"]["a22"].update(fixed=True, note="held at 0: the viscous term is the damping")
    block["jacobian"] = res.jacobian
    block["rk4_substeps"] = int(res.substeps)
    block["friction"] = {k: {"value": res.term_value(k), "std": plain(res.std.get(k))}
                         for k in opts.terms}
    block["friction"]["smoothing"] = {"value": plain(res.friction.smoothing),
                                      "note": "v_s of tanh(v/v_s), held (1 % of the typical speed)"}
    if res.loop is not None:
        block["known_loop"] = plain(res.loop)
        block["input_check"] = plain(res.input_check)
    return block


def identify_friction_file(log_path: Path, output: Path, sel: LogSelection, opts: FrictionOptions, *,
                           structure: str = "companion", order: int = 2, fix: dict | None = None,
                           validation: Path | None = None, allow_poor_fit: bool = False,
                           command: str | None = None, max_memory: int | None = None):
    """Identify a model with friction from a log and write it as a model spec."""
    from ..identification.friction_fit import identify_friction
    from ..identification.known_loop import parse_loop

    check_output_path(output)
    t, u, y, sig_in, sig_out, info, r = _record(log_path, sel, opts)
    check_memory(t.size, str(log_path), max_memory)
    from ..identification.diagnostics import uniform_dt

    loop = None if opts.loop_text is None else parse_loop(opts.loop_text, uniform_dt(t))
    val, val_info = None, None
    if validation is not None:
        tv, uv, yv, _, _, val_info, rv = _record(validation, sel, opts)
        val = (tv, uv, yv) + ((rv,) if rv is not None else ())
    try:
        res = identify_friction(t, u, y, terms=opts.terms, stribeck_velocity=opts.stribeck_velocity,
                                structure=structure, order=order, fix=fix, loop=loop, reference=r,
                                smoothing=opts.smoothing, gtau=opts.gtau, validation=val,
                                input=sig_in, output=sig_out)
    except (DataError, IdentificationError) as exc:
        raise exc.with_context(source=str(log_path)) from None
    options = {"structure": structure, "order": order, "fix": fix or {}, "focus": "simulation",
               "friction": list(opts.terms), "loop": opts.loop_text, "reference": opts.reference,
               "physical_gtau": opts.gtau}
    physical = None
    if res.physical is not None:
        physical = {k: res.physical[k] for k in ("gtau", "M", "Fv", "Fc", "offset")}
        physical["std"] = res.physical["std"]
        physical["units"] = {"M": f"force/({sig_out.unit}/s^2)", "Fv": f"force/({sig_out.unit}/s)",
                             "Fc": "force", "offset": "force"}
    save(res.model.replace(name=Path(output).stem), output,
         identification=_block(res, info, val_info, options, opts), physical=physical,
         description=f"Identified with friction from {log_path} ({structure}, output error)",
         prov=provenance([log_path] + ([validation] if validation else []), command))
    if not res.success and not allow_poor_fit:
        what = "identification diverged" if res.status == DIVERGED else "the fit did not converge"
        raise IdentificationError(f"{what}: {res.message}", source=str(log_path),
                                  hint=f"the model was written to {output} with success: false; "
                                       "pass --allow-poor-fit to accept it")
    return res
