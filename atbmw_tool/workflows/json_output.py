"""``--json``: what ``check``, ``margins``, ``nrte``, ``stepinfo``, ``identify`` and ``design``
print with it, one pydantic model per output.

The output is one JSON object on stdout (strict JSON: a value that is not a finite number,
such as the gain margin of a loop whose phase never crosses -180 deg, is ``null``, printed
as "none" by the text output). Warnings and errors stay one line each on stderr, and the
exit status is the command's (``check --json`` prints its verdict, then exits 1 when it
fails). :data:`SCHEMAS` maps each command to the model of its output: the JSON Schema the
command reference pages show is the model's ``model_json_schema()``, and
``tests/test_cli_conventions.py`` validates every output by its model. The margins of a loop
(:data:`LoopMargins`) are the fields of
:class:`~atbmw_tool.analysis.margins.MarginsResult` that carry a description, with its
upward and downward gain margins (MATLAB ``allmargin``'s two sides) and pole properties.
"""

from __future__ import annotations

import dataclasses
import json
import math
import typing
from typing import Annotated, Any, Optional

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, create_model

from ..analysis.margins import MarginsResult

__all__ = ["SCHEMAS", "LoopMargins", "Margins", "Nrte", "StepInfo", "plain", "dumps", "check",
           "identify", "design"]

#: A number; null when it is not finite.
Num = Optional[float]


class Output(BaseModel):
    """A ``--json`` object: every key required, no other key, non-finite numbers null."""

    model_config = ConfigDict(extra="forbid", from_attributes=True)


# ----------------------------------------------------------------- the loop margins

#: What ``--json`` adds to the described fields of a MarginsResult: its properties.
_PROPERTIES = {
    "upward_gain_margin_db": "how far the loop gain may rise before instability [dB] (null: "
                             "no phase crossover above, the gain may rise freely)",
    "upward_gain_margin_frequency": "its phase crossover [rad/s]",
    "downward_gain_margin_db": "how far the loop gain may fall before instability [dB] (null: "
                               "no phase crossover below)",
    "downward_gain_margin_frequency": "its phase crossover [rad/s]",
    "max_real_pole": "continuous loop: the largest real part of a closed-loop pole [1/s]; "
                     "null for a sampled loop",
    "spectral_radius": "sampled loop: the largest |z| of a closed-loop pole (< 1 when stable); "
                       "null for the continuous loop"}


def _loop_model() -> type[Output]:
    """The model of a loop's margins: every MarginsResult field with a description, then
    its upward and downward gain margins and its pole properties."""
    hints = typing.get_type_hints(MarginsResult)
    fields = {f.name: (Num if hints[f.name] in (float, Num) else hints[f.name],
                       Field(description=f.metadata["description"]))
              for f in dataclasses.fields(MarginsResult) if "description" in f.metadata}
    fields.update({k: (Num, Field(description=d)) for k, d in _PROPERTIES.items()})
    return create_model("LoopMargins", __base__=Output, __module__=__name__,
                        __doc__="The margins of one loop broken at the plant input, as "
                                "`atbmw margins` prints them.", **fields)


LoopMargins = _loop_model()
#: Loops by their domain; given as a list of MarginsResults (None skipped), keyed so.
Loops = Annotated[dict[str, LoopMargins], BeforeValidator(
    lambda v: v if isinstance(v, dict) else {m.domain: m for m in v if m is not None})]


# ----------------------------------------------------------------- check

class Gate(Output):
    """One gate of the check."""

    name: str = Field(description="phase margin, gain margin, sensitivity peak Ms, delay margin")
    value: str = Field(description="the value, as the text output prints it")
    requirement: str = Field(description="the gate, e.g. \">= 30 deg\"")
    passed: bool


class SmallGain(Output):
    """The small-gain condition (A.16); null for a PID (no nominal observer model), and for a
    discrete plant or one with an input delay (not computed: it needs a continuous-time plant)."""

    holds: bool
    margin: Num = Field(description="inf over w of the gap in (A.16); > 0 when it holds")
    worst_frequency: Num = Field(description="where it binds [rad/s]")
    m_stable: bool = Field(description="M(s) stable: only then is (A.16) a certificate")


