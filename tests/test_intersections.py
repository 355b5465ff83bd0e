"""Intersection lines: exact triangle-triangle curves where objects interpenetrate."""

import numpy as np

from nprcli.camera import Camera
from nprcli.mesh.shapes import as_mesh, icosphere
from nprcli.pipeline import Features, Pipeline


def _circle_points(c0, r0, c1, r1, n=4000):
    """The analytic intersection circle of two spheres, sampled: (n, 3)."""
    d = np.linalg.norm(c1 - c0)
    axis = (c1 - c0) / d
    a = (d * d + r0 * r0 - r1 * r1) / (2 * d)          # distance from c0 to the circle's plane
    rad = np.sqrt(r0 * r0 - a * a)
    u = np.cross(axis, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return c0 + a * axis + rad * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)


def test_two_spheres_intersection_on_the_analytic_circle():
    c0, c1 = np.zeros(3), np.array([1.1, 0.35, 0.2])
    mesh = as_mesh(icosphere(5), icosphere(5, 0.9, c1))
    cam = Camera(np.array([1.5, 2.0, 5.0]), np.array([0.5, 0.1, 0.1]), np.array([0, 1.0, 0]), 1000, 1000, 35.0)
    pipe = Pipeline(mesh, cam, Features(types=("contour", "intersection"), hidden_needed=True,
                                        refine_tolerance=None))
    inter = [s for s in pipe.strokes if s.kind == "intersection"]
    assert inter, "no intersection line"
    truth, _ = cam.project(_circle_points(c0, 1.0, c1, 0.9))
    # the drawn visible curve lies within 0.5 px of the analytic circle's image ...
    for s in inter:
        if s.qi == 0:
            pts = np.vstack([s.xy, 0.5 * (s.xy[1:] + s.xy[:-1])])
            d = np.min(np.linalg.norm(pts[:, None] - truth[None], axis=2), axis=1)
            assert d.max() < 0.5, d.max()
    # ... and the strokes chain into one loop (split only where visibility changes)
    total = sum(s.length() for s in inter)
    true_len = float(np.hypot(*np.diff(np.vstack([truth, truth[:1]]), axis=0).T).sum())
    assert abs(total - true_len) / true_len < 0.01
    assert sum(s.qi == 0 for s in inter) >= 1 and sum(s.qi > 0 for s in inter) >= 1


def test_separate_objects_have_no_intersection_lines():
    mesh = as_mesh(icosphere(3), icosphere(3, 1.0, (3.0, 0, 0)))
    cam = Camera(np.array([1.5, 1.0, 8.0]), np.array([1.5, 0, 0]), np.array([0, 1.0, 0]), 400, 400, 40.0)
    pipe = Pipeline(mesh, cam, Features(types=("contour", "intersection"), hidden_needed=True))
    assert not [s for s in pipe.strokes if s.kind == "intersection"]
    assert pipe.stats.counts["intersection_segments"] == 0


def test_copies_of_a_self_intersecting_object_match_a_full_search():
    """Translated copies reuse the first object's candidate pairs; what they find must equal
    searching every copy from scratch."""
    from nprcli.lines.intersections import intersection_segments
    from nprcli.mesh.load import RawObject
    from nprcli.mesh.mesh import Mesh

    (va, fa), (vb, fb) = icosphere(3), icosphere(3, 0.8, (0.9, 0.2, 0.1))  # one object through itself
    v = np.vstack([va, vb])
    f = np.vstack([fa, fb + len(va)])
    objs = [RawObject(f"o{i}", v + np.array([4.0 * i, 0.5 * i, 0.0]), f) for i in range(3)]
    mesh = Mesh.from_objects(objs)
    assert mesh.assembly.copy_of == [0, 0, 0]
    fast, fast_pairs = intersection_segments(mesh, within_objects=True)
    mesh.assembly = None  # the search without the copies record
    full, full_pairs = intersection_segments(mesh, within_objects=True)
    assert len(fast) > 0 and len(fast) == len(full)
    assert np.array_equal(fast_pairs, full_pairs)
    assert np.allclose(fast.p, full.p, atol=1e-12)
    # every copy has the same curve, moved with it
    per_object = np.bincount(mesh.face_object[fast_pairs[:, 0]], minlength=3)
    assert per_object[0] > 0 and np.all(per_object == per_object[0])


def test_copies_found_in_a_mesh_not_built_by_from_objects(monkeypatch):
    """A refined mesh has its faces out of object order and no record of copies: they are
    compared there, and what they find equals a full search."""
    from nprcli.lines import intersections
    from nprcli.lines.intersections import intersection_segments
    from nprcli.mesh.load import RawObject
    from nprcli.mesh.mesh import Mesh

    (va, fa), (vb, fb) = icosphere(3), icosphere(3, 0.8, (0.9, 0.2, 0.1))
    v = np.vstack([va, vb])
    f = np.vstack([fa, fb + len(va)])
    joined = Mesh.from_objects([RawObject(f"o{i}", v + np.array([4.0 * i, 0.5 * i, 0.0]), f) for i in range(3)])
    fo = joined.face_object
    position = np.arange(len(fo)) - np.searchsorted(fo, fo)             # within its object
    order = np.lexsort((fo, position))                                  # objects interleaved
    mesh = Mesh(joined.vertices, joined.faces[order], fo[order], joined.object_names)
    offsets = np.concatenate([[0], np.cumsum(np.bincount(fo))])
    found = intersections._find_copies(mesh, np.argsort(mesh.face_object, kind="stable"), offsets,
                                       np.arange(3), None)
    assert found == [0, 0, 0]
    fast, fast_pairs = intersection_segments(mesh, within_objects=True)
    monkeypatch.setattr(intersections, "_find_copies", lambda m, o, off, present, vo: list(range(len(off) - 1)))
    full, full_pairs = intersection_segments(mesh, within_objects=True)
    assert len(fast) > 0 and np.array_equal(fast_pairs, full_pairs)
    assert np.allclose(fast.p, full.p, atol=1e-12)
