"""Plotting (what vpype reads), pages in mm, and the JSON format's version and schema.

vpype reads an SVG's top-level drawable elements into layer 1 and each top-level group into the
layer its label's first number names (0 counts as 1), and ``linemerge -t 0.05mm`` joins paths
whose ends lie within 0.05 mm. The checks below apply those rules to the SVG text itself (and,
where vpype is installed, ask vpype too).
"""

from __future__ import annotations

import functools
import io
import json
import re

import numpy as np
import pytest
from PIL import Image

import nprcli
from nprcli.fills.geometry import Region
from nprcli.output.json_doc import JSON_VERSION, json_schema
from nprcli.style.plotting import STEP, hatch_region, merge_ends, order_for_plotter, pen_passes
from nprcli.style.schema import bundled_names
from nprcli.style.shading import Mark
from tests.support import REPO, assert_one_line_error, npr, npr_process

SPOT = REPO / "samples" / "spot.obj"
SIZE = (220, 220)
DRAWN = ("rect", "path", "polyline", "polygon", "line", "circle", "ellipse")
MM = 96 / 25.4   # px per mm at the default 96 dpi


@functools.lru_cache(maxsize=None)
def spot():
    return nprcli.load(SPOT)


@functools.lru_cache(maxsize=None)
def svg_of(style: str, plotter: bool) -> str:
    return nprcli.render(spot(), style=style, size=SIZE, view=(120, 15), plotter=plotter).to_svg().decode()


def layers_of(svg: str) -> list[tuple[str, str]]:
    """[(inkscape label, body)] of the top-level groups."""
    return re.findall(r'<g id="[^"]*" inkscape:groupmode="layer" inkscape:label="([^"]*)">(.*?)\n</g>', svg, re.S)


def top_level_drawn(svg: str) -> list[str]:
    """Drawable elements outside every group: vpype puts them in layer 1."""
    outside = re.sub(r"<g [^>]*>.*?\n</g>", "", svg, flags=re.S)
    return re.findall(rf"<({'|'.join(DRAWN)})\b", outside)


def paths_of(body: str) -> list[np.ndarray]:
    """Each polyline or polygon (closed: first point repeated) as (K, 2) px."""
    out = []
    for tag, pts in re.findall(r'<(polyline|polygon) [^>]*points="([^"]+)"', body):
        xy = np.array([[float(v) for v in p.split(",")] for p in pts.split()])
        out.append(np.vstack([xy, xy[:1]]) if tag == "polygon" else xy)
    return out


