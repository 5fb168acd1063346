"""An independent judge of the sampled loop, and a simple PIDF search that proves feasibility.

Nothing here uses atbmw's margins, discretization or search. The plant is discretized by
python-control's ``c2d(P, dt, 'zoh')``; a PIDF by ``c2d(C, dt, 'zoh')`` of its transfer
function (what ``PidController.as_lti(dt)`` must equal); any other controller enters as
the discrete state space that runs (``controller.as_lti(dt)``), converted to python-control.
The loop ``L = C_d P_d`` (broken at the plant input) is evaluated on a dense grid of the unit
circle by python-control's formula on python-control's matrices (one stacked solve,
spot-checked against python-control's own evaluation: see :func:`_resp`), crossings are
refined by ``scipy.optimize.brentq`` on python-control's own evaluation, stability comes
from python-control's closed-loop poles.

:func:`feasible_pidf` is a plain scipy ``differential_evolution`` over four normalized
PIDF gains that maximizes the worst normalized slack of the same targets and guards
(PM, two-sided GM, Ms, delay margin, bandwidth +-10 %, crossover below 6x the bandwidth,
controller and moved closed-loop poles within 0.5/dt, sampled stability) on the nominal
and the true plant -- a feasibility certificate made without atbmw's search.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
from scipy.optimize import brentq, differential_evolution

UNMOVED = 0.05
RATE = 0.5


def plant_ct(model):
    return ct.ss(model.A, model.B, model.C, model.D)


def plant_d(model, dt):
    """``c2d(P, dt, 'zoh')`` times ``z^-m`` for the model's input delay ``m dt`` (whole
    samples only: anything else is refused, never ignored)."""
    Pd = ct.c2d(plant_ct(model), dt, "zoh")
    m = round(getattr(model, "delay", 0.0) / dt)
    assert abs(getattr(model, "delay", 0.0) - m * dt) < 1e-12, "a delay of whole samples only"
    return Pd * ct.tf([1.0], [1.0] + [0.0] * m, dt) if m else Pd


def pidf_tf(KP, KI, KD, N):
    """``C(s) = K_P + K_I/s + K_D N s/(s + N)`` as a python-control transfer function."""
    s = ct.tf("s")
    return KP + KI / s + KD * N * s / (s + N)


def pidf_d(KP, KI, KD, N, dt):
    """The PIDF's ``c2d(C, dt, 'zoh')``, as a state space (polynomials lose the accuracy
    near ``z = 1`` that the margins need)."""
    return ct.c2d(ct.ss(pidf_tf(KP, KI, KD, N)), dt, "zoh")


def controller_yu(ctrl, dt):
    """The discrete feedback controller ``u / (-y)`` that runs, in python-control."""
    if getattr(ctrl, "kind", "") == "pid":
        return pidf_d(ctrl.K_P, ctrl.K_I, ctrl.K_D, ctrl.N, dt)
    k = ctrl.as_lti(dt)
    return -ct.ss(k.A, k.B[:, 1:2], k.C[0:1], k.D[0:1, 1:2], dt)


def controller_ru(ctrl, dt):
    """The discrete controller with inputs ``(r, y)`` and output ``u``.

    A PIDF ``u = C_r r - C y`` with the set-point weights, ``C_r = b K_P + K_I/s +
    c K_D N s/(s + N)``: each path the ``c2d(., dt, 'zoh')`` of its transfer function."""
    if getattr(ctrl, "kind", "") == "pid":  # u = K_I/s (r - y) + R(s) r - Y(s) y
        s = ct.tf("s")
        KP, KI, KD, N = ctrl.K_P, ctrl.K_I, ctrl.K_D, ctrl.N
        integral = ct.c2d(ct.ss([[0.0]], [[KI, -KI]], [[1.0]], [[0.0, 0.0]]), dt, "zoh")
        paths = [integral]
        b, c = getattr(ctrl, "b", 1.0), getattr(ctrl, "c", 1.0)
        for gain, weight_p, weight_d, col in ((1.0, b, c, 0), (-1.0, 1.0, 1.0, 1)):
            path = gain * (weight_p * KP + (weight_d * KD * N * s / (s + N) if KD else 0))
            d = ct.c2d(ct.ss(path), dt, "zoh")
            B = np.zeros((d.nstates, 2))
            D = np.zeros((1, 2))
            B[:, col:col + 1], D[:, col:col + 1] = d.B, d.D
            paths.append(ct.ss(d.A, B, d.C, D, dt))
        return ct.parallel(*paths)
    k = ctrl.as_lti(dt)
    return ct.ss(k.A, k.B[:, 0:2], k.C[0:1], k.D[0:1, 0:2], dt)


def _resp_control(sys, z):
    """python-control's own evaluation of a SISO ``sys`` at the points ``z``."""
    return np.asarray(sys(z), dtype=complex).ravel()


