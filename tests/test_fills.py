"""Surface fills: toon, stipple, particle hatching, engraving, pencil sketch."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest
from PIL import Image

from nprcli.camera import Camera
from nprcli.fills import run_fills
from nprcli.mesh.shapes import as_mesh, icosphere
from nprcli.pipeline import Pipeline
from nprcli.style.schema import Fill, load_style, parse_style
from tests.support import MODELS, npr, npr_process, write_obj

FILL_STYLES = ["toon", "toon-highlight", "comic", "sketch", "stipple", "hatch", "engrave"]
SIZE = 384
CENTRE = SIZE / 2


def head_on_pipe(subdiv=5, size=SIZE):
    mesh = as_mesh(icosphere(subdiv))
    cam = Camera(np.array([0.0, 0.0, 5.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]), size, size,
                 ortho=True, ortho_height=2.4)
    return Pipeline(mesh, cam)


def fills_of(style, seed=0, pipe=None):
    pipe = pipe or head_on_pipe()
    return run_fills(style, pipe, seed, False), pipe


def with_fill(name, **changes):
    st = load_style(name)
    return dataclasses.replace(st, fills=[dataclasses.replace(st.fills[0], **changes)])


def radial(shape):
    y, x = np.mgrid[0:shape[0], 0:shape[1]] + 0.5
    return np.hypot(x - CENTRE, y - CENTRE)


def test_toon_shadow_boundary_at_half_ndotl():
    out, pipe = fills_of(load_style("toon"))
    cov = out.raster[..., 3]
    r_sil = float(np.sqrt(cov.sum() / np.pi))           # silhouette radius from the covered area
    lit_colour = out.raster[int(CENTRE), int(CENTRE), :3]
    lit = (np.abs(out.raster[..., :3] - lit_colour).sum(-1) < 1e-3) & (cov > 0.5)
    r_lit = float(np.sqrt(lit.sum() / np.pi))
    assert abs(r_lit / r_sil - np.sqrt(3) / 2) < 0.01 * np.sqrt(3) / 2, (r_lit, r_sil)
    # the traced lit region (the SVG's flat band) has the same radius
    nums = np.concatenate(out.underlay[1].polygons)
    rr = np.hypot(nums[:, 0] - CENTRE, nums[:, 1] - CENTRE)
    assert abs(rr.mean() / r_sil - np.sqrt(3) / 2) < 0.01, rr.mean() / r_sil


def test_toon_presets_textures():
    from nprcli.fills.toon import bands
    thr, cols = bands(load_style("toon-highlight").fills[0])
    assert np.allclose(thr, [0.5, 14 / 16]) and len(cols) == 3
    thr, cols = bands(load_style("comic").fills[0])
    assert np.allclose(thr, [7 / 8]) and np.allclose(cols, [[0, 0, 0], [1, 1, 1]])


def ring_density(points, r_sil, bins):
    r = np.hypot(points[:, 0] - CENTRE, points[:, 1] - CENTRE) / r_sil
    counts = np.histogram(r, bins)[0]
    area = np.pi * (np.asarray(bins[1:]) ** 2 - np.asarray(bins[:-1]) ** 2) * r_sil ** 2
    return counts / area


def test_stipple_denser_where_darker():
    out, pipe = fills_of(load_style("stipple"))   # light from the upper left
    pts = np.array([m.xy.mean(0) for m in out.layers[0].marks])
    gb = pipe.gbuffer
    from nprcli.fills import darkness
    d = darkness(load_style("stipple").fills[0], gb, pipe.camera)
    ix, iy = pts[:, 0].astype(int), pts[:, 1].astype(int)
    at = d[iy, ix]
    mask = gb.mask
    lo, hi = (d < 0.2) & mask, (d > 0.6) & mask
    dens_lo = (at < 0.2).sum() / lo.sum()
    dens_hi = (at > 0.6).sum() / hi.sum()
    assert dens_hi > 3 * dens_lo, (dens_lo, dens_hi)
    # headlight: the rim is darker than the middle
    out2, _ = fills_of(with_fill("stipple", light=None))
    pts2 = np.array([m.xy.mean(0) for m in out2.layers[0].marks])
    r_sil = 1.0 / 2.4 * SIZE
    dens = ring_density(pts2, r_sil, [0.0, 0.4, 0.8, 0.98])
    assert dens[0] < dens[1] < dens[2], dens


def test_hatch_tangential_and_denser_where_darker():
    out, pipe = fills_of(load_style("hatch"), pipe=head_on_pipe(4))
    marks = out.layers[0].marks
    assert len(marks) > 100
    cos = []
    for m in marks:
        d = m.xy[-1] - m.xy[0]
        mid = m.xy.mean(0) - CENTRE
        if np.linalg.norm(mid) > 10:
            cos.append(abs(d @ mid) / np.linalg.norm(d) / np.linalg.norm(mid))
    assert np.mean(cos) < 0.05 and np.percentile(cos, 95) < 0.15, (np.mean(cos), np.max(cos))
    r_sil = 1.0 / 2.4 * SIZE
    mids = np.array([m.xy.mean(0) for m in marks])
    dens = ring_density(mids, r_sil, [0.0, 0.5, 0.75, 0.95])
    assert dens[0] < dens[1] < dens[2], dens
    assert pipe.stats.counts["rays_fill_hatch"] > 0
    # polylines: hatches longer than max_piece on screen have several pieces
    assert max(len(m.xy) for m in marks) > 3


def test_engrave_bands_fewer_in_lit_areas():
    st = load_style("engrave")
    out, pipe = fills_of(st)
    ink = out.raster[..., 3]
    from nprcli.fills import brightness
    b = brightness(st.fills[0], pipe.gbuffer, pipe.camera)
    mask = pipe.gbuffer.mask
    lit, dark = mask & (b > 0.9), mask & (b < 0.4) & (b > 0.05)
    assert lit.sum() > 500 and dark.sum() > 500
    assert ink[dark].mean() > 0.15
    assert ink[lit].mean() < 0.5 * ink[dark].mean(), (ink[lit].mean(), ink[dark].mean())
    # bands: along a row through the dark side, ink switches on and off many times
    row = ink[int(CENTRE) + 60, :] > 0.5
    assert np.count_nonzero(np.diff(row.astype(int)) == 1) >= 5
    from nprcli.fills.geometry import UnderlayMark
    assert out.underlay and all(isinstance(u, UnderlayMark) and len(u.mark.xy) >= 2 for u in out.underlay)


def test_leister_b_formula():
    from nprcli.fills.engrave import leister_b
    f = np.array([0.25, 1.25, -0.25, -1.75])
    assert np.allclose(leister_b(f, 1.0), [0.25, 0.25, 0.75, 0.25])


def test_sketch_denser_texture_where_darker():
    from nprcli.fills import FillContext
    from nprcli.fills.sketch import level_map, texture_table
    st = load_style("sketch")
    fill = st.fills[0]
    pipe = head_on_pipe(4)
    ctx = FillContext(pipe, 0, 0, False)
    table = texture_table(fill, ctx.rng(fill))
    means = table.mean(axis=(1, 2))
    assert np.all(np.diff(means) > 0), means          # increasing density
    from nprcli.fills import darkness
    q = level_map(fill, ctx)
    d = darkness(fill, pipe.gbuffer, pipe.camera)
    mask = pipe.gbuffer.mask
    assert q[mask & (d > 0.6)].mean() > q[mask & (d < 0.2)].mean() + 2
    out, _ = fills_of(st, pipe=pipe)
    grey = out.raster[..., :3].mean(-1)
    assert grey[mask & (d > 0.6)].mean() < grey[mask & (d < 0.2)].mean() - 0.2
    assert not out.underlay and not out.layers


def test_objects_restriction():
    m1, m2 = icosphere(3, 0.5, (-0.6, 0, 0)), icosphere(3, 0.5, (0.6, 0, 0))
    mesh = as_mesh(m1, m2, names=["left", "right"])
    cam = Camera(np.array([0.0, 0.0, 5.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]), 256, 256,
                 ortho=True, ortho_height=2.0)
    st = with_fill("toon", objects=["right"])
    out = run_fills(st, Pipeline(mesh, cam), 0, False)
    a = out.raster[..., 3]
    assert a[:, :128].sum() == 0 and a[:, 128:].sum() > 1000
    st = with_fill("stipple", objects=["0"])
    out = run_fills(st, Pipeline(mesh, cam), 0, False)
    xs = np.array([m.xy[0, 0] for m in out.layers[0].marks])
    assert len(xs) and xs.max() < 128


def test_fill_schema():
    st = parse_style("fills:\n  - type: toon\n    gradient: [[0, '#000'], [1, white]]\n    lookup: linear\n", "x.yaml")
    assert st.fills[0].gradient[1] == (1.0, "#ffffff")
    from nprcli.errors import StyleError
    with pytest.raises(StyleError, match="sorted"):
        parse_style("fills:\n  - type: toon\n    gradient: [[1, '#000'], [0, white]]\n", "x.yaml")
    assert Fill().type == "toon"


@pytest.fixture(scope="module")
def sphere_file(tmp_path_factory):
    v, f = icosphere(3)
    return write_obj(tmp_path_factory.mktemp("m") / "s.obj", [("sphere", v, f)])


@pytest.mark.parametrize("name", FILL_STYLES)
def test_bundled_fill_style_renders(name, tmp_path, sphere_file):
    svg, png, stats = tmp_path / "o.svg", tmp_path / "o.png", tmp_path / "s.json"
    npr("render", sphere_file, "-o", svg, "-o", png, "--style", name, "--size", "200x200",
        "--stats", stats, check=True)
    text = svg.read_text()
    assert text.rstrip().endswith("</svg>")
    ftype = load_style(name).fills[0].type
    if ftype != "sketch":
        assert 'inkscape:label="0 fills"' in text or re.search(r'inkscape:label="\d+ fill', text)
    img = np.asarray(Image.open(png).convert("RGB"), np.float64)
    assert img.std() > 10
    st = json.loads(stats.read_text())
    assert f"fill_{ftype}" in st["stages"] and f"rays_fill_{ftype}" in st["counts"]


def test_plain_style_runs_no_fill(tmp_path, sphere_file):
    stats = tmp_path / "s.json"
    npr("render", sphere_file, "-o", tmp_path / "o.svg", "--size", "200x200", "--stats", stats, check=True)
    st = json.loads(stats.read_text())
    assert not any(k.startswith("fill_") for k in st["stages"])
    assert "gbuffer" not in st["stages"]


@pytest.mark.parametrize("name", ["stipple", "hatch", "sketch", "toon", "engrave"])
def test_deterministic_with_seed(name, tmp_path, sphere_file):
    def go(tag, seed, run=npr):
        svg, png = tmp_path / f"{tag}.svg", tmp_path / f"{tag}.png"
        run("render", sphere_file, "-o", svg, "-o", png, "--style", name, "--size", "160x160",
            "--seed", seed, check=True)
        return svg.read_bytes(), np.asarray(Image.open(png))
    s1, p1 = go("a", 3, npr_process)  # a process of its own: the same bytes across processes
    s2, p2 = go("b", 3)
    assert s1 == s2 and np.array_equal(p1, p2)
    if name == "stipple":
        s3, p3 = go("c", 4)
        assert s3 != s1 and not np.array_equal(p3, p1)


def test_fill_on_a_real_model(tmp_path):
    png = tmp_path / "o.png"
    npr("render", MODELS / "spot.obj", "-o", png, "--style", "hatch", "--size", "256x256", check=True)
    assert np.asarray(Image.open(png).convert("L")).std() > 20
