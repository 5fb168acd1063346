"""``modelDescription.xml`` (FMI 2.0 and 3.0 co-simulation) and FMI 3's ``buildDescription.xml``.

The variables, their value references (:data:`.fmu_c.VR`) and their dependencies are
those the wrapper :mod:`.fmu_c` implements. Output dependencies are read off the sampled
feedthrough (``D``): an output lists an input only when it depends on its current value.
No generation date is written, so the same export gives the same text. Numerics only.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from .c_body import has_uie
from .fmu_core import VR, WRAPPER_FILE
from .realization import DiscreteController

__all__ = ["FmuVariable", "FmuInterface", "FmuIdentity", "controller_interface",
           "plant_interface", "model_description", "build_description", "NO_LIMIT"]

#: Start values of u_min/u_max when the export has no limits (the C type's largest number).
NO_LIMIT = {"double": sys.float_info.max, "float": 3.4028234663852886e38}


@dataclass(frozen=True)
class FmuVariable:
    """One scalar variable: ``causality`` input, output or parameter (fixed, exact start)."""

    name: str
    vr: int
    causality: str
    variability: str
    description: str
    start: float | None = None
    unit: str | None = None


@dataclass(frozen=True)
class FmuInterface:
    """The variables of an FMU and, per output, the inputs it depends on (value references)."""

    variables: tuple[FmuVariable, ...]
    outputs: tuple[tuple[int, tuple[int, ...]], ...]
    initial: tuple[tuple[int, tuple[int, ...]], ...]

    @property
    def units(self) -> list[str]:
        return sorted({v.unit for v in self.variables if v.unit})


@dataclass(frozen=True)
class FmuIdentity:
    """What an FMU's ``modelDescription.xml`` says it is, beside its variables.

    Attributes
    ----------
    name : str
        Model name and identifier (the binary's and the C symbols' prefix).
    guid : str
        FMI 2 ``guid``; FMI 3 ``instantiationToken``.
    description : str
    tool : str
        ``generationTool``.
    annotation : dict
        Attributes of the ``<atbmw .../>`` element of the tool's annotation (spec, sha256, ...).
    """

    name: str
    guid: str
    description: str
    tool: str
    annotation: dict


def _unit(text):
    return text if text and text != "?" else None


def controller_interface(k: DiscreteController, precision: str = "double") -> FmuInterface:
    """Inputs r, y; outputs u (and d_e_hat for a UIE-LQG); parameters u_min, u_max.

    Examples
    --------
    >>> from atbmw_tool.synthesis import PidController
    >>> from atbmw_tool.deploy.realization import discrete_controller
    >>> f = controller_interface(discrete_controller(PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0)))
    >>> [v.name for v in f.variables], f.outputs
    (['r', 'y', 'u', 'u_min', 'u_max'], ((3, (1, 2)),))
    """
    u_unit, y_unit = (_unit(x) for x in (k.units or (None, None)))
    vr = VR["controller"]
    lo, hi = k.u_limits if k.u_limits else (-NO_LIMIT[precision], NO_LIMIT[precision])
    var = [FmuVariable("r", vr["r"], "input", "continuous", "reference", float(k.y0), y_unit),
           FmuVariable("y", vr["y"], "input", "continuous", "measured output", float(k.y0),
                       y_unit),
           FmuVariable("u", vr["u"], "output", "discrete",
                       "actuator input after saturation (held over the step)", None, u_unit)]
    rows = [("u", 0)]
    if has_uie(k):
        var.append(FmuVariable("d_e_hat", vr["d_e_hat"], "output", "discrete",
                               "UIE estimate of the equivalent input disturbance", None, u_unit))
        rows.append(("d_e_hat", 2))
    var += [FmuVariable("u_min", vr["u_min"], "parameter", "fixed", "lower limit of u",
                        float(lo), u_unit),
            FmuVariable("u_max", vr["u_max"], "parameter", "fixed", "upper limit of u",
                        float(hi), u_unit)]
    outputs = tuple((vr[n], tuple(v for v, c in ((vr["r"], k.D[row, 0]), (vr["y"], k.D[row, 1]))
                                  if c != 0)) for n, row in rows)
    every = (vr["r"], vr["y"], vr["u_min"], vr["u_max"])
    return FmuInterface(variables=tuple(var), outputs=outputs,
                        initial=tuple((o, every) for o, _ in outputs))


def plant_interface(p) -> FmuInterface:
    """Input u; output y (depending on u only when the plant has feedthrough).

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> from atbmw_tool.deploy.plant_c import discrete_plant
    >>> plant_interface(discrete_plant(StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[2.0]]), 0.1)).outputs
    ((2, ()),)
    """
    u_unit, y_unit = (_unit(x) for x in p.units)
    vr = VR["plant"]
    deps = (vr["u"],) if p.feedthrough else ()
    var = (FmuVariable("u", vr["u"], "input", "continuous", "plant input (held over the step)",
                       float(p.u0), u_unit),
           FmuVariable("y", vr["y"], "output", "continuous", "plant output", None, y_unit))
    return FmuInterface(variables=var, outputs=((vr["y"], deps),), initial=((vr["y"], deps),))


def _attrs(**kw) -> str:
    return "".join(f" {k}={quoteattr(str(v))}" for k, v in kw.items() if v is not None)


def _num(v: float) -> str:
    return repr(float(v))


def _variables(iface: FmuInterface, fmi: int) -> list[str]:
    """``<ScalarVariable>`` with a ``<Real>`` (FMI 2) or ``<Float64>`` after ``time`` (FMI 3)."""
    out = [] if fmi == 2 else ['    <Float64 name="time" valueReference="0" causality="independent" '
                               'variability="continuous" description="simulation time" unit="s"/>']
    for v in iface.variables:
        initial = "exact" if v.causality == "parameter" else None
        head = (f"{_attrs(name=v.name, valueReference=v.vr)}"
                f"{_attrs(description=v.description, causality=v.causality)}"
                f"{_attrs(variability=v.variability, initial=initial)}")
        real = _attrs(start=None if v.start is None else _num(v.start), unit=v.unit)
        out.append(f"    <ScalarVariable{head}>\n      <Real{real}/>\n    </ScalarVariable>"
                   if fmi == 2 else f"    <Float64{head}{real}/>")
    return out


def _unknowns(iface: FmuInterface, fmi: int) -> list[str]:
    index = {v.vr: i + 1 for i, v in enumerate(iface.variables)}
    ref = (lambda vr: index[vr]) if fmi == 2 else (lambda vr: vr)
    key = "index" if fmi == 2 else "valueReference"
    tags = (("Outputs", "Unknown", iface.outputs), ("InitialUnknowns", "Unknown", iface.initial))
    if fmi == 3:
        tags = ((None, "Output", iface.outputs), (None, "InitialUnknown", iface.initial))
    lines = []
    for group, tag, rows in tags:
        if group:
            lines.append(f"    <{group}>")
        pad = "      " if group else "    "
        for out, deps in rows:
            lines.append(f"{pad}<{tag}{_attrs(**{key: ref(out)})}"
                         f"{_attrs(dependencies=' '.join(str(ref(d)) for d in deps))}"
                         f"{_attrs(dependenciesKind=' '.join('dependent' for _ in deps))}/>")
        if group:
            lines.append(f"    </{group}>")
    return lines


def _annotation(fields: dict) -> str:
    return "<atbmw" + _attrs(**fields) + "/>"


def model_description(iface: FmuInterface, identity: FmuIdentity, *, fmi: int, dt: float,
                      with_sources: bool = True) -> str:
    """The ``modelDescription.xml`` text of a co-simulation FMU.

    Parameters
    ----------
    iface : FmuInterface
    identity : FmuIdentity
        Its name, guid, description, generating tool and the tool's annotation.
    fmi : {2, 3}
    dt : float
        The fixed communication step (``DefaultExperiment stepSize``).
    with_sources : bool
        FMI 2: list the wrapper under ``SourceFiles``.

    Returns
    -------
    str
    """
    name, guid, description, tool, annotation = (
        identity.name, identity.guid, identity.description, identity.tool, identity.annotation)
    units = "".join(f"    <Unit{_attrs(name=u)}/>\n" for u in iface.units + (["s"] if fmi == 3 else []))
    head = _attrs(fmiVersion=f"{fmi}.0", modelName=name)
    head += _attrs(guid=guid) if fmi == 2 else _attrs(instantiationToken=guid)
    head += _attrs(description=description, generationTool=tool, variableNamingConvention="flat")
    cs = _attrs(modelIdentifier=name, canHandleVariableCommunicationStepSize="false")
    if fmi == 2:
        cs += _attrs(canInterpolateInputs="false", canNotUseMemoryManagementFunctions="true",
                     canGetAndSetFMUstate="false", canSerializeFMUstate="false")
        src = (f"\n    <SourceFiles>\n      <File{_attrs(name=WRAPPER_FILE.format(name=name))}/>\n"
               "    </SourceFiles>\n  </CoSimulation>") if with_sources else "/>"
        cosim = f"  <CoSimulation{cs}" + (">" + src if with_sources else src)
    else:
        cs += _attrs(canGetAndSetFMUState="false", canSerializeFMUState="false",
                     hasEventMode="false")
        cosim = f"  <CoSimulation{cs}/>"
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', f"<fmiModelDescription{head}>"]
    if fmi == 3:
        lines.append(cosim)
    lines += ["  <UnitDefinitions>\n" + units + "  </UnitDefinitions>" if units.strip() else "",
              '  <LogCategories>\n    <Category name="logStatusError" description="errors"/>\n'
              "  </LogCategories>",
              f"  <DefaultExperiment{_attrs(startTime='0.0', stepSize=_num(dt))}/>"]
    if fmi == 2:
        lines.insert(2, cosim)
        lines.append('  <VendorAnnotations>\n    <Tool name="atbmw">\n      '
                     f"{_annotation(annotation)}\n    </Tool>\n  </VendorAnnotations>")
    lines += ["  <ModelVariables>", *_variables(iface, fmi),
              "  </ModelVariables>", "  <ModelStructure>", *_unknowns(iface, fmi),
              "  </ModelStructure>"]
    if fmi == 3:
        lines.append('  <Annotations>\n    <Annotation type="atbmw">\n      '
                     f"{_annotation(annotation)}\n    </Annotation>\n  </Annotations>")
    lines.append("</fmiModelDescription>")
    return "\n".join(line for line in lines if line) + "\n"


def build_description(name: str) -> str:
    """FMI 3 ``sources/buildDescription.xml``: the wrapper is the one C99 source to compile.

    Examples
    --------
    >>> "SourceFile name=\\"pi_fmu.c\\"" in build_description("pi")
    True
    """
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<fmiBuildDescription fmiVersion="3.0">\n'
            f"  <BuildConfiguration{_attrs(modelIdentifier=name)}>\n"
            '    <SourceFileSet language="C99">\n'
            f"      <SourceFile{_attrs(name=WRAPPER_FILE.format(name=name))}/>\n"
            "    </SourceFileSet>\n  </BuildConfiguration>\n</fmiBuildDescription>\n")

