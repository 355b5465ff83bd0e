"""A cleaned triangle mesh with the topology every feature-line stage needs.

All objects of a file go into one :class:`Mesh` (one BVH, one set of arrays); ``face_object``
keeps them apart. Vertices are welded per object (``mesh/clean``), so objects never share
topology; the per-face and per-edge arrays are made in ``mesh/topology``.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from nprcli import jit
from nprcli.mesh.clean import CleanReport, _clean_object, _repeats
from nprcli.mesh.corners import CornerNormals
from nprcli.mesh.load import RawObject
from nprcli.mesh.topology import (  # noqa: F401  (face_cross, scatter_add, unique_rows: imported from here)
    EdgeTable,
    cos_dihedral,
    edge_table,
    face_cross,
    half_dtype,
    refined_edge_table,
    row_norm,
    scatter_add,
    splice,
    unique_rows,
    unit_normal_columns,
    unit_normals,
    winding_flipped,
)

CARRY_TABLE_FACES = 300_000  # a refinement's edge table is carried over from its parent's from this size,
CARRY_TABLE_CHANGED = 0.001  # when at most this fraction of the faces changed; else it is made again from
                             # scratch, which is faster (7 vs 46 ms at 70k faces; 3.5k of 1.4M faces split:
                             # 3 % faster in all, 2 of 2.5M: 4 % slower)

class _Assembly:
    """Joins cleaned objects into global arrays, filling each object's slice on the threads
    that cleaned it: areas, edge table, winding flips, dihedral cosines. One object's
    arrays are taken as they are. (Face normals and edge faces are made per object for the
    dihedral angles but not kept: most renders need them for a few faces only, see
    ``normals_of`` and ``faces_of_edges``.) An object's table and cross products are let go
    once its slice is filled, unless a copy shares them."""

    def __init__(self, cleaned: list, area_epsilon: float):
        self.cleaned, self.eps = cleaned, area_epsilon
        uses = Counter(id(c.table) for c in cleaned)
        self._shared = {key for key, n in uses.items() if n > 1}
        nv = [len(c.vertices) for c in cleaned]
        nf = [len(c.faces) for c in cleaned]
        ne = [len(c.table.edges) for c in cleaned]
        self.v_off, self.f_off, self.e_off = (np.concatenate([[0], np.cumsum(n)]).astype(int) for n in (nv, nf, ne))
        F, E = self.f_off[-1], self.e_off[-1]
        self.single = len(cleaned) == 1
        if self.single:
            self.faces = cleaned[0].faces
            self.edges, self.face_edges, self.counts, self.halves = cleaned[0].table
        else:
            self.faces = np.empty((F, 3), np.int64)
            self.edges = np.empty((E, 2), np.int64)
            self.face_edges = np.empty((F, 3), np.int64)
            self.counts = np.empty(E, np.int32)
            self.halves = np.empty((E, 2), half_dtype(F))
        self.areas = np.empty(F)
        self.flipped = np.empty(E, bool)
        self.cos = np.empty(E)

    def fill(self, i: int) -> None:
        c = self.cleaned[i]
        f, cross = c.faces, c.cross
        edges, face_edges, counts, halves = c.table
        fs, es = (slice(o[i], o[i + 1]) for o in (self.f_off, self.e_off))
        if not self.single:
            np.add(f, self.v_off[i], out=self.faces[fs])
            np.add(edges, self.v_off[i], out=self.edges[es])
            np.add(face_edges, self.e_off[i], out=self.face_edges[fs])
            self.counts[es] = counts
            out = self.halves[es]
            np.add(halves, 3 * self.f_off[i], out=out)
            out[halves < 0] = -1
        areas = self.areas[fs]
        k = jit.kernels("topology", len(f))
        if k is not None:
            k.areas_flips_dihedral(np.ascontiguousarray(cross), f.reshape(-1), halves, counts, self.eps, areas,
                                   self.flipped[es], self.cos[es])
            self._let_go(i)
            return
        flipped = self._flipped(c)
        self.flipped[es] = flipped
        np.multiply(row_norm(cross), 0.5, out=areas)
        self.cos[es] = cos_dihedral(unit_normal_columns(cross, self.eps), areas <= self.eps, halves, flipped, counts)
        self._let_go(i)

    def _let_go(self, i: int) -> None:
        c = self.cleaned[i]
        if id(c.table) not in self._shared:
            self.cleaned[i] = c._replace(table=None, cross=None, flipped=None)

    @staticmethod
    def _flipped(c) -> np.ndarray:
        """Winding flips (E,) of an object's edges (made while cleaning; shared by its copies)."""
        return c.flipped if c.flipped is not None else winding_flipped(c.faces, c.table.halves)


