"""Style files: YAML -> validated dataclasses.

Every dataclass field carries a :class:`Spec` in its metadata (kind, range,
enum choices, item specs, description).  That one description drives both
validation (:func:`parse_style`) and the JSON Schema export
(:func:`json_schema`).  Style errors are raised as
``StyleError("FILE:LINE:COL: key.path: message")``; the first problem in
document order wins.
"""

from __future__ import annotations

import contextvars
import copy
import dataclasses
import difflib
import hashlib
import json
import math
import os
import re
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any, Optional

from nprcli.errors import StyleError, excerpt
from nprcli.lines.types import LINE_TYPES
from nprcli.style.yaml_marks import format_path, load_marked


def _bundled_dir() -> Path:
    """The bundled styles: inside the installed package (a wheel), else the checkout's
    top-level ``styles/`` (an editable install or a source tree)."""
    package = Path(__file__).resolve().parents[1]
    for d in (package / "styles", package.parent / "styles"):
        if (d / "default.yaml").is_file():
            return d
    return package / "styles"


BUNDLED_DIR = _bundled_dir()
MAX_STYLE_BYTES = 4 * 2**20   # a style is a few KB; bigger files are something else
# Bounds past which a value only makes work or overflow, whatever the drawing:
MAX_NUMBER = 1e150     # any number: its square stays finite (directions, planes, distances)
MAX_INT = 2**63 - 1    # any integer: seeds and counts go through int64
MAX_PIXELS = 32768     # an image side, as the CLI's --size
MAX_WIDTH_PX = 1000.0  # a stroke or dot width, a jitter amplitude: round caps and joins have sqrt(w) points
MAX_FACTOR = 100.0     # a thickness factor (pressure, distance, lighting)
MIN_STEP_PX = 0.1      # dashes, jitter wavelengths, hatch pieces, subdivided edges: points per px of stroke

COLOR_NAMES = {"black": "#000000", "white": "#ffffff", "grey": "#808080", "gray": "#808080",
               "red": "#ff0000", "green": "#00ff00", "blue": "#0000ff"}
_HEX = re.compile(r"^#([0-9a-fA-F]{3}|[0-9a-fA-F]{6})$")
COLOR_PATTERN = "^(#([0-9a-fA-F]{3}|[0-9a-fA-F]{6})|" + "|".join(COLOR_NAMES) + ")$"


# ---------------------------------------------------------------- schema ---

@dataclass(frozen=True)
class Spec:
    """How one value is validated and described.

    kind: ``bool`` ``int`` ``float`` ``str`` ``color`` ``enum`` ``object`` ``array``.
    ``items`` (arrays) is one Spec for a variable-length list, or a tuple of
    Specs for a fixed-length tuple.  ``gt`` is an exclusive minimum.
    """

    kind: str
    desc: str = ""
    nullable: bool = False
    min: Optional[float] = None
    max: Optional[float] = None
    gt: Optional[float] = None
    choices: tuple = ()
    items: Any = None
    min_items: int = 0
    cls: Optional[type] = None
    hashed_at_default: bool = True  # False: left out of the style hash while at its default


def opt(default, kind: str, desc: str, **kw):
    """A dataclass field with a default and its :class:`Spec` in the metadata.

    A dataclass type as ``default`` means "a fresh default instance" (kind object).
    """
    if isinstance(default, type):
        return field(default_factory=default, metadata={"spec": Spec(kind, desc, cls=default, **kw)})
    meta = {"spec": Spec(kind, desc, **kw)}
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    return field(default=default, metadata=meta)


def num(**kw) -> Spec:
    """Spec for a number (ints accepted) used as an array item."""
    return Spec("float", **kw)


def spec_of(f: dataclasses.Field) -> Spec:
    """The :class:`Spec` of a style dataclass field."""
    return f.metadata["spec"]


# ------------------------------------------------------------ data model ---

