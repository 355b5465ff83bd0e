"""Section planes (mesh/section, mesh/triangulate) and section hatching (fills/section_hatch),
checked against references computed here without the pipeline's code: hand-made solids,
projections written out from the camera's definition, cross-section areas by Green's theorem
over the triangles the plane crosses."""

from __future__ import annotations

import json

import numpy as np
import pytest

import nprcli
from nprcli.camera import Camera
from nprcli.errors import NprError
from nprcli.mesh.load import RawObject, load_objects
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.section import cut_mesh, parse_planes, section_edges
from nprcli.mesh.triangulate import triangulate
from tests.support import MODELS, assert_one_line_error, npr

ALL_TYPES = ["contour", "crease", "boundary", "silhouette", "section"]
STYLE_ALL = {"line_sets": [{"select": {"types": ALL_TYPES, "visibility": "all"}}]}


# ----------------------------------------------------------------------- reference solids

def cube(half=1.0):
    """The cube [-half, half]^3 as 12 outward triangles, written out by hand."""
    v = half * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    return v, np.array(f, np.int64)


def l_block():
    """An L-shaped prism: the L (0,0)-(3,0)-(3,1)-(1,1)-(1,3)-(0,3) in x, y, extruded z in [0, 1]."""
    ring = np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 3], [0, 3]], float)
    n = len(ring)
    v = np.vstack([np.c_[ring, np.zeros(n)], np.c_[ring, np.ones(n)]])
    side = [t for i in range(n) for t in ((i, (i + 1) % n, (i + 1) % n + n), (i, (i + 1) % n + n, i + n))]
    # the two L faces as fans from corner 3 (the reflex one sees every other corner)
    bottom = [(3, (3 + k + 1) % n, (3 + k) % n) for k in range(1, n - 1)]
    top = [(3 + n, (3 + k) % n + n, (3 + k + 1) % n + n) for k in range(1, n - 1)]
    return v, np.array(side + bottom + top, np.int64)


def mesh_of(v, f, name="solid"):
    return Mesh.from_objects([RawObject(name, np.asarray(v, float), np.asarray(f, np.int64))])


def project(eye, target, up, fov_deg, width, height, p):
    """Pinhole projection written out from its definition: image x right, y down, pixels."""
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    q = np.atleast_2d(p) - eye
    depth = q @ f
    focal = 0.5 * height / np.tan(np.radians(fov_deg) / 2)
    return np.stack([0.5 * width + focal * (q @ r) / depth, 0.5 * height - focal * (q @ u) / depth], axis=1)


def distance_to_ring(pts, ring):
    """(N,) distance of points to the closed polygon ring (K, 2) (a repeated point allowed)."""
    a, b = ring, np.roll(ring, -1, axis=0)
    a, b = a[np.any(a != b, axis=1)], b[np.any(a != b, axis=1)]
    ab = b - a
    t = np.clip(np.einsum("nkj,kj->nk", pts[:, None] - a, ab) / np.einsum("kj,kj->k", ab, ab), 0, 1)
    near = a + t[..., None] * ab
    return np.linalg.norm(pts[:, None] - near, axis=2).min(axis=1)


def inside_ring(pts, ring):
    a, b = ring, np.roll(ring, -1, axis=0)
    py = pts[:, None, 1]
    straddle = (a[:, 1] > py) != (b[:, 1] > py)
    x = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / np.where(straddle, b[:, 1] - a[:, 1], 1)
    return (np.count_nonzero(straddle & (x > pts[:, None, 0]), axis=1) % 2) == 1


def signed_volume(mesh):
    t = mesh.vertices[mesh.faces]
    return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6)


