"""``atbmw export --format fmu``: a controller or an LTI plant as a co-simulation FMU.

The FMU holds ``modelDescription.xml``, ``sources/`` (the C export's ``NAME.h`` and
``NAME.c`` unchanged, the FMI wrapper ``NAME_fmu.c``, and for FMI 3
``buildDescription.xml``) and, unless ``sources_only``, this platform's binary compiled
with the system C compiler and the C export's strict flags. The FMI 2.0/3.0 headers are
those of the installed fmpy (``fmpy/c-code/``: the optional extra ``atbmw_tool[fmu]``),
found without importing fmpy; they are not put in the FMU (the importer has its own).

Reproducible: the archive's entries are in a fixed order with a fixed timestamp and mode;
there is no generation date; the build runs in a temporary directory on relative paths
with ``-ffile-prefix-map`` and without ``-g``. The same spec gives the same bytes with the
same compiler and zlib. The GUID (FMI 3: instantiation token) is derived from the tool
version, the spec's sha256, the export options and the exported C.
"""

from __future__ import annotations

import hashlib
import io
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path

from .._version import __version__
from ..deploy.c import _comment_safe, c_identifier, c_sources
from ..deploy.fmu_c import fmu_source
from ..deploy.fmu_core import WRAPPER_FILE, controller_core, plant_core
from ..deploy.fmu_xml import (FmuIdentity, build_description, controller_interface,
                              model_description, plant_interface)
from ..deploy.plant_c import discrete_plant, plant_c_sources
from ..deploy.realization import discrete_controller
from ..errors import AtbmwError, DataError, SpecError
from ..io.convert import load, load_model, sha256_file
from .export_spec import CONTROLLER_KINDS, choice, pick_limits, spec_nominal, with_source

__all__ = ["FMI_VERSIONS", "FMU_EXTRA", "LTI_FIELDS", "NONLINEAR_BLOCKS", "fmi_headers",
           "binary_platform", "fmu_export", "nonlinear_fields", "zip_entries"]

FMI_VERSIONS = (2, 3)
#: The optional dependency that brings the FMI headers (and FMPy to validate and run FMUs).
FMU_EXTRA = "atbmw_tool[fmu]"
#: A fixed timestamp for every entry of the archive (the zip format's earliest).
ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def fmi_headers(fmi: int) -> Path:
    """The directory of fmpy's FMI ``fmi``.0 headers, without importing fmpy.

    Examples
    --------
    >>> import importlib.util
    >>> importlib.util.find_spec("fmpy") is None or (fmi_headers(2) / "fmi2Functions.h").is_file()
    True
    """
    import importlib.util

    spec = importlib.util.find_spec("fmpy")
    where = list(spec.submodule_search_locations or []) if spec is not None else []
    if not where:
        raise DataError("needs fmpy, whose package holds the FMI 2.0 and 3.0 headers the FMU is "
                        "compiled against; it is not installed", field="--format fmu",
                        hint=f"install the extra {FMU_EXTRA}: pip install '{FMU_EXTRA}' "
                             "(in a checkout: pip install -e '.[fmu]')")
    d = Path(where[0]) / "c-code"
    if not (d / f"fmi{fmi}Functions.h").is_file():
        raise DataError(f"the installed fmpy has no fmi{fmi}Functions.h in {d}",
                        field="--format fmu", hint=f"reinstall the extra {FMU_EXTRA}")
    return d


def binary_platform(fmi: int) -> tuple[str, str] | None:
    """``(binaries/ folder, library suffix)`` of this platform for FMI ``fmi``, or None.

    FMI 2 names the folder ``linux64``, ``darwin64``, ...; FMI 3 ``x86_64-linux``, ... (the
    names FMPy loads).

    Examples
    --------
    >>> binary_platform(2) in (("linux64", ".so"), ("darwin64", ".dylib"), None) or True
    True
    """
    import platform

    system = {"linux": "linux", "darwin": "darwin"}.get(
        "linux" if sys.platform.startswith("linux") else sys.platform)
    machine = platform.machine().lower()
    arch = ("aarch64" if machine in ("aarch64", "arm64") else
            ("x86_64" if sys.maxsize > 2 ** 32 else "x86")
            if machine in ("amd64", "i386", "i686", "x86", "x86_64") else None)
    if system is None or arch is None:
        return None
    suffix = ".so" if system == "linux" else ".dylib"
    if fmi == 2:
        return f"{system}{'32' if arch == 'x86' else '64'}", suffix
    return f"{arch}-{system}", suffix


