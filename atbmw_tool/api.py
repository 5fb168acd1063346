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
=====================  ===========================================

``load`` and ``save`` read and write every spec kind.
"""

from __future__ import annotations

from .design import (DesignConfig, PidController, UieLqgController, design_uie_lqg, loop_margins,
                     tune_pid)
from .design.margins import MarginsResult
from .errors import AtbmwError
from .identification import IdentResult, identify
from .io.convert import load, load_model, provenance, save
from .models import StateSpaceModel
from .simulation.engine import SimResult, simulate, simulate_batch
from .workflows.export import export, replay

__all__ = ["load", "load_model", "save", "identify", "design_uie_lqg", "tune_pid", "margins",
           "simulate", "simulate_batch", "provenance", "DesignConfig", "UieLqgController",
           "PidController", "StateSpaceModel", "SimResult", "IdentResult", "AtbmwError",
           "export", "replay", "stepinfo"]


def margins(controller, plant) -> MarginsResult:
    """Loop margins (MATLAB ``allmargin``-style) of ``controller`` on ``plant`` at the plant input.

    The loop is broken at the plant input, ``L = -G_uy P``, so a UIE-LQG's observer and
    unknown-input estimator are inside the loop (the r -> y transfer does not see them).

    Parameters
    ----------
    controller : UieLqgController or PidController
        The controller (continuous-time form).
    plant : StateSpaceModel
        The SISO plant the loop is closed on.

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
