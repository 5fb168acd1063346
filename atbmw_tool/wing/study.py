"""The coupling study: controller sets on a wing as its truss stiffens and its members scatter.

For every coupling factor ``alpha`` of a grid (0 to ``alpha_max``) and every draw of the
passive members' and the skin springs' stiffnesses (each scaled by its own factor, uniform in
``1 +- P/100``; draw 0 is the drawn wing itself), each controller set (one controller per
strut, designed from each actuator's detached model) runs on the coupled plant, and every
strut's tracking is compared with the set's own run at ``alpha = 0`` (no coupling): NRTE,
eq. (17)-(18), with alpha_I the error at zero coupling and alpha_II the departure from it.

**The reference bound** is a centralized MIMO LQI with a Kalman filter designed on the full
coupled model of each draw at each ``alpha`` (:func:`~atbmw_tool.wing.bound.design_centralized`),
which the paper says is unavailable in practice: it shows what a controller that knows the
coupling could do, not what a real wing can have.

Draw ``i``'s factors come from ``SeedSequence([seed, i])``, so a draw is the same wing at
every ``alpha`` and in any chunking of the draws.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import SimulationFailure
from ..lti.discretize import zoh
from .truss import Member, Truss

__all__ = ["StudyJob", "draw_factors", "drawn_wing", "evaluate_draws", "ROW_FIELDS", "BOUND"]

#: The label of the reference bound's rows.
BOUND = "MIMO bound"

#: The columns of one result row (one set, alpha, draw and strut).
ROW_FIELDS = ("set", "alpha", "draw", "strut", "nrte", "rms_error", "max_abs_u",
              "saturated_fraction", "wound_up", "stable", "spectral_radius")


@dataclass(frozen=True, eq=False)
class StudyJob:
    """What every chunk of a coupling study shares.

    Attributes
    ----------
    wing : Wing
    sets : dict of str -> list
        Each set's controllers, in strut order.
    alphas : (K,) array
        The coupling factors (the first is 0).
    percent : float
        The members' stiffness scatter, +- percent (0: the drawn wing only).
    seed : int
    t : (N,) array
    R : (N, n) array
        One reference per strut.
    bound : bool
        Also run the centralized MIMO bound.
    bases : dict of str -> (N, n) array
        Each set's (and the bound's) outputs at ``alpha = 0``.
    """

    wing: object
    sets: dict
    alphas: np.ndarray
    percent: float
    seed: int
    t: np.ndarray
    R: np.ndarray
    bound: bool = True
    bases: dict | None = None


def draw_factors(n_members: int, percent: float, seed: int, draw: int) -> np.ndarray:
    """The ``n_members`` stiffness factors of draw ``draw`` (all 1 for draw 0).

    Examples
    --------
    >>> draw_factors(3, 10.0, 1, 0).tolist()
    [1.0, 1.0, 1.0]
    >>> bool(np.all(np.abs(draw_factors(3, 10.0, 1, 7) - 1) <= 0.1))
    True
    """
    if draw == 0 or percent == 0:
        return np.ones(n_members)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(draw)]))
    return 1.0 + (percent / 100.0) * rng.uniform(-1.0, 1.0, n_members)


def drawn_wing(wing, factors: np.ndarray):
    """The wing with its passive members' stiffnesses scaled by ``factors`` (member order)."""
    truss = wing.truss
    passive = [m for m in truss.members if not m.active]
    scale = dict(zip((m.name for m in passive), factors))
    members = [m if m.active else Member(m.name, m.nodes, m.stiffness * scale[m.name])
               for m in truss.members]
    return replace(wing, truss=Truss(truss.nodes, truss.fixed, members))


def _metrics(run, base, R, limits) -> list[dict]:
    from ..simulation.metrics import rms
    from ..simulation.saturation import saturation_summary

    out = []
    for j in range(R.shape[1]):
        a1, e = rms(base[:, j] - R[:, j]), run.y[:, j] - R[:, j]
        sat = saturation_summary(run.t, e, run.u[:, j], limits[j])
        moves = np.ptp(R[:, j]) > 0  # a strut held at r = 0 has no NRTE (alpha_I ~ 0)
        out.append({"nrte": rms(run.y[:, j] - base[:, j]) / a1 * 100 if moves and a1 > 0
                    else np.nan,
                    "rms_error": rms(e),
                    "max_abs_u": float(np.abs(run.u[:, j]).max()),
                    "saturated_fraction": sat.fraction, "wound_up": bool(sat.wound_up),
                    "stable": True})
    return out


def _unstable(n: int) -> list[dict]:
    return [{"nrte": np.nan, "rms_error": np.nan, "max_abs_u": np.nan,
             "saturated_fraction": np.nan, "wound_up": False, "stable": False}] * n


def run_set(loop, plant, sampled, job: StudyJob, base) -> tuple[list[dict], float]:
    """One set's per-strut metrics on one plant, and the loop's spectral radius."""
    from ..simulation.mimo import loop_radius, run_loop

    n = job.R.shape[1]
    rho = loop_radius(loop.lti, *sampled, np.asarray(plant.C)[:n])
    if not rho < 1.0:
        return _unstable(n), rho
    try:
        run = run_loop(loop, plant, job.t, job.R, sampled=sampled, outputs=False, radius=rho)
    except SimulationFailure:
        return _unstable(n), rho
    return _metrics(run, base, job.R, loop.limits), rho


def bound_loop(plant, dt: float, limits):
    """The centralized MIMO bound designed on ``plant``, laid out for the kernel."""
    from ..simulation.mimo import prepare_loop
    from .bound import design_centralized

    n = np.asarray(plant.B).shape[1]
    ctrl = design_centralized(plant, dt=dt)
    return prepare_loop([ctrl], n, u_limits=limits, dt=dt)


def evaluate_draws(job: StudyJob, draws, loops: dict, progress=None) -> list[dict]:
    """The result rows of ``draws`` (every alpha, set and strut; ``loops``: each set's
    :class:`~atbmw_tool.simulation.mimo.PreparedLoop`); ``progress(done)`` after each draw."""
    wing, struts = job.wing, job.wing.struts
    n_passive = sum(1 for m in wing.truss.members if not m.active)
    dt = next(iter(loops.values())).dt
    limits = wing.limits()
    rows = []
    for k, draw in enumerate(draws):
        w = drawn_wing(wing, draw_factors(n_passive, job.percent, job.seed, draw))
        for alpha in job.alphas:
            plant = w.plant(float(alpha))
            sampled = zoh(np.asarray(plant.A), np.asarray(plant.B), dt)
            runs = {label: loop for label, loop in loops.items()}
            if job.bound:
                runs[BOUND] = bound_loop(plant, dt, limits)
            for label, loop in runs.items():
                metrics, rho = run_set(loop, plant, sampled, job, job.bases[label])
                rows += [{"set": label, "alpha": float(alpha), "draw": int(draw), "strut": s,
                          **m, "spectral_radius": rho} for s, m in zip(struts, metrics)]
        if progress is not None:
            progress(k + 1)
    return rows
