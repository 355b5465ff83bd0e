"""Section planes: the model cut by half-spaces and closed again by cap faces.

A plane is a point and a normal; everything on the side the normal points to is removed. Per
plane, every face is kept, dropped, or clipped (Sutherland–Hodgman on the triangle: one new
vertex per crossed edge, shared by both faces of the edge, so the cut surface stays conforming).
Vertices within SNAP_RELATIVE of the diagonal from the plane are moved onto it, so no sliver
thinner than that is ever made. The cut's outline is the set of edges on the plane that only
one kept face has; chained, they are closed loops where the object is closed and open chains
where it is open. The closed loops of an object are nested (even depth: outer boundary,
odd: hole) and triangulated into cap faces (mesh/triangulate) on the loops' own vertices, with
the normal along the plane's: the part is a closed solid again, and the caps hide what is
behind them like any surface. An open object (a scan with holes, a sheet) is capped only where
its surface nearly encloses the region (its winding number there, see ``_enclosed``): a
bunny's body is, a sheet or a short tube is not. A second plane cuts the caps of the first
like any face.

The cut mesh records its planes and each face's cap label (:class:`SectionCut`); the outline
is recovered on any mesh derived from it (refined near contours) by :func:`section_edges`:
edges between faces of different cap labels, and open edges lying on a plane.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from nprcli.errors import NprError
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.triangulate import point_in_ring, signed_area, triangulate

SNAP_RELATIVE = 1e-9       # vertices this close to a plane (x the diagonal) are moved onto it
ON_PLANE_RELATIVE = 1e-7   # an open edge is on a plane when both ends are this close (x the diagonal)
INSIDE_RELATIVE = 1e-4     # the winding number of an open part is taken this far (x the diagonal) inside a cap
ENCLOSED = 0.5             # an open part's cut region is capped where its winding number exceeds this


def parse_planes(values, where: str = "--section") -> np.ndarray:
    """(P, 2, 3) planes (point, unit normal) from rows of six numbers X, Y, Z, NX, NY, NZ."""
    out = []
    for row in values or ():
        a = np.asarray(row, np.float64).reshape(-1)
        if a.shape != (6,) or not np.all(np.isfinite(a)):
            raise NprError(f"{where}: expected X,Y,Z,NX,NY,NZ (six finite numbers), got {list(row)}")
        length = float(np.linalg.norm(a[3:]))
        if length == 0:
            raise NprError(f"{where}: the plane normal must not be zero")
        out.append([a[:3], a[3:] / length])
    return np.array(out, np.float64).reshape(-1, 2, 3)


def sectioned(mesh: Mesh, sections, stats=None) -> Mesh:
    """``mesh`` cut by ``sections`` (rows X, Y, Z, NX, NY, NZ; none: ``mesh`` itself). The cut
    is kept on the mesh for the same planes (a frame sequence, many views of one model) and
    timed as the stage ``section``."""
    planes = parse_planes(sections, "sections")
    if not len(planes):
        return mesh
    kept, key = mesh.derived.sections, planes.tobytes()
    if key not in kept:
        kept.clear()                              # one plane set at a time
        if stats is None:
            kept[key] = cut_mesh(mesh, planes)
        else:
            with stats.stage("section"):
                kept[key] = cut_mesh(mesh, planes)
    out = kept[key]
    if stats is not None:
        cut = out.section
        stats.count("section_loops", cut.loops_closed)
        stats.count("section_open_chains", cut.loops_open)
        stats.count("section_cap_faces", int((cut.face_cap >= 0).sum()))
    if len(out.faces) == 0:
        raise NprError("sections: the planes remove the whole model (the normal points to the side removed)")
    return out


@dataclass
class SectionCut:
    """What cutting recorded: planes (P, 2, 3) point and unit normal; face_cap (F,) int32 the
    plane whose cap each face is (-1: a face of the model); loops_closed, loops_open: outline
    loops and open chains made; caps_forced: ears the cap triangulation had to force (a
    self-touching outline)."""

    planes: np.ndarray
    face_cap: np.ndarray
    loops_closed: int = 0
    loops_open: int = 0
    caps_forced: int = 0

    def take(self, parent: np.ndarray, face_cap: np.ndarray | None = None) -> "SectionCut":
        return replace(self, face_cap=self.face_cap[parent] if face_cap is None else face_cap)


def cut_mesh(mesh: Mesh, planes: np.ndarray) -> Mesh:
    """``mesh`` cut by every plane (P, 2, 3) in turn, capped where its objects are closed."""
    planes = np.asarray(planes, np.float64).reshape(-1, 2, 3)
    if not len(planes):
        return mesh
    before = mesh.section
    offset = 0 if before is None else len(before.planes)
    closed = _closed_objects(mesh)
    v, f = mesh.vertices, mesh.faces
    parent = np.arange(len(f))
    cap = np.full(len(f), -1, np.int32) if before is None else before.face_cap.copy()
    snap = SNAP_RELATIVE * mesh.diagonal
    n_closed = n_open = forced = 0
    for k, (point, normal) in enumerate(planes):
        v, f, parent, cap, cut = _clip(v, f, parent, cap, point, normal, snap)
        cut_obj = mesh.face_object[parent[cut[:, 2]]]
        caps, cap_parent = [], []
        for o in np.unique(cut_obj):
            mine = cut[cut_obj == o]
            chains = _chains(mine[:, :2])
            loops = [c for c, is_loop in chains if is_loop]
            n_closed += len(loops)
            n_open += len(chains) - len(loops)
            if not loops:
                continue
            regions, bad = _caps(v, loops, point, normal)
            forced += bad
            if not closed[o]:       # an open object: only regions its surface nearly encloses
                regions = [t for t in regions if _enclosed(mesh, o, v[t], normal)]
            tris = np.concatenate(regions) if regions else np.zeros((0, 3), np.int64)
            caps.append(tris)
            cap_parent.append(np.full(len(tris), parent[mine[0, 2]]))   # its labels: a cut face's
        if caps:
            n_caps = sum(len(t) for t in caps)
            f = np.concatenate([f] + caps)
            parent = np.concatenate([parent] + cap_parent)
            cap = np.concatenate([cap, np.full(n_caps, offset + k, np.int32)])
    v, f = _drop_unused(v, f)
    out = Mesh(v, f, mesh.face_object[parent], mesh.object_names, mesh.report)
    if mesh.labels is not None:
        out.labels = mesh.labels.take(parent)
    all_planes = planes if before is None else np.concatenate([before.planes, planes])
    out.section = SectionCut(all_planes, cap, n_closed, n_open, forced)
    return out


def _closed_objects(mesh: Mesh) -> np.ndarray:
    """(n_obj,) True for objects without open edges (only those get caps)."""
    closed = np.ones(len(mesh.object_names), bool)
    b = mesh.boundary_edges
    if len(b):
        closed[mesh.face_object[mesh.faces_of_edges(b)[:, 0]]] = False
    return closed


def _drop_unused(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    used = np.zeros(len(v), bool)
    used[f.reshape(-1)] = True
    if used.all():
        return v, f
    return v[used], (np.cumsum(used) - 1)[f]


# ------------------------------------------------------------------------- clipping ---

def _clip(v, f, parent, cap, point, normal, snap):
    """One plane: (vertices, faces, parent, cap, cut half-edges (K, 3) rows (a, b, face) in the
    direction their kept face runs them)."""
    d = (v - point) @ normal
    near = np.abs(d) <= snap
    if near.any():
        v = v.copy()
        v[near] -= d[near, None] * normal          # onto the plane
        d = np.where(near, 0.0, d)
    s = np.sign(d)[f].astype(np.int8)             # (F, 3)
    neg, pos = (s < 0).any(axis=1), (s > 0).any(axis=1)
    whole = neg & ~pos
    mixed = np.flatnonzero(neg & pos)
    # one new vertex per crossed edge, computed from its lower vertex id (both faces agree)
    fm, sm = f[mixed], s[mixed]
    ends = [(fm[:, k], fm[:, (k + 1) % 3]) for k in range(3)]
    crossed = [sm[:, k] * sm[:, (k + 1) % 3] < 0 for k in range(3)]
    lo = np.concatenate([np.minimum(a, b)[c] for (a, b), c in zip(ends, crossed)])
    hi = np.concatenate([np.maximum(a, b)[c] for (a, b), c in zip(ends, crossed)])
    key = lo * len(v) + hi
    uniq, first, inv = np.unique(key, return_index=True, return_inverse=True)
    a, b = lo[first], hi[first]
    t = d[a] / (d[a] - d[b])
    new_v = v[a] + t[:, None] * (v[b] - v[a])
    new_v -= ((new_v - point) @ normal)[:, None] * normal
    new_id = len(v) + inv.reshape(-1)
    slots = np.full((len(mixed), 6), -1, np.int64)
    at = 0
    for k in range(3):
        slots[:, 2 * k] = np.where(sm[:, k] <= 0, fm[:, k], -1)
        c = crossed[k]
        n = int(c.sum())
        slots[np.flatnonzero(c), 2 * k + 1] = new_id[at:at + n]
        at += n
    order = np.argsort(slots < 0, axis=1, kind="stable")
    poly = np.take_along_axis(slots, order, axis=1)   # the clipped polygon, 3 or 4 corners
    four = poly[:, 3] >= 0
    tris = [poly[:, [0, 1, 2]], poly[four][:, [0, 2, 3]]]
    tri_parent = [mixed, mixed[four]]
    keep = np.flatnonzero(whole)
    faces = np.concatenate([f[keep]] + tris)
    par = np.concatenate([parent[keep]] + [parent[p] for p in tri_parent])
    cp = np.concatenate([cap[keep]] + [cap[p] for p in tri_parent])
    vertices = np.vstack([v, new_v])
    on = np.concatenate([d == 0, np.ones(len(new_v), bool)])
    return vertices, faces, par, cp, _cut_half_edges(faces, on)


def _cut_half_edges(faces: np.ndarray, on: np.ndarray) -> np.ndarray:
    """(K, 3) rows (a, b, face): face edges a -> b on the plane that no other face has."""
    rows = []
    for k in range(3):
        a, b = faces[:, k], faces[:, (k + 1) % 3]
        sel = np.flatnonzero(on[a] & on[b])
        rows.append(np.stack([a[sel], b[sel], sel], axis=1))
    h = np.concatenate(rows)
    if not len(h):
        return h.reshape(0, 3)
    und = np.sort(h[:, :2], axis=1)
    _, inv, count = np.unique(und, axis=0, return_inverse=True, return_counts=True)
    return h[count[inv.reshape(-1)] == 1]


def _chains(edges: np.ndarray) -> list[tuple[np.ndarray, bool]]:
    """Chain (K, 2) directed edges into [(vertex ids, closed)]: loops without the repeated
    start, open chains from end to end. Where more than two edges meet, an edge leaving in its
    own direction is preferred (the loops of a consistently wound mesh stay apart)."""
    at: dict[int, list[int]] = {}
    for i, (a, b) in enumerate(edges.tolist()):
        at.setdefault(a, []).append(i)
        at.setdefault(b, []).append(i)
    used = np.zeros(len(edges), bool)
    e = edges.tolist()

    def walk(start_vertex: int, first: int) -> list[int]:
        path, x, i = [start_vertex], start_vertex, first
        while i >= 0:
            used[i] = True
            x = e[i][1] if e[i][0] == x else e[i][0]
            path.append(x)
            options = [j for j in at[x] if not used[j]]
            forward = [j for j in options if e[j][0] == x]
            i = (forward or options or [-1])[0]
        return path

    out = []
    ends = sorted(x for x, ids in at.items() if len(ids) % 2 == 1)
    for x in ends:                                   # open chains first, from their ends
        for i in at[x]:
            if not used[i]:
                p = walk(x, i)
                out.append((np.array(p, np.int64), False))
    for i in range(len(e)):
        if not used[i]:
            p = walk(e[i][0], i)
            closed = p[0] == p[-1] and len(p) > 3
            out.append((np.array(p[:-1] if closed else p, np.int64), closed))
    return out


# ----------------------------------------------------------------------------- caps ---

def plane_basis(normal: np.ndarray) -> np.ndarray:
    """(2, 3) unit u, v in the plane with u x v = normal."""
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    u = np.cross(helper, normal)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(normal, u)])


def _caps(v: np.ndarray, loops: list[np.ndarray], point, normal) -> tuple[list[np.ndarray], int]:
    """Cap triangles over the closed loops of one object, wound along ``normal``: one (T, 3)
    array per region (an outer loop and its holes); and the number of forced ears."""
    basis = plane_basis(normal)
    rings = [(v[lp] - point) @ basis.T for lp in loops]
    area = np.array([signed_area(r) for r in rings])
    probe = np.array([0.5 * (r[0] + r[1]) for r in rings])
    n = len(rings)
    inside = np.zeros((n, n), bool)                  # inside[i, j]: loop i lies in loop j
    for j, r in enumerate(rings):
        inside[:, j] = point_in_ring(probe, r)
        inside[j, j] = False
    depth = inside.sum(axis=1)
    outer = [i for i in range(n) if depth[i] % 2 == 0 and abs(area[i]) > 0]
    holes: dict[int, list[int]] = {i: [] for i in outer}
    for i in range(n):
        if depth[i] % 2 == 1:
            around = [j for j in outer if inside[i, j] and depth[j] == depth[i] - 1]
            if around:
                holes[min(around, key=lambda j: abs(area[j]))].append(i)
    tris, forced = [], 0
    for i in outer:
        ids = [loops[i] if area[i] > 0 else loops[i][::-1]]
        pts = [rings[i] if area[i] > 0 else rings[i][::-1]]
        for h in holes[i]:
            ids.append(loops[h] if area[h] < 0 else loops[h][::-1])
            pts.append(rings[h] if area[h] < 0 else rings[h][::-1])
        t, bad = triangulate(pts[0], pts[1:])
        forced += bad
        if len(t):
            tris.append(np.concatenate(ids)[t])
    return tris, forced


def _enclosed(mesh: Mesh, obj: int, tri: np.ndarray, normal: np.ndarray) -> bool:
    """Whether the uncut object ``obj`` nearly encloses the cap region with triangles tri
    (T, 3, 3): its generalized winding number (Jacobson et al. 2013) just inside the region's
    largest triangle is above ENCLOSED in magnitude. A scan with a few holes is ~1 there; a
    sheet, or a short open tube across its axis, is well below."""
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    p = tri[int(np.argmax(area))].mean(axis=0) - INSIDE_RELATIVE * mesh.diagonal * normal
    f = mesh.faces[mesh.face_object == obj]
    a, b, c = (mesh.vertices[f[:, k]] - p for k in range(3))
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", b, c) * la \
        + np.einsum("ij,ij->i", c, a) * lb
    w = np.arctan2(num, den).sum() / (2 * np.pi)         # sum of solid angles / (4 pi)
    return abs(w) > ENCLOSED


# ------------------------------------------------------------------------- outlines ---

def section_edges(mesh: Mesh) -> np.ndarray:
    """Ids of the edges of ``mesh`` that outline a cut: between faces of different cap labels
    (a cap and the cut faces, or two caps), and open edges on a plane (a cut through an open
    part, whose loop gets no cap)."""
    cut = mesh.section
    if cut is None or not len(cut.planes):
        return np.zeros(0, np.int64)
    cap = cut.face_cap
    ef = mesh.edge_faces
    two = ef[:, 1] >= 0
    c0 = cap[ef[:, 0]]
    c1 = np.where(two, cap[np.maximum(ef[:, 1], 0)], -1)
    between = two & (c0 != c1)
    open_ids = np.flatnonzero(~two)
    if len(open_ids):
        tol = ON_PLANE_RELATIVE * mesh.diagonal
        p = mesh.vertices[mesh.edges[open_ids]]                      # (B, 2, 3)
        d = np.abs(np.einsum("bkj,pj->bkp", p, cut.planes[:, 1]) - np.einsum("pj,pj->p", cut.planes[:, 0],
                                                                            cut.planes[:, 1]))
        on = (d <= tol).all(axis=1).any(axis=1)
        between[open_ids[on]] = True
    return np.flatnonzero(between)
