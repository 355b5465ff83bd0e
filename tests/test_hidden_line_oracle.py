"""Hidden lines of flat-faced solids against an exact oracle that shares no code with npr.

On a flat-faced solid every line of a correct drawing is a mesh edge: creases (normals at least
30 degrees apart), boundary edges and silhouette edges. ``tests/oracle`` builds the solids in
numpy, finds those edges and decides the visibility of dense samples along them with one ray per
sample against every triangle. Each case renders the solid with the real CLI (in process) to JSON
and compares npr's visible strokes (qi 0) with the oracle both ways, within 1 px:

* precision: the fraction of npr's visible stroke length within 1 px of an oracle-visible edge;
* recall: the fraction of the oracle-visible edge length within 1 px of an npr visible stroke.

Both must be at least 0.99 on every solid and view. Nothing is excluded around vertices or
visibility transitions: the 1 px tolerance covers them.

Shared models: none of the meshes in ../shared/models qualifies. A model qualifies only if all
its drawn lines would be mesh edges, i.e. every interior edge is either coplanar or a crease (no
smooth-shaded region). fandisk and wingnut are CAD parts but have curved, finely tessellated
surfaces (15% and 43% of their edges bend by 0.5 to 30 degrees); the others are organic scans or
smooth models (bunny, nefertiti, fertility, spot, teapot, suzanne) or dirty (truck: non-manifold,
inconsistent winding; its only flat components are loose one- or two-triangle scraps). They are
left out; ``test_no_shared_model_is_flat_faced`` keeps that statement checked.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # ``tests.oracle`` under plain ``pytest`` too
    sys.path.append(str(REPO))

from nprcli.cli.app import main  # noqa: E402  (the CLI under test; the oracle never imports nprcli)
from tests.oracle.hidden_lines import (  # noqa: E402
    CREASE_DEG,
    Projector,
    View,
    compare,
    dihedral_deg,
    edge_faces,
    is_flat_faced,
    oracle_lines,
)
from tests.oracle.solids import build_solids, read_obj, write_obj  # noqa: E402

SHARED_MODELS = REPO / ".." / "shared" / "models"
WIDTH = HEIGHT = 600
MARGIN = 0.05
THRESHOLD = 0.99
SOLIDS = build_solids()


# --------------------------------------------------------------------------- views


def _fit_fov(vertices, eye, target, fill=0.86):
    """Vertical fov (degrees, rounded up to 0.1) that shows every vertex with some margin."""
    probe = Projector(View("probe", tuple(eye), tuple(target), 30.0), WIDTH, HEIGHT, vertices)
    c = probe.camera(vertices)
    assert c[:, 2].min() > 0
    tan = max(np.abs(c[:, 1] / c[:, 2]).max(), np.abs(c[:, 0] / c[:, 2]).max() * HEIGHT / WIDTH) / fill
    return float(np.ceil(np.degrees(2 * np.arctan(tan)) * 10) / 10)


def _view(solid, name, eye, target=None, ortho=False, fov=None):
    v, _ = solid.merged()
    target = solid.centre if target is None else np.asarray(target, float)
    eye, target = np.round(eye, 6), np.round(target, 6)
    fov = _fit_fov(v, eye, target) if fov is None else fov
    return View(name, tuple(eye.tolist()), tuple(target.tolist()), fov, ortho)


def orbit(solid, name, az, el, dist=3.4, ortho=False):
    """Eye at azimuth ``az`` (from +z toward +x) and elevation ``el`` degrees about the centre."""
    a, e = np.radians(az), np.radians(el)
    d = np.array([np.cos(e) * np.sin(a), np.sin(e), np.cos(e) * np.cos(a)])
    return _view(solid, name, solid.centre + dist * solid.radius * d, ortho=ortho)


def grazing(solid, name="grazing", deg=3.0, az=115.0, dist=3.4):
    """Eye ``deg`` degrees above the plane of the solid's big face, seen from the face's centre."""
    p, n = (np.asarray(x, float) for x in solid.big_face)
    n = n / np.linalg.norm(n)
    ref = np.array([1.0, 0, 0]) if abs(n[1]) > 0.9 else np.array([0, 1.0, 0])
    h1 = ref - n * (n @ ref)
    h1 /= np.linalg.norm(h1)
    h2 = np.cross(n, h1)
    a, g = np.radians(az), np.radians(deg)
    h = np.cos(a) * h1 + np.sin(a) * h2
    return _view(solid, name, p + dist * solid.radius * (np.cos(g) * h + np.sin(g) * n))


def views_of(key):
    s = SOLIDS[key]
    horizontal_face = abs(np.asarray(s.big_face[1])[1]) < 0.9
    out = [orbit(s, "above", 35.0, 28.0),
           orbit(s, "below", -55.0, -30.0),
           grazing(s, az=s.grazing_az if s.grazing_az is not None else 60.0 if horizontal_face else 115.0),
           orbit(s, "ortho", 215.0, 40.0, ortho=True)]
    if key == "cube":
        # from a corner (9 edges visible, 3 hidden); exactly axis-aligned front views, as CAD
        # users make them; a close-up that leaves part of the cube outside the image
        out.append(_view(s, "corner", (3.0, 2.5, 4.0), (0.5, 0.5, 0.5), fov=30.0))
        out.append(_view(s, "front", (0.5, 0.5, 4.0), (0.5, 0.5, 0.5), fov=30.0))
        out.append(_view(s, "front-ortho", (0.5, 0.5, 4.0), (0.5, 0.5, 0.5), ortho=True, fov=30.0))
        out.append(_view(s, "closeup", (1.45, 1.2, 1.9), (0.55, 0.45, 0.4), fov=40.0))
    return out


CASES = [(key, view) for key in SOLIDS for view in views_of(key)]


# --------------------------------------------------------------------------- running npr


def render_json(obj: Path, view: View, out: Path) -> dict:
    args = ["render", str(obj), "-o", str(out), "--size", f"{WIDTH}x{HEIGHT}", "--margin", str(MARGIN)]
    res = CliRunner().invoke(main, args + view.cli_args(), catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return json.loads(out.read_text())


@pytest.mark.parametrize("key,view", CASES, ids=[f"{k}-{v.name}" for k, v in CASES])
def test_visible_lines_match_oracle(key, view, tmp_path):
    solid = SOLIDS[key]
    v, f = solid.merged()
    obj = write_obj(tmp_path / f"{key}.obj", solid)
    doc = render_json(obj, view, tmp_path / "out.json")
    assert (doc["width"], doc["height"]) == (WIDTH, HEIGHT)
    proj = Projector(view, WIDTH, HEIGHT, v, MARGIN)
    oracle = oracle_lines(v, f, proj)
    result = compare(doc["strokes"], oracle, proj)
    summary = f"{key}-{view.name}: {result.report()}\n  npr {' '.join(view.cli_args())}"
    print(summary)
    assert result.oracle_length > 100, "view shows almost no edge: choose another"
    assert result.precision >= THRESHOLD and result.recall >= THRESHOLD, summary


# --------------------------------------------------------------------------- the oracle itself


def test_oracle_cube_from_a_corner():
    """Seen from a corner, a cube shows 9 edges and hides 3 (those at the far corner)."""
    s = SOLIDS["cube"]
    v, f = s.merged()
    view = View("corner", (3.0, 2.5, 4.0), (0.5, 0.5, 0.5), 30.0)
    o = oracle_lines(v, f, Projector(view, WIDTH, HEIGHT, v))
    assert len(o.features.edges) == 12  # the six diagonals are coplanar, not features
    frac = np.array([o.visible[o.edge == k].mean() for k in range(12)])
    assert (frac == 1).sum() == 9 and (frac < 0.01).sum() == 3
    far = np.flatnonzero(frac < 0.01)
    assert all((v[o.features.edges[k]] == 0).all(1).any() for k in far)  # all meet at the origin
    kinds = sorted(o.features.kind[frac == 1])
    assert kinds.count("silhouette") == 6 and kinds.count("crease") == 3


def test_oracle_front_view_of_cube():
    """Straight on, only the front face's outline is visible; everything else is behind it."""
    v, f = SOLIDS["cube"].merged()
    view = View("front", (0.5, 0.5, 4.0), (0.5, 0.5, 0.5), 30.0)
    o = oracle_lines(v, f, Projector(view, WIDTH, HEIGHT, v))
    front = v[o.features.edges][:, :, 2].min(1) == 1.0
    for k in range(len(o.features.edges)):
        vis = o.visible[o.edge == k]
        assert vis.all() if front[k] else vis.mean() < 0.01


