"""One options object per command: what ``atbmw COMMAND`` and its API function take.

The CLI builds the command's object once from its options, the public API function from its
keyword arguments, and the workflow consumes it; each object checks its values when it is
built, with the bad-input errors of :mod:`.choices`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from enum import Enum

from ..errors import DataError, SimulationError
from .choices import (ORDER_RANGE, Focus, Init, InitialState, Jacobian, Method, PidForm,
                      SimulationOptions, Structure, check_choice, check_count, check_delay,
                      check_order, check_u_limits)

__all__ = ["TunePidOptions", "IdentifyOptions", "IdentifyFileOptions", "SimulateOptions",
           "ReportOptions", "SweepOptions", "WingSimulateOptions"]


@dataclass(frozen=True)
class TunePidOptions:
    """The options of ``atbmw tune-pid`` (and ``atbmw design --kind pid``).

    The tuning checks the target, the crossover, the form and the weights on the model
    (:func:`atbmw_tool.tuning.pid_tuning.tune_pid`); construction normalizes ``form`` to
    its string and checks ``u_limits`` (a ``SimulationError`` naming ``--u-limits``).

    Attributes
    ----------
    phase_margin : float
        Target phase margin in degrees, strictly between 0 and 90.
    wc : float or None
        Gain-crossover frequency in rad/s; None: the largest admissible one.
    form : {"pidf", "pid", "pi", "pd"}
    b, c : float
        Setpoint weights of the proportional and derivative terms.
    dt : float
        Sample time in s the PID will run at (recorded in the spec).
    u_limits : (float, float) or None
        The actuator's saturation in input units, recorded in the spec (not used by the
        tuning).

    Examples
    --------
    >>> o = TunePidOptions(form=PidForm.pi, u_limits=[-3, 3])
    >>> o.form, o.u_limits
    ('pi', (-3.0, 3.0))
    """

    phase_margin: float = 60.0
    wc: float | None = None
    form: str = "pidf"
    b: float = 1.0
    c: float = 1.0
    dt: float = 0.001
    u_limits: tuple[float, float] | None = None

    def __post_init__(self):
        if isinstance(self.form, Enum):
            object.__setattr__(self, "form", self.form.value)
        object.__setattr__(self, "u_limits", check_u_limits(self.u_limits, field="--u-limits"))


@dataclass(frozen=True)
class IdentifyOptions:
    """The options of one prediction-error fit (:func:`atbmw_tool.identify`, ``atbmw identify``).

    Checked at construction in the order ``structure``, ``focus``, ``init``, ``method``,
    ``jacobian``, ``initial_state``, ``order``, ``n_starts``, ``max_nfev``, each raising the
    :class:`~atbmw_tool.errors.DataError` naming its field; the choices are normalized to
    plain strings. The names and values in ``fix`` are checked against the structure by
    the fit.

    Attributes
    ----------
    structure : {"companion", "free", "lag"}
        ``companion``: the paper's Table I form (order 2, parameters a21, a22, b1, b2).
        ``free``: observable canonical form of ``order`` (a1..an, b1..bn).
        ``lag``: ``K / (s (tau1 s + 1) (tau2 s + 1))``, an integrator, a mechanical pole and a
        drive lag (order 3, parameters a22, k2, a33; see
        :func:`atbmw_tool.identification.structures.lag`).
    order : int
        Number of states: 2 for ``companion``, 3 for ``lag``, :data:`ORDER_RANGE` for ``free``.
    fix : dict of str to float
        Structure parameters held at given values (in the model's units, e.g. 1/s^2 for
        a21), e.g. ``{"b1": 0.0, "a21": 0.0}``.
    focus : {"prediction", "simulation"}
        Minimise one-step prediction errors (innovations gain ``K`` estimated) or
        simulation errors (output error, ``K = 0``).
    initial_state : {"estimate", "zero"}
        Estimate ``x0`` with the other parameters, or assume it is zero.
    init : {"auto", "subspace", "arx"}
        Initial estimate; ``auto`` keeps the one with the lowest output error.
    method : {"trf", "lm"}
        ``scipy.optimize.least_squares`` algorithm.
    jacobian : {"sensitivity", "fd"}
        Analytic forward sensitivities, or finite differences.
    n_starts : int
        Number of optimiser starts (at least 1).
    max_nfev : int
        Maximum residual evaluations per start (at least 1).
    delay : float or "auto"
        The input dead time (s, ``>= 0``), exact (the modified z-transform of the zero-order
        hold); ``"auto"`` estimates it with the other parameters.

    Examples
    --------
    >>> opts = IdentifyOptions(fix={"a21": 0.0}, focus="simulation")
    >>> opts.focus, opts.estimate_K, opts.estimate_x0
    ('simulation', False, True)
    >>> IdentifyOptions(order=3)
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.DataError: order: the companion structure has order 2, got order=3
    """

    structure: str = "companion"
    order: int = 2
    fix: dict = field(default_factory=dict)
    focus: str = "prediction"
    initial_state: str = "estimate"
    init: str = "auto"
    method: str = "trf"
    jacobian: str = "sensitivity"
    n_starts: int = 3
    max_nfev: int = 200
    delay: float | str = 0.0

    def __post_init__(self):
        put = functools.partial(object.__setattr__, self)
        put("delay", check_delay(self.delay))
        for name, allowed in (("structure", Structure), ("focus", Focus), ("init", Init),
                              ("method", Method), ("jacobian", Jacobian),
                              ("initial_state", InitialState)):
            put(name, check_choice(name, getattr(self, name), allowed, DataError))
        put("order", check_order(self.structure, self.order, DataError))
        check_count("n_starts", self.n_starts)
        check_count("max_nfev", self.max_nfev)
        put("fix", dict(self.fix or {}))

    @property
    def estimate_K(self) -> bool:
        """Whether the innovations gain is estimated (``focus="prediction"``)."""
        return self.focus == Focus.prediction.value

    @property
    def estimate_x0(self) -> bool:
        """Whether the initial state is estimated (``initial_state="estimate"``)."""
        return self.initial_state == InitialState.estimate.value


@dataclass(frozen=True)
class IdentifyFileOptions:
    """The options of ``atbmw identify`` (without ``--friction``) besides the log's columns.

    Attributes
    ----------
    fit : IdentifyOptions
        The prediction-error fit.
    allow_poor_fit : bool
        Return a fit that failed (written with ``success: false``) instead of raising.
    max_memory : int or None
        Refuse a fit estimated to need more bytes; None: 80 % of the installed memory.

    Examples
    --------
    >>> IdentifyFileOptions(IdentifyOptions(structure="free", order=3)).fit.order
    3
    """

    fit: IdentifyOptions = field(default_factory=IdentifyOptions)
    allow_poor_fit: bool = False
    max_memory: int | None = None


@dataclass(frozen=True)
class SimulateOptions:
    """The options of ``atbmw simulate`` (:func:`atbmw_tool.workflows.simulate.simulate_file`).

    Attributes
    ----------
    run : SimulationOptions
        The loop's options: ``dt`` (None: the controller spec's), ``u_limits`` (None: the
        spec's; given: an override), quantization, noise, seed and mode.
    actuator : str or None
        B, L, M, N or O (the high-lift and wind-tunnel references).
    disturbance : str or None
        An expression of t (input units, or N for the pneumatic plant) or FILE:COLUMN.
    duration : float or None
        Run length in s (None: the reference's own).
    y0 : float or None
        A bumpless start at rest at this output (output units; LTI plants).
    allow_unstable : bool
        Simulate an unstable closed loop anyway (with a warning).
    scenario : str or None
        ``"wind-tunnel"`` or a scenario spec file: the load, precision and seed.
    wind : bool
        With ``scenario``: Group 2 (wind) or Group 1 (no load).

    Examples
    --------
    >>> SimulateOptions(run=SimulationOptions(noise_std=0.01, seed=3), duration=2.0).run.seed
    3
    """

    run: SimulationOptions = SimulationOptions()
    actuator: str | None = None
    disturbance: str | None = None
    duration: float | None = None
    y0: float | None = None
    allow_unstable: bool = False
    scenario: str | None = None
    wind: bool = True


@dataclass(frozen=True)
class ReportOptions:
    """The options of ``atbmw report`` besides its runs, controllers, plants and output.

    Attributes
    ----------
    title : str
    labels : dict or list of str
        Controller names, ``KEY=TEXT`` (:mod:`atbmw_tool.reports.naming`).
    specs : list of str
        Gates ``METRIC OP NUMBER`` (``"nrte<=6"``) the summary judges each row against.
    wind_tunnel, sweep : Path, optional
        A ``wind-tunnel`` paper stage directory and a sweep directory, each a section.
    identified : list of Path
        Identified model specs, for the identification section.
    self_contained : bool
        Embed the figures in ``report.html`` as data URIs.
    jobs : int, optional
        Processes drawing the figures (default: the cores available, at most 4; 1 draws here).
    actuator : str, optional
        A strut of the wing runs: its columns also get the per-actuator section.
    wing_sweep : Path, optional
        An ``atbmw wing sweep`` directory: the coupling-study section.

    Examples
    --------
    >>> ReportOptions(specs=["nrte<=6"]).title
    'atbmw report'
    """

    title: str = "atbmw report"
    labels: object = ()
    specs: tuple = ()
    wind_tunnel: object = None
    sweep: object = None
    identified: tuple = ()
    self_contained: bool = False
    jobs: int | None = None
    actuator: str | None = None
    wing_sweep: object = None


@dataclass(frozen=True)
class SweepOptions:
    """The options of ``atbmw sweep`` besides its controller, plant and output directory.

    Attributes
    ----------
    seed : int
        Plant ``i`` is drawn from ``SeedSequence([seed, i])``.
    reference : str
        As ``atbmw simulate -r``: a built-in reference or a log ``FILE[:COLUMN]``.
    n : int, optional
        Number of plants (with ``plants``: the population's size by default).
    perturb : tuple of str
        ``NAME=±P%`` perturbations; exactly one of ``perturb``, ``from_identification`` and
        ``plants`` gives the population.
    distribution : {"uniform", "normal"}
        Uniform over ``±P%``, or normal with ``P`` as 3 sigma (truncated there).
    from_identification : bool
        Sample the identification block's parameter covariance, truncated at
        ``sigma_limit`` sigma.
    sigma_limit : float
    plants : path, optional
        A model spec or a directory of them: the population itself.
    extra_lag, delay : str, optional
        ``MIN:MAX`` [s]: a first-order lag, a delay (Padé) at each plant's input.
    actuator : str, optional
        B, L, M, N or O (a high-lift reference).
    duration : float, optional
        Seconds.
    disturbance : str, optional
        An expression of ``t`` (input units), or ``FILE.parquet:COLUMN``.
    u_limits : (lo, hi), optional
        Actuator saturation (input units).
    quantization : float, optional
        Sensor resolution (output units).
    noise_std : float
        Sensor noise standard deviation (output units).
    specs : tuple of str
        Gates ``METRIC OP NUMBER`` the summary reports a yield for.
    margins : bool
        Also the margins of each plant's sampled loop and the small-gain margin.
    dt : float, optional
        Controller sample time [s] (default: the spec's).
    workers : int, optional
        Worker processes of the embedded cluster (default: one per core).
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running ``dask scheduler``.
    chunk : int, optional
        Plants per task (default 1000).
    resume : bool
        Continue the sweep in the output directory from its part files.

    Examples
    --------
    >>> SweepOptions(seed=1, reference="step", perturb=("a22=±20%",), n=200).distribution
    'uniform'
    """

    seed: int
    reference: str
    n: int | None = None
    perturb: tuple = ()
    distribution: str = "uniform"
    from_identification: bool = False
    sigma_limit: float = 3.0
    plants: object = None
    extra_lag: str | None = None
    delay: str | None = None
    actuator: str | None = None
    duration: float | None = None
    disturbance: str | None = None
    u_limits: tuple | None = None
    quantization: float | None = None
    noise_std: float = 0.0
    specs: tuple = ()
    margins: bool = False
    dt: float | None = None
    workers: int | None = None
    scheduler: str | None = None
    chunk: int | None = None
    resume: bool = False


@dataclass(frozen=True)
class WingSimulateOptions:
    """The options of ``atbmw wing simulate`` (:func:`atbmw_tool.workflows.wing.wing_simulate_file`).

    Attributes
    ----------
    coupling : float
        The factor ``alpha`` on the passive members' and the skin's stiffness (0: none).
    duration : float or None
        Run length in s (None: the references' own, which must then agree).
    u_limits : dict of str -> (lo, hi)
        Per strut, overrides of the saturation the wing spec gives (input units).
    noise_std : float
        Sensor noise std on every stroke (mm); ``seed`` draws it (one stream per strut).
    seed : int or None
    allow_unstable : bool
        Simulate an unstable linear loop anyway (with a warning).

    Examples
    --------
    >>> WingSimulateOptions(coupling=2.0, u_limits={"B": (-10, 10)}).u_limits
    {'B': (-10.0, 10.0)}
    """

    coupling: float = 1.0
    duration: float | None = None
    u_limits: dict = field(default_factory=dict)
    noise_std: float = 0.0
    seed: int | None = None
    allow_unstable: bool = False

    def __post_init__(self):
        import math

        if not (isinstance(self.coupling, (int, float)) and math.isfinite(self.coupling)
                and self.coupling >= 0):
            raise SimulationError(f"must be a finite number >= 0, got {self.coupling}",
                                  field="--coupling")
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise SimulationError(f"must be positive, got {self.duration}", field="--duration")
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise SimulationError(f"must be >= 0, got {self.noise_std}", field="--noise-std")
        limits = {name: check_u_limits(lim, field=f"--u-limits {name}")
                  for name, lim in self.u_limits.items()}
        object.__setattr__(self, "u_limits", limits)
