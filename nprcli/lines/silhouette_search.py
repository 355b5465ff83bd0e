"""Randomized silhouette search (Markosian et al. 1997) with temporal coherence.

Instead of testing every mesh edge for a front/back change, test a random sample of them,
chosen with probability growing with the dihedral angle (sharp edges are silhouettes far more
often than flat ones), then follow every silhouette edge found. The search floods across faces
from the faces of the edges found: a face taken in is compared with its three neighbours (one
front/back test per edge), and a neighbour is taken in when

- the edge between them is a silhouette edge, or touches a silhouette vertex: the faces around
  a silhouette vertex are turned through until the loop's next edge turns up, so a loop is
  followed from any one of its edges;
- the neighbour can hold a silhouette edge at all: a face whose |cos(normal, view)| is under
  the largest chord |n_f - n_g| to its neighbours' normals (a view-independent bound, made once
  per mesh). Silhouette edges need |n_f·v̂| + |n_g·v̂| <= |n_f - n_g|, so this is where the small
  loops of scans (a face or two flipped against their neighbours) sit: the band where the
  surface grazes the view, as wide as the mesh is rough there. On a smooth mesh it is a thin
  strip along the loops; on a noisy scan it is wider.

For frame sequences the previous frame's silhouette edges are tested first and those still
silhouettes seed the flood, beside a new random sample that catches loops that appear.

Cost: what depends on the mesh alone (face neighbours, winding flips, the band bound, the
sampling distribution) is made once per mesh in :class:`SearchMesh`. Which faces a frame has
evaluated and taken in is kept in stamp arrays (a frame number per face, never cleared or
reallocated), so a frame's work grows with the silhouette, its band and the sample, not with
the mesh.

Every front/back test is counted once per edge in ``edges_tested``; ``faces_evaluated`` counts
the faces whose facing was computed, with the same arithmetic as the exhaustive test
(``features.face_front``), so every edge reported is an exhaustive silhouette edge too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nprcli.camera import Camera
from nprcli.mesh.mesh import Mesh

DEFAULT_FRACTION = 0.02
SEARCH_MIN_FACES = 200_000   # "auto" searches meshes this big (below, numpy's per-round overhead loses) ...
SEARCH_MAX_BAND = 0.05       # ... whose expected band is at most this share of the faces (see search_pays)
WEIGHT_POWER = 2.0
COHERENT_FRACTION = 1.0  # of the random fraction, sampled again each later frame
BAND = 1.0               # the band takes faces with |cos| under BAND x their chord bound
_TOP = np.iinfo(np.int32).max


@dataclass
class SearchResult:
    edges: np.ndarray            # sorted silhouette edge ids found
    edges_tested: int
    seeds: int = 0               # silhouette edges found by sampling / seeding, before the flood
    sampled: int = 0             # edges drawn at random
    faces_evaluated: int = 0     # faces whose facing was computed


def dihedral_weights(mesh: Mesh) -> np.ndarray:
    """Sampling weight per edge: its dihedral angle (radians) to WEIGHT_POWER plus a floor so
    flat regions are still sampled; edges without exactly two faces weigh nothing (never
    silhouettes)."""
    ang = np.arccos(np.clip(mesh.edge_cos_dihedral, -1.0, 1.0))
    w = np.nan_to_num(ang, nan=0.0) ** WEIGHT_POWER
    w += 0.05 * (float(w.mean()) + 1e-12)
    w[mesh.edge_face_count != 2] = 0.0
    return w


class SearchMesh:
    """What the search reads of one mesh, made once and shared by every frame.

    Faces are indexed 0..F-1 plus a sentinel F (no face: facing 0, never taken in).
    neighbours (F, 3) int32: the face across face edge k (faces[:, k], faces[:, k+1]), F where
    that edge does not have exactly two faces; flip (F, 3) int8: -1 where the two faces run the
    edge the same way (their facing signs compare turned around); face_edges (F, 3) int32;
    bound (F + 1,) float32: the largest chord |n_f - n_g| to a neighbour; edge_faces (E, 2)
    int32 (F for no second face); corners, corners_next (F, 3) int32: the face's vertices and
    the next ones round it (face edge k runs from corners[:, k] to corners_next[:, k]);
    first_corner (F, 3), normals (F, 3): the facing test's inputs; cdf (E,) cumulative sampling
    weight."""

    def __init__(self, mesh: Mesh, weights: np.ndarray | None = None):
        self.mesh = mesh
        n_f = self.n_faces = len(mesh.faces)
        two = mesh.edge_face_count == 2
        ef = np.array(mesh.edge_faces, dtype=np.int32)
        ef[~two, 1] = n_f
        self.edge_faces = ef
        self.flipped = np.asarray(mesh._winding_flipped, bool)
        fe = np.ascontiguousarray(mesh.face_edges, dtype=np.int32)
        self.face_edges = fe
        nb = ef[fe, 0]                                               # (F, 3): the face across
        mine = nb == np.arange(n_f, dtype=np.int32)[:, None]
        nb[mine] = ef[fe[mine], 1]
        nb[~two[fe]] = n_f                   # none past boundary and non-manifold edges
        self.neighbours = nb
        self.flip = (1 - 2 * self.flipped.astype(np.int8))[fe]
        # |n_f - n_g| = sqrt(2 - 2 cos) (cos turned around across a winding flip)
        chord = np.sqrt(np.maximum(2.0 - 2.0 * mesh.edge_cos_dihedral, 0.0)).astype(np.float32)
        chord[~two] = 0.0
        self.bound = np.append(chord[fe].max(axis=1), np.float32(0.0))
        self.corners = np.ascontiguousarray(mesh.faces, dtype=np.int32)
        self.corners_next = self.corners[:, [1, 2, 0]]
        self.first_corner = mesh.vertices[mesh.faces[:, 0]]          # (F, 3): the facing test's point
        # made once and kept on the mesh (the stages after the search gather from it too): a
        # mesh whose normals are not made would compute them again for every subset asked
        self.normals = mesh.face_normals
        w = dihedral_weights(mesh) if weights is None else np.asarray(weights, np.float64)
        self.cdf = np.cumsum(w)
        self.sampleable = int((w > 0).sum())

    def sample(self, k: int, rng: np.random.Generator) -> np.ndarray:
        """About ``k`` edge ids drawn with probability proportional to their weight, ascending
        (with replacement: a repeat is tested once)."""
        k = min(k, self.sampleable)
        if k <= 0 or self.cdf[-1] <= 0:
            return np.zeros(0, np.int32)
        u = np.sort(rng.random(k)) * self.cdf[-1]
        return np.minimum(np.searchsorted(self.cdf, u, side="right"), len(self.cdf) - 1).astype(np.int32)


def _dedupe(ids: np.ndarray, scratch: np.ndarray) -> np.ndarray:
    """``ids`` with repeats dropped, in O(len) through a scratch array indexed by id that is
    written before it is read (so never cleared)."""
    r = np.arange(len(ids), dtype=np.int32)
    scratch[ids] = r
    return ids[scratch[ids] == r]


class _Stamps:
    """A search's per-face, per-edge and per-vertex state over one mesh, allocated once: an
    entry is valid for frame t only where its stamp says t."""

    def __init__(self, sm: SearchMesh):
        n = sm.n_faces + 1
        self.frame = 0
        self.round = 0
        self.evaluated = np.zeros(n, np.int32)    # t: sign and inband hold frame t's facing
        self.taken = np.zeros(n, np.int32)        # flood round that took the face in
        self.sign = np.zeros(n, np.int8)
        self.inband = np.zeros(n, bool)           # |n·v| / |v| under the band bound
        self.face_scratch = np.zeros(n, np.int32)
        self.tested = np.zeros(len(sm.edge_faces), np.int32)
        self.edge_scratch = np.zeros(len(sm.edge_faces), np.int32)
        self.on_loop = np.zeros(len(sm.mesh.vertices), np.int32)  # t: end of a silhouette edge


class _Frame:
    """One frame's search: facing computed once per face, explicit edge tests (sample,
    previous frame) and the flood."""

    def __init__(self, sm: SearchMesh, st: _Stamps, camera: Camera, band: float):
        self.m, self.s, self.camera = sm, st, camera
        st.frame += 1
        self.t = st.frame
        self.first_round = st.round + 1
        st.evaluated[-1] = self.t          # the sentinel is always "evaluated" (sign 0)
        st.taken[-1] = _TOP                # ... and never taken in
        self.band = band
        self.count = 0
        self.faces_evaluated = 0
        self.found: list[np.ndarray] = []
        self.explicit: list[np.ndarray] = []

    def evaluate(self, faces: np.ndarray) -> None:
        """Facing sign (and whether the face is in the band) of the faces not evaluated yet
        this frame."""
        s = self.s
        need = faces[s.evaluated[faces] != self.t]
        if len(need) == 0:
            return
        need = _dedupe(need, s.face_scratch)
        s.evaluated[need] = self.t
        p = self.m.first_corner[need]
        dot = self.camera.view_dot(self.m.normals[need], p)
        s.sign[need] = np.sign(dot)
        if self.band > 0:   # |dot| / |v| < band x bound, squared (no root)
            lim = self.m.bound[need] * np.float32(self.band)
            lim = lim.astype(np.float64) ** 2
            if not self.camera.ortho:
                v = self.camera.eye - p
                lim *= np.einsum("ij,ij->i", v, v)
            s.inband[need] = dot * dot < lim
        self.faces_evaluated += len(need)

    def test(self, edges: np.ndarray) -> np.ndarray:
        """Test the untested among ``edges`` (ids); returns the silhouette edges among them."""
        s, m, t = self.s, self.m, self.t
        e = edges[s.tested[edges] != t]
        if len(e) == 0:
            return e
        e = _dedupe(e, s.edge_scratch)
        s.tested[e] = t
        self.count += len(e)
        self.explicit.append(e)
        f = m.edge_faces[e]
        self.evaluate(f.reshape(-1))
        sg = s.sign[f]
        prod = sg[:, 0] * sg[:, 1]
        out = e[np.where(m.flipped[e], -prod, prod) < 0]
        if len(out):
            self.found.append(out)
        return out

    def flood(self, seeds: np.ndarray) -> None:
        """Take in the faces of the silhouette edges ``seeds`` and spread (see the module
        notes), one ring of faces per round."""
        s, m, t = self.s, self.m, self.t
        pad = m.n_faces
        front = m.edge_faces[seeds].reshape(-1)
        front = front[s.taken[front] < self.first_round]
        front = _dedupe(front, s.face_scratch) if len(front) else front
        while len(front):
            s.round += 1
            rid = s.round
            s.taken[front] = rid
            nb = m.neighbours[front]                                   # (K, 3)
            taken = s.taken[nb]
            self.evaluate(nb.reshape(-1))
            sf = s.sign[front]
            sil = (s.sign[nb] * sf[:, None] * m.flip[front]) < 0
            valid = nb != pad
            fresh = taken < self.first_round                           # not taken this frame
            # each edge counted once: from the side taken first, or the lower id in one round
            self.count += int(np.count_nonzero(valid & (fresh | ((taken == rid) & (front[:, None] < nb)))))
            corners, nxt_corners = m.corners[front], m.corners_next[front]
            if sil.any():
                self.found.append(m.face_edges[front][sil])
                s.on_loop[corners[sil]] = t
                s.on_loop[nxt_corners[sil]] = t
            touches = (s.on_loop[corners] == t) | (s.on_loop[nxt_corners] == t)
            near = sil | touches
            if self.band > 0:
                near |= s.inband[nb]
            nxt = nb[valid & fresh & near]
            front = _dedupe(nxt, s.face_scratch) if len(nxt) else nxt

    def result(self, seeds: int, sampled: int) -> SearchResult:
        if self.found:
            e = np.sort(np.concatenate(self.found))
            e = e[np.concatenate([[True], e[1:] != e[:-1]])].astype(np.int64)
        else:
            e = np.zeros(0, np.int64)
        for x in self.explicit:   # edges tested explicitly and again by the flood count once
            r = self.s.taken[self.m.edge_faces[x]]
            self.count -= int(((r >= self.first_round) & (r != _TOP)).any(axis=1).sum())
        return SearchResult(e, self.count, seeds, sampled, self.faces_evaluated)


def _sample_count(sm: SearchMesh, fraction: float) -> int:
    return max(1, int(round(fraction * len(sm.edge_faces)))) if fraction > 0 else 0


def _search_frame(sm: SearchMesh, st: _Stamps, camera: Camera, previous, fraction: float, rng,
                  band: bool) -> SearchResult:
    fr = _Frame(sm, st, camera, BAND if band else 0.0)
    still = fr.test(np.asarray(previous, np.int32)) if previous is not None else np.zeros(0, np.int32)
    k = _sample_count(sm, fraction if previous is None else fraction * COHERENT_FRACTION)
    sample = sm.sample(k, rng)
    seeds = np.concatenate([still, fr.test(sample)])
    fr.flood(seeds)
    return fr.result(len(seeds), len(sample))


def random_search(mesh: Mesh, camera: Camera, fraction: float = DEFAULT_FRACTION, seed: int = 0,
                  weights: np.ndarray | None = None, rng=None, band: bool = True) -> SearchResult:
    """Test ``fraction`` of the edges at random (dihedral-weighted) and flood from the
    silhouette edges found (with the band beside them when ``band``)."""
    sm = SearchMesh(mesh, weights)
    rng = rng if rng is not None else np.random.default_rng(seed)
    return _search_frame(sm, _Stamps(sm), camera, None, fraction, rng, band)


def coherent_search(mesh: Mesh, camera: Camera, previous: np.ndarray, fraction: float = DEFAULT_FRACTION,
                    seed: int = 0, weights=None, rng=None, band: bool = True) -> SearchResult:
    """One frame seeded with the previous frame's silhouette edges (see the module notes)."""
    sm = SearchMesh(mesh, weights)
    rng = rng if rng is not None else np.random.default_rng(seed)
    return _search_frame(sm, _Stamps(sm), camera, previous, fraction, rng, band)