#: Points per batched solve (bounds the memory of the stacked ``z I - A``).
_CHUNK = 4096
#: Every this many points of a grid, python-control's evaluation is compared with the batch.
_SPOT = 1000


def _resp(sys, w, dt):
    """``sys(exp(j w dt))`` of a SISO python-control system on the points ``w``.

    On a grid this is python-control's formula ``C (z I - A)^-1 B + D`` (``StateSpace.horner``
    without slycot solves it point by point in a Python loop) as one stacked LAPACK solve
    per chunk, on python-control's own matrices, and checked against python-control's
    evaluation every ``_SPOT`` points to 1e-9 (relative): the same numbers at a hundredth of
    the cost. Single points, one-state systems and singular points (a pole on the grid) are
    left to python-control.
    """
    z = np.exp(1j * np.asarray(w, dtype=float).ravel() * dt)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    if z.size < 2 * _SPOT or n < 2 or B.shape[1] != 1 or C.shape[0] != 1:
        return _resp_control(sys, z)
    out = np.empty(z.size, dtype=complex)
    eye = np.eye(n)
    for a in range(0, z.size, _CHUNK):
        zc = z[a:a + _CHUNK]
        try:
            x = np.linalg.solve(zc[:, None, None] * eye - A, np.broadcast_to(B, (zc.size, n, 1)))
        except np.linalg.LinAlgError:
            out[a:a + _CHUNK] = _resp_control(sys, zc)
            continue
        out[a:a + _CHUNK] = (C @ x)[:, 0, 0] + D[0, 0]
    spot = np.r_[0:z.size:_SPOT, z.size - 1]
    ref = _resp_control(sys, z[spot])
    assert np.allclose(out[spot], ref, rtol=1e-9, atol=0), "the batch differs from python-control"
    return out


