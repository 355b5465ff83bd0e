"""Section hatching: the cut faces of a section (mesh/section) hatched as engineering drawings
do, with parallel lines at a fixed angle and spacing on the page.

* Angle and spacing are on the page: ``angle`` degrees counter-clockwise (45 by default),
  ``spacing_mm`` apart (converted with the page's dpi). Each object cut gets its own angle:
  object k (in the order of the objects that have caps) is hatched at angle + 90 degrees for
  odd k, and 15 degrees more per pair after the first, so parts that touch are told apart.
* Geometry: the caps' triangles are projected to the image (a plane projects to a plane: the
  projection of a cap is exactly the polygon of its projected triangles), every hatch line is
  clipped to each triangle, and the intervals of one line are merged: the hatch line clipped to
  the cap, with no seam at the triangles' edges.
* Visibility: points along every clipped line, at most a pixel apart, are put back on the
  cap's plane (the ray through the image point) and tested with the feature lines' ray caster;
  where visibility changes the boundary is bisected to 1/64 px. Only the visible runs are drawn:
  the hatching stops where something is in front of the cut face.
"""

from __future__ import annotations

import numpy as np

from nprcli.fills import face_mask, rgb
from nprcli.fills.geometry import FillOutput
from nprcli.style.shading import Layer, Mark

STEP_PX = 1.0          # visibility samples along a hatch line, at most this far apart
BISECT = 6             # halvings of a visibility change: 1 px / 64
MERGE_PX = 1e-6        # intervals of one line closer than this join
OBJECT_TURN = 90.0     # odd objects: the angle turned this much
PAIR_TURN = 15.0       # ... and every further pair of objects this much more
EDGE_ON = 1e-6         # caps whose normal is this close to across the view (cosine) are not hatched


