"""``kind: wing``: a planar truss section with active struts, its pydantic model and loader.

A member is passive (``stiffness``, N/mm) or active (``actuator``: a model spec path,
relative to the wing file, or an inline ``state_space``/``zpk`` model; ``force_gain``;
optional ``u_limits``). ``skin`` lists chains of nodes joined by springs of one stiffness
(the upper and the lower surface). The spec loads as a :class:`~atbmw_tool.wing.section.Wing`
(``atbmw_tool.load``); its model is in :mod:`atbmw_tool.wing.truss` and
:mod:`atbmw_tool.wing.plant`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal, Union

from pydantic import BeforeValidator, Field, model_validator

from .specs import (Description, Label, ModelSpec, Number, PositiveNumber, SchemaVersion, Strict,
                    ZpkSpec)

__all__ = ["WingSpec", "MemberSpec", "SkinSpec", "wing_from_spec"]

def _node_text(v):
    """Nodes are often numbered: a whole number names the node of that number."""
    return str(v) if isinstance(v, int) and not isinstance(v, bool) else v


NodeName = Annotated[str, BeforeValidator(_node_text),
                     Field(min_length=1, max_length=40, pattern=r"^[A-Za-z0-9_-]+$")]
MemberName = Annotated[str, Field(min_length=1, max_length=40, pattern=r"^[A-Za-z0-9_-]+$")]
InlineModel = Annotated[Union[ModelSpec, ZpkSpec], Field(discriminator="kind")]


class MemberSpec(Strict):
    """A truss member: passive with ``stiffness``, or active with ``actuator`` and ``force_gain``."""

    name: MemberName = Field(description="the member's name (an active strut's: its controller's)")
    nodes: Annotated[list[NodeName], Field(min_length=2, max_length=2,
                                           description="its two end nodes")]
    stiffness: PositiveNumber | None = Field(None, description="axial stiffness [N/mm] (passive)")
    actuator: Union[Annotated[str, Field(min_length=1, max_length=500)], InlineModel, None] = Field(
        None, description="active: a model spec path (relative to this file) or an inline model "
                          "(voltage -> stroke in mm, Category I)")
    force_gain: PositiveNumber | None = Field(
        None, description="active: N of axial force per unit of the actuator's input")
    u_limits: Annotated[list[Number], Field(min_length=2, max_length=2)] | None = Field(
        None, description="active: the saturation [lo, hi] in input units")

    @model_validator(mode="after")
    def _kind(self):
        if self.actuator is None:
            if self.stiffness is None:
                raise ValueError(f"member {self.name!r} needs a stiffness (passive) or an "
                                 "actuator (active)")
            if self.force_gain is not None or self.u_limits is not None:
                raise ValueError(f"member {self.name!r}: force_gain and u_limits need an actuator")
        else:
            if self.stiffness is not None:
                raise ValueError(f"member {self.name!r} is active (an actuator): it has no "
                                 "stiffness of its own")
            if self.force_gain is None:
                raise ValueError(f"member {self.name!r} is active and needs a force_gain (N per "
                                 "unit of its input)")
        if self.u_limits is not None and not self.u_limits[0] < self.u_limits[1]:
            raise ValueError(f"member {self.name!r}: u_limits must be [lo, hi] with lo < hi")
        return self


class SkinSpec(Strict):
    """Springs of one stiffness between consecutive listed nodes (a surface of the skin)."""

    nodes: Annotated[list[NodeName], Field(min_length=2)] = Field(
        description="The nodes of one skin surface, in order: a spring joins each two "
                    "consecutive ones.")
    stiffness: PositiveNumber = Field(description="each spring's axial stiffness [N/mm]")


class WingSpec(Strict):
    """``kind: wing``: nodes, fixed nodes, members (passive and active) and the skin.

    Examples
    --------
    A node held by two members and moved by a strut (an inline lead-screw model):

    >>> import tempfile, pathlib, atbmw_tool as at
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "wing.yaml"
    >>> _ = f.write_text('''
    ... schema_version: 1
    ... kind: wing
    ... nodes: {a: [0, 0], b: [100, 0], c: [0, 100], d: [100, 100]}
    ... fixed: [a, b, d]
    ... members:
    ...   - {name: ac, nodes: [a, c], stiffness: 50}
    ...   - {name: cd, nodes: [c, d], stiffness: 30}
    ...   - name: B
    ...     nodes: [b, c]
    ...     force_gain: 100
    ...     actuator: {schema_version: 1, kind: zpk, poles: [0, -50], gain: 2000,
    ...                input: {name: voltage, unit: V}, output: {name: stroke, unit: mm}}
    ... ''')
    >>> w = at.load(f)
    >>> w.struts, round(float(w.condensed.stiffness[0, 0]), 9)
    (('B',), 37.5)
    """

    schema_version: SchemaVersion
    kind: Literal["wing"] = Field(description="`wing`.")
    name: Label = None
    description: Description = None
    nodes: dict[NodeName, Annotated[list[Number], Field(min_length=2, max_length=2)]] = Field(
        min_length=2, description="name -> [x, y] in mm")
    fixed: list[NodeName] = Field(min_length=1, description="the nodes fixed to the spar")
    members: list[MemberSpec] = Field(min_length=1,
        description="The truss members: passive bars (`stiffness`) and active struts "
                    "(`actuator`, `force_gain`).")
    skin: list[SkinSpec] = Field(default_factory=list,
        description="The skin's surfaces, each a chain of springs of one stiffness.")
    masses: dict[NodeName, PositiveNumber] = Field(
        default_factory=dict, description="node -> mass in kg (free nodes): the truss's modes "
                                          "become states; none: the quasi-static wing")
    damping: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, lt=1)] | None = Field(
        None, description="with masses: the modal damping ratio of the truss's first internal "
                          "mode (stiffness-proportional; 0.02 when omitted)")

    @model_validator(mode="after")
    def _names(self):
        seen = set()
        for m in self.members:
            if m.name in seen:
                raise ValueError(f"member {m.name!r} is named twice")
            seen.add(m.name)
            for n in m.nodes:
                if n not in self.nodes:
                    raise ValueError(f"member {m.name!r} names an unknown node {n!r} (the nodes "
                                     f"are {', '.join(self.nodes)})")
        for n in self.fixed:
            if n not in self.nodes:
                raise ValueError(f"fixed names an unknown node {n!r}")
        for k, s in enumerate(self.skin):
            for n in s.nodes:
                if n not in self.nodes:
                    raise ValueError(f"skin {k + 1} names an unknown node {n!r}")
        for n in self.masses:
            if n not in self.nodes:
                raise ValueError(f"masses names an unknown node {n!r}")
            if n in self.fixed:
                raise ValueError(f"masses: node {n!r} is fixed (give masses at free nodes)")
        if self.damping is not None and not self.masses:
            raise ValueError("damping needs masses (it sets the ratio of the truss's first mode)")
        if not any(m.actuator is not None for m in self.members):
            raise ValueError("the wing has no active member (one with an actuator)")
        return self


def _actuator(member: MemberSpec, base: Path | None, source: str, loaders):
    from ..errors import AtbmwError, SpecError

    load_model, from_inline = loaders
    field = f"members.{member.name}.actuator"
    if isinstance(member.actuator, str):
        path = Path(member.actuator)
        if not path.is_absolute() and base is not None:
            path = base / path
        if not path.is_file():
            raise SpecError(f"actuator model {member.actuator!r} not found (looked at {path})",
                            source=source, field=field,
                            hint="give a model spec path relative to the wing file")
        model = load_model(path)
    else:
        try:
            model = from_inline(member.actuator)
        except AtbmwError as exc:
            raise SpecError(exc.message, source=source, field=field, hint=exc.hint) from None
    unit = model.output.unit if model.output is not None else ""
    if unit != "mm":
        raise SpecError(f"the actuator's stroke is in {unit or 'no unit'}, the truss in mm",
                        source=source, field=f"{field}.output.unit",
                        hint="give the actuator model's output in mm")
    return model


def wing_from_spec(spec: WingSpec, base: Path | None, source: str, loaders):
    """The :class:`~atbmw_tool.wing.section.Wing` of a validated spec.

    ``base`` is the directory actuator paths are relative to; ``source`` names the file in
    errors; ``loaders`` is ``(load_model, from_inline)``: a model spec file, and an inline
    model spec, to a model (:func:`atbmw_tool.io.convert.load` registers them).
    """
    from ..errors import AtbmwError, SpecError
    from ..wing.section import Wing
    from ..wing.truss import Member, Truss

    members = [Member(m.name, tuple(m.nodes), m.stiffness) for m in spec.members]
    for k, s in enumerate(spec.skin):
        members += [Member(f"skin{k + 1}.{j + 1}", (a, b), s.stiffness)
                    for j, (a, b) in enumerate(zip(s.nodes[:-1], s.nodes[1:]))]
    active = [m for m in spec.members if m.actuator is not None]
    actuators = {m.name: _actuator(m, base, source, loaders) for m in active}
    try:
        truss = Truss({n: tuple(xy) for n, xy in spec.nodes.items()}, spec.fixed, members)
        wing = Wing(truss, actuators, {m.name: m.force_gain for m in active},
                    {m.name: tuple(m.u_limits) for m in active if m.u_limits is not None},
                    name=spec.name, description=spec.description, masses=dict(spec.masses),
                    damping=0.02 if spec.damping is None else spec.damping)
        wing.condensed  # a mechanism is refused here, naming the file
        if wing.masses:
            wing.plant(1.0)  # and a strut of relative degree 1 that carries mass
    except AtbmwError as exc:
        raise SpecError(exc.message, source=source, field=exc.field, hint=exc.hint) from None
    return wing
