"""Flat-faced test solids in numpy: closed triangle meshes wound counter-clockwise seen from outside.

A :class:`Solid` is one or more named parts (written as separate ``o`` groups in the OBJ). Quads
are split into two triangles; ``diag`` picks the diagonal, and the builders vary it so that both
choices occur. Every builder is checked by :func:`check_closed_outward`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Solid:
    """parts: [(object name, vertices (V, 3) float, faces (F, 3) int, 0-based into that part)].
    big_face: (point, unit outward normal) of a large flat face, for grazing views."""

    name: str
    parts: list
    big_face: tuple
    closed: bool = True
    notes: str = ""
    grazing_az: float | None = None   # where around the big face's normal a grazing eye goes

    def merged(self):
        """(vertices (V, 3), faces (F, 3)) of all parts, vertex indices offset per part (parts never
        share vertices, exactly as separate ``o`` groups in an OBJ)."""
        vs, fs, base = [], [], 0
        for _, v, f in self.parts:
            vs.append(np.asarray(v, np.float64))
            fs.append(np.asarray(f, np.int64) + base)
            base += len(v)
        return np.concatenate(vs), np.concatenate(fs)

    @property
    def bounds(self):
        v, _ = self.merged()
        return v.min(0), v.max(0)

    @property
    def centre(self):
        lo, hi = self.bounds
        return 0.5 * (lo + hi)

    @property
    def radius(self):
        lo, hi = self.bounds
        return 0.5 * float(np.linalg.norm(hi - lo))


# --------------------------------------------------------------------------- triangulation


def quad(a, b, c, d, diag=0):
    """Two triangles of the quad a b c d (counter-clockwise seen from outside); diag 0 splits
    along a-c, diag 1 along b-d."""
    return [(a, b, c), (a, c, d)] if diag == 0 else [(a, b, d), (b, c, d)]


def _cross2(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def ear_clip(poly: np.ndarray, start: int = 0) -> list:
    """Triangles (index triples, counter-clockwise) of a simple counter-clockwise polygon (n, 2).
    ``start`` rotates where the clipping begins, which changes the diagonals chosen."""
    n = len(poly)
    idx = [(start + k) % n for k in range(n)]
    tris = []
    while len(idx) > 3:
        m = len(idx)
        for k in range(m):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % m]
            p0, p1, p2 = poly[i0], poly[i1], poly[i2]
            if _cross2(p0, p1, p2) <= 1e-12:
                continue  # reflex or collinear corner: not an ear
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                q = poly[j]
                c0, c1, c2 = _cross2(p0, p1, q), _cross2(p1, p2, q), _cross2(p2, p0, q)
                strictly_in = c0 > 1e-12 and c1 > 1e-12 and c2 > 1e-12
                on_diagonal = abs(c2) <= 1e-12 and np.dot(q - p2, q - p0) < 0
                if strictly_in or on_diagonal:
                    inside = True
                    break
            if not inside:
                tris.append((i0, i1, i2))
                del idx[k]
                break
        else:
            raise ValueError("ear clipping failed: polygon not simple or not counter-clockwise")
    tris.append(tuple(idx))
    return tris


def polygon_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


# --------------------------------------------------------------------------- builders


def prism_mesh(poly, height, e1, e2, origin=(0.0, 0.0, 0.0), cap_start=(0, 0), diag_of=lambda i: i % 2):
    """Extrude the simple counter-clockwise polygon ``poly`` (n, 2), given in the (e1, e2) plane,
    by ``height`` along e3 = e1 x e2. Returns (vertices (2n, 3), faces)."""
    poly = np.asarray(poly, np.float64)
    assert polygon_area(poly) > 0, "polygon must be counter-clockwise"
    e1, e2 = np.asarray(e1, np.float64), np.asarray(e2, np.float64)
    e3 = np.cross(e1, e2)
    o = np.asarray(origin, np.float64)
    n = len(poly)
    bottom = o + poly[:, :1] * e1 + poly[:, 1:] * e2
    top = bottom + height * e3
    v = np.concatenate([bottom, top])
    faces = []
    faces += [(n + a, n + b, n + c) for a, b, c in ear_clip(poly, cap_start[1])]          # top: +e3
    faces += [(c, b, a) for a, b, c in ear_clip(poly, cap_start[0])]                       # bottom: -e3
    for i in range(n):
        j = (i + 1) % n
        faces += quad(i, j, n + j, n + i, diag_of(i))
    return v, np.array(faces, np.int64)


def box_mesh(lo, hi, diags=(0, 1, 1, 0, 1, 0)):
    """Axis-aligned box; ``diags``: the diagonal of each of the six quads."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
    quads = [(0, 3, 2, 1),   # z0, normal -z
             (4, 5, 6, 7),   # z1, +z
             (0, 1, 5, 4),   # y0, -y
             (3, 7, 6, 2),   # y1, +y
             (0, 4, 7, 3),   # x0, -x
             (1, 2, 6, 5)]   # x1, +x
    faces = []
    for q, d in zip(quads, diags):
        faces += quad(*q, diag=d)
    return v, np.array(faces, np.int64)


