"""A realistic set of position actuators, as a new user would bring them (fixed seed).

Each case is a nominal model ``K / (p(s) (tau s + 1))`` and a true plant that adds some
of: an input delay of 0.5-5 ms (2nd-order Pade), a drive pole, a lightly damped
resonance (zeta 0.02-0.1) and a +-30 % gain error. ``p(s)`` is ``s`` (integrating, half
the set), ``s - a`` with ``a`` in 0.1..25 rad/s (slightly unstable, a quarter) or
``s + a`` with ``a`` in 1..30 rad/s (stable, a quarter); ``K`` in 1..1e4, ``tau`` in
5 ms..0.5 s, outputs in mm or m. The asked bandwidth ``W`` is a fifth to a tenth of the
lowest un-modelled dynamics (the delay counts at ``1/T``); the drive pole sits at 5-20x
``W`` and the resonance at 5-30x (the lowest one at 5-10x). The targets are PM 45 deg,
GM 6 dB and ``dt`` 1 ms.

Plain numpy: the realizations are series connections of small blocks (well scaled
whatever ``K``), built without atbmw's numerics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from atbmw_tool.models import Signal, StateSpaceModel

SEED = 20250919
N_CASES = 24
DT = 1e-3
#: Assumed input range of every actuator (the set has no drive data): +-10 V.
INPUT_RANGE = 20.0


@dataclass(frozen=True)
class Case:
    name: str
    family: str          # "integrating", "unstable", "stable"
    nominal: StateSpaceModel
    true: StateSpaceModel
    bandwidth: float
    extras: dict         # what the true plant adds: delay [s], drive [rad/s], resonance, gain


def _block(num, den):
    """Controllable-canonical (A, B, C, D) of a proper num/den (den monic after scaling)."""
    num, den = np.atleast_1d(np.asarray(num, float)), np.atleast_1d(np.asarray(den, float))
    num, den = num / den[0], den / den[0]
    n = den.size - 1
    num = np.concatenate([np.zeros(n + 1 - num.size), num])
    D = num[0]
    rem = num[1:] - D * den[1:]
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1] = -den[1:][::-1]
    B = np.zeros((n, 1))
    B[-1, 0] = 1.0
    C = rem[::-1].reshape(1, n)
    return A, B, C, np.array([[D]])


def _series(blocks):
    """Blocks in series, first block first (its output feeds the next)."""
    A, B, C, D = blocks[0]
    for A2, B2, C2, D2 in blocks[1:]:
        n1, n2 = A.shape[0], A2.shape[0]
        A = np.block([[A, np.zeros((n1, n2))], [B2 @ C, A2]])
        B = np.vstack([B, B2 @ D])
        C = np.hstack([D2 @ C, C2])
        D = D2 @ D
    return A, B, C, D


def _model(blocks, unit, name):
    A, B, C, D = _series(blocks)
    # diagonal scaling: every state of comparable size (K up to 1e4, poles up to 1e4 rad/s)
    s = np.maximum(np.abs(B[:, 0]), 1e-3)
    T = np.diag(s)
    Ti = np.diag(1 / s)
    return StateSpaceModel(A=Ti @ A @ T, B=Ti @ B, C=C @ T, D=D, name=name,
                           input=Signal("voltage", "V"), output=Signal("position", unit))


def _nominal_blocks(family, a, tau, K):
    lag = _block([1.0], [tau, 1.0])
    if family == "integrating":
        pole = _block([K], [1.0, 0.0])
    elif family == "unstable":
        pole = _block([K], [1.0, -a])
    else:
        pole = _block([K], [1.0, a])
    return [lag, pole]


def _draw(rng, i):
    family = ("integrating", "unstable", "integrating", "stable")[i % 4]
    tau = 10 ** rng.uniform(np.log10(0.005), np.log10(0.5))
    K = 10 ** rng.uniform(0, 4)
    unit = "mm" if i % 3 else "m"
    a = 0.0
    if family == "unstable":
        a = 10 ** rng.uniform(np.log10(0.1), np.log10(25))
    elif family == "stable":
        a = 10 ** rng.uniform(0, np.log10(30))
    # a bandwidth a servo engineer would ask: around the lag's corner, above an unstable pole
    W = float(np.clip(rng.uniform(0.7, 2.5) / tau, max(3.0, 3.0 * a), 60.0))
    kinds = [k for k in ("delay", "drive", "resonance", "gain") if rng.uniform() < 0.55]
    dyn = [k for k in kinds if k != "gain"] or [("delay", "drive", "resonance")[i % 3]]
    kinds = sorted(set(kinds) | set(dyn))
    lowest = dyn[int(rng.integers(len(dyn)))]
    hi = {"delay": 10.0, "drive": 20.0, "resonance": 30.0}
    ratio = {k: (rng.uniform(5, 10) if k == lowest else rng.uniform(5, hi[k])) for k in dyn}
    extras = {}
    if "delay" in ratio:
        T = 1.0 / (ratio["delay"] * W)
        if not 0.5e-3 <= T <= 5e-3:  # keep the delay physical: move W instead
            T = float(np.clip(T, 0.5e-3, 5e-3))
            W = 1.0 / (ratio["delay"] * T)
        extras["delay"] = T
    if "drive" in ratio:
        extras["drive"] = ratio["drive"] * W
    if "resonance" in ratio:
        extras["resonance"] = ratio["resonance"] * W
        extras["zeta"] = rng.uniform(0.02, 0.1)
    if "gain" in kinds:
        extras["gain"] = 1.0 + rng.choice([-1, 1]) * rng.uniform(0.1, 0.3)
    return family, tau, K, unit, a, W, extras


def make_case(i: int, rng) -> Case:
    family, tau, K, unit, a, W, extras = _draw(rng, i)
    name = f"act{i:02d}"
    nominal = _model(_nominal_blocks(family, a, tau, K), unit, name)
    blocks = []
    if "delay" in extras:
        T = extras["delay"]
        blocks.append(_block([T ** 2 / 12, -T / 2, 1.0], [T ** 2 / 12, T / 2, 1.0]))
    if "drive" in extras:
        blocks.append(_block([1.0], [1.0 / extras["drive"], 1.0]))
    if "resonance" in extras:
        wr, z = extras["resonance"], extras["zeta"]
        blocks.append(_block([wr ** 2], [1.0, 2 * z * wr, wr ** 2]))
    Kt = K * extras.get("gain", 1.0)
    blocks += _nominal_blocks(family, a, tau, Kt)
    true = _model(blocks, unit, f"{name}_true")
    return Case(name=name, family=family, nominal=nominal, true=true, bandwidth=float(W),
                extras=extras)


def realistic_set(seed: int = SEED, n: int = N_CASES) -> list[Case]:
    """The ``n`` cases of the set, reproducible from ``seed``."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    return [make_case(i, rng) for i in range(n)]


def noise_targets(case) -> dict:
    """``noise_std`` 0.1 % of the actuator's output range and ``u_noise_rms`` 5 % of its
    input range, under stated assumptions (the set records neither range): the input range
    is :data:`INPUT_RANGE` (+-10 V) and the output range the amplitude that a full-range
    sinusoid at the design bandwidth ``W`` drives through the nominal model,
    ``INPUT_RANGE |P(jW)|`` (53 mm for 40/(s (0.02 s + 1)) at 15 rad/s).
    """
    m = case.nominal
    s = 1j * case.bandwidth
    P = (m.C @ np.linalg.solve(s * np.eye(m.n_states) - m.A, m.B))[0, 0]
    return {"noise_std": 1e-3 * INPUT_RANGE * abs(P), "u_noise_rms": 0.05 * INPUT_RANGE}