class RecoveryCase(Output):
    """One step of +A or -A on one plant."""

    plant: str = Field(description="nominal, or the plant file's stem")
    step: Num = Field(description="the step A")
    settling_time: Num = Field(description="|y - r| <= 2 % of |A| from this time after the "
                                           "step on [s]")
    overshoot: Num = Field(description="[% of |A|]")
    passed: bool


class Recovery(Output):
    """Recovery from saturation (--max-step), null without it."""

    passed: bool
    cases: list[RecoveryCase]


class NoiseToU(Output):
    """The rms of u that white measurement noise causes on the linear sampled loop."""

    gain: Num = Field(description="rms of u per unit std of the noise (exact H2 norm of n -> u) "
                                  "[input unit per output unit]; null when the loop is unstable")
    noise_std: Num = Field(description="the noise std per sample [output unit]; null when neither "
                                       "--noise-std nor the spec gives one")
    source: Optional[str] = Field(description="\"--noise-std\" or \"recorded in the spec\"; "
                                              "null without a noise std")
    u_noise_rms: Num = Field(description="noise_std times gain [input unit]; null without a "
                                         "noise std")
    input_unit: str = Field(description="the unit of u")
    output_unit: str = Field(description="the unit of y and of the noise")


class Check(Output):
    """The verdict of `atbmw check`."""

    controller: str = Field(description="the controller spec")
    plant: str = Field(description="the plant spec")
    success: bool = Field(description="everything holds (the exit status is 0)")
    judged: str = Field(description="the loop the gates judged: \"sampled loop (dt = ... s)\", "
                                    "or \"continuous loop\" with --continuous")
    failed: list[str] = Field(description="what failed, as the error line names it")
    dt: Num = Field(description="the controller's sample time [s]")
    loops: Loops = Field(description="the margins of each loop, by its domain: sampled "
                                     "(judged by default) and continuous (absent for a "
                                     "discrete plant or one with an input delay: not computed, "
                                     "it needs a continuous-time plant)")
    gates: list[Gate] = Field(description="the practical gates, then --overshoot and "
                                          "--u-noise-rms when given")
    overshoot: Num = Field(description="overshoot of the linear sampled loop's step r -> y [%]; "
                                       "null when it is unstable")
    noise: NoiseToU
    small_gain: Optional[SmallGain]
    recovery: Optional[Recovery]
    warnings: list[str] = Field(description="soft findings (also on stderr)")


class Margins(Output):
    """The loop margins of `atbmw margins`."""

    controller: str = Field(description="the controller spec")
    plant: str = Field(description="the plant spec")
    loops: Loops = Field(description="the margins by loop: continuous, and sampled where "
                                     "computed")


# ----------------------------------------------------------------- runs

class Tracking(Output):
    """Error norms of one run (e = y - r), in the output unit."""

    rms_error: Num = Field(description="RMS of e")
    max_error: Num = Field(description="largest |e|")
    iae: Num = Field(description="integral of |e| dt [unit s]")


class Nrte(Output):
    """NRTE of eq. (17)-(18) between two runs, in the runs' output unit."""

    unit: str = Field(description="the output unit")
    alpha_I: Num = Field(description="RMS tracking error of the Group 1 run")
    alpha_II: Num = Field(description="RMS difference of the Group 2 run from the Group 1 run")
    nrte_percent: Num = Field(description="100 alpha_II / alpha_I [%]")
    run_I: Tracking
    run_II: Tracking


class Step(Output):
    """MATLAB stepinfo of one step of the reference (times in s from the step, values in the
    output unit)."""

    step_time: Num = Field(description="the first sample after the jump, in the run's clock [s]")
    r_before: Num = Field(description="the reference before the step")
    r_after: Num = Field(description="and after it")
    rise_time: Num = Field(description="10 % to 90 % [s] (null: never reached)")
    settling_time: Num = Field(description="until y stays within the band [s] (null: never "
                                           "settles)")
    settling_min: Num = Field(description="smallest y after the rise")
    settling_max: Num = Field(description="largest y after the rise")
    overshoot: Num = Field(description="[% of |y_final - y_init|]")
    undershoot: Num = Field(description="[% of |y_final - y_init|]")
    peak: Num = Field(description="the output value of largest deviation from y_init")
    peak_time: Num = Field(description="its time [s]")
    steady_state_value: Num = Field(description="y_final, the last output value of the segment")
    steady_state_error: Num = Field(description="r_after - y_final")