def cross_section_area(v, f, point, normal):
    """Area of the solid's cross-section by Green's theorem over the segments the plane cuts
    from the (outward) triangles, each run along normal x face normal: no loops, no caps."""
    d = (v - point) @ normal
    total = 0.0
    for tri in f:
        dd, p = d[tri], v[tri]
        pts = [p[i] + dd[i] / (dd[i] - dd[(i + 1) % 3]) * (p[(i + 1) % 3] - p[i])
               for i in range(3) if dd[i] * dd[(i + 1) % 3] < 0]
        if len(pts) != 2:
            continue
        m = np.cross(p[1] - p[0], p[2] - p[0])
        a, b = pts
        if np.dot(np.cross(normal, m), b - a) < 0:
            a, b = b, a
        total += 0.5 * np.dot(np.cross(a - point, b - point), normal)
    return total


def cap_area(mesh):
    caps = mesh.section.face_cap >= 0
    t = mesh.vertices[mesh.faces[caps]]
    return 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum()


def closed_two_manifold(mesh):
    return bool((mesh.edge_face_count == 2).all())


# ---------------------------------------------------------------- the cube, seen head-on

@pytest.mark.parametrize("normal", [(1.0, 0.0, 0.0), (1.0, 1.0, 1.0), (1.0, 0.3, -0.2)])
def test_cube_cut_through_its_centre_seen_along_the_normal(normal):
    n = np.array(normal) / np.linalg.norm(normal)
    v, f = cube()
    eye, target = 7.0 * n, np.zeros(3)
    up = np.array([0.0, 1.0, 0.0]) if abs(n[1]) < 0.9 else np.array([0.0, 0.0, 1.0])
    cam = Camera(eye, target, up, 800, 800, 30.0)
    d = nprcli.render(mesh_of(v, f), STYLE_ALL, cam, full_qi=True, sections=[(0, 0, 0, *n)])
    # the cross-section, from the cube's 12 edges crossing the plane, in angular order
    edges = [(i, j) for i in range(8) for j in range(i + 1, 8) if np.count_nonzero(v[i] != v[j]) == 1]
    dist = v @ n
    hits = np.array([v[i] + dist[i] / (dist[i] - dist[j]) * (v[j] - v[i]) for i, j in edges
                     if dist[i] * dist[j] < 0])
    ring = project(eye, target, cam.true_up, 30.0, 800, 800, hits)
    c = ring.mean(axis=0)
    ring = ring[np.argsort(np.arctan2(*(ring - c).T[::-1]))]
    sections = [s for s in d.strokes if s.kind == "section"]
    assert len(sections) == 1 and sections[0].closed and sections[0].qi == 0
    loop = sections[0].xy
    assert distance_to_ring(loop, ring).max() < 0.1                      # on the cross-section
    assert distance_to_ring(ring, loop).max() < 0.1                      # and all of it: every corner
    # lines behind the cut face are hidden: every point of another line inside the cap's image
    for s in d.strokes:
        if s.kind == "section" or len(s.xy) < 2:
            continue
        mid = 0.5 * (s.xy[1:] + s.xy[:-1])
        behind = inside_ring(mid, ring) & (distance_to_ring(mid, ring) > 0.5)
        if behind.any():
            assert s.qi > 0, (s.kind, s.xy)


def test_cube_cut_is_a_closed_solid_of_half_the_volume():
    v, f = cube()
    for normal in ((1, 0, 0), (1, 1, 1), (0.2, -1, 0.4)):
        n = np.array(normal, float) / np.linalg.norm(normal)
        m = cut_mesh(mesh_of(v, f), [[np.zeros(3), n]])
        assert closed_two_manifold(m)
        assert abs(signed_volume(m) - 4.0) < 1e-9
        assert abs(cap_area(m) - cross_section_area(v, f, np.zeros(3), n)) < 1e-9
        assert m.section.loops_closed == 1 and m.section.loops_open == 0