@dataclass(frozen=True)
class Page:
    """Output page: size, margin, background, dpi."""

    size: Optional[tuple] = opt(None, "array", "image size in pixels [width, height]; the CLI --size wins",
                                nullable=True, items=(Spec("int", min=1, max=MAX_PIXELS),) * 2)
    margin: float = opt(0.05, "float", "margin as a fraction of the image", min=0, max=0.45)
    background: Optional[str] = opt("#ffffff", "color", "background colour, or null for transparent",
                                    nullable=True)
    dpi: float = opt(96.0, "float", "pixels per inch, for the SVG page size in mm", gt=0)
    paper: Optional[str] = opt(None, "str", "paper: a3, a4, a5, letter, legal or WxHmm (e.g. 300x200mm); the "
                               "drawing is fitted to it, the SVG has its size in mm and the image is "
                               "mm / 25.4 * dpi px; null = size in pixels (the CLI --page)", nullable=True)
    landscape: bool = opt(False, "bool", "with paper: the long side across (the CLI --landscape)")
    margin_mm: Optional[float] = opt(None, "float", "margin on every side in mm, instead of margin (the CLI "
                                     "--margin-mm)", nullable=True, min=0)

    def _check(self):
        if self.paper is not None:
            from nprcli.page import paper_mm
            try:
                paper_mm(self.paper)
            except ValueError as exc:
                return ("paper",), str(exc)
            if self.size is not None:
                return ("paper",), "give either size (pixels) or paper, not both"
        return None


@dataclass(frozen=True)
class Features:
    """Which mesh features are extracted."""

    crease_angle: float = opt(30.0, "float", "dihedral angle in degrees above which an edge is a crease",
                              min=0, max=180)
    silhouette: Optional[bool] = opt(None, "bool", "extract silhouettes; null = automatic (off for smooth meshes)",
                                     nullable=True)
    tolerance: float = opt(0.25, "float", "adaptive refinement near contours: image-space error in px; "
                           "0 turns refinement off (the CLI --tolerance wins)", min=0)


@dataclass(frozen=True)
class Plotter:
    """Pen-plotter output mode."""

    enabled: bool = opt(False, "bool", "what a pen draws: one layer and colour per pen, strokes wider than "
                        "the pen as parallel passes, fill regions hatched, travel ordering (the CLI --plotter)")
    pen_width: float = opt(0.5, "float", "pen width in mm", min=0.01, max=100)
    tolerance: float = opt(0.05, "float", "strokes whose ends are closer than this (mm) are drawn without "
                           "lifting the pen", min=0)


@dataclass(frozen=True)
class Select:
    """Which lines a line set draws."""

    types: list = opt(["contour", "boundary", "crease", "silhouette"], "array", "line types to draw",
                      items=Spec("enum", choices=LINE_TYPES), min_items=1)
    visibility: str = opt("visible", "enum", "which lines by visibility", choices=("visible", "hidden", "all"))
    qi: Optional[tuple] = opt(None, "array",
                              "inclusive quantitative-invisibility range [min, max]; overrides visibility",
                              nullable=True, items=(Spec("int", min=0), Spec("int", min=0)))
    objects: list = opt([], "array", "only lines on these objects: glob patterns matched against object names "
                        "(OBJ 'o', glTF nodes) and OBJ group names ('g'); empty = every object",
                        items=Spec("str"), hashed_at_default=False)
    materials: list = opt([], "array", "only lines on faces of these materials: glob patterns matched against "
                          "OBJ 'usemtl' and glTF material names; empty = every material", items=Spec("str"),
                          hashed_at_default=False)

    def _check(self):
        if self.qi is not None and self.qi[1] < self.qi[0]:
            return ("qi", 1), f"must be >= qi[0] ({self.qi[0]}), got {self.qi[1]}"
        return None


@dataclass(frozen=True)
class Pressure:
    """Thickness variation along each stroke."""

    shape: str = opt("taper", "enum", "linear: thick at start to thin at end; taper: thin at both ends; "
                     "custom: piecewise-linear 'points'", choices=("linear", "taper", "custom"))
    min: float = opt(0.2, "float", "relative thickness at the thin end(s)", min=0, max=1)
    points: Optional[list] = opt(None, "array", "for custom: [u along stroke 0..1, thickness factor >= 0], sorted by u",
                                 nullable=True, min_items=2,
                                 items=Spec("array", items=(num(min=0, max=1), num(min=0, max=MAX_FACTOR))))

    def _check(self):
        if self.shape == "custom" and self.points is None:
            return ("shape",), "shape 'custom' needs 'points'"
        for i in range(1, len(self.points or ())):
            if self.points[i][0] < self.points[i - 1][0]:
                return ("points", i, 0), f"points must be sorted by u, got {self.points[i][0]:g} " \
                                         f"after {self.points[i - 1][0]:g}"
        return None