def expected_band_share(mesh: Mesh) -> float:
    """The share of the faces a frame's search must look at, at least, for a view direction
    at random: the band of faces whose |cos(normal, view)| is under their chord bound (see
    the module notes) holds a face with probability min(bound, 1), |cos| being uniform on
    [0, 1] over directions. View-independent: a smooth mesh's band is thin (fertility
    subdivided: 1.5 %), a scan's noise makes it wide (the bunny: 17 %)."""
    if len(mesh.faces) == 0:
        return 0.0
    chord = np.sqrt(np.maximum(2.0 - 2.0 * mesh.edge_cos_dihedral, 0.0))
    chord[mesh.edge_face_count != 2] = 0.0
    return float(np.minimum(chord[mesh.face_edges].max(axis=1), 1.0).mean())


def search_pays(mesh: Mesh) -> bool:
    """Whether the randomized search is likely to beat the exhaustive test on this mesh: a face
    it looks at costs it about 7 times what the exhaustive pass pays (0.5 against 0.07 us,
    measured on 2.3-2.5M-face turntables) and it looks at 2-5 times its band, so it pays
    only where the band is a few percent of a big mesh."""
    return len(mesh.faces) >= SEARCH_MIN_FACES and expected_band_share(mesh) <= SEARCH_MAX_BAND