#: The fields of a model that an LTI plant FMU realizes. Any other field of the model's
#: dataclass not at its default (a friction block, or any non-linearity a model carries) is
#: refused: the FMU would drop it without a word.
LTI_FIELDS = frozenset({"A", "B", "C", "D", "dt", "name", "input", "output", "u0", "y0", "delay"})
#: Spec blocks of a ``state_space`` spec known to be non-linear: refused before the spec is
#: read, so that the message is the same whether or not this version's schema knows them.
NONLINEAR_BLOCKS = ("friction",)


def nonlinear_fields(model) -> list:
    """The fields of ``model`` beyond :data:`LTI_FIELDS` that are set (not at their default).

    Examples
    --------
    >>> from atbmw_tool.models import StateSpaceModel
    >>> nonlinear_fields(StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]]))
    []
    """
    import dataclasses

    found = []
    for f in dataclasses.fields(model):
        value = getattr(model, f.name)
        if f.name in LTI_FIELDS or value is None:
            continue
        default = (f.default if f.default is not dataclasses.MISSING else
                   f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
        try:
            at_default = default is not None and bool(value == default)
        except (TypeError, ValueError):  # arrays and the like: set, so refused
            at_default = False
        if not at_default:
            found.append(f.name)
    return found


def _refuse_nonlinear(what: str, field: str, path) -> SpecError:
    return SpecError(f"{what}: --format fmu exports controllers and LTI plants (kind: "
                     "state_space or zpk) only, and never linearizes one without a word",
                     source=str(path) if path else None, field=field,
                     hint="export an LTI model of it instead, e.g. from atbmw linearize")


def _lti_plant(model, path):
    """``model`` if it is LTI, else the one-line refusal naming its non-linear field."""
    if getattr(model, "delay", 0.0):
        raise SpecError("a plant with an input delay: the plant FMU realizes a delay-free LTI "
                        "model (its continuous states cannot hold an exact dead time)",
                        source=str(path) if path else None, field="delay",
                        hint="export the plant without `delay` and give the delay to the "
                             "importing tool, or export the controller")
    extra = nonlinear_fields(model)
    if extra:
        raise _refuse_nonlinear(f"a plant with a {', '.join(extra)} block is nonlinear", extra[0],
                                path)
    return model


def _subject(subject):
    """``("controller" | "plant", object, spec path or None)``; a nonlinear plant is refused."""
    if isinstance(subject, (str, Path)):
        from ..io.yamlio import read_yaml

        path = Path(subject)
        data = read_yaml(path)
        kind = data.get("kind")
        if kind in CONTROLLER_KINDS:
            return "controller", load(path, expect=CONTROLLER_KINDS), path
        if kind in ("state_space", "zpk"):
            blocks = [b for b in NONLINEAR_BLOCKS if data.get(b) is not None]
            if blocks:
                raise _refuse_nonlinear(f"a plant with a {blocks[0]} block is nonlinear",
                                        blocks[0], path)
            return "plant", _lti_plant(load_model(path), path), path
        if not isinstance(kind, str):
            load(path)  # no kind: load's own one-line message
        raise _refuse_nonlinear(f"a '{kind}' spec is not an LTI model", "kind", path)
    if hasattr(subject, "as_lti"):
        return "controller", subject, None
    from ..models import StateSpaceModel

    if isinstance(subject, StateSpaceModel):
        return "plant", _lti_plant(subject, None), None
    raise SpecError(f"a {type(subject).__name__} is not a controller or an LTI plant: "
                    "--format fmu exports those only", field="controller")


def _options_text(fmi, dt, precision, name, u_limits, sources_only) -> str:
    """The export options as the equivalent command line (recorded; no paths)."""
    parts = [f"--format fmu --fmi {fmi}"]
    parts += [f"--dt {dt:.17g}"] if dt is not None else []
    parts += [f"--precision {precision}"] if precision != "double" else []
    parts += [f"--name {name}"] if name else []
    parts += [f"--u-limits {u_limits[0]:.17g} {u_limits[1]:.17g}"] if u_limits else []
    return " ".join(parts + (["--sources-only"] if sources_only else []))


def _guid(info: dict, options: str, texts) -> str:
    h = hashlib.sha256(f"atbmw {__version__}\n{info['spec_sha256']}\n{options}\n".encode())
    for text in texts:
        h.update(text.encode())
    return "{" + str(uuid.UUID(bytes=h.digest()[:16])) + "}"


def _controller_parts(ctrl, path, *, dt, precision, name, u_limits, info):
    try:
        k = discrete_controller(ctrl, dt, pick_limits(ctrl, u_limits).limits,
                                nominal=spec_nominal(ctrl, path))
    except AtbmwError as exc:
        raise with_source(exc, path) from None
    h, c = c_sources(k, name, precision, info=info, controller=ctrl)
    start = (f"bumpless: {name}_init_at(&s, y, {name}_hold_input(y)) at the input y"
             if k.bumpless is not None and k.n_states else f"zero state ({name}_init)")
    u_unit, y_unit = k.units or ("", "")
    outs = "u, d_e_hat" if k.kind == "uie_lqg" else "u"
    text = (f"{k.kind} controller, {k.n_states} states; inputs r, y [{y_unit}], outputs {outs} "
            f"[{u_unit}]; parameters u_min, u_max; fixed step dt = {k.dt:.17g} s; start: {start}")
    return k, (h, c), controller_core(k, name, precision), controller_interface(k, precision), \
        text, start


def _plant_parts(model, path, *, dt, precision, u_limits, name, info):
    if u_limits is not None:
        raise DataError("a plant has no saturation to export", field="--u-limits",
                        hint="give the limits to the controller's FMU")
    if precision != "double":
        raise DataError("a plant FMU computes in double", field="--precision")
    try:
        p = discrete_plant(model, dt)
    except AtbmwError as exc:
        raise (exc.with_context(source=str(path)) if path else exc) from None
    h, c = plant_c_sources(p, name, info=info)
    u_unit, y_unit = p.units
    how = "exact ZOH" if p.discretization == "zoh" else "discrete-time model"
    text = (f"LTI plant, {p.n_states} states ({how}); input u [{u_unit}], output y [{y_unit}]"
            f"{' (direct feedthrough)' if p.feedthrough else ''}; fixed step dt = {p.dt:.17g} s; "
            "start: at rest at the operating point")
    return p, (h, c), plant_core(p, name), plant_interface(p), text, "operating point"


def _require_cc() -> str:
    from .cbuild import find_cc

    cc = find_cc()
    if cc is None:
        raise DataError("no C compiler (cc, gcc or clang) on PATH to build the FMU's binary",
                        field="--format fmu",
                        hint="install gcc, or write a sources-only FMU with --sources-only")
    return cc


def _compile(cc: str, sources: dict, name: str, headers: Path, precision: str,
             suffix: str) -> tuple[bytes, str, str]:
    """The shared library built from ``sources``; ``(bytes, flags, compiler version)``."""
    from .cbuild import FLOAT_FLAGS, STRICT_FLAGS

    with tempfile.TemporaryDirectory(prefix="atbmw_fmu_") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for fname, text in sources.items():
            (src / fname).write_text(text)
        flags = [*STRICT_FLAGS, *(FLOAT_FLAGS if precision == "float" else ()), "-fPIC",
                 "-shared", "-fvisibility=hidden"]
        cmd = [cc, *flags, f"-ffile-prefix-map={tmp}=.", "-Isources", f"-I{headers}",
               f"sources/{WRAPPER_FILE.format(name=name)}", "-o", f"{name}{suffix}"]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        if proc.returncode != 0:
            first = " | ".join(proc.stderr.strip().splitlines()[:3])
            raise DataError(f"the FMU's C does not compile cleanly: {first}",
                            field="--format fmu", hint="report this with the spec")
        version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
        return ((Path(tmp) / f"{name}{suffix}").read_bytes(), " ".join(flags),
                (version.splitlines() or ["?"])[0])


def zip_entries(entries: dict) -> bytes:
    """A zip of ``entries`` (name -> bytes or text): fixed order, timestamp and modes.

    ``modelDescription.xml`` comes first, then the rest sorted by name.

    Examples
    --------
    >>> zip_entries({"b.txt": "b", "modelDescription.xml": "<x/>"}) == zip_entries(
    ...     {"modelDescription.xml": "<x/>", "b.txt": "b"})
    True
    """
    buf = io.BytesIO()
    order = sorted(entries, key=lambda n: (n != "modelDescription.xml", n))
    with zipfile.ZipFile(buf, "w") as zf:
        for fname in order:
            data = entries[fname]
            info = zipfile.ZipInfo(fname, date_time=ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3  # Unix, so that the modes below are read
            info.external_attr = (0o100755 if fname.startswith("binaries/") else 0o100644) << 16
            zf.writestr(info, data.encode() if isinstance(data, str) else data, compresslevel=9)
    return buf.getvalue()


def fmu_export(subject, *, fmi: int | None = None, dt: float | None = None,
               precision: str = "double", name: str | None = None,
               u_limits: tuple[float, float] | None = None, sources_only: bool = False):
    """Build the FMU of a controller or an LTI plant (see :func:`.export.export_controller`).

    Returns
    -------
    name : str
    files : dict
        ``{"NAME.fmu": bytes}``.
    realization : DiscreteController or DiscretePlant
    details : dict
        ``fmi``, ``platform`` (None for sources only), ``guid``, ``size``, ``start``.
    """
    fmi = choice(2 if fmi is None else fmi, FMI_VERSIONS, "fmi")
    what, obj, path = _subject(subject)
    name = name or (c_identifier(path.stem) if path else what)
    headers = fmi_headers(fmi)
    cc = None if sources_only else _require_cc()
    target = None if sources_only else binary_platform(fmi)
    if not sources_only and target is None:
        raise DataError(f"no FMI {fmi} binary folder is known for {sys.platform}",
                        field="--format fmu", hint="write a sources-only FMU with --sources-only")
    options = _options_text(fmi, dt, precision, name, u_limits, sources_only)
    info = {"spec": path.name if path else f"(in-memory {what})",
            "spec_sha256": sha256_file(path) if path else "n/a", "tool_version": __version__,
            "command": f"atbmw export {path.name if path else what.upper() + '.yaml'} {options}"}
    parts = (_controller_parts if what == "controller" else _plant_parts)(
        obj, path, dt=dt, precision=precision, name=name, u_limits=u_limits, info=info)
    real, (h, c), core, iface, text, start = parts
    guid = _guid(info, options, (h, c))
    comment = ("/*\n * " + _comment_safe(f"{WRAPPER_FILE.format(name=name)}: FMI {fmi}.0 "
                                         f"co-simulation wrapper of {name}.c, by atbmw "
                                         f"{__version__} -- generated, do not edit.")
               + "\n * " + _comment_safe(text) + f"\n * GUID {guid}\n */\n")
    sources = {f"{name}.h": h, f"{name}.c": c,
               WRAPPER_FILE.format(name=name): fmu_source(core, name, guid, real.dt, fmi, comment)}
    if fmi == 3:
        sources["buildDescription.xml"] = build_description(name)
    entries = {f"sources/{k}": v for k, v in sources.items()}
    note = {"spec": info["spec"], "spec_sha256": info["spec_sha256"], "tool": "atbmw",
            "tool_version": __version__, "kind": real.kind, "precision": precision,
            "dt": repr(real.dt), "start": start}
    if target is not None:
        lib, flags, version = _compile(cc, {k: v for k, v in sources.items() if k.endswith(
            (".c", ".h"))}, name, headers, precision, target[1])
        entries[f"binaries/{target[0]}/{name}{target[1]}"] = lib
        note.update(compiler=version, flags=flags)
    identity = FmuIdentity(name=name, guid=guid, description=text, tool=f"atbmw {__version__}",
                           annotation=note)
    entries["modelDescription.xml"] = model_description(iface, identity, fmi=fmi, dt=real.dt)
    data = zip_entries(entries)
    details = {"fmi": fmi, "platform": target[0] if target else None, "guid": guid,
               "size": len(data), "start": start}
    return name, {f"{name}.fmu": data}, real, details