@dataclass(frozen=True)
class Distance:
    """Thickness / brightness as a function of camera distance."""

    near: Optional[float] = opt(None, "float",
                                "camera distance where the effect starts; null = nearest point of the model",
                                nullable=True, min=0)
    far: Optional[float] = opt(None, "float", "camera distance where it ends; null = farthest point of the model",
                               nullable=True, min=0)
    thickness: tuple = opt((1.0, 0.4), "array", "thickness factor [at near, at far]",
                     items=(num(min=0, max=MAX_FACTOR), num(min=0, max=MAX_FACTOR)))
    brightness: tuple = opt((0.0, 0.0), "array", "brightness added [at near, at far]",
                            items=(num(min=0, max=1), num(min=0, max=1)))

    def _check(self):
        if self.near is not None and self.far is not None and self.far <= self.near:
            return ("far",), f"must be > near ({self.near:g}), got {self.far:g}"
        return None


@dataclass(frozen=True)
class Lighting:
    """Thickness / brightness from a directional light."""

    direction: tuple = opt((-1.0, 1.0, 1.0), "array", "direction toward the light in camera space "
                           "(x right, y up, z toward the viewer)", items=(num(), num(), num()))
    mode: str = opt("thickness", "enum", "what the light modulates", choices=("thickness", "brightness", "both"))
    lit: float = opt(0.5, "float", "thickness factor (or brightness) where fully lit", min=0, max=MAX_FACTOR)
    unlit: float = opt(2.0, "float", "thickness factor (or brightness) where unlit", min=0, max=MAX_FACTOR)

    def _check(self):
        if not any(self.direction):
            return ("direction",), "must not be all zero"
        return None


@dataclass(frozen=True)
class Dash:
    """Dashed strokes."""

    dash: float = opt(6.0, "float", "dash length in px", min=MIN_STEP_PX)
    gap: float = opt(4.0, "float", "gap length in px", min=MIN_STEP_PX)


@dataclass(frozen=True)
class Jitter:
    """Hand-drawn noise."""

    thickness: float = opt(0.0, "float", "relative thickness noise amplitude", min=0, max=1)
    amplitude: float = opt(0.0, "float", "geometric displacement in px", min=0, max=MAX_WIDTH_PX)
    wavelength: float = opt(20.0, "float", "noise wavelength in px", min=MIN_STEP_PX)
    overdraw: int = opt(1, "int", "number of repeated strokes", min=1, max=8)


# directory of the style file being parsed: texture files are relative to it (see parse_style)
_STYLE_DIR: contextvars.ContextVar = contextvars.ContextVar("npr_style_dir", default=None)
TEXTURE_TYPES = ("pencil", "brush", "charcoal", "felt", "image")


@dataclass(frozen=True)
class StrokeTexture:
    """Ink texture mapped onto every stroke (see nprcli/stroke_textures and nprcli/strips).

    PNG output samples the texture (bilinear, mipmapped) on each stroke's strip mesh: across the
    stroke 0..1, along it arc length / (width * aspect) so the texture keeps its aspect ratio.
    SVG output cannot texture: it draws an outline whose width follows the texture's profile
    (the column-average coverage along the stroke)."""

    type: str = opt("pencil", "enum", "procedural texture, or 'image' for a PNG 'file'", choices=TEXTURE_TYPES)
    file: Optional[str] = opt(None, "str", "image: PNG file (relative to the style file); its width runs along "
                              "the stroke; ink = alpha if it has transparency, else darkness", nullable=True)
    seed: int = opt(0, "int", "seed of the procedural texture", min=0)
    scale: float = opt(1.0, "float", "texture length along the stroke, relative to aspect-preserving", gt=0)
    strength: float = opt(1.0, "float", "0 = flat ink, 1 = full texture", min=0, max=1)

    def __post_init__(self):
        path = None
        if self.file is not None:
            path = Path(self.file).expanduser()
            base = _STYLE_DIR.get()
            if not path.is_absolute() and base is not None:
                path = Path(base) / path
        object.__setattr__(self, "_path", path)

    @property
    def path(self) -> Optional[Path]:
        """The texture file resolved against the style file's directory (None: procedural)."""
        return self._path

    def _check(self):
        if self.type == "image" and self.file is None:
            return ("type",), "type 'image' needs 'file'"
        if self.file is not None and self.type != "image":
            return ("file",), "a texture 'file' needs type: image"
        if self.file is not None and not self._path.is_file():
            return ("file",), f"texture file not found: {self._path}"
        return None