def judge(Cyu, K, model, dt):
    """Margins of the sampled loop on a plant: dict of PM (deg), GM (two-sided, the smallest
    ``|dB|``), Ms, DM (s), bandwidth (``r -> y``, rad/s), stable, radius, crossover.

    ``Cyu`` is the feedback controller ``u/(-y)``, ``K`` the controller ``(r, y) -> u``."""
    Pd = plant_d(model, dt)
    L = Cyu * Pd
    cl_poles = ct.poles(ct.feedback(L, 1))
    stable = bool(np.all(np.abs(cl_poles) < 1))
    nyq = math.pi / dt
    w = np.unique(np.concatenate([np.geomspace(1e-3, nyq * 0.999, 40000),
                                  nyq * (1 - np.geomspace(1e-3, 1e-9, 200)), [nyq]]))
    Lw = _resp(L, w, dt)
    f_mag = lambda x: math.log(abs(_resp(L, [x], dt)[0]))  # noqa: E731
    wgc = _roots(f_mag, w, np.log(np.abs(Lw)))
    pms = [math.degrees(np.angle(-_resp(L, [x], dt)[0])) for x in wgc]
    f_im = lambda x: float(_resp(L, [x], dt)[0].imag)  # noqa: E731
    wpc = [x for x in _roots(f_im, w[:-1], Lw[:-1].imag) if _resp(L, [x], dt)[0].real < 0]
    gms = [abs(20 * math.log10(abs(_resp(L, [x], dt)[0]))) for x in wpc]
    v = complex(np.asarray(L(-1.0)).ravel()[0])  # z = -1: L is real there
    if v.real < 0:
        gms.append(abs(20 * math.log10(abs(v))))
    Ms = _refine_max(lambda x: abs(1 / (1 + _resp(L, [x], dt)[0])), w,
                     int(np.argmax(np.abs(1 / (1 + Lw)))))

    Kc = ct.ss(K.A, K.B, K.C, K.D, dt, inputs=["r", "y"], outputs=["u"])
    Pc = ct.ss(Pd.A, Pd.B, Pd.C, Pd.D, dt, inputs=["u"], outputs=["y"])
    Try = ct.interconnect([Kc, Pc], inplist=["r"], outlist=["y"])

    def T(x):
        return _resp(Try, x, dt)

    Tw = T(w)
    # MATLAB bandwidth: 3 dB below the DC gain (at z = 1)
    level = abs(complex(np.asarray(Try(1.0)).ravel()[0])) * 10 ** (-3 / 20)
    below = np.flatnonzero(np.abs(Tw) < level)
    bw = math.inf
    if below.size:
        j = int(below[0])
        bw = brentq(lambda x: abs(T([x])[0]) - level, w[j - 1], w[j], xtol=1e-12)
    dms = [math.radians(p % 360) / x for p, x in zip(pms, wgc)]
    return {"stable": stable, "radius": float(np.max(np.abs(cl_poles))),
            "PM": min(pms, key=abs) if pms else math.inf,
            "GM": min(gms) if gms else math.inf, "Ms": Ms,
            "DM": min(dms) if dms else math.inf, "bandwidth": bw,
            "crossover": max(wgc) if wgc else 0.0, "phase_crossovers": wpc}


def _roots(f, w, v):
    out = []
    idx = np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)
    for i in idx:
        a, b = f(w[i]), f(w[i + 1])
        if a * b < 0:
            out.append(brentq(f, w[i], w[i + 1], xtol=1e-12 * w[i]))
    return out


def _refine_max(f, w, i):
    from scipy.optimize import minimize_scalar

    lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
    r = minimize_scalar(lambda x: -f(x), bounds=(lo, hi), method="bounded",
                        options={"xatol": 1e-10 * hi})
    return max(-r.fun, f(w[i]))


def moved_fastest(C_s, model):
    """Fastest continuous closed-loop pole that is not within 5 % of a stable plant pole."""
    P = plant_ct(model)
    cl = ct.poles(ct.feedback(C_s * P, 1))
    pp = np.linalg.eigvals(model.A)
    pp = pp[pp.real < 0]
    moved = [p for p in cl if not np.any(np.abs(p - pp) <= UNMOVED * np.abs(pp))]
    return max([abs(p) for p in moved], default=0.0)


# ----------------------------------------------------------------- the feasibility search

def _fast_figures(gains, Pw_list, w, dt, W):
    """Grid figures of a PIDF (numpy, for the search only; the result is judged above)."""
    KP, KI, KD, N = gains
    z = np.exp(1j * w * dt)
    a = math.exp(-N * dt)
    C = KP + KI * dt / (z - 1) + KD * N * (z - 1) / (z - a)
    out = []
    for Pw in Pw_list:
        L = C * Pw
        with np.errstate(all="ignore"):
            S = 1 / (1 + L)
            mag = np.abs(L)
            lg = np.log(mag)
            cross = np.flatnonzero(np.sign(lg[:-1]) != np.sign(lg[1:]))
            pm = [180 + math.degrees(np.angle(L[i])) for i in cross]
            pm = [((p + 180) % 360) - 180 for p in pm]
            ph = np.flatnonzero((np.sign(L.imag[:-1]) != np.sign(L.imag[1:])) & (L.real[:-1] < 0))
            gm = [abs(20 * math.log10(mag[i])) for i in ph]
            T = np.abs(L / (1 + L))
            b = np.flatnonzero(T < 10 ** (-3 / 20))
            out.append({"pm": min(pm, key=abs) if pm else 90, "gm": min(gm) if gm else 60,
                        "ms": float(np.max(np.abs(S))),
                        "dm": min([math.radians(p % 360) / w[i] for p, i in zip(pm, cross)],
                                  default=1.0),
                        "bw": w[b[0]] if b.size else math.inf,
                        "wc": w[cross].max() if cross.size else 0.0})
    return out