def test_two_planes_keep_the_quarter_and_outline_the_corner():
    v, f = cube()
    m = cut_mesh(mesh_of(v, f), parse_planes([(0, 0, 0, 1, 0, 0), (0, 0, 0, 0, 1, 0)]))
    assert closed_two_manifold(m) and abs(signed_volume(m) - 2.0) < 1e-9
    ids = section_edges(m)
    e = m.vertices[m.edges[ids]]
    on_x = np.all(np.abs(e[..., 0]) < 1e-12, axis=1)
    on_y = np.all(np.abs(e[..., 1]) < 1e-12, axis=1)
    assert (on_x | on_y).all()
    corner = on_x & on_y                                   # the edge where the two caps meet
    assert np.isclose(np.linalg.norm(e[corner, 1] - e[corner, 0], axis=1).sum(), 2.0)


def test_cut_at_a_face_plane_replaces_that_face_and_keeps_the_solid():
    v, f = cube()
    m = cut_mesh(mesh_of(v, f), parse_planes([(1, 0, 0, 1, 0, 0)]))
    assert closed_two_manifold(m) and abs(signed_volume(m) - 8.0) < 1e-9
    with pytest.raises(NprError, match="whole model"):
        from nprcli.mesh.section import sectioned
        sectioned(mesh_of(v, f), [(1, 0, 0, -1, 0, 0)])


def test_l_block_cut_through_its_middle_has_the_l_as_section():
    v, f = l_block()
    n = np.array([0.0, 0.0, 1.0])
    m = cut_mesh(mesh_of(v, f), [[np.array([0, 0, 0.5]), n]])
    assert closed_two_manifold(m) and abs(signed_volume(m) - 2.5) < 1e-9
    assert abs(cap_area(m) - 5.0) < 1e-9
    eye, target = np.array([1.5, 1.5, 9.0]), np.array([1.5, 1.5, 0.0])
    cam = Camera(eye, target, np.array([0.0, 1.0, 0.0]), 600, 600, 30.0)
    d = nprcli.render(m, STYLE_ALL, cam, full_qi=True)
    ring = project(eye, target, cam.true_up, 30.0, 600, 600,
                   np.array([[0, 0, .5], [3, 0, .5], [3, 1, .5], [1, 1, .5], [1, 3, .5], [0, 3, .5]]))
    loop = [s for s in d.strokes if s.kind == "section"]
    assert len(loop) == 1 and loop[0].closed and loop[0].qi == 0
    assert distance_to_ring(loop[0].xy, ring).max() < 0.1 and distance_to_ring(ring, loop[0].xy).max() < 0.1


# ------------------------------------------------------------ a real model with holes

@pytest.fixture(scope="module")
def fertility():
    return Mesh.from_objects(load_objects(MODELS / "fertility.obj"))


@pytest.mark.parametrize("normal", [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 2, 3)])
def test_fertility_cut_closes_every_loop(fertility, normal):
    n = np.array(normal, float) / np.linalg.norm(normal)
    c = fertility.bounds.mean(axis=0)
    m = cut_mesh(fertility, [[c, n]])
    assert m.section.loops_open == 0 and m.section.loops_closed >= 2 and m.section.caps_forced == 0
    assert closed_two_manifold(m)
    assert signed_volume(m) > 0
    expected = cross_section_area(fertility.vertices, fertility.faces, c, n)
    assert abs(cap_area(m) - expected) < 1e-9 * expected
    # the outline: every vertex on it meets exactly two outline edges (closed loops)
    deg = np.bincount(m.edges[section_edges(m)].reshape(-1), minlength=len(m.vertices))
    assert set(np.unique(deg)) <= {0, 2}


