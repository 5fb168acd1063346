"""``--json``: what ``check``, ``margins``, ``nrte``, ``stepinfo``, ``identify`` and ``design``
print with it, and the JSON Schema of each output.

The output is one JSON object on stdout (strict JSON: a value that is not a finite number,
such as the gain margin of a loop whose phase never crosses -180 deg, is ``null``, printed
as "none" by the text output). Warnings and errors stay one line each on stderr, and the
exit status is the command's (``check --json`` prints its verdict, then exits 1 when it
fails). :data:`SCHEMAS` documents each output; the command reference pages show them and
``tests/test_cli_conventions.py`` checks every output against its schema.
"""

from __future__ import annotations

import json
import math

# ----------------------------------------------------------------- schema building blocks

BOOL = {"type": "boolean"}
STRINGS = {"type": "array", "items": {"type": "string"}}


def _num(description: str = "") -> dict:
    """A number, null when it is not finite."""
    return {"type": ["number", "null"], "description": description}


def _str(description: str = "") -> dict:
    return {"type": "string", "description": description}


def _bool(description: str = "") -> dict:
    return {"type": "boolean", "description": description}


def _object(description: str, properties: dict, optional: tuple = ()) -> dict:
    """A JSON Schema object whose keys are all required but ``optional``."""
    return {"type": "object", "description": description, "properties": properties,
            "required": [k for k in properties if k not in optional]}


def _mapping(description: str, values: dict) -> dict:
    return {"type": "object", "description": description, "additionalProperties": values}


def _nullable(schema: dict) -> dict:
    return {"anyOf": [schema, {"type": "null"}]}


LOOP = _object("The margins of one loop broken at the plant input, as `atbmw margins` prints "
               "them.", {
    "domain": _str("continuous, or sampled (the discrete loop that runs, at dt)"),
    "dt": _num("the sample time of a sampled loop [s]; null for the continuous one"),
    "stable": _bool("every closed-loop pole stable"),
    "max_real_pole": _num("continuous loop: the largest real part of a closed-loop pole "
                          "[1/s]; null for a sampled loop"),
    "spectral_radius": _num("sampled loop: the largest |z| of a closed-loop pole (< 1 when "
                            "stable); null for the continuous loop"),
    "gain_margin_db": _num("the reported gain margin [dB] (null: the phase never crosses "
                           "-180 deg)"),
    "phase_crossover_frequency": _num("its frequency [rad/s]"),
    "phase_margin": _num("the reported phase margin [deg] (null: |L| never crosses 1)"),
    "gain_crossover_frequency": _num("its frequency [rad/s]"),
    "delay_margin": _num("the smallest extra loop delay that destabilizes the loop [s]"),
    "Ms": _num("peak of the sensitivity |1/(1 + L)|"),
    "Mt": _num("peak of the complementary sensitivity |L/(1 + L)|"),
    "bandwidth": _num("-3 dB bandwidth of r -> y [rad/s]")})

TRACKING = _object("Error norms of one run (e = y - r), in the output unit.", {
    "rms_error": _num("RMS of e"), "max_error": _num("largest |e|"),
    "iae": _num("integral of |e| dt [unit s]")})

STEP = _object("MATLAB stepinfo of one step of the reference (times in s from the step, "
               "values in the output unit).", {
    "step_time": _num("the first sample after the jump, in the run's clock [s]"),
    "r_before": _num("the reference before the step"), "r_after": _num("and after it"),
    "rise_time": _num("10 % to 90 % [s] (null: never reached)"),
    "settling_time": _num("until y stays within the band [s] (null: never settles)"),
    "settling_min": _num("smallest y after the rise"),
    "settling_max": _num("largest y after the rise"),
    "overshoot": _num("[% of |y_final - y_init|]"),
    "undershoot": _num("[% of |y_final - y_init|]"),
    "peak": _num("the output value of largest deviation from y_init"),
    "peak_time": _num("its time [s]"),
    "steady_state_value": _num("y_final, the last output value of the segment"),
    "steady_state_error": _num("r_after - y_final")})