@dataclass
class SilhouetteTracker:
    """Frame-to-frame search over one mesh: the first frame searches at random, later ones
    start from the previous frame's silhouette. The per-mesh arrays and stamps are made once.

    ``auto``: search only where it pays (see ``search_pays``, decided once per mesh), else
    test every edge each frame (``exhaustive`` says which)."""

    mesh: Mesh
    fraction: float = DEFAULT_FRACTION
    seed: int = 0
    previous: np.ndarray | None = None
    history: list = field(default_factory=list)
    auto: bool = False

    def __post_init__(self):
        self.exhaustive = self.auto and not search_pays(self.mesh)
        if self.exhaustive:
            return
        self._search_mesh = SearchMesh(self.mesh)
        self._stamps = _Stamps(self._search_mesh)
        self._rng = np.random.default_rng(self.seed)

    def frame(self, camera: Camera) -> SearchResult:
        if self.exhaustive:
            from nprcli.lines.features import silhouette_edges
            edges = silhouette_edges(self.mesh, camera)
            r = SearchResult(edges, len(self.mesh.edges), len(edges), 0, len(self.mesh.faces))
            self.previous = edges
            self.history.append(r)
            return r
        r = _search_frame(self._search_mesh, self._stamps, camera, self.previous, self.fraction, self._rng, True)
        self.previous = r.edges
        self.history.append(r)
        return r


def edge_image_length(mesh: Mesh, camera: Camera, edges: np.ndarray) -> float:
    """Total image length (px) of mesh edges."""
    if len(edges) == 0:
        return 0.0
    xy, _ = camera.project(mesh.vertices[mesh.edges[edges]])
    return float(np.hypot(*(xy[:, 1] - xy[:, 0]).T).sum())


def recall(mesh: Mesh, camera: Camera, found: np.ndarray, truth: np.ndarray) -> float:
    """Image-length fraction of the exhaustive silhouette edges that were found."""
    total = edge_image_length(mesh, camera, truth)
    got = edge_image_length(mesh, camera, np.intersect1d(found, truth))
    return got / total if total > 0 else 1.0
