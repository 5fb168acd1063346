"""Path-in, path-out identification with friction: ``atbmw identify --friction ...``.

Reads the record as :func:`.identify.read_record` does (plus the known loop's reference
column), runs :func:`atbmw_tool.identification.friction_fit.identify_friction` and writes the
model spec with its ``friction`` block, the σ of every friction term in the
``identification`` block and, with ``--physical gtau=G``, a ``physical`` block.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError, IdentificationError
from ..io.atomic import check_output_dir, check_output_path
from ..io.convert import provenance, save
from ..io.logs import read_log
from ..io.yamlio import plain
from .identify import (DIVERGED, LogSelection, check_held_delay, check_memory,
                       identification_block, read_record)

__all__ = ["identify_friction_file", "FrictionOptions"]


@dataclass(frozen=True)
class FrictionOptions:
    """The options of ``atbmw identify --friction``, checked together at construction.

    Attributes
    ----------
    friction : str
        The friction terms, e.g. ``coulomb,viscous`` or ``stribeck:v_st=5``; parsed into
        ``terms`` and ``stribeck_velocity``.
    loop : str or None
        The known loop of a closed-loop record (``pd:kp=...,kv=...``); with ``reference``.
    reference : str or None
        The record's column that drove the known loop.
    physical : str or None
        ``gtau=G`` (force per input unit); parsed into ``gtau``.
    smoothing : float or None
        ``v_s`` of the smooth sign (output units per s); > 0.
    structure : {"companion", "free"}
    order : int
        States of the ``free`` structure.
    fix : dict or None
        Structure parameters held, e.g. ``{"a21": 0, "b1": 0}``.
    allow_poor_fit : bool
        Keep a fit that did not converge (written with ``success: false``) without failing.
    max_memory : int or None
        Bytes the identification may use (None: the default budget).
    delay : float or "auto"
        The input dead time (s), held, or estimated with ``"auto"``.
    """

    friction: str
    loop: str | None = None
    reference: str | None = None
    physical: str | None = None
    smoothing: float | None = None
    structure: str = "companion"
    order: int = 2
    fix: dict | None = None
    allow_poor_fit: bool = False
    max_memory: int | None = None
    delay: float | str = 0.0
    terms: tuple = field(init=False)
    stribeck_velocity: float | None = field(init=False)
    gtau: float | None = field(init=False)

    def __post_init__(self):
        from ..io.option_text import parse_friction_terms, parse_physical

        terms, v_st = parse_friction_terms(self.friction)
        object.__setattr__(self, "terms", terms)
        object.__setattr__(self, "stribeck_velocity", v_st)
        if (self.loop is None) != (self.reference is None):
            raise DataError("--loop and --reference go together: a closed-loop record is simulated "
                            "from its reference through the known loop", field="--loop",
                            hint="e.g. --loop pd:kp=160.18,kv=243.45,u_limits=-10:10 --reference qg")
        object.__setattr__(self, "gtau", None if self.physical is None else parse_physical(self.physical))
        if self.smoothing is not None and not self.smoothing > 0:
            raise DataError(f"the smoothing v_s must be > 0, got {self.smoothing:g}",
                            field="--friction-smoothing", hint="a speed in output units per second")

    def fit_options(self, input, output):
        """The :class:`~atbmw_tool.identification.friction_fit.FrictionFitOptions` of the fit
        (``input``, ``output``: the record's signals)."""
        from ..identification.friction_fit import FrictionFitOptions

        return FrictionFitOptions(terms=self.terms, stribeck_velocity=self.stribeck_velocity,
                                  structure=self.structure, order=self.order, fix=self.fix,
                                  smoothing=self.smoothing, gtau=self.gtau, input=input, output=output,
                                  delay=self.delay)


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


def _figures(res, record: tuple, val: tuple | None, loop, plot_dir: Path) -> None:
    """The fit's figures: the friction model simulated on each record (through the known loop
    from its reference), and the residual tests."""
    from ..identification.friction_fit import simulate_record
    from ..reports.ident_figures import identification_figures

    t, u, y, r = record
    drives = {"estimation": u if r is None else r,
              "validation": None if val is None else (val[1] if len(val) < 4 else val[3])}

    def simulate(label, tt, uu, yy):
        x0 = res.x0 if label == "estimation" else [yy[0]] + [0.0] * (res.model.n_states - 1)
        return simulate_record(res.model, tt, drives[label], loop=loop, x0=x0)[0]

    plot_dir.mkdir(exist_ok=True)
    identification_figures(res, t, u, y, plot_dir, None if val is None else val[:3],
                           simulate=simulate)


def identify_friction_file(log_path: Path, output: Path, sel: LogSelection, opts: FrictionOptions, *,
                           validation: Path | None = None, command: str | None = None,
                           plot_dir: Path | None = None):
    """Identify a model with friction from a log and write it as a model spec.

    Parameters
    ----------
    log_path : Path
        The record (its columns chosen by ``sel``).
    output : Path
        The model spec to write.
    sel : LogSelection
        Columns, range and detrending of the record.
    opts : FrictionOptions
        The command's friction and structure options.
    validation : Path, optional
        A second record to report the fit on.
    command : str, optional
        The command line, for the spec's provenance.
    plot_dir : Path, optional
        Directory for ``fit.png`` (the friction model simulated on each record) and
        ``residuals.png``.
    """
    from ..identification.friction_fit import identify_friction
    from ..io.option_text import parse_loop

    check_output_path(output)
    if plot_dir is not None:
        check_output_dir(plot_dir, "plot")
    t, u, y, sig_in, sig_out, info, r = _record(log_path, sel, opts)
    check_memory(t.size, str(log_path), opts.max_memory)
    structure, order, fix = opts.structure, opts.order, opts.fix
    from ..identification.diagnostics import uniform_dt

    loop = None if opts.loop is None else parse_loop(opts.loop, uniform_dt(t))
    val, val_info = None, None
    if validation is not None:
        tv, uv, yv, _, _, val_info, rv = _record(validation, sel, opts)
        val = (tv, uv, yv) + ((rv,) if rv is not None else ())
    try:
        res = identify_friction(t, u, y, options=opts.fit_options(sig_in, sig_out), loop=loop,
                                reference=r, validation=val)
    except (DataError, IdentificationError) as exc:
        raise exc.with_context(source=str(log_path)) from None
    check_held_delay(res, opts.delay, str(log_path))
    if plot_dir is not None:
        _figures(res, (t, u, y, r), val, loop, Path(plot_dir))
    options = {"structure": structure, "order": order, "fix": fix or {}, "focus": "simulation",
               "friction": list(opts.terms), "loop": opts.loop, "reference": opts.reference,
               "physical_gtau": opts.gtau, "delay": opts.delay}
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
    if not res.success and not opts.allow_poor_fit:
        what = "identification diverged" if res.status == DIVERGED else "the fit did not converge"
        raise IdentificationError(f"{what}: {res.message}", source=str(log_path),
                                  hint=f"the model was written to {output} with success: false; "
                                       "pass --allow-poor-fit to accept it")
    return res