def mergeable(paths: list[np.ndarray], tol: float) -> int:
    """How many paths have an end within ``tol`` of another path's end (what linemerge joins)."""
    if len(paths) < 2:
        return 0
    from scipy.spatial import cKDTree
    ends = np.array([p[k] for p in paths for k in (0, -1)])
    pairs = cKDTree(ends).query_pairs(tol, output_type="ndarray")
    pairs = pairs[pairs[:, 0] // 2 != pairs[:, 1] // 2]
    return int(len(np.unique(pairs // 2)))


# ------------------------------------------------------------------------------ plotting

@pytest.mark.parametrize("style", bundled_names())
def test_every_style_reads_in_vpype_without_a_page_border(style):
    svg = svg_of(style, False)
    assert top_level_drawn(svg) == [], "a top-level element is a path in vpype's layer 1"
    numbers = [int(re.match(r"(\d+) ", label).group(1)) for label, _ in layers_of(svg)]
    assert numbers and 0 not in numbers and len(set(numbers)) == len(numbers), numbers


@pytest.mark.parametrize("style", bundled_names())
def test_plotter_mode_of_every_style_leaves_nothing_to_linemerge(style):
    svg = svg_of(style, True)
    assert top_level_drawn(svg) == []
    layers = layers_of(svg)
    numbers = [int(label.split()[0]) for label, _ in layers]
    assert numbers and 0 not in numbers and len(set(numbers)) == len(numbers)
    pen = 0.5 * MM if style != "plotter" else 0.35 * MM
    total = left = 0
    for _, body in layers:
        assert "<path" not in body, "plotter mode draws pen lines, not filled outlines"
        widths = set(re.findall(r'stroke-width="([^"]+)"', body))
        assert widths <= {f"{pen:.3f}".rstrip("0")}, widths
        colours = set(re.findall(r'stroke="([^"]+)"', body))
        assert len(colours) <= 1, f"one pen, one colour: {colours}"
        paths = paths_of(body)
        total += len(paths)
        left += mergeable(paths, 0.05 * MM)
    assert total > 0
    assert left <= 0.05 * total, (style, left, total)


def test_background_is_the_page_colour_not_a_path(tmp_path):
    style = {"page": {"background": "#ffe0c0"}, "line_sets": [{"color": "black"}]}
    drawing = nprcli.render(spot(), style=style, size=(160, 120))
    svg = drawing.to_svg().decode()
    assert "<rect" not in svg and top_level_drawn(svg) == []
    assert 'style="background-color:#ffe0c0"' in svg and 'pagecolor="#ffe0c0"' in svg
    import cairosvg  # the oracle the other SVG tests use: it still paints the page
    ref = np.asarray(Image.open(io.BytesIO(cairosvg.svg2png(bytestring=drawing.to_svg(), output_width=160,
                                                             output_height=120))).convert("RGB"))
    for y, x in ((0, 0), (119, 159), (0, 159), (60, 2)):
        assert tuple(ref[y, x]) == (255, 224, 192), (y, x, ref[y, x])
    assert tuple(np.asarray(drawing.image())[0, 0, :3]) == (255, 224, 192)
    assert drawing.to_svg() == nprcli.render(spot(), style=style, size=(160, 120)).to_svg()


def test_fill_layer_has_a_number_of_its_own():
    labels = [label for label, _ in layers_of(svg_of("toon", False))]
    assert labels == ["1 fills", "2 outline"]


def test_vpype_itself_where_installed(tmp_path):
    vp = pytest.importorskip("vpype")
    for style in ("toon", "default"):
        for plotter in (False, True):
            path = tmp_path / f"{style}-{plotter}.svg"
            path.write_text(svg_of(style, plotter))
            doc = vp.read_multilayer_svg(str(path), quantization=vp.convert_length("0.1mm"))
            w, h = doc.page_size
            for lc in doc.layers.values():
                for line in lc:
                    assert not (line.real.min() < 1 and line.real.max() > w - 1
                                and line.imag.min() < 1 and line.imag.max() > h - 1), "a page border"
            if plotter:
                before = sum(len(lc) for lc in doc.layers.values())
                for lc in doc.layers.values():
                    lc.merge(tolerance=vp.convert_length("0.05mm"), flip=True)
                assert before - sum(len(lc) for lc in doc.layers.values()) <= 0.05 * before


def _mark(xy, width, closed=False):
    xy = np.asarray(xy, np.float64)
    return Mark(xy, np.broadcast_to(np.asarray(width, np.float64), (len(xy),)).copy(), (0.0, 0.0, 0.0), 1.0,
                closed, "round", "contour", 0)


def test_wide_stroke_becomes_parallel_passes_covering_its_width():
    pen, width = 2.0, 11.0
    passes = pen_passes(_mark([[0, 0], [50, 0], [100, 0]], width), pen)
    assert all(np.all(p.width == pen) for p in passes)
    offsets = sorted({round(float(p.xy[0, 1]), 6) for p in passes})
    assert offsets[0] == pytest.approx(-(width - pen) / 2) and offsets[-1] == pytest.approx((width - pen) / 2)
    assert max(np.diff(offsets)) <= STEP * pen + 1e-9   # no paper between passes
    assert all(np.ptp(p.xy[:, 1]) < 1e-9 for p in passes)  # each pass parallel to the stroke
    assert len(pen_passes(_mark([[0, 0], [10, 0]], 0.8 * pen), pen)) == 1   # thin: one pass


def test_tapered_stroke_adds_passes_only_where_it_is_wide():
    x = np.linspace(0, 100, 101)
    w = 1.0 + 9.0 * np.sin(np.pi * x / 100)      # 1 px at the ends, 10 px in the middle
    passes = pen_passes(_mark(np.stack([x, 0 * x], axis=1), w), 2.0)
    outer = max(passes, key=lambda p: np.abs(p.xy[:, 1]).max())
    assert 20 < outer.xy[:, 0].min() and outer.xy[:, 0].max() < 80
    assert len(passes) > 3


def test_closed_wide_stroke_gives_closed_passes():
    t = np.linspace(0, 2 * np.pi, 41)
    ring = np.stack([50 + 20 * np.cos(t), 50 + 20 * np.sin(t)], axis=1)
    ring[-1] = ring[0]
    passes = pen_passes(_mark(ring, 7.0, closed=True), 2.0)
    assert len(passes) >= 3 and all(p.closed for p in passes)
    radii = sorted(round(float(np.hypot(*(p.xy[0] - 50))), 3) for p in passes)
    assert radii[0] == pytest.approx(17.5, abs=0.1) and radii[-1] == pytest.approx(22.5, abs=0.1)


def test_fill_regions_are_hatched_by_darkness():
    square = [np.array([[0, 0], [40, 0], [40, 40], [0, 40]], np.float64)]
    black = hatch_region(Region("r", square, (0.0, 0.0, 0.0)), 2.0)
    grey = hatch_region(Region("r", square, (0.5, 0.5, 0.5)), 2.0)
    assert hatch_region(Region("r", square, (1.0, 1.0, 1.0)), 2.0) == []
    assert len(black) > 1.8 * len(grey) > 0
    pts = np.vstack([m.xy for m in black])
    assert pts.min() >= -1e-9 and pts.max() <= 40 + 1e-9   # inside the region


def test_touching_strokes_are_joined_and_ordered():
    a = _mark([[0, 0], [10, 0]], 1.0)
    b = _mark([[20, 0], [10.1, 0]], 1.0)    # ends 0.1 px apart, the wrong way round
    c = _mark([[50, 50], [60, 50]], 1.0)
    merged = merge_ends([a, b, c], 0.19)
    assert len(merged) == 2
    assert np.allclose(merged[0].xy[[0, -1]], [[0, 0], [20, 0]])
    ordered = order_for_plotter([c, _mark([[5, 5], [0, 0]], 1.0)])
    assert np.allclose(ordered[0].xy[0], [0, 0])   # nearest the origin, reversed


def test_plotter_svg_bytes_are_the_same_in_another_process(tmp_path):
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    for out, run in ((a, npr), (b, npr_process)):
        run("render", SPOT, "-o", out, "--style", "toon", "--size", "200x200", "--plotter", check=True)
    assert a.read_bytes() == b.read_bytes()


def test_plotter_flag_turns_any_style_into_pen_lines(tmp_path):
    out = tmp_path / "ink.svg"
    npr("render", SPOT, "-o", out, "--style", "ink", "--size", "200x200", "--plotter", check=True)
    svg = out.read_text()
    assert 'inkscape:label="1 pen 1"' in svg and "<path" not in svg
    assert set(re.findall(r'stroke-width="([^"]+)"', svg)) == {"1.89"}   # 0.5 mm at 96 dpi


# --------------------------------------------------------------------------------- pages

def _root(svg: str) -> str:
    return re.search(r"<svg [^>]*>", svg).group(0)


@pytest.mark.parametrize("page, landscape, mm, px", [
    ("a4", False, (210, 297), (794, 1123)),
    ("a4", True, (297, 210), (1123, 794)),
    ("letter", False, (215.9, 279.4), (816, 1056)),
    ("300x200mm", False, (300, 200), (1134, 756)),
])
def test_page_sizes_in_mm_and_pixels(tmp_path, page, landscape, mm, px):
    svg, png = tmp_path / "p.svg", tmp_path / "p.png"
    npr("render", SPOT, "-o", svg, "-o", png, "--page", page, *(["--landscape"] if landscape else []),
        "--style", "plotter", check=True)
    root = _root(svg.read_text())
    assert f'width="{mm[0]:g}mm" height="{mm[1]:g}mm"' in root
    assert f'viewBox="0 0 {px[0]} {px[1]}"' in root
    assert px == (round(mm[0] / 25.4 * 96), round(mm[1] / 25.4 * 96))
    assert Image.open(png).size == px


def test_page_margin_in_mm_keeps_the_drawing_off_every_edge(tmp_path):
    doc = tmp_path / "p.json"
    npr("render", SPOT, "-o", doc, "--page", "a5", "--landscape", "--margin-mm", "15", check=True)
    d = json.loads(doc.read_text())
    assert (d["width"], d["height"]) == (794, 559)
    assert d["page"] == {"width_mm": 210.0, "height_mm": 148.0, "dpi": 96.0}
    pts = np.vstack([s["points"] for s in d["strokes"]])
    m = 15 * MM
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    assert np.all(lo >= m - 1) and np.all(hi <= np.array([794, 559]) - m + 1)
    assert min(lo[0] - m, lo[1] - m, 794 - m - hi[0], 559 - m - hi[1]) < 2   # fitted: touches one side


def test_page_from_the_style_and_its_dpi(tmp_path):
    style = tmp_path / "s.yaml"
    style.write_text("page: {paper: a6x, dpi: 150}\n")
    assert_one_line_error(npr("render", SPOT, "-o", tmp_path / "x.svg", "--style", style), "page.paper")
    style.write_text("page: {paper: a5, landscape: true, dpi: 150, margin_mm: 5}\n")
    d = nprcli.render(SPOT, style=str(style))
    assert (d.width, d.height) == (round(210 / 25.4 * 150), round(148 / 25.4 * 150))
    assert 'width="210mm" height="148mm"' in _root(d.to_svg().decode())
    sized = nprcli.render(spot(), style=str(style), size=(300, 200))   # a size in px wins
    assert 'width="50.8mm" height="33.867mm"' in _root(sized.to_svg().decode())


def test_page_errors_are_one_line(tmp_path):
    out = tmp_path / "x.svg"
    res = npr("render", SPOT, "-o", out, "--page", "b7")    # a usage error: click's message
    assert res.exit_code == 2 and "unknown paper 'b7' (known: a5, a4, a3, letter" in res.stderr
    assert_one_line_error(npr("render", SPOT, "-o", out, "--page", "a4", "--size", "10x10"), "--size")
    assert_one_line_error(npr("render", SPOT, "-o", out, "--page", "100x100mm", "--margin-mm", "60"), "60 mm")
    assert not out.exists()


# ---------------------------------------------------------------------------------- JSON

def validate(value, schema: dict, root: dict, where: str = "$") -> None:
    """A minimal JSON Schema check of the keywords npr's schemas use."""
    if "$ref" in schema:
        schema = root["$defs"][schema["$ref"].rsplit("/", 1)[1]]
    if "const" in schema:
        assert value == schema["const"], where
    if "enum" in schema:
        assert value in schema["enum"], (where, value)
    kinds = {"object": dict, "array": list, "string": str, "boolean": bool, "integer": int, "number": (int, float)}
    t = schema.get("type")
    if t is not None:
        assert isinstance(value, kinds[t]) and not (t in ("integer", "number") and isinstance(value, bool)), \
            (where, t, value)
    if "minimum" in schema:
        assert value >= schema["minimum"], where
    if "pattern" in schema:
        assert re.search(schema["pattern"], value), (where, value)
    if isinstance(value, dict):
        for key in schema.get("required", ()):
            assert key in value, (where, key)
        props = schema.get("properties", {})
        for key, v in value.items():
            if key in props:
                validate(v, props[key], root, f"{where}.{key}")
            else:
                assert schema.get("additionalProperties", True) is not False, (where, key)
    if isinstance(value, list):
        assert len(value) >= schema.get("minItems", 0) and len(value) <= schema.get("maxItems", len(value)), where
        prefix = schema.get("prefixItems", [])
        for i, v in enumerate(value):
            item = prefix[i] if i < len(prefix) else schema.get("items", {})
            assert item is not False, (where, i)
            validate(v, item, root, f"{where}[{i}]")


@pytest.mark.parametrize("style", bundled_names())
def test_json_of_every_bundled_style_matches_the_schema(style):
    doc = nprcli.render(spot(), style=style, size=(160, 160), full_qi=True).to_json()
    doc = json.loads(json.dumps(doc))     # as a reader sees it
    assert doc["version"] == JSON_VERSION == 1
    assert doc["meta"]["npr_version"] == nprcli.__version__
    assert doc["strokes"]
    schema = json_schema()
    validate(doc, schema, schema)
    try:
        import jsonschema
    except ImportError:
        return
    jsonschema.Draft202012Validator(schema).validate(doc)


def test_schema_validator_rejects_what_the_schema_forbids():
    schema = json_schema()
    doc = nprcli.render(spot(), size=(120, 120)).to_json()
    for broken in ({**doc, "version": 2}, {**doc, "extra": 1}, {k: v for k, v in doc.items() if k != "page"},
                   {**doc, "strokes": [{**doc["strokes"][0], "qi": -1}]}):
        with pytest.raises(AssertionError):
            validate(json.loads(json.dumps(broken)), schema, schema)


def test_npr_schema_json_prints_the_schema(tmp_path):
    res = npr("schema", "json", check=True)
    assert json.loads(res.stdout) == json.loads(json.dumps(json_schema()))
    res = npr("schema", "style", check=True)
    assert json.loads(res.stdout)["title"] == "npr style"
    out = tmp_path / "d.json"
    npr("render", SPOT, "-o", out, "--size", "100x100", check=True)
    d = json.loads(out.read_text())
    assert list(d)[:2] == ["version", "width"] and d["version"] == 1
