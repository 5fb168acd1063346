"""The one visual language of every figure: colours, line styles, markers, and how lines are tagged.

* **Colour = controller.** Each controller gets one colour from its kind's family, in a fixed
  order keyed by its kind and then its label (case-insensitive): UIE-LQGs blues (Okabe–Ito
  blue, sky blue, then Paul Tol's light blue), LQGs vermillion (then Tol's red), PIDs bluish
  green, reddish purple, orange (then Tol's green, then yellow), others greys. All are from
  the Okabe–Ito and Tol palettes, safe for the common colour-vision deficiencies; two PIDs
  differ, a UIE-LQG and a PID never pair red with green, and a controller keeps its colour
  in every figure of a report. Black is the reference ``r(t)``; greys are reference lines.
* **Line style = plant category.** Category I (the nominal models) solid, Category II (with
  un-modelled dynamics) dashed, III dotted, IV dash-dot; plants without a category are drawn
  solid, then dashed, dash-dotted (never dotted: dots on a noisy signal read as texture). A wind-tunnel Group 1 (no wind) is drawn like
  Category I and Group 2 (wind) like Category II: with and without what is not modelled.
* **Marker = actuator**, where actuators share an axis (``o s ^ D v ...`` by sorted name).

Every line a figure draws carries a ``gid``: ``"data|<key>"`` for a data curve (``key`` names
its controller as `controller_key` does, or ``other:<what>``) and ``"ref|<what>"`` for a
reference line or marker. A test lays out every figure and checks that each line is tagged,
that no axes holds more than `MAX_CURVES` data curves, and that a controller's curves
have its colour in every figure.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["OKABE_ITO", "CONTROLLER_COLOURS", "KIND_COLOURS", "REFERENCE_COLOUR", "GUIDE_COLOUR", "NEUTRAL_COLOUR",
           "CATEGORY_STYLES", "ACTUATOR_MARKERS", "MAX_CURVES", "KIND_ORDER", "VisualLanguage", "MIN_LUMINANCE",
           "visual_language", "controller_key", "plant_category", "data_gid", "ref_gid",
           "data_line", "ref_line", "ref_hline", "ref_vline", "ref_point"]

#: Okabe & Ito (2008), "Color Universal Design": black, orange, sky blue, bluish green,
#: yellow, blue, vermillion, reddish purple.
OKABE_ITO = ("#000000", "#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00",
             "#CC79A7")
#: Controller colours per kind, in order (a kind's colours cycle when it has more controllers).
KIND_COLOURS = {"uie_lqg": ("#0072B2", "#56B4E9", "#6699CC"),
                "lqg": ("#D55E00", "#EE6677"),
                "pid": ("#009E73", "#CC79A7", "#E69F00", "#117733", "#F0E442"),
                "controller": ("#777777", "#AAAAAA")}
#: Every controller colour is at least this relative luminance (WCAG 2), so that none reads
#: as black next to the black reference r(t) (Tol's indigo #332288 has 0.03).
MIN_LUMINANCE = 0.1
#: Every controller colour, first of each kind first.
CONTROLLER_COLOURS = tuple(dict.fromkeys(c for cs in zip(*(list(v) + [None] * 5 for v in
                                                            KIND_COLOURS.values())) for c in cs if c))
#: The reference r(t) and the -1 point.
REFERENCE_COLOUR = "#000000"
#: Zero lines, limits, crossover guides.
GUIDE_COLOUR = "0.45"
#: Data that belongs to no controller (|M(jw)|, a load, a histogram).
NEUTRAL_COLOUR = "0.25"
#: Line style per plant category.
CATEGORY_STYLES = {"I": "-", "II": "--", "III": ":", "IV": "-."}
#: Styles of plants without a category: solid first (a measured or single plant), never
#: dotted (dots on a noisy signal read as texture).
_FALLBACK_STYLES = ("-", "--", "-.", (0, (5, 1)), (0, (3, 1, 1, 1, 1, 1)))
#: Markers of actuators sharing an axis, by sorted name.
ACTUATOR_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "h", "<", ">")
#: At most this many data curves share an axes; more go to small multiples.
MAX_CURVES = 4
#: Kinds in palette order.
KIND_ORDER = ("uie_lqg", "lqg", "pid")

_CATEGORY = re.compile(r"cat[_ -]?(IV|I{1,3})(?![IVX])", re.IGNORECASE)


def controller_key(kind: str | None, label: str) -> str:
    """The identity a controller's curves carry: ``"uie_lqg:UIE-LQG (Table II)"``.

    Examples
    --------
    >>> controller_key("pid", "PID (paper Table III)")
    'pid:PID (paper Table III)'
    """
    return f"{kind or 'controller'}:{label}"


def plant_category(name: str | None) -> str | None:
    """``"I"``, ``"II"``, ... from a plant's file or display name (``B_catII``, ``B Cat II``).

    Examples
    --------
    >>> plant_category("datasets/paper/models/B_catII.yaml"), plant_category("cylinder")
    ('II', None)
    """
    m = _CATEGORY.search(str(name or ""))
    return m.group(1).upper() if m else None


@dataclass(frozen=True)
class VisualLanguage:
    """Colour per controller, line style per plant, marker per actuator, for one report.

    Build it with `visual_language`; every figure of the report takes its colours,
    styles and markers from it.
    """

    colours: tuple[tuple[str, str], ...]
    styles: tuple[tuple[str, object], ...]
    markers: tuple[tuple[str, str], ...]

    def colour(self, key: str) -> str:
        """The colour of the controller ``key`` (`controller_key`)."""
        return dict(self.colours).get(key, NEUTRAL_COLOUR)

    def line_style(self, plant: str | None) -> object:
        """The line style of a plant (by the name it was registered under)."""
        return dict(self.styles).get(plant or "", "-")

    def marker(self, actuator: str | None) -> str:
        """The marker of an actuator."""
        return dict(self.markers).get(actuator or "", "o")


def visual_language(controllers=(), plants=(), actuators=()) -> VisualLanguage:
    """Assign colours, line styles and markers (see the module docstring).

    Parameters
    ----------
    controllers : iterable of (kind, label)
        Every controller of the report; repeats are fine.
    plants : iterable of str
        Plant names (files or display names); the category is read from the name.
    actuators : iterable of str

    Returns
    -------
    VisualLanguage

    Examples
    --------
    >>> vl = visual_language([("pid", "PID b"), ("uie_lqg", "UIE"), ("pid", "PID a")],
    ...                      ["B Cat I", "B Cat II", "cylinder"], ["L", "B"])
    >>> [vl.colour(controller_key(k, n)) for k, n in (("uie_lqg", "UIE"), ("pid", "PID a"),
    ...                                                 ("pid", "PID b"))]
    ['#0072B2', '#009E73', '#CC79A7']
    >>> [vl.line_style(p) for p in ("B Cat I", "B Cat II", "cylinder")], vl.marker("B")
    (['-', '--', '-'], 'o')
    """
    keys = sorted({(k or "controller", str(n)) for k, n in controllers},
                  key=lambda kn: (KIND_ORDER.index(kn[0]) if kn[0] in KIND_ORDER else len(KIND_ORDER),
                                  kn[0], kn[1].casefold(), kn[1]))
    colours, count = [], {}
    for k, n in keys:
        family = KIND_COLOURS.get(k, KIND_COLOURS["controller"])
        i = count.get(family, 0)
        count[family] = i + 1
        colours.append((controller_key(k, n), family[i % len(family)]))
    colours = tuple(colours)
    names = list(dict.fromkeys(str(p) for p in plants))
    cats = {p: plant_category(p) for p in names}
    styles, spare = [], iter(_FALLBACK_STYLES)
    for p in names:
        c = cats[p]
        styles.append((p, CATEGORY_STYLES[c] if c in CATEGORY_STYLES else next(spare, "-")))
    acts = sorted({str(a) for a in actuators})
    markers = tuple((a, ACTUATOR_MARKERS[i % len(ACTUATOR_MARKERS)]) for i, a in enumerate(acts))
    return VisualLanguage(colours=colours, styles=tuple(styles), markers=markers)


# ----------------------------------------------------------------- tagged drawing

def data_gid(key: str) -> str:
    """The gid of a data curve of ``key`` (a controller key or ``other:<what>``)."""
    return f"data|{key}"


def ref_gid(what: str) -> str:
    """The gid of a reference line or marker."""
    return f"ref|{what}"


def data_line(ax, x, y, *, key: str, colour: str, ls="-", label=None, lw: float = 1.1, **kw):
    """A data curve, tagged with its controller (or ``other:...``) key."""
    (line,) = ax.plot(x, y, color=colour, ls=ls, lw=lw, label=label, gid=data_gid(key), **kw)
    return line


def ref_line(ax, x, y, *, what: str, colour: str = REFERENCE_COLOUR, ls="-", lw: float = 0.9,
             label=None, **kw):
    """A reference curve (``r(t)``, a bound that is not data, a guide)."""
    (line,) = ax.plot(x, y, color=colour, ls=ls, lw=lw, label=label, gid=ref_gid(what), **kw)
    return line


def ref_hline(ax, y, *, what: str, colour: str = GUIDE_COLOUR, ls="--", lw: float = 0.8, **kw):
    """A horizontal guide (0 dB, -180 deg, a limit)."""
    return ax.axhline(y, color=colour, ls=ls, lw=lw, gid=ref_gid(what), **kw)


def ref_vline(ax, x, *, what: str, colour: str = GUIDE_COLOUR, ls=":", lw: float = 0.8, **kw):
    """A vertical guide (a crossover, a time)."""
    return ax.axvline(x, color=colour, ls=ls, lw=lw, gid=ref_gid(what), **kw)


def ref_point(ax, x, y, *, what: str, colour: str, marker: str = "o", ms: float = 5.0, **kw):
    """A marked point (a crossover, a worst case, a step characteristic)."""
    (line,) = ax.plot([x], [y], ls="none", marker=marker, color=colour, ms=ms, gid=ref_gid(what),
                      **kw)
    return line