def test_fertility_section_is_hatched_inside_its_closed_loops(fertility, tmp_path):
    c = fertility.bounds.mean(axis=0)
    n = np.array([0.0, 0.0, 1.0])
    cam = Camera(c + 400 * n, c, np.array([0.0, 1.0, 0.0]), 700, 600, 30.0)
    style = {"line_sets": [{"select": {"types": ["section"]}}],
             "fills": [{"type": "section-hatch", "spacing_mm": 1.0}]}
    d = nprcli.render(fertility, style, cam, sections=[(*c, *n)])
    loops = [s for s in d.strokes if s.kind == "section"]
    assert len(loops) >= 3 and all(s.closed and s.qi == 0 for s in loops)     # an outline and holes
    hatch = [m for layer in d.layers for m in layer.marks if m.kind == "section-hatch"]
    assert len(hatch) > 50
    # every hatch line lies inside the outline and outside the holes (even-odd over the loops)
    mids = np.array([0.5 * (m.xy[0] + m.xy[-1]) for m in hatch])
    inside = np.zeros(len(mids), int)
    for s in loops:
        inside += inside_ring(mids, s.xy[:-1])
    assert (inside % 2 == 1).all()
    # ... at 45 degrees on the page (y down), 1 mm apart at 96 dpi
    dxy = np.array([m.xy[-1] - m.xy[0] for m in hatch])
    assert np.allclose(np.abs(np.degrees(np.arctan2(-dxy[:, 1], dxy[:, 0]))), 45.0, atol=1e-6)
    svg = d.to_svg().decode()
    assert "section-hatch" in svg


def test_hatch_only_where_the_cut_face_is_seen():
    """Nothing kept can stand in front of a cap (it would lie on the removed side), so a cap is
    seen whole from the removed side and not at all from the other: the hatching follows."""
    v, f = cube()
    m = mesh_of(v, f)
    style = {"line_sets": [{"select": {"types": ["section", "crease"]}}],
             "fills": [{"type": "section-hatch", "spacing_mm": 0.8}]}
    for eye, seen in (((6.0, 1.5, 1.0), True), ((-6.0, 1.5, 1.0), False)):
        cam = Camera(np.array(eye), np.zeros(3), np.array([0.0, 1.0, 0.0]), 500, 500, 30.0)
        d = nprcli.render(m, style, cam, sections=[(0, 0, 0, 1, 0, 0)])
        hatch = [mk for layer in d.layers for mk in layer.marks if mk.kind == "section-hatch"]
        if not seen:
            assert hatch == []
            continue
        ring = project(np.array(eye), np.zeros(3), cam.true_up, 30.0, 500, 500,
                       np.array([[0, -1, -1], [0, 1, -1], [0, 1, 1], [0, -1, 1]], float))
        ends = np.concatenate([mk.xy[[0, -1]] for mk in hatch])
        assert distance_to_ring(ends, ring).max() < 0.05          # clipped exactly to the cap
        assert len(hatch) > 20


# ----------------------------------------------------------------------- open meshes

@pytest.fixture(scope="module")
def bunny():
    return Mesh.from_objects(load_objects(MODELS / "stanford-bunny.obj"))


def test_open_mesh_cut_through_its_holes_stays_open(bunny):
    c = bunny.bounds.mean(axis=0)
    m = cut_mesh(bunny, [[c, np.array([0.0, 0.0, 1.0])]])     # through the holes in the bottom
    assert m.section.loops_open >= 1 and m.section.loops_closed == 0 and (m.section.face_cap < 0).all()
    cam = Camera(c + np.array([0, 0, 0.5]), c, np.array([0.0, 1.0, 0.0]), 400, 400, 30.0)
    d = nprcli.render(m, STYLE_ALL, cam)
    assert any(s.kind == "section" and not s.closed for s in d.strokes)


def test_open_scan_is_capped_where_it_encloses_the_cut(bunny):
    c = bunny.bounds.mean(axis=0)
    n = np.array([0.0, 1.0, 0.0])                              # above the holes: a closed loop
    m = cut_mesh(bunny, [[c, n]])
    assert m.section.loops_closed == 1 and m.section.loops_open == 0
    assert (m.section.face_cap >= 0).any()
    expected = cross_section_area(bunny.vertices, bunny.faces, c, n)
    assert abs(cap_area(m) - expected) < 1e-6 * expected


def test_short_open_tube_cut_across_is_not_capped():
    a = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    ring = np.c_[np.cos(a), np.sin(a)]
    v = np.vstack([np.c_[ring, np.full(48, -0.25)], np.c_[ring, np.full(48, 0.25)]])
    i = np.arange(48)
    j = (i + 1) % 48
    f = np.concatenate([np.c_[i, j, j + 48], np.c_[i, j + 48, i + 48]])   # a band, no ends
    m = cut_mesh(mesh_of(v, f), parse_planes([(0, 0, 0, 0, 0, 1)]))
    assert m.section.loops_closed == 1 and (m.section.face_cap < 0).all()