_GATE = _object("One gate of the check.", {
    "name": _str("phase margin, gain margin, sensitivity peak Ms, delay margin"),
    "value": _str("the value, as the text output prints it"),
    "requirement": _str("the gate, e.g. \">= 30 deg\""), "passed": BOOL})

_RECOVERY = _object("Recovery from saturation (--max-step), null without it.", {
    "passed": BOOL,
    "cases": {"type": "array", "items": _object("One step of +A or -A on one plant.", {
        "plant": _str("nominal, or the plant file's stem"), "step": _num("the step A"),
        "settling_time": _num("|y - r| <= 2 % of |A| from this time after the step on [s]"),
        "overshoot": _num("[% of |A|]"), "passed": BOOL})}})

SCHEMAS = {
    "check": _object("The verdict of `atbmw check`.", {
        "controller": _str("the controller spec"), "plant": _str("the plant spec"),
        "success": _bool("everything holds (the exit status is 0)"),
        "judged": _str("the loop the gates judged: \"sampled loop (dt = ... s)\", or "
                       "\"continuous loop\" with --continuous"),
        "failed": {**STRINGS, "description": "what failed, as the error line names it"},
        "dt": _num("the controller's sample time [s]"),
        "loops": _mapping("the margins of each loop, by its domain: sampled (judged by "
                          "default) and continuous", LOOP),
        "gates": {"type": "array", "description": "the practical gates", "items": _GATE},
        "small_gain": _nullable(_object("The small-gain condition (A.16); null for a PID "
                                        "(no nominal observer model).", {
            "holds": BOOL, "margin": _num("inf over w of the gap in (A.16); > 0 when it holds"),
            "worst_frequency": _num("where it binds [rad/s]"),
            "m_stable": _bool("M(s) stable: only then is (A.16) a certificate")})),
        "recovery": _nullable(_RECOVERY),
        "warnings": {**STRINGS, "description": "soft findings (also on stderr)"}}),
    "margins": _object("The loop margins of `atbmw margins`.", {
        "controller": _str("the controller spec"), "plant": _str("the plant spec"),
        "loops": _mapping("the margins by loop: continuous, and sampled where computed", LOOP)}),
    "nrte": _object("NRTE of eq. (17)-(18) between two runs, in the runs' output unit.", {
        "unit": _str("the output unit"),
        "alpha_I": _num("RMS tracking error of the Group 1 run"),
        "alpha_II": _num("RMS difference of the Group 2 run from the Group 1 run"),
        "nrte_percent": _num("100 alpha_II / alpha_I [%]"),
        "run_I": TRACKING, "run_II": TRACKING}),
    "stepinfo": _object("Step metrics of every step of the run's reference.", {
        "unit": _str("the output unit"),
        "steps": {"type": "array", "description": "one object per step, in time order",
                  "items": STEP}}),
    "identify": _object("The fit summary of `atbmw identify`.", {
        "output": _str("the model spec written"),
        "success": _bool("the fit converged and passed its checks"),
        "structure": _str("companion, free, ..."), "focus": _str("prediction or simulation"),
        "units": _object("The model's units.", {"input": _str(), "output": _str()}),
        "parameters": _mapping("the structure's parameters by name", _num()),
        "std": _mapping("their standard deviations (and K, x0 when estimated)", _num()),
        "fit": _object("NRMSE fits [%] by predictor (simulation, one-step).", {
            "estimation": _mapping("on the estimation log", _num()),
            "validation": _nullable(_mapping("on --validation; null without it", _num()))}),
        "residual_tests": _object("Whiteness and independence of the residuals.", {
            "passed": BOOL, "max_auto": _num("largest |autocorrelation| over lags 1..L"),
            "max_cross": _num("largest |cross-correlation with u|"),
            "band": _num("half-width of the 99 % confidence band")}),
        "n_samples": {"type": "integer", "description": "samples of the estimation log"},
        "nfev": {"type": "integer", "description": "residual evaluations"}}),
    "design": _object("What `atbmw design` wrote and, by targets, its targets table.", {
        "output": _str("the controller spec written"), "kind": _str("uie_lqg, lqg or pid"),
        "by_targets": _bool("designed by targets (--bandwidth)"),
        "gains": {"type": "object", "description": "K_x, K_w, K_r, L, K_d; for a PID K_P, K_I, "
                  "K_D, N, b, c"},
        "targets": _nullable({"type": "object", "description": "the targets asked (by targets; "
                              "else null)"}),
        "achieved": _nullable(_mapping("plant name (nominal, each robust-to plant) -> the "
                                       "figures reached", {"type": "object"})),
        "feasible": _nullable(_bool("every target met on every plant")),
        "binding": _nullable(_str("the target that binds")),
        "objective": _nullable(_str("what was maximised among the feasible designs")),
        "message": _nullable(_str("the one-line verdict")),
        "weights": _nullable({"type": "object", "description": "the knobs found"})}),
}


