"""The wind-tunnel scenario of the paper's Section V, in simulation.

The paper measured the prototype in a wind tunnel (20 m/s, 8 deg angle of attack) and prints
no load model. This module states one, every number a field of :class:`WindTunnelScenario`
(defaults and reasoning in ``configs/wind_tunnel.yaml`` and the README):

* **Plant.** Each actuator's Category II model (the caller passes it).
* **Aerodynamic load**, an input disturbance the controller does not measure, evaluated before
  the run as a quasi-steady function of the references (thin-airfoil theory):

  ``C_L(t) = a alpha + 2 a h(t) / c``,  ``h(t) = h_morph m(t) + h_flap(t)``,

  with lift slope ``a`` (2 pi /rad), ``alpha`` the angle of attack, ``c`` the chord, ``m(t)`` the
  commanded morphing fraction (Case 1: the mean over the five actuators of ``r_j(t) / r_j,peak``;
  Case 2: ``r_B(t) / 6 mm``), ``h_morph`` the camber change of the full high-lift shape and
  ``h_flap(t)`` the trailing-edge camber of N and O flapping in Case 2 (the mean of their
  references ``A_flap sin(2 pi f_flap t)``). Strut ``j`` carries ``share_j`` of the section's lift
  ``q S C_L`` (``q = rho V^2 / 2``, ``S = c b``), converted to volts at the input channel by the
  actuator's force constant (N/V), against extension, and faded in over ``wind_ramp_s``:

  ``d_j(t) = -share_j q S C_L(t) ramp(t) / force_per_volt``  [V].

* **Positioning precision.** The measured position is quantized to ``precision_mm`` on a grid
  whose offset ``c_k`` from the wing's zero is drawn uniformly in ``[-q/2, q/2)`` for every run
  (the actuator is re-homed before each run only to within its precision), with white dither
  noise of ``noise_std_mm`` (``q / sqrt(12)``) before the quantizer.
* **Seeds.** ``run_seed = base_seed + 100 i_actuator + 10 i_test + repeat`` (``i`` the index in
  :data:`ACTUATORS` and :data:`TESTS`); Groups 1 and 2 of one repeat share it, so a zero load
  gives Group 2 = Group 1 exactly.

Signals are 1-D arrays over time (s), positions in mm, loads in V.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..errors import SimulationError
from .engine import SimResult, SimulationOptions, simulate
from .references import case2, high_lift, min_jerk_profile

__all__ = ["ACTUATORS", "TESTS", "CASES", "WindTunnelScenario", "scenario_from_dict",
           "wind_reference", "morphing_fraction", "lift_coefficient", "aerodynamic_load",
           "run_seed", "grid_offset", "simulate_wind_tunnel"]

#: The prototype's active struts (paper Fig. 1).
ACTUATORS = ("B", "L", "M", "N", "O")
#: Tests A (UIE-LQG of Table II), B (UIE-LQG of Table V), C (PID of Table VI).
TESTS = ("A", "B", "C")
#: Case 1 (the high-lift morphing of Fig. 3) and Case 2 (B out to 6 mm and back, N and O flap).
CASES = ("high-lift", "case2")
#: Peak extension of B in Case 2 (mm): the morphing fraction's denominator.
CASE2_PEAK_MM = 6.0


def _number(name: str, value, *, minimum: float | None = None, positive: bool = False) -> float:
    """``value`` as a finite float, or a SimulationError naming the field."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SimulationError(f"{name} must be a number, got {value!r}", field=name)
    v = float(value)
    if not math.isfinite(v):
        raise SimulationError(f"{name} must be finite, got {v}", field=name)
    if positive and v <= 0:
        raise SimulationError(f"{name} must be positive, got {v:g}", field=name)
    if minimum is not None and v < minimum:
        raise SimulationError(f"{name} must be at least {minimum:g}, got {v:g}", field=name)
    return v


