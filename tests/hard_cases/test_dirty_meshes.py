"""Zero-area and sliver triangles, duplicate vertices and duplicate faces: loads, is counted by
``npr info --json`` and renders without NaN."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nprcli.camera import Camera
from nprcli.mesh.load import load_objects
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.shapes import icosphere
from tests.support import npr, write_obj

from ._util import UP_Y, assert_finite, render


def _dirty_obj(path):
    """icosphere(2) (162 vertices, 320 faces) written as a triangle soup (every face has its own
    three vertex records: 960 - 162 = 798 welds), plus
      3 duplicate faces (exact copy, rotated corners, reversed winding),
      2 faces with a repeated index, 1 face whose two corners weld to one vertex (3 degenerate),
      a zero-area needle (2,0,0)-(3,0,0)-(4,0,0) (near-degenerate: removed, (4,0,0) left unused)
      and a thin sliver (2,0,0)-(3,0,0)-(4,1e-3,0) that shared an edge with it (3 boundary edges;
      height 2.5e-4 of its longest edge: above the near-degenerate ratio, kept)."""
    v, f = icosphere(2)
    soup = v[f].reshape(-1, 3)
    fs = np.arange(len(soup)).reshape(-1, 3)
    base = len(soup)
    faces = list(fs)
    faces += [fs[0], fs[1][[1, 2, 0]], fs[2][::-1]]
    faces += [[fs[3][0], fs[3][0], fs[3][1]], [fs[4][1], fs[4][2], fs[4][2]]]
    twin = next(i for i in range(len(soup)) if i != fs[5][0] and np.array_equal(soup[i], soup[fs[5][0]]))
    faces += [[fs[5][0], twin, fs[5][1]]]
    faces += [[base, base + 1, base + 2], [base, base + 1, base + 3]]
    allv = np.vstack([soup, [[2, 0, 0], [3, 0, 0], [4, 0, 0], [4, 1e-3, 0]]])
    return write_obj(path, [("dirty", allv, np.array(faces))])


EXPECTED_INFO = {
    "faces": 321, "vertices": 165, "components": 2, "boundary_edges": 3, "nonmanifold_edges": 0,
    "seams_welded": 798, "degenerate_faces_dropped": 3, "duplicate_faces_dropped": 3,
    "near_degenerate_faces_dropped": 1, "unreferenced_vertices_dropped": 1, "zero_area_faces": 0,
}


@pytest.fixture(scope="module")
def dirty(tmp_path_factory):
    return _dirty_obj(tmp_path_factory.mktemp("dirty") / "dirty.obj")


def test_info_counts(dirty):
    res = npr("info", dirty, "--json", check=True)
    doc = json.loads(res.stdout)
    got = {k: doc[k] for k in EXPECTED_INFO}
    assert got == EXPECTED_INFO
    assert doc["objects"] == [{"name": "dirty", "faces": 321}]


def test_render_cli_no_nan(dirty, tmp_path):
    """Expected: one closed contour (the sphere) and the sliver's boundary outline, every
    coordinate finite. The outline folds back onto itself in the image (the sliver is 1e-3 high,
    under 0.1 px: below the coincidence tolerance, so parts may be drawn more than once)."""
    out = tmp_path / "d.json"
    npr("render", dirty, "-o", out, "--view", "30,20", "--size", "400x300", "--hidden", check=True)
    doc = json.loads(out.read_text())
    for s in doc["strokes"]:
        assert np.isfinite(np.asarray(s["points"], float)).all()
        assert np.isfinite(np.asarray(s["depth"], float)).all()
    kinds = sorted((s["type"], s["closed"]) for s in doc["strokes"])
    assert kinds.count(("contour", True)) == 1, kinds
    boundary = [s for s in doc["strokes"] if s["type"] == "boundary"]
    assert boundary and all(s["qi"] in (0, 1) for s in boundary), kinds
    # the outline spans the sliver's image from x=2 to x=4 (no point strays off it)
    pts = np.concatenate([np.asarray(s["points"]) for s in boundary])
    assert np.ptp(pts[:, 1]) < 0.25 * np.ptp(pts[:, 0]) + 50


def test_in_process_sphere_contour_unaffected(dirty):
    """The cleaned sphere renders the same contour as the clean icosphere(2), point for point."""
    mesh = Mesh.from_objects(load_objects(dirty))
    v, f = icosphere(2)
    clean = Mesh.from_objects([type(load_objects(dirty)[0])("clean", v, f)])
    cam = Camera(np.array([0.5, 0.8, 6.0]), np.zeros(3), UP_Y, 400, 400, fov_deg=40.0)
    s_dirty, _ = render(mesh, cam, ("contour",))
    s_clean, _ = render(clean, cam, ("contour",))
    assert_finite(s_dirty)
    sd = [s for s in s_dirty if s.kind == "contour" and np.linalg.norm(s.xyz, axis=1).max() < 1.01]
    assert len(sd) == 1 and len(s_clean) == 1 and sd[0].closed and sd[0].qi == 0
    a, b = sd[0].xy[:-1], s_clean[0].xy[:-1]
    assert len(a) == len(b)
    d = np.linalg.norm(a[:, None] - b[None], axis=2)
    assert d.min(axis=1).max() < 1e-9 and d.min(axis=0).max() < 1e-9


@pytest.mark.parametrize("thin", [0.0, 1e-14, 1e-9, 1e-5, 1e-3])
def test_sliver_strip_on_a_plane(thin):
    """A unit square made of two triangles plus a sliver triangle glued to one edge, bent out of
    plane by ``thin`` (0: exactly zero area). Seen face-on: no NaN, and the square's outline is
    drawn exactly once: visible boundary ink == 400 px (three square edges plus the sliver's two
    edges along the fourth; up to 1e-5 the sliver is near-degenerate and removed, and the fourth
    edge is the square's own)."""
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, -thin, thin]], float)
    f = np.array([[0, 1, 2], [0, 2, 3], [1, 0, 4]])
    from nprcli.mesh.load import RawObject

    mesh = Mesh.from_objects([RawObject("s", v, f)])
    cam = Camera(np.array([0.5, 0.5, 5.0]), np.array([0.5, 0.5, 0.0]), UP_Y, 400, 400, ortho=True,
                 ortho_height=4.0)
    strokes, _ = render(mesh, cam, ("contour", "boundary", "crease", "silhouette"))
    assert_finite(strokes)
    vis = sum(s.length() for s in strokes if s.qi == 0 and s.kind == "boundary")
    assert abs(vis - 400.0) < 0.01, [(s.kind, s.qi, s.length()) for s in strokes]


def test_every_face_degenerate_cli(tmp_path):
    """An OBJ whose faces all repeat a vertex: it loads (npr info: 2 degenerate faces dropped,
    0 faces left). Expected from render: either an empty drawing (exit 0, no strokes) or one
    'npr: error:' line naming the file, never an internal error."""
    path = tmp_path / "alldeg.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 1 2\nf 2 3 3\n")
    doc = json.loads(npr("info", path, "--json", check=True).stdout)
    assert (doc["faces"], doc["degenerate_faces_dropped"]) == (0, 2)
    out = tmp_path / "alldeg.json"
    res = npr("render", path, "-o", out)
    assert "internal error" not in res.stderr, res.stderr
    if res.exit_code == 0:
        assert json.loads(out.read_text())["strokes"] == []
    else:
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("npr: error:") and str(path) in lines[0], res.stderr
