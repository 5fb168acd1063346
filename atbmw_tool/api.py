"""The public API, mirroring the CLI: a notebook can do whatever a command does.

=====================  ===========================================
command                function
=====================  ===========================================
``atbmw identify``     :func:`identify`, :func:`identify_friction` (``--friction``)
``atbmw design``       :func:`design_uie_lqg` (and ``kind="lqg"``), :func:`design_to_targets`
``atbmw tune-pid``     :func:`tune_pid`
``atbmw check``        :func:`check`, :func:`check_recovery` (``--max-step``)
``atbmw margins``      :func:`margins`
``atbmw simulate``     :func:`simulate`, :func:`simulate_batch`
``atbmw nrte``         :func:`nrte`
``atbmw stepinfo``     :func:`stepinfo` (and :meth:`SimResult.stepinfo`)
``atbmw linearize``    :func:`linearize`
``atbmw report``       :func:`report`
``atbmw export``       :func:`export` (C99, ``.mat``, JSON, FMU)
``atbmw replay``       :func:`replay`
``atbmw sweep``        :func:`sweep`
``NAME_init_at``       :func:`bumpless_state`, :func:`hold_input` (the C export's bumpless start)
=====================  ===========================================

``load`` and ``save`` read and write every spec kind. Every function that takes a model
also takes a python-control ``StateSpace`` or ``TransferFunction`` (recognised by its
attributes; python-control is not imported for it) with its units as ``input_unit=`` and
``output_unit=``; without them the model is unitless and the unit checks say so once.
Controllers and plants may also be given as spec files, as on the command line.
"""

from __future__ import annotations

from pathlib import Path

from .synthesis import DesignConfig, PidController, UieLqgController

from .analysis import loop_margins
from .synthesis import design_uie_lqg as _design_uie_lqg
from .tuning import tune_pid as _tune_pid
from .synthesis.bumpless import bumpless_state, hold_input
from .analysis.margins import MarginsResult
from .tuning.targets import DesignTargets
from .tuning.targets import design_to_targets as _design_to_targets
from .errors import AtbmwError
from .identification import IdentResult, identify
from .identification.friction_fit import identify_friction
from .io.convert import load, load_model, provenance, save
from .models import StateSpaceModel, as_model
from .simulation.engine import SimResult
from .simulation.recovery import RecoveryTargets, check_recovery
from .workflows.export import export, replay
from .api_runs import (_controller, _model, linearize, nrte, report, simulate, simulate_batch,
                       stepinfo, sweep)

__all__ = ["load", "load_model", "save", "identify", "design_uie_lqg", "tune_pid", "margins",
           "simulate", "simulate_batch", "provenance", "DesignConfig", "UieLqgController",
           "PidController", "StateSpaceModel", "SimResult", "IdentResult", "AtbmwError",
           "export", "replay", "stepinfo", "sweep", "design_to_targets", "DesignTargets",
           "check", "nrte", "report", "linearize", "check_recovery", "RecoveryTargets",
           "bumpless_state", "hold_input", "identify_friction"]


def design_uie_lqg(model, config=None, *, input_unit: str | None = None,
                   output_unit: str | None = None) -> UieLqgController:
    """Design the UIE-integrated LQG servo for ``model``, like ``atbmw design``.

    See :func:`atbmw_tool.synthesis.controller.design_uie_lqg` for the steps and checks.

    Parameters
    ----------
    model : StateSpaceModel, control.StateSpace, control.TransferFunction, str or Path
        Continuous-time, SISO, strictly proper nominal model (or its spec file).
    config : DesignConfig, str or Path, optional
        Weights (or a design config spec); the documented defaults otherwise.
    input_unit, output_unit : str, optional
        Units of a python-control model (unitless without them).

    Returns
    -------
    UieLqgController

    Examples
    --------
    A python-control transfer function, actuator B's Category I model in V -> mm:

    >>> import control, atbmw_tool as at
    >>> G = control.tf([0.099, 12.82], [1, 14.75, -0.0006])
    >>> ctrl = at.design_uie_lqg(G, input_unit="V", output_unit="mm")
    >>> ctrl.kind, ctrl.nominal_model.output.unit, ctrl.dt
    ('uie_lqg', 'mm', 0.001)
    """
    if isinstance(config, (str, Path)):
        config = load(config, expect=("design_config",))
    return _design_uie_lqg(_model(model, input_unit, output_unit), config)


