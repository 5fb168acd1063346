"""The model side of ``NAME_fmu.c`` (see :mod:`.fmu_c`): the controller's and the plant's
state, variables and step over the exported C, filled into the C templates of
``deploy/templates/`` (package data). Numerics only: returns text, writes nothing.
"""

from __future__ import annotations

from importlib import resources

from .c_body import lit
from .realization import DiscreteController

__all__ = ["controller_core", "plant_core", "template", "fill", "WRAPPER_FILE", "VR"]

#: The wrapper's file name in ``sources/`` (``{name}`` the model identifier).
WRAPPER_FILE = "{name}_fmu.c"
#: Value references (FMI 3 ``time`` is 0); the C enum ``VR_R = 1, ...`` is made of these.
VR = {"controller": {"r": 1, "y": 2, "u": 3, "d_e_hat": 4, "u_min": 5, "u_max": 6},
      "plant": {"u": 1, "y": 2}}


def template(name: str) -> str:
    """The text of the C template ``deploy/templates/NAME``.

    Examples
    --------
    >>> "core_t" in template("fmu_plant.c")
    True
    """
    return resources.files(__package__).joinpath("templates", name).read_text(encoding="utf-8")


def fill(text: str, **tokens) -> str:
    """``text`` with every ``@KEY@`` replaced by ``tokens[KEY]``, in the order given.

    Examples
    --------
    >>> fill("@N@_step(@T@ r)", N="pi", T="float")
    'pi_step(float r)'
    """
    for key, val in tokens.items():
        text = text.replace(f"@{key}@", str(val))
    return text


def _vr_enum(what: str) -> str:
    return "enum { " + ", ".join(f"VR_{n.upper()} = {v}" for n, v in VR[what].items()) + " };"


def _limit_literal(value: float | None, precision: str, sign: int) -> str:
    if value is not None:
        return lit(value, "double")
    return f"{'-' if sign < 0 else ''}{'DBL_MAX' if precision == 'double' else '(double)FLT_MAX'}"


def controller_core(k: DiscreteController, name: str, precision: str) -> str:
    """The controller's part of ``NAME_fmu.c``: limits, state copies, get/set, step.

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> from atbmw_tool.deploy.realization import discrete_controller
    >>> text = controller_core(discrete_controller(PidController(K_P=2.0, K_I=1.0, K_D=0.0,
    ...                                                          N=0.0)), "pi", "double")
    >>> "(void)pi_step(&m->next.s, to_T(m->r), to_T(m->y));" in text
    True
    """
    lo, hi = k.u_limits if k.u_limits else (None, None)
    start = ("the bumpless start of the C export at the input y"
             if k.bumpless is not None and k.n_states else
             "the C export's zero state (this controller has no unique steady state)")
    return fill(template("fmu_controller.c"), N=name, T=precision,
                FLOAT=int(precision == "float"), R0=lit(k.y0, "double"),
                LO=_limit_literal(lo, precision, -1), HI=_limit_literal(hi, precision, 1),
                START=start, VR_ENUM=_vr_enum("controller"))


def plant_core(p, name: str) -> str:
    """The plant's part of ``NAME_fmu.c``.

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> from atbmw_tool.deploy.plant_c import discrete_plant
    >>> text = plant_core(discrete_plant(StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[2.0]]), 0.1), "lag")
    >>> "lag_update(&m->s, m->u);" in text
    True
    """
    return fill(template("fmu_plant.c"), N=name, U0=lit(p.u0, "double"), VR_ENUM=_vr_enum("plant"))