def _slack(gains, P_list, Pw_list, w, dt, W, tg):
    KP, KI, KD, N = gains
    if N > RATE / dt:
        return -1 - (N * dt - RATE)
    z_stable = []
    for P in P_list:
        Pd = P["d"]
        # sampled closed-loop stability: characteristic polynomial of the discrete loop
        a = math.exp(-N * dt)
        num_c = np.polyadd(np.polyadd(np.polymul([KP], np.polymul([1, -1], [1, -a])),
                                      np.polymul([KI * dt], [1, -a])),
                           np.polymul([KD * N], np.polymul([1, -1], [1, -1])))
        den_c = np.polymul([1, -1], [1, -a])
        char = np.polyadd(np.polymul(den_c, Pd[1]), np.polymul(num_c, Pd[0]))
        z_stable.append(np.max(np.abs(np.roots(char))))
    if max(z_stable) >= 1:
        return -1 - (max(z_stable) - 1)
    figs = _fast_figures(gains, Pw_list, w, dt, W)
    s = [1 - abs(figs[0]["bw"] / W - 1) / 0.1]
    for f in figs:
        s += [f["pm"] / tg["pm"] - 1, f["gm"] / tg["gm"] - 1, 1 - f["ms"] / tg["ms"],
              f["dm"] / tg["dm"] - 1, 1 - f["wc"] / (6 * W)]
    return min(s)


def feasible_pidf(nominal, true, W, dt, *, pm=45.0, gm=6.0, ms=2.0, dm=None, seed=0,
                  margin=0.01):
    """A PIDF meeting every target with normalized slack >= ``margin`` on the grid, found by
    scipy's differential evolution, or None. Returns ``(KP, KI, KD, N)``."""
    tg = {"pm": pm, "gm": gm, "ms": ms, "dm": 2 * dt if dm is None else dm}
    nyq = math.pi / dt
    w = np.unique(np.concatenate([np.geomspace(W / 1000, nyq * 0.9999, 3000), [nyq]]))
    P_list, Pw_list = [], []
    for m in (nominal, true):
        Pd = ct.c2d(ct.tf(plant_ct(m)), dt, "zoh")
        num, den = np.asarray(Pd.num[0][0], float), np.asarray(Pd.den[0][0], float)
        P_list.append({"d": (num, den)})
        Pw_list.append(np.polyval(num, np.exp(1j * w * dt)) / np.polyval(den, np.exp(1j * w * dt)))
    scale = 1.0 / abs(np.interp(W, w, np.abs(Pw_list[0])))

    def gains(x):
        return (10 ** x[0] * scale, 10 ** x[1] * scale * W, 10 ** x[2] * scale / W,
                10 ** x[3] * W)

    best = {"x": None, "s": -np.inf}

    def cost(x):
        s = _slack(gains(x), P_list, Pw_list, w, dt, W, tg)
        if s > best["s"]:
            best.update(x=x.copy(), s=s)
        return -s

    bounds = [(-1.5, 1.5), (-2.5, 1.0), (-2.5, 1.0), (-0.5, math.log10(RATE / (dt * W)))]
    differential_evolution(cost, bounds, seed=seed, popsize=20, maxiter=150, tol=1e-8,
                           polish=False, callback=lambda *a, **k: best["s"] >= margin)
    return gains(best["x"]) if best["s"] >= margin else None, best["s"]


# ----------------------------------------------------------------- an observer-based proof