def test_open_sheet_cut_in_half_gives_an_open_section_line():
    x, y = np.meshgrid(np.linspace(-1, 1, 5), np.linspace(-1, 1, 5))
    v = np.c_[x.ravel(), y.ravel(), np.zeros(25)]
    i = np.arange(4)[:, None] * 5 + np.arange(4)[None]
    i = i.ravel()
    f = np.concatenate([np.c_[i, i + 1, i + 6], np.c_[i, i + 6, i + 5]])
    m = cut_mesh(mesh_of(v, f), parse_planes([(0.1, 0, 0, 1, 0, 0)]))
    assert m.section.loops_open == 1 and m.section.loops_closed == 0
    cam = Camera(np.array([0.0, 0.0, 6.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]), 400, 400, 30.0)
    d = nprcli.render(m, STYLE_ALL, cam)
    line = [s for s in d.strokes if s.kind == "section"]
    assert len(line) == 1 and not line[0].closed
    ends = project(np.array([0.0, 0, 6]), np.zeros(3), cam.true_up, 30.0, 400, 400,
                   np.array([[0.1, -1, 0], [0.1, 1, 0]]))
    got = line[0].xy[[0, -1]]
    assert min(np.abs(got - ends).max(), np.abs(got[::-1] - ends).max()) < 0.1


# --------------------------------------------------------------- cap triangulation

def test_triangulation_keeps_collinear_vertices_and_holes():
    outer = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]], float)
    holes = [np.array([[0.5, 0.5], [0.5, 1.5], [1.0, 1.5], [1.5, 1.5], [1.5, 0.5]], float),
             np.array([[1.6, 1.6], [1.6, 1.8], [1.8, 1.8], [1.8, 1.6]], float)]
    t, forced = triangulate(outer, holes)
    pts = np.concatenate([outer] + holes)
    p = pts[t]
    area = 0.5 * ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                  - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    assert forced == 0 and (area > 0).all() and np.isclose(area.sum(), 4 - 1 - 0.04)
    e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    _, count = np.unique(e, axis=0, return_counts=True)
    assert (count == 1).sum() == len(pts) and count.max() == 2     # every ring vertex kept, no T


# ------------------------------------------------------------------- CLI and style

def test_cli_section_and_style_sections(tmp_path):
    model = tmp_path / "cube.obj"
    v, f = cube()
    model.write_text("".join(f"v {a} {b} {c}\n" for a, b, c in v) + "".join(f"f {a + 1} {b + 1} {c + 1}\n"
                                                                            for a, b, c in f))
    out = tmp_path / "cut.json"
    npr("render", model, "-o", out, "--section", "0,0,0,1,0,0", "--view", "90,0", check=True)
    kinds = {s["type"] for s in json.loads(out.read_text())["strokes"]}
    assert "section" in kinds                        # the default style draws it (with creases)
    style = tmp_path / "s.yaml"
    style.write_text("sections:\n  - [0, 0, 0, 1, 0, 0]\nfills:\n  - type: section-hatch\n")
    npr("render", model, "-o", tmp_path / "cut.svg", "--style", style, "--view", "90,0", check=True)
    assert "section-hatch" in (tmp_path / "cut.svg").read_text()
    res = npr("render", model, "-o", out, "--section", "0,0,0,0,0,0")
    assert res.exit_code == 2 and "normal" in res.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("sections:\n  - [0, 0, 0, 0, 0, 0]\n")
    assert_one_line_error(npr("render", model, "-o", out, "--style", bad), "sections")
    assert_one_line_error(npr("render", model, "-o", out, "--section", "0,0,0,-1,0,0", "--section",
                              "0,0,0,1,0,0"), "whole model")
