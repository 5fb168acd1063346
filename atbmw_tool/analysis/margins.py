"""Classical loop margins on the exact frequency response (MATLAB ``allmargin``-like).

The loop is broken at the plant input: for a controller ``u = G_ur r + G_uy y`` on a
SISO plant ``P`` the return ratio is ``L = -G_uy P`` (for a PID, ``L = C P`` with
``C = u / (-y)``). Margins follow the negative-feedback convention ``1 + L = 0``:

* gain crossovers ``|L(jw)| = 1``; phase margin ``PM = 180 deg + arg L`` wrapped
  into ``(-180, 180]``;
* phase crossovers ``arg L(jw) = -180 deg``; gain margin ``GM = 1 / |L|`` (a ratio;
  ``GM < 1`` is a *lower* margin, typical of open-loop unstable plants);
* delay margin ``min_i PM_i / w_i`` (``PM_i`` in rad, wrapped into ``[0, 2 pi)``).

When several crossovers exist, the reported margin is the one closest to
instability, as MATLAB's ``margin`` and python-control's ``stability_margins`` do:
the gain margin with the smallest ``|log GM|`` and the phase margin with the
smallest ``|PM|``; all of them are kept in the result.

Crossings are located on a dense logarithmic grid adapted to the loop's poles and
zeros, then refined by Brent's method (:mod:`atbmw_tool.lti.roots`) on the exact response
``C_L (jw I - A_L)^-1 B_L + D_L``; the sensitivity peaks are refined by a bounded
scalar search. Closed-loop stability is decided from the closed-loop poles, never
from the margins.

Degenerate loops (a phase identically -180 deg, a zero on the axis, an integrator) are read
as python-control reads them: :mod:`atbmw_tool.lti.crossings`, the crossing engine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..lti.zeros import transmission_zeros
from ..models import StateSpaceModel, require_siso_continuous
from ..lti.systems import LTISystem
from ..lti.freqresp import frequency_response
from ..models import html_repr, short_repr
from ..lti.roots import find_root
from ..lti.crossings import negative_axis_crossings, refine_peak, roots_on_grid

__all__ = ["MarginsResult", "loop_margins", "frequency_grid", "BANDWIDTH_DROP_DB"]

#: The closed-loop bandwidth is where ``|T_ry|`` first falls this many dB below DC.
BANDWIDTH_DROP_DB = 3.0

_POINTS_PER_DECADE = 200

def _ro(a) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


# ----------------------------------------------------------------- frequency response

def siso_response(A, B, C, D, s) -> np.ndarray:
    """``C (sI - A)^-1 B + D`` of a SISO system at the complex points ``s``, shape ``(len(s),)``.

    All points are solved in one batched call; if one of them hits a pole exactly,
    :func:`atbmw_tool.lti.freqresp.frequency_response` (which returns ``inf`` there) is used.
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
    n = A.shape[0]
    if n == 0:
        return np.full(s.shape, complex(D[0, 0]))
    M = s[:, None, None] * np.eye(n) - A
    try:
        X = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (s.size, n, 1)))
    except np.linalg.LinAlgError:
        return frequency_response(A, B, C, D, s)[:, 0, 0]
    return (C @ X)[:, 0, 0] + D[0, 0]


def _sorted_distinct(x: np.ndarray) -> np.ndarray:
    """The distinct values of a 1-D float array, ascending (``np.unique`` without its
    ``np.ma`` check, whose first use imports numpy.ma: 10 ms of a margins command)."""
    x = np.sort(x)
    return x[np.concatenate(([True], x[1:] != x[:-1]))] if x.size else x


def frequency_grid(characteristic, *, w_min: float = 1e-4, w_max: float = 1e5,
                   points_per_decade: int = _POINTS_PER_DECADE) -> np.ndarray:
    """A sorted log-spaced grid (rad/s) covering the given poles/zeros.

    Parameters
    ----------
    characteristic : (k,) complex array
        Poles and zeros of the loop. The grid reaches two decades below the slowest
        and above the fastest nonzero one (at least ``w_min .. w_max``), and is
        densified linearly across every lightly damped (``zeta < 0.3``) one, where the
        response turns fast.
    w_min, w_max : float
        The range the grid covers at least.
    points_per_decade : int

    Returns
    -------
    (N,) float array
    """
    pz = np.asarray(characteristic, dtype=complex).ravel()
    pz = pz[np.isfinite(pz)]
    mag = np.abs(pz)
    nz = mag[mag > 1e-12]
    lo = min(w_min, 0.01 * nz.min()) if nz.size else w_min
    hi = max(w_max, 100.0 * nz.max()) if nz.size else w_max
    lo = max(lo, 1e-12)
    decades = np.log10(hi) - np.log10(lo)
    w = [np.logspace(np.log10(lo), np.log10(hi), int(np.ceil(decades * points_per_decade)) + 1)]
    for p in pz[mag > 1e-12]:
        wn, sigma = abs(p), abs(p.real)
        if abs(p.imag) > 0 and sigma < 0.3 * wn:
            # A resonance of half-width ~sigma: resolve it even when it is very sharp.
            centre = abs(p.imag)
            w.append(np.linspace(max(centre - 8 * sigma, lo), centre + 8 * sigma, 161))
            w.append(np.array([centre]))
    w = _sorted_distinct(np.concatenate(w))
    return w[(w > 0) & np.isfinite(w)]


