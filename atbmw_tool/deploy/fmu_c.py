"""The C of a co-simulation FMU around the C export: ``NAME_fmu.c``.

``NAME_fmu.c`` is one translation unit that includes the exported ``NAME.c`` (unchanged,
so the FMU and the C export share one code path) and implements the FMI 2.0 or 3.0
co-simulation API over it. The FMI headers are the importer's (they are not part of the
FMU). Semantics, for a controller (inputs r, y; outputs u and, for a UIE-LQG, d_e_hat):

* **Fixed step.** A ``DoStep`` must be of the controller's ``dt`` (relative 1e-6); any
  other step is refused with an error (``canHandleVariableCommunicationStepSize=false``).
* **Direct feedthrough.** After inputs are set at a communication point, ``GetReal`` of u
  runs ``NAME_step`` on a copy of the state: u for the current (r, y), state unchanged.
  ``DoStep`` commits that copy (or computes it): the state advances once per step, only
  there. Before any input is set at a new communication point, the outputs are those of
  the step just taken (the value held over it, its left limit at the point).
* **Parameters.** ``u_min`` and ``u_max`` (fixed; set before initialization ends) are the
  saturation ``NAME_step`` applies: the limit macros read them from the instance.
* **Start.** ``ExitInitializationMode`` calls ``NAME_init_at(&s, y, NAME_hold_input(y))``
  with the input y's value: the C export's bumpless start, or its zero state when the
  controller has no unique steady state (:mod:`atbmw_tool.deploy.c`).

A plant (input u, output y) keeps its ZOH state at the operating point at the start, gives
``y = NAME_output(&s, u)`` for the current u and runs ``NAME_update`` once per ``DoStep``.
The C is in ``deploy/templates/`` (package data): ``fmu_codes.h`` (the error codes),
the model's core (``fmu_controller.c`` or ``fmu_plant.c``, :mod:`.fmu_core`), the instance
both versions share (``fmu_instance.c``: life cycle, errors, get/set of reals, the step)
inside the version's glue (``fmi2.c``, ``fmi3.c``), and a stub for every other function of
the version's standard, made from the prototypes of ``fmi2_stubs.h``/``fmi3_stubs.h``. FMI 3
requires every function of the standard to be exported; the compiler checks each
definition against the importer's ``fmiNFunctions.h``. Numerics only: returns text, writes
nothing.
"""

from __future__ import annotations

import re

from .c_body import lit
from .fmu_core import fill, template

__all__ = ["fmu_source", "stubs", "param_names"]

#: What the shared instance (``fmu_instance.c``) takes from each FMI version: the prefix of
#: its names, its instance type, whether value reference 0 is the time, what it calls the
#: token an instance must be made with, the trailing count of its typed get/set, its real
#: type, and the function that takes the start time (and the mode it leaves the FMU in).
_VERSIONS = {
    2: {"FMI": "fmi2", "FMI_INSTANCE": "fmi2Component", "HAS_TIME": 0, "TOKEN_NAME": "GUID",
        "N_VALUES": "", "VOID_N_VALUES": "", "REAL": "fmi2Real",
        "EXPERIMENT": "SetupExperiment", "EXPERIMENT_MODE": "MODE_INSTANTIATED"},
    3: {"FMI": "fmi3", "FMI_INSTANCE": "fmi3Instance", "HAS_TIME": 1,
        "TOKEN_NAME": "instantiation token", "N_VALUES": ", size_t nValues",
        "VOID_N_VALUES": " (void)nValues;", "REAL": "fmi3Float64",
        "EXPERIMENT": "EnterInitializationMode", "EXPERIMENT_MODE": "MODE_INIT"}}
_GROUP = re.compile(r"/\* stubs: (\w+)\(([^)]*)\) \*/")
_PROTOTYPE = re.compile(r"(\w+)\s+(\w+)\(([^)]*)\);")


def param_names(params: str) -> list[str]:
    """The parameter names of a C parameter list (``"const int a[], size_t n"`` -> a, n).

    Examples
    --------
    >>> param_names("const fmi2Byte serializedState[], size_t *size")
    ['serializedState', 'size']
    """
    out = []
    for p in filter(None, (x.strip() for x in params.split(","))):
        out.append(p.replace("[]", "").replace("*", " ").split()[-1])
    return out


def stubs(prototypes: str) -> str:
    r"""A definition of each C prototype in ``prototypes``, under its ``/* stubs: F(ARGS) */``.

    The body casts the parameters not in ARGS to void and returns ``F(ARGS, "NAME")``.

    Examples
    --------
    >>> print(stubs("/* stubs: unsupported(c) */\nint fmi2CancelStep(void *c, int n);"))
    <BLANKLINE>
    int fmi2CancelStep(void *c, int n)
    {
        (void)n;
        return unsupported(c, "fmi2CancelStep");
    }
    <BLANKLINE>
    """
    parts = _GROUP.split(prototypes)  # text, then (function, arguments, prototypes) per group
    out = []
    for fn, args, text in zip(parts[1::3], parts[2::3], parts[3::3]):
        passed = [a.strip() for a in args.split(",")]
        for ret, name, params in _PROTOTYPE.findall(text):
            params = " ".join(params.split())
            voids = "".join(f"    (void){p};\n" for p in param_names(params) if p not in passed)
            call = ", ".join(passed + [f'"{name}"'])
            out.append(f"\n{ret} {name}({params})\n{{\n{voids}    return {fn}({call});\n}}\n")
    return "".join(out)


def fmu_source(core: str, name: str, guid: str, dt: float, fmi: int, comment: str) -> str:
    r"""``NAME_fmu.c``: the comment, the includes, the core and the FMI ``fmi`` API.

    Parameters
    ----------
    core : str
        :func:`~.fmu_core.controller_core` or :func:`~.fmu_core.plant_core`.
    name, guid : str
        Model identifier and GUID (FMI 3: instantiation token).
    dt : float
        The fixed communication step in s.
    fmi : {2, 3}
    comment : str
        Text of the leading comment (already safe for a C comment).

    Returns
    -------
    str

    Examples
    --------
    >>> text = fmu_source("", "pi", "{0}", 0.001, 3, "/* pi */\n")
    >>> "fmi3Status fmi3GetClock(fmi3Instance instance," in text, "@" in text
    (True, False)
    """
    api = fill(template(f"fmi{fmi}.c"), INSTANCE=template("fmu_instance.c"))
    api = fill(api, N=name, GUID=guid, DT=f"({lit(dt, 'double')})", **_VERSIONS[fmi])
    includes = ("#include <float.h>\n#include <stdio.h>\n#include <stdlib.h>\n#include <string.h>\n"
                f'#include "fmi{fmi}Functions.h"\n#include "{name}.h"\n')
    return (comment + "\n" + includes + "\n" + template("fmu_codes.h") + "\n" + core + "\n" + api
            + stubs(template(f"fmi{fmi}_stubs.h")))