@dataclass(frozen=True)
class StrokeShape:
    """Stylized edges by turning angle (see nprcli/turning): each polyline edge E1 becomes a curve
    bulging left, a straight line or a curve bulging right, from E1.E2 with the next edge E2."""

    type: str = opt("turning", "enum", "shape rule", choices=("turning",))
    angle: float = opt(45.0, "float", "d in degrees: E1.E2 < -cos d: leftward; > cos d: rightward; "
                       "else straight", gt=0, max=89.9)
    randomness: float = opt(0.0, "float", "probability that an edge's shape is drawn at random instead",
                            min=0, max=1)
    bulge: float = opt(0.2, "float", "height of a curved edge as a fraction of its length", min=0, max=1)
    max_edge: float = opt(12.0, "float", "edges longer than this (px) are first cut into equal pieces, so long "
                          "straight lines get a row of small curves, not one big one", min=MIN_STEP_PX)
    seed: int = opt(0, "int", "seed of the random choice", min=0)


@dataclass(frozen=True)
class LineSet:
    """One pass of strokes: a selection plus how to draw it."""

    name: str = opt("", "str", "line set name; default 'set<index>'")
    select: Select = opt(Select, "object", "which lines to draw")
    color: str = opt("#000000", "color", "stroke colour: '#rgb', '#rrggbb' or " + ", ".join(COLOR_NAMES))
    thickness: float = opt(1.5, "float", "stroke width in px", min=0, max=MAX_WIDTH_PX)
    alpha: float = opt(1.0, "float", "opacity", min=0, max=1)
    brightness: Optional[float] = opt(None, "float", "grey level 0 (black) .. 1 (white); overrides the colour's",
                                      nullable=True, min=0, max=1)
    cap: str = opt("round", "enum", "stroke line cap", choices=("round", "butt", "square"))
    join: str = opt("round", "enum", "stroke line join", choices=("round", "miter", "bevel"))
    pen: int = opt(1, "int", "plotter pen / layer number", min=1)
    pressure: Optional[Pressure] = opt(None, "object", "thickness along the stroke", nullable=True, cls=Pressure)
    distance: Optional[Distance] = opt(None, "object", "distance modifier", nullable=True, cls=Distance)
    lighting: Optional[Lighting] = opt(None, "object", "lighting modifier", nullable=True, cls=Lighting)
    dash: Optional[Dash] = opt(None, "object", "dashed strokes", nullable=True, cls=Dash)
    jitter: Optional[Jitter] = opt(None, "object", "hand-drawn noise", nullable=True, cls=Jitter)
    simplify: float = opt(0.0, "float", "polyline simplification tolerance in px (0 = off)", min=0)
    min_length: float = opt(0.0, "float", "drop strokes shorter than this, px", min=0)
    texture: Optional[StrokeTexture] = opt(None, "object", "ink texture on the strokes (PNG); SVG gets a "
                                           "width profile", nullable=True, cls=StrokeTexture)
    stroke_shape: Optional[StrokeShape] = opt(None, "object", "stylized edges by turning angle",
                                              nullable=True, cls=StrokeShape)


