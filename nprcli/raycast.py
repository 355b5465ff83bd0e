"""Embree ray casting: quantitative invisibility of points on the mesh.

Embree works in float32, so the scene is recentred and scaled to unit size before the BVH is
built; all ray arithmetic is done in those normalized units and converted back.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from .camera import Camera
from .embree_upload import RTC_BUILD_QUALITY_LOW, RTC_BUILD_QUALITY_MEDIUM, upload_triangles
from .mesh import Mesh

SELF_EPS = 2e-5      # t_far shrink and re-cast step, in units of the scene diagonal
MAX_LAYERS = 64      # at most this many surfaces counted along one ray
THREAD_MIN_RAYS = 20000  # batches this large are split over two threads
LOW_QUALITY_FACES = 1_000_000  # from here the BVH build outweighs its small traversal gain


class RayCaster:
    """A BVH over ``mesh`` (built once, reused for every ray of a render or a frame sequence)."""

    def __init__(self, mesh: Mesh):
        from embreex import rtcore_scene

        self.mesh = mesh
        self.centre = 0.5 * (mesh.bounds[0] + mesh.bounds[1])
        self.scale = 1.0 / mesh.diagonal
        self.scene = rtcore_scene.EmbreeScene()
        quality = RTC_BUILD_QUALITY_LOW if len(mesh.faces) >= LOW_QUALITY_FACES else RTC_BUILD_QUALITY_MEDIUM
        if not (upload_triangles(self.scene, mesh.vertices, mesh.faces, self.centre, self.scale, quality)
                and self._upload_checks_out()):
            from embreex.mesh_construction import TriangleMesh
            self.scene = rtcore_scene.EmbreeScene()
            v = ((mesh.vertices - self.centre) * self.scale).astype(np.float32)
            self._geometry = TriangleMesh(self.scene, v, mesh.faces.astype(np.int32))
        self.rays_cast = 0

    @cached_property
    def _vertex_face(self) -> np.ndarray:
        """(V,) the highest-numbered face at each vertex (a face of its own neighbourhood)."""
        vf = np.full(len(self.mesh.vertices), -1, np.int64)
        ids = np.arange(len(self.mesh.faces))
        for k in range(3):  # ascending ids: the last write at a vertex is its highest face
            np.maximum(vf, _scatter(len(vf), self.mesh.faces[:, k], ids), out=vf)
        return np.maximum(vf, 0)

    def _upload_checks_out(self) -> bool:
        """Cast one ray straight down onto the largest face."""
        mesh = self.mesh
        if len(mesh.faces) == 0:
            return True
        k = int(np.argmax(mesh.face_areas))
        n = mesh.normals_of(np.array([k]))[0]
        centre = (mesh.vertices[mesh.faces[k]].mean(axis=0) - self.centre) * self.scale
        origin = (centre + 1e-3 * n)[None].astype(np.float32)
        res = self.scene.run(origin, (-n)[None].astype(np.float32), dists=np.full(1, 2e-3, np.float32), output=1)
        hit = int(res["primID"][0])
        return hit == k or (hit >= 0 and abs(float(res["tfar"][0]) - 1e-3) < 1e-4)

    def to_local(self, p: np.ndarray) -> np.ndarray:
        return (p - self.centre) * self.scale

    def first_hit(self, origins: np.ndarray, dirs: np.ndarray, tmax: np.ndarray):
        """Nearest hits of rays given in normalized units. Returns (t (N,), face (N,), -1 = miss)."""
        self.rays_cast += len(origins)
        if len(origins) == 0:
            return np.zeros(0), np.zeros(0, np.int64)
        o, d, far = origins.astype(np.float32), dirs.astype(np.float32), tmax.astype(np.float32)
        if len(o) < THREAD_MIN_RAYS:
            return self._run(o, d, far)
        # embree's run releases the GIL: two threads nearly double the throughput
        from concurrent.futures import ThreadPoolExecutor
        half = len(o) // 2
        with ThreadPoolExecutor(max_workers=2) as pool:
            parts = list(pool.map(lambda sl: self._run(o[sl], d[sl], far[sl]), (slice(0, half), slice(half, None))))
        return np.concatenate([parts[0][0], parts[1][0]]), np.concatenate([parts[0][1], parts[1][1]])

    def _run(self, o: np.ndarray, d: np.ndarray, far: np.ndarray):
        res = self.scene.run(o, d, dists=far.copy(), output=1)
        return res["tfar"].astype(np.float64), res["primID"].astype(np.int64)

    def count_occluders(self, points: np.ndarray, exclude_verts: np.ndarray, camera: Camera,
                        eps: float = SELF_EPS, self_radius: np.ndarray | None = None,
                        cap: int | None = None) -> np.ndarray:
        """Quantitative invisibility: surfaces crossed between the eye and each point.

        points: (N, 3) world; exclude_verts: (N, K) vertex ids (-1 padded). Hits on faces that
        touch any of these vertices are the point's own neighbourhood (an interpolated contour
        grazes it) and are skipped, re-casting past them; so are hits closer to the point than
        ``self_radius`` (N,) world units, where the grazing ray runs along its own sheet for
        more than one ring of small faces. With ``cap``, a point stops once that many surfaces
        are counted (its QI is then ``cap`` or more). Returns (N,) int32.
        """
        n = len(points)
        qi = np.zeros(n, np.int32)
        if n == 0:
            return qi
        back_off = 2.0 * self.mesh.diagonal
        org, d, dist = camera.ray_origins(points, back_off)
        org = self.to_local(org)
        remaining = dist * self.scale - eps       # stop just short of the point itself
        radius = None if self_radius is None else self_radius * self.scale
        owner = np.maximum(exclude_verts[:, 0], 0)
        owner = self._vertex_face[owner]
        active = np.flatnonzero(remaining > 0)
        faces = self.mesh.faces
        for _ in range(MAX_LAYERS):
            if len(active) == 0:
                break
            t, face = self.first_hit(org[active], d[active], np.maximum(remaining[active], 0))
            hit = (face >= 0) & (t < remaining[active])
            active, t, face = active[hit], t[hit], face[hit]
            own = np.zeros(len(active), bool)
            ex = exclude_verts[active]
            fv = faces[face]
            for k in range(ex.shape[1]):
                col = ex[:, k:k + 1]
                own |= ((fv == col) & (col >= 0)).any(axis=1)
            if radius is not None:  # only the point's own object can be its own sheet
                same = self.mesh.face_object[face] == self.mesh.face_object[owner[active]]
                own |= same & (remaining[active] - t < radius[active])
            qi[active] += ~own
            step = t + eps
            org[active] += d[active] * step[:, None]
            remaining[active] -= step
            active = active[remaining[active] > 0]
            if cap is not None:
                active = active[qi[active] < cap]
        return qi


def _scatter(n: int, index: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(n,) -1 everywhere but out[index] = values (the last write wins)."""
    out = np.full(n, -1, np.int64)
    out[index] = values
    return out