def tune_pid(model, phase_margin: float = 60.0, wc: float | None = None, form: str = "pidf",
             b: float = 1.0, c: float = 1.0, *, dt: float = 0.001, input_unit: str | None = None,
             output_unit: str | None = None):
    """Tune a PID to a phase margin (MATLAB ``pidtune``-like), like ``atbmw tune-pid``.

    See :func:`atbmw_tool.tuning.pid_tuning.tune_pid` for the rule and MATLAB's parity.

    Parameters
    ----------
    model : StateSpaceModel, control.StateSpace, control.TransferFunction, str or Path
        Continuous-time SISO plant (may be unstable or integrating).
    phase_margin : float
        Target phase margin in degrees, strictly between 0 and 90.
    wc : float, optional
        Gain-crossover frequency (rad/s); the largest admissible one by default.
    form : {"pidf", "pid", "pi", "pd"}
    b, c : float
        Setpoint weights of the proportional and derivative terms.
    dt : float
        Sample time (s) the controller will run at.
    input_unit, output_unit : str, optional
        Units of a python-control model.

    Returns
    -------
    PidTuneResult

    Examples
    --------
    MATLAB's ``pidtune(tf(1, [1 3 3 1]), 'PI', 0.5205)`` gives K_P = 1.14, K_I = 0.454:

    >>> import control, atbmw_tool as at
    >>> res = at.tune_pid(control.tf(1, [1, 3, 3, 1]), phase_margin=60, wc=0.5205, form="pi")
    >>> round(res.controller.K_P, 3), round(res.controller.K_I, 3)
    (1.137, 0.454)
    """
    return _tune_pid(_model(model, input_unit, output_unit), phase_margin, wc, form, b, c, dt=dt)


def design_to_targets(model, targets: DesignTargets, *, kind: str = "uie-lqg", robust_to=None,
                      samples=None, input_unit: str | None = None, output_unit: str | None = None):
    """Search the design knobs until every target holds, like ``atbmw design --bandwidth``.

    See :func:`atbmw_tool.tuning.targets.design_to_targets` for the targets and the search.

    Parameters
    ----------
    model : StateSpaceModel, control.StateSpace, control.TransferFunction, str or Path
        Continuous-time SISO nominal model.
    targets : DesignTargets
    kind : {"uie-lqg", "lqg", "pid"}
    robust_to : dict of str to model, optional
        Plants the targets must also hold on (python-control systems too).
    samples : list of StateSpaceModel, optional
        Models drawn from the identification covariance (``--robust-to identified``).
    input_unit, output_unit : str, optional
        Units of the python-control models given.

    Returns
    -------
    TargetDesign

    Examples
    --------
    >>> import control, atbmw_tool as at
    >>> res = at.design_to_targets(control.tf([400.0], [1, 20, 0]), at.DesignTargets(bandwidth=10.0),
    ...                            kind="lqg")
    >>> res.success, abs(res.achieved["nominal"]["bandwidth"] / 10.0 - 1) < 0.1
    (True, True)
    """
    robust_to = {k: _model(v, input_unit, output_unit) for k, v in (robust_to or {}).items()}
    return _design_to_targets(_model(model, input_unit, output_unit), targets, kind=kind,
                              robust_to=robust_to, samples=samples)


