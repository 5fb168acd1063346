"""The PIDF tuner's search engine: candidates screened on a grid of the exact plant response.

Vectorized over candidates (closed-loop poles by batched eigenvalues); the chosen controller
is verified with :func:`~atbmw_tool.analysis.margins.loop_margins`. See
:mod:`atbmw_tool.tuning.pid_tuning` for the rule it implements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..lti.zeros import transmission_zeros
from ..models import StateSpaceModel
from ..analysis.margins import frequency_grid, loop_margins
from ..lti.connect import feedback
from ..lti.freqresp import siso_response
from ..synthesis.pid import PidController

#: Upper bound on the sensitivity peak max |1/(1 + L)|.
MS_MAX = 2.0
#: Every gain margin must be at least this far from 0 dB (either sign).
GM_MIN_DB = 6.0
#: Without ``wc``, the integral term must be at least this share of ``|C(j wc)|``
#: (for a PI: ``Ti <= ~10/wc``, i.e. at least 5.7 deg of integral lag at crossover).
MIN_INTEGRAL_SHARE = 0.1
#: ``N = PID_FILTER_FACTOR * wc`` for the form ``"pid"``.
PID_FILTER_FACTOR = 10.0

# Search grids: filter N / wc, and K_I / (|C(j wc)| wc).
_N_RATIOS = np.logspace(0.0, 1.0, 11)
_KI_RATIOS = np.logspace(-4.0, 2.0, 37)
# Screening is done on a grid; keep a little away from the limits so the exact check passes.
_SCREEN_MS = MS_MAX * (1 - 2e-3)
_SCREEN_GM_DB = GM_MIN_DB + 0.05
_PM_TOL = 1e-9


def hf_sign(model: StateSpaceModel) -> int:
    """Sign of the first nonzero Markov parameter ``D, CB, CAB, ...``; 0 if all vanish."""
    A, B, C, D = model.A, model.B, model.C, model.D
    if D[0, 0] != 0:
        return 1 if D[0, 0] > 0 else -1
    nA, nB, nC = (max(float(np.linalg.norm(M)), 1e-300) for M in (A, B, C))
    v = B
    for k in range(model.n_states):
        h = float((C @ v)[0, 0])
        if abs(h) > 1e-12 * nC * nB * nA ** k:  # relative to the term's natural scale
            return 1 if h > 0 else -1
        v = A @ v
    return 0


def dc_numerator_sign(model: StateSpaceModel) -> int:
    """Sign of ``n(0)`` for ``P = n(s)/det(sI - A)``; 0 for a zero at the origin.

    With a monic closed-loop characteristic polynomial, integral action needs
    ``K_I n(0) > 0`` (its constant term is ``K_I N n(0)``), whatever the open-loop
    poles -- the DC gain's sign alone is wrong for plants with an unstable pole.
    ``n(0) = det([[-A, B], [-C, D]])`` holds even when ``A`` is singular.
    """
    A, B, C, D = model.A, model.B, model.C, model.D
    z = transmission_zeros(A, B, C, D)
    z = z[np.isfinite(z)]
    scale = max(1.0, float(np.abs(np.linalg.eigvals(A)).max()))
    if z.size and np.abs(z).min() <= 1e-9 * scale:
        return 0
    n0 = np.linalg.det(np.block([[-A, B], [-C, D]]))
    return 1 if n0 > 0 else (-1 if n0 < 0 else 0)


@dataclass
class Cand:
    KP: float
    KI: float
    KD: float
    N: float
    objective: float
    soft: bool
    Ms: float


@dataclass
class _Screen:
    """Screened candidates at one crossover (arrays over candidates)."""

    KP: np.ndarray
    KI: np.ndarray
    KD: np.ndarray
    N: np.ndarray
    hard: np.ndarray
    soft: np.ndarray
    Ms: np.ndarray
    share_ok: np.ndarray
    objective: np.ndarray


class Tuner:
    """Grid screening of PID candidates on one plant (vectorized over candidates).

    ``sigma`` orients every gain: ``sigma K_I > 0`` and ``sigma K_P >= 0`` are required
    (a conventional controller whose integral action has the stabilizing sign), and
    the objective is ``sigma K_I`` (``sigma K_P`` for a PD).
    """

    def __init__(self, model: StateSpaceModel, form: str, b: float, c: float, w_top: float):
        self.model, self.form, self.b, self.c = model, form, b, c
        self.has_i = form in ("pidf", "pid", "pi")
        self.has_d = form in ("pidf", "pid", "pd")
        self.sigma = dc_numerator_sign(model) or hf_sign(model)
        A, B, C, D = model.A, model.B, model.C, model.D
        pz = np.concatenate([np.linalg.eigvals(A), transmission_zeros(A, B, C, D)])
        # The grid must reach well above the fastest derivative filter (10 wc).
        self.w = frequency_grid(pz, w_max=max(1e5, 1e3 * w_top), points_per_decade=100)
        self.jw = 1j * self.w
        self.Pw = siso_response(A, B, C, D, self.jw)
        self.dlog = float(np.max(np.diff(np.log(self.w))))
        self.P0 = complex(siso_response(A, B, C, D, np.array([0.0]))[0])

    def P(self, w: float) -> complex:
        m = self.model
        return complex(siso_response(m.A, m.B, m.C, m.D, np.array([1j * w]))[0])

    # ---- crossover equations
    def gains(self, wc: float, pm: float, N, KI):
        """``(K_P, K_I, K_D)`` arrays putting ``C(j wc) P(j wc) = exp(j(pm - 180 deg))``.

        ``N`` and ``KI`` broadcast; for a PI, ``KI`` is ignored; for a PD it must be 0.
        """
        c = np.exp(1j * (np.radians(pm) - np.pi)) / self.P(wc)
        N = np.atleast_1d(np.asarray(N, dtype=float))
        KI = np.atleast_1d(np.asarray(KI, dtype=float))
        if self.form == "pi":
            KI = np.full(np.broadcast(N, KI).shape, -wc * c.imag)
            return np.full(KI.shape, c.real), KI, np.zeros(KI.shape)
        # Re C = K_P + K_D N wc^2/(wc^2+N^2),  Im C = -K_I/wc + K_D N^2 wc/(wc^2+N^2)
        KD = (c.imag + KI / wc) * (wc ** 2 + N ** 2) / (N ** 2 * wc)
        KP = c.real - KD * N * wc ** 2 / (wc ** 2 + N ** 2)
        KP, KI, KD = np.broadcast_arrays(KP, KI, KD)
        return KP.astype(float), KI.astype(float), KD.astype(float)

    # ---- closed-loop poles, batched
    def stable(self, KP, KI, KD, N) -> np.ndarray:
        m = self.model
        k = KP.size
        nc = int(self.has_i) + int(self.has_d)
        Ac = np.zeros((k, nc, nc))
        Bc = np.zeros((k, nc, 1))
        Cc = np.zeros((k, 1, nc))
        j = 0
        if self.has_i:
            Bc[:, j, 0] = -KI
            Cc[:, 0, j] = 1.0
            j += 1
        if self.has_d:
            Ac[:, j, j] = -N
            Bc[:, j, 0] = -N
            Cc[:, 0, j] = -KD * N
        Dc = -(KP + (KD * N if self.has_d else 0.0))
        # u = C(y) fed back positively; an ill-posed loop (1 - Dc D = 0) counts as unstable
        posed = np.abs(1.0 - Dc * float(m.D[0, 0])) >= 1e-12
        Acl = np.full((k, m.n_states + nc, m.n_states + nc), np.nan)
        if posed.any():
            Acl[posed] = feedback(m, (Ac[posed], Bc[posed], Cc[posed], Dc[posed, None, None]),
                                  sign=1.0)[0]
        ok = np.all(np.isfinite(Acl), axis=(1, 2))
        out = np.zeros(k, dtype=bool)
        if ok.any():
            ev = np.linalg.eigvals(Acl[ok])
            scale = np.maximum(1.0, np.abs(ev).max(axis=1))
            out[ok] = ev.real.max(axis=1) < -1e-9 * scale
        return out

    # ---- screening
    def screen(self, KP, KI, KD, N, wc, pm):
        """Hard and soft feasibility and the grid ``Ms`` of each candidate (arrays)."""
        KP, KI, KD, N = (np.atleast_1d(np.asarray(v, dtype=float))
                         for v in np.broadcast_arrays(KP, KI, KD, N))
        k = KP.size
        finite = np.isfinite(KP) & np.isfinite(KI) & np.isfinite(KD) & np.isfinite(N)
        KP, KI, KD, N = (np.where(finite, v, 0.0) for v in (KP, KI, KD, N))
        jw = self.jw[None, :]
        Cw = KP[:, None] + np.zeros_like(jw)
        if self.has_i:
            Cw = Cw + KI[:, None] / jw
        if self.has_d:
            Cw = Cw + KD[:, None] * N[:, None] * jw / (jw + N[:, None])
        L = Cw * self.Pw[None, :]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            Ms = 1.0 / np.nanmin(np.abs(1.0 + L), axis=1)
            absL = np.abs(L)
            lm = np.log(absL)
            lw = np.log(self.w)
            # Exactly one gain crossover, the design one: |L| > 1 below wc, < 1 above.
            # (Maximizing K_I otherwise drives |L| to touch 1 near wc or to cross
            # again elsewhere, and the design crossover stops being the margin.)
            pos = lm > 0
            flips = pos[:, 1:] != pos[:, :-1]
            n_cross = flips.sum(axis=1)
            rows, idx = np.nonzero(flips)
            design = np.zeros(k, dtype=bool)
            if rows.size:
                a, b_ = lm[rows, idx], lm[rows, idx + 1]
                t = np.clip(a / (a - b_), 0.0, 1.0)
                wx = lw[idx] + t * (lw[idx + 1] - lw[idx])
                near = np.abs(wx - np.log(wc)) < 1.5 * self.dlog
                design[rows[near]] = True
            pm_ok = (n_cross == 1) & design & (lm[:, 0] > 0)
            gm_ok = np.ones(k, dtype=bool)
            im = L.imag
            neg = L.real < 0
            up = im > 0
            rows, idx = np.nonzero((up[:, 1:] != up[:, :-1]) & neg[:, 1:] & neg[:, :-1])
            if rows.size:
                a, b_ = im[rows, idx], im[rows, idx + 1]
                t = np.clip(a / (a - b_), 0.0, 1.0)
                mag = np.abs(L[rows, idx] + t * (L[rows, idx + 1] - L[rows, idx]))
                bad = np.abs(20 * np.log10(mag)) < _SCREEN_GM_DB
                gm_ok[np.unique(rows[bad])] = False
            if not self.has_i and np.isfinite(self.P0):
                L0 = (KP * self.P0).real  # a phase crossover at w = 0
                gm_ok &= ~((L0 < 0) & (np.abs(20 * np.log10(np.abs(L0))) < _SCREEN_GM_DB))
        stable = self.stable(KP, KI, KD, N)
        finite &= self.sigma * KP >= 0
        if self.has_i:
            finite &= self.sigma * KI > 0
        hard = finite & stable & pm_ok
        soft = hard & (Ms <= _SCREEN_MS) & gm_ok
        return hard, soft, np.where(hard, Ms, np.inf)

    def objective(self, KP, KI):
        return self.sigma * (KI if self.has_i else KP)

    def at(self, wc: float, pm: float, coarse: bool = False) -> _Screen | None:
        """Screen the form's candidate set at ``wc`` (None if ``P(j wc)`` is 0 or inf)."""
        Pc = self.P(wc)
        if not (np.isfinite(abs(Pc)) and abs(Pc) > 0):
            return None
        n_ratios = _N_RATIOS[::2] if coarse else _N_RATIOS
        ki_ratios = _KI_RATIOS[::3] if coarse else _KI_RATIOS
        if self.form == "pi":
            N = np.zeros(1)
            KI = np.zeros(1)
        elif self.form == "pd":
            N = n_ratios * wc
            KI = np.zeros_like(N)
        else:
            N0 = np.array([PID_FILTER_FACTOR]) if self.form == "pid" else n_ratios
            Ng, Xg = np.meshgrid(N0 * wc, ki_ratios, indexing="ij")
            N = Ng.ravel()
            KI = self.sigma * Xg.ravel() * wc / abs(Pc)
        KP, KI, KD = self.gains(wc, pm, N, KI)
        hard, soft, Ms = self.screen(KP, KI, KD, N, wc, pm)
        # |C(j wc)| = 1/|P(j wc)| for every candidate, by construction.
        share = self.sigma * KI * abs(Pc) / wc if self.has_i else np.ones(KP.shape)
        return _Screen(KP, KI, KD, N, hard, soft, Ms, share >= MIN_INTEGRAL_SHARE,
                       self.objective(KP, KI))

    def flags(self, wc: float, pm: float, coarse: bool = False):
        """``(soft with share, hard with share, hard)``: is any candidate at ``wc`` so feasible."""
        sc = self.at(wc, pm, coarse)
        if sc is None:
            return False, False, False
        return (bool(np.any(sc.soft & sc.share_ok)), bool(np.any(sc.hard & sc.share_ok)),
                bool(np.any(sc.hard)))

    def candidates(self, wc: float, pm: float, min_share: bool) -> list[Cand]:
        """Candidates at ``wc``, best first: soft-feasible by objective, then hard by Ms."""
        sc = self.at(wc, pm)
        if sc is None:
            return []
        keep = sc.share_ok if min_share else np.ones(sc.hard.shape, dtype=bool)
        hard, soft, obj = sc.hard & keep, sc.soft & keep, sc.objective
        out = []
        if self.form in ("pidf", "pid") and soft.any():
            out += self._refine(wc, pm, min_share)
        for i in np.flatnonzero(soft)[np.argsort(-obj[soft])][:6]:
            out.append(Cand(sc.KP[i], sc.KI[i], sc.KD[i], sc.N[i], obj[i], True, sc.Ms[i]))
        weak = hard & ~soft
        for i in np.flatnonzero(weak)[np.argsort(sc.Ms[weak])][:3]:
            out.append(Cand(sc.KP[i], sc.KI[i], sc.KD[i], sc.N[i], obj[i], False, sc.Ms[i]))
        soft_c = sorted([c for c in out if c.soft], key=lambda c: -c.objective)
        return soft_c + [c for c in out if not c.soft]

    def _largest_ki(self, wc: float, pm: float, N: np.ndarray) -> np.ndarray:
        """Largest soft-feasible ``K_I / (|C(j wc)| wc)`` for each filter ``N`` (nan if none).

        A grid scan finds the last feasible ratio; a bisection (vectorized over the
        filters) then pushes it to the boundary.
        """
        scale = wc / abs(self.P(wc))
        Ng, Xg = np.meshgrid(N, _KI_RATIOS, indexing="ij")
        kp, ki, kd = self.gains(wc, pm, Ng.ravel(), self.sigma * Xg.ravel() * scale)
        feas = self.screen(kp, ki, kd, Ng.ravel(), wc, pm)[1].reshape(Ng.shape)
        found = feas.any(axis=1)
        last = feas.shape[1] - 1 - np.argmax(feas[:, ::-1], axis=1)
        lo = _KI_RATIOS[last]
        hi = lo * (_KI_RATIOS[1] / _KI_RATIOS[0])
        for _ in range(30):
            mid = np.sqrt(lo * hi)
            kp, ki, kd = self.gains(wc, pm, N, self.sigma * mid * scale)
            ok = self.screen(kp, ki, kd, N, wc, pm)[1]
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        return np.where(found, lo, np.nan)

    def _refine(self, wc: float, pm: float, min_share: bool) -> list[Cand]:
        """The largest K_I over the filter range (for "pid": at its fixed filter)."""
        N = np.array([PID_FILTER_FACTOR * wc]) if self.form == "pid" else _N_RATIOS * wc
        x = self._largest_ki(wc, pm, N)
        if self.form != "pid" and np.any(np.isfinite(x)):
            # Local refinement of the filter between the best one's neighbours.
            j = int(np.nanargmax(x))
            extra = np.geomspace(N[max(j - 1, 0)], N[min(j + 1, N.size - 1)], 9)[1:-1]
            extra = extra[~np.isin(extra, N)]
            if extra.size:
                N = np.concatenate([N, extra])
                x = np.concatenate([x, self._largest_ki(wc, pm, extra)])
        if min_share:
            x = np.where(x >= MIN_INTEGRAL_SHARE, x, np.nan)
        scale = wc / abs(self.P(wc))
        out = []
        order = [i for i in np.argsort(-np.nan_to_num(x, nan=-np.inf)) if np.isfinite(x[i])][:3]
        for i in order:
            for frac in (1.0, 0.99, 0.95):
                kp, ki, kd = self.gains(wc, pm, N[i], self.sigma * x[i] * frac * scale)
                _, s, ms = self.screen(kp, ki, kd, N[i], wc, pm)
                if s[0]:
                    out.append(Cand(float(kp[0]), float(ki[0]), float(kd[0]), float(N[i]),
                                     float(self.objective(kp, ki)[0]), True, float(ms[0])))
        return out

    # ---- exact verification
    def verify(self, cand: Cand, wc: float, pm: float):
        """Exact margins of a candidate: ``(controller, margins, hard_ok, soft_ok)`` (a PI's
        ``K_D`` and ``N`` and a PD's ``K_I`` are 0 by the crossover equations)."""
        ctrl = PidController(cand.KP, cand.KI, cand.KD, cand.N, self.b, self.c, self.form)
        m = loop_margins(ctrl, plant=self.model)
        wgc = m.gain_crossover_frequencies
        hard = bool(m.stable and wgc.size == 1 and abs(wgc[0] / wc - 1) < 1e-6
                    and m.phase_margins[0] >= pm - _PM_TOL)
        gm_db = np.abs(20 * np.log10(m.gain_margins))
        soft = bool(hard and m.Ms <= MS_MAX and np.all(gm_db >= GM_MIN_DB))
        return ctrl, m, hard, soft

    def pick(self, wc: float, pm: float, need_soft: bool, min_share: bool):
        """The best exactly verified controller at ``wc`` as ``(ctrl, margins, soft)``, or None."""
        fallback = None
        for cand in self.candidates(wc, pm, min_share)[:10]:
            if need_soft and not cand.soft:
                break
            ctrl, m, hard, soft = self.verify(cand, wc, pm)
            if soft:
                return ctrl, m, True
            if hard and fallback is None:
                fallback = (ctrl, m, False)
        return None if need_soft else fallback


