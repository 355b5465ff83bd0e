"""Intersection lines: exact triangle-triangle curves where objects interpenetrate."""

import numpy as np

from nprcli.camera import Camera
from nprcli.pipeline import Features, Pipeline
from nprcli.shapes import as_mesh, icosphere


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
