"""``atbmw design MODEL --bandwidth W ...``: design by targets (path in, path out)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import math
import warnings
from pathlib import Path

import numpy as np

from ..errors import DataError, AtbmwWarning, CheckFailed, SpecError
from ..io.atomic import check_output_path
from ..io.convert import load, load_spec, provenance, save
from ..tuning.targets import DesignTargets

__all__ = ["DesignTargets", "DesignTargetsOptions", "design_targets_file", "identified_samples",
           "identified_coverage",
           "targets_table", "make_recovery", "N_IDENTIFIED_SAMPLES"]

#: Parameter samples of ``--robust-to identified`` (the ±3σ corners included).
N_IDENTIFIED_SAMPLES = 200
_MAX_CORNER_PARAMS = 6


def make_recovery(*, u_limits, max_step, settling_time=None, max_overshoot=None):
    """:class:`~atbmw_tool.simulation.recovery.RecoveryTargets` with the documented defaults.

    Examples
    --------
    >>> make_recovery(u_limits=(-12, 12), max_step=5.0).max_overshoot
    25.0
    """
    from ..simulation.recovery import MAX_OVERSHOOT, SETTLING_TIME, RecoveryTargets

    return RecoveryTargets(u_limits=u_limits, max_step=max_step,
                           settling_time=SETTLING_TIME if settling_time is None else settling_time,
                           max_overshoot=MAX_OVERSHOOT if max_overshoot is None else max_overshoot)


def identified_samples(model, block: dict, *, n: int = N_IDENTIFIED_SAMPLES, seed: int = 0,
                       source: str | None = None) -> list:
    """Plants drawn from a model's identification covariance, the ±3σ corners first.

    Parameters
    ----------
    model : StateSpaceModel
        The identified model (its realization is the structure's at the estimate).
    block : dict
        The model spec's ``identification`` block (with ``covariance``).
    n : int
        Number of plants: the 2^d corners of the ±3σ box of the d free structure
        parameters (the ±3σ points of each principal axis when d > 6), then draws
        from the Gaussian ``N(estimate, covariance)``.
    seed : int
    source : str, optional
        Model file, for messages.

    Returns
    -------
    list of StateSpaceModel

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> m = StateSpaceModel(A=[[0, 1], [0, -2.0]], B=[[0], [3.0]], C=[[1, 0]])
    >>> blk = {"structure": "companion", "options": {"order": 2},
    ...        "parameters": {"a21": {"value": 0.0}, "a22": {"value": -2.0},
    ...                       "b1": {"value": 0.0}, "b2": {"value": 3.0}},
    ...        "covariance": {"parameters": ["a22", "b2"], "matrix": [[0.01, 0], [0, 0.04]]}}
    >>> s = identified_samples(m, blk, n=10)
    >>> len(s), round(float(s[0].A[1, 1]), 3), round(float(s[0].B[1, 0]), 3)
    (10, -2.3, 2.4)
    """
    from ..identification.structures import make_structure

    cov = block.get("covariance") if isinstance(block, dict) else None
    if not cov or "matrix" not in cov:
        raise SpecError("has no parameter covariance (identified before atbmw stored it)",
                        source=source, field="identification.covariance",
                        hint="re-run atbmw identify to record the full covariance")
    names = list(cov["parameters"])
    Sigma = np.asarray([[np.nan if v is None else v for v in row] for row in cov["matrix"]],
                       dtype=float) if cov["matrix"] and isinstance(cov["matrix"][0], list) \
        else np.full((len(names), len(names)), np.nan)
    if Sigma.shape != (len(names), len(names)) or not np.all(np.isfinite(Sigma)):
        raise SpecError(f"must be a finite {len(names)}x{len(names)} matrix", source=source,
                        field="identification.covariance.matrix",
                        hint="re-run atbmw identify")
    st = make_structure(block["structure"], int(block.get("options", {}).get("order", 2)))
    p_hat = np.array([float(block["parameters"][k]["value"]) for k in st.param_names])
    A, B, C = st.matrices(p_hat)
    if not (np.allclose(A, model.A, rtol=1e-9, atol=1e-12) and np.allclose(B, model.B, rtol=1e-9,
                                                                             atol=1e-12)):
        raise SpecError("the model's matrices are not its identification structure at the "
                        "estimated parameters (was the model edited?)", source=source,
                        field="identification.parameters")
    idx = [names.index(k) for k in st.param_names if k in names]
    where = [i for i, k in enumerate(st.param_names) if k in names]
    S = Sigma[np.ix_(idx, idx)]
    S = 0.5 * (S + S.T)
    d = len(idx)
    if d == 0:
        return []
    lam, V = np.linalg.eigh(S)
    factor = V * np.sqrt(np.maximum(lam, 0.0))  # S = factor factor', its columns the principal axes
    if d <= _MAX_CORNER_PARAMS:
        signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * d, indexing="ij")).reshape(d, -1).T
        offsets = 3.0 * signs * np.sqrt(np.maximum(np.diag(S), 0.0))
    else:
        offsets = np.vstack([3.0 * factor.T, -3.0 * factor.T])
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    n_draw = max(n - offsets.shape[0], 0)
    draws = rng.standard_normal((n_draw, d)) @ factor.T
    out = []
    for off in np.vstack([offsets, draws])[:n]:
        p = p_hat.copy()
        p[where] += off
        As, Bs, Cs = st.matrices(p)
        out.append(model.replace(A=As, B=Bs, C=Cs, name=None))
    return out


def _load_robust(paths, nominal, model_path, force: bool = False):
    from ..analysis.robustness import check_units
    from ..errors import AtbmwError

    plants, samples = {}, []
    for p in paths or []:
        if str(p) == "identified":
            _, spec = load_spec(model_path, expect=("state_space",))
            if spec.identification is None:
                raise SpecError("has no identification block, so --robust-to identified has no "
                                "covariance to sample", source=str(model_path),
                                field="identification",
                                hint="use a model written by atbmw identify, or --robust-to PLANT.yaml")
            _check_trusted(spec.identification, str(model_path), force)
            samples = identified_samples(nominal, spec.identification, source=str(model_path))
            if samples:
                warnings.warn(identified_coverage(nominal, spec.identification), AtbmwWarning,
                              stacklevel=3)
            continue
        plant = load(p, expect=("state_space",))
        try:
            check_units(nominal, plant, plant_name=str(p), nominal_name=f"the model {model_path}")
        except AtbmwError as exc:
            raise exc.with_context(source=str(p)) from None
        name = Path(p).stem
        while name in plants or name == "nominal":
            name += "'"
        plants[name] = plant
    return plants, samples


def _check_trusted(block: dict, source: str, force: bool) -> None:
    """Refuse to sample a covariance whose residual tests failed (unless ``force``): its σ
    describe white noise, not the model's error, so its draws do not cover the true plant."""
    import warnings

    from ..errors import AtbmwWarning

    tests = block.get("residual_tests") or {}
    failed = [k for k in ("autocorrelation", "cross_correlation")
              if isinstance(tests.get(k), dict) and tests[k].get("passed") is False]
    if not failed:
        return
    what = " and ".join(k.replace("_", "-") for k in failed)
    if not force:
        raise SpecError(f"its residual tests failed ({what}), so its σ do not describe the model's "
                        "error and --robust-to identified would sample a region that misses the "
                        "true plant", source=source, field="identification.residual_tests",
                        hint="improve the model (--delay auto, --structure lag, --friction), give "
                             "real alternatives with --robust-to PLANT.yaml, or pass --force")
    warnings.warn(f"{source}: --force: sampling the covariance of a model whose residual tests "
                  f"failed ({what}); the design covers parameter uncertainty only",
                  AtbmwWarning, stacklevel=2)


_ROWS = (("bandwidth [rad/s]", "bandwidth", None, 1.0),
         ("phase margin [deg]", "phase_margin", min, 1.0),
         ("gain margin [dB]", "gain_margin", min, 1.0),
         ("Ms", "max_sensitivity", max, 1.0),
         ("delay margin [ms]", "delay_margin", min, 1e3),
         ("peak |u|", "u_max", max, 1.0),
         ("noise-to-u rms", "u_noise_rms", max, 1.0),
         ("overshoot [%]", "overshoot", max, 1.0),
         ("roll-off [dB]", "roll_off", min, 1.0))
_VALUE_KEY = {"max_sensitivity": "Ms", "u_max": "peak_u"}
#: Figures shown without a target: the noise figure with --noise-std alone, the overshoot.
_REPORTED = {"u_noise_rms": "(report)", "overshoot": "(report)"}
#: Figures of the sampled loop (or controller) whichever loop the margins are judged on.
_SAMPLED_ALWAYS = ("u_noise_rms", "overshoot", "roll_off")


def _columns(achieved: dict, families: dict) -> list:
    """``(label, [plant names])``: named plants one by one, each family and the identified
    samples as one column (their worst member)."""
    groups: dict = {}
    for name in achieved:
        if name.startswith("identified["):
            groups.setdefault("identified", []).append(name)
        elif name.startswith("delay ") and "delay" in families:
            groups.setdefault("delay", []).append(name)
        elif name.startswith("lag ") and "lag" in families:
            groups.setdefault("lag", []).append(name)
        else:
            groups[name] = [name]
    out = []
    for key, names in groups.items():
        if key == "identified":
            label = f"{len(names)} identified (worst)"
        elif key in ("delay", "lag"):
            label = f"{key} <= {families[key]['max'] * 1e3:g} ms ({len(names)}, worst)"
        else:
            label = key
        out.append((label, names))
    return out


def targets_table(result) -> str:
    """Targets against what was achieved: one row per target, one column per named plant
    (a family or the identification samples: their worst member), each cell marked met or
    MISSED.

    Parameters
    ----------
    result : TargetDesign

    Returns
    -------
    str

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> from atbmw_tool.tuning.targets import DesignTargets, design_to_targets
    >>> m = StateSpaceModel(A=[[0.0, 1.0], [0.0, -20.0]], B=[[0.0], [400.0]], C=[[1.0, 0.0]])
    >>> r = design_to_targets(m, DesignTargets(bandwidth=10.0), kind="lqg")
    >>> targets_table(r).splitlines()[1].split()[:3]
    ['target', 'required', 'nominal']
    """
    t = result.targets
    ach = result.achieved
    cols = _columns(ach, result.families or {})
    req = {"bandwidth": f"{t.bandwidth:g} ±{100 * t.bandwidth_tolerance:g}%",
           "phase_margin": f">= {t.phase_margin:g}"}
    for k, v in t.active().items():
        req[k] = (f"<= {v:g}" if k in ("max_sensitivity", "u_max", "u_noise_rms", "overshoot")
                  else f">= {v * (1e3 if k == 'delay_margin' else 1):g}")
    for k, text in _REPORTED.items():
        if k not in req and (k != "u_noise_rms" or t.noise_std is not None):
            req[k] = text
    width = max(14, *(len(c[0]) for c in cols))
    head = f"{'target':<24} {'required':<14} " + " ".join(f"{c[0]:>{width}}" for c in cols)
    loop = f"sampled loop (dt = {t.dt:g} s)" if not t.continuous else "continuous loop"
    lines = [f"targets judged on the {loop}", head]
    for label, key, worst, scale in _ROWS:
        if key not in req:
            continue
        if key == "u_max":
            label = f"peak |u| (step {t.step:g})"
        if key == "u_noise_rms":
            label = f"u rms (noise {t.noise_std:g})"
        if t.continuous and key in _SAMPLED_ALWAYS:
            label += " sampled"
        cells = [_cell(ach, names, key, worst, scale) for _, names in cols]
        lines.append(f"{label:<24} {req[key]:<14} " + " ".join(f"{x:>{width}}" for x in cells))
    cells = []
    for _, names in cols:
        bad = sum(not ach[n]["stable"] for n in names)
        cells.append("yes met" if not bad else
                     (f"NO ({bad}/{len(names)}) MISSED" if len(names) > 1 else "NO MISSED"))
    lines.append(f"{'stable':<24} {'yes':<14} " + " ".join(f"{x:>{width}}" for x in cells))
    return "\n".join(lines)


def _cell(ach: dict, names: list, key: str, worst, scale: float) -> str:
    if key == "bandwidth" and names != ["nominal"]:
        return "-"
    vk = _VALUE_KEY.get(key, key)
    vals = [ach[n].get(vk) for n in names]
    vals = [v for v in vals if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if not vals:
        return "-"
    v = (worst or min)(vals) * scale
    if not any(key in ach[n].get("met", {}) for n in names):   # reported, not a target
        return "inf" if math.isinf(v) else f"{v:.4g}"
    met = all(ach[n].get("met", {}).get(key, True) for n in names)
    return ("inf" if math.isinf(v) else f"{v:.4g}") + (" met" if met else " MISSED")


def _plain_spec(block: dict) -> dict:
    def fix(x):
        if isinstance(x, dict):
            return {k: fix(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [fix(v) for v in x]
        if isinstance(x, float) and not math.isfinite(x):
            return "inf" if x > 0 else ("-inf" if x < 0 else "nan")
        return x

    return fix(block)


#: What ``--robust-to identified`` says about itself (for a model without delay or lag).
IDENTIFIED_COVERAGE = ("--robust-to identified covers the parameter uncertainty of the "
                       "identification only, not dynamics the model cannot see (a delay, a "
                       "drive lag): add --robust-to-delay D and/or --robust-to-lag TAU for those")


def identified_coverage(model, block: dict) -> str:
    """What ``--robust-to identified`` covers for this model, in one line: the parameters
    (with the delay and the extra lag the model has), not dynamics outside its structure.

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> m = StateSpaceModel(A=[[0.0]], B=[[1.0]], C=[[1.0]], delay=0.003)
    >>> "(the model has its 3 ms delay and its drive lag)" in identified_coverage(
    ...     m, {"structure": "lag"})
    True
    >>> identified_coverage(m.replace(delay=0.0), {"structure": "companion"}) == IDENTIFIED_COVERAGE
    True
    """
    has = []
    if getattr(model, "delay", 0.0):
        has.append(f"its {model.delay * 1e3:.3g} ms delay")
    if isinstance(block, dict) and block.get("structure") == "lag":
        has.append("its drive lag")
    if not has:
        return IDENTIFIED_COVERAGE
    return ("--robust-to identified covers the parameter uncertainty of the identification only "
            f"(the model has {' and '.join(has)}), not dynamics outside its structure: add "
            "--robust-to PLANT.yaml, --robust-to-delay D or --robust-to-lag TAU for those")


def _recovery_gate(recovery, nominal, plants, dt):
    """The recovery check on the nominal model and the named robust-to plants, or None."""
    if recovery is None:
        return None
    from ..simulation.recovery import recovery_gate

    return recovery_gate({"nominal": nominal, **plants}, recovery, dt=dt)


@dataclass(frozen=True)
class DesignTargetsOptions:
    """The options of ``atbmw design --bandwidth ...`` (design by targets).

    Validated at construction: the delay and lag families against the targets
    (:func:`~atbmw_tool.tuning.targets.check_families`, a ``DesignError``) and the
    saturation (a ``SimulationError`` naming ``--u-limits``).

    Attributes
    ----------
    targets : DesignTargets
        What the design must achieve (None fields of the CLI keep the defaults).
    kind : {"uie-lqg", "lqg", "pid"}
    robust_to : tuple of Path or "identified"
        Plant specs the targets must also hold on; ``"identified"``: samples of the
        model's identification covariance.
    robust_delay, robust_lag : float or None
        An input delay, an extra first-order lag up to this many seconds on the model
        (families, see :func:`~atbmw_tool.tuning.targets.design_to_targets`).
    best_effort : bool
        Write the closest design (with a warning) when the targets are infeasible.
    force : bool
        Sample ``identified`` even when the model's residual tests failed (refused otherwise).
    u_limits : (float, float) or None
        The actuator's saturation in input units, recorded in the spec.
    recovery : RecoveryTargets or None
        Recovery from saturation, a final gate on the nominal model and the named
        robust-to plants (:func:`~atbmw_tool.simulation.recovery.recovery_gate`).

    Examples
    --------
    >>> o = DesignTargetsOptions(DesignTargets(bandwidth=20.0), kind="lqg", u_limits=[-5, 5])
    >>> o.kind, o.u_limits, o.robust_to
    ('lqg', (-5.0, 5.0), ())
    """

    targets: object
    kind: str = "uie-lqg"
    robust_to: tuple = ()
    robust_delay: float | None = None
    robust_lag: float | None = None
    best_effort: bool = False
    u_limits: tuple[float, float] | None = None
    recovery: object = None
    force: bool = False

    def __post_init__(self):
        from ..options import check_u_limits
        from ..tuning.targets import check_families

        check_families(self.targets, self.robust_delay, self.robust_lag)
        object.__setattr__(self, "u_limits", check_u_limits(self.u_limits, field="--u-limits"))
        object.__setattr__(self, "robust_to", tuple(self.robust_to))
        if self.force and "identified" not in map(str, self.robust_to):
            raise DataError("--force applies to --robust-to identified", field="--force",
                            hint="drop --force, or add --robust-to identified")


def design_targets_file(model_path: Path, output: Path, options: DesignTargetsOptions, *,
                        command: str | None = None):
    """Design by targets from a model spec and write the controller spec with its ``spec`` block.

    Parameters
    ----------
    model_path, output : Path
    options : DesignTargetsOptions
        The targets, the controller kind, the robust-to plants and families, the
        saturation and the recovery gate.
    command : str, optional
        Recorded in the provenance.

    Returns
    -------
    TargetDesign

    Raises
    ------
    CheckFailed
        Infeasible targets without ``best_effort`` (nothing written).
    """
    from ..tuning.target_verify import verdict_gate
    from ..tuning.targets import design_to_targets
    from ..errors import AtbmwError
    from .design import named_after_file

    o = options
    targets, kind, robust_to = o.targets, o.kind, o.robust_to
    robust_delay, robust_lag, recovery = o.robust_delay, o.robust_lag, o.recovery
    check_output_path(output)
    nominal = named_after_file(load(model_path, expect=("state_space",)), model_path)
    plants, samples = _load_robust(robust_to, nominal, model_path, o.force)
    gate = _recovery_gate(recovery, nominal, plants, float(targets.dt))
    try:
        res = design_to_targets(nominal, targets, kind=kind, robust_to=plants, samples=samples,
                                robust_delay=robust_delay, robust_lag=robust_lag,
                                final_gates=[verdict_gate(gate)] if gate else ())
    except AtbmwError as exc:
        raise exc.with_context(source=str(model_path)) from None
    if not res.success:
        if not o.best_effort:
            raise CheckFailed(res.message, source=str(model_path),
                              hint="relax the binding target, or --best-effort to write the "
                                   "closest design; nothing was written")
        warnings.warn(f"targets not met, writing the closest design: {res.message}", AtbmwWarning,
                      stacklevel=2)
    for note in res.notes:
        warnings.warn(note, AtbmwWarning, stacklevel=2)
    inputs = [model_path] + [Path(p) for p in robust_to if str(p) != "identified"]
    block = _plain_spec(res.spec_block())
    block["robust_to"] = {"plants": [str(p) for p in robust_to if str(p) != "identified"],
                          "identified": len(samples), "delay": robust_delay, "lag": robust_lag}
    if samples:
        block["robust_to"]["identified_covers"] = "parameter uncertainty only"
    if recovery is not None:
        block["targets"]["recovery"] = recovery.as_dict()
    controller = replace(res.controller, dt=float(targets.dt), u_limits=o.u_limits)
    prov = provenance(inputs, command)
    what = {"pid": "PIDF", "lqg": "plain LQG", "uie_lqg": "UIE-LQG"}.get(
        getattr(controller, "kind", kind), kind)
    if kind == "pid":
        save(controller, output, nominal_model=nominal, spec=block, prov=prov,
             description=f"{what} designed by targets ({res.objective})")
    else:
        save(controller, output, spec=block, prov=prov,
             description=f"{what} designed by targets ({res.objective})")
    return res
