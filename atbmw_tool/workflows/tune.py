"""Path-in, path-out steps behind the CLI commands.

Each step validates its inputs, attributes errors to the file they come from, and
writes its outputs atomically.
"""

from __future__ import annotations
from pathlib import Path
from ..errors import AtbmwError
from ..io.atomic import check_output_path
from ..io.convert import load, provenance, save
from ..io.yamlio import plain
from ..options import TunePidOptions
from .simulate import check_controller_units


def tune_pid_file(model_path: Path, output: Path, options: TunePidOptions | None = None, *,
                  command: str | None = None):
    """Tune a PIDF on a model spec and write the PID spec with the margins achieved.

    Parameters
    ----------
    model_path, output : Path
        The model spec (``state_space``) and the PID spec to write.
    options : TunePidOptions, optional
        The target, crossover, form, setpoint weights, the sample time the PID is meant to
        run at (in (0, 10] s, recorded in the spec) and the actuator's saturation (recorded,
        not used by the tuning); the defaults otherwise.
    command : str, optional
        Recorded in the provenance.

    Returns
    -------
    PidTuneResult
    """
    from dataclasses import replace

    from ..tuning.pid_tuning import tune_pid
    from .design import _check_dt

    o = options if options is not None else TunePidOptions()
    phase_margin, wc, dt = o.phase_margin, o.wc, o.dt
    check_output_path(output)
    _check_dt(dt)
    model = load(model_path, expect=("state_space",))
    try:
        res = tune_pid(model, phase_margin=phase_margin, wc=wc, form=o.form, b=o.b, c=o.c)
    except AtbmwError as exc:
        raise exc.with_context(source=str(model_path)) from None
    m = res.margins
    tuning = {"target_phase_margin": phase_margin, "requested_wc": wc,
              "phase_margin": res.phase_margin, "wc": res.wc, "wc_limit": res.wc_limit,
              "gain_margin_db": plain(m.gain_margin_db), "Ms": plain(m.Ms), "Mt": plain(m.Mt),
              "delay_margin": plain(m.delay_margin), "stable": m.stable,
              "success": res.success, "message": res.message}
    if not res.success:
        from ..errors import CheckFailed

        raise CheckFailed(f"tuning did not meet its requirements: {res.message}", source=str(model_path),
                          hint="relax --phase-margin, choose another --wc or --form; nothing was written")
    save(replace(res.controller, dt=float(dt), u_limits=o.u_limits), output, nominal_model=model,
         tuning=tuning,
         description=f"PIDF tuned by atbmw to a {phase_margin:g} deg phase margin",
         prov=provenance([model_path], command))
    return res


def friction_note(plant_path: Path) -> str | None:
    """``"linear part (friction not in the margins: ...)"`` for a model spec with friction."""
    from ..io.convert import load_spec

    spec = load_spec(plant_path, expect=("state_space",))[1]
    if spec.friction is None:
        return None
    fields = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}"
                       for k, v in spec.friction.model_dump(exclude_none=True).items())
    return f"its linear part (the margins do not see its friction: {fields})"


def margins_file(controller_path: Path, plant_path: Path, plot: Path | None = None):
    """Loop margins of a controller spec on a plant spec (and a Bode plot of the loop).

    Returns the pair ``(sampled, continuous)`` of
    :class:`~atbmw_tool.analysis.margins.MarginsResult`: the sampled loop at the spec's ``dt``
    (the ZOH plant under the discrete controller that runs) first, then the continuous one;
    ``continuous`` is ``None`` for a plant with an input delay (exact only on the sampled
    loop). The plot is the sampled loop's, up to the Nyquist frequency, with the Nyquist
    count of the continuous loop beside it for an open-loop-unstable plant.
    """
    from ..analysis.margins import loop_margins
    from ..analysis.sampled import sampled_margins

    ctrl = load(controller_path, expect=("uie_lqg", "lqg", "pid"))
    plant = load(plant_path, expect=("state_space",))
    if plot is not None:
        check_output_path(plot)
    check_controller_units(controller_path, plant_path, plant)
    try:
        cont = None if plant.delay else loop_margins(ctrl, plant=plant)
        sampled = sampled_margins(ctrl, plant, dt=float(ctrl.dt))
    except AtbmwError as exc:
        raise exc.with_context(source=str(plant_path)) from None
    if plot is not None:
        import numpy as np

        from ..analysis.nyquist import nyquist
        from ..reports.figures import plant_label
        from ..reports.loop_figures import bode_margins

        ny = (nyquist(ctrl, plant) if cont is not None and np.any(np.linalg.eigvals(plant.A).real > 0)
              else None)
        bode_margins(sampled, plot, nyquist=ny,
                     title=f"{Path(controller_path).stem} on {plant_label(str(plant_path))}, "
                           f"sampled at {float(ctrl.dt):g} s")
    return sampled, cont