@dataclass(frozen=True)
class Fill:
    """A surface fill drawn under the lines (see nprcli/fills)."""

    type: str = opt("toon", "enum", "fill method",
                    choices=("toon", "sketch", "stipple", "hatch", "engrave", "section-hatch"))
    objects: list = opt([], "array", "restrict the fill to these objects: glob patterns matched against object "
                        "and OBJ group names, or decimal indices as strings (e.g. '0'); empty = every object",
                        items=Spec("str"))
    materials: list = opt([], "array", "restrict the fill to faces of these materials (glob patterns); empty = "
                          "every material", items=Spec("str"), hashed_at_default=False)
    light: Optional[tuple] = opt(None, "array", "direction toward the light in camera space (x right, y up, "
                                 "z toward the viewer); null = a headlight [0, 0, 1]", nullable=True,
                                 items=(num(), num(), num()))
    # toon (Lake et al.): C = a_g a_m + a_l a_m + d_l d_m max(L.n, 0), L.n indexing a 1D texture
    material: str = opt("#e0a060", "color", "toon: material colour (a_m = d_m) for the default 2-texel texture")
    ambient: float = opt(0.45, "float", "toon: a_g + a_l, the ambient light of the default texture", min=0, max=1)
    diffuse: float = opt(0.55, "float", "toon: d_l, the diffuse light of the default texture", min=0, max=1)
    texture: Optional[list] = opt(None, "array", "toon: a 1D texture, colours of evenly spaced texels (texel i "
                                  "centred at (i + 0.5) / n); null = the 2-texel shadow/lit texture of the "
                                  "material", nullable=True, min_items=1, items=Spec("color"))
    gradient: Optional[list] = opt(None, "array", "toon: colour stops [position 0..1, colour] sorted by position "
                                   "(instead of a texture)", nullable=True, min_items=1,
                                   items=Spec("array", items=(num(min=0, max=1), Spec("color"))))
    lookup: str = opt("nearest", "enum", "toon: texture lookup", choices=("nearest", "linear"))
    bands: int = opt(8, "int", "toon: flat bands per linear gradient in SVG output", min=2, max=64)
    # marks (stipple, hatch, engrave lines)
    color: str = opt("#000000", "color", "ink colour of dots, hatches and engraved lines")
    thickness: float = opt(1.0, "float", "stipple dot diameter / hatch line width in px", gt=0, max=MAX_WIDTH_PX)
    spacing: float = opt(4.0, "float", "stipple cell size / hatch particle spacing in px", min=MIN_STEP_PX)
    gamma: float = opt(1.0, "float", "tone curve: darkness ** gamma (< 1 darkens, > 1 lightens)", gt=0)
    ambient_tone: float = opt(0.0, "float", "stipple/hatch/engrave/sketch: brightness = a + (1 - a) max(L.n, 0)",
                              min=0, max=1)
    bright: float = opt(0.85, "float", "hatch: brightness above which a particle is in a bright spot (no hatch)",
                        min=0, max=1)
    length: float = opt(0.04, "float", "hatch: world-space hatch length as a fraction of the model diagonal", gt=0)
    max_piece: float = opt(4.0, "float", "hatch: longest straight piece of a hatch line on screen, px",
                           min=MIN_STEP_PX)
    # engrave (Leister): plane families
    planes: list = opt([(1.0, 0.35, 0.0, 0.0, 0.012)], "array",
                       "engrave: plane families [e_x, e_y, e_z, e_4, a]: world normal e, offset e_4 and period a "
                       "(both fractions of the model diagonal)", min_items=1,
                       items=Spec("array", items=(num(), num(), num(), num(), num(gt=0))))
    combine: str = opt("product", "enum", "engrave: how families combine (product: crossing hatches; max: only "
                       "where every family inks)", choices=("product", "max"))
    strength: float = opt(0.9, "float", "engrave: line width as a fraction of the period at full darkness",
                          min=0, max=1)
    # sketch (Lake et al. pencil)
    levels: int = opt(8, "int", "sketch: stroke textures in the table (density steps)", min=2, max=32)
    tile: int = opt(128, "int", "sketch: stroke texture size in px", min=16, max=1024)
    paper: bool = opt(True, "bool", "sketch: draw a paper texture over the whole page")
    # section-hatch: the engineering hatching of cut faces
    angle: float = opt(45.0, "float", "section-hatch: hatch angle in degrees (counter-clockwise on the page) of "
                       "the first object; the next ones alternate to 180 - angle, then the spacing shrinks",
                       min=0, max=180, hashed_at_default=False)
    spacing_mm: float = opt(2.0, "float", "section-hatch: distance between hatch lines on the page, mm", gt=0,
                            hashed_at_default=False)

    def _check(self):
        if self.light is not None and not any(self.light):
            return ("light",), "must not be all zero"
        for i in range(1, len(self.gradient or ())):
            if self.gradient[i][0] < self.gradient[i - 1][0]:
                return ("gradient", i, 0), "stops must be sorted by position"
        for i, p in enumerate(self.planes):
            if not any(p[:3]):
                return ("planes", i), "plane normal must not be all zero"
        return None


