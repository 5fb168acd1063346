"""A real, well-conditioned state-space realization of a zero-pole-gain transfer function.

``G(s) = k prod(s - z_i) / prod(s - p_j)`` is realized as a series of first- and second-order
real sections, each pole (or conjugate pair of poles) with the zeros nearest to it: a real
pole as ``[p]``, a complex pair ``sigma +- j omega`` in the rotation form
``[[sigma, omega], [-omega, sigma]]``, two real poles sharing a complex pair of zeros in a
triangular form. The chain's state matrix is then balanced by a diagonal similarity
(:func:`scipy.linalg.matrix_balance`), so no entry grows like the coefficients of the
expanded polynomials do in a companion form (a 7th-order actuator chain in mm/V has
companion coefficients above 1e15; its sections' entries stay near its poles' magnitudes).
"""

from __future__ import annotations

import numpy as np

from ..errors import DesignError
from .connect import series

__all__ = ["zpk_realization", "conjugate_pairs"]


def conjugate_pairs(roots, what: str) -> tuple[list[float], list[complex]]:
    """``(real roots, complex roots with positive imaginary part)`` of a real polynomial's roots.

    A complex root without its conjugate raises :class:`~atbmw_tool.errors.DesignError`
    naming ``what`` (``"zeros"``, ``"poles"``).

    Examples
    --------
    >>> conjugate_pairs([-1.0, complex(-2, 3), complex(-2, -3)], "poles")
    ([-1.0], [(-2+3j)])
    """
    r = np.atleast_1d(np.asarray(roots, dtype=complex)).ravel()
    if not np.isfinite(r).all():
        raise DesignError(f"the {what} must be finite", field=what)
    scale = np.maximum(1.0, np.abs(r))
    real = np.abs(r.imag) <= 1e-12 * scale
    upper, lower = list(r[~real & (r.imag > 0)]), list(r[~real & (r.imag < 0)])
    for z in upper:
        j = int(np.argmin([abs(np.conj(z) - w) for w in lower])) if lower else -1
        if j < 0 or abs(np.conj(z) - lower[j]) > 1e-9 * max(1.0, abs(z)):
            raise DesignError(f"the {what} have {z:.6g} without its conjugate", field=what,
                              hint="give complex roots in conjugate pairs ([re, im] and [re, -im])")
        lower.pop(j)
    if lower:
        raise DesignError(f"the {what} have {lower[0]:.6g} without its conjugate", field=what,
                          hint="give complex roots in conjugate pairs ([re, im] and [re, -im])")
    return [float(x) for x in r[real].real], sorted((complex(z) for z in upper),
                                                   key=lambda z: (abs(z), z.imag))


def _groups(real_poles, pole_pairs, real_zeros, zero_pairs):
    """Sections ``[(poles, zeros)]``: each conjugate zero pair with the nearest two-pole group
    (a pole pair, else two real poles merged), then each real zero with the nearest group
    that has room."""
    groups = [([p, np.conj(p)], []) for p in pole_pairs] + [([p], []) for p in real_poles]
    for z in zero_pairs:
        free = [g for g in groups if len(g[0]) == 2 and not g[1]]
        if not free:
            singles = sorted((g for g in groups if len(g[0]) == 1 and not g[1]),
                             key=lambda g: abs(g[0][0] - z))
            a, b = singles[0], singles[1]
            del groups[next(i for i, g in enumerate(groups) if g is b)]  # equal poles: by identity
            a[0].append(b[0][0])
            free = [a]
        g = min(free, key=lambda g: abs(g[0][0] - z))
        g[1].extend([z, np.conj(z)])
    for z in sorted(real_zeros, key=abs):
        room = [g for g in groups if len(g[1]) < len(g[0])]
        g = min(room, key=lambda g: min(abs(p - z) for p in g[0]))
        g[1].append(z)
    return groups


def _section(poles, zeros):
    """Monic ``prod(s - z) / prod(s - p)`` of one or two poles in a real form."""
    num = np.real(np.poly(zeros)) if zeros else np.ones(1)
    den = np.real(np.poly(poles))
    n = den.size - 1
    d = 1.0 if num.size == den.size else 0.0
    rem = np.concatenate([np.zeros(den.size - num.size), num]) - d * den  # strictly proper part
    if n == 1:
        r = rem[1]
        A = np.array([[float(np.real(poles[0]))]])
        B, C = np.array([[np.sqrt(abs(r))]]), np.array([[np.sign(r) * np.sqrt(abs(r))]])
        return A, B, C, np.array([[d]])
    b1, b0 = rem[1], rem[2]
    p = poles[0]
    if abs(np.imag(p)) > 0:
        sigma, omega = float(np.real(p)), abs(float(np.imag(p)))
        A = np.array([[sigma, omega], [-omega, sigma]])
        c = np.array([(b0 + b1 * sigma) / omega, b1])
    else:
        p1, p2 = sorted(float(np.real(x)) for x in poles)
        a = max(abs(p1), abs(p2), 1.0)
        A = np.array([[p1, a], [0.0, p2]])
        c = np.array([(b0 + b1 * p1) / a, b1])
    beta = np.sqrt(np.linalg.norm(c)) or 1.0
    return A, np.array([[0.0], [beta]]), (c / beta).reshape(1, 2), np.array([[d]])


