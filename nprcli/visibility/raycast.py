"""Embree ray casting: quantitative invisibility of points on the mesh.

Embree works in float32, so the scene is recentred and scaled to unit size before the BVH is
built; all ray arithmetic is done in those normalized units and converted back.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from nprcli.camera import Camera
from nprcli.mesh.mesh import Mesh
from nprcli.visibility.embree_upload import RTC_BUILD_QUALITY_LOW, RTC_BUILD_QUALITY_MEDIUM, upload_triangles

SELF_EPS = 2e-5      # re-cast step past a counted surface, in units of the scene diagonal
TOUCH_PX = 0.5       # surfaces this close in front of a point (in pixels at its depth) touch it
MAX_LAYERS = 64      # at most this many surfaces counted along one ray
THREAD_MIN_RAYS = 20000  # batches this large are split over two threads
LOW_QUALITY_FACES = 1_000_000  # from here the BVH build outweighs its small traversal gain
SHEET_TURN = 4.0     # a contour's own sheet: facets within this many corner-normal spreads
SHEET_MAX_TURN = np.pi / 2  # ... and never more (callers may ask for less)


class RayCaster:
    """A BVH over ``mesh`` (built once, reused for every ray of a render or a frame sequence)."""

    def __init__(self, mesh: Mesh, corner_normals=None):
        from embreex import rtcore_scene

        self.mesh = mesh
        self.corner_normals = corner_normals  # the smooth surface the facets stand for (F, 3, 3)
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

    def count_occluders(self, points: np.ndarray, own_verts: np.ndarray, camera: Camera,
                        eps: float = SELF_EPS, sheet_radius: np.ndarray | None = None,
                        sheet_face: np.ndarray | None = None, sheet_max_turn=SHEET_MAX_TURN,
                        cap: int | None = None) -> np.ndarray:
        """Quantitative invisibility: surfaces crossed between the eye and each point.

        points: (N, 3) world. own_verts: (N, 3·G) vertex ids in G groups of three (-1 padded):
        the faces a point lies on are those containing every vertex of one of its groups (a
        contour point's carrying face, both faces of a crease, boundary or silhouette edge, the
        two faces an intersection point lies on).

        Two rules decide which hits are the point's own surface and do not count:

        * Exact points (on mesh edges, or on a face of the mesh as drawn): the point lies on
          the planes of its own faces, so a ray toward it meets them only at the point itself
          (t ~ 0) or runs inside them (an edge-on face, which hides nothing). Only those faces
          are skipped; every other face counts, however close, so on a coarse solid the faces
          around a corner hide the back edges they really hide.
        * Sheet points (``sheet_radius`` (N,) > 0 world units, carried by ``sheet_face`` (N,)):
          an interpolated contour point stands for a point of the smooth surface where the view
          ray is tangent. On the polygon it lies slightly off that surface, so its grazing ray
          can clip facets of the same smooth sheet right beside it (so can a crease's ray along
          the curved sheet on its grazing side). Let the turn be SHEET_TURN times the angle the
          carrying facet's corner normals make with it (the smooth surface's own bending over a
          facet or two), at most ``sheet_max_turn`` (scalar or (N,) radians). A hit is such a clip
          only when the ray grazes the carrying facet within the turn, the hit is on the point's
          object, within ``sheet_radius`` of the point, and on a facet whose normal is within the
          turn of the carrying facet's. A real occluder in front of a grazing ray faces the eye,
          which a facet of the grazing sheet cannot; on flat faces the turn is zero and nothing is
          skipped.

        With ``cap``, a point stops once that many surfaces are counted (its QI is then ``cap``
        or more). Returns (N,) int32.
        """
        n = len(points)
        qi = np.zeros(n, np.int32)
        if n == 0:
            return qi
        back_off = 2.0 * self.mesh.diagonal
        org, d, dist = camera.ray_origins(points, back_off)
        org = self.to_local(org)
        # stop short of the point: a surface less than TOUCH_PX in front of it touches the line
        # (a rim modelled on a tyre, a face rising from the line's own vertex): no drawing can
        # show it in front, and float32 rounding would decide it
        remaining = dist * self.scale - np.maximum(eps, self.scale * camera.pixel_size(points) * TOUCH_PX)
        sheet = sheet_radius is not None and bool(np.any(sheet_radius > 0))
        if sheet:
            radius = sheet_radius * self.scale
            face_n = self.mesh.normals_of(sheet_face)
            turn = np.minimum(SHEET_TURN * self._corner_spread(sheet_face), sheet_max_turn)
            cos_turn = np.cos(turn)
            # only a ray that grazes the carrying facet runs along its sheet; one that leaves it
            # steeply meets a parallel facet (a stair's next tread) only across real space
            radius = np.where(np.abs(_rowdot(face_n, d)) <= np.sin(turn), radius, 0.0)
        active = np.flatnonzero(remaining > 0)
        faces = self.mesh.faces
        groups = own_verts.shape[1] // 3
        for _ in range(MAX_LAYERS):
            if len(active) == 0:
                break
            t, face = self.first_hit(org[active], d[active], np.maximum(remaining[active], 0))
            hit = (face >= 0) & (t < remaining[active])
            active, t, face = active[hit], t[hit], face[hit]
            own = _on_own_face(faces[face], own_verts[active], groups)
            if sheet:
                a = active
                near = (radius[a] > 0) & (remaining[a] - t < radius[a])
                near &= self.mesh.face_object[face] == self.mesh.face_object[sheet_face[a]]
                if near.any():
                    k = np.flatnonzero(near)
                    near[k] = _rowdot(self.mesh.normals_of(face[k]), face_n[a[k]]) >= cos_turn[a[k]]
                own |= near
            qi[active] += ~own
            step = t + eps
            org[active] += d[active] * step[:, None]
            remaining[active] -= step
            active = active[remaining[active] > 0]
            if cap is not None:
                active = active[qi[active] < cap]
        return qi

    def _corner_spread(self, faces: np.ndarray) -> np.ndarray:
        """(K,) largest angle between a face's corner normals and its facet normal: how much
        the smooth surface the face stands for bends away from it."""
        cn = self.corner_normals if self.corner_normals is not None else self._plain_corner_normals
        fn = self.mesh.normals_of(faces)
        c = cn[faces]                                              # (K, 3, 3)
        cos = np.einsum("kij,kj->ki", c, fn).min(axis=1)
        return np.arccos(np.clip(cos, -1.0, 1.0))

    @cached_property
    def _plain_corner_normals(self):
        return self.mesh.corner_normals()


def _on_own_face(fv: np.ndarray, own: np.ndarray, groups: int) -> np.ndarray:
    """(K,) True where face vertices fv (K, 3) contain every listed vertex of some group of
    ``own`` (K, 3·groups); an empty group matches nothing."""
    out = np.zeros(len(fv), bool)
    for g in range(groups):
        cols = own[:, 3 * g:3 * g + 3]
        listed = cols >= 0
        found = (fv[:, None, :] == cols[:, :, None]).any(axis=2) | ~listed
        out |= found.all(axis=1) & listed.any(axis=1)
    return out


def _rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def _scatter(n: int, index: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(n,) -1 everywhere but out[index] = values (the last write wins)."""
    out = np.full(n, -1, np.int64)
    out[index] = values
    return out
