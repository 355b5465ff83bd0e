"""Multi-view sheets (nprcli/sheet, ``npr sheet``): layout by projection convention, one scale,
views aligned, each view a layer, lettering. Checked on an L-block whose views are known."""

from __future__ import annotations

import re

import numpy as np
import pytest

from nprcli.marks.lettering import text_marks, text_width
from nprcli.mesh.load import RawObject
from nprcli.mesh.mesh import Mesh
from nprcli.sheet import layout, make_sheet, parse_scale, scale_text, standard_scale
from nprcli.style.schema import load_style
from tests.support import MODELS, npr
from tests.test_sections import l_block

PX_MM = 96 / 25.4


@pytest.fixture(scope="module")
def block():
    v, f = l_block()                                  # the L in x, y; 1 deep in z; units: mm
    return Mesh.from_objects([RawObject("L", v * 20.0, f)])


def layer_marks(drawing, name):
    layer = next(layer for layer in drawing.layers if layer.name == name)
    return layer.marks


def extent(marks, visible_only=True):
    pts = np.concatenate([m.xy for m in marks if m.color == (0.0, 0.0, 0.0) or not visible_only])
    return pts.min(axis=0), pts.max(axis=0)


def test_layout_by_projection():
    first = layout(["front", "top", "right", "iso"], "first")
    third = layout(["front", "top", "right", "iso"], "third")
    assert first["top"][1] > first["front"][1] and third["top"][1] < third["front"][1]   # rows grow down
    assert first["right"][0] < first["front"][0] and third["right"][0] > third["front"][0]
    for cells in (first, third):
        assert len(set(cells.values())) == 4                    # the isometric view in a free cell
    with pytest.raises(Exception, match="unknown view"):
        layout(["front", "side"], "first")


def test_scales():
    assert standard_scale(0.37) == 0.2 and standard_scale(12.0) == 10.0 and standard_scale(1.0) == 1.0
    assert scale_text(0.2) == "1:5" and scale_text(20.0) == "20:1" and parse_scale("1:2") == 0.5


@pytest.mark.parametrize("projection", ["first", "third"])
def test_views_line_up_at_one_scale(block, projection):
    style = load_style("technical")
    d = make_sheet(block, style, ("front", "top", "right", "iso"), projection, "a4")
    assert [layer.name for layer in d.layers] == ["front", "top", "right", "iso", "lettering"]
    assert (d.width, d.height) == (round(297 * PX_MM), round(210 * PX_MM))
    scale = parse_scale(d.meta["scale"])
    unit = scale * PX_MM
    (f0, f1), (t0, t1), (r0, r1) = (extent(layer_marks(d, n)) for n in ("front", "top", "right"))
    # front: the L, 60 x 60; top: 60 wide (x) by 20 deep (z); right: 20 wide (z) by 60 high (y)
    assert np.allclose(f1 - f0, [60 * unit, 60 * unit], atol=0.05)
    assert np.allclose(t1 - t0, [60 * unit, 20 * unit], atol=0.05)
    assert np.allclose(r1 - r0, [20 * unit, 60 * unit], atol=0.05)
    assert np.allclose([t0[0], t1[0]], [f0[0], f1[0]], atol=0.05)        # the top view over the front's x
    assert np.allclose([r0[1], r1[1]], [f0[1], f1[1]], atol=0.05)        # the side view level with it
    if projection == "first":
        assert t0[1] > f1[1] and r1[0] < f0[0]
    else:
        assert t1[1] < f0[1] and r0[0] > f1[0]


def test_front_view_of_the_l_is_the_l_and_nothing_hidden(block):
    d = make_sheet(block, load_style("technical"), ("front", "top"), "first", "a4")
    marks = layer_marks(d, "front")
    assert all(m.color == (0.0, 0.0, 0.0) for m in marks)        # every back edge coincides: none dashed
    pts = np.concatenate([m.xy for m in marks])
    lo = pts.min(axis=0)
    unit = parse_scale(d.meta["scale"]) * PX_MM
    xy = (pts - lo) / (20 * unit)                                 # back to the L's units, y down
    corners = np.array([[0, 3], [3, 3], [3, 2], [1, 2], [1, 0], [0, 0]], float)   # the L, image y down
    dist = np.min(np.abs(xy[:, None, :] - corners[None]).max(axis=2), axis=0)
    assert dist.max() < 0.01                                       # every corner drawn
    on_edge = (np.isclose(xy[:, 0], 0) | np.isclose(xy[:, 0], 1) | np.isclose(xy[:, 0], 3)
               | np.isclose(xy[:, 1], 0) | np.isclose(xy[:, 1], 2) | np.isclose(xy[:, 1], 3))
    assert on_edge.all()


def test_section_on_a_sheet_is_hatched(block):
    from nprcli.cli.sheet import _uncut
    from nprcli.mesh.section import sectioned
    from nprcli.request import with_sections

    st = with_sections(load_style("technical"), [(30, 30, 10, 0, 0, 1)])
    d = make_sheet(sectioned(block, st.sections), _uncut(st), ("front", "top"), "first", "a4")
    kinds = {m.kind for m in layer_marks(d, "front")}
    assert "section-hatch" in kinds
    assert "section-hatch" not in {m.kind for m in layer_marks(d, "top")}    # the cut seen edge-on


def test_lettering():
    marks = text_marks("SCALE 1:2", 10, 50, 12, 1)
    pts = np.concatenate([m.xy for m in marks])
    assert np.isclose(pts[:, 1].min(), 38) and np.isclose(pts[:, 1].max(), 50)   # cap height, baseline
    assert np.isclose(pts[:, 0].max() - 10, text_width("SCALE 1:2", 12))
    assert text_marks("ab", 0, 0, 6, 1)[0].xy.tolist() == text_marks("AB", 0, 0, 6, 1)[0].xy.tolist()


def test_npr_sheet_on_fandisk(tmp_path):
    out = tmp_path / "sheet.svg"
    npr("sheet", MODELS / "fandisk.obj", "-o", out, "-o", tmp_path / "sheet.png", "--views", "front,top,right,iso",
        "--projection", "third", "--page", "a3", check=True)
    svg = out.read_text()
    size = re.search(r'width="([\d.]+)mm" height="([\d.]+)mm"', svg)
    assert np.allclose([float(size[1]), float(size[2])], [420, 297], atol=0.3)       # A3 landscape
    labels = re.findall(r'inkscape:label="\d+ ([^"]+)"', svg)
    assert labels == ["front", "top", "right", "iso", "lettering"]
    assert "scale=" in svg and "projection=third" in svg
    assert re.search(r'stroke="#8[0-9a-f]{5}"', svg)                 # hidden lines, dashed and grey
    assert (tmp_path / "sheet.png").stat().st_size > 10_000
    res = npr("sheet", MODELS / "fandisk.obj", "-o", out, "--views", "front,side")
    assert res.exit_code == 2 and "unknown view" in res.stderr