def _faces_of(halves: np.ndarray) -> np.ndarray:
    """(K, 2) int64 faces of half-edges (K, 2); -1 stays -1 (floor division)."""
    out = halves.astype(np.int64)
    out //= 3
    return out


def crease_cos_limit(angle_deg: float) -> float:
    """Cosine below which a dihedral angle counts as at least ``angle_deg``: inclusive, so a
    12-sided prism's exact 30-degree edges are creases at 30 whatever the rounding."""
    return float(np.cos(np.radians(angle_deg) - 1e-9))


@dataclass
class Assembly:
    """What joining the cleaned objects recorded (None on a mesh made another way):
    vertex_offsets (n_obj + 1,) each object's vertex range; bounds (n_obj, 2, 3) each object's
    box; copy_of (n_obj,) the first object whose cleaned faces each one shares (itself if none)."""

    vertex_offsets: np.ndarray
    bounds: np.ndarray
    copy_of: list[int]


@dataclass
class Derived:
    """View-independent stage results kept on a mesh, shared by every view and frame of it,
    each keyed by the parameters it depends on (the crease angle, the line kinds)."""

    corner_normals: dict = field(default_factory=dict)
    crease_edges: dict = field(default_factory=dict)
    curvature: dict = field(default_factory=dict)
    ridges_valleys: dict = field(default_factory=dict)
    sections: dict = field(default_factory=dict)   # the cut mesh by plane list


@dataclass
class ViewMemo:
    """The last view's per-face and per-corner view tests, (view key, value) or None: stages of
    one view ask for them several times, and a frame sequence keeps only the latest."""

    corner_view_dot: tuple | None = None
    face_front: tuple | None = None


