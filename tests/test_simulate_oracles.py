"""Every compiled kernel path of ``simulate`` / ``simulate_batch`` against an independent oracle.

The oracles use none of the simulation package's code. Plants are discretized by
``scipy.linalg.expm`` of the block matrix ``[[A, B], [0, 0]] h`` (ZOH, built here); the
controllers run as the per-sample equations their documentation states, written out from their gains (``UieLqgController.as_lti`` and ``PidController.as_lti``
docstrings, docs/saturation.md section 2), not from ``as_lti``; saturation, anti-windup,
quantization and noise follow docs/saturation.md, docs/simulate.md and the engine's
docstring; the nonlinear plants are integrated by ``scipy.integrate.solve_ivp`` (DOP853, rtol
1e-10) with the input held over each sample. Public attributes (matrices, gains, parameters)
are all the oracles read from the package.

=======================================  =========================================================
kernel path (simulate / simulate_batch)  oracle
=======================================  =========================================================
LTI sampled loop (``info["path"] ==      :func:`sampled_loop` + :class:`ExpmPlant`, for the Table
"linear"``): UIE-LQG, LQG, PIDF on B     II UIE-LQG of B, its LQG and a ``tune_pid`` PIDF; the
Cat II                                   UIE-LQG also by ``scipy.signal.dlsim`` of the loop closed
                                         from ``to_control(dt)`` and ``cont2discrete`` of the plant
saturation with anti-windup              :func:`sampled_loop` with ``aw = u_s - u`` into the
                                         observer (``u_c + aw``) and the integrator (``K_aw =
                                         1/K_r``), or the PID's back-calculation ``1/Tt``; the
                                         UIE-LQG case around an operating point (offsets)
quantization, seeded noise               :func:`sampled_loop`: ``y_meas = q rint((y + n) / q)``,
                                         ``n = default_rng(seed).standard_normal(N) * noise_std``
bumpless start (``y0=``)                 :func:`sampled_loop` from the plant's rest state and the
                                         controller's documented rest state
friction plant (``friction=Friction``)   :func:`sampled_loop` + :class:`FrictionOde`: DOP853 of
                                         ``x' = A x + B (u - u0 + d - F(C A x))``
pneumatic cylinder                       :func:`sampled_loop` + :class:`PneumaticOde`: DOP853 of
                                         the module docstring's equations written out here
                                         (checked against ``PneumaticCylinder.derivatives``)
continuous mode, exact (closed-loop      :func:`continuous_closed_loop`: the continuous controller
form)                                    equations closed with the plant, ``expm`` with r, d and
                                         the seeded noise held over each sample
continuous mode with limits (substeps)   :func:`sampled_loop` at ``dt / substeps`` with r and d
                                         held over the whole sample
batch of LTI plants                      :func:`sampled_loop` per member, metrics from their
                                         definitions (:func:`run_metrics`), UIE-LQG and PIDF
batch of friction plants                 the same with :class:`FrictionOde` (DOP853)
=======================================  =========================================================

Tolerances: the largest deviation over a record relative to the oracle's range of the signal.

* LTI loops (sampled, exact continuous, sub-stepped continuous, batch): ``1e-9``. Both sides
  are exact discretizations; what is left is rounding accumulated over 1-2 thousand samples
  (measured: at most 5e-13).
* ODE plants: ``1e-6`` for the output, the measured output, the observer states and the
  plant states. The kernel integrates by fixed-step RK4: 10 sub-steps per sample for the
  cylinder, the sub-steps of :func:`atbmw_tool.friction.friction_substeps` for friction,
  whose documented accuracy is 1e-6 of the position's range; DOP853 at rtol 1e-10 is
  converged far below that (rtol 1e-12 moves it by 1e-12). The controller's outputs are
  held to 1e-6 of their range plus ``|g| 1e-6 range(y)``, ``g`` their direct term ``d/dy``
  (:func:`output_feedthrough`, 52 V/mm for B's UIE): the output's admitted deviation reaches
  them at once, amplified by ``g``. Of the friction plant's states only the position (its
  output) is compared: the rule's accuracy is stated for it, and the velocity's deviation
  relative to its range is several times the position's (measured 4e-6).
  Measured: cylinder 8e-10 (the UIE estimate), friction 2.7e-7 (y), 9.7e-7 (d_e_hat).
* batch metrics: the tolerance of the traces they are made from; counts
  (``saturated_fraction``) and verdicts (``wound_up``, ``stable``) exactly.

Each case also asserts that it exercises what it claims (the limits are reached, the quantizer
acts, the noise arrives, friction and anti-windup change the run by far more than the
tolerance, the batch has members that wind up and members that do not).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.signal import cont2discrete, dlsim

import atbmw_tool as at
from atbmw_tool.friction import Friction
from atbmw_tool.simulation.engine import SimulationOptions, StartState, simulate, simulate_batch
from atbmw_tool.simulation.pneumatic import PneumaticCylinder

from .conftest import PAPER, ROOT

DT = 1e-3
#: Sampled LTI loops: both sides exact, rounding only (relative to the signal's range).
LINEAR_TOL = 1e-9
#: Fixed-step RK4 of the kernel against DOP853 at rtol 1e-10 (relative to the range).
ODE_TOL = 1e-6
#: DOP853's tolerances for the nonlinear plants.
ODE_RTOL = 1e-10


# ======================================================================= the oracles

def zoh_matrices(A, B, h):
    """``(exp(A h), int_0^h exp(A s) ds B)`` by ``scipy.linalg.expm`` of the block matrix."""
    A, B = np.atleast_2d(np.asarray(A, dtype=float)), np.asarray(B, dtype=float)
    B = B.reshape(A.shape[0], -1)
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * h)
    return E[:n, :n], E[:n, n:]


class SampledUieLqg:
    """The UIE-LQG (or, with ``K_d = 0``, LQG) servo as its documented sampled equations.

    Per sample, with ``e_y = y - C x_hat`` (``r`` and ``y`` relative to the nominal model's
    operating point)::

        d_e_hat = C_f x_f + K_d e_y,   u_c = -K_x x_hat - K_w x_w + K_r r,   u = u_c - d_e_hat
        x_hat  <- Ad x_hat + Bd (u_c + aw) + Gamma L e_y
        x_w    <- x_w + h ((r - y) + K_aw aw),       K_aw = 1 / K_r when K_r K_w < 0, else 0
        x_f    <- Phi_f x_f + G_f d_e_hat

    ``Ad, Bd`` the ZOH of the nominal model, ``Gamma = int_0^h exp(A s) ds``, ``Phi_f, G_f``
    the ZOH of the UIE filter (``UieLqgController.as_lti`` and docs/saturation.md section 2).
    """

    def __init__(self, ctrl, h):
        m, g, f = ctrl.nominal_model, ctrl.gains, ctrl.filter
        n = m.n_states
        self.h = h
        self.Ad, Bd = zoh_matrices(m.A, m.B, h)
        self.Bd = Bd[:, 0]
        _, Gamma = zoh_matrices(m.A, np.eye(n), h)
        self.Ld = Gamma @ np.asarray(g.L)[:, 0]
        self.C = np.asarray(m.C)[0]
        self.K_x, self.K_w = np.asarray(g.K_x)[0], float(g.K_w[0, 0])
        self.K_r, self.K_d = float(g.K_r[0, 0]), float(g.K_d[0, 0])
        self.K_aw = 1.0 / self.K_r if (ctrl.anti_windup and self.K_r * self.K_w < 0) else 0.0
        self.use_aw = bool(ctrl.anti_windup)
        self.Phi, Gf = zoh_matrices(f.A_f, f.B_f, h)
        self.Gf, self.C_f = Gf[:, 0], np.asarray(f.C_f)[0]
        self.x_hat, self.x_w, self.x_f = np.zeros(n), 0.0, np.zeros(f.order)

    def output(self, r, y):
        """``(u, u_c, d_e_hat)`` of the present sample."""
        self._e_y = y - self.C @ self.x_hat
        self._d = (self.C_f @ self.x_f + self.K_d * self._e_y) if self.K_d else 0.0
        self._u_c = -self.K_x @ self.x_hat - self.K_w * self.x_w + self.K_r * r
        return self._u_c - self._d, self._u_c, self._d

    def update(self, r, y, aw):
        aw = aw if self.use_aw else 0.0
        self.x_hat = self.Ad @ self.x_hat + self.Bd * (self._u_c + aw) + self.Ld * self._e_y
        self.x_w = self.x_w + self.h * ((r - y) + self.K_aw * aw)
        if self.K_d:
            self.x_f = self.Phi @ self.x_f + self.Gf * self._d

    def observer_state(self):
        return self.x_hat.copy()

    def start_at_rest(self, ctrl, y_start, u_start):
        """The bumpless start of docs/saturation.md section 6 for ``r = y = y_start`` held
        (both relative to the nominal operating point) and the applied input ``u_start``:
        the observer at the nominal model's equilibrium for ``y_start`` (input ``u_eq``),
        ``x_w`` such that ``u_c = u_eq``, and the UIE estimate ``d_e_hat = u_c - u_start``
        (a first-order filter at rest: ``x_f = d_e_hat``)."""
        self.x_hat, u_eq = rest_state(ctrl.nominal_model, y_start)
        self.x_w = (self.K_r * y_start - self.K_x @ self.x_hat - u_eq) / self.K_w
        assert self.x_f.size == 1 and self.C_f[0] == 1.0
        self.x_f = np.array([u_eq - u_start])


class SampledPid:
    """The 2-DOF PIDF as its documented equations, each state's exact ZOH written out::

        u    = x_i + K_D N (c r - y - x_d) + K_P (b r - y)
        x_i <- x_i + h (K_I (r - y) + g_aw aw)
        x_d <- a x_d + (1 - a) (c r - y),   a = exp(-N h)

    ``g_aw = 1/Tt``, ``Tt = sqrt(Ti Td)`` (``Ti = K_P/K_I``, ``Td = K_D/K_P``), ``Tt = Ti`` for
    a PI or a negative ``K_D``, or the spec's ``aw_gain`` (docs/saturation.md section 2).
    """

    def __init__(self, pid, h):
        self.p, self.h = pid, h
        Ti = pid.K_P / pid.K_I if pid.K_I else math.inf
        Td = pid.K_D / pid.K_P if pid.K_P else math.nan
        if pid.aw_gain is not None:
            self.g_aw = pid.aw_gain
        elif not (math.isfinite(Ti) and Ti > 0):
            self.g_aw = 0.0
        else:
            self.g_aw = 1.0 / (math.sqrt(Ti * Td) if (pid.K_D and Td > 0) else Ti)
        self.a = math.exp(-pid.N * h) if pid.K_D else 0.0
        self.x_i, self.x_d = 0.0, 0.0

    def output(self, r, y):
        p = self.p
        u = self.x_i + p.K_P * (p.b * r - y)
        if p.K_D:
            u += p.K_D * p.N * (p.c * r - y - self.x_d)
        return u, u, 0.0

    def update(self, r, y, aw):
        p = self.p
        self.x_i += self.h * (p.K_I * (r - y) + self.g_aw * aw)
        if p.K_D:
            self.x_d = self.a * self.x_d + (1.0 - self.a) * (p.c * r - y)

    def observer_state(self):
        return None


def sampled_controller(ctrl, h):
    """The oracle of ``ctrl`` (a PidController or a UieLqgController) sampled at ``h``."""
    return SampledPid(ctrl, h) if ctrl.kind == "pid" else SampledUieLqg(ctrl, h)


def rest_state(model, y):
    """``(x, u)`` with ``A x + B u = 0`` and ``C x = y`` (deviation coordinates)."""
    A, B, C = (np.asarray(a, float) for a in (model.A, model.B, model.C))
    n = A.shape[0]
    M = np.block([[A, B], [C, np.zeros((1, 1))]])
    z = np.linalg.solve(M, np.r_[np.zeros(n), y])
    return z[:n], float(z[n])


class ExpmPlant:
    """An LTI plant held over ``h``: ``x <- Ad x + Bd (u - u0 + d)``, ``y = C x + y0``."""

    def __init__(self, model, h, x0=None):
        self.Ad, Bd = zoh_matrices(model.A, model.B, h)
        self.Bd, self.C = Bd[:, 0], np.asarray(model.C)[0]
        self.u0, self.y0 = model.u0, model.y0
        self.x = np.zeros(model.n_states) if x0 is None else np.array(x0, dtype=float)

    def output(self):
        return self.C @ self.x + self.y0

    def advance(self, u_s, d):
        self.x = self.Ad @ self.x + self.Bd * (u_s - self.u0 + d)


def friction_force(law, v):
    """``F(v)`` of atbmw_tool/friction.py's docstring, from the law's public coefficients::

        F(v) = (F_c + (F_s - F_c) exp(-(v / v_st)^2)) tanh(v / v_s) + F_v v + offset
    """
    g = law.coulomb
    if law.static is not None:
        g += (law.static - law.coulomb) * math.exp(-(v / law.stribeck_velocity) ** 2)
    out = law.viscous * v + law.offset
    if law.smoothing is not None:
        out += g * math.tanh(v / law.smoothing)
    return out


class FrictionOde:
    """``x' = A x + B (u - u0 + d - F(v))``, ``v = C A x``, the input held over each sample,
    integrated by DOP853."""

    def __init__(self, model, h, atol=1e-12):
        self.A, self.b = np.asarray(model.A, float), np.asarray(model.B, float)[:, 0]
        self.C = np.asarray(model.C, float)[0]
        self.cv = self.C @ self.A
        self.law, self.h, self.atol = model.friction, h, atol
        self.u0, self.y0 = model.u0, model.y0
        self.x = np.zeros(model.n_states)

    def output(self):
        return self.C @ self.x + self.y0

    def advance(self, u_s, d):
        w = u_s - self.u0 + d
        A, b, cv, law = self.A, self.b, self.cv, self.law
        rhs = ((lambda _, z: A @ z + b * (w - friction_force(law, cv @ z))) if law is not None
               else (lambda _, z: A @ z + b * w))
        sol = solve_ivp(rhs, (0.0, self.h), self.x, method="DOP853", rtol=ODE_RTOL,
                        atol=self.atol, t_eval=[self.h])
        assert sol.success, sol.message
        self.x = sol.y[:, -1]


class PneumaticOde:
    """The cylinder of atbmw_tool/simulation/pneumatic.py's module docstring, written out
    from its parameters, integrated by DOP853 with valve command and load force held.

    Rod ``M x'' = p_a A_a - p_b A_b - P_atm A_r - beta x' - F``; chambers
    ``p_a' = k/V_a (R T m_a - p_a A_a x')``, ``p_b' = k/V_b (R T m_b + p_b A_b x')`` with
    ``V_a = V_a0 + A_a x``, ``V_b = V_b0 + A_b (L - x)``; ISO 6358 orifices (choked below the
    critical ratio ``b``, the elliptic law above, its root regularised as
    ``x / (x^2 + d^2)^(1/4)`` and normalised to be continuous at the choke point); valve
    openings ``(s + sqrt(s^2 + 4 l^2)) / 2`` of ``s = clip(u, +-V_max) / V_max``, supply to a
    and b to exhaust for ``s > 0``; the supply-side null leakage balances the exhaust-side
    one at the null pressure. The output is the rod position in mm.
    """

    GAMMA = 1.4  # air

    def __init__(self, cylinder, h):
        p = cylinder.params
        self.p, self.h = p, h
        annulus = math.pi / 4 * (p.bore ** 2 - p.rod_diameter ** 2)
        self.A_a = annulus if p.double_rod else math.pi / 4 * p.bore ** 2
        self.A_b = annulus
        g = self.GAMMA
        self.k_flow = math.sqrt(g / p.gas_constant * (2 / (g + 1)) ** ((g + 1) / (g - 1))
                                / p.temperature)
        b, d = p.critical_pressure_ratio, p.root_band
        self.norm = ((1 - b) ** 2 + d * d) ** 0.25 / math.sqrt(1 - b)
        p0 = p.null_pressure
        self.leak_supply = p.valve_leakage * (self.orifice(p0, p.atmospheric_pressure, 1.0)
                                              / self.orifice(p.supply_pressure, p0, 1.0))
        self.x = np.array(cylinder.initial_state(), dtype=float)
        self.atol = np.array([1e-13, 1e-11, 1e-5, 1e-5])  # m, m/s, Pa, Pa

    def orifice(self, p1, p2, area):
        b, d = self.p.critical_pressure_ratio, self.p.root_band
        p_up = max(p1, p2)
        x = (p1 - p2) / p_up
        r = 1.0 - abs(x)
        if r <= b:
            phi = math.copysign(1.0, x) if x else 0.0
        else:
            root = self.norm * x / (x * x + d * d) ** 0.25
            phi = root * math.sqrt(max(1 + r - 2 * b, 0.0)) / (1 - b)
        return area * self.k_flow * p_up * phi

    def derivatives(self, z, u, force):
        p = self.p
        pos, vel, p_a, p_b = z
        s = min(max(u, -p.max_voltage), p.max_voltage) / p.max_voltage
        opening = lambda s, leak: 0.5 * (s + math.sqrt(s * s + 4 * leak * leak))  # noqa: E731
        A_max, P_s, P_atm = p.valve_max_area, p.supply_pressure, p.atmospheric_pressure
        l_s, l_e = self.leak_supply, p.valve_leakage
        m_a = (self.orifice(P_s, p_a, A_max * opening(s, l_s))
               - self.orifice(p_a, P_atm, A_max * opening(-s, l_e)))
        m_b = (self.orifice(P_s, p_b, A_max * opening(-s, l_s))
               - self.orifice(p_b, P_atm, A_max * opening(s, l_e)))
        V_a = p.dead_volume_a + self.A_a * pos
        V_b = p.dead_volume_b + self.A_b * (p.stroke - pos)
        acc = (p_a * self.A_a - p_b * self.A_b - P_atm * (self.A_a - self.A_b)
               - p.viscous_friction * vel - force) / p.mass
        k, RT = p.polytropic_index, p.gas_constant * p.temperature
        return np.array([vel, acc, k / V_a * (RT * m_a - p_a * self.A_a * vel),
                         k / V_b * (RT * m_b + p_b * self.A_b * vel)])

    def output(self):
        return 1e3 * self.x[0]

    def advance(self, u_s, force):
        sol = solve_ivp(lambda _, z: self.derivatives(z, u_s, force), (0.0, self.h), self.x,
                        method="DOP853", rtol=ODE_RTOL, atol=self.atol, t_eval=[self.h])
        assert sol.success, sol.message
        self.x = sol.y[:, -1]
        assert 0.0 < self.x[0] < self.p.stroke  # the hard stops are not part of these runs


def sampled_loop(ctrl, plant, r, *, d=None, noise=None, q=None, u_limits=None, h=DT,
                 fine=1, offsets=(0.0, 0.0)):
    """The closed loop sample by sample, as the engine's docstring states it.

    Per sample ``k`` (and sub-sample ``j < fine``, the controller and the plant at
    ``h = dt / fine`` with ``r_k``, ``d_k`` and ``n_k`` held): ``y = plant output``,
    ``y_meas = Q(y + n_k)``, the controller maps ``(r_k - y_c0, y_meas - y_c0)`` to ``u``
    (plus ``u_c0``), ``u_s = sat(u)``, the controller is updated with ``aw = u_s - u`` and the
    plant advanced by ``h`` with ``u_s`` and ``d_k`` held. ``offsets = (u_c0, y_c0)``: the
    operating point of the controller's nominal model. The signals are logged at ``j = 0``.

    Returns
    -------
    dict of arrays
        ``y, y_meas, u, u_c, d_e_hat, u_computed`` (N,), ``x_hat`` (N, n) or None and
        ``plant_states`` (N, n_p), each the value before the sample's update.
    """
    N = r.size
    d = np.zeros(N) if d is None else d
    noise = np.zeros(N) if noise is None else noise
    lo, hi = u_limits if u_limits is not None else (-math.inf, math.inf)
    u_c0, y_c0 = offsets
    out = {k: np.empty(N) for k in ("y", "y_meas", "u", "u_c", "d_e_hat", "u_computed")}
    xh, xp = [], []
    for i in range(N):
        for j in range(fine):
            y = plant.output()
            ym = y + noise[i]
            if q:
                ym = q * np.rint(ym / q)
            rk, ek = r[i] - y_c0, ym - y_c0
            u, u_c, de = ctrl.output(rk, ek)
            u, u_c = u + u_c0, u_c + u_c0
            u_s = min(max(u, lo), hi)
            if j == 0:
                for key, val in (("y", y), ("y_meas", ym), ("u", u_s), ("u_c", u_c),
                                 ("d_e_hat", de), ("u_computed", u)):
                    out[key][i] = val
                xh.append(ctrl.observer_state())
                xp.append(np.array(plant.x, dtype=float))
            ctrl.update(rk, ek, u_s - u)
            plant.advance(u_s, d[i])
    out["x_hat"] = None if xh[0] is None else np.array(xh)
    out["plant_states"] = np.array(xp)
    return out


def continuous_controller(ctrl):
    """``(Ac, Br, By, Cc, Dr, Dy)`` of the continuous controller equations without saturation
    (outputs u, u_c, d_e_hat; states ``[x_hat, x_w, x_f]``, or the PID's ``[x_i, x_d]``)."""
    if ctrl.kind == "pid":
        p, kdn = ctrl, ctrl.K_D * ctrl.N  # x_i' = K_I (r - y), x_d' = N (c r - y - x_d)
        assert p.K_I and p.K_D, "written for a PIDF with both states"
        Ac = np.array([[0.0, 0.0], [0.0, -p.N]])
        Br, By = np.array([p.K_I, p.N * p.c]), np.array([-p.K_I, -p.N])
        Cu = np.array([1.0, -kdn])
        Dr, Dy = p.K_P * p.b + kdn * p.c, -(p.K_P + kdn)
        Cc = np.vstack([Cu, Cu, np.zeros(2)])
        return Ac, Br, By, Cc, np.array([Dr, Dr, 0.0]), np.array([Dy, Dy, 0.0])
    m, g, f = ctrl.nominal_model, ctrl.gains, ctrl.filter
    A, B, C = (np.asarray(a, float) for a in (m.A, m.B, m.C))
    n, nf = m.n_states, f.order
    K_x, K_w, K_r, L, K_d = (np.asarray(a, float) for a in (g.K_x, g.K_w, g.K_r, g.L, g.K_d))
    A_f, B_f, C_f = (np.asarray(a, float) for a in (f.A_f, f.B_f, f.C_f))
    N = n + 1 + nf
    # u_c = -K_x x_hat - K_w x_w + K_r r;  d_e_hat = C_f x_f + K_d (y - C x_hat)
    uc_x = np.hstack([-K_x[0], -K_w[0], np.zeros(nf)])
    de_x = np.hstack([-(K_d @ C)[0], 0.0, C_f[0]])
    Ac, Br, By = np.zeros((N, N)), np.zeros(N), np.zeros(N)
    # x_hat' = A x_hat + B u_c + L (y - C x_hat)
    Ac[:n] = B @ uc_x[None, :]
    Ac[:n, :n] += A - L @ C
    Br[:n], By[:n] = B[:, 0] * K_r[0, 0], L[:, 0]
    Br[n], By[n] = 1.0, -1.0  # x_w' = r - y
    # x_f' = A_f x_f + B_f d_e_hat
    Ac[n + 1:] = B_f @ de_x[None, :]
    Ac[n + 1:, n + 1:] += A_f
    By[n + 1:] = B_f[:, 0] * K_d[0, 0]
    Cc = np.vstack([uc_x - de_x, uc_x, de_x])
    return (Ac, Br, By, Cc, np.array([K_r[0, 0], K_r[0, 0], 0.0]),
            np.array([-K_d[0, 0], 0.0, K_d[0, 0]]))


def continuous_closed_loop(ctrl, model, r, d, noise, h=DT):
    """The continuous controller closed with the continuous plant, inputs ``(r, d, n)``
    held over each sample and the loop discretized exactly (``scipy.linalg.expm``).

    ``x' = A x + B (u + d)``, ``y = C x``, the controller fed ``y + n``; outputs logged at the
    sample instants: ``y, u, u_c, d_e_hat`` and the controller's observer states.
    """
    Ac, Br, By, Cc, Dr, Dy = continuous_controller(ctrl)
    A, B, C = (np.asarray(a, float) for a in (model.A, model.B, model.C))
    n_p, n_k = A.shape[0], Ac.shape[0]
    # u = Cc[0] xc + Dr[0] r + Dy[0] (C x + n)
    Acl = np.block([[A + Dy[0] * B @ C, B @ Cc[0:1]], [np.outer(By, C[0]), Ac]])
    Bcl = np.column_stack([np.r_[B[:, 0] * Dr[0], Br], np.r_[B[:, 0], np.zeros(n_k)],
                           np.r_[B[:, 0] * Dy[0], By]])
    Ad, Bd = zoh_matrices(Acl, Bcl, h)
    z = np.zeros(n_p + n_k)
    logs = {k: np.empty(r.size) for k in ("y", "u", "u_c", "d_e_hat")}
    states = np.empty((r.size, n_p + n_k))
    for i in range(r.size):
        x, xc = z[:n_p], z[n_p:]
        y = C[0] @ x
        outs = Cc @ xc + Dr * r[i] + Dy * (y + noise[i])
        logs["y"][i], logs["u"][i], logs["u_c"][i], logs["d_e_hat"][i] = y, *outs
        states[i] = z
        z = Ad @ z + Bd @ np.array([r[i], d[i], noise[i]])
    logs["plant_states"], logs["controller_states"] = states[:, :n_p], states[:, n_p:]
    return logs


def run_metrics(y, r, u, u_computed, y_ref, dt=DT):
    """A batch member's metrics by their definitions (``BatchResult`` and docs/saturation.md
    section 4), from its traces."""
    e = y - r
    ae = np.abs(e)
    N = y.size
    sat = u != u_computed
    n_tail = max(1, int(N * 0.1))
    first = float(ae[np.argmax(sat)]) if sat.any() else None
    end = float(ae[-n_tail:].max())
    wound = first is not None and (np.mean(sat[-n_tail:]) >= 0.5
                                   or (end > first and end > 0.02 * ae.max()))
    return {"rms_error": math.sqrt(np.mean(e * e)), "max_error": float(ae.max()),
            "iae": float(ae.sum() * dt), "alpha_II": math.sqrt(np.mean((y - y_ref) ** 2)),
            "max_abs_u": float(np.abs(u).max()), "saturated_fraction": float(np.mean(sat)),
            "wound_up": bool(wound)}


def deviation(got, ref):
    """Largest ``|got - ref|`` relative to the range of ``ref``."""
    ref = np.asarray(ref, dtype=float)
    return float(np.max(np.abs(np.asarray(got, dtype=float) - ref)) / np.ptp(ref))


def assert_traces(run, ref, tol, *, channels=("y", "y_meas", "u", "u_c", "d_e_hat"),
                  feedthrough=None, plant_states=None):
    """Every channel of ``run`` against the oracle; returns the deviations (of each range).

    Channels in output units (``y``, ``y_meas``, ``x_hat``) and the plant states are held to
    ``tol`` of their range. The controller's outputs are held to ``tol`` of their range plus,
    for the ODE plants, ``|g| tol range(y)`` with ``g = feedthrough[channel]`` the channel's
    direct term ``d channel / dy`` (:func:`output_feedthrough`): an output deviation of
    ``tol range(y)``, what the kernel's integrator is accurate to, reaches such a channel at
    once, amplified by ``g``. ``plant_states``: the indices to compare (all by default).
    """
    devs = {}
    y_span = np.ptp(ref["y"])
    for ch in channels:
        want = ref[ch]
        if not np.ptp(want) > 0:  # a channel that stays 0 (a PID's d_e_hat): exactly
            np.testing.assert_array_equal(getattr(run, ch), want, err_msg=ch)
            continue
        err = float(np.max(np.abs(getattr(run, ch) - want)))
        allowed = tol * np.ptp(want) + abs((feedthrough or {}).get(ch, 0.0)) * tol * y_span
        devs[ch] = err / np.ptp(want)
        assert err <= allowed, (f"{ch}: deviation {devs[ch]:.3g} of the range, allowed "
                                f"{allowed / np.ptp(want):.3g}")
    if ref.get("x_hat") is not None:
        for i in range(ref["x_hat"].shape[1]):
            devs[f"x_hat_{i + 1}"] = dev = deviation(run.x_hat[:, i], ref["x_hat"][:, i])
            assert dev <= tol, f"x_hat_{i + 1}: deviation {dev:.3g} of the range"
    states = range(ref["plant_states"].shape[1]) if plant_states is None else plant_states
    for i in states:
        devs[f"state_{i}"] = dev = deviation(run.plant_states[:, i], ref["plant_states"][:, i])
        assert dev <= tol, f"plant state {i}: deviation {dev:.3g} of the range"
    return devs


def output_feedthrough(ctrl):
    """The direct terms ``d channel / dy`` of the controller's outputs, from its equations.

    UIE-LQG: ``d_e_hat = C_f x_f + K_d (y - C x_hat)`` and ``u = u_c - d_e_hat`` give ``K_d``
    and ``-K_d`` (``u_c`` has none); PIDF: ``u = u_c`` (before saturation) has
    ``-(K_P + K_D N)``.
    """
    if ctrl.kind == "pid":
        g = -(ctrl.K_P + ctrl.K_D * ctrl.N)
        return {"u": g, "u_c": g}
    K_d = float(ctrl.gains.K_d[0, 0])
    return {"u": -K_d, "d_e_hat": K_d}


# ======================================================================= the cases

def paper_model(name):
    """A model of the paper's Table I, e.g. ``B_catII``."""
    return at.load(PAPER / "models" / f"{name}.yaml")


@pytest.fixture(scope="module")
def designs():
    """The paper's Table II UIE-LQG of actuator B (Category I), its LQG, and a PIDF tuned on
    the same model by ``tune_pid``."""
    uie = at.design_uie_lqg(paper_model("B_catI"), at.load(PAPER / "configs" / "table_II_B.yaml"))
    pid = at.tune_pid(paper_model("B_catI")).controller
    assert uie.kind == "uie_lqg" and pid.K_I and pid.K_D and pid.N > 0
    return {"uie_lqg": uie, "lqg": uie.without_uie(), "pid": pid}


def tracking_reference(T=2.0, step=5.0, amplitude=1.5, t_sine=1.0):
    """``(t, r, d)``: a ``step`` mm at 0.1 s with a 3 Hz sine of ``amplitude`` mm on top from
    ``t_sine``, and an input disturbance ``0.3 sin(7 t)`` V, over ``T`` s.

    The Table II design of B asks 93 V for the 5 mm step and +-19 V for the sine; the
    saturated cases use :func:`small_reference`, 19 V and +-6 V.
    """
    t = np.arange(int(round(T / DT))) * DT
    r = np.where(t >= 0.1, step, 0.0) + np.where(
        t >= t_sine, amplitude * np.sin(2 * np.pi * 3 * (t - t_sine)), 0.0)
    return t, r, 0.3 * np.sin(7.0 * t)


def small_reference(T=1.5):
    """A 1 mm step at 0.1 s and a 0.4 mm, 3 Hz sine from 0.8 s (velocity reversals)."""
    return tracking_reference(T, step=1.0, amplitude=0.4, t_sine=0.8)


@pytest.mark.parametrize("kind", ["uie_lqg", "lqg", "pid"])
def test_lti_sampled_loop(designs, kind):
    """B Cat II, no saturation: the kernel's linear path against the written-out loop."""
    ctrl, plant = designs[kind], paper_model("B_catII")
    t, r, d = tracking_reference()
    run = simulate(ctrl, plant, t, r, disturbance=d)
    ref = sampled_loop(sampled_controller(ctrl, DT), ExpmPlant(plant, DT), r, d=d)
    assert run.info["path"] == "linear"
    assert_traces(run, ref, LINEAR_TOL)
    assert np.ptp(ref["y"]) > 5.0
    if kind == "uie_lqg":  # the mismatch of Cat II is absorbed by the UIE
        assert np.ptp(ref["d_e_hat"]) > 0.1 * np.ptp(ref["u"])


def test_lti_sampled_loop_by_dlsim(designs):
    """The same UIE-LQG run by ``scipy.signal.dlsim`` of the loop closed from the controller's
    documented ``to_control(dt)`` and ``cont2discrete`` of the plant."""
    ctrl, plant = designs["uie_lqg"], paper_model("B_catII")
    t, r, d = tracking_reference()
    run = simulate(ctrl, plant, t, r, disturbance=d)
    K = ctrl.to_control(DT)
    assert list(K.input_labels)[:2] == ["r", "y"]
    assert list(K.output_labels) == ["u", "u_c", "d_e_hat"]
    Ak, Bk, Ck, Dk = (np.asarray(a, float) for a in (K.A, K.B, K.C, K.D))
    Ap, Bp, Cp, _, _ = cont2discrete((plant.A, plant.B, plant.C, plant.D), DT, method="zoh")
    # states [x; xi], inputs (r, d); u = Ck xi + Dk_r r + Dk_y C x
    A = np.block([[Ap + Dk[0, 1] * Bp @ Cp, Bp @ Ck[0:1]], [np.outer(Bk[:, 1], Cp[0]), Ak]])
    B = np.block([[Dk[0, 0] * Bp, Bp], [Bk[:, 0:1], np.zeros((Ak.shape[0], 1))]])
    C = np.vstack([np.hstack([Cp, np.zeros((1, Ak.shape[0]))]),
                   np.hstack([Dk[:, 1:2] @ Cp, Ck])])
    D = np.vstack([np.zeros((1, 2)), np.column_stack([Dk[:, 0], np.zeros(3)])])
    _, out, _ = dlsim((A, B, C, D, DT), np.column_stack([r, d]))
    for col, ch in enumerate(("y", "u", "u_c", "d_e_hat")):
        dev = deviation(getattr(run, ch), out[:, col])
        assert dev <= LINEAR_TOL, f"{ch}: deviation {dev:.3g}"


def test_bumpless_start_at_rest(designs):
    """``y0=10``: the plant at its rest state at 10 mm, the controller started at rest there
    with the plant's holding input (docs/saturation.md section 6), then a 1 mm step."""
    ctrl, plant = designs["uie_lqg"], paper_model("B_catII")
    t = np.arange(1500) * DT
    r = np.where(t >= 0.5, 11.0, 10.0)
    run = simulate(ctrl, plant, t, r, start=StartState(y0=10.0))
    x_rest, u_hold = rest_state(plant, 10.0)
    oracle = SampledUieLqg(ctrl, DT)
    oracle.start_at_rest(ctrl, 10.0, u_hold)
    ref = sampled_loop(oracle, ExpmPlant(plant, DT, x0=x_rest), r)
    assert_traces(run, ref, LINEAR_TOL)
    assert run.info["u0"] == pytest.approx(u_hold, rel=1e-12)
    # at rest until the step: u holds the plant, the UIE carries the model's mismatch
    np.testing.assert_allclose(ref["u"][:500], u_hold, rtol=0, atol=1e-9 * abs(u_hold))
    assert abs(ref["d_e_hat"][0]) > 0.1 * abs(u_hold)


@pytest.fixture(scope="module")
def uie_at_operating_point():
    """The Table II design of B made on its Cat I model around ``(u0, y0) = (0.4 V, 3 mm)``,
    with the Cat II plant around the same point: the offsets of the deviation form are
    exercised with the saturation."""
    nominal = paper_model("B_catI").replace(u0=0.4, y0=3.0)
    ctrl = at.design_uie_lqg(nominal, at.load(PAPER / "configs" / "table_II_B.yaml"))
    return ctrl, paper_model("B_catII").replace(u0=0.4, y0=3.0)


def without_anti_windup(ctrl, plant, r, d, u_limits, offsets):
    """The oracle's saturated run with the anti-windup input ignored (``aw = 0``)."""
    oracle = sampled_controller(ctrl, DT)
    if isinstance(oracle, SampledUieLqg):
        oracle.use_aw = False
    else:
        oracle.g_aw = 0.0
    return sampled_loop(oracle, ExpmPlant(plant, DT), r, d=d, u_limits=u_limits, offsets=offsets)


@pytest.mark.parametrize("kind", ["uie_lqg", "pid"])
def test_saturated_loop_with_anti_windup(designs, uie_at_operating_point, kind):
    """Asymmetric limits that hold the input at a limit for a good part of the run."""
    t, r, d = tracking_reference()
    if kind == "uie_lqg":
        ctrl, plant = uie_at_operating_point
        r, limits, offsets = r + 3.0, (-15.0, 25.0), (0.4, 3.0)
    else:
        ctrl, plant = designs["pid"], paper_model("B_catII")
        limits, offsets = (-30.0, 40.0), (0.0, 0.0)
    run = simulate(ctrl, plant, t, r, disturbance=d, options=SimulationOptions(u_limits=limits))
    ref = sampled_loop(sampled_controller(ctrl, DT), ExpmPlant(plant, DT), r, d=d, u_limits=limits,
                       offsets=offsets)
    assert run.info["path"] == "loop"
    assert_traces(run, ref, LINEAR_TOL)
    sat = ref["u"] != ref["u_computed"]
    assert 0.02 < np.mean(sat) < 0.5
    assert ref["u"].max() == limits[1] and ref["u"].min() == limits[0]
    # the anti-windup term changes the run by far more than the tolerance
    plain = without_anti_windup(ctrl, plant, r, d, limits, offsets)
    assert deviation(plain["y"], ref["y"]) > 1e3 * LINEAR_TOL


@pytest.mark.parametrize("q, noise_std, seed", [(0.1, 0.0, None), (0.1, 0.02, 7), (None, 0.02, 3)])
def test_quantized_measurement_and_seeded_noise(designs, q, noise_std, seed):
    """``y_meas = q rint((y + n) / q)``, ``n = default_rng(seed).standard_normal(N) * std``."""
    ctrl, plant = designs["uie_lqg"], paper_model("B_catII")
    t, r, d = tracking_reference()
    run = simulate(ctrl, plant, t, r, disturbance=d, options=SimulationOptions(quantization=q, noise_std=noise_std, seed=seed))
    noise = (np.random.default_rng(seed).standard_normal(t.size) * noise_std if noise_std
             else None)
    ref = sampled_loop(sampled_controller(ctrl, DT), ExpmPlant(plant, DT), r, d=d, noise=noise,
                       q=q)
    assert_traces(run, ref, LINEAR_TOL)
    if q:
        steps = ref["y_meas"] / q
        np.testing.assert_allclose(steps, np.round(steps), rtol=0, atol=1e-9)
        assert np.max(np.abs(ref["y_meas"] - ref["y"] - (0 if noise is None else noise))) > 0.3 * q
    if noise_std:  # the noise reaches the loop
        assert np.std(ref["y_meas"] - ref["y"]) > 0.5 * noise_std


FRICTION_LAW = Friction(coulomb=0.4, viscous=0.003, offset=0.05, smoothing=0.1, static=0.5,
                        stribeck_velocity=2.0)


def test_friction_plant_against_dop853(designs):
    """B Cat II with Coulomb, Stribeck, viscous and offset friction at its input, saturated."""
    ctrl, linear = designs["uie_lqg"], paper_model("B_catII")
    plant = linear.replace(friction=FRICTION_LAW)
    t, r, d = small_reference(1.5)
    limits = (-8.0, 8.0)
    run = simulate(ctrl, plant, t, r, disturbance=d, options=SimulationOptions(u_limits=limits))
    ref = sampled_loop(sampled_controller(ctrl, DT), FrictionOde(plant, DT), r, d=d,
                       u_limits=limits)
    # The documented accuracy of the kernel's RK4 rule is the position's (RK4_STEP_LIMIT):
    # the plant state compared is the position, the output (C = [1, 0]). The rule takes one
    # RK4 step per sample here (h rho = 0.19); the velocity's deviation relative to its range
    # is about 15 times the position's.
    assert_traces(run, ref, ODE_TOL, feedthrough=output_feedthrough(ctrl), plant_states=[0])
    # the friction shows: without it the run differs by far more than the tolerance
    smooth = sampled_loop(sampled_controller(ctrl, DT), ExpmPlant(linear, DT), r, d=d,
                          u_limits=limits)
    assert deviation(smooth["y"], ref["y"]) > 1e3 * ODE_TOL
    assert np.mean(ref["u"] != ref["u_computed"]) > 0.01


@pytest.fixture(scope="module")
def pneumatic():
    """The default cylinder and a UIE-LQG designed on its linearization at half stroke with
    configs/pneumatic_design.yaml."""
    cyl = PneumaticCylinder()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the near-uncontrollable common-mode pressure
        ctrl = at.design_uie_lqg(cyl.linearize(),
                                 at.load(ROOT / "configs" / "pneumatic_design.yaml"))
    return cyl, ctrl


def test_pneumatic_oracle_model_is_the_documented_one(pneumatic):
    """The written-out equations equal the cylinder's public ``derivatives`` (numpy) to
    rounding, at states across the stroke, pressures and commands."""
    cyl, _ = pneumatic
    ode = PneumaticOde(cyl, DT)
    rng = np.random.default_rng(1)
    for _ in range(50):
        z = np.array([rng.uniform(0.01, 0.14), rng.uniform(-0.5, 0.5),
                      rng.uniform(1.2e5, 6.5e5), rng.uniform(1.2e5, 6.5e5)])
        u, force = rng.uniform(-12, 12), rng.uniform(-50, 50)
        want = cyl.derivatives(z, u, force)
        np.testing.assert_allclose(ode.derivatives(z, u, force), want, rtol=1e-12,
                                   atol=1e-12 * np.abs(want).max())


def test_pneumatic_cylinder_against_dop853(pneumatic):
    """75 -> 80 mm under a 20 N load oscillation, the valve command limited to +-0.5 V; the
    controller works on deviations from the linearization's operating point (75 mm)."""
    cyl, ctrl = pneumatic
    T = 1.0
    t = np.arange(int(round(T / DT))) * DT
    r = np.where(t >= 0.05, 80.0, 75.0)
    force = 20.0 * np.sin(3.0 * t)
    limits = (-0.5, 0.5)
    run = simulate(ctrl, cyl, t, r, disturbance=force, options=SimulationOptions(u_limits=limits))
    ref = sampled_loop(sampled_controller(ctrl, DT), PneumaticOde(cyl, DT), r, d=force,
                       u_limits=limits, offsets=(ctrl.nominal_model.u0, ctrl.nominal_model.y0))
    assert ctrl.nominal_model.y0 == 75.0
    assert_traces(run, ref, ODE_TOL, feedthrough=output_feedthrough(ctrl))
    assert np.mean(ref["u"] != ref["u_computed"]) > 0.01 and np.ptp(ref["y"]) > 4.0


@pytest.mark.parametrize("kind", ["uie_lqg", "pid"])
def test_continuous_mode_exact(designs, kind):
    """``mode="continuous"`` without saturation or quantization: the continuous loop,
    discretized exactly with r, d and the seeded noise held over each sample."""
    ctrl, plant = designs[kind], paper_model("B_catII")
    t, r, d = tracking_reference()
    run = simulate(ctrl, plant, t, r, disturbance=d, options=SimulationOptions(mode="continuous", noise_std=0.01, seed=5))
    noise = np.random.default_rng(5).standard_normal(t.size) * 0.01
    ref = continuous_closed_loop(ctrl, plant, r, d, noise)
    assert_traces(run, ref, LINEAR_TOL, channels=("y", "u", "u_c", "d_e_hat"))
    if kind == "uie_lqg":
        n = plant.n_states
        for i in range(n):
            assert deviation(run.x_hat[:, i], ref["controller_states"][:, i]) <= LINEAR_TOL
    # continuous is not the sampled loop: the difference is far above the tolerance
    sampled = simulate(ctrl, plant, t, r, disturbance=d, options=SimulationOptions(noise_std=0.01, seed=5))
    assert deviation(sampled.u, ref["u"]) > 1e3 * LINEAR_TOL


def test_continuous_mode_with_saturation_runs_at_substeps(designs):
    """``mode="continuous"`` with limits: controller and plant at ``dt / substeps``, the
    sample's r and d held, logged at the sample instants."""
    ctrl, plant = designs["uie_lqg"], paper_model("B_catII")
    t, r, d = tracking_reference()
    limits, sub = (-10.0, 10.0), 3
    run = simulate(ctrl, plant, t, r, disturbance=d, options=SimulationOptions(mode="continuous", u_limits=limits, substeps=sub))
    h = DT / sub
    ref = sampled_loop(sampled_controller(ctrl, h), ExpmPlant(plant, h), r, d=d, u_limits=limits,
                       h=h, fine=sub)
    assert_traces(run, ref, LINEAR_TOL)
    assert np.mean(ref["u"] != ref["u_computed"]) > 0.01


def batch_plants():
    """B Cat I and Cat II and three variants of Cat II (same states, same operating point);
    the last, with a twentieth of the input gain, ends at its limit (wound up)."""
    cat_i, cat_ii = paper_model("B_catI"), paper_model("B_catII")
    return [cat_i, cat_ii, cat_ii.replace(B=cat_ii.B * 0.8), cat_ii.replace(A=cat_ii.A * 1.15),
            cat_ii.replace(B=cat_ii.B * 0.05)]


def assert_batch(res, refs, y_I, r, tol, feedthrough=0.0):
    """Every member's metrics against the oracle's traces (``max_abs_u`` with the allowance
    of :func:`assert_traces` for a direct term ``feedthrough``)."""
    alpha_I = math.sqrt(np.mean((y_I - r) ** 2))
    assert res.alpha_I == pytest.approx(alpha_I, rel=tol)
    assert res.stable.all()
    metrics = []
    for j, ref in enumerate(refs):
        metrics.append(m := run_metrics(ref["y"], r, ref["u"], ref["u_computed"], y_I))
        for key in ("rms_error", "max_error", "iae", "alpha_II"):  # of y: output units
            got = getattr(res, key)[j]
            assert abs(got - m[key]) <= tol * max(abs(m[key]), np.ptp(ref["y"])), (j, key, got)
        allowed = tol * np.ptp(ref["u"]) + abs(feedthrough) * tol * np.ptp(ref["y"])
        assert abs(res.max_abs_u[j] - m["max_abs_u"]) <= allowed, (j, res.max_abs_u[j])
        assert res.nrte[j] == pytest.approx(100 * m["alpha_II"] / alpha_I, rel=tol, abs=tol)
        assert res.saturated_fraction[j] == m["saturated_fraction"], j
        assert bool(res.wound_up[j]) == m["wound_up"], j
    return metrics


@pytest.mark.parametrize("kind", ["uie_lqg", "pid"])
def test_batch_of_lti_plants(designs, kind):
    """Five plants, limits, quantization and a disturbance; for the UIE-LQG the reference
    output ``y_I`` is the batch's own default, the run on its nominal model (B Cat I)."""
    ctrl = designs[kind]
    plants = batch_plants()
    t, r, d = small_reference(1.5)
    # quantization reaches u through the direct term: 52 V/mm for the UIE-LQG, 422 for the PIDF
    limits, q = ((-8.0, 8.0), 0.05) if kind == "uie_lqg" else ((-15.0, 15.0), 0.005)
    refs = [sampled_loop(sampled_controller(ctrl, DT), ExpmPlant(p, DT), r, d=d, u_limits=limits,
                         q=q) for p in plants]
    # y_I: the PID has no nominal model, so it is given (the oracle's run on B Cat I)
    y_I = refs[0]["y"] if kind == "pid" else None
    res = simulate_batch(ctrl, plants, t, r, disturbance=d, reference_output=y_I, options=SimulationOptions(u_limits=limits, quantization=q))
    metrics = assert_batch(res, refs, refs[0]["y"], r, LINEAR_TOL)
    assert [m["wound_up"] for m in metrics] == [False] * 4 + [True]
    assert min(m["saturated_fraction"] for m in metrics) > 0.01


def test_batch_of_friction_plants(designs):
    """Friction at two levels and one plant without (integrated by the same RK4 with
    ``F = 0``), saturated; every member against DOP853."""
    ctrl, cat_ii = designs["uie_lqg"], paper_model("B_catII")
    plants = [cat_ii.replace(friction=FRICTION_LAW.scaled(coulomb=f)) for f in (0.5, 1.5)]
    plants.append(cat_ii.replace(B=cat_ii.B * 0.05))  # ends at the limit: wound up
    t, r, d = small_reference(1.2)
    limits = (-8.0, 8.0)
    ref_I = sampled_loop(sampled_controller(ctrl, DT), ExpmPlant(ctrl.nominal_model, DT), r, d=d,
                         u_limits=limits)
    res = simulate_batch(ctrl, plants, t, r, disturbance=d, reference_output=ref_I["y"], options=SimulationOptions(u_limits=limits))
    refs = [sampled_loop(sampled_controller(ctrl, DT), FrictionOde(p, DT), r, d=d,
                         u_limits=limits) for p in plants]
    metrics = assert_batch(res, refs, ref_I["y"], r, ODE_TOL,
                           feedthrough=output_feedthrough(ctrl)["u"])
    assert [m["wound_up"] for m in metrics] == [False, False, True]
    assert deviation(refs[0]["y"], refs[1]["y"]) > 1e3 * ODE_TOL  # the friction level shows