def margins(controller, plant, *, dt: float | None = None, continuous: bool = False,
            input_unit: str | None = None, output_unit: str | None = None) -> MarginsResult:
    """Loop margins (MATLAB ``allmargin``-style) of ``controller`` on ``plant`` at the plant input.

    The loop is broken at the plant input, ``L = -G_uy P``, so a UIE-LQG's observer and
    unknown-input estimator are inside the loop (the r -> y transfer does not see them).
    By default the loop is the sampled one that runs, as ``atbmw margins`` prints first: the
    ZOH plant (its input delay exact) under the discrete controller at ``dt``.

    Parameters
    ----------
    controller : UieLqgController, PidController, str or Path
        The controller (continuous-time form), or its spec file.
    plant : StateSpaceModel, control.StateSpace, control.TransferFunction, str or Path
        The SISO plant the loop is closed on; a plant with friction gives the margins of
        its linear part (``plant.linear_part``), which is what margins can describe.
    dt : float, optional
        Sample time (s) of the sampled loop; the controller's ``dt`` by default.
    continuous : bool
        The continuous loop instead (what a design on the continuous model, such as the
        paper's 60-degree PID of Table III, is stated on). A plant with an input delay has
        no exact continuous margins and is refused.
    input_unit, output_unit : str, optional
        Units of a python-control plant.

    Returns
    -------
    MarginsResult
        Gain, phase and delay margins with their frequencies, Ms, Mt, bandwidth and the
        closed-loop stability (decided on the closed-loop poles).

    Examples
    --------
    >>> import atbmw_tool as at
    >>> plant = at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [10]], C=[[1, 0]])
    >>> pid = at.tune_pid(plant, phase_margin=60, wc=5).controller
    >>> m = at.margins(pid, plant, continuous=True)
    >>> round(m.phase_margin, 3), round(m.gain_crossover_frequency, 3), m.stable
    (60.0, 5.0, True)
    >>> round(at.margins(pid, plant).phase_margin, 1)   # sampled, at the PID's 1 ms
    61.7
    """
    ctrl = _controller(controller)
    model = _model(plant, input_unit, output_unit)
    from .simulation.loop_inputs import check_nominal_units

    check_nominal_units(getattr(ctrl, "nominal_model", None), model)
    if continuous:
        return loop_margins(ctrl, plant=model)
    from .analysis.sampled import sampled_margins

    return sampled_margins(ctrl, model, dt=dt)


def check(controller, plant, *, min_phase_margin: float = 30.0, min_gain_margin: float = 6.0,
          max_sensitivity: float = 2.0, min_delay_margin: float | None = None,
          input_unit: str | None = None, output_unit: str | None = None):
    """Judge a controller on an actual plant, like ``atbmw check`` (the same gates and code).

    Closed-loop stability, the practical gates on the loop broken at the plant input and the
    small-gain condition (A.16); its ``warnings`` are also issued as ``AtbmwWarning``. This is
    :func:`atbmw_tool.workflows.design.check_file` on objects or files.

    Parameters
    ----------
    controller : UieLqgController, PidController, str or Path
    plant : StateSpaceModel, control.StateSpace, control.TransferFunction, str or Path
    min_phase_margin : float
        Gate in degrees.
    min_gain_margin : float
        Gate in dB, upwards and downwards.
    max_sensitivity : float
        Gate on Ms.
    min_delay_margin : float, optional
        Gate in seconds (twice the controller's dt by default).
    input_unit, output_unit : str, optional
        Units of a python-control plant.

    Returns
    -------
    LoopCheck
        ``success``, ``failed`` (what failed), ``message`` (the table ``atbmw check`` prints).

    Examples
    --------
    >>> import atbmw_tool as at
    >>> plant = at.StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])
    >>> res = at.check(at.PidController(K_P=1.0, K_I=1.0, K_D=0.0, N=0.0, form="pi"), plant)
    >>> res.success, res.failed
    (True, [])
    """
    from .workflows.design import check_file

    if not isinstance(plant, (str, Path)):
        plant = as_model(plant, input_unit=input_unit, output_unit=output_unit, field="plant")
    return check_file(controller, plant, min_phase_margin=min_phase_margin,
                      min_gain_margin=min_gain_margin, max_sensitivity=max_sensitivity,
                      min_delay_margin=min_delay_margin)
