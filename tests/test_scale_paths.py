"""The fast paths behind big scenes give the same answers as the plain computations they skip:
copies sharing their cleaned topology, hashed welding, per-group corner normals, capped QI,
per-face lookups without whole-mesh arrays, and the byte-level OBJ reader."""

import numpy as np
import pytest

from nprcli.camera import Camera, orbit_camera
from nprcli.mesh import clean as clean_mod, mesh as mesh_mod
from nprcli.mesh.corners import CornerNormals
from nprcli.mesh.load import RawObject, load_objects
from nprcli.mesh.mesh import Mesh, unique_rows
from nprcli.mesh.shapes import as_mesh, icosphere
from nprcli.pipeline import Features, Pipeline


def _cube():
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return v, f


def _objects():
    """Copies of a sphere (one with a flipped face, one with a duplicated face and a seam) and
    a cube: some share topology, some must not."""
    v, f = icosphere(2)
    flipped = f.copy()
    flipped[5] = flipped[5][::-1]
    seam_v = np.vstack([v, v[:1]])                      # vertex 0 twice: welding merges it
    seam_f = np.vstack([f, f[:1]])
    seam_f[3] = np.where(seam_f[3] == 0, len(v), seam_f[3])
    cv, cf = _cube()
    return [RawObject("a", v, f), RawObject("b", v + [3.0, 0, 0], f), RawObject("c", v + [0, 3.0, 0], flipped),
            RawObject("d", seam_v + [0, 0, 3.0], seam_f), RawObject("e", cv + 5.0, cf),
            RawObject("f", v * 1.5 - 4.0, f)]


def test_copies_clean_like_separate_objects(monkeypatch):
    objs = _objects()
    fast = Mesh.from_objects(objs)
    assert fast.assembly.copy_of[:2] == [0, 0] and fast.assembly.copy_of[4] == 4
    monkeypatch.setattr(mesh_mod, "_repeats", lambda objects: list(range(len(objects))))
    slow = Mesh.from_objects(objs)
    for name in ("vertices", "faces", "face_object", "edges", "face_edges", "edge_face_count", "edge_halfedges",
                 "edge_cos_dihedral", "face_areas"):
        assert np.array_equal(getattr(fast, name), getattr(slow, name)), name
    assert fast.report == slow.report
    # and the arrays made on the cleaning threads equal the mesh's own formulas
    fresh = Mesh(fast.vertices, fast.faces, fast.face_object, fast.object_names)
    for name in ("edges", "face_edges", "edge_halfedges", "edge_cos_dihedral", "face_areas", "bounds"):
        assert np.array_equal(getattr(fast, name), getattr(fresh, name)), name
    assert np.array_equal(fast.face_normals, fresh.face_normals)
    assert np.array_equal(fast.edge_faces, fresh.edge_faces)
    assert fast.report.faces_reoriented == 1 and fast.report.welded == 1


def test_hashed_welding_falls_back_when_hashes_collide(monkeypatch):
    rng = np.random.default_rng(1)
    q = rng.integers(0, 5, size=(200, 3))              # many repeated rows
    first, group = clean_mod._same_rows(q)
    assert np.array_equal(q[first][group], q) and len(first) == len(np.unique(q, axis=0))
    monkeypatch.setattr(clean_mod, "_row_hash", lambda rows: np.zeros(len(rows), np.int64))  # all collide
    first, group = clean_mod._same_rows(q)
    assert np.array_equal(q[first][group], q) and len(first) == len(np.unique(q, axis=0))
    ref_first, _ = unique_rows(q)
    assert sorted(first.tolist()) == sorted(ref_first.tolist())


def test_corner_normals_per_group():
    v, f = _cube()
    cube = as_mesh((v, f))
    split = cube.corner_normals(np.arange(len(cube.edges)))   # every edge a crease: flat faces
    assert isinstance(split, CornerNormals)
    assert np.allclose(np.asarray(split), np.repeat(cube.face_normals[:, None], 3, axis=1))
    sphere = as_mesh(icosphere(3))
    smooth = sphere.corner_normals()
    assert smooth.per_vertex
    t = sphere.vertices[sphere.faces]
    cross = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])            # area-weighted face normals
    acc = np.zeros_like(sphere.vertices)
    np.add.at(acc, sphere.faces.reshape(-1), np.repeat(cross, 3, axis=0))
    expect = acc / np.linalg.norm(acc, axis=1, keepdims=True)
    assert np.allclose(np.asarray(smooth), expect[sphere.faces], atol=1e-12)
    radial = sphere.vertices / np.linalg.norm(sphere.vertices, axis=1, keepdims=True)
    assert np.allclose(np.asarray(smooth), radial[sphere.faces], atol=2e-2)
    faces = np.array([3, 7, 11])
    assert np.array_equal(smooth[faces], np.asarray(smooth)[faces])
    assert np.array_equal(smooth[faces, 1], np.asarray(smooth)[faces, 1])