@dataclass(frozen=True)
class WindTunnelScenario:
    """Every assumed number of the wind-tunnel scenario (SI unless the name says mm).

    Parameters
    ----------
    wind_speed : float
        Free-stream speed in m/s (Group 2: 20 m/s; 0 gives no load).
    angle_of_attack_deg : float
        Angle of attack in degrees (8).
    air_density : float
        kg/m^3 (1.204, air at 20 deg C: the paper's "room temperature").
    chord : float
        Chord of the wing section in m (0.591, paper Section II).
    span : float
        Span of the wing section in m (0.150, paper Section II).
    lift_slope : float
        Section lift slope in 1/rad (2 pi, thin-airfoil theory).
    camber_change_mm : float
        Camber change of the full high-lift shape in mm (8: B's largest extension).
    flap_amplitude_mm : float
        Amplitude ``A`` of the Case 2 flapping of N and O, ``A sin(2 pi f t)``, in mm (2).
    flap_frequency_hz : float
        Frequency ``f`` of that flapping in Hz (0.1).
    strut_share : mapping of str to float
        Share of the section's lift each active strut carries (0.2 each).
    force_per_volt : float
        Actuator force constant in N/V (50 N stall at 12 V).
    wind_ramp_s : float
        The load fades in (minimum-jerk) over this many seconds from t = 0.
    precision_mm : float
        Positioning precision (quantization step) in mm; 0: no quantization.
    noise_std_mm : float
        White dither noise before the quantizer, in mm (``precision_mm / sqrt(12)``, the standard
        deviation of a position error uniform over one step).
    base_seed : int
        Offset of [run_seed][atbmw_tool.run_seed].

    Examples
    --------
    >>> s = WindTunnelScenario()
    >>> round(s.dynamic_pressure, 1), round(s.area, 5)
    (240.8, 0.08865)
    >>> WindTunnelScenario(precision_mm=-0.1)
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.SimulationError: precision_mm: precision_mm must be at least 0, got -0.1
    """

    wind_speed: float = 20.0
    angle_of_attack_deg: float = 8.0
    air_density: float = 1.204
    chord: float = 0.591
    span: float = 0.150
    lift_slope: float = 2.0 * math.pi
    camber_change_mm: float = 8.0
    flap_amplitude_mm: float = 2.0
    flap_frequency_hz: float = 0.1
    strut_share: Mapping[str, float] = field(default_factory=lambda: {a: 0.2 for a in ACTUATORS})
    force_per_volt: float = 50.0 / 12.0
    wind_ramp_s: float = 2.0
    precision_mm: float = 0.1
    noise_std_mm: float = 0.1 / math.sqrt(12.0)
    base_seed: int = 16000

    def __post_init__(self):
        checks = {"wind_speed": {"minimum": 0.0}, "angle_of_attack_deg": {},
                  "air_density": {"positive": True}, "chord": {"positive": True},
                  "span": {"positive": True}, "lift_slope": {"minimum": 0.0},
                  "camber_change_mm": {}, "flap_amplitude_mm": {"minimum": 0.0},
                  "flap_frequency_hz": {"minimum": 0.0}, "force_per_volt": {"positive": True},
                  "wind_ramp_s": {"minimum": 0.0}, "precision_mm": {"minimum": 0.0},
                  "noise_std_mm": {"minimum": 0.0}}
        for name, kw in checks.items():
            object.__setattr__(self, name, _number(name, getattr(self, name), **kw))
        if isinstance(self.base_seed, bool) or not isinstance(self.base_seed, (int, np.integer)) \
                or self.base_seed < 0:
            raise SimulationError(f"base_seed must be a non-negative integer, got {self.base_seed!r}",
                                  field="base_seed")
        if not isinstance(self.strut_share, Mapping):
            raise SimulationError("strut_share must map actuators to numbers", field="strut_share")
        shares = {}
        for key, value in self.strut_share.items():
            if key not in ACTUATORS:
                raise SimulationError(f"unknown actuator {key!r}", field=f"strut_share.{key}",
                                      hint=f"one of {', '.join(ACTUATORS)}")
            shares[key] = _number(f"strut_share.{key}", value, minimum=0.0)
        object.__setattr__(self, "strut_share", shares)

    @property
    def dynamic_pressure(self) -> float:
        """``q = rho V^2 / 2`` in Pa."""
        return 0.5 * self.air_density * self.wind_speed ** 2

    @property
    def area(self) -> float:
        """Planform area of the wing section, ``chord * span`` in m^2."""
        return self.chord * self.span

    def replace(self, **changes) -> "WindTunnelScenario":
        """A copy with ``changes`` (validated again)."""
        return dataclasses.replace(self, **changes)