@dataclass
class Mesh:
    """Triangle mesh, float64.

    vertices: (V, 3); faces: (F, 3) int64; face_object: (F,) int32 object index;
    object_names: one name per object; assembly: see :class:`Assembly`; derived and
    view_memo: results kept between stages and views.
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_object: np.ndarray
    object_names: list[str]
    report: CleanReport = field(default_factory=CleanReport)
    assembly: Assembly | None = field(default=None, repr=False)
    derived: Derived = field(default_factory=Derived, repr=False)
    view_memo: ViewMemo = field(default_factory=ViewMemo, repr=False)
    labels: object = field(default=None, repr=False)    # mesh/labels.FaceLabels: materials, groups
    section: object = field(default=None, repr=False)   # mesh/section.SectionCut: planes, cap faces

    def derive(self, vertices: np.ndarray, faces: np.ndarray, parent: np.ndarray,
               face_cap: np.ndarray | None = None, keep: np.ndarray | None = None) -> "Mesh":
        """A mesh made from this one's faces (refined, cut): ``parent`` (F',) is the face of
        this mesh each new face comes from, and gives it its object, material, group and cap
        label (``face_cap`` (F',) overrides the last: the caps a cut adds).

        ``keep`` (F,) bool, for a refinement: ``faces`` starts with ``self.faces[keep]`` in
        their order, and ``vertices`` with this mesh's vertices (same ids, same positions), new
        ones after them. The new mesh's edge table, winding
        flips, face areas and box are then carried over from this one's (where made) and made
        again only around the faces that changed: the same arrays as made from scratch."""
        out = Mesh(vertices, faces, self.face_object[parent], self.object_names, self.report)
        if self.labels is not None:
            out.labels = self.labels.take(parent)
        if self.section is not None:
            out.section = self.section.take(parent, face_cap)
        if keep is not None:
            out._carry_over(self, keep)
        return out

    def _carry_over(self, parent: "Mesh", keep: np.ndarray) -> None:
        """Fill this refinement of ``parent``'s cached arrays from the parent's (see ``derive``)."""
        d, pd = self.__dict__, parent.__dict__
        nk = int(keep.sum())
        new = self.faces[nk:]
        extra = self.vertices[len(parent.vertices):]
        if len(parent.vertices):
            lo, hi = parent.bounds
            if len(extra):
                lo, hi = np.minimum(lo, extra.min(0)), np.maximum(hi, extra.max(0))
            d["bounds"] = np.stack([lo, hi])
        if "_edge_table" in pd and len(self.faces) >= CARRY_TABLE_FACES and \
                len(parent.faces) - nk <= CARRY_TABLE_CHANGED * len(parent.faces):
            table, carried = refined_edge_table(pd["_edge_table"], parent.faces, keep, self.faces, len(self.vertices))
            d["_edge_table"] = table
            if "_winding_flipped" in pd:
                d["_winding_flipped"] = splice(pd["_winding_flipped"], carried.dropped, carried.local,
                                               winding_flipped(self.faces, table.halves[carried.local]))
        if "face_areas" in pd:   # (the cross products are not carried: 60 MB a few stages need)
            removed = np.flatnonzero(~keep)
            areas = np.empty(len(self.faces))
            splice(pd["face_areas"], removed, out=areas[:nk])
            areas[nk:] = 0.5 * row_norm(face_cross(self.vertices, new))
            d["face_areas"] = areas

    @classmethod
    def from_objects(cls, objects: list[RawObject], take: bool = False) -> "Mesh":
        """Clean every object and join them. Objects are processed on two threads (numpy
        releases the GIL in its sorts), and their view-independent per-face and per-edge
        arrays are made there too, straight into the joined arrays. The mesh never shares
        the objects' arrays, unless ``take``: the caller hands them over (a reader's own)."""
        pool = None
        if len(objects) > 1:
            from concurrent.futures import ThreadPoolExecutor
            pool = ThreadPoolExecutor(max_workers=2)
        run = pool.map if pool else map
        try:
            with jit.scene(sum(len(o.faces) for o in objects)):
                return cls._joined(objects, run, take)
        finally:
            if pool:
                pool.shutdown()

    @classmethod
    def _joined(cls, objects: list[RawObject], run, take: bool) -> "Mesh":
        """``from_objects``'s work, ``run`` mapping a function over a list (on two threads)."""
        repeat_of = _repeats(objects)
        firsts = [i for i, j in enumerate(repeat_of) if i == j]
        copied = {j for i, j in enumerate(repeat_of) if i != j}
        cleaned = [None] * len(objects)
        for i, c in zip(firsts, run(lambda i: _clean_object(objects[i], copied=i in copied), firsts)):
            cleaned[i] = c
        others = [i for i, j in enumerate(repeat_of) if i != j]
        for i, c in zip(others, run(lambda i: _clean_object(objects[i], cleaned[repeat_of[i]]), others)):
            cleaned[i] = c
        report = CleanReport()
        for part in (c.report for c in cleaned):
            for name in ("welded", "degenerate_dropped", "near_degenerate_dropped", "sliver_vertices_merged",
                         "t_junctions_split", "duplicate_faces_dropped", "unreferenced_dropped",
                         "faces_reoriented"):
                setattr(report, name, getattr(report, name) + getattr(part, name))
        boxes = np.array([[c.vertices.min(0), c.vertices.max(0)] if len(c.vertices) else
                          [np.full(3, np.inf), np.full(3, -np.inf)] for c in cleaned]).reshape(-1, 2, 3)
        if any(len(c.vertices) for c in cleaned):
            lo, hi = boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)
            diagonal = float(np.linalg.norm(hi - lo)) or 1.0
        else:
            lo = hi = np.zeros(3)
            diagonal = 1.0
        same_faces = [j if cleaned[i].faces is cleaned[j].faces else i for i, j in enumerate(repeat_of)]
        cleaned = [c._replace(welded=None) for c in cleaned]
        joined = _Assembly(cleaned, (diagonal * 1e-12) ** 2)
        list(run(joined.fill, range(len(cleaned))))
        if joined.single:  # the arrays themselves, never the caller's
            o, c = objects[0], cleaned[0]
            vertices = c.vertices.copy() if not take and np.may_share_memory(c.vertices, o.vertices) else c.vertices
            faces = joined.faces.copy() if not take and np.may_share_memory(joined.faces, o.faces) else joined.faces
        else:
            vertices = np.concatenate([c.vertices for c in cleaned]) if cleaned else np.zeros((0, 3))
            faces = joined.faces
        owner = np.repeat(np.arange(len(cleaned), dtype=np.int32), np.diff(joined.f_off))
        mesh = cls(vertices, faces, owner, [o.name for o in objects], report)
        d = mesh.__dict__  # the cached properties, already computed
        d["bounds"] = np.stack([lo, hi])  # zeros when no face is left
        d["face_areas"] = joined.areas
        d["_edge_table"] = EdgeTable(joined.edges, joined.face_edges, joined.counts, joined.halves)
        d["_winding_flipped"], d["edge_cos_dihedral"] = joined.flipped, joined.cos
        # objects whose cleaned faces are another's (copies): their view-independent results
        # can start from that object's (see intersections.self_intersections)
        mesh.assembly = Assembly(joined.v_off, boxes, same_faces)
        report.zero_area = int((mesh.face_areas <= mesh.area_epsilon).sum())
        if any(o.labels for o in objects):
            from nprcli.mesh.labels import recover
            mesh.labels = recover(objects, mesh)   # materials and groups, face by face
        return mesh

    # --- scale -------------------------------------------------------------------------
    @cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner."""
        return np.stack([self.vertices.min(0), self.vertices.max(0)])

    @cached_property
    def diagonal(self) -> float:
        return float(np.linalg.norm(self.bounds[1] - self.bounds[0])) or 1.0

    @property
    def area_epsilon(self) -> float:
        return (self.diagonal * 1e-12) ** 2

    # --- per face ------------------------------------------------------------------------
    @cached_property
    def _face_cross(self) -> np.ndarray:
        return face_cross(self.vertices, self.faces)

    @cached_property
    def face_areas(self) -> np.ndarray:
        return 0.5 * row_norm(self._face_cross)

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(F, 3) unit normals; zero rows for zero-area faces (never NaN)."""
        return unit_normals(self._face_cross, self.area_epsilon)

    def normals_of(self, faces: np.ndarray) -> np.ndarray:
        """(K, 3) unit normals of the given faces (the same bits as ``face_normals[faces]``),
        without making every face's when they are not made yet."""
        made = self.__dict__.get("face_normals")   # one look: another thread may release it
        if made is not None:
            return made[faces]
        return unit_normals(face_cross(self.vertices, self.faces[faces]), self.area_epsilon)

    @cached_property
    def face_centers(self) -> np.ndarray:
        return self.vertices[self.faces].mean(axis=1)

    # --- edges ---------------------------------------------------------------------------
    @cached_property
    def _edge_table(self) -> EdgeTable:
        """Edges, face edges, counts and half-edges (see ``topology.EdgeTable``). Meshes from
        from_objects have it already, made per object on the cleaning threads, and refined
        ones carry theirs over (``derive``)."""
        return edge_table(self.faces, len(self.vertices))

    @property
    def edges(self) -> np.ndarray:
        """(E, 2) vertex ids, sorted within each row."""
        return self._edge_table[0]

    @property
    def face_edges(self) -> np.ndarray:
        """(F, 3) edge id of face edge k = (faces[:, k], faces[:, k+1])."""
        return self._edge_table[1]

    @property
    def edge_face_count(self) -> np.ndarray:
        return self._edge_table[2]

    @cached_property
    def edge_faces(self) -> np.ndarray:
        """(E, 2) int64 first two adjacent faces; -1 where the edge has one face."""
        return _faces_of(self._edge_table[3])

    @property
    def edge_halfedges(self) -> np.ndarray:
        """(E, 2) half-edge ids 3*face + k of the first two faces (-1: none), int32 (see
        ``topology.EdgeTable``); face edge k runs from corner k to corner k+1."""
        return self._edge_table[3]

    def faces_of_edges(self, edges: np.ndarray) -> np.ndarray:
        """(K, 2) ``edge_faces[edges]``, without making every edge's when not made yet."""
        if "edge_faces" in self.__dict__:
            return self.edge_faces[edges]
        return _faces_of(self.edge_halfedges[edges])

    @cached_property
    def boundary_edges(self) -> np.ndarray:
        return np.flatnonzero(self.edge_face_count == 1)

    @cached_property
    def nonmanifold_edges(self) -> np.ndarray:
        return np.flatnonzero(self.edge_face_count > 2)

    @cached_property
    def edge_cos_dihedral(self) -> np.ndarray:
        """(E,) cosine of the angle between the two face normals (1 = flat); 1 for boundary
        edges. Where both faces traverse the edge the same way (a winding flip, which looks
        like a 180-degree fold) the sign is turned around."""
        return cos_dihedral(self.face_normals, self.face_areas <= self.area_epsilon, self.edge_halfedges,
                            self._winding_flipped, self.edge_face_count)

    @cached_property
    def _winding_flipped(self) -> np.ndarray:
        """(E,) True where the two faces traverse the shared edge in the same direction."""
        return winding_flipped(self.faces, self.edge_halfedges)

    def crease_edges(self, angle_deg: float, contrast: float = 0.0) -> np.ndarray:
        """Ids of two-face edges whose dihedral angle exceeds ``angle_deg``.

        With ``contrast`` > 0 an edge must also be that many times sharper than every
        non-crease edge of its two faces: a CAD crease stands out from flat neighbours, while a
        scan's noise bends its neighbours almost as much. Only the candidates' faces are looked
        at, so a smooth dense mesh costs one comparison per edge.
        """
        cos = self.edge_cos_dihedral
        cand = np.flatnonzero(cos < crease_cos_limit(angle_deg))
        if contrast <= 0 or not len(cand):
            return cand
        around = self.calm_angle(cand, angle_deg)
        return cand[np.arccos(np.clip(cos[cand], -1.0, 1.0)) >= contrast * around]

    def calm_angle(self, edges: np.ndarray, angle_deg: float) -> np.ndarray:
        """(K,) radians: the sharpest edge below ``angle_deg`` of the faces on either side of
        each edge. 0 means both faces are flat to their neighbours but across sharp edges (a
        CAD part's planar faces); a scan's faces always bend a little."""
        cos = self.edge_cos_dihedral
        limit = crease_cos_limit(angle_deg)

        def calm(faces: np.ndarray) -> np.ndarray:  # sharpest non-candidate edge of each face
            c = cos[self.face_edges[faces]]
            return np.arccos(np.clip(np.where(c < limit, 1.0, c), -1.0, 1.0)).max(axis=1)

        ef = self.faces_of_edges(edges)
        f0, f1 = ef[:, 0], ef[:, 1]
        return np.maximum(calm(f0), np.where(f1 >= 0, calm(np.maximum(f1, 0)), 0.0))

    # the arrays release_caches drops: all remade on demand from vertices and faces
    RELEASABLE = ("_edge_table", "edge_faces", "boundary_edges", "nonmanifold_edges", "edge_cos_dihedral",
                  "_winding_flipped", "_face_cross", "face_normals", "face_centers")

    def release_caches(self, keep: tuple[str, ...] = ()) -> int:
        """Drop the cached topology, per-face arrays, kept corner normals and view tests
        (``RELEASABLE`` but ``keep``, ``derived.corner_normals``, ``view_memo``): for a mesh
        whose last view has its refined copy. Anything asked for again is remade, never wrong.
        Returns the bytes let go."""
        freed = 0
        for name in self.RELEASABLE:
            if name in keep:
                continue
            value = self.__dict__.pop(name, None)
            freed += sum(a.nbytes for a in (value if isinstance(value, tuple) else (value,))
                         if isinstance(a, np.ndarray))
        for cn in self.derived.corner_normals.values():
            freed += sum(a.nbytes for a in (cn.table, cn.label, cn.vertex)
                         if isinstance(a, np.ndarray) and a is not self.faces)
        self.derived.corner_normals.clear()
        self.view_memo.corner_view_dot = self.view_memo.face_front = None
        return freed

    # --- normals -------------------------------------------------------------------------
    def corner_normals(self, split_edges: np.ndarray | None = None) -> CornerNormals:
        """Unit normal at each face corner (indexes like an (F, 3, 3) array).

        Area-weighted vertex normals, but not averaged across ``split_edges`` (crease edge ids),
        boundary or non-manifold edges, so a CAD part's flat faces keep flat normals.
        """
        nf = len(self.faces)
        k = jit.kernels("topology", nf)
        fc = self.__dict__.get("_face_cross")  # area-weighted normals; made here, not kept, if not made yet
        if fc is None and k is None:
            fc = face_cross(self.vertices, self.faces)
        if split_edges is None or not len(split_edges):  # one group per vertex
            n_v = len(self.vertices)
            label, vertex = self.faces, np.arange(n_v)
            if k is not None:
                sums = k.vertex_sums(self.vertices, self.faces)
            else:
                sums = np.empty((n_v, 3))
                for c in range(3):
                    sums[:, c] = sum(np.bincount(self.faces[:, j], weights=fc[:, c], minlength=n_v) for j in range(3))
        else:
            smooth = self.edge_face_count == 2
            smooth[split_edges] = False
            flat_label = self._corner_groups(np.flatnonzero(smooth))
            label = flat_label.reshape(nf, 3)
            n_groups = int(flat_label.max()) + 1
            if k is not None:
                sums, vertex = k.group_sums(self.vertices, self.faces, flat_label, n_groups)
            else:
                sums = np.empty((n_groups, 3))
                for c in range(3):  # scatter_add of the cross products repeated per corner, a column at a time
                    sums[:, c] = np.bincount(flat_label, weights=np.repeat(fc[:, c], 3), minlength=n_groups)
                vertex = np.zeros(n_groups, np.int64)
                vertex[flat_label] = self.faces.reshape(-1)
        del fc
        length = row_norm(sums)
        ok = length > 0
        table = np.divide(sums, length[:, None], out=sums, where=ok[:, None])  # the sums are this call's
        table[~ok] = 0.0
        if not ok.all():  # groups with no area (all faces degenerate): some face's normal, else +z
            bad = np.flatnonzero(~ok)
            some_face = np.zeros(len(table), np.int64)
            some_face[label.reshape(-1)] = np.repeat(np.arange(nf), 3)
            fallback = self.face_normals[some_face[bad]]
            fallback[np.abs(fallback).sum(1) == 0] = (0.0, 0.0, 1.0)
            table[bad] = fallback
        return CornerNormals(table, label, vertex, per_vertex=label is self.faces)

    def _corner_groups(self, smooth_edges: np.ndarray) -> np.ndarray:
        """(3F,) labels of the corners: corners of one vertex joined across smooth edges share a
        label, numbered in the order of each group's first corner.

        Most vertices have only smooth, consistently oriented edges around them. There the
        corners form closed fans, and "the next corner around the vertex" (across the corner's
        outgoing edge) is a permutation whose cycles are the groups: each cycle's smallest corner
        comes from pointer doubling in log2(valence) rounds, a bow-tie vertex's two fans apart.
        The few corners of vertices on a crease, a boundary, a non-manifold or flipped edge go
        through a union-find over their joins alone (``_joined_groups``).
        """
        nf = len(self.faces)
        n = 3 * nf
        dtype = half_dtype(nf)
        flat = self.faces.reshape(-1)
        k = jit.kernels("topology", nf)
        if k is not None:
            return k.corner_groups(flat, self.edge_halfedges, np.asarray(smooth_edges, np.int64))
        corner = np.arange(n, dtype=dtype)
        after = corner + np.tile(np.array([1, 1, -2], dtype), nf)  # the next half-edge in its face
        h = self.edge_halfedges[smooth_edges]
        h0, h1 = h[:, 0].astype(dtype), h[:, 1].astype(dtype)
        del h
        same_dir = flat[h0] == flat[h1]
        # consistently oriented smooth edges: twin halves; every other half-edge marks both its ends
        twin = np.full(n, -1, dtype)
        if same_dir.any():
            keep = ~same_dir
            twin[h0[keep]], twin[h1[keep]] = h1[keep], h0[keep]
            del keep
        else:
            twin[h0], twin[h1] = h1, h0
        bad = np.flatnonzero(twin < 0)
        special = np.zeros(len(self.vertices), bool)
        special[flat[bad]] = True
        special[flat[after[bad]]] = True
        del bad
        members = np.flatnonzero(special[flat]).astype(dtype)
        # closed fans: succ(c) = the corner at the same vertex in the face across c's outgoing edge
        np.maximum(twin, 0, out=twin)
        succ = after[twin]
        del twin
        succ[members] = members
        root = corner.copy()
        valence = int(np.bincount(flat).max()) if n else 0
        reach = 1
        while reach < valence:  # root[c] = min over 2^r successors, r = rounds so far
            np.minimum(root, root[succ], out=root)
            succ = succ[succ]
            reach *= 2
        del succ
        # the rest: union-find over the joins at special vertices
        ends = self.edges[smooth_edges]
        near = np.flatnonzero(special[ends[:, 0]] | special[ends[:, 1]])  # edges with a join to make
        del ends
        h0, h1, same_dir = h0[near], h1[near], same_dir[near]
        nxt0, nxt1 = after[h0], after[h1]
        a = np.concatenate([h0, nxt0])  # the joins at both ends of each edge
        b = np.concatenate([np.where(same_dir, h1, nxt1), np.where(same_dir, nxt1, h1)])
        del h0, h1, nxt0, nxt1, same_dir, after
        at = special[flat[a]]
        a, b = a[at], b[at]
        root[members] = _joined_groups(members, a, b)
        # every root is a group's smallest corner: number the roots in ascending order
        rank = np.cumsum(root == corner, dtype=dtype)
        rank -= 1
        return rank[root]

    # --- summaries -----------------------------------------------------------------------
    def component_count(self) -> int:
        """Connected components through shared edges (uses scipy; for ``npr info``)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        e = self.edges
        n = len(self.vertices)
        graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
        _, labels = connected_components(graph, directed=False)
        return int(len(np.unique(labels[np.unique(self.faces)])))


def _joined_groups(members: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(M,) the smallest member joined to each of ``members`` (sorted corner ids) through the
    pairs (a[i], b[i]) of members: hook-and-jump union-find, O(log) rounds over M entries."""
    if len(members) == 0:
        return members
    ia, ib = np.searchsorted(members, a), np.searchsorted(members, b)
    label = np.arange(len(members), dtype=members.dtype)
    while True:
        la, lb = label[ia], label[ib]
        m = np.minimum(la, lb)
        new = label.copy()
        np.minimum.at(new, la, m)
        np.minimum.at(new, lb, m)
        new = new[new]
        new = new[new]
        if np.array_equal(new, label):
            break
        label = new
    return members[label[label]]