def test_subset_lookups_equal_whole_arrays():
    m = as_mesh(icosphere(2), icosphere(1, 0.5, (2.0, 0, 0)))
    faces, edges = np.array([0, 5, 17, 100]), np.array([1, 9, 33])
    normals, ef = m.normals_of(faces), m.faces_of_edges(edges)
    assert np.array_equal(normals, m.face_normals[faces])
    assert np.array_equal(ef, m.edge_faces[edges])


def test_visible_only_rays_stop_at_the_first_occluder():
    mesh = as_mesh(icosphere(3), icosphere(3, 0.6, (0.4, 0.3, -1.6)), icosphere(2, 0.3, (-0.3, 0.0, -3.0)))
    cam = Camera(np.array([0.5, 0.5, 6.0]), np.array([0.0, 0.0, -1.0]), np.array([0, 1.0, 0]), 600, 600, 40.0)
    full = Pipeline(mesh, cam, Features(types=("contour",), hidden_needed=True))
    capped = Pipeline(mesh, cam, Features(types=("contour",), hidden_needed=False))
    visible = [s for s in full.strokes if s.qi == 0]
    got = [s for s in capped.strokes if s.qi == 0]
    assert max(s.qi for s in full.strokes) >= 2          # a point behind two surfaces
    assert capped.stats.counts["rays"] < full.stats.counts["rays"]
    assert len(got) == len(visible)
    assert abs(sum(s.length() for s in got) - sum(s.length() for s in visible)) < 1.0   # px


OBJ_TEXT = """# a quad, a pentagon, slashes, negative indices, tabs and CRLF
mtllib x.mtl
v 0 0 0\r
v 1 0 0
v\t1 1 0
v 0 1 0 1.0
vt 0 0
vn 0 0 1
o first
f 1/1/1 2/1/1 3/1/1 4/1/1
v 2 0 0
v 2 1 0
v 1.5 2 1e-3
o second part
g ignored
f 2//1 5//1 6//1 7 -5
f -1 -2 -3
"""


def _reference_obj(text):
    verts, faces, cur = [], [], None
    for line in text.splitlines():
        tok = line.replace("\t", " ").split()
        if not tok:
            continue
        if tok[0] == "v":
            verts.append([float(x) for x in tok[1:4]])
        elif tok[0] == "o":
            cur = " ".join(tok[1:])
        elif tok[0] == "f":
            idx = [int(t.split("/")[0]) for t in tok[1:]]
            idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
            for k in range(1, len(idx) - 1):
                faces.append(([idx[0], idx[k], idx[k + 1]], cur))
    return np.array(verts), faces


def test_obj_reader_matches_a_plain_parser(tmp_path):
    p = tmp_path / "m.obj"
    p.write_bytes(OBJ_TEXT.encode())
    objs = load_objects(p)
    assert [o.name for o in objs] == ["first", "second part"]
    verts, faces = _reference_obj(OBJ_TEXT)
    # the reader resolves negative indices against the whole file, as before; this file's are
    # written after every vertex, so both agree
    for o in objs:
        got = o.vertices[o.faces]
        want = np.array([verts[f] for f, name in faces if name == o.name])
        assert got.shape == want.shape and np.array_equal(got, want)


@pytest.mark.parametrize("text, message", [("v 0 0 0\nv 1 0 0\nv 0 1 zz\nf 1 2 3\n", "bad number 'zz'"),
                                           ("v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "fewer than 3"),
                                           ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "outside")])
def test_obj_reader_errors(tmp_path, text, message):
    from nprcli.errors import NprError
    p = tmp_path / "bad.obj"
    p.write_text(text)
    with pytest.raises(NprError, match=message):
        load_objects(p)


def test_orbit_camera_with_known_bounds_is_the_same():
    v, _ = icosphere(3)
    v = v * [2.0, 1.0, 0.5] + 3.0
    a = orbit_camera(v, 800, 600)
    b = orbit_camera(v, 800, 600, bounds=np.stack([v.min(0), v.max(0)]))
    assert np.array_equal(a.eye, b.eye) and np.array_equal(a.target, b.target)
