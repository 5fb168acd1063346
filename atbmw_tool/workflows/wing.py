"""``atbmw wing simulate``: every strut's controller on the coupled wing, one log.

Path in, path out: a ``kind: wing`` spec, one controller spec per active strut, one reference
per strut (any form ``atbmw simulate -r`` takes; a strut without one holds its drawn length,
r = 0), and the log to write. The run is :func:`atbmw_tool.simulation.mimo.simulate_mimo` on
:meth:`Wing.plant <atbmw_tool.wing.section.Wing.plant>` at the coupling factor asked for.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import AtbmwError, DataError, SimulationError, SpecError
from ..io.atomic import check_output_path
from ..options import WingSimulateOptions
from .export_spec import CONTROLLER_KINDS

__all__ = ["parse_wing_options", "parse_sets", "load_wing_controllers", "checked_controllers", "run_wing", "wing_references", "wing_simulate_file", "wing_log_columns"]


def parse_wing_options(controllers, references, u_limits) -> tuple[dict, dict, dict]:
    """The command line's ``NAME=VALUE`` lists: ``({strut: controller Path}, {strut: REF},
    {strut: (lo, hi)})``, each name once (refused in one line otherwise)."""
    from ..io.option_text import parse_named, parse_named_limits

    ctrls = {k: Path(v) for k, v in parse_named(controllers, "--controller", "NAME=CTRL.yaml",
                                                  "B=B_uie.yaml").items()}
    refs = parse_named(references, "--reference", "NAME=REF", "B=high-lift")
    return ctrls, refs, parse_named_limits(u_limits)


def parse_sets(items) -> dict[str, str]:
    """``--set LABEL=DIR`` (repeatable) -> ``{LABEL: DIR}``, each label once."""
    from ..io.option_text import parse_named

    return parse_named(items, "--set", "LABEL=DIR or LABEL=PATTERN", "UIE-LQG=designs/{name}.yaml")


def load_wing_controllers(wing, wing_path, controllers: dict, *, required=None) -> dict:
    """``{strut: controller}`` in strut order from ``{strut: spec path}``, one for every strut of
    ``required`` (all by default), checked (:func:`checked_controllers`)."""
    from ..io.convert import load

    _check_names(wing, wing_path, controllers, required)
    loaded = {name: load(Path(controllers[name]), expect=CONTROLLER_KINDS)
              for name in wing.struts if name in controllers}
    return checked_controllers(wing, loaded, {n: Path(p) for n, p in controllers.items()},
                               required=required)


def _check_struts(names, struts, field: str, source=None) -> None:
    """Refuse a name of ``names`` that is not one of the active ``struts``."""
    for name in names:
        if name not in struts:
            raise DataError(f"no active strut {name!r} in the wing", source=source, field=field,
                            hint=f"the active struts are {', '.join(struts)}")


def _check_names(wing, wing_path, controllers: dict, required=None) -> None:
    struts = wing.struts
    _check_struts(controllers, struts, "--controller", str(wing_path) if wing_path else None)
    need = struts if required is None else tuple(required)
    missing = [n for n in need if n not in controllers]
    if missing:
        which = "every active strut" if required is None else "every other strut"
        raise DataError(f"no controller for strut {missing[0]!r}", field="--controller",
                        hint=f"give --controller {missing[0]}=CTRL.yaml for {which} "
                             f"({', '.join(need)})")


def checked_controllers(wing, controllers: dict, sources: dict | None = None, *,
                        required=None) -> dict:
    """``{strut: controller}`` in strut order, checked.

    A controller for a member that is not an active strut, a strut of ``required`` (all by
    default) without one, a controller whose nominal model is not in mm, and controllers at
    different sample times are refused (one line naming the file, from ``sources``, and the
    field).
    """
    _check_names(wing, None, controllers, required)
    sources = sources or {}
    out, first = {}, None
    for name in (n for n in wing.struts if n in controllers):
        ctrl, src = controllers[name], sources.get(name)
        where = str(src) if src else f"the controller of {name}"
        nom = getattr(ctrl, "nominal_model", None)
        unit = getattr(getattr(nom, "output", None), "unit", None) if nom is not None else None
        if unit not in (None, "", "mm"):
            raise SpecError(f"the controller's nominal model outputs {unit}, the wing's strokes mm",
                            source=where, field="nominal_model.output.unit",
                            hint="design the controller on the actuator's model in mm")
        dt = float(ctrl.dt)
        if first is None:
            first = (name, dt)
        elif abs(dt - first[1]) > 1e-12 * first[1]:
            raise SpecError(f"runs at dt = {dt:g} s, the controller of {first[0]} at {first[1]:g} s",
                            source=where, field="dt",
                            hint="design every strut's controller at the same sample time")
        out[name] = ctrl
    return out


def wing_references(struts, references: dict, *, duration, dt: float):
    """``(t, R, sources)``: one reference per strut on the run's grid (``R`` is (N, n)).

    ``references`` maps a strut to a ``simulate -r`` form; a strut without one holds r = 0.
    Without ``duration`` the references must last equally long.
    """
    import numpy as np

    from .simulate import _reference

    _check_struts(references, struts, "--reference")
    if not references:
        raise DataError("no reference", field="--reference",
                        hint="give -r NAME=REF for the struts that move (step:5, high-lift, a log)")
    runs, sources = {}, {}
    for name, text in references.items():
        try:
            t, r, src = _reference(text, actuator=name, duration=duration, dt=dt, unit="mm")
        except AtbmwError as exc:
            raise exc.with_context(field=f"--reference {name}") from None
        runs[name], sources[name] = (t, r), src
    sizes = {name: t.size for name, (t, _) in runs.items()}
    if len(set(sizes.values())) > 1:
        longest = max(sizes, key=sizes.get)
        short = min(sizes, key=sizes.get)
        raise DataError(f"the references last differently ({short}: {runs[short][0][-1]:.6g} s, "
                        f"{longest}: {runs[longest][0][-1]:.6g} s)", field="--reference",
                        hint="give --duration")
    t = next(iter(runs.values()))[0]
    R = np.zeros((t.size, len(struts)))
    for j, name in enumerate(struts):
        if name in runs:
            R[:, j] = runs[name][1]
    return t, R, sources


def _limits(wing, overrides: dict) -> list:
    _check_struts(overrides, wing.struts, "--u-limits")
    return [overrides.get(n, wing.u_limits.get(n)) for n in wing.struts]


def wing_log_columns(res, units_in: dict) -> tuple[dict, dict]:
    """``(columns, units)`` of a wing run's log: ``t``; per strut ``NAME.r``, ``NAME.y``,
    ``NAME.u``, ``NAME.u_c``, ``NAME.d_e_hat``; the profile's ``profile.NODE.dx|dy`` (mm).

    ``units_in`` maps a strut to its input unit."""
    cols, units = {"t": res.t}, {"t": "s"}
    for j, name in enumerate(res.channels):
        for key, arr in (("r", res.r), ("y", res.y), ("u", res.u), ("u_c", res.u_c),
                         ("d_e_hat", res.d_e_hat)):
            cols[f"{name}.{key}"] = arr[:, j]
            units[f"{name}.{key}"] = "mm" if key in ("r", "y") else units_in.get(name, "V")
    for k, name in enumerate(res.output_names):
        cols[name] = res.outputs[:, k]
        units[name] = "mm"
    return cols, units


def _warn_wind_up(res, wing) -> list:
    import warnings

    from ..errors import AtbmwWarning
    from ..simulation.saturation import saturation_summary

    summaries = []
    for j, name in enumerate(res.channels):
        lim = res.info["u_limits"][j]
        s = saturation_summary(res.t, res.y[:, j] - res.r[:, j], res.u[:, j],
                               None if lim is None else tuple(lim))
        line = s.warning("mm")
        if line:
            warnings.warn(f"strut {name}: {line}", AtbmwWarning, stacklevel=3)
        summaries.append(s)
    return summaries


def wing_simulate_file(wing_path: Path, controllers: dict, references: dict, output: Path,
                       options: WingSimulateOptions = WingSimulateOptions(), *,
                       command: str | None = None):
    """Simulate every strut's controller on the coupled wing and write the log.

    Parameters
    ----------
    wing_path : Path
        The ``kind: wing`` spec.
    controllers : dict of str -> Path
        One controller spec (uie_lqg, lqg or pid) per active strut.
    references : dict of str -> str
        Per strut, a ``simulate -r`` form (``step:5``, ``high-lift``, a log ``FILE:COLUMN``,
        an expression); a strut left out holds r = 0.
    output : Path
        The log (.parquet or .csv).
    options : WingSimulateOptions
    command : str, optional
        The command line, for the provenance.

    Returns
    -------
    (MimoResult, list of SaturationSummary)
        The run, and each strut's saturation summary.
    """
    from ..io.convert import load
    from ..io.logs import check_log_path

    check_output_path(output)
    check_log_path(output)
    wing = load(wing_path, expect=("wing",))
    ctrls = list(load_wing_controllers(wing, wing_path, controllers).values())
    dt = float(ctrls[0].dt)
    t, R, ref_sources = wing_references(wing.struts, references, duration=options.duration, dt=dt)
    res = run_wing(wing, ctrls, t, R, options, source=wing_path)
    summaries = _warn_wind_up(res, wing)
    _write_log(output, res, wing, (wing_path, controllers, ref_sources),
               {"references": references, "coupling": options.coupling, "command": command},
               ctrls)
    return res, summaries


def run_wing(wing, ctrls: list, t, R, options: WingSimulateOptions, *, source=None):
    """The run of ``ctrls`` (strut order) on ``wing`` tracking ``R`` (N, n struts) on ``t``.

    An unstable linear sampled loop is refused unless ``options.allow_unstable`` (then
    warned about in one line).
    """
    from ..simulation.mimo import simulate_mimo

    res = simulate_mimo(ctrls, wing.plant(options.coupling), t, R,
                        u_limits=_limits(wing, options.u_limits), dt=float(ctrls[0].dt),
                        noise_std=options.noise_std, seed=options.seed)
    rho = res.info["spectral_radius"]
    if rho >= 1.0:
        msg = (f"the coupled loop at coupling {options.coupling:g} is unstable: its sampled "
               f"spectral radius is {rho:.6g} >= 1")
        if not options.allow_unstable:
            raise SimulationError(f"{msg}; nothing was written",
                                  source=str(source) if source else None,
                                  hint="lower --coupling, or pass --allow-unstable")
        import warnings

        from ..errors import AtbmwWarning

        warnings.warn(msg, AtbmwWarning, stacklevel=3)
    return res


def _write_log(output, res, wing, sources, described, ctrls):
    from ..io.convert import provenance, sha256_file
    from ..io.logs import write_log

    wing_path, controllers, ref_sources = sources
    units_in = {n: (m.input.unit if m.input is not None else "V") for n, m in wing.actuators.items()}
    cols, units = wing_log_columns(res, units_in)
    inputs = [Path(wing_path)] + [Path(controllers[n]) for n in wing.struts] + [
        Path(s) for s in ref_sources.values() if s]
    meta = {"kind": "wing_simulation",
            "wing": {"path": str(wing_path), "sha256": sha256_file(wing_path)},
            "struts": list(wing.struts),
            "controllers": {n: {"path": str(controllers[n]), "sha256": sha256_file(controllers[n]),
                                "kind": getattr(c, "kind", "pid")}
                            for n, c in zip(wing.struts, ctrls)},
            "references": dict(described["references"]), "coupling": described["coupling"],
            "options": res.info, "provenance": provenance(inputs, described["command"])}
    return write_log(output, cols, units=units, metadata=meta)