def test_oracle_twelve_gon_sides_are_creases():
    """The 12-gon prism's side edges bend by exactly 30 degrees: creases, as are all its rims."""
    v, f = SOLIDS["prism12"].merged()
    edges, ef = edge_faces(f)
    ang = dihedral_deg(v, f, edges, ef)
    xz = v[:, [0, 2]]
    side = np.linalg.norm(xz[edges[:, 0]] - xz[edges[:, 1]], axis=1) < 1e-12   # vertical edges
    diagonal = ~side & (np.abs(v[edges[:, 0], 1] - v[edges[:, 1], 1]) > 0.5)
    assert side.sum() == 12 and np.allclose(ang[side], CREASE_DEG, atol=1e-9)
    assert diagonal.sum() == 12 and np.abs(ang[diagonal]).max() < 1e-9
    view = orbit(SOLIDS["prism12"], "above", 35.0, 28.0)
    o = oracle_lines(v, f, Projector(view, WIDTH, HEIGHT, v))
    assert len(o.features.edges) == 36


def test_oracle_box_on_plate_contact_edges():
    """The box's bottom edges lie in the plate's top face: the near ones are visible from above
    (the plate does not hide them) and all are hidden from below."""
    s = SOLIDS["boxonplate"]
    v, f = s.merged()
    for name, el, expect_some_visible in (("above", 28.0, True), ("below", -30.0, False)):
        view = orbit(s, name, 35.0, el)
        o = oracle_lines(v, f, Projector(view, WIDTH, HEIGHT, v))
        e = o.features.edges
        box = len(s.parts[0][1])  # the box's vertices follow the plate's
        contact = (e.min(1) >= box) & (np.abs(v[e][:, :, 1]).max(1) == 0)
        vis = np.array([o.visible[o.edge == k][1:-1].mean() for k in np.flatnonzero(contact)])
        assert len(vis) == 4
        if expect_some_visible:
            assert (vis == 1).sum() == 2 and (vis == 0).sum() == 2
        else:
            assert (vis == 0).all()