def _normalization(poles, zeros) -> float:
    """``prod |p| / prod |z|`` over the nonzero roots: the section times it is of order one."""
    big = [abs(x) for x in poles if abs(x) > 0]
    small = [abs(x) for x in zeros if abs(x) > 0]
    return float(np.prod(big) / np.prod(small)) if big or small else 1.0


def zpk_realization(zeros, poles, gain: float) -> tuple:
    """``(A, B, C, D)`` of ``G(s) = gain prod(s - z_i) / prod(s - p_j)``, real and balanced.

    The realization is a series of first- and second-order real sections (each pole or
    conjugate pole pair with its nearest zeros; see the module docstring),
    the gain spread evenly over them, and the chain's ``A`` balanced by a diagonal
    similarity (:func:`scipy.linalg.matrix_balance`, powers of two, so exact), with one
    scalar making ``|B| = |C|``. It is never the companion form of the expanded
    polynomials, whose coefficients overflow the spec bound for a stiff chain.

    Parameters
    ----------
    zeros, poles : sequence of complex
        The roots; complex ones in conjugate pairs. At most as many zeros as poles.
    gain : float
        ``k``, the factor in front of the monic products (not the static gain).

    Returns
    -------
    A, B, C, D : arrays
        ``(n, n), (n, 1), (1, n), (1, 1)`` with ``n = len(poles)``.

    Raises
    ------
    DesignError
        No pole, more zeros than poles (improper), a complex root without its conjugate,
        a non-finite root, or a zero or non-finite gain (field ``zeros``, ``poles``, ``gain``).

    Examples
    --------
    The lead screw ``11.36 / (s (s + 14.75))`` behind a drive pole at 2000 rad/s:

    >>> import numpy as np
    >>> from atbmw_tool.lti.freqresp import siso_response
    >>> A, B, C, D = zpk_realization([], [0.0, -14.75, -2000.0], 11.36 * 2000)
    >>> s = 1j * 10.0
    >>> G = siso_response(A, B, C, D, np.array([s]))[0]
    >>> bool(abs(G - 11.36 * 2000 / (s * (s + 14.75) * (s + 2000))) < 1e-12 * abs(G))
    True
    >>> sorted(np.linalg.eigvals(A).real.round(6).tolist())
    [-2000.0, -14.75, 0.0]
    """
    real_p, pairs_p = conjugate_pairs(poles, "poles")
    real_z, pairs_z = conjugate_pairs(zeros, "zeros")
    n_p, n_z = len(real_p) + 2 * len(pairs_p), len(real_z) + 2 * len(pairs_z)
    if n_p == 0:
        raise DesignError("a zpk model needs at least one pole", field="poles")
    if n_z > n_p:
        raise DesignError(f"the zpk model is improper ({n_z} zeros, {n_p} poles)", field="zeros",
                          hint="give at most as many zeros as poles")
    if not (np.isfinite(gain) and gain != 0):
        raise DesignError(f"the gain must be a finite nonzero number, got {gain}", field="gain")
    groups = sorted(_groups(real_p, pairs_p, real_z, pairs_z), key=lambda g: abs(g[0][0]))
    rest = float(gain) / np.prod([_normalization(*g) for g in groups])
    share = abs(rest) ** (1.0 / len(groups))
    sys = None
    for i, (ps, zs) in enumerate(groups):
        A, B, C, D = _section(ps, zs)
        g = _normalization(ps, zs) * share * (np.sign(rest) if i == 0 else 1.0)
        sec = (A, B, C * g, D * g)
        sys = sec if sys is None else series(sys, sec)
    return _balanced(*sys)


def _balanced(A, B, C, D) -> tuple:
    """``T^-1 A T``, ``T^-1 B / a``, ``a C T`` with ``T`` diagonal (scipy's balancing) and ``a``
    the scalar that equalizes ``|B|`` and ``|C|``."""
    import scipy.linalg as sla

    _, (scale, _) = sla.matrix_balance(A, permute=False, separate=True)
    Ab = A * (1.0 / scale)[:, None] * scale[None, :]
    Bb, Cb = B / scale[:, None], C * scale[None, :]
    nb, nc = np.linalg.norm(Bb), np.linalg.norm(Cb)
    a = np.sqrt(nb / nc) if nb > 0 and nc > 0 else 1.0
    return Ab, Bb / a, Cb * a, np.array(D, dtype=float)