def hatch_angles(fill, k: int) -> float:
    """The page angle in degrees of the k-th hatched object."""
    return (fill.angle + OBJECT_TURN * (k % 2) + PAIR_TURN * (k // 2)) % 180.0


def render(fill, ctx) -> FillOutput:
    pipe = ctx.pipe
    mesh = pipe.surface
    cut = mesh.section
    if cut is None:
        return FillOutput()
    caps = cut.face_cap >= 0
    ok = face_mask(fill, mesh)
    if ok is not None:
        caps &= ok
    faces = np.flatnonzero(caps)
    spacing = fill.spacing_mm / 25.4 * ctx.dpi
    color = tuple(float(c) for c in rgb(fill.color))
    marks = []
    objects = np.unique(mesh.face_object[faces])
    for k, obj in enumerate(objects.tolist()):
        mine = faces[mesh.face_object[faces] == obj]
        for plane in np.unique(cut.face_cap[mine]).tolist():
            if not faces_viewer(pipe.camera, cut.planes[plane], mesh.diagonal):
                continue                         # seen from behind or edge-on: nothing to hatch
            tri = mine[cut.face_cap[mine] == plane]
            lines = hatch_segments(pipe.camera, mesh.vertices[mesh.faces[tri]], hatch_angles(fill, k), spacing)
            for xy in visible_runs(pipe, lines, cut.planes[plane]):
                marks.append(Mark(xy, np.full(len(xy), fill.thickness), color, 1.0, False, "butt",
                                  "section-hatch", 0))
    pipe.stats.count("section_hatch_lines", len(marks))
    return FillOutput(layers=[Layer(0, "section-hatch", marks, plotter=ctx.plotter)])


def faces_viewer(camera, plane: np.ndarray, diagonal: float) -> bool:
    """The cap of ``plane`` (point, normal) turns its front to the camera, not just its edge."""
    point, normal = plane
    if camera.ortho:
        return float(-camera.forward @ normal) > EDGE_ON
    return float((camera.eye - point) @ normal) > EDGE_ON * diagonal


def hatch_segments(camera, tri: np.ndarray, angle_deg: float, spacing: float) -> np.ndarray:
    """(L, 2, 2) image segments: the hatch lines (direction ``angle_deg`` on the page, lines
    ``spacing`` px apart, one through the image origin) clipped to the union of the triangles
    tri (T, 3, 3) world, as seen by ``camera``."""
    if not len(tri):
        return np.zeros((0, 2, 2))
    xy, _ = camera.project(tri.reshape(-1, 3))
    xy = xy.reshape(-1, 3, 2)
    a = np.radians(angle_deg)
    d = np.array([np.cos(a), -np.sin(a)])      # image y points down
    n = np.array([np.sin(a), np.cos(a)])
    s = xy @ n                                   # (T, 3) offset across the lines
    t = xy @ d                                   # (T, 3) position along them
    k0 = np.ceil(s.min(axis=1) / spacing).astype(np.int64)
    k1 = np.floor(s.max(axis=1) / spacing).astype(np.int64)
    count = np.maximum(k1 - k0 + 1, 0)
    tri_id = np.repeat(np.arange(len(xy)), count)
    k = k0[tri_id] + np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    level = k * spacing
    lo, hi = _clip_to_triangle(s[tri_id], t[tri_id], level)
    keep = hi > lo
    k, lo, hi = k[keep], lo[keep], hi[keep]
    if not len(k):
        return np.zeros((0, 2, 2))
    order = np.lexsort((lo, k))
    k, lo, hi = k[order], lo[order], hi[order]
    # merge the intervals of each line: a new run where the line changes or a gap opens
    reach = _running_max(hi, k)
    new = np.concatenate([[True], (k[1:] != k[:-1]) | (lo[1:] > reach[:-1] + MERGE_PX)])
    start = lo[new]
    end = np.maximum.reduceat(hi, np.flatnonzero(new))
    kk = k[new] * spacing
    p0 = kk[:, None] * n + start[:, None] * d
    p1 = kk[:, None] * n + end[:, None] * d
    return np.stack([p0, p1], axis=1)


def _running_max(values: np.ndarray, group: np.ndarray) -> np.ndarray:
    """(N,) the running maximum of values within runs of equal ``group`` (sorted)."""
    out = values.copy()
    start = np.concatenate([[True], group[1:] != group[:-1]])
    # shift each run above the previous ones so one global accumulate stays within runs
    offset = np.cumsum(start) * (np.abs(values).max() * 4 + 1.0)
    return np.maximum.accumulate(out + offset) - offset


def _clip_to_triangle(s: np.ndarray, t: np.ndarray, level: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the line s = level runs through each triangle, as a range of t: (lo (K,), hi (K,)),
    lo >= hi where it misses. s, t: (K, 3) corner coordinates."""
    lo = np.full(len(s), np.inf)
    hi = np.full(len(s), -np.inf)
    for i in range(3):
        j = (i + 1) % 3
        si, sj, ti, tj = s[:, i], s[:, j], t[:, i], t[:, j]
        cross = (np.minimum(si, sj) <= level) & (level <= np.maximum(si, sj)) & (si != sj)
        u = np.where(cross, (level - si) / np.where(si != sj, sj - si, 1.0), 0.0)
        x = ti + u * (tj - ti)
        lo = np.where(cross, np.minimum(lo, x), lo)
        hi = np.where(cross, np.maximum(hi, x), hi)
    return lo, hi


def _on_plane(camera, xy: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """(N, 3) the points of the plane (point, normal) seen at image points xy (N, 2)."""
    w, h = camera.width, camera.height
    if camera.ortho:
        scale = camera.ortho_height / h
        origin = camera.eye + ((xy[:, 0] - 0.5 * w) * scale)[:, None] * camera.right \
            + ((0.5 * h - xy[:, 1]) * scale)[:, None] * camera.true_up
        d = np.broadcast_to(camera.forward, origin.shape)
    else:
        x = (xy[:, 0] - 0.5 * w) / camera.focal
        y = (0.5 * h - xy[:, 1]) / camera.focal
        d = camera.forward + x[:, None] * camera.right + y[:, None] * camera.true_up
        origin = np.broadcast_to(camera.eye, d.shape)
    p0, nrm = plane
    denom = d @ nrm
    t = ((p0 - origin) @ nrm) / np.where(np.abs(denom) > 1e-300, denom, 1e-300)
    return origin + t[:, None] * d


def _visible(pipe, xy: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """(N,) True where the cap's point seen at xy has no surface in front of it."""
    if not len(xy):
        return np.zeros(0, bool)
    p = _on_plane(pipe.camera, xy, plane)
    own = np.full((len(p), 3), -1, np.int64)    # the cap lies at the point itself: never counted
    return pipe.ray_caster.count_occluders(p, own, pipe.camera, cap=1) == 0


def visible_runs(pipe, segments: np.ndarray, plane: np.ndarray) -> list[np.ndarray]:
    """The visible parts of image segments (L, 2, 2) on the plane, as (2, 2) polylines."""
    if not len(segments):
        return []
    a, b = segments[:, 0], segments[:, 1]
    length = np.hypot(*(b - a).T)
    n = np.maximum(np.ceil(length / STEP_PX).astype(np.int64), 1) + 1     # samples per segment
    seg = np.repeat(np.arange(len(segments)), n)
    first = np.cumsum(n) - n
    u = (np.arange(int(n.sum())) - first[seg]) / (n[seg] - 1)
    pts = a[seg] + u[:, None] * (b - a)[seg]
    vis = _visible(pipe, pts, plane)
    # visibility changes between neighbouring samples of one segment: bisect them
    change = np.flatnonzero((seg[1:] == seg[:-1]) & (vis[1:] != vis[:-1]))
    lo_u, hi_u = u[change].copy(), u[change + 1].copy()
    lo_vis = vis[change]
    s = seg[change]
    for _ in range(BISECT):
        mid = 0.5 * (lo_u + hi_u)
        mv = _visible(pipe, a[s] + mid[:, None] * (b - a)[s], plane)
        same = mv == lo_vis
        lo_u = np.where(same, mid, lo_u)
        hi_u = np.where(same, hi_u, mid)
    cut_u = 0.5 * (lo_u + hi_u)
    out = []
    for i in range(len(segments)):
        sl = slice(first[i], first[i] + n[i])
        v = vis[sl]
        if v.all():
            out.append(segments[i])
            continue
        if not v.any():
            continue
        mine = s == i
        cuts, rising = cut_u[mine], ~lo_vis[mine]
        bounds = np.concatenate([[0.0], cuts, [1.0]])
        state = bool(v[0])
        for j in range(len(bounds) - 1):
            if state and bounds[j + 1] > bounds[j]:
                out.append(np.stack([a[i] + bounds[j] * (b[i] - a[i]), a[i] + bounds[j + 1] * (b[i] - a[i])]))
            if j < len(rising):
                state = bool(rising[j])
    return [p for p in out if np.hypot(*(p[1] - p[0])) > 0.25]