@dataclass(frozen=True)
class Style:
    """A complete style.  ``Style()`` is the default style."""

    name: str = opt("default", "str", "style name; defaults to the file name")
    description: str = opt("", "str", "what the style is for")
    page: Page = opt(Page, "object", "output page")
    features: Features = opt(Features, "object", "feature extraction")
    line_sets: list = opt([LineSet()], "array", "line sets, drawn in order", items=Spec("object", cls=LineSet),
                          min_items=1)
    plotter: Plotter = opt(Plotter, "object", "pen-plotter mode")
    fills: list = opt([], "array", "surface fills under the lines, drawn in order", items=Spec("object", cls=Fill))
    sections: list = opt([], "array", "section planes [x, y, z, nx, ny, nz] (world units): the part of the model "
                         "on the side the normal points to is removed and the cut closed by a face (line type "
                         "'section'); the CLI --section replaces them", items=Spec("array", items=(num(),) * 6),
                         hashed_at_default=False)
    seed: Optional[int] = opt(None, "int", "random seed; the CLI --seed wins; null = 0", nullable=True, min=0)

    def __post_init__(self):
        named = [ls if ls.name else dataclasses.replace(ls, name=f"set{i}")
                 for i, ls in enumerate(self.line_sets)]
        object.__setattr__(self, "line_sets", named)

    def _check(self):
        seen = set()
        for i, ls in enumerate(self.line_sets):
            if ls.name in seen:
                return ("line_sets", i, "name"), f"duplicate line set name '{ls.name}'"
            seen.add(ls.name)
        for i, p in enumerate(self.sections):
            if not any(p[3:]):
                return ("sections", i), "the plane normal [nx, ny, nz] must not be all zero"
        return None

    @property
    def digest(self) -> str:
        """Short content hash, see :func:`style_hash`."""
        return style_hash(self)


# ------------------------------------------------------------ validation ---

class _Invalid(Exception):
    def __init__(self, path, msg, at_key=False):
        super().__init__(msg)
        self.path, self.msg, self.at_key = tuple(path), msg, at_key


_EXPECTED = {"bool": "a boolean", "int": "an integer", "float": "a number", "str": "a string",
             "color": "a colour", "enum": "a string", "object": "a mapping", "array": "a list"}