def tetrahedron_mesh():
    v = np.array([[0.0, 0.0, 0.0], [1.3, 0.1, 0.15], [0.45, 1.2, 0.05], [0.5, 0.35, 1.15]])
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    return v, f


def frame_mesh(outer=(2.0, 1.6), hole=((0.55, 0.4), (1.5, 1.25)), depth=0.5):
    """A rectangular frame (genus 1) in the xy plane from z = 0 to z = depth: the outer rectangle
    [0, W] x [0, H] with the rectangular hole [hx0, hx1] x [hy0, hy1] through it."""
    w, h = outer
    (hx0, hy0), (hx1, hy1) = hole
    o2 = np.array([[0, 0], [w, 0], [w, h], [0, h]], float)
    i2 = np.array([[hx0, hy0], [hx1, hy0], [hx1, hy1], [hx0, hy1]], float)
    ring = np.concatenate([o2, i2])                    # 0..3 outer, 4..7 inner
    back = np.c_[ring, np.zeros(8)]
    front = np.c_[ring, np.full(8, depth)]
    v = np.concatenate([back, front])                  # back 0..7, front 8..15
    faces = []
    for i in range(4):
        j = (i + 1) % 4
        # front face (+z): ring quad between outer edge i and inner edge i
        faces += quad(8 + i, 8 + j, 8 + 4 + j, 8 + 4 + i, diag=i % 2)
        # back face (-z): the same quad reversed
        faces += quad(4 + i, 4 + j, j, i, diag=(i + 1) % 2)
        # outer wall, normal away from the frame
        faces += quad(i, j, 8 + j, 8 + i, diag=(i // 2) % 2)
        # hole wall, normal into the hole
        faces += quad(4 + j, 4 + i, 12 + i, 12 + j, diag=(i + 1) // 2 % 2)
    return v, np.array(faces, np.int64)


def regular_polygon(n, r=1.0, phase=0.0):
    a = phase + 2 * np.pi * np.arange(n) / n
    return np.c_[r * np.cos(a), r * np.sin(a)]


def l_profile():
    return np.array([[0, 0], [1.6, 0], [1.6, 0.5], [0.55, 0.5], [0.55, 1.3], [0, 1.3]], float)


def stairs_profile(steps, run=0.45, rise=0.35):
    """Staircase side profile in (x, y), counter-clockwise: the floor from the origin to the right,
    up the tall back wall, then down the steps leftwards (treads at rise, 2 rise, ...)."""
    pts = [(0.0, 0.0), (steps * run, 0.0)]
    for k in range(steps, 0, -1):
        pts.append((k * run, k * rise))
        pts.append(((k - 1) * run, k * rise))
    return np.array(pts, float)


def rotation(axis, deg):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    a = np.radians(deg)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * (k @ k)


def transformed(solid: Solid, rot, shift=(0.0, 0.0, 0.0), name=None) -> Solid:
    rot, shift = np.asarray(rot, float), np.asarray(shift, float)
    parts = [(n, np.asarray(v) @ rot.T + shift, f) for n, v, f in solid.parts]
    p, nrm = solid.big_face
    return Solid(name or solid.name + "-rot", parts, (np.asarray(p) @ rot.T + shift, np.asarray(nrm) @ rot.T),
                 solid.closed, solid.notes, solid.grazing_az)


def _prism_solid(name, poly, height, e1, e2, big_face, **kw):
    v, f = prism_mesh(poly, height, e1, e2, **kw)
    return Solid(name, [(name, v, f)], big_face)


def build_solids() -> dict:
    """Every test solid, by name."""
    out = {}
    v, f = box_mesh((0, 0, 0), (1, 1, 1))
    out["cube"] = Solid("cube", [("cube", v, f)], ((0.5, 1.0, 0.5), (0.0, 1.0, 0.0)))
    v, f = tetrahedron_mesh()
    n = np.cross(v[2] - v[1], v[3] - v[1])
    out["tetrahedron"] = Solid("tetrahedron", [("tetrahedron", v, f)], (v[1:].mean(0), n / np.linalg.norm(n)))
    # prisms: regular n-gon in the (z, x) plane, extruded along +y; the 12-gon's side edges have a
    # dihedral (normal) angle of exactly 360/12 = 30 degrees, the crease threshold itself
    for k in range(5, 13):
        poly = regular_polygon(k, 1.0, phase=0.1 * k)
        out[f"prism{k}"] = _prism_solid(f"prism{k}", poly, 1.1, (0, 0, 1), (1, 0, 0),
                                        ((0.0, 1.1, 0.0), (0.0, 1.0, 0.0)),
                                        cap_start=(k % 3, (k + 1) % 4), diag_of=lambda i, k=k: (i + k) % 2)
    # L-block: L profile in (x, y), extruded along +z
    out["lblock"] = _prism_solid("lblock", l_profile(), 0.9, (1, 0, 0), (0, 1, 0),
                                 ((0.8, 0.25, 0.9), (0.0, 0.0, 1.0)), cap_start=(2, 4))
    # stairs: staircase profile in (x, y), extruded along +z; the big face is the side wall
    for steps in (3, 4):
        prof = stairs_profile(steps)
        out[f"stairs{steps}"] = _prism_solid(f"stairs{steps}", prof, 1.2, (1, 0, 0), (0, 1, 0),
                                             ((0.3 * steps, 0.4, 1.2), (0.0, 0.0, 1.0)),
                                             cap_start=(1, steps), diag_of=lambda i: (i // 2) % 2)
    v, f = frame_mesh()
    out["frame"] = Solid("frame", [("frame", v, f)], ((1.0, 0.8, 0.5), (0.0, 0.0, 1.0)),
                         notes="genus 1: a rectangular hole through a slab")
    # two separate boxes: a cube in front of a wider, thick box that it partly hides from the +z
    # side (seen from -z, the back box hides the cube)
    va, fa = box_mesh((0, 0, 0), (1, 1, 1), diags=(1, 0, 0, 1, 0, 1))
    vb, fb = box_mesh((-0.8, -0.4, -1.3), (1.9, 1.7, -0.5))
    out["twoboxes"] = Solid("twoboxes", [("front_box", va, fa), ("back_box", vb, fb)],
                            ((0.55, 1.7, -0.9), (0.0, 1.0, 0.0)), grazing_az=-60.0)
    # a box standing on a plate: the box's bottom face lies in the plate's top face (coplanar contact)
    vp, fp = box_mesh((-1.0, -0.15, -1.2), (1.6, 0.0, 1.3), diags=(0, 0, 1, 1, 0, 1))
    vq, fq = box_mesh((-0.4, 0.0, -0.5), (0.7, 0.9, 0.45))
    out["boxonplate"] = Solid("boxonplate", [("plate", vp, fp), ("box", vq, fq)],
                              ((0.3, 0.0, 0.05), (0.0, 1.0, 0.0)))
    # rotated, non-axis-aligned variants
    out["cube-rot"] = transformed(out["cube"], rotation((1.0, 2.0, 0.5), 37.0), (0.2, -0.1, 0.3))
    out["lblock-rot"] = transformed(out["lblock"], rotation((-0.3, 1.0, 0.8), 58.0))
    out["stairs4-rot"] = transformed(out["stairs4"], rotation((0.2, 1.0, -0.1), -41.0))
    out["frame-rot"] = transformed(out["frame"], rotation((1.0, 0.4, -0.6), 33.0))
    out["prism7-rot"] = transformed(out["prism7"], rotation((0.9, 0.1, 0.4), 71.0))
    out["twoboxes-rot"] = transformed(out["twoboxes"], rotation((0.1, 1.0, 0.3), -24.0))
    for s in out.values():
        check_closed_outward(s)
    return out


# --------------------------------------------------------------------------- checks and files


def signed_volume(v, f) -> float:
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def check_closed_outward(solid: Solid):
    """Every part closed and consistently wound (each directed edge once, its reverse once) with a
    positive volume (outward normals); no degenerate triangles."""
    for name, v, f in solid.parts:
        v, f = np.asarray(v, float), np.asarray(f)
        area2 = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
        assert area2.min() > 1e-9, f"{solid.name}/{name}: degenerate triangle"
        directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        keys = {tuple(e) for e in directed.tolist()}
        assert len(keys) == len(directed), f"{solid.name}/{name}: a directed edge is used twice"
        if solid.closed:
            assert all((b, a) in keys for a, b in keys), f"{solid.name}/{name}: not closed"
            assert signed_volume(v, f) > 0, f"{solid.name}/{name}: inward wound"


def write_obj(path: Path, solid: Solid) -> Path:
    """One ``o`` group per part, 1-based vertex indices counted over the whole file."""
    lines, base = [f"# {solid.name}"], 0
    for name, v, f in solid.parts:
        lines.append(f"o {name}")
        lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(v, np.float64).tolist()]
        lines += [f"f {a + 1 + base} {b + 1 + base} {c + 1 + base}" for a, b, c in np.asarray(f).tolist()]
        base += len(v)
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


def read_obj(path: Path):
    """Vertices (V, 3) and triangles (F, 3) of an OBJ (polygons fanned; ``v/vt/vn`` and negative
    indices understood). Only what the shared-model check needs."""
    verts, faces = [], []
    with open(path, "r", errors="replace") as fh:
        for line in fh:
            if line.startswith("v "):
                verts.append([float(t) for t in line.split()[1:4]])
            elif line.startswith("f "):
                idx = []
                for tok in line.split()[1:]:
                    i = int(tok.split("/")[0])
                    idx.append(i - 1 if i > 0 else len(verts) + i)
                faces += [(idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1)]
    return np.array(verts, np.float64).reshape(-1, 3), np.array(faces, np.int64).reshape(-1, 3)