def test_views_are_as_described():
    """Every solid has an orbit view from above, one from below the solid, a grazing one (the eye
    2 to 5 degrees above the plane of a big face) and an orthographic one."""
    for key, s in SOLIDS.items():
        views = {v.name: v for v in views_of(key)}
        assert {"above", "below", "grazing", "ortho"} <= set(views)
        assert views["ortho"].ortho and not views["grazing"].ortho
        lo, _ = s.bounds
        assert views["below"].eye[1] < lo[1]
        p, n = (np.asarray(x, float) for x in s.big_face)
        to_eye = np.asarray(views["grazing"].eye) - p
        elevation = np.degrees(np.arcsin(to_eye @ n / np.linalg.norm(n) / np.linalg.norm(to_eye)))
        assert 2.0 <= elevation <= 5.0, (key, elevation)
        v, f = s.merged()
        on_face = np.abs((v - p) @ n) < 1e-9           # the big face is a face of the solid
        assert on_face.sum() >= 3, key


def test_oracle_does_not_import_npr():
    """The oracle shares no code with the renderer it checks."""
    import ast
    for path in (REPO / "tests" / "oracle").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not any(n.split(".")[0] == "nprcli" for n in names), path


def _weld(v, f):
    u, inv = np.unique(v, axis=0, return_inverse=True)
    f = inv.ravel()[f]
    return u, f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])]


def test_no_shared_model_is_flat_faced():
    """See the module docstring: the shared models have smooth regions, so they are not oracle
    cases. Should a flat-faced model be added there, this fails and it should become one."""
    if not SHARED_MODELS.is_dir():
        pytest.skip("../shared/models is absent")
    models = sorted(SHARED_MODELS.glob("*.obj"))
    assert models
    flat = [p.name for p in models if is_flat_faced(*_weld(*read_obj(p)))]
    assert flat == []
