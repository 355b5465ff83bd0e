"""Shared helpers for the hard-case tests (real renders through nprcli, no mocks)."""

from __future__ import annotations

import numpy as np

from nprcli.camera import Camera
from nprcli.mesh.load import RawObject
from nprcli.mesh.mesh import Mesh
from nprcli.pipeline import Features, Pipeline

UP_Y = np.array([0.0, 1.0, 0.0])
UP_Z = np.array([0.0, 0.0, 1.0])


def mesh_of(*parts, names=None) -> Mesh:
    """Mesh with one object per (V, F) part (no trimesh processing: vertices/faces as given)."""
    names = names or [f"part{i}" for i in range(len(parts))]
    return Mesh.from_objects([RawObject(n, np.asarray(v, np.float64), np.asarray(f, np.int64))
                              for n, (v, f) in zip(names, parts)])


def render(mesh, camera, types=("contour",), **kw):
    kw.setdefault("hidden_needed", True)
    pipe = Pipeline(mesh, camera, Features(types=tuple(types), **kw))
    return pipe.strokes, pipe


def assert_finite(strokes):
    for s in strokes:
        assert np.isfinite(s.xy).all(), s
        assert np.isfinite(s.xyz).all(), s
        assert np.isfinite(s.depth).all(), s
        assert np.isfinite(s.normal).all(), s


def total_length(strokes, pred=lambda s: True) -> float:
    return float(sum(s.length() for s in strokes if pred(s)))


def all_points(strokes, pred=lambda s: True) -> np.ndarray:
    pts = [s.xy for s in strokes if pred(s)]
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric Hausdorff distance between two 2D point sets."""
    if len(a) == 0 and len(b) == 0:
        return 0.0
    if len(a) == 0 or len(b) == 0:
        return float("inf")
    from scipy.spatial import cKDTree

    da, _ = cKDTree(b).query(a)
    db, _ = cKDTree(a).query(b)
    return float(max(da.max(), db.max()))


def resample(stroke, step=0.25):
    """Points (K, 3) world and weights (K,) px, evenly spaced along the stroke's image."""
    seg = np.hypot(*np.diff(stroke.xy, axis=0).T)
    cs = np.concatenate([[0.0], np.cumsum(seg)])
    if cs[-1] == 0:
        return np.zeros((0, 3)), np.zeros(0)
    k = max(int(cs[-1] / step), 1)
    u = (np.arange(k) + 0.5) * cs[-1] / k
    xyz = np.stack([np.interp(u, cs, stroke.xyz[:, i]) for i in range(3)], axis=1)
    return xyz, np.full(k, cs[-1] / k)


def uv_sphere(n_lat=16, n_lon=32, radius=1.0):
    """UV sphere about z whose equator ring has z == 0.0 exactly (n_lat even)."""
    assert n_lat % 2 == 0
    th = np.arange(1, n_lat) * np.pi / n_lat
    ph = np.arange(n_lon) * 2 * np.pi / n_lon
    z, rr = np.cos(th), np.sin(th)
    z[n_lat // 2 - 1], rr[n_lat // 2 - 1] = 0.0, 1.0
    v = [[0.0, 0.0, 1.0]] + [[ri * np.cos(p), ri * np.sin(p), zi] for zi, ri in zip(z, rr) for p in ph]
    v.append([0.0, 0.0, -1.0])
    v = np.array(v) * radius

    def ring(k, j):
        return 1 + k * n_lon + (j % n_lon)

    f = [[0, ring(0, j), ring(0, j + 1)] for j in range(n_lon)]
    for k in range(n_lat - 2):
        for j in range(n_lon):
            a, b, c, d = ring(k, j), ring(k + 1, j), ring(k + 1, j + 1), ring(k, j + 1)
            f += [[a, b, c], [a, c, d]]
    south = len(v) - 1
    f += [[ring(n_lat - 2, j), south, ring(n_lat - 2, j + 1)] for j in range(n_lon)]
    return v, np.array(f, np.int64)


def octahedron():
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return v, f


def box(lo=(-1, -1, -1), hi=(1, 1, 1)):
    """Closed box, outward winding, two triangles per side."""
    import trimesh

    b = trimesh.creation.box(bounds=np.array([lo, hi], float))
    return np.asarray(b.vertices, float), np.asarray(b.faces, np.int64)


def ortho_camera(forward, width=400, height=400, ortho_height=4.0, up=UP_Y, target=(0, 0, 0), dist=10.0):
    forward = np.asarray(forward, float)
    target = np.asarray(target, float)
    return Camera(target - dist * forward / np.linalg.norm(forward), target, np.asarray(up, float),
                  width, height, ortho=True, ortho_height=ortho_height)


def torus_hidden(cam, p, R, r, leave=1e-3, samples=6000, reach=None, occluder_r=None):
    """(N,) analytic visibility of points near the torus about z (major R, minor r): the point
    is moved onto the analytic surface (radially in its tube section) and is hidden iff the line
    of sight from the eye (or, orthographic, from ``reach`` in front of it) enters the solid
    torus before it (leaving out the last ``leave`` fraction, where a contour ray grazes).
    occluder_r: tube radius of the occluding solid (default r): r(1 ± eps) brackets grazing rays."""
    occ = r if occluder_r is None else occluder_r
    rho = np.hypot(p[:, 0], p[:, 1])
    c = np.stack([p[:, 0] / rho * R, p[:, 1] / rho * R, np.zeros(len(p))], 1)
    off = p - c
    ps = c + off * (r / np.linalg.norm(off, axis=1))[:, None]
    if cam.ortho:
        reach = reach or 4.0 * (R + r)
        d = np.broadcast_to(cam.forward, ps.shape)
        org = ps - reach * d
        dist = np.full(len(ps), reach)
    else:
        v = ps - cam.eye
        dist = np.linalg.norm(v, axis=1)
        d = v / dist[:, None]
        org = np.broadcast_to(cam.eye, ps.shape)
    out = np.zeros(len(p), bool)
    for lo in range(0, len(p), 500):
        sl = slice(lo, lo + 500)
        t = np.linspace(0.0, 1.0, samples)[None, :] * (dist[sl] * (1 - leave))[:, None]
        q = org[sl, None, :] + t[..., None] * d[sl, None, :]
        f = (np.hypot(q[..., 0], q[..., 1]) - R) ** 2 + q[..., 2] ** 2 - occ ** 2
        out[sl] = (f < 0).any(axis=1)
    return out