# ----------------------------------------------------------------- values

def plain(x):
    """A JSON value of ``x``: numpy scalars and arrays as numbers and lists, non-finite as null.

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


def dumps(obj) -> str:
    """Strict JSON text of ``obj`` (after :func:`plain`), indented."""
    return json.dumps(plain(obj), indent=2, allow_nan=False)


def loop(m) -> dict:
    """A :class:`~atbmw_tool.analysis.margins.MarginsResult` as the ``LOOP`` schema says."""
    import numpy as np

    poles, sampled = m.closed_loop_poles, getattr(m, "domain", "continuous") == "sampled"
    return {"domain": "sampled" if sampled else "continuous",
            "dt": float(m.dt) if sampled else None, "stable": bool(m.stable),
            "max_real_pole": None if sampled or not len(poles) else float(poles.real.max()),
            "spectral_radius": float(np.abs(poles).max()) if sampled and len(poles) else None,
            "gain_margin_db": m.gain_margin_db,
            "phase_crossover_frequency": m.phase_crossover_frequency,
            "phase_margin": m.phase_margin, "gain_crossover_frequency": m.gain_crossover_frequency,
            "delay_margin": m.delay_margin, "Ms": m.Ms, "Mt": m.Mt, "bandwidth": m.bandwidth}


def _loops(main, other=None) -> dict:
    out = {}
    for m in (main, other):
        if m is not None:
            out[getattr(m, "domain", "continuous") or "continuous"] = loop(m)
    return out


def check(res, rec, controller, plant) -> dict:
    """``atbmw check --json``: a LoopCheck and an optional recovery result."""
    r = res.robustness
    return {"controller": str(controller), "plant": str(plant),
            "success": bool(res.success and (rec is None or rec.success)),
            "judged": str(getattr(res, "judged", "continuous loop")),
            "failed": list(res.failed) + ([] if rec is None else list(rec.failed)),
            "dt": res.dt, "loops": _loops(res.margins, getattr(res, "other", None)),
            "gates": [{"name": g.name, "value": g.value, "requirement": g.requirement,
                       "passed": bool(g.passed)} for g in res.gates],
            "small_gain": None if r is None else {
                "holds": bool(r.small_gain_holds), "margin": r.margin,
                "worst_frequency": r.worst_frequency, "m_stable": bool(r.m_stable)},
            "recovery": None if rec is None else {
                "passed": bool(rec.success),
                "cases": [{"plant": c.plant, "step": c.step, "settling_time": c.settling_time,
                           "overshoot": c.overshoot, "passed": bool(c.passed)}
                          for c in rec.cases]},
            "warnings": [" ".join(w.split()) for w in res.warnings]}


def margins(results, controller, plant) -> dict:
    """``atbmw margins --json``: one or more MarginsResults (by their domain)."""
    results = results if isinstance(results, (list, tuple)) else [results]
    return {"controller": str(controller), "plant": str(plant), "loops": _loops(*results)}


def nrte(m: dict) -> dict:
    """``atbmw nrte --json`` from the workflow's dict."""
    def norms(tm):
        return {"rms_error": tm.rms_error, "max_error": tm.max_error, "iae": tm.iae}

    return {"unit": m["unit"], "alpha_I": m["alpha_I"], "alpha_II": m["alpha_II"],
            "nrte_percent": m["nrte_percent"], "run_I": norms(m["run_I"]),
            "run_II": norms(m["run_II"])}


