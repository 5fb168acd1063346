"""Nonlinear pneumatic cylinder of the paper's Section IV, and its linearization.

The paper simulates "a typical pneumatic cylinder" in "a commonly adopted form" (its
ref. [49], whose parameters it does not print): four states, rod position as the
output, a proportional valve with ``u_p1 = u_p0``, ``u_p2 = -u_p0`` (one command
driving both chambers oppositely), linearized at half stroke, zero velocity and
``3.3e5 Pa`` in both chambers. This module implements that form:

* Rod: ``M x'' = P_a A_a - P_b A_b - P_atm A_r - beta x' - F_L`` (``A_r = A_a - A_b``).
* Chambers, polytropic mass-flow law (Richer & Hurmuzlu 2000, with one polytropic
  index for charging and discharging and a uniform temperature)::

      P_a' = k R T mdot_a / V_a - k P_a A_a x' / V_a,   V_a = V_a0 + A_a x
      P_b' = k R T mdot_b / V_b + k P_b A_b x' / V_b,   V_b = V_b0 + A_b (L - x)

* Valve: 5/3 proportional spool valve. For ``u > 0`` chamber a is connected to supply
  and b to exhaust, for ``u < 0`` the reverse. Each of the four metering paths is an
  ISO 6358 / Sanville (1971) orifice (choked below the critical pressure ratio ``b``,
  the elliptic law above) whose effective area grows with the spool opening, the
  usual valve form of servo-pneumatic position control (e.g. Wang et al. 1999,
  Bone & Ning 2007).

Modelling choices (all documented at the fields of :class:`PneumaticParameters`):

* **Null leakage.** With a zero-leakage closed-centre valve the chambers are sealed at
  ``u = 0``, so ``A`` of the linearization has a double eigenvalue at 0 of geometric
  multiplicity 2 (position and one pressure combination) and no single input can
  control it: the UIE-LQG design (Assumption 1) would be impossible. Real
  proportional spool valves are slightly underlapped and leak at null; that leakage
  gives the pressures a (slow) stable pole. The opening of each path is the smooth
  ramp ``(s + sqrt(s^2 + 4 l^2)) / 2`` of the normalized command ``s = u / 10 V``,
  i.e. ``max(s, 0)`` away from null and the leakage fraction ``l`` at null.
  The exhaust-side leakage is a parameter; the supply-side leakage is sized so that
  the null flows balance at ``p0 = 3.3e5 Pa``, which makes the paper's initial
  pressure the valve's null pressure for any supply pressure.
* **Equilibrium.** A single-rod cylinder with ``P_a = P_b`` is pushed by
  ``(P - P_atm) A_r``, so the paper's initial state would not be an equilibrium. The
  default is a double-rod (through-rod) cylinder, ``A_a = A_b``, where it is one.
  With ``double_rod=False`` the linearization is taken at that state anyway (the
  constant term ``f(x0) != 0`` is dropped).
* **Controllability.** At mid stroke with equal dead volumes the cylinder is symmetric
  and the common-mode pressure ``P_a + P_b`` is neither controllable nor observable;
  the defaults therefore use unequal dead volumes (different tube lengths from the
  valve to the two ports), as on a real installation. The mode stays weakly
  controllable: its slow pole (-1.2024 1/s) nearly cancels the zero (-1.2028 1/s),
  and the PBH margin is ~4e-9 (relative), some 40x the design check's 1e-10.
* The orifice law's ``sqrt(1 - P_down/P_up)`` is regularised as
  ``x / (x^2 + d^2)^(1/4)`` (a smooth root as in Modelica.Fluid's ``regRoot``) in a
  band ``d`` of pressure ratio, so the flow is smooth through ``P_up = P_down``.
* Hard stops: :meth:`PneumaticCylinder.step` clips the position to ``[0, L]`` and
  zeroes the velocity into the stop after every sub-step.

References
----------
E. Richer, Y. Hurmuzlu, "A high performance pneumatic force actuator system: Part I -
Nonlinear mathematical model", ASME J. Dyn. Syst. Meas. Control 122(3), 2000.
J. L. Sanville, "A new method of specifying the flow capacity of pneumatic fluid
power valves", 2nd Int. Fluid Power Symposium, BHRA, 1971; ISO 6358 (flow rate
characteristics of pneumatic components).
G. M. Bone, S. Ning, "Experimental comparison of position tracking control algorithms
for pneumatic cylinder actuators", IEEE/ASME Trans. Mechatronics 12(5), 2007.
J. Wang, J. Pu, P. Moore, "Accurate position control of servo pneumatic actuator
systems: an application to food packaging", Control Eng. Practice 7(6), 1999.
H. E. Merritt, "Hydraulic Control Systems", Wiley, 1967 (underlapped spool valves).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import ClassVar

import math

import numpy as np

from ..errors import SimulationError, SimulationFailure
from ..models import Signal, StateSpaceModel

__all__ = ["PneumaticParameters", "PneumaticCylinder", "LINEAR_STATE_SCALE",
           "LINEAR_STATE_UNITS"]

#: Ratio of specific heats of air, used by the (isentropic) orifice law only.
GAMMA_AIR = 1.4

#: Linearized states are ``diag(LINEAR_STATE_SCALE) @ x_SI``: mm, mm/s, bar, bar.
LINEAR_STATE_SCALE = (1e3, 1e3, 1e-5, 1e-5)
LINEAR_STATE_UNITS = ("mm", "mm/s", "bar", "bar")

# Central-difference step of the linearization: relative, with a floor per scaled state
# (mm, mm/s, bar, bar) and for the input (V). f is affine in v, so a large v step is exact
# and keeps the cancellation of the ~200 m/s^2 pressure forces out of the result.
_FD_STEP = 1e-6
_FD_FLOOR = (1.0, 100.0, 1.0, 1.0)
_FD_FLOOR_U = 1.0


@dataclass(frozen=True)
class PneumaticParameters:
    """Physical parameters of the cylinder and its valve (SI units).

    Typical values for a 32 mm bore ISO 15552 cylinder driven by a 1/8" proportional
    valve; the paper's ref. [49] parameters are not published in the paper.

    Attributes
    ----------
    bore : float
        Piston diameter [m]. 0.032 (ISO 15552 bore size).
    rod_diameter : float
        Piston-rod diameter [m]. 0.012 (the ISO 15552 rod for a 32 mm bore).
    double_rod : bool
        Through-rod cylinder (``A_a = A_b``), so equal pressures are an equilibrium.
        True by default; False gives a single-rod cylinder (``A_a`` = full bore area).
    stroke : float
        Stroke ``L`` [m]. 0.150 (the paper's 150 mm).
    mass : float
        Moving mass (piston, rod, load) [kg]. 1.0 (a typical 1-2 kg laboratory
        payload; assumed).
    viscous_friction : float
        Viscous friction coefficient ``beta`` [N s/m]. 50 (assumed, the usual order
        for small cylinders; gives the air-spring mode a damping ratio of ~0.3).
    supply_pressure : float
        Absolute supply pressure ``P_s`` [Pa]. 7e5 (6 bar gauge shop air).
    atmospheric_pressure : float
        Absolute exhaust pressure ``P_atm`` [Pa]. 1.013e5.
    null_pressure : float
        Chamber pressure at valve null ``p0`` [Pa]: the supply-side leakage is sized
        so both chambers rest there at ``u = 0``. 3.3e5 (the paper's linearization
        pressure).
    temperature : float
        Air temperature ``T`` [K], supply and chambers. 293.
    gas_constant : float
        Specific gas constant of air ``R`` [J/(kg K)]. 287.
    polytropic_index : float
        ``k`` of the chamber process: 1.4 adiabatic (default), 1.0 isothermal
        (Richer & Hurmuzlu 2000 discuss the range between).
    dead_volume_a, dead_volume_b : float
        Dead volumes ``V_a0``, ``V_b0`` of the chambers incl. ports and tubing [m^3].
        5e-6 (port and cushion, valve mounted at port a) and 3e-5 (the same plus
        ~2 m of 4 mm bore tubing to port b). Unequal so that the common-mode pressure
        is controllable at mid stroke; it stays weakly so (a slow pole almost
        cancelled by a zero), which is the physics of a near-symmetric cylinder.
    valve_max_area : float
        Effective orifice area of one metering path fully open (10 V) [m^2]. 1e-5
        (10 mm^2, the order of 1/8" proportional spool valves; about 0.33 m/s of
        rod speed per volt here).
    valve_leakage : float
        Exhaust-path leakage area at null as a fraction of ``valve_max_area``. 0.03
        (a few percent for underlapped spool valves); it sets the slow pressure pole
        (about -1.2 1/s here). 0 gives a closed-centre,
        leak-free valve (chambers sealed at ``u = 0``; its linearization is not
        controllable).
    max_voltage : float
        Valve command limit [V]; commands are clipped to ``±max_voltage``. 10.
    critical_pressure_ratio : float
        ISO 6358 critical pressure ratio ``b``. 0.528 (the isentropic value for air,
        as in Richer & Hurmuzlu 2000).
    root_band : float
        Regularisation band ``d`` of the orifice law in pressure ratio. 0.01 (keeps
        the flow smooth through ``P_up = P_down``; fixed-step RK4 with the default
        1e-4 s sub-steps is far inside its stability limit).
    """

    bore: float = 0.032
    rod_diameter: float = 0.012
    double_rod: bool = True
    stroke: float = 0.150
    mass: float = 1.0
    viscous_friction: float = 50.0
    supply_pressure: float = 7.0e5
    atmospheric_pressure: float = 1.013e5
    null_pressure: float = 3.3e5
    temperature: float = 293.0
    gas_constant: float = 287.0
    polytropic_index: float = 1.4
    dead_volume_a: float = 5e-6
    dead_volume_b: float = 3e-5
    valve_max_area: float = 1e-5
    valve_leakage: float = 0.03
    max_voltage: float = 10.0
    critical_pressure_ratio: float = 0.528
    root_band: float = 0.01

    def validate(self) -> "PneumaticParameters":
        """Raise :class:`~atbmw_tool.errors.SimulationError` naming the first bad field.

        Returns
        -------
        PneumaticParameters
            ``self``, for chaining.
        """
        for f in fields(self):
            val = getattr(self, f.name)
            if f.name == "double_rod":
                if not isinstance(val, (bool, np.bool_)):
                    self._fail(f.name, f"must be True or False, got {val!r}")
                continue
            if isinstance(val, bool) or not isinstance(val, (int, float, np.floating, np.integer)):
                self._fail(f.name, f"must be a number, got {val!r}")
            if not np.isfinite(val):
                self._fail(f.name, f"must be finite, got {val}")
            if f.name == "valve_leakage":
                if not 0 <= val < 1:
                    self._fail(f.name, f"must be a fraction in [0, 1), got {val}")
            elif val <= 0:
                self._fail(f.name, f"must be > 0, got {val}")
        if self.rod_diameter >= self.bore:
            self._fail("rod_diameter", f"must be smaller than the bore ({self.bore} m), "
                       f"got {self.rod_diameter}")
        if self.supply_pressure <= self.atmospheric_pressure:
            self._fail("supply_pressure", f"must exceed the atmospheric pressure "
                       f"({self.atmospheric_pressure} Pa), got {self.supply_pressure}")
        if not self.atmospheric_pressure < self.null_pressure < self.supply_pressure:
            self._fail("null_pressure", f"must lie between atmosphere and supply, "
                       f"got {self.null_pressure}")
        if not 1.0 <= self.polytropic_index <= GAMMA_AIR:
            self._fail("polytropic_index", f"must be in [1, {GAMMA_AIR}], "
                       f"got {self.polytropic_index}")
        if not self.critical_pressure_ratio < 1:
            self._fail("critical_pressure_ratio", f"must be in (0, 1), "
                       f"got {self.critical_pressure_ratio}")
        if not self.root_band < 0.1:
            self._fail("root_band", f"must be small (< 0.1), got {self.root_band}")
        return self

    @staticmethod
    def _fail(name: str, what: str):
        raise SimulationError(f"pneumatic parameter {name} {what}", field=name,
                              hint="see PneumaticParameters for units and typical values")

    @property
    def areas(self) -> tuple[float, float]:
        """Piston areas ``(A_a, A_b)`` [m^2] on the cap (a) and rod (b) sides."""
        full = np.pi / 4 * self.bore ** 2
        annulus = np.pi / 4 * (self.bore ** 2 - self.rod_diameter ** 2)
        return (annulus if self.double_rod else full), annulus


@dataclass(frozen=True)
class PneumaticCylinder:
    """The nonlinear cylinder-and-valve plant (see the module docstring).

    State ``x = (x, v, p_a, p_b)`` in SI units (m, m/s, Pa, Pa), position measured from
    the cap-end stop; input ``u`` [V]; load force ``F_L`` [N], positive pushing the
    rod in (towards ``x = 0``); output rod position [mm].

    Parameters
    ----------
    params : PneumaticParameters
        Validated on construction.
    """

    params: PneumaticParameters = field(default_factory=PneumaticParameters)
    rest_position_mm: float = 75.0

    n_states: ClassVar[int] = 4
    state_names: ClassVar[tuple[str, ...]] = ("x", "v", "p_a", "p_b")
    state_units: ClassVar[tuple[str, ...]] = ("m", "m/s", "Pa", "Pa")
    input_unit: ClassVar[str] = "V"
    output_unit: ClassVar[str] = "mm"
    force_unit: ClassVar[str] = "N"

    def __post_init__(self):
        p = self.params.validate()
        A_a, A_b = p.areas
        # Choked mass flux per unit area and upstream pressure, C1 / sqrt(T) [s/m].
        k_flow = np.sqrt(GAMMA_AIR / p.gas_constant
                         * (2 / (GAMMA_AIR + 1)) ** ((GAMMA_AIR + 1) / (GAMMA_AIR - 1))
                         / p.temperature)
        object.__setattr__(self, "_A", (A_a, A_b, A_a - A_b))
        object.__setattr__(self, "_k_flow", float(k_flow))
        # Supply-side null leakage that balances the exhaust-side one at p0.
        p0 = np.float64(p.null_pressure)
        ratio = (self._orifice(p0, p.atmospheric_pressure, 1.0)
                 / self._orifice(p.supply_pressure, p0, 1.0))
        object.__setattr__(self, "_leak_supply", float(p.valve_leakage * ratio))

    # --- physics -------------------------------------------------------------------

    def _orifice(self, p1, p2, area):
        """Mass flow [kg/s] from ``p1`` to ``p2`` (signed) through effective ``area``.

        ISO 6358: ``area * C1/sqrt(T) * P_up * phi(r)`` with ``phi = 1`` for
        ``r = P_down/P_up <= b`` and ``sqrt(1 - ((r - b)/(1 - b))^2)`` above it, written
        as ``sqrt((1 - r)(1 + r - 2b)) / (1 - b)`` with the first root regularised.
        """
        p = self.params
        b, d = p.critical_pressure_ratio, p.root_band
        p_up = np.maximum(p1, p2)
        x = (p1 - p2) / p_up                 # signed, |x| = 1 - r
        r = 1.0 - np.abs(x)
        # Smooth signed root, normalised to be exact at r = b (continuous choke point).
        norm = ((1 - b) ** 2 + d * d) ** 0.25 / np.sqrt(1 - b)
        root = norm * x / (x * x + d * d) ** 0.25
        sub = root * np.sqrt(np.maximum(1 + r - 2 * b, 0.0)) / (1 - b)
        phi = np.where(r <= b, np.sign(x), sub)
        return area * self._k_flow * p_up * phi

    def _mass_flows(self, u, p_a, p_b):
        """Mass flows into chambers a and b [kg/s] for command ``u`` [V]."""
        p = self.params
        s = np.clip(u, -p.max_voltage, p.max_voltage) / p.max_voltage

        def opening(s, leak):
            # Smooth max(s, 0) that equals `leak` at null (underlapped spool).
            return 0.5 * (s + np.sqrt(s * s + 4 * leak * leak))

        A_max, l_s, l_e = p.valve_max_area, self._leak_supply, p.valve_leakage
        P_s, P_atm = p.supply_pressure, p.atmospheric_pressure
        m_a = (self._orifice(P_s, p_a, A_max * opening(s, l_s))
               - self._orifice(p_a, P_atm, A_max * opening(-s, l_e)))
        m_b = (self._orifice(P_s, p_b, A_max * opening(-s, l_s))
               - self._orifice(p_b, P_atm, A_max * opening(s, l_e)))
        return m_a, m_b

    def _batch(self, x, *signals):
        x = np.asarray(x, dtype=float)
        if x.ndim not in (1, 2) or x.shape[-1] != 4:
            raise SimulationError(f"state must have shape (4,) or (n_batch, 4), got {x.shape}",
                                  field="x")
        try:
            out = [np.broadcast_to(np.asarray(s, dtype=float), x.shape[:-1]) for s in signals]
        except ValueError:
            raise SimulationError(
                f"u and force must be scalars or match the batch of {x.shape[0]} states",
                field="u") from None
        return x, out

    def derivatives(self, x, u, force) -> np.ndarray:
        """Time derivative of the state.

        Parameters
        ----------
        x : (4,) or (n_batch, 4) array
            State(s) in SI units.
        u : float or (n_batch,) array
            Valve command [V], clipped to ``±max_voltage``.
        force : float or (n_batch,) array
            External load force ``F_L`` [N].

        Returns
        -------
        (4,) or (n_batch, 4) array
            ``(v, a, p_a', p_b')`` in m/s, m/s^2, Pa/s, Pa/s; same shape as ``x``.
        """
        x, (u, force) = self._batch(x, u, force)
        p = self.params
        A_a, A_b, A_r = self._A
        pos, vel, p_a, p_b = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
        V_a = p.dead_volume_a + A_a * pos
        V_b = p.dead_volume_b + A_b * (p.stroke - pos)
        m_a, m_b = self._mass_flows(u, p_a, p_b)
        acc = (p_a * A_a - p_b * A_b - p.atmospheric_pressure * A_r
               - p.viscous_friction * vel - force) / p.mass
        k, RT = p.polytropic_index, p.gas_constant * p.temperature
        dp_a = k / V_a * (RT * m_a - p_a * A_a * vel)
        dp_b = k / V_b * (RT * m_b + p_b * A_b * vel)
        return np.stack([vel, acc, dp_a, dp_b], axis=-1)

    def kernel_parameters(self) -> np.ndarray:
        """The constants of the compiled kernel's cylinder model, as one float array.

        Order (SI units): ``A_a, A_b, A_r, b, d, C1/sqrt(T), root norm, max_voltage,
        valve_max_area, supply leakage, exhaust leakage, P_s, P_atm, V_a0, V_b0, stroke,
        beta, mass, k, R T`` -- read by :func:`atbmw_tool.simulation.plant_kernels.pneumatic_step`.

        Returns
        -------
        (20,) array

        Examples
        --------
        >>> P = PneumaticCylinder().kernel_parameters()
        >>> P.shape, float(P[15])
        ((20,), 0.15)
        """
        p = self.params
        A_a, A_b, A_r = self._A
        b, d = p.critical_pressure_ratio, p.root_band
        norm = ((1 - b) ** 2 + d * d) ** 0.25 / math.sqrt(1 - b)
        return np.array([A_a, A_b, A_r, b, d, self._k_flow, norm, p.max_voltage,
                         p.valve_max_area, self._leak_supply, p.valve_leakage, p.supply_pressure,
                         p.atmospheric_pressure, p.dead_volume_a, p.dead_volume_b, p.stroke,
                         p.viscous_friction, p.mass, p.polytropic_index,
                         p.gas_constant * p.temperature], dtype=float)

    def step(self, x, u, force, dt, substeps: int = 10) -> np.ndarray:
        """Advance the state by ``dt`` seconds with ``u`` and ``force`` held (ZOH).

        Classical fixed-step RK4 with ``substeps`` steps of ``dt / substeps``; after each
        the position is clipped to ``[0, L]`` and the velocity into a stop zeroed.

        Parameters
        ----------
        x : (4,) or (n_batch, 4) array
        u, force : float or (n_batch,) array
            Valve command [V] and load force [N].
        dt : float
            Sample time [s].
        substeps : int
            RK4 steps per sample; keep ``dt / substeps`` at or below ~1e-4 s.

        Returns
        -------
        (4,) or (n_batch, 4) array
            The new state (a new array).

        Raises
        ------
        SimulationError
            On a bad ``dt``/``substeps`` or when the integration produced non-finite values.
        """
        if not (np.isfinite(dt) and dt > 0):
            raise SimulationError(f"dt must be a positive number of seconds, got {dt}", field="dt")
        if int(substeps) != substeps or substeps < 1:
            raise SimulationError(f"substeps must be a positive integer, got {substeps}",
                                  field="substeps")
        # Each state by the compiled RK4 of the closed-loop kernel (numba imported only here).
        from .plant_kernels import pneumatic_step

        x, (u, force) = self._batch(x, u, force)
        rows, P = np.array(np.atleast_2d(x), dtype=float), self.kernel_parameters()
        for row, u_i, f_i in zip(rows, np.atleast_1d(u), np.atleast_1d(force)):
            if not pneumatic_step(row, float(u_i), float(f_i), float(dt), int(substeps), P):
                raise SimulationFailure("the pneumatic cylinder integration blew up (non-finite "
                                        "state)", field="dt", hint="use a smaller dt or more substeps")
        return rows if x.ndim == 2 else rows[0]

    # --- states and outputs --------------------------------------------------------

    def initial_state(self, position_mm: float | None = None) -> np.ndarray:
        """Rest state at ``position_mm`` (default ``rest_position_mm``), chambers at ``null_pressure``.

        Returns
        -------
        (4,) array
            ``(x [m], 0, p0, p0)``.
        """
        L_mm = self.params.stroke * 1e3
        position_mm = self.rest_position_mm if position_mm is None else position_mm
        if not (np.isfinite(position_mm) and 0 <= position_mm <= L_mm):
            raise SimulationError(f"position must lie in the stroke [0, {L_mm:g}] mm, "
                                  f"got {position_mm}", field="position_mm")
        p0 = self.params.null_pressure
        return np.array([position_mm * 1e-3, 0.0, p0, p0])

    def output(self, x):
        """Rod position [mm] from the cap-end stop: a float for ``(4,)``, ``(n_batch,)`` else."""
        x, _ = self._batch(x)
        y = 1e3 * x[..., 0]
        return float(y) if y.ndim == 0 else y

    def check_state(self, x) -> str | None:
        """``None`` if the state is physical, else a message on the first problem.

        Checked: finite values, rod inside the stroke ``[0, L]``, pressures within
        ``[0.99 P_atm, 1.01 P_s]``. Accepts ``(4,)`` or ``(n_batch, 4)``.
        """
        x, _ = self._batch(x)
        rows = np.atleast_2d(x)
        p = self.params
        where = (lambda i: "") if x.ndim == 1 else (lambda i: f"state {i}: ")
        lo, hi = 0.99 * p.atmospheric_pressure, 1.01 * p.supply_pressure
        for i, (pos, _vel, p_a, p_b) in enumerate(rows):
            if not np.all(np.isfinite(rows[i])):
                return f"{where(i)}non-finite state {rows[i].tolist()}"
            if not 0 <= pos <= p.stroke:
                return (f"{where(i)}rod at {pos * 1e3:.4g} mm is outside the stroke "
                        f"[0, {p.stroke * 1e3:g}] mm")
            for name, val in (("p_a", p_a), ("p_b", p_b)):
                if not lo <= val <= hi:
                    return (f"{where(i)}{name} = {val:.6g} Pa is outside "
                            f"[{lo:.6g}, {hi:.6g}] Pa (atmosphere to supply)")
        return None

    # --- linearization -------------------------------------------------------------

    def linearize(self, x0=None, u0: float = 0.0, force0: float = 0.0) -> StateSpaceModel:
        """Continuous-time linearization from the valve command to the rod position.

        States are scaled so the Riccati equations stay well conditioned:
        ``z = diag(LINEAR_STATE_SCALE) x`` = (position [mm], velocity [mm/s],
        ``p_a`` [bar], ``p_b`` [bar]); input [V]; output [mm]. The model is in
        deviations: ``dz' = A dz + B du``, ``dy = C dz`` with ``dz = z - z0``.
        The Jacobians are central differences with a relative step of 1e-6 in the
        scaled units (floors 1 mm, 100 mm/s, 1 bar, 1 V; all 10 evaluations in one
        batched call). Away from an
        equilibrium (e.g. a single-rod cylinder at equal pressures) the constant
        term ``f(x0, u0, force0)`` is dropped.

        Parameters
        ----------
        x0 : (4,) array, optional
            Operating state in SI units; :meth:`initial_state` (half stroke) by default.
        u0 : float
            Operating valve command [V], strictly inside ``±max_voltage``.
        force0 : float
            Operating load force [N].

        Returns
        -------
        StateSpaceModel
            ``A (4, 4)``, ``B (4, 1)``, ``C = [[1, 0, 0, 0]]`` (1, 4), ``D = 0``.
        """
        x0 = self.initial_state() if x0 is None else np.asarray(x0, dtype=float)
        if x0.shape != (4,) or not np.all(np.isfinite(x0)):
            raise SimulationError(f"x0 must be a finite state of shape (4,), got {x0!r}",
                                  field="x0")
        if not abs(u0) < self.params.max_voltage:
            raise SimulationError(f"u0 must lie strictly inside ±{self.params.max_voltage} V "
                                  f"(the valve saturates there), got {u0}", field="u0")
        S = np.asarray(LINEAR_STATE_SCALE)
        z0 = S * x0
        hz = _FD_STEP * np.maximum(np.abs(z0), _FD_FLOOR)
        hu = _FD_STEP * max(abs(u0), _FD_FLOOR_U)
        # Rows: z0 +/- hz_i e_i (8), then u0 +/- hu (2).
        Z = np.tile(z0, (10, 1))
        U = np.full(10, float(u0))
        for i in range(4):
            Z[2 * i, i] += hz[i]
            Z[2 * i + 1, i] -= hz[i]
        U[8], U[9] = u0 + hu, u0 - hu
        F = S * self.derivatives(Z / S, U, force0)
        A = np.column_stack([(F[2 * i] - F[2 * i + 1]) / (2 * hz[i]) for i in range(4)])
        B = ((F[8] - F[9]) / (2 * hu))[:, None]
        # Deviation model: it maps u - u0 to y - y0 around the operating point.
        return StateSpaceModel(A=A, B=B, C=[[1.0, 0.0, 0.0, 0.0]], name="pneumatic_cylinder",
                               input=Signal("u", "V"), output=Signal("y", "mm"),
                               u0=float(u0), y0=float(self.output(x0)))
