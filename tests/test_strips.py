"""Stroke strips (geometry, texture coordinates), stroke textures, textured PNG/SVG output."""

import math

import numpy as np
import pytest
from PIL import Image

from nprcli.errors import NprError, StyleError
from nprcli.marks import textures as stx
from nprcli.marks.strips import build_strip, profiled_polyline, render_textured, texcoord_u
from nprcli.output.png import rasterize
from nprcli.output.svg import mark_element
from nprcli.style.schema import StrokeTexture, parse_style
from nprcli.style.shading import Layer, Mark
from tests.support import assert_one_line_error, npr, npr_process


def cross(a, b, c):
    return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])


def quads(mesh):
    return np.array([idx for kind, idx in mesh.groups if kind == "quad"])


def assert_no_foldover(mesh):
    q = quads(mesh)
    P = mesh.xy
    l0, l1, r1, r0 = (P[q[:, k]] for k in range(4))
    scale = max(1.0, float(np.abs(P).max()))
    # both triangles of every quad keep the orientation of a straight strip (cross >= 0, y down)
    assert (cross(l0, l1, r1) >= -1e-7 * scale ** 2).all()
    assert (cross(l0, r1, r0) >= -1e-7 * scale ** 2).all()
    # and the mesh triangles all share one orientation
    t = mesh.tris
    assert (cross(P[t[:, 0]], P[t[:, 1]], P[t[:, 2]]) >= -1e-7 * scale ** 2).all()


def polyline_turn(turn_deg, n=2, seg=40.0):
    """A polyline heading +x that turns by ``turn_deg`` (clockwise on screen) at its middle."""
    a = math.radians(turn_deg)
    pts = [(0.0, 0.0), (seg, 0.0), (seg + seg * math.cos(a), seg * math.sin(a))]
    return np.array(pts)


# ----------------------------------------------------------------- geometry ---

def test_widths_follow_the_modifiers():
    xy = np.column_stack([np.linspace(0, 100, 6), np.zeros(6)])
    w = np.array([2.0, 4.0, 6.0, 8.0, 6.0, 1.0])
    m = build_strip(xy, w, cap="butt")
    q = quads(m)
    assert len(q) == 5
    left = m.xy[np.r_[q[:, 0], q[-1, 1]]]
    right = m.xy[np.r_[q[:, 3], q[-1, 2]]]
    np.testing.assert_allclose(np.hypot(*(left - right).T), w, atol=1e-9)
    np.testing.assert_allclose(m.width[np.r_[q[:, 0], q[-1, 1]]], w)
    # v: 0 on the screen-left edge (y < 0 heading +x, y down), 1 on the right
    assert (left[:, 1] < 0).all() and (right[:, 1] > 0).all()
    assert (m.uv[q[:, 0], 1] == 0).all() and (m.uv[q[:, 3], 1] == 1).all()


@pytest.mark.parametrize("join", ["round", "miter", "bevel"])
@pytest.mark.parametrize("turn", [170.0, -170.0, 120.0, 59.0, -30.0])
def test_no_foldover_at_sharp_turns(turn, join):
    m = build_strip(polyline_turn(turn), np.full(3, 30.0), join=join)
    assert_no_foldover(m)
    assert np.isfinite(m.xy).all() and np.isfinite(m.uv).all()
    # every offset point stays within a mitre-limited distance of the centre line
    assert np.abs(m.xy).max() < 40.0 + 40.0 + 30.0 * 4
    if abs(turn) > 60 and join == "round":
        pies = [g for g in m.groups if g[0] == "tri"]
        assert pies, "a sharp corner gets a round join"
        pts = m.xy[np.concatenate([g[1] for g in pies])]
        np.testing.assert_allclose(np.hypot(*(pts - [40.0, 0.0]).T).max(), 15.0, atol=1e-6)


def test_no_foldover_thick_tight_curves():
    # radius of curvature 4 px, width 30 px, 3-degree steps: the inner offset must be clamped
    t = np.radians(np.arange(0, 400, 3.0))
    xy = np.column_stack([4 * np.cos(t), 4 * np.sin(t)]) + 50
    assert_no_foldover(build_strip(xy, np.full(len(t), 30.0)))
    # zigzag with segments shorter than the width
    zz = np.array([[i * 3.0, 5.0 * (i % 2)] for i in range(30)])
    assert_no_foldover(build_strip(zz, np.full(30, 12.0)))
    # random scribble, varying width
    rng = np.random.default_rng(5)
    xy = np.cumsum(rng.normal(0, 3, (200, 2)), axis=0)
    assert_no_foldover(build_strip(xy, rng.uniform(1, 25, 200)))