def _describe(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return f"boolean {str(v).lower()}"
    if isinstance(v, int):
        return f"integer {_num(v)}"
    if isinstance(v, float):
        return f"number {v:g}"
    if isinstance(v, str):
        return f"string {excerpt(v)}"
    return {list: "a list", dict: "a mapping"}.get(type(v), type(v).__name__)


def _num(v) -> str:
    if not isinstance(v, int):
        return f"{v:g}"
    text = str(v)
    return text if len(text) <= 20 else f"{text[:12]}... ({len(text)} digits)"


def _did_you_mean(word, options) -> str:
    close = difflib.get_close_matches(str(word), list(options), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def normalize_color(value: str) -> Optional[str]:
    """``'#abc'``, ``'#AABBCC'`` or a colour name -> ``'#rrggbb'``; None if not a colour."""
    if value in COLOR_NAMES:
        return COLOR_NAMES[value]
    if _HEX.match(value):
        h = value[1:].lower()
        return "#" + ("".join(c * 2 for c in h) if len(h) == 3 else h)
    return None


def color_rgb(value: str) -> tuple[float, float, float]:
    """A (validated) colour string -> (r, g, b) in 0..1."""
    h = normalize_color(value)
    if h is None:
        raise ValueError(f"not a colour: {value!r}")
    return tuple(int(h[i:i + 2], 16) / 255 for i in (1, 3, 5))


def _convert(value, spec: Spec, path):
    kind = spec.kind
    if value is None:
        if spec.nullable:
            return None
        raise _Invalid(path, f"expected {_EXPECTED[kind]}, got null")
    if kind == "object":
        return _build(spec.cls, value, path)
    if kind == "array":
        return _convert_array(value, spec, path)
    ok = {"bool": isinstance(value, bool),
          "int": isinstance(value, int) and not isinstance(value, bool),
          "float": isinstance(value, (int, float)) and not isinstance(value, bool)}.get(kind, isinstance(value, str))
    if not ok:
        raise _Invalid(path, f"expected {_EXPECTED[kind]}, got {_describe(value)}")
    if kind == "float":
        value = float(value)
        if not math.isfinite(value):
            raise _Invalid(path, f"must be a finite number, got {value}")
    if kind in ("int", "float"):
        if spec.min is not None and value < spec.min:
            raise _Invalid(path, f"must be >= {_num(spec.min)}, got {_num(value)}")
        if spec.gt is not None and value <= spec.gt:
            raise _Invalid(path, f"must be > {_num(spec.gt)}, got {_num(value)}")
        if spec.max is not None and value > spec.max:
            raise _Invalid(path, f"must be <= {_num(spec.max)}, got {_num(value)}")
        bound = MAX_NUMBER if kind == "float" else MAX_INT
        if abs(value) > bound:
            raise _Invalid(path, f"must be between -{_num(bound)} and {_num(bound)}, got {_num(value)}")
    elif kind == "enum" and value not in spec.choices:
        raise _Invalid(path, f"unknown value {excerpt(value)}, expected one of {', '.join(spec.choices)}"
                             + _did_you_mean(value, spec.choices))
    elif kind == "color":
        hexed = normalize_color(value)
        if hexed is None:
            raise _Invalid(path, f"bad colour {excerpt(value)}, expected '#rgb', '#rrggbb' or one of "
                                 f"{', '.join(COLOR_NAMES)}" + _did_you_mean(value, COLOR_NAMES))
        value = hexed
    return value


def _convert_array(value, spec: Spec, path):
    if not isinstance(value, list):
        raise _Invalid(path, f"expected a list, got {_describe(value)}")
    if isinstance(spec.items, tuple):
        n = len(spec.items)
        if len(value) != n:
            raise _Invalid(path, f"expected a list of {n} items, got {len(value)}")
        return tuple(_convert(v, s, path + (i,)) for i, (v, s) in enumerate(zip(value, spec.items)))
    if len(value) < spec.min_items:
        raise _Invalid(path, f"expected at least {spec.min_items} item(s), got {len(value)}")
    return [_convert(v, spec.items, path + (i,)) for i, v in enumerate(value)]


def _build(cls, data, path):
    if not isinstance(data, dict):
        raise _Invalid(path, f"expected a mapping, got {_describe(data)}")
    specs = {f.name: spec_of(f) for f in fields(cls)}
    kwargs = {}
    for key, value in data.items():
        if key not in specs:
            raise _Invalid(path + (key,), "unknown key" + _did_you_mean(key, specs), at_key=True)
        kwargs[key] = _convert(value, specs[key], path + (key,))
    obj = cls(**kwargs)
    problem = obj._check() if hasattr(obj, "_check") else None
    if problem:
        raise _Invalid(path + problem[0], problem[1])
    return obj


# --------------------------------------------------------------- loading ---

def parse_style(text: str, filename: str) -> Style:
    """Parse and validate style YAML; ``filename`` is used in error messages.

    A missing ``name`` defaults to the file's stem; unnamed line sets are
    named ``set<index>``.
    """
    doc = load_marked(text, filename)
    if doc.data is None:
        raise StyleError(f"{filename}:1:1: <root>: empty style file (write '{{}}' for all defaults)")
    token = _STYLE_DIR.set(Path(filename).resolve().parent)  # texture files are relative to it
    try:
        style = _build(Style, doc.data, ())
    except _Invalid as e:
        line, col = doc.locate(e.path, key=e.at_key)
        raise StyleError(f"{filename}:{line}:{col}: {format_path(e.path)}: {e.msg}") from None
    finally:
        _STYLE_DIR.reset(token)
    if "name" not in doc.data:
        style = dataclasses.replace(style, name=Path(filename).stem)
    return style


def style_from_dict(data: dict, source: str = "<dict>") -> Style:
    """A Style from plain data shaped like the YAML (``{"line_sets": [{"color": "red"}]}``);
    ``source`` names it in errors (``SOURCE: key.path: message``)."""
    if not isinstance(data, dict):
        raise StyleError(f"{source}: <root>: expected a mapping, got {_describe(data)}")
    try:
        style = _build(Style, data, ())
    except _Invalid as e:
        raise StyleError(f"{source}: {format_path(e.path)}: {e.msg}") from None
    return style


def bundled_names() -> list[str]:
    """Sorted names of the bundled styles (``styles/*.yaml``)."""
    return sorted(p.stem for p in BUNDLED_DIR.glob("*.yaml"))


def resolve_style_path(name_or_path: str) -> Path:
    """A bundled style name (``pencil``) or a path to a style file -> its Path.

    Strings that look like paths (a directory separator or a .yaml/.yml
    suffix) are only looked up as files; other strings are bundled names first.
    """
    looks_like_path = os.sep in name_or_path or "/" in name_or_path or \
        name_or_path.endswith((".yaml", ".yml"))
    if not looks_like_path and name_or_path in bundled_names():
        return BUNDLED_DIR / f"{name_or_path}.yaml"
    path = Path(name_or_path)
    if path.is_file():
        return path
    names = bundled_names()
    raise StyleError(f"{name_or_path}: no such style file or bundled style (bundled: {', '.join(names)})"
                     + _did_you_mean(Path(name_or_path).stem, names))


def load_style(name_or_path: Optional[str]) -> Style:
    """Load a bundled style by name or a style file by path; None -> the bundled ``default``
    (so running without a style and with ``--style default`` give the same drawing)."""
    if name_or_path is None:
        if "default" not in bundled_names():
            return Style()
        name_or_path = "default"
    path = resolve_style_path(name_or_path)
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_STYLE_BYTES + 1)
    except OSError as e:
        raise StyleError(f"{path}: cannot read style file: {e.strerror or e}") from None
    if len(raw) > MAX_STYLE_BYTES:
        raise StyleError(f"{path}: not a style file (larger than {MAX_STYLE_BYTES // 2**20} MB)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise StyleError(f"{path}: not a style file (not UTF-8 text: byte 0x{raw[e.start]:02x} at "
                         f"offset {e.start})") from None
    return parse_style(text, str(path))


# ---------------------------------------------------------------- export ---

def _plain(obj):
    if is_dataclass(obj):
        return {f.name: _plain(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


def style_to_dict(style: Style) -> dict:
    """The style as plain JSON/YAML-able data (tuples become lists)."""
    return _plain(style)


def _hashed(obj):
    """Like ``_plain``, without the fields that leave the hash alone at their default (options
    added later: a style that does not use them keeps the hash it had)."""
    if is_dataclass(obj):
        out = {}
        for f in fields(obj):
            value = getattr(obj, f.name)
            if not spec_of(f).hashed_at_default and value == _default_of(f):
                continue
            out[f.name] = _hashed(value)
        return out
    if isinstance(obj, (list, tuple)):
        return [_hashed(v) for v in obj]
    return obj


def _default_of(f: dataclasses.Field):
    return f.default_factory() if f.default is dataclasses.MISSING else f.default


def style_hash(style: Style) -> str:
    """First 12 hex chars of the sha256 of the style's canonical JSON (all fields, incl. name;
    see ``_hashed``)."""
    blob = json.dumps(_hashed(style), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


_JSON_TYPES = {"bool": "boolean", "int": "integer", "float": "number", "str": "string",
               "color": "string", "enum": "string", "array": "array"}


def _spec_schema(spec: Spec, defs: dict) -> dict:
    if spec.kind == "object":
        _class_schema(spec.cls, defs)
        ref = {"$ref": f"#/$defs/{spec.cls.__name__}"}
        return {"anyOf": [ref, {"type": "null"}]} if spec.nullable else ref
    t = _JSON_TYPES[spec.kind]
    s: dict = {"type": [t, "null"] if spec.nullable else t}
    for key, attr in (("minimum", spec.min), ("maximum", spec.max), ("exclusiveMinimum", spec.gt)):
        if attr is not None:
            s[key] = attr
    if spec.kind == "enum":
        s["enum"] = list(spec.choices) + ([None] if spec.nullable else [])
    if spec.kind == "color":
        s["pattern"] = COLOR_PATTERN
    if spec.kind == "array":
        if isinstance(spec.items, tuple):
            s["prefixItems"] = [_spec_schema(i, defs) for i in spec.items]
            s["items"] = False
            s["minItems"] = s["maxItems"] = len(spec.items)
        else:
            s["items"] = _spec_schema(spec.items, defs)
            if spec.min_items:
                s["minItems"] = spec.min_items
    return s


def _class_schema(cls, defs: dict) -> dict:
    if cls.__name__ in defs:
        return defs[cls.__name__]
    schema = defs[cls.__name__] = {"type": "object", "description": (cls.__doc__ or "").strip(),
                                   "additionalProperties": False, "properties": {}}
    default = cls()
    for f in fields(cls):
        spec = spec_of(f)
        prop = _spec_schema(spec, defs)
        prop["description"] = spec.desc
        prop["default"] = _plain(getattr(default, f.name))
        schema["properties"][f.name] = prop
    return schema


def json_schema() -> dict:
    """JSON Schema (draft 2020-12) for style files, generated from the field specs."""
    defs: dict = {}
    root = dict(_class_schema(Style, defs))
    del defs["Style"]
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "$id": "https://npr.invalid/style.schema.json", "title": "npr style", **root, "$defs": defs}