def lqg_controller(model, qy, qi, qn):
    """An integral-action LQG servo from python-control's ``lqr`` and ``lqe`` (continuous,
    inputs ``(r, y)``, output ``u``): ``x_hat' = A x_hat + B u + L (y - C x_hat)``,
    ``x_w' = r - y``, ``u = -K_x x_hat - K_w x_w + K_r r``."""
    A, B, C = model.A, model.B, model.C
    n = A.shape[0]
    Aa = np.block([[A, np.zeros((n, 1))], [-C, np.zeros((1, 1))]])
    Ba = np.vstack([B, np.zeros((1, 1))])
    Q = np.zeros((n + 1, n + 1))
    Q[:n, :n] = qy * C.T @ C
    Q[n, n] = qi
    K, _, _ = ct.lqr(Aa, Ba, Q, np.eye(1))
    Kx, Kw = K[:, :n], K[:, n:]
    Lg, _, _ = ct.lqe(A, B, C, qn * np.eye(1), np.eye(1))
    Kr = -np.linalg.inv(C @ np.linalg.solve(A - B @ Kx, B))
    Ak = np.block([[A - B @ Kx - Lg @ C, -B @ Kw], [np.zeros((1, n)), np.zeros((1, 1))]])
    Bk = np.block([[B @ Kr, Lg], [np.ones((1, 1)), -np.ones((1, 1))]])
    Ck = np.hstack([-Kx, -Kw])
    Dk = np.hstack([Kr, np.zeros((1, 1))])
    return ct.ss(Ak, Bk, Ck, Dk)


def _lqg_slack(x, nominal, true, W, dt, tg, g0, w):
    try:
        k = lqg_controller(nominal, 10 ** x[0] / g0 ** 2, 10 ** x[1] * W ** 2 / g0 ** 2,
                           10 ** x[2] / g0 ** 2)
    except Exception:  # noqa: BLE001 - a failed Riccati solve is just a bad candidate
        return -10.0
    pole = np.abs(np.linalg.eigvals(k.A)).max()
    if pole > RATE / dt:
        return -1 - (pole * dt - RATE)
    kd = ct.c2d(k, dt, "zoh")
    s = []
    for i, m in enumerate((nominal, true)):
        Pd = ct.c2d(plant_ct(m), dt, "zoh")
        Cyu = -ct.ss(kd.A, kd.B[:, 1:2], kd.C, kd.D[:, 1:2], dt)
        if np.max(np.abs(ct.poles(ct.feedback(Cyu * Pd, 1)))) >= 1:
            return -5.0
        Lw = _resp(Cyu * Pd, w, dt)
        f = _fast_from_L(Lw, w)
        if i == 0:
            Kc = ct.ss(kd.A, kd.B, kd.C, kd.D, dt, inputs=["r", "y"], outputs=["u"])
            Pc = ct.ss(Pd.A, Pd.B, Pd.C, Pd.D, dt, inputs=["u"], outputs=["y"])
            T = np.abs(_resp(ct.interconnect([Kc, Pc], inplist=["r"], outlist=["y"]), w, dt))
            b = np.flatnonzero(T < T[0] * 10 ** (-3 / 20))
            s.append(1 - abs((w[b[0]] if b.size else np.inf) / W - 1) / 0.1)
        s += [f["pm"] / tg["pm"] - 1, f["gm"] / tg["gm"] - 1, 1 - f["ms"] / tg["ms"],
              f["dm"] / tg["dm"] - 1, 1 - f["wc"] / (6 * W)]
    return min(s)


def _fast_from_L(L, w):
    with np.errstate(all="ignore"):
        mag = np.abs(L)
        lg = np.log(mag)
        cross = np.flatnonzero(np.sign(lg[:-1]) != np.sign(lg[1:]))
        pm = [((180 + math.degrees(np.angle(L[i])) + 180) % 360) - 180 for i in cross]
        ph = np.flatnonzero((np.sign(L.imag[:-1]) != np.sign(L.imag[1:])) & (L.real[:-1] < 0))
        gm = [abs(20 * math.log10(mag[i])) for i in ph]
    return {"pm": min(pm, key=abs) if pm else 90, "gm": min(gm) if gm else 60,
            "ms": float(np.max(np.abs(1 / (1 + L)))),
            "dm": min([math.radians(p % 360) / w[i] for p, i in zip(pm, cross)], default=1.0),
            "wc": w[cross].max() if cross.size else 0.0}