def scenario_from_dict(data: Mapping) -> WindTunnelScenario:
    """A :class:`WindTunnelScenario` from a spec's mapping (``kind`` and ``description`` ignored).

    Parameters
    ----------
    data : mapping
        Field names of :class:`WindTunnelScenario`; missing ones keep their defaults.

    Returns
    -------
    WindTunnelScenario

    Examples
    --------
    >>> scenario_from_dict({"kind": "wind_tunnel_scenario", "wind_speed": 10}).wind_speed
    10.0
    >>> scenario_from_dict({"wind_sped": 10})
    Traceback (most recent call last):
    ...
    atbmw_tool.errors.SimulationError: wind_sped: unknown key (the keys are wind_speed, ...)
    """
    if not isinstance(data, Mapping):
        raise SimulationError("a wind-tunnel scenario spec must be a mapping")
    names = [f.name for f in dataclasses.fields(WindTunnelScenario)]
    kwargs = {}
    for key, value in data.items():
        if key in ("kind", "description", "schema_version"):
            continue
        if key not in names:
            raise SimulationError("unknown key", field=str(key), hint=f"the keys are {names[0]}, ...")
        kwargs[key] = value
    return WindTunnelScenario(**kwargs)


def _check_actuator(actuator: str) -> str:
    if actuator not in ACTUATORS:
        raise SimulationError(f"unknown actuator {actuator!r} in the wind-tunnel scenario",
                              field="actuator", hint=f"one of {', '.join(ACTUATORS)}")
    return actuator


def _check_case(case: str) -> str:
    if case not in CASES:
        raise SimulationError(f"the wind-tunnel scenario has no reference {case!r}",
                              field="reference", hint=f"one of {', '.join(CASES)}")
    return case


def wind_reference(case: str, actuator: str, t, scenario: WindTunnelScenario | None = None
                   ) -> np.ndarray:
    """The reference of ``actuator`` in ``case`` (mm).

    Case 1 (``high-lift``) is the Fig. 4 reconstruction of
    ``atbmw_tool.simulation.references.high_lift``. In Case 2 (``case2``) B follows
    ``3 (1 + sin(pi t/15 - pi/2))``, N and O flap as ``A_flap sin(2 pi f_flap t)``, L and M hold 0.

    Parameters
    ----------
    case : {"high-lift", "case2"}
        Case 1 (high-lift) or Case 2 (the flapping of N and O).
    actuator : {"B", "L", "M", "N", "O"}
        The strut whose reference is returned.
    t : (N,) array
        Time in s.
    scenario : WindTunnelScenario, optional
        The flapping amplitude and frequency (defaults otherwise).

    Returns
    -------
    (N,) array

    Examples
    --------
    >>> import numpy as np
    >>> wind_reference("case2", "N", np.array([0.0, 2.5])).round(3)
    array([0., 2.])
    """
    case, actuator = _check_case(case), _check_actuator(actuator)
    t = np.asarray(t, dtype=float)
    if case == "high-lift":
        return high_lift(t, actuator)
    s = scenario or WindTunnelScenario()
    if actuator == "B":
        return case2(t)
    if actuator in ("N", "O"):
        return s.flap_amplitude_mm * np.sin(2.0 * np.pi * s.flap_frequency_hz * t)
    return np.zeros_like(t)


def morphing_fraction(case: str, t) -> np.ndarray:
    """Commanded morphing fraction ``m(t)`` in [0, 1] (1: the full high-lift shape).

    Case 1: the mean over the five actuators of ``r_j(t) / r_j,peak`` (``r_j,peak`` the signed
    extreme of ``r_j``). Case 2: ``r_B(t) / 6 mm``.

    Parameters
    ----------
    case : {"high-lift", "case2"}
    t : (N,) array

    Returns
    -------
    (N,) array

    Examples
    --------
    >>> import numpy as np
    >>> morphing_fraction("case2", np.array([0.0, 15.0]))
    array([0., 1.])
    """
    case = _check_case(case)
    t = np.asarray(t, dtype=float)
    if case == "case2":
        return case2(t) / CASE2_PEAK_MM
    full = np.linspace(0.0, 60.0, 6001)  # peaks of the whole 60 s pattern, whatever t covers
    m = np.zeros_like(t)
    for a in ACTUATORS:
        ref = high_lift(full, a)
        peak = ref[np.argmax(np.abs(ref))]
        m += high_lift(t, a) / peak
    return m / len(ACTUATORS)