# ----------------------------------------------------------------- loop construction

@dataclass(frozen=True, eq=False)
class _Loop:
    """The return ratio ``L`` as a SISO state space, and the closed loop it comes from."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    closed: LTISystem  # input r, output 0 = y

    def __call__(self, w) -> np.ndarray:
        return siso_response(self.A, self.B, self.C, self.D, 1j * np.asarray(w, dtype=float))

    def at(self, s) -> np.ndarray:
        """``L`` at the complex points ``s``."""
        return siso_response(self.A, self.B, self.C, self.D, s)

    def point(self, w) -> np.ndarray:
        """The points ``s = j w`` of the frequencies ``w``."""
        return 1j * np.asarray(w, dtype=float)


def _check_plant(plant) -> StateSpaceModel:
    return require_siso_continuous(plant, "computing loop margins", field="plant")


def _build_loop(loop, plant) -> _Loop:
    from .robustness import closed_loop

    if plant is None:
        if not isinstance(loop, (StateSpaceModel, LTISystem)) or not hasattr(loop, "A"):
            raise DesignError("a plant is needed to break the loop of a controller", field="plant")
        if loop.dt is not None:
            raise DesignError("loop margins need a continuous-time loop", field="domain")
        if loop.B.shape[1] != 1 or loop.C.shape[0] != 1:
            raise DesignError("the open loop L must be SISO", field="B")
        A, B, C, D = loop.A, loop.B, loop.C, loop.D if loop.D is not None else np.zeros((1, 1))
        den = 1.0 + D[0, 0]
        if abs(den) < 1e-12:
            raise DesignError("the loop has an algebraic loop with unit gain (1 + D = 0)")
        # Unity negative feedback around L: T = L / (1 + L).
        closed = LTISystem(A - B @ C / den, B / den, C / den, D / den, None, ("r",), ("y",),
                           tuple(f"x_{i + 1}" for i in range(A.shape[0])))
        return _Loop(A, B, C, D, closed)

    plant = _check_plant(plant)
    if not hasattr(loop, "as_lti"):
        raise DesignError(f"cannot compute margins of a {type(loop).__name__}; need a controller "
                          "with as_lti() or a state-space open loop")
    k = loop.as_lti()
    if k.dt is not None:
        raise DesignError("loop margins need a continuous-time controller", field="domain")
    if k.input_names[:2] != ("r", "y"):
        raise DesignError(f"the controller inputs must start with (r, y), got {k.input_names}")
    return _Loop(*loop_at_plant_input(k, plant), closed_loop(loop, plant))


def loop_at_plant_input(k: LTISystem, plant: StateSpaceModel):
    """(A, B, C, D) of the loop broken at the plant input, L = -G_uy P.

    ``k`` is the controller's realization with inputs (r, y, ...) and u as its first output,
    continuous or sampled with ``plant`` in the same domain; the plant comes first, then the
    controller's y -> u channel, negated.
    """
    Ap, Bp, Cp = plant.A, plant.B, plant.C
    Dp = plant.D if plant.D is not None else np.zeros((1, 1))
    Ak, Bky, Cku, Dky = k.A, k.B[:, 1:2], k.C[0:1], k.D[0:1, 1:2]
    npl, nk = Ap.shape[0], Ak.shape[0]
    A = np.block([[Ap, np.zeros((npl, nk))], [Bky @ Cp, Ak]])
    B = np.vstack([Bp, Bky @ Dp])
    C = -np.hstack([Dky @ Cp, Cku])
    D = -(Dky @ Dp)
    return A, B, C, D


# ----------------------------------------------------------------- the result

@dataclass(frozen=True, eq=False)
class MarginsResult:
    """Margins of a loop broken at the plant input.

    Attributes
    ----------
    gain_margin : float
        Reported gain margin as a ratio (the phase crossover with the smallest
        ``|log GM|``); ``inf`` if the phase never crosses -180 deg.
    gain_margin_db : float
        ``20 log10(gain_margin)``.
    phase_crossover_frequency : float
        Its frequency (rad/s); ``nan`` if none.
    phase_margin : float
        Reported phase margin in degrees (the gain crossover with the smallest
        ``|PM|``); ``inf`` if ``|L|`` never crosses 1.
    gain_crossover_frequency : float
        Its frequency (rad/s); ``nan`` if none.
    delay_margin : float
        Smallest extra loop delay (s) that destabilizes a stable loop; ``inf`` without
        gain crossover, ``0`` when the closed loop is already unstable.
    delay_margin_frequency : float
        The crossover (rad/s) giving it; ``nan`` if none.
    Ms, Mt : float
        Peaks of ``|1/(1 + L)|`` and ``|L/(1 + L)|`` (their H-infinity norms); ``inf``
        when the closed loop is unstable.
    Ms_frequency, Mt_frequency : float
        Where the peaks occur (rad/s); ``nan`` when unstable.
    bandwidth : float
        First frequency (rad/s) where the closed-loop ``|T_ry|`` is 3 dB below its DC
        value; ``inf`` if it never drops, ``nan`` if the loop is unstable or its DC gain
        is zero or infinite.
    stable : bool
        All closed-loop poles in the open left half-plane.
    closed_loop_poles : (n,) complex array
    gain_margins, phase_crossover_frequencies : (k,) arrays
        Every phase crossover (ratio, rad/s), by increasing frequency.
    phase_margins, gain_crossover_frequencies, delay_margins : (k,) arrays
        Every gain crossover (deg, rad/s, s), by increasing frequency.
    frequencies : (N,) array
        The grid used (rad/s).
    loop_response : (N,) complex array
        ``L(j w)`` on that grid, for plotting (``L(exp(j w dt))`` for a sampled loop).
    domain : {"continuous", "sampled"}
        Which loop the figures describe: the continuous one (this module), or the sampled
        one that runs (:func:`atbmw_tool.analysis.sampled.sampled_margins`), whose
        ``closed_loop_poles`` are then the eigenvalues ``z`` of the sampled closed loop.
    dt : float or None
        The sample time of a sampled loop (s).
    """

    gain_margin: float
    gain_margin_db: float
    phase_crossover_frequency: float
    phase_margin: float
    gain_crossover_frequency: float
    delay_margin: float
    delay_margin_frequency: float
    Ms: float
    Ms_frequency: float
    Mt: float
    Mt_frequency: float
    bandwidth: float
    stable: bool
    closed_loop_poles: np.ndarray
    gain_margins: np.ndarray
    phase_crossover_frequencies: np.ndarray
    phase_margins: np.ndarray
    gain_crossover_frequencies: np.ndarray
    delay_margins: np.ndarray
    frequencies: np.ndarray
    loop_response: np.ndarray
    domain: str = "continuous"
    dt: float | None = None

    @property
    def spectral_radius(self) -> float:
        """Largest ``|z|`` of a sampled closed loop (nan for a continuous one)."""
        if self.domain != "sampled":
            return float("nan")
        return float(np.abs(self.closed_loop_poles).max()) if self.closed_loop_poles.size else 0.0

    @property
    def pole_summary(self) -> str:
        """``max Re pole ...`` (continuous) or ``spectral radius ...`` (sampled)."""
        if self.domain == "sampled":
            return f"spectral radius {self.spectral_radius:.6g}"
        most = float(self.closed_loop_poles.real.max()) if self.closed_loop_poles.size else -np.inf
        return f"max Re pole {most:.4g}"

    __repr__ = short_repr
    _repr_html_ = html_repr

    def _summary(self) -> dict:
        return {"kind": "loop margins", "stable": str(self.stable),
                "gain margin": f"{self.gain_margin_db:.4g} dB at {self.phase_crossover_frequency:.4g} rad/s",
                "phase margin": f"{self.phase_margin:.4g} deg at {self.gain_crossover_frequency:.4g} rad/s",
                "delay margin": f"{self.delay_margin:.4g} s", "Ms": f"{self.Ms:.4g}",
                "bandwidth": f"{self.bandwidth:.4g} rad/s"}

    @property
    def success(self) -> bool:
        """The closed loop is stable."""
        return self.stable

    @property
    def status(self) -> int:
        """0 stable; 1 stable but without gain crossover (no phase margin); 2 unstable."""
        if not self.stable:
            return 2
        return 0 if self.gain_crossover_frequencies.size else 1

    @property
    def message(self) -> str:
        parts = [f"closed loop {'stable' if self.stable else 'UNSTABLE'} ({self.pole_summary})"]
        if self.gain_crossover_frequencies.size:
            parts.append(f"PM {self.phase_margin:.2f} deg at "
                         f"{self.gain_crossover_frequency:.4g} rad/s")
        else:
            parts.append("no gain crossover")
        if self.phase_crossover_frequencies.size:
            parts.append(f"GM {self.gain_margin_db:.2f} dB at "
                         f"{self.phase_crossover_frequency:.4g} rad/s")
        else:
            parts.append("GM inf")
        parts.append(f"delay margin {self.delay_margin:.4g} s")
        parts.append(f"Ms {self.Ms:.4g}, Mt {self.Mt:.4g}")
        return "; ".join(parts)

    def as_dict(self) -> dict:
        """The scalar results as plain floats and the crossover lists as lists."""
        out = {k: float(getattr(self, k)) for k in (
            "gain_margin", "gain_margin_db", "phase_crossover_frequency", "phase_margin",
            "gain_crossover_frequency", "delay_margin", "delay_margin_frequency", "Ms",
            "Ms_frequency", "Mt", "Mt_frequency", "bandwidth")}
        out["stable"] = bool(self.stable)
        if self.domain == "sampled":
            out["domain"], out["dt"] = "sampled", float(self.dt)
            out["spectral_radius"] = self.spectral_radius
        else:
            out["max_closed_loop_pole_real"] = float(self.closed_loop_poles.real.max()) \
                if self.closed_loop_poles.size else float("-inf")
        for k in ("gain_margins", "phase_crossover_frequencies", "phase_margins",
                  "gain_crossover_frequencies", "delay_margins"):
            out[k] = [float(v) for v in getattr(self, k)]
        return out


# ----------------------------------------------------------------- crossings

def _bandwidth(closed: LTISystem, w: np.ndarray) -> float:
    A, B, C, D = closed.A, closed.B[:, 0:1], closed.C[0:1], closed.D[0:1, 0:1]
    dc = abs(siso_response(A, B, C, D, np.array([0.0]))[0])
    if not np.isfinite(dc) or dc == 0:
        return float("nan")
    level = dc * 10.0 ** (-BANDWIDTH_DROP_DB / 20.0)
    mag = np.abs(siso_response(A, B, C, D, 1j * w))
    below = np.flatnonzero(mag < level)
    if below.size == 0:
        return float("inf")
    i = int(below[0])
    lo = 0.0 if i == 0 else float(w[i - 1])

    def g(x):
        return abs(siso_response(A, B, C, D, np.array([1j * x]))[0]) - level

    return float(find_root(g, lo, float(w[i]), xtol=1e-14 * max(float(w[i]), 1.0), maxiter=200))


# ----------------------------------------------------------------- the function

def _phase_crossovers(lp: _Loop, w, Lw, poles_L) -> tuple[np.ndarray, np.ndarray]:
    """Every phase crossover ``(frequencies, gain margins as ratios)``, by frequency."""
    # A negative real DC gain is a phase crossover at w = 0 (as allmargin reports it);
    # with a pole at the origin the DC gain is infinite (rounding would make it finite).
    wpc, gms = negative_axis_crossings(lp, w, Lw, ends=[(0.0, 0j)], poles=poles_L)
    return np.array(wpc, dtype=float), np.array(gms, dtype=float)


def _peaks(lp: _Loop, w, Lw, stable: bool):
    """``(Ms, w_Ms, Mt, w_Mt, bandwidth)``; infinite peaks (and nan) for an unstable loop."""
    if not stable:
        return float("inf"), float("nan"), float("inf"), float("nan"), float("nan")
    with np.errstate(divide="ignore", invalid="ignore"):
        Sfun = lambda x: np.abs(1.0 / (1.0 + lp(x)))  # noqa: E731
        Tfun = lambda x: np.abs(lp(x) / (1.0 + lp(x)))  # noqa: E731
        Sv, Tv = np.abs(1.0 / (1.0 + Lw)), np.abs(Lw / (1.0 + Lw))
        Tv = np.where(np.isfinite(Tv), Tv, 1.0)  # at a loop pole T -> 1
    Ms, w_ms = refine_peak(Sfun, w, Sv)
    Mt, w_mt = refine_peak(Tfun, w, Tv)
    return Ms, w_ms, Mt, w_mt, _bandwidth(lp.closed, w)


def headline_margins(wgc, pms, wpc, gms, stable: bool):
    """The headline margins from every crossing of a loop (continuous or sampled).

    The gain margin closest to 1 (in log), the phase margin smallest in magnitude, and the
    delay margin min_i PM_i/w_i (0 for an unstable loop); each with its frequency, or
    (inf, nan) when the loop has no such crossing; last, the delay margin of every gain
    crossover.
    """
    if gms.size:
        i = int(np.argmin(np.abs(np.log(gms))))
        gm, w_gm = float(gms[i]), float(wpc[i])
    else:
        gm, w_gm = float("inf"), float("nan")
    if pms.size:
        j = int(np.argmin(np.abs(pms)))
        pm, w_pm = float(pms[j]), float(wgc[j])
    else:
        pm, w_pm = float("inf"), float("nan")
    # A delay rotates L(jw_i) clockwise by w_i tau; it reaches -180 deg after PM_i
    # (or PM_i + 360 deg when PM_i < 0).
    dms = np.mod(np.radians(pms), 2 * np.pi) / wgc if wgc.size else np.zeros(0)
    if not stable:
        dm, w_dm = 0.0, float("nan")
    elif dms.size:
        k = int(np.argmin(dms))
        dm, w_dm = float(dms[k]), float(wgc[k])
    else:
        dm, w_dm = float("inf"), float("nan")
    return gm, w_gm, pm, w_pm, dm, w_dm, dms


def loop_margins(loop, *, plant: StateSpaceModel | None = None, w=None) -> MarginsResult:
    """Gain, phase and delay margins, sensitivity peaks and bandwidth of a SISO loop.

    Parameters
    ----------
    loop : PidController, controller, StateSpaceModel or LTISystem
        A controller whose ``as_lti()`` has inputs ``(r, y, ...)`` and output 0 = ``u``
        (a :class:`~atbmw_tool.synthesis.pid.PidController`, a UIE-LQG, ...), used with
        ``plant``; or, with ``plant=None``, the open loop ``L`` itself as a SISO
        continuous state space (unity negative feedback is then assumed).
    plant : StateSpaceModel, optional
        Continuous-time SISO plant; the loop is broken at its input.
    w : (N,) array, optional
        Frequency grid (rad/s) to search on; by default a log grid over at least
        1e-4..1e5 rad/s adapted to the loop's poles and zeros (200 points a decade).

    Returns
    -------
    MarginsResult
    """
    lp = _build_loop(loop, plant)
    poles_L = np.linalg.eigvals(lp.A) if lp.A.size else np.zeros(0, dtype=complex)
    if w is None:
        zeros_L = transmission_zeros(lp.A, lp.B, lp.C, lp.D) if lp.A.size else np.zeros(0)
        w = frequency_grid(np.concatenate([poles_L, zeros_L]))
    else:
        w = _sorted_distinct(np.asarray(w, dtype=float).ravel())
        if w.size < 10 or not np.all(np.isfinite(w)) or w[0] <= 0:
            raise DesignError("the frequency grid needs at least 10 finite positive frequencies",
                              field="w")
    Lw = lp(w)
    closed_poles = np.sort_complex(np.linalg.eigvals(lp.closed.A)) if lp.closed.A.size \
        else np.zeros(0, dtype=complex)
    stable = bool(np.all(closed_poles.real < 0))

    with np.errstate(divide="ignore", invalid="ignore"):
        # Gain crossovers: log|L| = 0.
        wgc = roots_on_grid(lambda x: float(np.log(abs(lp(np.array([x]))[0]))), w,
                            np.log(np.abs(Lw)))
        Lgc = lp(np.array(wgc)) if wgc else np.zeros(0, complex)
        pms = np.degrees(np.angle(-Lgc))
    wpc, gms = _phase_crossovers(lp, w, Lw, poles_L)
    wgc = np.array(wgc, dtype=float)

    gm, w_gm, pm, w_pm, dm, w_dm, dms = headline_margins(wgc, pms, wpc, gms, stable)

    Ms, w_ms, Mt, w_mt, bw = _peaks(lp, w, Lw, stable)

    return MarginsResult(
        gain_margin=gm,
        gain_margin_db=float(20 * np.log10(gm)) if np.isfinite(gm) else float("inf"),
        phase_crossover_frequency=w_gm, phase_margin=pm, gain_crossover_frequency=w_pm,
        delay_margin=dm, delay_margin_frequency=w_dm, Ms=Ms, Ms_frequency=w_ms, Mt=Mt,
        Mt_frequency=w_mt, bandwidth=bw, stable=stable, closed_loop_poles=_ro(closed_poles),
        gain_margins=_ro(gms), phase_crossover_frequencies=_ro(wpc), phase_margins=_ro(pms),
        gain_crossover_frequencies=_ro(wgc), delay_margins=_ro(dms), frequencies=_ro(w),
        loop_response=_ro(Lw))