class StepInfo(Output):
    """Step metrics of every step of the run's reference."""

    unit: str = Field(description="the output unit")
    steps: list[Step] = Field(description="one object per step, in time order")


# ----------------------------------------------------------------- identify and design

class Units(Output):
    """The model's units."""

    input: str
    output: str


class Fit(Output):
    """NRMSE fits [%] by predictor (simulation, one-step)."""

    estimation: dict[str, Num] = Field(description="on the estimation log")
    validation: Optional[dict[str, Num]] = Field(description="on --validation; null without it")


class ResidualTests(Output):
    """Whiteness and independence of the residuals."""

    passed: bool
    max_auto: Num = Field(description="largest |autocorrelation| over lags 1..L")
    max_cross: Num = Field(description="largest |cross-correlation with u|")
    band: Num = Field(description="half-width of the 99 % confidence band")


class Identify(Output):
    """The fit summary of `atbmw identify`."""

    output: str = Field(description="the model spec written")
    success: bool = Field(description="the fit converged and passed its checks")
    structure: str = Field(description="companion, free, ...")
    focus: str = Field(description="prediction or simulation")
    units: Units
    parameters: dict[str, Num] = Field(description="the structure's parameters by name")
    std: dict[str, Num] = Field(description="their standard deviations (and K, x0 when "
                                            "estimated)")
    fit: Fit
    residual_tests: ResidualTests
    n_samples: int = Field(description="samples of the estimation log")
    nfev: int = Field(description="residual evaluations")


class Design(Output):
    """What `atbmw design` wrote and, by targets, its targets table."""

    output: str = Field(description="the controller spec written")
    kind: str = Field(description="uie_lqg, lqg or pid")
    by_targets: bool = Field(description="designed by targets (--bandwidth)")
    gains: dict[str, Any] = Field(description="K_x, K_w, K_r, L, K_d; for a PID K_P, K_I, "
                                              "K_D, N, b, c")
    targets: Optional[dict[str, Any]] = Field(description="the targets asked (by targets; "
                                                          "else null)")
    achieved: Optional[dict[str, dict[str, Any]]] = Field(
        description="plant name (nominal, each robust-to plant) -> the figures reached")
    feasible: Optional[bool] = Field(description="every target met on every plant")
    weights: Optional[dict[str, Any]] = Field(description="the knobs found")
    objective: Optional[str] = Field(description="what was maximised among the feasible "
                                                 "designs")
    binding: Optional[str] = Field(description="the target that binds")
    message: Optional[str] = Field(description="the one-line verdict")


#: The model of each command's ``--json`` output.
SCHEMAS: dict[str, type[Output]] = {"check": Check, "margins": Margins, "nrte": Nrte,
                                    "stepinfo": StepInfo, "identify": Identify,
                                    "design": Design}


# ----------------------------------------------------------------- values

def plain(x):
    """A JSON value of ``x``: numpy scalars and arrays as numbers and lists, non-finite as null
    (anything else as its ``str``).

    Examples
    --------
    >>> import numpy as np
    >>> plain({"a": np.float64(1.5), "b": [np.inf, 2], "c": np.array([1, 2])})
    {'a': 1.5, 'b': [None, 2], 'c': [1, 2]}
    """
    if isinstance(x, dict):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if hasattr(x, "tolist") and not isinstance(x, (str, bytes)):
        return plain(x.tolist())
    if isinstance(x, bool) or x is None or isinstance(x, (str, int)):
        return x
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    return str(x)


def dumps(output: Output) -> str:
    """Strict JSON text of one of the outputs of :data:`SCHEMAS`, indented, non-finite as null.

    Examples
    --------
    >>> print(dumps(Tracking(rms_error=0.5, max_error=float("inf"), iae=1e-5)))
    {
      "rms_error": 0.5,
      "max_error": null,
      "iae": 1e-05
    }
    """
    return json.dumps(json.loads(output.model_dump_json()), indent=2)


