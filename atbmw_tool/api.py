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
``atbmw paper``        what the paper's tables are built from (``atbmw_tool.paper`` uses
                       only this API): :func:`scenario`, :func:`parse_expression`,
                       :func:`rms`, :class:`SimulationOptions`, the wind tunnel
                       (:class:`WindTunnelScenario`, :func:`load_wind_tunnel_scenario`,
                       :func:`wind_reference`, :func:`aerodynamic_load`, :func:`run_seed`,
                       :func:`simulate_wind_tunnel`), the files of a run
                       (:func:`write_simulation_log`, :class:`RunSources`,
                       :class:`RunRecord`), identification from files
                       (:func:`generate_datasets`, :func:`identify_file`,
                       :class:`LogSelection`), :func:`load_spec`, :func:`read_yaml`,
                       :func:`write_text_atomic`, :func:`check_stop`, :class:`SpecError`
=====================  ===========================================

``load`` and ``save`` read and write every spec kind. Every function that takes a model
also takes a python-control ``StateSpace`` or ``TransferFunction`` (recognised by its
attributes; python-control is not imported for it) with its units as ``input_unit=`` and
``output_unit=``; without them the model is unitless and the unit checks say so once.
Controllers and plants may also be given as spec files, as on the command line.
The public names are listed once, in ``atbmw_tool.__all__``, which resolves them here.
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
from .errors import AtbmwError, SpecError
from .io.atomic import write_text_atomic
from .io.scenario_spec import load_wind_tunnel_scenario
from .io.yamlio import read_yaml
from .options import SimulationOptions
from .simulation.expressions import parse_expression
from .simulation.metrics import rms
from .simulation.references import scenario
from .simulation.scenarios import (WindTunnelScenario, aerodynamic_load, run_seed,
                                   simulate_wind_tunnel, wind_reference)
from .stop import check as check_stop
from .workflows.datasets import generate_datasets, generate_lead_screw_datasets
from .workflows.identify import LogSelection, identify_file
from .workflows.simulate import RunRecord, RunSources, write_simulation_log
from .identification import IdentResult
from .identification import identify as _identify
from .identification.friction_fit import FrictionFitOptions, identify_friction as _identify_friction
from .io.convert import load, load_model, load_spec, provenance, save
from .options import IdentifyOptions
from .models import Signal, StateSpaceModel, as_model
from .simulation.engine import SimResult
from .simulation.recovery import RecoveryTargets, check_recovery
from .workflows.export import ExportOptions, ExportResult, replay
from .workflows.export import export_controller as _export_controller
from .api_runs import (_loaded, _model, linearize, nrte, report, simulate, simulate_batch,
                       stepinfo, sweep, wing_simulate)


def design_uie_lqg(model, config=None, *, input_unit: str | None = None,
                   output_unit: str | None = None) -> UieLqgController:
    """Design the UIE-integrated LQG servo for ``model``, like ``atbmw design``.

    See `atbmw_tool.synthesis.controller.design_uie_lqg` for the steps and checks.

    Parameters
    ----------
    model : StateSpaceModel, control.StateSpace, control.TransferFunction, str or Path
        Continuous-time, SISO, strictly proper nominal model (or its spec file).
    config : DesignConfig, str or Path, optional
        Weights (or a design config spec); the documented defaults otherwise.
    input_unit : str, optional
        Unit of a python-control model's input (e.g. ``"V"``); unitless without it.
    output_unit : str, optional
        Unit of a python-control model's output (e.g. ``"mm"``); unitless without it.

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
    return _design_uie_lqg(_model(model, input_unit, output_unit),
                           _loaded(config, ("design_config",)))


def tune_pid(model, phase_margin: float = 60.0, wc: float | None = None, form: str = "pidf",
             b: float = 1.0, c: float = 1.0, *, dt: float = 0.001, input_unit: str | None = None,
             output_unit: str | None = None):
    """Tune a PID to a phase margin (MATLAB ``pidtune``-like), like ``atbmw tune-pid``.

    See `atbmw_tool.tuning.pid_tuning.tune_pid` for the rule and MATLAB's parity.

    Parameters
    ----------
    model : StateSpaceModel, control.StateSpace, control.TransferFunction, str or Path
        Continuous-time SISO plant (may be unstable or integrating).
    phase_margin : float
        Target phase margin in degrees, strictly between 0 and 90.
    wc : float, optional
        Gain-crossover frequency (rad/s); the largest admissible one by default.
    form : {"pidf", "pid", "pi", "pd"}
        ``"pidf"`` (default): a PID with its derivative filter ``N`` tuned in ``[1, 10] wc``;
        ``"pid"``: ``N = 10 wc``; ``"pi"``: ``K_D = 0``; ``"pd"``: ``K_I = 0``.
    b : float
        Setpoint weight of the proportional term ``K_P (b r - y)`` (1: error feedback, 0:
        on ``-y`` alone); stored in the controller, it does not change the tuned loop.
    c : float
        Setpoint weight of the derivative term ``K_D N s/(s + N) (c r - y)`` (1: error
        feedback, 0: no derivative kick on a reference step); stored, like ``b``.
    dt : float
        Sample time (s) the controller will run at.
    input_unit : str, optional
        Unit of a python-control model's input; unitless without it.
    output_unit : str, optional
        Unit of a python-control model's output; unitless without it.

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
    from .options import TunePidOptions

    o = TunePidOptions(phase_margin=phase_margin, wc=wc, form=form, b=b, c=c, dt=dt)
    return _tune_pid(_model(model, input_unit, output_unit), o.phase_margin, o.wc, o.form, o.b,
                     o.c, dt=o.dt)


