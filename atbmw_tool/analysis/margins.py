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

from dataclasses import dataclass, field

import numpy as np

from ..errors import DesignError
from ..lti.connect import feedback, loop_at_input, servo_loop
from ..lti.crossings import bandwidth, gain_crossovers, negative_axis_crossings, sensitivity_peaks
from ..lti.freqresp import evaluation_points, siso_response
from ..lti.systems import LTISystem
from ..lti.zeros import transmission_zeros
from ..models import StateSpaceModel, html_repr, require_siso_continuous, short_repr

__all__ = ["MarginsResult", "loop_margins", "frequency_grid", "gain_margins_by_side",
           "BANDWIDTH_DROP_DB"]

#: The closed-loop bandwidth is where ``|T_ry|`` first falls this many dB below DC.
BANDWIDTH_DROP_DB = 3.0

_POINTS_PER_DECADE = 200

def _ro(a) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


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
    """The return ratio ``L`` as a SISO state space, and the closed loop ``r -> y`` it comes
    from, continuous (``dt`` None) or sampled (the crossing engine's loop,
    :mod:`atbmw_tool.lti.crossings`)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    closed: tuple  # (A, B_r, C_y, D_yr) of the closed loop
    dt: float | None = None

    def __call__(self, w) -> np.ndarray:
        return self.at(self.point(w))

    def at(self, p) -> np.ndarray:
        """``L`` at the complex points ``p`` (``s``, or ``z`` for a sampled loop)."""
        return siso_response(self.A, self.B, self.C, self.D, p)

    def point(self, w) -> np.ndarray:
        """The points ``s = j w`` (``z = exp(j w dt)``) of the frequencies ``w``."""
        return evaluation_points(w, self.dt)

    def closed_response(self, w) -> np.ndarray:
        """The closed loop ``r -> y`` at the frequencies ``w``."""
        return siso_response(*self.closed, self.point(w))


def refuse_delay(system, what: str = "the continuous margins") -> None:
    """Raise when ``system`` has an input delay, which ``what`` (a continuous-time analysis)
    cannot represent exactly: the sampled loop (modified z-transform) is the exact one."""
    if getattr(system, "delay", 0.0):
        raise DesignError(f"{what} cannot represent the plant's input delay exactly; "
                          "use the sampled loop (sampled_margins, check at the controller's dt)",
                          field="delay")


def _build_loop(loop, plant) -> _Loop:
    if plant is None:
        if not isinstance(loop, (StateSpaceModel, LTISystem)) or not hasattr(loop, "A"):
            raise DesignError("a plant is needed to break the loop of a controller", field="plant")
        if loop.dt is not None:
            raise DesignError("loop margins need a continuous-time loop", field="domain")
        if loop.B.shape[1] != 1 or loop.C.shape[0] != 1:
            raise DesignError("the open loop L must be SISO", field="B")
        refuse_delay(loop)
        D = loop.D if loop.D is not None else np.zeros((1, 1))
        # Unity negative feedback around L: T = L / (1 + L).
        return _Loop(loop.A, loop.B, loop.C, D, feedback((loop.A, loop.B, loop.C, D)))

    plant = require_siso_continuous(plant, "computing loop margins", field="plant")
    refuse_delay(plant)
    if not hasattr(loop, "as_lti"):
        raise DesignError(f"cannot compute margins of a {type(loop).__name__}; need a controller "
                          "with as_lti() or a state-space open loop")
    k = loop.as_lti()
    if k.dt is not None:
        raise DesignError("loop margins need a continuous-time controller", field="domain")
    return controller_loop(k, plant)


def controller_loop(k: LTISystem, plant, dt: float | None = None) -> _Loop:
    """The loop of the controller realization ``k`` (inputs ``(r, y, ...)``, output 0 ``u``)
    on ``plant``, both continuous or both sampled at ``dt``: broken at the plant input
    (:func:`~atbmw_tool.lti.connect.loop_at_input`), and closed
    (:func:`~atbmw_tool.lti.connect.servo_loop`)."""
    if k.input_names[:2] != ("r", "y"):
        raise DesignError(f"the controller inputs must start with (r, y), got {k.input_names}")
    A, B, C, D = servo_loop(k, plant)
    return _Loop(*loop_at_input(k, plant), (A, B[:, 0:1], C[0:1], D[0:1, 0:1]), dt)


# ----------------------------------------------------------------- the result

def gain_margins_by_side(gains, frequencies) -> tuple[float, float, float, float]:
    """A loop's gain margins named by their side: ``(upward dB, its frequency, downward dB,
    its frequency)``.

    Upward is ``20 log10`` of the smallest gain margin above 1 (how far the loop gain may
    rise), downward ``-20 log10`` of the largest below 1 (how far it may fall); each ``inf``
    (frequency ``nan``) when no phase crossover lies on that side.

    Parameters
    ----------
    gains : (k,) array
        Every phase crossover's gain margin (ratio); non-finite or non-positive ones ignored.
    frequencies : (k,) array
        Their frequencies [rad/s].

    Examples
    --------
    >>> gain_margins_by_side([0.1, 10.0, 100.0], [1.0, 50.0, 80.0])
    (20.0, 50.0, 20.0, 1.0)
    """
    g = np.asarray(gains, dtype=float)
    w = np.asarray(frequencies, dtype=float)
    ok = np.isfinite(g) & (g > 0.0)
    up, down = ok & (g > 1.0), ok & (g < 1.0)
    i = np.flatnonzero(up)[np.argmin(g[up])] if up.any() else None
    j = np.flatnonzero(down)[np.argmax(g[down])] if down.any() else None
    return (float(20.0 * np.log10(g[i])) if i is not None else float("inf"),
            float(w[i]) if i is not None else float("nan"),
            float(-20.0 * np.log10(g[j])) if j is not None else float("inf"),
            float(w[j]) if j is not None else float("nan"))


@dataclass(frozen=True, eq=False)
class MarginsResult:
    """Margins of a loop broken at the plant input.

    The fields with a ``description`` in their metadata, with :attr:`max_real_pole` and
    :attr:`spectral_radius`, are the loop's summary that ``--json`` prints.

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
    gain_margin_db: float = field(metadata={
        "description": "the reported gain margin [dB] (null: the phase never crosses -180 deg)"})
    phase_crossover_frequency: float = field(metadata={"description": "its frequency [rad/s]"})
    phase_margin: float = field(metadata={
        "description": "the reported phase margin [deg] (null: |L| never crosses 1)"})
    gain_crossover_frequency: float = field(metadata={"description": "its frequency [rad/s]"})
    delay_margin: float = field(metadata={
        "description": "the smallest extra loop delay that destabilizes the loop [s]"})
    delay_margin_frequency: float
    Ms: float = field(metadata={"description": "peak of the sensitivity |1/(1 + L)|"})
    Ms_frequency: float
    Mt: float = field(metadata={"description": "peak of the complementary sensitivity |L/(1 + L)|"})
    Mt_frequency: float
    bandwidth: float = field(metadata={"description": "-3 dB bandwidth of r -> y [rad/s]"})
    stable: bool = field(metadata={"description": "every closed-loop pole stable"})
    closed_loop_poles: np.ndarray
    gain_margins: np.ndarray
    phase_crossover_frequencies: np.ndarray
    phase_margins: np.ndarray
    gain_crossover_frequencies: np.ndarray
    delay_margins: np.ndarray
    frequencies: np.ndarray
    loop_response: np.ndarray
    domain: str = field(default="continuous", metadata={
        "description": "continuous, or sampled (the discrete loop that runs, at dt)"})
    dt: float | None = field(default=None, metadata={
        "description": "the sample time of a sampled loop [s]; null for the continuous one"})

    @property
    def spectral_radius(self) -> float:
        """Largest ``|z|`` of a sampled closed loop (nan for a continuous one)."""
        if self.domain != "sampled":
            return float("nan")
        return float(np.abs(self.closed_loop_poles).max()) if self.closed_loop_poles.size else 0.0

    @property
    def upward_gain_margin_db(self) -> float:
        """How far the loop gain may rise before the loop is unstable [dB, >= 0 for a stable
        loop]: the phase crossover of the smallest gain margin above 1 (MATLAB ``allmargin``'s
        list); ``inf`` when no crossover lies above (:func:`gain_margins_by_side`)."""
        return gain_margins_by_side(self.gain_margins, self.phase_crossover_frequencies)[0]

    @property
    def upward_gain_margin_frequency(self) -> float:
        """The phase crossover of :attr:`upward_gain_margin_db` [rad/s]; ``nan`` if none."""
        return gain_margins_by_side(self.gain_margins, self.phase_crossover_frequencies)[1]

    @property
    def downward_gain_margin_db(self) -> float:
        """How far the loop gain may fall before the loop is unstable [dB, >= 0 for a stable
        loop]: ``-20 log10`` of the largest gain margin below 1 (an open-loop unstable
        plant's lower margin); ``inf`` when no crossover lies below."""
        return gain_margins_by_side(self.gain_margins, self.phase_crossover_frequencies)[2]

    @property
    def downward_gain_margin_frequency(self) -> float:
        """The phase crossover of :attr:`downward_gain_margin_db` [rad/s]; ``nan`` if none."""
        return gain_margins_by_side(self.gain_margins, self.phase_crossover_frequencies)[3]

    @property
    def two_sided_gain_margin_db(self) -> float:
        """The smaller of :attr:`upward_gain_margin_db` and :attr:`downward_gain_margin_db`:
        how far the gain may move either way (a design target's "two-sided gain margin")."""
        return min(self.upward_gain_margin_db, self.downward_gain_margin_db)

    @property
    def gain_margin_summary(self) -> str:
        """``upward 31.89 dB, downward 23.63 dB`` (``inf`` where the gain may move freely).

        Examples
        --------
        >>> from atbmw_tool.models import StateSpaceModel
        >>> L = StateSpaceModel(A=[[-1.0, 0, 0], [1, -1, 0], [0, 1, -1]], B=[[1.0], [0], [0]],
        ...                     C=[[0, 0, 4.0]])   # 4/(s+1)^3: the gain may double
        >>> loop_margins(L).gain_margin_summary
        'upward 6.021 dB, downward inf'
        """
        def db(x):
            return f"{x:.4g} dB" if np.isfinite(x) else "inf"
        return f"upward {db(self.upward_gain_margin_db)}, downward {db(self.downward_gain_margin_db)}"

    @property
    def max_real_pole(self) -> float:
        """Largest real part of a continuous closed loop's pole (nan for a sampled one)."""
        if self.domain == "sampled":
            return float("nan")
        return float(self.closed_loop_poles.real.max()) if self.closed_loop_poles.size else -np.inf

    @property
    def pole_summary(self) -> str:
        """``max Re pole ...`` (continuous) or ``spectral radius ...`` (sampled)."""
        if self.domain == "sampled":
            return f"spectral radius {self.spectral_radius:.6g}"
        return f"max Re pole {self.max_real_pole:.4g}"

    __repr__ = short_repr
    _repr_html_ = html_repr

    def _summary(self) -> dict:
        return {"kind": "loop margins", "stable": str(self.stable),
                "gain margin": self.gain_margin_summary,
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
        parts.append(f"GM {self.gain_margin_summary}")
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
            out["max_closed_loop_pole_real"] = self.max_real_pole
        for k in ("gain_margins", "phase_crossover_frequencies", "phase_margins",
                  "gain_crossover_frequencies", "delay_margins"):
            out[k] = [float(v) for v in getattr(self, k)]
        return out


# ----------------------------------------------------------------- the function

def headline_margins(wgc, pms, wpc, gms, stable: bool):
    """The headline margins from every crossing of a loop (continuous or sampled).

    The gain margin closest to 1 (in log), the phase margin smallest in magnitude, and the
    delay margin min_i PM_i/w_i (0 for an unstable loop); each with its frequency, or
    (inf, nan) when the loop has no such crossing; last, the delay margin of every gain
    crossover.
    """
    def least(key, values, frequencies):  # (inf, nan) without a crossing
        if not values.size:
            return float("inf"), float("nan")
        i = int(np.argmin(key(values)))
        return float(values[i]), float(frequencies[i])

    gm, w_gm = least(lambda g: np.abs(np.log(g)), gms, wpc)
    pm, w_pm = least(np.abs, pms, wgc)
    # A delay rotates L(jw_i) clockwise by w_i tau; it reaches -180 deg after PM_i
    # (or PM_i + 360 deg when PM_i < 0).
    dms = np.mod(np.radians(pms), 2 * np.pi) / wgc if wgc.size else np.zeros(0)
    dm, w_dm = least(lambda d: d, dms, wgc) if stable else (0.0, float("nan"))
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

    Raises
    ------
    DesignError
        The plant (or the open loop) has an input ``delay``: a continuous state space cannot
        represent it exactly, and its margins are the sampled loop's
        (:func:`~atbmw_tool.analysis.sampled.sampled_margins`).
    """
    lp = _build_loop(loop, plant)
    poles_L = np.linalg.eigvals(lp.A) if lp.A.size else np.zeros(0, dtype=complex)
    if w is None:
        zeros_L = transmission_zeros(lp.A, lp.B, lp.C, lp.D) if lp.A.size else np.zeros(0)
        w = frequency_grid(np.concatenate([poles_L, zeros_L]))
    else:
        w = user_grid(w)
    A_cl = lp.closed[0]
    closed_poles = np.sort_complex(np.linalg.eigvals(A_cl)) if A_cl.size \
        else np.zeros(0, dtype=complex)
    return margins_of(lp, w, poles_L, closed_poles, bool(np.all(closed_poles.real < 0)))


def user_grid(w, w_max: float = np.inf) -> np.ndarray:
    """A frequency grid given by the user, sorted and checked: at least 10 distinct finite
    frequencies in ``(0, w_max]``."""
    w = _sorted_distinct(np.asarray(w, dtype=float).ravel())
    if w.size < 10 or not np.all(np.isfinite(w)) or w[0] <= 0 or w[-1] > w_max * (1 + 1e-12):
        what = "frequencies in (0, pi/dt]" if np.isfinite(w_max) else "finite positive frequencies"
        raise DesignError(f"the frequency grid needs at least 10 {what}", field="w")
    return w


def margins_of(lp: _Loop, w, loop_poles, closed_poles, stable: bool) -> MarginsResult:
    """Every figure of the loop ``lp`` on the grid ``w``: continuous, or sampled when
    ``lp.dt`` is set (the grid then ends at Nyquist, ``pi/dt``).

    A sampled ``L`` is real at ``z = 1`` and ``z = -1``, a continuous one at ``s = 0``: those
    ends are tested as phase crossovers (as ``allmargin`` reports a negative real DC gain),
    unless a loop pole sits on them (:func:`~atbmw_tool.lti.crossings.negative_axis_crossings`).
    """
    Lw = lp(w)
    if lp.dt:
        nyq = np.pi / lp.dt
        inner = w < nyq * (1 - 1e-7)
        ends = [(0.0, 1.0 + 0j), (nyq, -1.0 + 0j)]
    else:
        nyq, inner, ends = np.inf, slice(None), [(0.0, 0j)]
    wgc, pms = gain_crossovers(lp, w, Lw, w_max=nyq)
    wpc, gms = negative_axis_crossings(lp, w[inner], Lw[inner], ends=ends, poles=loop_poles)
    wpc, gms = np.array(wpc, dtype=float), np.array(gms, dtype=float)
    gm, w_gm, pm, w_pm, dm, w_dm, dms = headline_margins(wgc, pms, wpc, gms, stable)
    if stable:
        Ms, w_ms, Mt, w_mt = sensitivity_peaks(lp, w, Lw, w_max=nyq)
        dc = abs(lp.closed_response(np.zeros(1))[0])
        bw = bandwidth(lp.closed_response, w, dc, drop_db=BANDWIDTH_DROP_DB)
    else:
        Ms, w_ms, Mt, w_mt, bw = (float("inf"), float("nan"), float("inf"), float("nan"),
                                  float("nan"))
    return MarginsResult(
        gain_margin=gm,
        gain_margin_db=float(20 * np.log10(gm)) if np.isfinite(gm) else float("inf"),
        phase_crossover_frequency=w_gm, phase_margin=pm, gain_crossover_frequency=w_pm,
        delay_margin=dm, delay_margin_frequency=w_dm, Ms=Ms, Ms_frequency=w_ms, Mt=Mt,
        Mt_frequency=w_mt, bandwidth=bw, stable=stable, closed_loop_poles=_ro(closed_poles),
        gain_margins=_ro(gms), phase_crossover_frequencies=_ro(wpc), phase_margins=_ro(pms),
        gain_crossover_frequencies=_ro(wgc), delay_margins=_ro(dms), frequencies=_ro(w),
        loop_response=_ro(Lw), domain="sampled" if lp.dt else "continuous", dt=lp.dt)