def stepinfo(metrics, unit: str) -> dict:
    """``atbmw stepinfo --json``."""
    return {"unit": unit, "steps": [m.as_dict() for m in metrics]}


def identify(res, output) -> dict:
    """``atbmw identify --json``: the fit summary of an IdentResult."""
    rt = res.residual_tests
    return {"output": str(output), "success": bool(res.success), "structure": res.structure,
            "focus": res.focus,
            "units": {"input": res.model.input.unit or "", "output": res.model.output.unit or ""},
            "parameters": dict(res.parameters), "std": dict(res.std),
            "fit": {"estimation": dict(res.fit.get("estimation") or {}),
                    "validation": dict(res.fit["validation"]) if res.fit.get("validation")
                    else None},
            "residual_tests": {"passed": bool(rt.passed), "max_auto": rt.max_auto,
                               "max_cross": rt.max_cross, "band": rt.band},
            "n_samples": int(res.n_samples), "nfev": int(res.nfev)}


def design(controller, output, targets=None) -> dict:
    """``atbmw design --json``: the controller's gains and, by targets, the targets table."""
    gains = controller.gains.as_dict() if hasattr(controller, "gains") else {
        k: getattr(controller, k) for k in ("K_P", "K_I", "K_D", "N", "b", "c")
        if hasattr(controller, k)}
    out = {"output": str(output), "kind": getattr(controller, "kind", type(controller).__name__),
           "by_targets": targets is not None, "gains": gains}
    block = targets.spec_block() if targets is not None else {}
    for key in ("targets", "achieved", "feasible", "weights", "objective"):
        out[key] = block.get(key)
    out["binding"] = None if targets is None else targets.binding
    out["message"] = None if targets is None else targets.message
    return out


def check_against(schema: dict, value, path: str = "$") -> list:
    """Where ``value`` departs from ``schema`` (the subset of JSON Schema :data:`SCHEMAS` uses).

    Examples
    --------
    >>> check_against(SCHEMAS["nrte"], {"unit": "mm"})[:2]
    ['$: missing key alpha_I', '$: missing key alpha_II']
    """
    if "anyOf" in schema:
        options = [check_against(s, value, path) for s in schema["anyOf"]]
        return [] if any(not o for o in options) else options[0]
    kinds = schema.get("type")
    kinds = [kinds] if isinstance(kinds, str) else (kinds or [])
    types = {"object": dict, "array": list, "string": str, "boolean": bool, "null": type(None),
             "integer": int, "number": (int, float)}
    if kinds and not any(isinstance(value, types[k]) and not (k in ("integer", "number") and
                                                              isinstance(value, bool))
                         for k in kinds):
        return [f"{path}: {type(value).__name__} where the schema says {'/'.join(kinds)}"]
    errors = []
    if isinstance(value, dict):
        errors += [f"{path}: missing key {k}" for k in schema.get("required", ()) if k not in value]
        props = schema.get("properties", {})
        extra = schema.get("additionalProperties")
        for k, v in value.items():
            sub = props.get(k, extra if isinstance(extra, dict) else None)
            if sub is None and props:
                errors.append(f"{path}: key {k} is not in the schema")
            elif sub is not None:
                errors += check_against(sub, v, f"{path}.{k}")
    if isinstance(value, list) and "items" in schema:
        for i, v in enumerate(value):
            errors += check_against(schema["items"], v, f"{path}[{i}]")
    return errors
