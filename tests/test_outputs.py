"""SVG / PNG / JSON / --stats output: determinism, SVG conventions, PNG against cairosvg.

The CLI runs in process; where a test asks for the same bytes from two runs, the first run is a
process of its own (the installed script), so determinism holds across processes (another hash
seed, no state shared) and not only between calls in one."""

from __future__ import annotations

import io
import json
import re

import numpy as np
import pytest
from PIL import Image

from tests.support import npr, npr_process

SIZE = (320, 240)
SIZE_ARG = f"{SIZE[0]}x{SIZE[1]}"
VIEW = ("--view", "30,15")


def _render(model, out_dir, *args, name="out", run=npr):
    svg, png = out_dir / f"{name}.svg", out_dir / f"{name}.png"
    run("render", model, "-o", svg, "-o", png, "--size", SIZE_ARG, *VIEW, *args, check=True)
    return svg, png


def test_svg_byte_identical_across_runs(suzanne_obj, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    sa, pa = _render(suzanne_obj, a, "--style", "pencil", run=npr_process)
    sb, pb = _render(suzanne_obj, b, "--style", "pencil")
    assert sa.read_bytes() == sb.read_bytes()
    assert pa.read_bytes() == pb.read_bytes()


def test_json_byte_identical_across_runs(suzanne_obj, tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    for p, run in ((a, npr_process), (b, npr)):
        run("render", suzanne_obj, "-o", p, "--size", SIZE_ARG, *VIEW, check=True)
    assert a.read_bytes() == b.read_bytes()


NUMBER = r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"


@pytest.mark.parametrize("style", ["default", "pencil", "technical", "plotter"])
def test_svg_conventions(suzanne_obj, tmp_path, style):
    svg_path, _ = _render(suzanne_obj, tmp_path, "--style", style)
    svg = svg_path.read_text()
    root = re.search(r"<svg [^>]*>", svg).group(0)
    w = re.search(r'width="([\d.]+)mm"', root)
    h = re.search(r'height="([\d.]+)mm"', root)
    assert w and h, root
    dpi = 96.0
    assert float(w.group(1)) == pytest.approx(SIZE[0] * 25.4 / dpi, abs=1e-3)
    assert float(h.group(1)) == pytest.approx(SIZE[1] * 25.4 / dpi, abs=1e-3)
    assert f'viewBox="0 0 {SIZE[0]} {SIZE[1]}"' in root
    layers = re.findall(r'<g [^>]*inkscape:groupmode="layer"[^>]*>', svg)
    assert layers
    assert all("inkscape:label=" in g for g in layers)
    assert 'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"' in root
    # every drawing element has an id, and ids are unique
    elements = re.findall(r"<(g|polyline|polygon|path|rect|line|circle|ellipse)\b([^>]*)>", svg)
    assert len(elements) > len(layers)
    ids = []
    for tag, attrs in elements:
        m = re.search(r'\bid="([^"]+)"', attrs)
        assert m, f"<{tag}{attrs[:80]}> has no id"
        ids.append(m.group(1))
    assert len(ids) == len(set(ids))
    # numbers: no negative zero, no exponent notation
    body = svg.split("</metadata>", 1)[1]
    values = " ".join(re.findall(r'(?:points|d|stroke-width|x|y|width|height|opacity)="([^"]*)"', body))
    assert not re.search(r"(?<![\w.])-0(?:\.0+)?(?![\d.])", values), "negative zero in SVG numbers"
    assert not re.search(r"\d[eE][-+]?\d", values), "exponent notation in SVG numbers"
    assert not re.search(r"\d[eE][-+]?\d", root)
    assert "nan" not in values.lower() and "inf" not in values.lower()


def _grey(img: Image.Image) -> np.ndarray:
    """Flatten onto white and convert to grey levels 0..255 (float)."""
    rgba = np.asarray(img.convert("RGBA"), np.float64)
    a = rgba[..., 3:4] / 255.0
    rgb = rgba[..., :3] * a + 255.0 * (1 - a)
    return rgb @ np.array([0.299, 0.587, 0.114])


@pytest.mark.parametrize("style", ["default", "pencil", "ink", "technical"])
def test_png_matches_cairosvg(suzanne_obj, tmp_path, style):
    import cairosvg  # a test dependency (pyproject [test] extra)
    svg, png = _render(suzanne_obj, tmp_path, "--style", style)
    ours = Image.open(png)
    ours.load()
    assert ours.size == SIZE
    ref = Image.open(io.BytesIO(cairosvg.svg2png(bytestring=svg.read_bytes(), output_width=SIZE[0],
                                                 output_height=SIZE[1])))
    assert ref.size == SIZE
    g_ours, g_ref = _grey(ours), _grey(ref)
    ink_ours, ink_ref = int((g_ours < 128).sum()), int((g_ref < 128).sum())
    assert ink_ours > 200, "the PNG has (almost) no ink"
    diff = float(np.abs(g_ours - g_ref).mean())
    assert diff < 3.0, (style, diff)
    assert abs(ink_ours - ink_ref) <= 0.10 * ink_ref, (style, ink_ours, ink_ref)


def test_png_decodes_with_ink_and_size(small_sphere_obj, tmp_path):
    png = tmp_path / "s.png"
    npr("render", small_sphere_obj, "-o", png, "--size", "200x150", check=True)
    img = Image.open(png)
    img.load()
    assert img.format == "PNG" and img.size == (200, 150)
    g = _grey(img)
    assert (g < 128).sum() > 100
    assert (g > 250).mean() > 0.5  # mostly background
    # the drawing is inside the image, away from the edges (5% margin by default)
    ys, xs = np.nonzero(g < 128)
    assert xs.min() > 2 and ys.min() > 2 and xs.max() < 197 and ys.max() < 147


def test_seed_sketchy(suzanne_obj, tmp_path):
    outs = {}
    for tag, seed, run in (("a", 7, npr_process), ("b", 7, npr), ("c", 8, npr)):
        p = tmp_path / f"{tag}.svg"
        run("render", suzanne_obj, "-o", p, "--size", SIZE_ARG, *VIEW, "--style", "sketchy",
            "--seed", seed, check=True)
        outs[tag] = p.read_bytes()
    assert outs["a"] == outs["b"]
    assert outs["a"] != outs["c"]
    # the geometry differs, not just the metadata
    strip = lambda b: b.split(b"</metadata>", 1)[1]
    assert strip(outs["a"]) != strip(outs["c"])


def test_seed_without_jitter_is_irrelevant_to_geometry(suzanne_obj, tmp_path):
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    npr("render", suzanne_obj, "-o", a, "--size", SIZE_ARG, *VIEW, "--seed", "1", check=True)
    npr("render", suzanne_obj, "-o", b, "--size", SIZE_ARG, *VIEW, "--seed", "2", check=True)
    strip = lambda p: p.read_bytes().split(b"</metadata>", 1)[1]
    assert strip(a) == strip(b)


REQUIRED_COUNTS = ("faces", "contour_segments", "intersections", "elementary_segments", "rays")


def test_stats_stdout(suzanne_obj, tmp_path):
    out = tmp_path / "s.svg"
    res = npr("render", suzanne_obj, "-o", out, "--size", SIZE_ARG, "--stats", "-", check=True)
    stats = json.loads(res.stdout)
    assert set(stats) >= {"stages", "counts"}
    for k in REQUIRED_COUNTS:
        assert k in stats["counts"], k
        assert isinstance(stats["counts"][k], int) and stats["counts"][k] >= 0
    assert stats["counts"]["faces"] > 900
    assert stats["counts"]["rays"] >= stats["counts"]["elementary_segments"] > 0
    assert all(isinstance(v, (int, float)) and v >= 0 for v in stats["stages"].values())
    assert "visibility" in stats["stages"] and "write_svg" in stats["stages"]
    assert out.exists()


def test_stats_file(suzanne_obj, tmp_path):
    out, st = tmp_path / "s.json", tmp_path / "stats.json"
    res = npr("render", suzanne_obj, "-o", out, "--size", SIZE_ARG, "--stats", st, check=True)
    assert res.stdout == ""
    stats = json.loads(st.read_text())
    for k in REQUIRED_COUNTS:
        assert k in stats["counts"]
    doc = json.loads(out.read_text())
    assert stats["counts"]["strokes"] == len(doc["strokes"])


@pytest.mark.parametrize("width", [1.0, 1.5, 2.0, 4.0])
def test_png_stroke_coverage_exact(width):
    """A circular mark of width w and radius R covers 2*pi*R*w pixels of ink, centred on its
    geometry (pixel i spans [i, i+1]): the PNG must not fatten, thin or shift lines. (A circle,
    not an axis-aligned line: Pillow's fill rule is exact in the mean, not on pixel edges.)"""
    from nprcli.output.png import rasterize
    from nprcli.style.shading import Layer, Mark

    cx0, cy0, r = 50.3, 49.8, 30.0
    t = np.linspace(0, 2 * np.pi, 721)
    xy = np.stack([cx0 + r * np.cos(t), cy0 + r * np.sin(t)], 1)
    mark = Mark(xy, np.full(len(xy), width), (0.0, 0.0, 0.0), 1.0, True, "round", "contour", 0)
    img = rasterize([Layer(1, "test", [mark])], 100, 100, "#ffffff")
    dark = (255.0 - np.asarray(img.convert("L"), np.float64)) / 255.0
    centres = np.arange(100) + 0.5
    mass = dark.sum()
    cy = (dark.sum(axis=1) * centres).sum() / mass
    cx = (dark.sum(axis=0) * centres).sum() / mass
    # within 0.07 px of the exact width (png_out thins Pillow's fill to match SVG viewers)
    assert abs(mass / (2 * np.pi * r) - width) < 0.07, (mass, 2 * np.pi * r * width)
    assert cy == pytest.approx(cy0, abs=0.06)  # Pillow truncates sample coordinates
    assert cx == pytest.approx(cx0, abs=0.06)


@pytest.mark.parametrize("length, width", [(0.0, 2.0), (0.0, 4.0), (10.0, 2.0), (25.0, 3.0)])
def test_png_two_point_marks_are_capsules(length, width):
    """Two-point round-capped marks (stipple dots, hatch ticks) take a fast path: their ink is
    the capsule's area L*w + pi*(w/2)^2 (within 0.07 px of width, as for every outline)."""
    from nprcli.output.png import rasterize
    from nprcli.style.shading import Layer, Mark

    xy = np.array([[40.3, 50.2], [40.3 + length * 0.8, 50.2 + length * 0.6]])
    mark = Mark(xy, np.full(2, width), (0.0, 0.0, 0.0), 1.0, False, "round", "contour", 0)
    img = rasterize([Layer(1, "t", [mark])], 100, 100, "#ffffff")
    mass = ((255.0 - np.asarray(img.convert("L"), np.float64)) / 255.0).sum()
    lo = length * (width - 0.07) + np.pi * ((width - 0.07) / 2) ** 2
    hi = length * (width + 0.07) + np.pi * ((width + 0.07) / 2) ** 2
    assert lo <= mass <= hi, (mass, lo, hi)