def lift_coefficient(scenario: WindTunnelScenario, case: str, t) -> np.ndarray:
    """Quasi-steady section lift coefficient ``C_L(t) = a alpha + 2 a h(t) / c``.

    Parameters
    ----------
    scenario : WindTunnelScenario
    case : {"high-lift", "case2"}
    t : (N,) array

    Returns
    -------
    (N,) array

    Examples
    --------
    >>> import numpy as np
    >>> float(lift_coefficient(WindTunnelScenario(), "case2", np.array([0.0]))[0].round(3))
    0.877
    """
    s = scenario
    t = np.asarray(t, dtype=float)
    camber_mm = s.camber_change_mm * morphing_fraction(case, t)
    if case == "case2":
        camber_mm = camber_mm + 0.5 * (wind_reference(case, "N", t, s) + wind_reference(case, "O", t, s))
    alpha = math.radians(s.angle_of_attack_deg)
    return s.lift_slope * alpha + 2.0 * s.lift_slope * (camber_mm * 1e-3) / s.chord


def aerodynamic_load(scenario: WindTunnelScenario, case: str, actuator: str, t) -> np.ndarray:
    """Input-equivalent aerodynamic load on ``actuator`` (V), zero without wind.

    ``d(t) = -share q S C_L(t) ramp(t) / force_per_volt``, ``ramp`` a minimum-jerk fade-in from
    0 to 1 over ``wind_ramp_s``.

    Parameters
    ----------
    scenario : WindTunnelScenario
        The wind speed, geometry, lift slope, strut shares and force constant of the load.
    case : {"high-lift", "case2"}
        The wing motion that sets the lift: Case 1 (high-lift) or Case 2 (flapping).
    actuator : {"B", "L", "M", "N", "O"}
        The strut whose share of the lift is returned.
    t : (N,) array
        Time in s.

    Returns
    -------
    (N,) array

    Examples
    --------
    >>> import numpy as np
    >>> s = WindTunnelScenario()
    >>> float(aerodynamic_load(s, "case2", "B", np.array([15.0]))[0].round(3))
    -1.073
    >>> float(aerodynamic_load(s.replace(wind_speed=0), "case2", "B", np.array([15.0]))[0])
    0.0
    """
    s = scenario
    _check_actuator(actuator)
    t = np.asarray(t, dtype=float)
    share = s.strut_share.get(actuator, 0.0)
    if s.wind_speed == 0.0 or share == 0.0:
        return np.zeros_like(t)
    if s.wind_ramp_s > 0:
        ramp = min_jerk_profile(t, ((0.0, s.wind_ramp_s, 1.0),))
    else:
        ramp = np.ones_like(t)
    force = share * s.dynamic_pressure * s.area * lift_coefficient(s, case, t) * ramp
    return -force / s.force_per_volt


def run_seed(scenario: WindTunnelScenario, actuator: str, test: str, repeat: int) -> int:
    """``base_seed + 100 i_actuator + 10 i_test + repeat``: the seed of one run (both groups).

    Parameters
    ----------
    scenario : WindTunnelScenario
        Its ``base_seed`` is the offset.
    actuator : {"B", "L", "M", "N", "O"}
        The actuator, ``i_actuator`` its index in this order (0 to 4).
    test : {"A", "B", "C"}
        The test, ``i_test`` its index in this order (0 to 2).
    repeat : int
        0 to 9.

    Returns
    -------
    int

    Examples
    --------
    >>> run_seed(WindTunnelScenario(), "L", "C", 3)
    16123
    """
    _check_actuator(actuator)
    if test not in TESTS:
        raise SimulationError(f"unknown test {test!r}", field="test", hint="A, B or C")
    if not (isinstance(repeat, (int, np.integer)) and 0 <= repeat <= 9):
        raise SimulationError(f"repeat must be an integer 0..9, got {repeat!r}", field="repeat")
    return int(scenario.base_seed + 100 * ACTUATORS.index(actuator) + 10 * TESTS.index(test) + repeat)


