"""Exact hidden lines of a flat-faced triangle mesh, and a two-way comparison with a drawing.

On a flat-faced solid every line of a correct drawing is a mesh edge: a crease (the angle between
the two face normals at least 30 degrees), a boundary edge (one face), or a silhouette edge (one
face toward the viewer, the other away). Coplanar triangulation diagonals are not lines. Each
feature edge is sampled densely (at most 0.2 px apart in the image); one ray per sample goes from
the sample toward the viewer and is tested against every triangle (Moller-Trumbore, vectorized
over samples x triangles). A sample is visible when nothing is hit, ignoring the faces that contain
its edge and hits closer than ``eps`` times the scene diagonal (the sample's own surface).

The camera follows the conventions of ``npr render`` (written down here from its ``--help`` and
documentation, not imported): pixels with the origin at the top-left corner and y down, the image
centre at (W/2, H/2); ``--fov`` is the vertical field of view, focal length = (H/2)/tan(fov/2);
camera frame right = forward x up, true up = right x forward. With ``--ortho`` and an explicit
``--eye`` the image height in world units is 2 max(max|y_c|, max|x_c| H/W) / (1 - 2 margin) over
the mesh vertices in the camera frame centred at the target.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

CREASE_DEG = 30.0
ANGLE_TOL_DEG = 1e-6          # an edge at 30 - 1e-6 degrees still counts (the 12-gon prism's sides)
SAMPLE_PX = 0.2               # image spacing of the oracle's samples (<= 0.25 px)
MATCH_PX = 1.0                # both comparisons: within 1 px


def _unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


@dataclass
class View:
    """A camera as given on the command line."""

    name: str
    eye: tuple
    target: tuple
    fov: float = 30.0
    ortho: bool = False
    up: tuple = (0.0, 1.0, 0.0)

    def cli_args(self) -> list:
        fmt = lambda v: ",".join(repr(float(x)) for x in v)  # noqa: E731
        args = [f"--eye={fmt(self.eye)}", f"--target={fmt(self.target)}", f"--up={fmt(self.up)}",
                "--fov", repr(float(self.fov))]
        return args + (["--ortho"] if self.ortho else [])


class Projector:
    """World -> pixel projection of a :class:`View` on a W x H image (see the module docstring)."""

    def __init__(self, view: View, width: int, height: int, vertices: np.ndarray, margin: float = 0.05):
        self.view, self.width, self.height = view, width, height
        self.eye = np.asarray(view.eye, np.float64)
        self.target = np.asarray(view.target, np.float64)
        self.forward = _unit(self.target - self.eye)
        self.right = _unit(np.cross(self.forward, np.asarray(view.up, np.float64)))
        self.true_up = np.cross(self.right, self.forward)
        self.rot = np.stack([self.right, self.true_up, self.forward])
        self.ortho = view.ortho
        if self.ortho:
            c = (np.asarray(vertices, np.float64) - self.target) @ self.rot.T
            half = max(np.abs(c[:, 1]).max(), np.abs(c[:, 0]).max() * height / width) / (1 - 2 * margin)
            self.scale = height / (2 * half)
        else:
            self.scale = 0.5 * height / np.tan(np.radians(view.fov) / 2)

    def camera(self, p):
        return (np.asarray(p, np.float64) - self.eye) @ self.rot.T

    def project(self, p):
        """(..., 3) -> (..., 2) pixels, (...,) depth along the view direction."""
        c = self.camera(p)
        z = c[..., 2]
        s = self.scale if self.ortho else self.scale / z
        return np.stack([0.5 * self.width + c[..., 0] * s, 0.5 * self.height - c[..., 1] * s], -1), z

    def toward_viewer(self, p):
        """Unit directions (N, 3) from points toward the viewer and the distance to the eye
        (infinite for orthographic: everything in front of the sample counts)."""
        p = np.asarray(p, np.float64)
        if self.ortho:
            return np.broadcast_to(-self.forward, p.shape).copy(), np.full(len(p), np.inf)
        d = self.eye - p
        dist = np.linalg.norm(d, axis=1)
        return d / dist[:, None], dist

    def facing(self, normals, points):
        """> 0 where the face (normal, a point of it) turns toward the viewer."""
        if self.ortho:
            return normals @ -self.forward
        return np.einsum("ij,ij->i", normals, self.eye - points)

    def inside(self, px):
        return (px[:, 0] >= 0) & (px[:, 0] <= self.width) & (px[:, 1] >= 0) & (px[:, 1] <= self.height)


# --------------------------------------------------------------------------- mesh edges


def face_normals(v, f):
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def edge_faces(f):
    """Unique undirected edges (E, 2) and their faces (E, 2), -1 where an edge has one face.
    Raises on non-manifold edges (none of the test solids has one)."""
    half = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    face = np.tile(np.arange(len(f)), 3)
    key = np.sort(half, axis=1)
    edges, inv, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    if count.max() > 2:
        raise ValueError("non-manifold edge")
    order = np.argsort(inv, kind="stable")
    ef = np.full((len(edges), 2), -1, np.int64)
    starts = np.searchsorted(inv[order], np.arange(len(edges)))
    ef[:, 0] = face[order][starts]
    two = count == 2
    ef[two, 1] = face[order][starts[two] + 1]
    return edges, ef


def dihedral_deg(v, f, edges, ef):
    """Angle between the two face normals at each edge (nan at boundary edges), computed with
    atan2 so that it is accurate near 0 and near 30 degrees."""
    n = face_normals(v, f)
    ang = np.full(len(edges), np.nan)
    two = ef[:, 1] >= 0
    a, b = n[ef[two, 0]], n[ef[two, 1]]
    ang[two] = np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b)))
    return ang


@dataclass
class FeatureEdges:
    edges: np.ndarray        # (K, 2) vertex indices
    faces: np.ndarray        # (K, 2) face indices, -1 for none
    kind: np.ndarray         # (K,) "crease" / "boundary" / "silhouette" (the first that applies)


def feature_edges(v, f, proj: Projector) -> FeatureEdges:
    edges, ef = edge_faces(f)
    ang = dihedral_deg(v, f, edges, ef)
    n = face_normals(v, f)
    front = proj.facing(n, v[f[:, 0]]) > 0
    two = ef[:, 1] >= 0
    boundary = ~two
    crease = two & (np.nan_to_num(ang, nan=0.0) >= CREASE_DEG - ANGLE_TOL_DEG)
    silhouette = np.zeros(len(edges), bool)
    silhouette[two] = front[ef[two, 0]] != front[ef[two, 1]]
    keep = crease | boundary | silhouette
    kind = np.where(silhouette, "silhouette", np.where(boundary, "boundary", "crease"))
    return FeatureEdges(edges[keep], ef[keep], kind[keep])


def is_flat_faced(v, f, coplanar_deg=1e-3) -> bool:
    """True when every drawn line of the mesh would be a mesh edge: each interior edge is either
    coplanar (a triangulation diagonal) or a crease, so no region is smooth-shaded."""
    try:
        edges, ef = edge_faces(f)
    except ValueError:
        return False
    ang = dihedral_deg(v, f, edges, ef)
    ang = ang[~np.isnan(ang)]
    return bool(np.all((ang <= coplanar_deg) | (ang >= CREASE_DEG - ANGLE_TOL_DEG)))


# --------------------------------------------------------------------------- rays


def occluded(origins, dirs, tmax, tri, t_min, exclude, chunk=2048, bary_tol=1e-9):
    """(N,) bool: does the ray origin + t dir, t_min < t < tmax, hit any triangle (T, 3, 3) other
    than the (up to two) faces ``exclude`` (N, 2, -1 = none)? Moller-Trumbore, vectorized."""
    v0 = tri[:, 0]
    e1, e2 = tri[:, 1] - v0, tri[:, 2] - v0
    scale = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    ids = np.arange(len(tri))
    out = np.zeros(len(origins), bool)
    for s in range(0, len(origins), chunk):
        o = origins[s:s + chunk, None, :]
        d = dirs[s:s + chunk, None, :]
        p = np.cross(d, e2[None])
        det = np.einsum("ntk,tk->nt", p, e1)
        ok = np.abs(det) > 1e-12 * scale[None]         # a ray in the triangle's plane does not hit it
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        sv = o - v0[None]
        u = np.einsum("ntk,ntk->nt", sv, p) * inv
        q = np.cross(sv, e1[None])
        w = np.einsum("ntk,ntk->nt", np.broadcast_to(d, q.shape), q) * inv
        t = np.einsum("ntk,tk->nt", q, e2) * inv
        hit = ok & (u >= -bary_tol) & (w >= -bary_tol) & (u + w <= 1 + bary_tol)
        hit &= (t > t_min) & (t < tmax[s:s + chunk, None])
        ex = exclude[s:s + chunk]
        hit &= (ids[None] != ex[:, :1]) & (ids[None] != ex[:, 1:2])
        out[s:s + chunk] = hit.any(1)
    return out


@dataclass
class OracleLines:
    """Samples of every feature edge: pixels (N, 2), visible (N,), in_image (N,), weight (N,)
    (image length each sample stands for), edge (N,) index into ``features``, 3D points (N, 3)."""

    features: FeatureEdges
    px: np.ndarray
    visible: np.ndarray
    in_image: np.ndarray
    weight: np.ndarray
    edge: np.ndarray
    points: np.ndarray
    depth: np.ndarray

    def visible_segments(self):
        """Image segments (a (M, 2), b (M, 2)) between consecutive visible samples of one edge,
        plus zero-length segments for isolated visible samples."""
        same = self.edge[1:] == self.edge[:-1]
        both = same & self.visible[1:] & self.visible[:-1]
        a, b = self.px[:-1][both], self.px[1:][both]
        lone = self.visible.copy()
        lone[1:] &= ~both
        lone[:-1] &= ~both
        return np.concatenate([a, self.px[lone]]), np.concatenate([b, self.px[lone]])


def oracle_lines(v, f, proj: Projector, eps=1e-6) -> OracleLines:
    v, f = np.asarray(v, np.float64), np.asarray(f, np.int64)
    fe = feature_edges(v, f, proj)
    pa, za = proj.project(v[fe.edges[:, 0]])
    pb, zb = proj.project(v[fe.edges[:, 1]])
    if not proj.ortho and (min(za.min(), zb.min()) <= 0):
        raise ValueError("geometry behind the eye: choose another view")
    length = np.linalg.norm(pb - pa, axis=1)
    # under perspective the image speed along a segment varies by at most zmax / zmin
    stretch = 1.0 if proj.ortho else np.maximum(za, zb) / np.minimum(za, zb)
    counts = np.maximum(2, np.ceil(length * stretch / SAMPLE_PX).astype(int) + 1)
    edge = np.repeat(np.arange(len(fe.edges)), counts)
    starts = np.cumsum(counts) - counts
    s = (np.arange(counts.sum()) - np.repeat(starts, counts)) / np.repeat(counts - 1, counts)
    pts = v[fe.edges[edge, 0]] * (1 - s)[:, None] + v[fe.edges[edge, 1]] * s[:, None]
    px, depth = proj.project(pts)
    gap = np.linalg.norm(np.diff(px, axis=0), axis=1)
    gap[edge[1:] != edge[:-1]] = 0.0
    assert gap.max() <= SAMPLE_PX * 1.0001 + 1e-9, gap.max()
    weight = 0.5 * (np.r_[gap, 0.0] + np.r_[0.0, gap])
    diag = float(np.linalg.norm(v.max(0) - v.min(0)))
    dirs, tmax = proj.toward_viewer(pts)
    tri = v[f]
    hidden = occluded(pts, dirs, tmax, tri, eps * diag, fe.faces[edge])
    return OracleLines(fe, px, ~hidden, proj.inside(px), weight, edge, pts, depth)


# --------------------------------------------------------------------------- comparison


def polyline_segments(strokes):
    """Image segments (a (M, 2), b (M, 2)) and the stroke index of each, from JSON strokes."""
    a, b, sid = [], [], []
    for k, st in enumerate(strokes):
        p = np.asarray(st["points"], np.float64).reshape(-1, 2)
        if st.get("closed") and len(p) > 2 and not np.array_equal(p[0], p[-1]):
            p = np.concatenate([p, p[:1]])
        if len(p) == 1:
            p = np.concatenate([p, p])
        a.append(p[:-1])
        b.append(p[1:])
        sid.append(np.full(len(p) - 1, k))
    if not a:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, int)
    return np.concatenate(a), np.concatenate(b), np.concatenate(sid)


def densify(a, b, step=SAMPLE_PX):
    """Points at most ``step`` apart along segments, with the length each stands for, and the
    segment index of each point."""
    seg = np.linalg.norm(b - a, axis=1)
    n = np.maximum(1, np.ceil(seg / step).astype(int))
    idx = np.repeat(np.arange(len(a)), n)
    starts = np.cumsum(n) - n
    s = (np.arange(n.sum()) - np.repeat(starts, n) + 0.5) / np.repeat(n, n)   # piece midpoints
    pts = a[idx] + (b[idx] - a[idx]) * s[:, None]
    return pts, (seg / n)[idx], idx


def distance_to_segments(p, a, b, radius):
    """(N,) distance from each point to the nearest segment, exact point-to-segment distances for
    the segments that can be within ``radius`` (np.inf where none is)."""
    out = np.full(len(p), np.inf)
    if len(p) == 0 or len(a) == 0:
        return out
    piece = 1.0  # cut segments into pieces of at most 1 px, indexed by their midpoints
    seg = np.linalg.norm(b - a, axis=1)
    n = np.maximum(1, np.ceil(seg / piece).astype(int))
    idx = np.repeat(np.arange(len(a)), n)
    starts = np.cumsum(n) - n
    k = np.arange(n.sum()) - np.repeat(starts, n)
    nn = np.repeat(n, n)
    pa = a[idx] + (b[idx] - a[idx]) * (k / nn)[:, None]
    pb = a[idx] + (b[idx] - a[idx]) * ((k + 1) / nn)[:, None]
    mid = 0.5 * (pa + pb)
    pairs = cKDTree(p).sparse_distance_matrix(cKDTree(mid), radius + 0.5 * piece + 1e-9, output_type="ndarray")
    if len(pairs) == 0:
        return out
    i, j = pairs["i"], pairs["j"]
    d = pb[j] - pa[j]
    dd = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", p[i] - pa[j], d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    dist = np.linalg.norm(p[i] - (pa[j] + d * t[:, None]), axis=1)
    np.minimum.at(out, i, dist)
    return out


@dataclass
class Comparison:
    precision: float
    recall: float
    npr_length: float          # px of visible strokes inside the image
    oracle_length: float       # px of oracle-visible feature edges inside the image
    extra: list = field(default_factory=list)    # npr visible but not near an oracle-visible edge
    missed: list = field(default_factory=list)   # oracle visible but not near an npr visible stroke

    def report(self) -> str:
        lines = [f"precision {self.precision:.4f}  recall {self.recall:.4f}  "
                 f"(npr visible {self.npr_length:.1f} px, oracle visible {self.oracle_length:.1f} px)"]
        if self.extra:
            lines.append("npr draws as visible, oracle says hidden or no edge (length px, stroke type, from -> to):")
            lines += [f"  {x}" for x in self.extra]
        if self.missed:
            lines.append("oracle visible, npr draws nothing visible there (length px, edge kind, from -> to):")
            lines += [f"  {x}" for x in self.missed]
        return "\n".join(lines)


def _runs(mask, group):
    """(start, stop) of the maximal runs of True in ``mask`` with one ``group`` value each."""
    idx = np.flatnonzero(mask)
    if len(idx) == 0:
        return []
    brk = np.flatnonzero((np.diff(idx) != 1) | (group[idx[1:]] != group[idx[:-1]]))
    return list(zip(np.r_[idx[0], idx[brk + 1]], np.r_[idx[brk] + 1, idx[-1] + 1]))


def compare(strokes, oracle: OracleLines, proj: Projector, radius=MATCH_PX, max_listed=8) -> Comparison:
    """Two-way comparison of npr's visible strokes (qi 0) with the oracle's visible edges."""
    vis = [s for s in strokes if s.get("qi") == 0]
    a, b, sid = polyline_segments(vis)
    # precision: npr's visible length near an oracle-visible edge
    pts, w, seg_of = densify(a, b)
    if len(pts):
        keep = proj.inside(pts)
        pts, w, seg_of = pts[keep], w[keep], seg_of[keep]
    oa, ob = oracle.visible_segments()
    d_npr = distance_to_segments(pts, oa, ob, radius)
    good_npr = d_npr <= radius
    npr_len = float(w.sum())
    precision = float(w[good_npr].sum() / npr_len) if npr_len > 0 else 1.0
    # recall: oracle-visible length near an npr visible stroke
    sel = oracle.visible & oracle.in_image
    d_or = distance_to_segments(oracle.px[sel], a, b, radius)
    wo = oracle.weight[sel]
    good_or = d_or <= radius
    or_len = float(wo.sum())
    recall = float(wo[good_or].sum() / or_len) if or_len > 0 else 1.0

    extra = []
    if len(pts):
        stroke_of = sid[seg_of]
        for s0, s1 in _runs(~good_npr, stroke_of):
            extra.append((float(w[s0:s1].sum()), vis[stroke_of[s0]]["type"], pts[s0].round(1).tolist(),
                          pts[s1 - 1].round(1).tolist()))
    missed = []
    opx, oedge = oracle.px[sel], oracle.edge[sel]
    for s0, s1 in _runs(~good_or, oedge):
        missed.append((float(wo[s0:s1].sum()), str(oracle.features.kind[oedge[s0]]), opx[s0].round(1).tolist(),
                       opx[s1 - 1].round(1).tolist()))
    extra = [f"{L:7.1f}  {t:10s} {p} -> {q}" for L, t, p, q in sorted(extra, reverse=True)[:max_listed] if L >= 0.5]
    missed = [f"{L:7.1f}  {t:10s} {p} -> {q}" for L, t, p, q in sorted(missed, reverse=True)[:max_listed] if L >= 0.5]
    return Comparison(precision, recall, npr_len, or_len, extra, missed)
