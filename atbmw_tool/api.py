"""The public API, mirroring the CLI: a notebook can do whatever a command does.

=====================  ===========================================
command                function
=====================  ===========================================
``atbmw identify``     :func:`identify`
``atbmw design``       :func:`design_uie_lqg` (and ``kind="lqg"``)
``atbmw tune-pid``     :func:`tune_pid`
``atbmw margins``      :func:`margins`
``atbmw simulate``     :func:`simulate`, :func:`simulate_batch`
``atbmw export``       :func:`export` (C99, ``.mat``, JSON)
``atbmw replay``       :func:`replay`
``atbmw sweep``        :func:`sweep`
=====================  ===========================================

``load`` and ``save`` read and write every spec kind.
"""

from __future__ import annotations

from .design import (DesignConfig, PidController, UieLqgController, design_uie_lqg, loop_margins,
                     tune_pid)
from .design.margins import MarginsResult
from .design.targets import DesignTargets, design_to_targets
from .errors import AtbmwError
from .identification import IdentResult, identify
from .io.convert import load, load_model, provenance, save
from .models import StateSpaceModel
from .simulation.engine import SimResult, simulate, simulate_batch
from .workflows.export import export, replay

__all__ = ["load", "load_model", "save", "identify", "design_uie_lqg", "tune_pid", "margins",
           "simulate", "simulate_batch", "provenance", "DesignConfig", "UieLqgController",
           "PidController", "StateSpaceModel", "SimResult", "IdentResult", "AtbmwError",
           "export", "replay", "stepinfo", "sweep", "design_to_targets", "DesignTargets"]


def margins(controller, plant, *, sampled: bool = False) -> MarginsResult:
    """Loop margins (MATLAB ``allmargin``-style) of ``controller`` on ``plant`` at the plant input.

    The loop is broken at the plant input, ``L = -G_uy P``, so a UIE-LQG's observer and
    unknown-input estimator are inside the loop (the r -> y transfer does not see them).

    Parameters
    ----------
    controller : UieLqgController or PidController
        The controller (continuous-time form).
    plant : StateSpaceModel
        The SISO plant the loop is closed on.
    sampled : bool
        The sampled loop that runs instead (the ZOH plant at the controller's ``dt`` under
        its discrete form), as ``atbmw check`` gates it (``domain == "sampled"``).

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
    >>> m = at.margins(pid, plant)
    >>> round(m.phase_margin, 3), round(m.gain_crossover_frequency, 3), m.stable
    (60.0, 5.0, True)
    """
    if sampled:
        from .design.sampled import sampled_margins

        return sampled_margins(controller, plant)
    return loop_margins(controller, plant=plant)


def stepinfo(t, y, r, **kwargs):
    """Step metrics (MATLAB ``stepinfo``) for every step of the reference ``r`` of a run.

    Parameters
    ----------
    t : (N,) array
        Time (s), strictly increasing.
    y : (N,) array
        Output.
    r : (N,) array
        Reference; a step is a jump within one sample larger than 1 % of its range.
    **kwargs
        ``settling_threshold`` (0.02), ``rise_limits`` ((0.1, 0.9)), ``source``.

    Returns
    -------
    list of StepMetrics
        See :func:`atbmw_tool.simulation.step_metrics.stepinfo`.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 1, 1e-3); r = (t >= 0.1) * 1.0
    >>> len(stepinfo(t, r, r))
    1
    """
    from .simulation.step_metrics import stepinfo as _stepinfo

    return _stepinfo(t, y, r, **kwargs)


def sweep(controller, plant, output, *, seed: int, reference: str, n: int | None = None,
          perturb=None, distribution: str = "uniform", from_identification: bool = False,
          sigma_limit: float = 3.0, plants=None, extra_lag: str | None = None,
          delay: str | None = None, actuator: str | None = None, duration: float | None = None,
          disturbance: str | None = None, u_limits=None, quantization=None, noise_std: float = 0.0,
          specs=(), margins: bool = False, workers: int | None = None,
          scheduler: str | None = None, chunk: int | None = None, resume: bool = False,
          dt: float | None = None, progress=None):
    """Run ``controller`` on a sampled population of plants, like ``atbmw sweep``.

    Parameters
    ----------
    controller, plant : str or Path
        Controller spec and the nominal plant's model spec.
    output : str or Path
        Sweep directory: ``runs/part-*.parquet``, ``summary.json``, ``summary.md``, ``sweep.json``.
    seed : int
        Plant ``i`` is drawn from ``SeedSequence([seed, i])``.
    reference : str
        Scenario or log, as ``simulate -r``.
    n : int, optional
        Number of plants (the count of ``plants`` by default).
    perturb : list of str, optional
        ``NAME=±P%`` items (``a22``, ``A[2,1]``, 1-based; ``+-`` accepted).
    distribution : {"uniform", "normal"}
        Of ``perturb``; normal reads P as 3 sigma (truncated there).
    from_identification : bool
        Sample the identification block's full parameter covariance instead.
    sigma_limit : float
        Truncation of those samples, in standard deviations.
    plants : str or Path, optional
        A model spec or a directory of them: the population itself.
    extra_lag, delay : str, optional
        ``"MIN:MAX"`` seconds: a first-order lag and a Padé delay at each plant's input.
    actuator, duration, disturbance, u_limits, quantization, noise_std, dt
        As in :func:`atbmw_tool.workflows.simulate.simulate_file` (``dt``: the controller's
        sample time by default).
    specs : sequence of str
        Requirements such as ``"nrte<=5"`` (NRTE in %).
    margins : bool
        Add phase, gain and small-gain margins to every row.
    workers : int, optional
        Worker processes of the embedded LocalCluster (one per core by default).
    scheduler : str, optional
        ``tcp://HOST:PORT`` of an existing Dask cluster.
    chunk : int, optional
        Plants per task (1000 by default).
    resume : bool
        Continue the sweep in ``output`` from its complete part files.
    progress : callable(done, total, elapsed), optional

    Returns
    -------
    SweepResult
        ``directory``, ``summary`` (the dict of ``summary.json``), chunk counts, timing.

    Examples
    --------
    >>> res = sweep("ctrl.yaml", "B_catI.yaml", "out", seed=1, reference="step", n=100,
    ...             perturb=["a22=±20%"], specs=["nrte<=6"])  # doctest: +SKIP
    >>> res.summary["yield"]["nrte<=6"]  # doctest: +SKIP
    1.0
    """
    from .workflows.sweep import sweep_file

    return sweep_file(controller, plant, output, seed=seed, reference=reference, n=n,
                      perturb=perturb, distribution=distribution,
                      from_identification=from_identification, sigma_limit=sigma_limit,
                      plants=plants, extra_lag=extra_lag, delay=delay, actuator=actuator,
                      duration=duration, disturbance=disturbance, u_limits=u_limits,
                      quantization=quantization, noise_std=noise_std, specs=specs,
                      margins=margins, workers=workers, scheduler=scheduler, chunk=chunk,
                      resume=resume, dt=dt, progress=progress)