def test_texture_coordinates_monotone_along_the_stroke():
    t = np.linspace(0, 3 * np.pi, 120)
    xy = np.column_stack([40 * t, 60 * np.sin(t)])
    w = 4 + 3 * np.sin(t * 2) ** 2
    m = build_strip(xy, w, aspect=8.0)
    q = quads(m)
    u_left = m.uv[q[:, 0], 0]
    assert (np.diff(u_left) > 0).all()
    np.testing.assert_allclose(m.uv[q[:, 0], 0], m.uv[q[:, 3], 0])  # same u across a station
    assert ((m.uv[:, 1] >= -1e-9) & (m.uv[:, 1] <= 1 + 1e-9)).all()
    # aspect kept: one texture tile spans aspect x width along the stroke
    u = texcoord_u(np.array([[0.0, 0], [80.0, 0]]), np.array([5.0, 5.0]), aspect=8.0)
    np.testing.assert_allclose(u, [0.0, 2.0])
    u = texcoord_u(xy, w, aspect=8.0)
    assert (np.diff(u) > 0).all()


def test_caps_and_degenerate_input():
    xy = np.array([[0.0, 0.0], [50.0, 0.0]])
    for cap, extent in (("round", 55.0), ("square", 55.0), ("butt", 50.0)):
        m = build_strip(xy, [10.0, 10.0], cap=cap)
        tol = 0.3 if cap == "round" else 1e-6  # arcs: chords within the 0.25 px tolerance
        np.testing.assert_allclose(m.xy[:, 0].max(), extent, atol=tol)
        np.testing.assert_allclose(m.xy[:, 0].min(), 50.0 - extent, atol=tol)
    assert len(build_strip(np.array([[1.0, 1.0]]), [4.0]).tris) > 0   # a dot
    assert len(build_strip(xy, [0.0, 0.0]).tris) == 0
    assert len(build_strip(np.array([[1.0, 1.0], [1.0, 1.0]]), [3.0, 3.0]).tris) > 0


def test_closed_strip():
    t = np.linspace(0, 2 * np.pi, 41)
    xy = np.column_stack([30 * np.cos(t), 30 * np.sin(t)])
    xy[-1] = xy[0]
    m = build_strip(xy, np.full(41, 6.0), closed=True)
    assert_no_foldover(m)
    r = np.hypot(*m.xy.T)
    assert r.min() > 26.5 and r.max() < 33.5


# ----------------------------------------------------------------- textures ---

@pytest.mark.parametrize("kind", stx.PROCEDURAL)
def test_procedural_textures(kind):
    a = stx.procedural(kind, 3)
    assert a.shape == stx.SIZE and a.dtype == np.float32
    assert 0.0 <= a.min() and a.max() <= 1.0 and 0.2 < a.mean() < 0.95
    np.testing.assert_array_equal(a, stx.procedural(kind, 3))
    assert not np.array_equal(a, stx.procedural(kind, 4))
    tex = stx.make_texture(a)
    assert tex.aspect == 8.0 and tex.levels[-1].size >= 1 and tex.profile.max() == pytest.approx(1.0)


def test_bilinear_sampling():
    level = np.array([[0.0, 1.0], [1.0, 0.0]], np.float32)
    np.testing.assert_allclose(stx.sample(level, np.array([0.25, 0.5, 0.75, 1.25]), np.array([0.25] * 4)),
                               [0.0, 0.5, 1.0, 0.0], atol=1e-6)  # u wraps
    np.testing.assert_allclose(stx.sample(level, np.array([0.25]), np.array([-3.0])), [0.0])  # v clamps


def test_png_texture_file_and_relative_path(tmp_path):
    img = np.full((16, 64), 255, np.uint8)
    img[4:12] = 0  # a dark band across the middle
    (tmp_path / "tex").mkdir()
    Image.fromarray(img, "L").save(tmp_path / "tex" / "band.png")
    style = parse_style("line_sets:\n  - texture: {type: image, file: tex/band.png}\n", str(tmp_path / "s.yaml"))
    spec = style.line_sets[0].texture
    assert spec.path == tmp_path / "tex" / "band.png"
    t = stx.get_texture(spec)
    assert t.shape == (16, 64)
    assert t.levels[0][8].min() == 1.0 and t.levels[0][0].max() == 0.0


def test_missing_texture_file(tmp_path):
    with pytest.raises(StyleError) as info:
        parse_style("line_sets:\n  - texture:\n      type: image\n      file: nope.png\n", str(tmp_path / "s.yaml"))
    msg = str(info.value)
    assert "\n" not in msg and "nope.png" in msg and "s.yaml:4:" in msg
    spec = StrokeTexture(type="image", file=str(tmp_path / "gone.png"))  # built in code, not checked
    with pytest.raises(NprError, match="gone.png"):
        stx.get_texture(spec)
    bad = tmp_path / "bad.png"
    bad.write_text("not a png")
    with pytest.raises(NprError, match="bad.png"):
        stx.get_texture(StrokeTexture(type="image", file=str(bad)))


