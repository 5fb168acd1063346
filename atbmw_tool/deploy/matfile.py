"""The sampled controller as matrices for MATLAB/Simulink (``.mat``) and for JSON.

A Simulink *Discrete State-Space* block takes ``A = Ad``, ``B = Bd``, ``C = Cd``,
``D = Dd`` and sample time ``dt`` directly. Inputs are ``[r - y0; y - y0; aw]`` with
``aw = sat(u) - u`` (zero without anti-windup), outputs ``[u - u0; u_c - u0; d_e_hat]``
before saturation; ``limits = [u_min, u_max]`` (``[-Inf, Inf]`` without saturation).

Numerics only: returns dictionaries, writes nothing.
"""

from __future__ import annotations

import numpy as np

from .realization import DiscreteController

__all__ = ["matrices", "mat_variables", "json_document"]

INPUTS = ("r", "y", "aw")
OUTPUTS = ("u", "u_c", "d_e_hat")


def matrices(k: DiscreteController) -> dict:
    """``Ad, Bd, Cd, Dd, dt`` and the limits as arrays.

    Parameters
    ----------
    k : DiscreteController

    Returns
    -------
    dict
        ``Ad`` (n, n), ``Bd`` (n, 3), ``Cd`` (3, n), ``Dd`` (3, 3), ``dt`` float,
        ``limits`` (2,), ``u0``, ``y0`` floats.

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> from atbmw_tool.deploy.realization import discrete_controller
    >>> m = matrices(discrete_controller(PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0)))
    >>> m["Ad"].shape, m["Bd"].shape, m["limits"].tolist()
    ((1, 1), (1, 3), [-inf, inf])
    """
    lo, hi = k.u_limits if k.u_limits is not None else (-np.inf, np.inf)
    return {"Ad": np.array(k.A), "Bd": np.array(k.B), "Cd": np.array(k.C), "Dd": np.array(k.D),
            "dt": float(k.dt), "limits": np.array([lo, hi], dtype=float), "u0": float(k.u0),
            "y0": float(k.y0)}


def mat_variables(k: DiscreteController, info: dict | None = None) -> dict:
    """Variables for ``scipy.io.savemat``: :func:`matrices` plus names and provenance strings.

    Parameters
    ----------
    k : DiscreteController
    info : dict, optional
        ``spec``, ``spec_sha256``, ``tool_version``, ``command``.

    Returns
    -------
    dict

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> from atbmw_tool.deploy.realization import discrete_controller
    >>> v = mat_variables(discrete_controller(PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0)))
    >>> v["inputs"], v["kind"]
    ('r,y,aw', 'pid')
    """
    out = matrices(k)
    out.update({"inputs": ",".join(INPUTS), "outputs": ",".join(OUTPUTS),
                "states": ",".join(k.state_names), "kind": k.kind})
    for key, val in (info or {}).items():
        out[key] = "" if val is None else str(val)
    return out


def json_document(k: DiscreteController, info: dict | None = None) -> dict:
    """The same data as :func:`mat_variables` as plain JSON values (``null`` for no limit).

    Parameters
    ----------
    k : DiscreteController
    info : dict, optional

    Returns
    -------
    dict

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> from atbmw_tool.deploy.realization import discrete_controller
    >>> d = json_document(discrete_controller(PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0),
    ...                                       u_limits=(-1, 1)))
    >>> d["Dd"][0], d["limits"]
    ([2.0, -2.0, 0.0], [-1.0, 1.0])
    """
    m = matrices(k)
    return {"format": "atbmw discrete controller", "kind": k.kind, "dt": m["dt"],
            "Ad": m["Ad"].tolist(), "Bd": m["Bd"].tolist(), "Cd": m["Cd"].tolist(),
            "Dd": m["Dd"].tolist(),
            "limits": None if k.u_limits is None else [float(v) for v in k.u_limits],
            "u0": m["u0"], "y0": m["y0"], "inputs": list(INPUTS), "outputs": list(OUTPUTS),
            "states": list(k.state_names), "provenance": dict(info or {})}
