"""The render pipeline: stages that run only when some output needs them, once each.

Each stage is a cached property; asking for ``strokes`` pulls in exactly the stages it depends
on, and every stage that runs is timed in :class:`Stats` under its name, so ``--stats`` shows
what ran. Extending the renderer means adding a stage here, not a second pipeline.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property, wraps

import numpy as np

from nprcli.camera import Camera
from nprcli.lines import features as ft
from nprcli.lines.chains import Polylines, chain_segments, clip_polylines, edge_chains, view_planes
from nprcli.mesh.edge_lineage import descends_from
from nprcli.mesh.mesh import Mesh
from nprcli.stats import Stats
from nprcli.visibility.elementary import (
    Elementary,
    Projected,
    Split,
    assign_qi,
    elementary_segments,
    hide_coincident,
    refine_transitions,
    split_points,
    surface_crossings,
)
from nprcli.visibility.strokes import Stroke, build_strokes

INTERSECTION_TOL_PX = 1e-6
OCCLUDER_TYPES = ("contour", "silhouette", "boundary", "section", "fold")  # curves behind which visibility changes
CREASE_CONTRAST = 2.0      # a crease is this many times sharper than its faces' other edges
CREASE_MIN_LENGTH = 0.02   # crease chains shorter than this fraction of the diagonal are noise
CREASE_MIN_EDGES = 4       # ... and so are chains of fewer edges, unless every edge is sharp:
CREASE_SHARP = 60.0        # a cube's lone 90-degree edge is a crease, a scan's 35-degree kink is not,
CREASE_FLAT = 0.5          # nor are those between faces flat to within this many degrees (a prism's sides)
NORMAL_SPLIT = 75.0        # normals are never averaged across an edge this sharp, drawn crease or not
BACKGROUND_BVH_FACES = 200_000  # from here the BVH is built on a second thread while the segments are found


@dataclass
class Features:
    """What to extract. types: line types wanted; silhouette: None = automatic (only along
    creases, where normals are split and no smooth contour can run), True = every mesh
    silhouette edge, False = none."""

    types: tuple[str, ...] = ("contour", "boundary", "crease", "silhouette")
    crease_angle: float = 30.0
    silhouette: bool | None = None
    hidden_needed: bool = False
    refine_tolerance: float | None = None  # px; None or 0 = no adaptive refinement
    visibility: str = "rays"               # rays | zbuffer | appel
    method: str = "object"                 # object | image (Sobel edges on the G-buffer)
    image_edges: str = "combined"          # color | depth | normal | combined
    silhouette_search: str = "exhaustive"  # exhaustive | random (Markosian et al.) | auto (random where it pays)
    fraction: float = 0.02                 # edges sampled by the random search (tracing adds more)


@dataclass
class Surface:
    """The surface the stages after refinement work on: mesh, its corner normals
    (F, 3, 3)-indexable, the ids of the edges its normals are split across (drawn creases and
    other sharp edges: where no smooth contour runs), view_dependent (refinement for this view
    made a new mesh, so nothing computed on it is kept for other views), and the ids of the
    creases that are drawn."""

    mesh: Mesh
    corner_normals: object
    crease_edges: np.ndarray
    view_dependent: bool
    drawn_creases: np.ndarray


@dataclass
class Visible:
    """What the visibility stage found. primary: (E0,) QI of the ``elementary`` stage's
    segments, one ray each (None for Appel's propagation, which casts no ray per segment);
    elementary: the segments with their QI changes moved to where the rays put them;
    qi: (E,) their QI."""

    primary: np.ndarray | None
    elementary: Elementary
    qi: np.ndarray


def stage(fn):
    """Cache a pipeline stage and time it under its name the first time it runs."""
    name = fn.__name__

    @wraps(fn)
    def run(self):
        with self.stats.stage(name):
            return fn(self)

    return cached_property(run)


@dataclass
class Pipeline:
    mesh: Mesh
    camera: Camera
    features: Features = field(default_factory=Features)
    stats: Stats = field(default_factory=Stats)
    caster: object = None  # a RayCaster to reuse (frame sequences); built on demand otherwise
    supersample: int = 1   # G-buffer sub-samples per pixel side
    tracker: object = None  # a SilhouetteTracker carried across frames (random search)
    last_view: bool = False  # no later view or frame uses ``mesh``: its caches go once refined

    def wants(self, kind: str) -> bool:
        """Extract this type: drawn, or needed to split other curves where they pass behind it."""
        return kind in self.features.types or kind in OCCLUDER_TYPES

    def draws(self, kind: str) -> bool:
        return kind in self.features.types

    # --- object space -------------------------------------------------------------------
    @stage
    def corner_normals(self) -> np.ndarray:
        kept = self.mesh.derived.corner_normals   # view-independent: shared by every frame
        key = self.features.crease_angle
        if key not in kept:
            kept[key] = self.mesh.corner_normals(self.normal_splits)
        return kept[key]

    @stage
    def section_edges(self) -> np.ndarray:
        """Edges of the working surface outlining a section cut (see mesh/section); none unless
        the mesh was cut."""
        if self.mesh.section is None:
            return np.zeros(0, np.int64)
        from nprcli.mesh.section import section_edges
        return section_edges(self.surface)

    @property
    def normal_splits(self) -> np.ndarray:
        """Edges of the mesh the corner normals are not averaged across: creases, edges sharper
        than NORMAL_SPLIT that are not drawn (a scan's noise spike, a low-poly model's small
        detail: averaged across a fold that sharp, corner normals point far from both faces and
        interpolated contours scribble over faces that plainly face the eye or away), and the
        outline of a cut (its cap is flat, whatever the angle to the cut faces)."""
        splits = np.union1d(self.crease_edges, np.flatnonzero(
            self.mesh.edge_cos_dihedral < np.cos(np.radians(NORMAL_SPLIT))))
        if self.mesh.section is None:
            return splits
        from nprcli.mesh.section import section_edges
        return np.union1d(splits, section_edges(self.mesh))

    @stage
    def refined(self):
        from nprcli.mesh.refine import refine_near_contours
        self._start_mesh_curvature()
        r = refine_near_contours(self.mesh, self.corner_normals, self.normal_splits, self.camera,
                                 self.features.refine_tolerance)
        self.stats.count("refine_levels", r.levels)
        self.stats.count("refine_faces_split", r.faces_split)
        self.stats.count("faces_refined", len(r.mesh.faces))
        if r.mesh is not self.mesh:   # the unrefined mesh's per-corner view dots served refinement only
            self.mesh.view_memo.corner_view_dot = None
        return r

    @property
    def refining(self) -> bool:
        """Refine near contours only when object-space contours are drawn from this mesh."""
        return (bool(self.features.refine_tolerance) and self.wants("contour")
                and self.features.method != "image")

    @stage
    def working_surface(self) -> Surface:
        """The surface every later stage works on: refined near contours when asked, else the
        mesh as loaded."""
        if self.refining:
            r = self.refined
            drawn = r.crease_edges[descends_from(r.mesh.edges[r.crease_edges], len(self.mesh.vertices),
                                                 self.mesh.edges[self.crease_edges])]
            if self.last_view and r.mesh is not self.mesh:   # the refined copy is all later stages use
                if self.uses_curvature:   # made on the mesh as loaded: before its caches go
                    _ = self.mesh_curvature
                self.__dict__.pop("corner_normals", None)
                self.stats.count("mesh_cache_bytes_released", self.mesh.release_caches())
            return Surface(r.mesh, r.corner_normals, r.crease_edges, r.mesh is not self.mesh, drawn)
        return Surface(self.mesh, self.corner_normals, self.normal_splits, False, self.crease_edges)

    @property
    def surface(self) -> Mesh:
        return self.working_surface.mesh

    @property
    def surface_normals(self) -> np.ndarray:
        return self.working_surface.corner_normals

    @property
    def surface_creases(self) -> np.ndarray:
        """Edges of the working surface its normals are split across (see normal_splits)."""
        return self.working_surface.crease_edges

    @property
    def drawn_creases(self) -> np.ndarray:
        return self.working_surface.drawn_creases

    @stage
    def crease_edges(self) -> np.ndarray:
        """Sharp edges that are real creases: sharper than their neighbours (not scan noise)
        and in chains at least CREASE_MIN_LENGTH of the diagonal long, of CREASE_MIN_EDGES edges
        or all sharper than CREASE_SHARP."""
        kept = self.mesh.derived.crease_edges   # view-independent: shared by every frame
        key = self.features.crease_angle
        if key not in kept:
            kept[key] = self._real_creases()
        return kept[key]

    def _real_creases(self) -> np.ndarray:
        mesh, angle_deg = self.mesh, self.features.crease_angle
        ids = mesh.crease_edges(angle_deg, CREASE_CONTRAST)
        if len(ids) == 0:
            return ids
        comp = edge_chains(mesh.edges[ids])
        n = comp.max() + 1
        edge_len = np.linalg.norm(np.diff(mesh.vertices[mesh.edges[ids]], axis=1)[:, 0], axis=1)
        length = np.bincount(comp, weights=edge_len, minlength=n)
        pieces = np.bincount(comp, minlength=n)
        angle = np.degrees(np.arccos(np.clip(mesh.edge_cos_dihedral[ids], -1.0, 1.0)))
        flat = np.degrees(mesh.calm_angle(ids, angle_deg)) <= CREASE_FLAT
        # per chain: its gentlest edge, and whether every edge has flat faces on both sides
        min_angle = np.full(n, np.inf)
        np.minimum.at(min_angle, comp, angle)
        all_flat = np.ones(n, bool)
        np.logical_and.at(all_flat, comp, flat)
        good = (length >= CREASE_MIN_LENGTH * mesh.diagonal) & ((pieces >= CREASE_MIN_EDGES)
                                                                 | (min_angle >= CREASE_SHARP) | all_flat)
        keep = good[comp]
        self.stats.count("crease_edges_dropped_as_noise", len(ids) - int(keep.sum()))
        return ids[keep]

    @stage
    def contours(self) -> ft.Segments:
        seg = ft.contour_segments(self.surface, self.surface_normals, self.camera)
        self.stats.count("contour_segments", len(seg))
        return seg

    @stage
    def silhouettes(self) -> np.ndarray:
        """Every mesh silhouette edge (front/back change): tested exhaustively, or found by the
        randomized search (seeded by the previous frame's edges in a sequence)."""
        mode = self.features.silhouette_search
        if mode not in ("random", "auto"):
            edges = ft.silhouette_edges(self.surface, self.camera)
            self.stats.count("edges_tested", len(self.surface.edges))
            self.stats.count("faces_evaluated", len(self.surface.faces))
            return edges
        from nprcli.lines.silhouette_search import SilhouetteTracker
        if self.tracker is None or self.tracker.mesh is not self.surface or self.tracker.auto != (mode == "auto"):
            self.tracker = SilhouetteTracker(self.surface, self.features.fraction, auto=mode == "auto")
        found = self.tracker.frame(self.camera)
        self.stats.count("silhouette_search_random" if not self.tracker.exhaustive else
                         "silhouette_search_exhaustive", 1)
        self.stats.count("edges_tested", found.edges_tested)
        self.stats.count("faces_evaluated", found.faces_evaluated)
        return found.edges

    @cached_property
    def crease_silhouettes(self) -> np.ndarray:
        """Silhouette edges along the edges normals are split across: no smooth contour can run
        there, so these are the outline of faceted parts (and always occlude)."""
        if "silhouettes" in self.__dict__:   # made anyway: no second test (else creases alone are tested)
            return np.intersect1d(self.silhouettes, self.surface_creases, assume_unique=True)
        return ft.silhouette_edges(self.surface, self.camera, self.surface_creases)

    @cached_property
    def fold_silhouettes(self) -> np.ndarray:
        """The crease silhouettes along split edges that are neither drawn creases nor a cut's
        outline (line type ``fold``)."""
        kept = np.union1d(self.drawn_creases, self.section_edges)
        return np.setdiff1d(self.crease_silhouettes, kept, assume_unique=True)

    def _edge_ids(self, kind: str, drawn: bool) -> np.ndarray:
        if kind == "section":
            return self.section_edges
        if kind == "boundary":
            return self.surface.boundary_edges
        if kind == "crease":
            return self.drawn_creases
        if kind == "fold":
            return self.fold_silhouettes
        if drawn and self.features.silhouette:
            return self.silhouettes
        if drawn and self.features.silhouette is False:
            return np.zeros(0, np.int64)
        return np.setdiff1d(self.crease_silhouettes, self.fold_silhouettes, assume_unique=True)

    @stage
    def edge_features(self) -> ft.Segments:
        """Boundary, crease and silhouette edges; an edge in several types is drawn once. Types
        that are only occluders come last and take no edge a drawn type has."""
        mesh = self.surface
        taken = np.zeros(len(mesh.edges), bool)
        parts = []
        order = [(k, True) for k in ft.EDGE_TYPE_PRIORITY if self.draws(k)]
        order += [(k, False) for k in ft.EDGE_TYPE_PRIORITY if self.wants(k) and not self.draws(k)]
        for kind, drawn in order:
            ids = self._edge_ids(kind, drawn)
            ids = ids[~taken[ids]]
            taken[ids] = True
            seg = ft.edge_segments(mesh, ids, kind, self.camera)
            self.stats.count(f"{kind}_segments", len(seg))
            parts.append(seg)
        return ft.Segments.concat(parts)

    @property
    def needs_intersections(self) -> bool:
        """Drawn when asked for; otherwise computed between objects only, where a contour can
        pass into another solid (visibility changes there, with no image-space crossing)."""
        return self.draws("intersection") or len(self.mesh.object_names) > 1

    @stage
    def intersection_data(self):
        from nprcli.lines.intersections import intersection_segments
        seg, pairs = intersection_segments(self.surface, within_objects=self.draws("intersection"))
        self.stats.count("intersection_segments", len(seg))
        return seg, pairs

    @property
    def intersections(self) -> ft.Segments:
        return self.intersection_data[0]

    @property
    def uses_curvature(self) -> bool:
        return self.draws("suggestive") or self.draws("ridge") or self.draws("valley")

    @property
    def _curvature_key(self) -> tuple:
        """What the mesh's kept curvature depends on: the normals' crease angle, the smoothing."""
        from nprcli.mesh.curvature import LINE_SMOOTH
        return (self.features.crease_angle, LINE_SMOOTH)

    @stage
    def mesh_curvature(self):
        """Per-vertex curvature tensors of the mesh as loaded (view-independent: kept on the mesh,
        for every view and frame). When ``refined`` started it on a second thread, this stage's
        time is only the wait for it."""
        from nprcli.mesh.curvature import LINE_SMOOTH, vertex_curvatures
        kept, key = self.mesh.derived.curvature, self._curvature_key
        making = self.__dict__.pop("_curvature_making", None)
        if making is not None:
            kept[key] = making.result()
        if key not in kept:
            kept[key] = vertex_curvatures(self.mesh, self.corner_normals, smooth=LINE_SMOOTH)
        return kept[key]

    def _start_mesh_curvature(self) -> None:
        """Estimate the mesh's curvature on a second thread while this one refines: neither
        needs the other, and both are numpy passes that let go of the GIL. The caches both read
        are made first, here, so neither thread makes one the other is reading."""
        from nprcli.mesh.curvature import LINE_SMOOTH, vertex_curvatures
        if not self.uses_curvature or "mesh_curvature" in self.__dict__ or "_curvature_making" in self.__dict__ \
                or self._curvature_key in self.mesh.derived.curvature:
            return
        from concurrent.futures import ThreadPoolExecutor
        mesh, cn = self.mesh, self.corner_normals
        _ = mesh.bounds, mesh.diagonal, mesh.face_areas, mesh.edges, mesh.face_edges
        pool = ThreadPoolExecutor(max_workers=1)
        self.__dict__["_curvature_making"] = pool.submit(vertex_curvatures, mesh, cn, smooth=LINE_SMOOTH)
        pool.shutdown(wait=False)

    @stage
    def curvature(self):
        """Per-vertex curvature tensors of the working surface: the mesh's, carried to the new
        vertices of a refinement (see mesh/curvature_transfer: a refinement adds samples near
        this view's contours, not curvature)."""
        if self.working_surface.view_dependent:
            from nprcli.mesh.curvature_transfer import carried_curvature
            return carried_curvature(self.mesh_curvature, self.refined.vertex_parents)
        return self.mesh_curvature

    @stage
    def suggestive(self) -> ft.Segments:
        from nprcli.lines.suggestive import suggestive_segments
        seg = suggestive_segments(self.surface, self.curvature, self.camera)
        self.stats.count("suggestive_segments", len(seg))
        return seg

    @stage
    def ridges_valleys(self) -> ft.Segments:
        from nprcli.lines.ridges import ridge_valley_segments, with_front
        kinds = tuple(k for k in ("ridge", "valley") if self.draws(k))
        kept, key = self.mesh.derived.ridges_valleys, (self.features.crease_angle, kinds)
        shared = not self.working_surface.view_dependent
        seg = kept.get(key) if shared else None
        if seg is None:
            seg = ft.Segments.concat([ridge_valley_segments(self.surface, self.curvature, kind=k) for k in kinds])
            if shared:
                kept[key] = seg
        seg = with_front(seg, self.surface, self.camera)
        self.stats.count("ridge_valley_segments", len(seg))
        return seg

    @stage
    def segments(self) -> ft.Segments:
        parts = [self.contours] if self.wants("contour") else []
        if any(self.wants(k) for k in ft.EDGE_TYPE_PRIORITY):
            parts.append(self.edge_features)
        later = []
        if self.draws("suggestive"):
            later.append(self.suggestive)
        if self.draws("ridge") or self.draws("valley"):
            later.append(self.ridges_valleys)
        if self.needs_intersections:   # last: it needs only faces and face edges, the rest can go first
            self._release_surface_caches(keep=("_edge_table",))
            parts.append(self.intersections)
        return ft.Segments.concat(parts + later)

    @stage
    def chains(self) -> Polylines:
        pl = chain_segments(self.segments)
        self.stats.count("chains", len(pl))
        return pl

    # --- image space --------------------------------------------------------------------
    @stage
    def projected(self) -> Projected:
        pl = clip_polylines(self.chains, view_planes(self.camera, self.mesh.diagonal))
        xy, depth = self.camera.project(pl.points)
        return Projected(pl, xy, depth)

    @stage
    def split(self) -> Split:
        crossings = None
        if self.needs_intersections and len(self.intersections):
            pairs = self.intersection_data[1]
            crossings = surface_crossings(self.projected, self.segments, self.surface, pairs, self.camera.ortho)
            self.stats.count("surface_crossings", len(crossings[0]))
        split = split_points(self.projected, self.segments, INTERSECTION_TOL_PX, crossings=crossings)
        self.stats.count("intersections", len(split.crossings[0]))
        return split

    @stage
    def elementary(self):
        """Elementary segments of the drawn chains (occluder-only chains just split the others)."""
        el = elementary_segments(self.projected, self.split)
        drawn = np.array([self.draws(ft.LINE_TYPES[k]) for k in range(len(ft.LINE_TYPES))])
        el = el.take(drawn[self.projected.lines.kind[el.chain]])
        self.stats.count("elementary_segments", len(el.chain))
        return el

    @stage
    def ray_caster(self):
        """The BVH of the working surface (reused across frames); when ``visibility`` started
        its build on a second thread, this stage's time is only the wait for it."""
        building = self.__dict__.pop("_caster_build", None)
        if building is not None:
            self.caster = building.result()
        if self.caster is None or self.caster.mesh is not self.surface:
            from nprcli.visibility.raycast import RayCaster
            self.caster = RayCaster(self.surface)
        self.caster.corner_normals = self.surface_normals
        return self.caster

    def _start_caster_build(self) -> None:
        """Build the BVH on a second thread while this one finds the segments to test: Embree's
        build lets go of the GIL, and neither needs the other. Big surfaces only (a thread's
        start costs more than a small BVH)."""
        if "ray_caster" in self.__dict__ or "_caster_build" in self.__dict__:
            return
        surface = self.surface
        if (self.caster is not None and self.caster.mesh is surface) or len(surface.faces) < BACKGROUND_BVH_FACES:
            return
        from concurrent.futures import ThreadPoolExecutor

        from nprcli.visibility.raycast import RayCaster
        _ = surface.bounds, surface.diagonal, surface.face_areas   # made here, not raced for
        pool = ThreadPoolExecutor(max_workers=1)
        self.__dict__["_caster_build"] = pool.submit(RayCaster, surface)
        pool.shutdown(wait=False)

    def _release_surface_caches(self, keep: tuple[str, ...] = ()) -> None:
        """Once the curves from the mesh's topology are found, later stages of a last view
        rarely ask for the surface's topology (remade if they do): let it go before the
        intersection search or the BVH's build peaks (big surfaces)."""
        if self.last_view and len(self.surface.faces) >= BACKGROUND_BVH_FACES:
            self.stats.count("mesh_cache_bytes_released", self.surface.release_caches(keep))

    @stage
    def gbuffer(self):
        """Primary rays per pixel: depth, normals, ids, shading. Only fills, image-space edges
        and z-buffer visibility ask for it."""
        from nprcli.visibility.gbuffer import render_gbuffer
        caster = self.ray_caster
        before = caster.rays_cast
        gb = render_gbuffer(caster, self.surface_normals, self.camera, self.supersample)
        self.stats.count("rays", caster.rays_cast - before)
        self.stats.count("rays_gbuffer", caster.rays_cast - before)
        return gb

    @stage
    def visibility(self) -> "Visible":
        """QI of the elementary segments: one ray each, then bisection of the QI changes that
        are not at exact events (near cusps), which moves segment boundaries."""
        if self.features.visibility in ("zbuffer", "appel"):
            return self._fast_visibility()
        if self.needs_intersections:
            _ = self.segments   # first: the intersection search's arrays and a BVH build never overlap
        self._start_caster_build()
        _ = self.segments     # the contours, chains, projection and the 2D split meanwhile
        self._release_surface_caches()
        _ = self.elementary
        caster = self.ray_caster
        before = caster.rays_cast
        cap = None if self.features.hidden_needed else 1  # visible or not is all that is drawn
        qi = assign_qi(self.projected, self.segments, self.elementary, caster, self.camera, cap)
        qi = hide_coincident(self.projected, self.elementary, qi, self.camera.ortho, self.split.coincident)
        if cap is not None:
            qi = np.minimum(qi, cap)
        primary = caster.rays_cast - before
        el, _, refined = refine_transitions(self.projected, self.segments, self.elementary, qi, caster,
                                            self.camera, cap)
        self.stats.count("rays", caster.rays_cast - before)
        self.stats.count("rays_visibility", primary)
        self.stats.count("rays_cusp_bisection", caster.rays_cast - before - primary)
        return Visible(qi, el, refined)

    def _fast_visibility(self) -> "Visible":
        """The cheaper alternatives: depth-buffer comparison, or Appel's QI propagation."""
        from nprcli.visibility.fast import appel_qi, zbuffer_qi
        if self.features.visibility == "zbuffer":
            r = zbuffer_qi(self)
            out = Visible(r.qi, self.elementary, r.qi)
        else:
            r = appel_qi(self, refine=True)
            out = Visible(None, r.elementary, r.qi)
        self.stats.count("rays", r.rays)
        self.stats.count("rays_visibility", r.rays)
        return out

    @stage
    def image_strokes(self) -> list[Stroke]:
        """--method image: Sobel + threshold on the G-buffer, traced to sub-pixel polylines,
        each point given depth, position, normal and face from the buffer (type image-edge)."""
        from nprcli.lines.image_edges import image_edge_polylines
        gb = self.gbuffer
        _, lines = image_edge_polylines(gb, self.features.image_edges)
        out = []
        h, w = gb.depth.shape
        for xy in lines:
            if len(xy) < 2:
                continue
            ix = np.clip(xy[:, 0].astype(int), 0, w - 1)
            iy = np.clip(xy[:, 1].astype(int), 0, h - 1)
            depth = gb.depth[iy, ix]
            depth = np.where(np.isfinite(depth), depth, 0.0)
            face = gb.face[iy, ix]
            closed = bool(len(xy) > 2 and np.allclose(xy[0], xy[-1]))
            out.append(Stroke("image-edge", 0, closed, xy, depth, gb.point[iy, ix], gb.normal[iy, ix], face,
                              int(self.surface.face_object[max(int(face[0]), 0)])))
        self.stats.count("strokes", len(out))
        return out

    @stage
    def strokes(self) -> list[Stroke]:
        from nprcli.mesh.labels import tag_strokes
        if self.features.method == "image":
            return tag_strokes(self.image_strokes, self.surface)
        vis = self.visibility
        out = build_strokes(self.projected, self.segments, vis.elementary, vis.qi,
                            self.camera.ortho, self.surface.face_object, self.features.hidden_needed)
        out = tag_strokes(out, self.surface)   # object names; split where the material changes
        self.stats.count("strokes", len(out))
        self.stats.count("strokes_hidden", sum(1 for s in out if s.qi > 0))
        return out