def test_missing_texture_file_cli(tmp_path, small_sphere_obj):
    style = tmp_path / "s.yaml"
    style.write_text("line_sets:\n  - texture: {type: image, file: missing-grain.png}\n")
    res = npr("render", small_sphere_obj, "-o", tmp_path / "o.png", "--style", style, "--size", "64x64")
    assert_one_line_error(res, "missing-grain.png")


# ------------------------------------------------------------------- output ---

def _marks(tex):
    t = np.linspace(0, 2 * np.pi, 60)
    xy = np.column_stack([60 + 40 * np.cos(t), 60 + 30 * np.sin(2 * t)])
    return [Mark(xy, np.full(60, 8.0), (0.0, 0.0, 0.0), 1.0, False, "round", "contour", 0, tex),
            Mark(np.array([[10.0, 110], [110, 112]]), np.array([6.0, 2.0]), (0.2, 0.0, 0.0), 0.8, False,
                 "round", "contour", 0, tex)]


def test_textured_png_has_grain_and_stays_inside_the_stroke():
    tex = StrokeTexture(type="charcoal", seed=1)
    img = np.asarray(rasterize([Layer(1, "t", _marks(tex))], 128, 128, "#ffffff"))
    plain = np.asarray(rasterize([Layer(1, "p", _marks(None))], 128, 128, "#ffffff"))
    ink_t = 255 - img[..., 0].astype(float)
    ink_p = 255 - plain[..., 0].astype(float)
    assert ink_t.sum() > 0.3 * ink_p.sum()
    assert ink_t.sum() < 0.95 * ink_p.sum()  # grain: less ink than solid strokes
    # textured ink only where the solid stroke (slightly dilated) is
    solid = ink_p > 0
    grown = solid.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            grown |= np.roll(np.roll(solid, dy, 0), dx, 1)
    assert ink_t[~grown].max() < 20
    np.testing.assert_array_equal(img, np.asarray(rasterize([Layer(1, "t", _marks(tex))], 128, 128, "#ffffff")))
    c, a = render_textured(_marks(tex), 128, 128, 4)
    assert a.max() <= 1.0 and c.shape == (128, 128, 3)


def test_textured_svg_width_follows_the_profile():
    tex = StrokeTexture(type="brush")
    m = _marks(tex)[0]
    xy, w = profiled_polyline(m, stx.get_texture(tex))
    assert len(xy) > len(m.xy) and w.max() <= 8.0 + 1e-9 and w.min() < 7.9
    el = mark_element(m, "x", None)
    assert el.startswith("<path") and 'fill="#000000"' in el
    flat = mark_element(_marks(StrokeTexture(type="brush", strength=0.0))[0], "x", None)
    assert flat.startswith("<polyline")  # no texture strength: a plain stroke
    assert mark_element(m, "x", 1.0).startswith("<polyline")  # plotter pens ignore textures


def test_same_seed_same_pixels_and_bytes(tmp_path, small_sphere_obj):
    style = tmp_path / "s.yaml"
    style.write_text("line_sets:\n  - thickness: 5\n    jitter: {amplitude: 1.0, thickness: 0.2}\n"
                     "    texture: {type: pencil}\n"
                     "    stroke_shape: {type: turning, angle: 40, randomness: 0.5}\n")
    outs = {}
    # "a" in a process of its own: the same seed gives the same bytes across processes
    for name, seed, run in (("a", 3, npr_process), ("b", 3, npr), ("c", 4, npr)):
        png, svg = tmp_path / f"{name}.png", tmp_path / f"{name}.svg"
        run("render", small_sphere_obj, "-o", png, "-o", svg, "--style", style, "--size", "160x160",
            "--seed", seed, check=True)
        outs[name] = (np.asarray(Image.open(png)), svg.read_bytes())
    np.testing.assert_array_equal(outs["a"][0], outs["b"][0])
    assert outs["a"][1] == outs["b"][1]
    assert outs["a"][1] != outs["c"][1]
    assert (outs["a"][0][..., 0] < 128).any()


@pytest.mark.parametrize("name", ["brush", "charcoal", "stylized"])
def test_bundled_stroke_styles(name, tmp_path, small_sphere_obj):
    from nprcli.style.schema import load_style
    s = load_style(name)
    assert any(ls.texture is not None for ls in s.line_sets)
    png = tmp_path / "o.png"
    npr("render", small_sphere_obj, "-o", png, "-o", tmp_path / "o.svg", "--style", name,
        "--size", "128x128", check=True)
    a = np.asarray(Image.open(png).convert("L"))
    assert (a < 100).sum() > 50