def feasible_lqg(nominal, true, W, dt, *, pm=45.0, gm=6.0, ms=2.0, seed=0, margin=0.01):
    """An LQG servo (python-control ``lqr``/``lqe``, discretized by ``c2d``) meeting every
    target with normalized slack >= ``margin`` on the grid, found by scipy's differential
    evolution over three normalized weights; ``(controller, slack)`` or ``(None, slack)``."""
    tg = {"pm": pm, "gm": gm, "ms": ms, "dm": 2 * dt}
    nyq = math.pi / dt
    w = np.unique(np.concatenate([np.geomspace(W / 300, nyq * 0.9999, 1200), [nyq]]))
    g0 = abs(complex(np.asarray(plant_ct(nominal)(1j * W)).ravel()[0]))
    best = {"x": None, "s": -np.inf}

    def cost(x):
        s = _lqg_slack(x, nominal, true, W, dt, tg, g0, w)
        if s > best["s"]:
            best.update(x=np.array(x), s=s)
        return -s

    differential_evolution(cost, [(-3, 4), (-4, 2), (-1, 6)], seed=seed, popsize=12,
                           maxiter=40, tol=1e-8, polish=False,
                           callback=lambda *a, **k: best["s"] >= margin)
    if best["s"] < margin:
        return None, best["s"]
    x = best["x"]
    k = lqg_controller(nominal, 10 ** x[0] / g0 ** 2, 10 ** x[1] * W ** 2 / g0 ** 2,
                       10 ** x[2] / g0 ** 2)
    return k, best["s"]


# ----------------------------------------------------------------- noise and overshoot

def noise_to_u_rms(ctrl, model, dt, sigma):
    """rms of ``u`` caused by white measurement noise of std ``sigma`` per sample, on the
    sampled loop: ``sigma`` times the H2 norm of ``n -> u`` (the controller reads ``y + n``),
    from the impulse response of python-control's closed loop summed in a plain numpy loop."""
    Ky = -controller_yu(ctrl, dt)                       # u = Ky (y + n)
    Pd = plant_d(model, dt)
    T = ct.feedback(Ky, Pd, sign=+1)                    # n -> u
    A, B, C, D = (np.asarray(m, dtype=float) for m in (T.A, T.B, T.C, T.D))
    radius = float(np.abs(np.linalg.eigvals(A)).max())
    assert radius < 1.0, "the loop must be stable"
    steps = int(np.ceil(np.log(1e-14) / np.log(radius))) + 10
    x = B[:, 0].copy()
    total = float(D[0, 0]) ** 2
    for _ in range(steps):
        total += float(C[0] @ x) ** 2
        x = A @ x
    return sigma * math.sqrt(total)


def step_overshoot(ctrl, model, dt, t_end=3.0):
    """Overshoot (%) of the sampled loop's step ``r -> y`` over its final value (python-control)."""
    K = controller_ru(ctrl, dt)
    Pd = plant_d(model, dt)
    Kc = ct.ss(K.A, K.B, K.C, K.D, dt, inputs=["r", "y"], outputs=["u"])
    Pc = ct.ss(Pd.A, Pd.B, Pd.C, Pd.D, dt, inputs=["u"], outputs=["y"])
    Try = ct.interconnect([Kc, Pc], inplist=["r"], outlist=["y"])
    y = np.asarray(ct.step_response(Try, np.arange(0.0, t_end, dt)).outputs).ravel()
    final = float(np.real(np.asarray(Try(1.0)).ravel()[0]))
    return max(0.0, 100.0 * (y.max() / final - 1.0))