def design_to_targets(model, targets: DesignTargets, *, kind: str = "uie-lqg", robust_to=None,
                      samples=None, input_unit: str | None = None, output_unit: str | None = None):
    """Search the design knobs until every target holds, like ``atbmw design --bandwidth``.

    See `atbmw_tool.tuning.targets.design_to_targets` for the targets and the search.

    Parameters
    ----------
    model : StateSpaceModel, control.StateSpace, control.TransferFunction, str or Path
        Continuous-time SISO nominal model.
    targets : DesignTargets
        What the design must achieve ([at.DesignTargets][atbmw_tool.DesignTargets]): the
        bandwidth on the nominal model, the margins and limits on every plant.
    kind : {"uie-lqg", "lqg", "pid"}
        The controller searched for: the UIE-integrated LQG servo (the default), the LQG
        servo without the unknown-input estimator (``K_d = 0``), or a PIDF.
    robust_to : dict of str to model, optional
        Plants the targets must also hold on (python-control systems too).
    samples : list of StateSpaceModel, optional
        Models drawn from the identification covariance (``--robust-to identified``).
    input_unit : str, optional
        Unit of the python-control models' input (``model``, ``robust_to``); else unitless.
    output_unit : str, optional
        Unit of the python-control models' output; unitless without it.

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


def export(controller, fmt: str = "c", output_dir=None, *, format: str | None = None,
           dt: float | None = None, precision: str = "double", name: str | None = None,
           u_limits: tuple[float, float] | None = None, command: str | None = None,
           check: bool = False, fmi: int | None = None, sources_only: bool = False) -> ExportResult:
    """Export a controller as C99, ``.mat``, JSON or an FMU, like ``atbmw export``.

    See `atbmw_tool.workflows.export.export_controller` (the options are its
    `atbmw_tool.workflows.export.ExportOptions`).

    Parameters
    ----------
    controller : UieLqgController, PidController, StateSpaceModel, str or Path
        The controller, or its spec file; for ``"fmu"`` also an LTI plant (or its spec).
    fmt : {"c", "mat", "json", "fmu"}
        ``"fmu"``: a co-simulation FMU built on the C (`atbmw_tool.workflows.fmu`,
        ``docs/fmu.md``); it needs the extra ``atbmw_tool[fmu]``.
    output_dir : str or Path, optional
        Directory to write into (created if missing; its parent must exist). Nothing is
        written without it.
    format : str, optional
        The same as ``fmt``, by keyword (``format="fmu"``).
    dt : float, optional
        Sample time in s; the controller's own by default.
    precision : {"double", "float"}
        Arithmetic of the C code.
    name : str, optional
        C identifier prefix and file stem; the spec file's stem made a C identifier
        (``"controller"`` for an object) by default.
    u_limits : (lo, hi), optional
        Saturation of u in input units; by default the one the spec records (an override
        that differs from it is warned about in one line).
    command : str, optional
        Recorded in the header comment.
    check : bool
        C only: compile the code with the strict flags on this host and compare ``NAME_step``
        with the design over a 10 s test run (see
        `atbmw_tool.workflows.export.check_c_export`).
    fmi : {2, 3}, optional
        FMU only: the FMI version (2 by default).
    sources_only : bool
        FMU only: no binary (nothing is compiled).

    Returns
    -------
    ExportResult

    Examples
    --------
    >>> import atbmw_tool as at
    >>> res = at.export(at.PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0), "c", name="pi")
    >>> sorted(res.files)
    ['pi.c', 'pi.h']
    """
    from .errors import DataError

    if format is not None and format != fmt and fmt != "c":
        raise DataError(f"two formats given: {fmt!r} and format={format!r}", field="format")
    options = ExportOptions(format=format if format is not None else fmt, dt=dt,
                            precision=precision, name=name, u_limits=u_limits, check=check,
                            fmi=fmi, sources_only=sources_only)
    return _export_controller(controller, output_dir, options, command=command)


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
    input_unit : str, optional
        Unit of a python-control plant's input; unitless without it.
    output_unit : str, optional
        Unit of a python-control plant's output; unitless without it.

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
    ctrl = _loaded(controller)
    model = _model(plant, input_unit, output_unit)
    from .simulation.loop_inputs import check_nominal_units

    check_nominal_units(getattr(ctrl, "nominal_model", None), model)
    if continuous:
        return loop_margins(ctrl, plant=model)
    from .analysis.sampled import sampled_margins

    return sampled_margins(ctrl, model, dt=dt)


def check(controller, plant, *, min_phase_margin: float = 30.0, min_gain_margin: float = 6.0,
          max_sensitivity: float = 2.0, min_delay_margin: float | None = None,
          noise_std: float | None = None, u_noise_rms: float | None = None,
          overshoot: float | None = None, input_unit: str | None = None,
          output_unit: str | None = None):
    """Judge a controller on an actual plant, like ``atbmw check`` (the same gates and code).

    Closed-loop stability, the practical gates on the loop broken at the plant input and the
    small-gain condition (A.16); its ``warnings`` are also issued as ``AtbmwWarning``. This is
    `atbmw_tool.workflows.design.check_file` on objects or files.

    Parameters
    ----------
    controller : UieLqgController, PidController, str or Path
        The controller to judge (UIE-LQG, LQG or PID), or its spec file.
    plant : StateSpaceModel, control.StateSpace, control.TransferFunction, str or Path
        The SISO plant the loop is closed on (not necessarily the design model), or its spec.
    min_phase_margin : float
        Gate in degrees.
    min_gain_margin : float
        Gate in dB, upwards and downwards.
    max_sensitivity : float
        Gate on Ms.
    min_delay_margin : float, optional
        Gate in seconds (twice the controller's dt by default).
    noise_std : float, optional
        White measurement noise per sample (output units) the rms of ``u`` is given for;
        by default the std a controller spec records (``spec.targets.noise_std``).
    u_noise_rms : float, optional
        Gate: largest rms of ``u`` (input units) that the noise causes; needs a noise std.
    overshoot : float, optional
        Gate: largest overshoot (%) of the linear sampled loop's step ``r -> y``.
    input_unit : str, optional
        Unit of a python-control plant's input; unitless without it.
    output_unit : str, optional
        Unit of a python-control plant's output; unitless without it.

    Returns
    -------
    LoopCheck
        ``success``, ``failed`` (what failed), ``message`` (the table ``atbmw check`` prints),
        ``overshoot``, ``noise_gain`` and ``u_noise_rms`` (None without a noise std).

    Examples
    --------
    >>> import atbmw_tool as at
    >>> plant = at.StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])
    >>> res = at.check(at.PidController(K_P=1.0, K_I=1.0, K_D=0.0, N=0.0, form="pi"), plant)
    >>> res.success, res.failed
    (True, [])
    """
    from .workflows.design import check_file, check_gates

    gates = check_gates(min_phase_margin=min_phase_margin, min_gain_margin=min_gain_margin,
                        max_sensitivity=max_sensitivity, min_delay_margin=min_delay_margin,
                        u_noise_rms=u_noise_rms, overshoot=overshoot)
    if not isinstance(plant, (str, Path)):
        plant = as_model(plant, input_unit=input_unit, output_unit=output_unit, field="plant")
    return check_file(controller, plant, gates=gates, noise_std=noise_std)


def identify(t, u, y, *, structure: str = "companion", order: int = 2, fix: dict | None = None,
             focus: str = "prediction", initial_state: str = "estimate", init: str = "auto",
             method: str = "trf", jacobian: str = "sensitivity", n_starts: int = 3,
             max_nfev: int = 200, progress=None, input_unit: str | None = None,
             output_unit: str | None = None, input: Signal | None = None,
             output: Signal | None = None, validation: tuple | None = None) -> IdentResult:
    """Estimate a continuous-time structured state-space model from one sampled record.

    Like ``atbmw identify``: builds the `atbmw_tool.options.IdentifyOptions` from the
    keywords and runs `atbmw_tool.identification.identify`. The units of ``u`` and
    ``y`` are required (``input_unit=``/``output_unit=``, or the units of ``input=``/
    ``output=``) and checked against the known ones (`atbmw_tool.io.units`): they
    become the model's, and are never guessed.

    Parameters
    ----------
    t : (N,) array
        Sample times in s, strictly increasing and uniformly spaced.
    u : (N,) array
        The input applied at those times (in ``input_unit``), not constant.
    y : (N,) array
        The output measured at those times (in ``output_unit``).
    structure : {"companion", "free"}
        ``companion``: the paper's Table I form (order 2, parameters a21, a22, b1, b2).
        ``free``: observable canonical form of ``order`` (a1..an, b1..bn).
    order : int
        Number of states of the ``free`` structure (``companion`` is always 2).
    fix : dict, optional
        Structure parameters held at given values, e.g. ``{"b1": 0.0, "a21": 0.0}``.
    focus : {"prediction", "simulation"}
        Minimise one-step prediction errors with the innovations gain ``K`` estimated,
        or simulation errors (output error, ``K = 0``).
    initial_state : {"estimate", "zero"}
        Estimate ``x0`` with the other parameters, or assume it is zero.
    init : {"auto", "subspace", "arx"}
        Initial estimate: PO-MOESP subspace or ARX least squares (on the full-rate and
        block-averaged data), converted to continuous time; ``auto`` keeps the one with
        the lowest output error.
    method : {"trf", "lm"}
        ``least_squares`` algorithm.
    jacobian : {"sensitivity", "fd"}
        Analytic forward sensitivities, or finite differences (slower; for checks).
    n_starts : int
        Number of starts (a guard against local minima): the best initial estimate, the
        best one of the other initialisation method, then random log-normal (30 %)
        perturbations of the best. Each runs to convergence; the lowest loss wins.
    max_nfev : int
        Maximum residual evaluations per start.
    progress : callable(int, float), optional
        Called after every residual evaluation with the running evaluation count (over
        all starts) and the cost ``0.5 sum e^2`` of the evaluated point (inf for a
        rejected one).
    input_unit : str
        Unit of ``u`` (the model's input is then named ``u``); required without ``input``.
    output_unit : str
        Unit of ``y`` (the model's output is then named ``y``); required without ``output``.
    input : Signal, optional
        Name and unit of the identified model's input (instead of ``input_unit``).
    output : Signal, optional
        Name and unit of the identified model's output (instead of ``output_unit``).
    validation : tuple of (t, u, y), optional
        A second record; its simulation and one-step fits go to ``fit["validation"]``
        (with the initial state re-estimated on that record).

    Returns
    -------
    IdentResult
        A fit that does not converge returns ``success=False`` with a message; only
        invalid input raises.

    Raises
    ------
    DataError
        Invalid signals (lengths, NaN/Inf, non-monotonic or non-uniform time, constant
        input, too few samples), a missing or unknown unit, or options (unknown names,
        unknown fixed parameters).

    Examples
    --------
    A round trip: simulate a known integrating actuator, identify it back.

    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.identification import prbs, synthetic_record
    >>> true = at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [20]], C=[[1, 0]])
    >>> t = np.arange(0, 5, 1e-3)
    >>> u = prbs(t.size, 1e-3, seed=1, max_integral_s=0.2)
    >>> y, _ = synthetic_record(true, t, u, snr_db=40, seed=2)
    >>> res = at.identify(t, u, y, input_unit="V", output_unit="mm", fix={"a21": 0.0, "b1": 0.0})
    >>> res.success, round(res.parameters["a22"], 1), round(res.parameters["b2"], 1)
    (True, -10.0, 20.0)
    >>> abs(res.parameters["b2"] - 20) < 3 * res.std["b2"]
    True
    >>> res.model.output
    Signal(name='y', unit='mm')
    """
    input, output = _signals("at.identify", input, input_unit, output, output_unit)
    options = IdentifyOptions(structure=structure, order=order, fix=fix, focus=focus,
                              initial_state=initial_state, init=init, method=method,
                              jacobian=jacobian, n_starts=n_starts, max_nfev=max_nfev)
    return _identify(t, u, y, options, progress=progress, input=input, output=output,
                     validation=validation)


def identify_friction(t, u, y, *, terms=("coulomb",), stribeck_velocity: float | None = None,
                      structure: str = "companion", order: int = 2, fix: dict | None = None,
                      loop=None, reference=None, smoothing: float | None = None,
                      gtau: float | None = None, validation: tuple | None = None,
                      max_nfev: int = 60, input_unit: str | None = None,
                      output_unit: str | None = None, input: Signal | None = None,
                      output: Signal | None = None):
    """Output-error fit of a structured model with friction at its input (``atbmw identify --friction``).

    See `atbmw_tool.identification.friction_fit` for the method. The units are
    required and checked as by [at.identify][atbmw_tool.identify].

    Parameters
    ----------
    t : (N,) array
        Sample times of the record in s, strictly increasing and uniformly spaced.
    u : (N,) array
        The logged input (in ``input_unit``): the plant input, friction acting on it.
    y : (N,) array
        The logged output (in ``output_unit``); it must move, friction needs velocity.
    terms : tuple of str
        Friction terms to estimate: ``coulomb``, ``viscous``, ``offset``, ``stribeck``.
    stribeck_velocity : float, optional
        ``v_st`` (needed with ``stribeck``; the static level is estimated).
    structure : {"companion", "free", "lag"}
        The linear part: the paper's Table I form (default, order 2: a21, a22, b1, b2), the
        observable canonical form of ``order``, or ``K / (s (tau1 s + 1) (tau2 s + 1))``.
    order : int
        States of the ``free`` structure.
    fix : dict, optional
        Structure parameters held, e.g. ``{"a21": 0, "b1": 0}``.
    loop : KnownLoop, optional
        The controller of a closed-loop record; then ``reference`` drives the simulation.
    reference : (N,) array, optional
        The reference samples a closed-loop record was driven by, on ``t``; required with
        ``loop`` (the simulated loop is then driven by it instead of by ``u``).
    smoothing : float, optional
        ``v_s`` of the smooth sign (output units per s); by default 1 % of the record's
        typical speed, to one significant digit.
    gtau : float, optional
        Force per input unit: adds the physical parameters ``M, Fv, Fc, offset``.
    validation : (t, u, y[, reference]) tuple, optional
        A second record (with its reference when ``loop`` is given), simulated from its
        first output at rest; its simulation fit goes to ``fit["validation"]``.
    max_nfev : int
        Residual evaluations per start (each is ``2 d + 1`` simulations).
    input_unit : str
        Unit of ``u`` (the model's input is then named ``u``); required without ``input``.
    output_unit : str
        Unit of ``y`` (the model's output is then named ``y``); required without ``output``.
    input : Signal, optional
        Name and unit of the model's input (instead of ``input_unit``).
    output : Signal, optional
        Name and unit of the model's output (instead of ``output_unit``).

    Returns
    -------
    FrictionIdentResult
        The linear part as the model, its ``friction`` block, every estimate's σ.

    Examples
    --------
    The lead screw 40/(s (0.02 s + 1)) mm/V with 0.25 V of Coulomb friction, 5 s of PRBS:

    >>> import numpy as np
    >>> import atbmw_tool as at
    >>> from atbmw_tool.friction import Friction
    >>> from atbmw_tool.identification import prbs
    >>> from atbmw_tool.identification.friction_fit import simulate_record
    >>> t = np.arange(5000) * 1e-3
    >>> u = prbs(t.size, 1e-3, seed=1)
    >>> screw = at.StateSpaceModel(A=[[0, 1], [0, -50]], B=[[0], [2000]], C=[[1, 0]])
    >>> y, _ = simulate_record(screw.replace(friction=Friction(coulomb=0.25, smoothing=0.5)), t, u)
    >>> res = at.identify_friction(t, u, y, input_unit="V", output_unit="mm",
    ...                            fix={"a21": 0.0, "b1": 0.0})
    >>> round(res.term_value("coulomb"), 2), round(res.parameters["b2"] / -res.parameters["a22"])
    (0.25, 40)
    """
    input, output = _signals("at.identify_friction", input, input_unit, output, output_unit)
    options = FrictionFitOptions(terms=terms, stribeck_velocity=stribeck_velocity, structure=structure,
                                 order=order, fix=fix, smoothing=smoothing, gtau=gtau,
                                 max_nfev=max_nfev, input=input, output=output)
    return _identify_friction(t, u, y, options=options, loop=loop, reference=reference,
                              validation=validation)


def _signals(function: str, input, input_unit, output, output_unit):
    """A record's input ``u`` and output ``y`` signals, each unit given and checked."""
    from .io.units import signal_with_unit

    return (signal_with_unit(input, input_unit, name="u", keyword="input_unit", function=function),
            signal_with_unit(output, output_unit, name="y", keyword="output_unit",
                             function=function))