def check(res, rec, controller, plant) -> Check:
    """``atbmw check --json`` of a LoopCheck ``res`` and a recovery result ``rec`` (or None)
    of ``controller`` on ``plant`` (their specs).

    Examples
    --------
    >>> import atbmw_tool as at
    >>> plant = at.load("datasets/paper/models/B_catII.yaml")
    >>> ctrl = at.tune_pid(at.load("datasets/paper/models/B_catI.yaml")).controller
    >>> out = check(at.check(ctrl, plant), None, "pid.yaml", "B_catII.yaml")
    >>> out.success, sorted(out.loops), out.small_gain, out.recovery
    (True, ['continuous', 'sampled'], None, None)
    >>> out.noise.noise_std, out.noise.output_unit
    (None, 'mm')
    """
    r = res.robustness
    return Check(
        controller=str(controller), plant=str(plant),
        success=res.success and (rec is None or rec.success), judged=res.judged,
        failed=[*res.failed, *([] if rec is None else rec.failed)], dt=res.dt,
        loops=[res.margins, res.other], gates=res.gates, overshoot=res.overshoot,
        noise=NoiseToU(gain=res.noise_gain, noise_std=res.noise_std, source=res.noise_source,
                       u_noise_rms=res.u_noise_rms, input_unit=res.units[0],
                       output_unit=res.units[1]),
        small_gain=None if r is None else SmallGain(
            holds=r.small_gain_holds, margin=r.margin, worst_frequency=r.worst_frequency,
            m_stable=r.m_stable),
        recovery=None if rec is None else Recovery(passed=rec.success, cases=rec.cases),
        warnings=[" ".join(w.split()) for w in res.warnings])


def identify(res, output) -> Identify:
    """``atbmw identify --json``: the fit summary of an IdentResult ``res`` written to
    ``output``.

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> from atbmw_tool.identification import prbs, synthetic_record
    >>> true = at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [20]], C=[[1, 0]])
    >>> t = np.arange(0, 2, 1e-3); u = prbs(t.size, 1e-3, seed=3, max_integral_s=0.2)
    >>> res = at.identify(t, u, synthetic_record(true, t, u, snr_db=40, seed=4)[0],
    ...                   input_unit="V", output_unit="mm")
    >>> out = identify(res, "m.yaml")
    >>> out.n_samples, out.fit.validation, out.units.output
    (2000, None, 'mm')
    """
    fit = res.fit
    return Identify(
        output=str(output), success=res.success, structure=res.structure, focus=res.focus,
        units=Units(input=res.model.input.unit or "", output=res.model.output.unit or ""),
        parameters=res.parameters, std=res.std, residual_tests=res.residual_tests,
        fit=Fit(estimation=fit.get("estimation") or {}, validation=fit.get("validation") or None),
        n_samples=res.n_samples, nfev=res.nfev)


def design(controller, output, targets=None) -> Design:
    """``atbmw design --json``: the gains of ``controller`` written to ``output`` and, by
    targets, the table of the TargetsResult ``targets``.

    Examples
    --------
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> out = design(PidController(K_P=0.5, K_I=0.5, K_D=0.01, N=200.0, dt=1e-3), "pid.yaml")
    >>> out.kind, out.gains["K_P"], out.by_targets, out.targets
    ('pid', 0.5, False, None)
    """
    gains = controller.gains.as_dict() if hasattr(controller, "gains") else {
        k: getattr(controller, k) for k in ("K_P", "K_I", "K_D", "N", "b", "c")
        if hasattr(controller, k)}
    block = targets.spec_block() if targets is not None else {}
    return Design.model_validate(plain({
        "output": str(output), "kind": getattr(controller, "kind", type(controller).__name__),
        "by_targets": targets is not None, "gains": gains,
        **{k: block.get(k) for k in ("targets", "achieved", "feasible", "weights", "objective")},
        "binding": getattr(targets, "binding", None), "message": getattr(targets, "message", None)}))