def grid_offset(scenario: WindTunnelScenario, seed: int) -> float:
    """Offset of the quantization grid for the run ``seed``, uniform in ``[-q/2, q/2)`` mm.

    Parameters
    ----------
    scenario : WindTunnelScenario
    seed : int

    Returns
    -------
    float

    Examples
    --------
    >>> s = WindTunnelScenario()
    >>> abs(grid_offset(s, 1)) < 0.05, grid_offset(s, 1) == grid_offset(s, 1)
    (True, True)
    """
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(2)[0])
    return float(scenario.precision_mm * (rng.random() - 0.5))


def _noise_seed(seed: int) -> int:
    return int(np.random.SeedSequence(int(seed)).spawn(2)[1].generate_state(1)[0])


#: The run options of :func:`simulate_wind_tunnel` by default: 1 ms, no saturation.
WIND_TUNNEL_RUN = SimulationOptions(dt=1e-3)


def simulate_wind_tunnel(controller, plant, t, r, *, load=None,
                         scenario: WindTunnelScenario | None = None, seed: int = 0,
                         options: SimulationOptions = WIND_TUNNEL_RUN) -> SimResult:
    """One run: ``controller`` on ``plant`` under ``load`` with the scenario's positioning precision.

    The quantizer's grid is shifted by ``grid_offset`` (``y_meas = c + q round((y - c)/q)``,
    after white dither noise of ``noise_std_mm`` seeded from ``seed``). The shift is realized
    through the public ``atbmw_tool.simulation.engine.simulate`` by running the loop in
    coordinates moved by ``-c`` (plant output offset and reference) and moving the logged
    ``r``, ``y`` and ``y_meas`` back, so the result is in the wing's coordinates.

    Parameters
    ----------
    controller : UieLqgController or PidController
        The controller under test, run at ``options.dt``.
    plant : StateSpaceModel
        The actual plant (Category II model), continuous-time LTI.
    t : (N,) array
        Time (s), a uniform grid of step ``options.dt``.
    r : (N,) array
        Reference (mm) at the samples of ``t``.
    load : (N,) array, optional
        Input disturbance (V), e.g. from [aerodynamic_load][atbmw_tool.aerodynamic_load];
        none by default.
    scenario : WindTunnelScenario, optional
        Precision, dither and seeds (defaults otherwise).
    seed : int
        The run's seed ([run_seed][atbmw_tool.run_seed]); equal seeds give equal offsets and noise.
    options : SimulationOptions
        The run's ``dt`` (controller sample time in s, 1 ms by default), ``u_limits``
        (actuator saturation in V, none by default) and the rest of
        [at.simulate][atbmw_tool.simulate]'s
        options except the three the scenario sets: ``quantization`` (its precision),
        ``noise_std`` (its dither) and ``seed`` (from ``seed``).

    Returns
    -------
    SimResult
        ``info`` also records ``grid_offset`` (mm) and ``run_seed``.

    Examples
    --------
    >>> import numpy as np
    >>> from atbmw_tool.models import StateSpaceModel
    >>> from atbmw_tool.synthesis.pid import PidController
    >>> plant = StateSpaceModel(A=[[0, 1], [0, -15]], B=[[0], [11]], C=[[1, 0]], D=[[0]])
    >>> t = np.arange(0, 1.0, 1e-3)
    >>> res = simulate_wind_tunnel(PidController(K_P=10, K_I=1, K_D=0, N=10), plant, t, 2 + 0 * t,
    ...                            seed=3)
    >>> c = res.info["grid_offset"]
    >>> bool(np.allclose(np.round((res.y_meas - c) / 0.1), (res.y_meas - c) / 0.1))
    True
    """
    s = scenario or WindTunnelScenario()
    if not hasattr(plant, "replace") or not hasattr(plant, "y0"):
        raise SimulationError("the wind-tunnel scenario takes an LTI plant (a state_space model, "
                              "e.g. the actuator's Category II model)", field="plant")
    c = grid_offset(s, seed) if s.precision_mm > 0 else 0.0
    t = np.asarray(t, dtype=float)
    r = np.asarray(r, dtype=float)
    run = dataclasses.replace(options, quantization=s.precision_mm if s.precision_mm > 0 else None,
                              noise_std=s.noise_std_mm, seed=_noise_seed(seed))
    res = simulate(controller, plant.replace(y0=plant.y0 - c), t, r - c, disturbance=load, options=run)
    return dataclasses.replace(res, r=res.r + c, y=res.y + c, y_meas=res.y_meas + c,
                               info={**res.info, "grid_offset": c, "run_seed": int(seed)})
