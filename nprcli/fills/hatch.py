"""Particle hatching (real-time hatching as in the lecture): hatch lines seeded at particles
spread over the visible surface.

* Light at the camera (a point light at the eye; a directional light in orthographic views, or
  the fill's ``light`` when given).
* Particles: the centre of every visible triangle (visible: it owns a pixel of the G-buffer),
  plus random points inside triangles large on screen (one per ``spacing``² px of the
  triangle's visible area); then thinned to one per ``spacing`` px grid cell, centres first,
  so they are spread evenly in screen space on coarse and dense meshes alike (on a mesh whose
  triangles are smaller than the spacing, not every triangle keeps its particle).
* At each particle not in a bright spot (brightness > ``bright``) a hatch is drawn with
  probability darkness (1 - brightness, through the tone curve): denser where darker.
* A hatch has a constant world-space length (``length`` x the model diagonal), centred on the
  particle, in the direction (x_i - C) x n_i (C the eye; the view direction in orthographic
  views), tangent to the surface and across the view: on a sphere seen head-on it runs along
  circles about the view axis. A hatch longer than ``max_piece`` px on screen becomes a
  polyline: each step moves along the current direction and is put back on the surface by a
  ray from the eye (the nearest hit), where the direction is evaluated again, so every piece is
  oriented the same way. A step that leaves the object, misses, or jumps in depth ends it.
* Visibility: every hatch point is tested with RayCaster.count_occluders (the same machinery
  as the feature lines), its face's vertices excluded; hatches are cut to their visible runs.
"""

from __future__ import annotations

import numpy as np

from nprcli.fills import face_mask, rgb
from nprcli.fills.geometry import FillOutput
from nprcli.style.shading import Layer, Mark


def _interp_normal(pipe, face, p):
    """Corner-normal interpolation at world points p (N, 3) on faces (N,), facing the viewer."""
    mesh = pipe.surface
    tri = mesh.vertices[mesh.faces[face]]             # (N, 3, 3)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    v0, v1, v2 = b - a, c - a, p - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    den = np.where(np.abs(d00 * d11 - d01 * d01) > 0, d00 * d11 - d01 * d01, 1e-300)
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    u = 1 - v - w
    cn = pipe.surface_normals[face]
    n = u[:, None] * cn[:, 0] + v[:, None] * cn[:, 1] + w[:, None] * cn[:, 2]
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    view = pipe.camera.view_vectors(p)
    flip = np.einsum("ij,ij->i", n, view) < 0
    n[flip] *= -1
    return n


def _light(pipe, fill, p):
    """Unit direction toward the light at points p."""
    cam = pipe.camera
    if fill.light is not None:
        from nprcli.fills import light_world
        return np.broadcast_to(light_world(cam, fill.light), p.shape)
    v = np.asarray(cam.view_vectors(p), np.float64)
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)


def _direction(pipe, p, n):
    """(x - C) x n, unit."""
    cam = pipe.camera
    toward = np.broadcast_to(cam.forward, p.shape) if cam.ortho else p - cam.eye
    d = np.cross(toward, n)
    return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)


def particles(fill, ctx):
    """(points (N, 3), faces (N,)) spread evenly over the visible surface of the fill's objects."""
    pipe = ctx.pipe
    mesh = pipe.surface
    gb = ctx.gbuffer
    ok = face_mask(fill, mesh)
    fpix = gb.face[gb.mask]
    if ok is not None:
        fpix = fpix[ok[fpix]]
    area = np.bincount(fpix, minlength=len(mesh.faces))
    vis = np.flatnonzero(area > 0)
    rng = ctx.rng(fill)
    tri = mesh.vertices[mesh.faces[vis]]
    pts = [tri.mean(axis=1)]
    fcs = [vis]
    extra = np.floor(area[vis] / fill.spacing ** 2 + rng.uniform(0, 1, len(vis))).astype(np.int64)
    extra = np.where(area[vis] >= fill.spacing ** 2, extra, 0)
    if extra.sum():
        ef = np.repeat(np.arange(len(vis)), extra)
        r1, r2 = rng.uniform(0, 1, (2, len(ef)))
        s = np.sqrt(r1)
        bary = np.stack([1 - s, s * (1 - r2), s * r2], axis=1)
        pts.append(np.einsum("ij,ijk->ik", bary, tri[ef]))
        fcs.append(vis[ef])
    p, f = np.vstack(pts), np.concatenate(fcs)
    # thin to one per grid cell; centres (first block) win, the rest in random order
    n_centre = len(vis)
    order = np.concatenate([rng.permutation(n_centre), n_centre + rng.permutation(len(p) - n_centre)])
    xy, _ = pipe.camera.project(p[order])
    cell = np.floor(xy / fill.spacing).astype(np.int64)
    key = cell[:, 1] * 1_000_003 + cell[:, 0]
    _, first = np.unique(key, return_index=True)
    keep = order[np.sort(first)]
    return p[keep], f[keep]


def _snap(pipe, caster, pts, max_jump):
    """Put points back on the surface: nearest hit of a ray from the eye through each point.
    Returns (points, faces, ok)."""
    cam = pipe.camera
    org, d, dist = cam.ray_origins(pts, 2.0 * pipe.surface.diagonal)
    tmax = (dist + 4.0 * max_jump) * caster.scale
    t, face = caster.first_hit(caster.to_local(org), d, tmax)
    hit = face >= 0
    p = org + d * (np.where(hit, t, 0.0) / caster.scale)[:, None]
    ok = hit & (np.abs(np.where(hit, t / caster.scale, np.inf) - dist) < max_jump)
    return p, np.maximum(face, 0), ok


def hatch_lines(fill, ctx):
    """List of (xy (N, 2) px) visible hatch polylines."""
    pipe = ctx.pipe
    cam = pipe.camera
    mesh = pipe.surface
    caster = pipe.ray_caster
    p, f = particles(fill, ctx)
    n = _interp_normal(pipe, f, p)
    lit = np.clip(np.einsum("ij,ij->i", n, _light(pipe, fill, p)), 0, 1)
    bright = fill.ambient_tone + (1 - fill.ambient_tone) * lit
    dark = np.clip(1 - bright, 0, 1) ** fill.gamma
    coin = np.random.default_rng([int(ctx.seed), ctx.index, 7]).uniform(size=len(p))  # own stream
    keep = (bright <= fill.bright) & (coin < dark)
    p, f, n = p[keep], f[keep], n[keep]
    ctx.pipe.stats.count("hatch_particles", len(p))
    if len(p) == 0:
        return []
    L = fill.length * mesh.diagonal
    depth = np.maximum((p - cam.eye) @ cam.forward, 1e-12)
    scale = np.full(len(p), cam.pixel_scale) if cam.ortho else cam.pixel_scale / depth
    half_steps = np.maximum(1, np.ceil(L * scale / (2 * fill.max_piece))).astype(np.int64)
    k_max = int(half_steps.max())
    h = 0.5 * L / half_steps
    obj = mesh.face_object[f]
    d0 = _direction(pipe, p, n)
    sides = []
    for sign in (1.0, -1.0):
        pts, fcs = [p], [f]
        cur, cur_n, cur_d = p.copy(), n.copy(), sign * d0
        alive = np.ones(len(p), bool)
        for k in range(k_max):
            act = np.flatnonzero(alive & (k < half_steps))
            nxt = cur.copy()
            nf = fcs[-1].copy()
            good = np.zeros(len(p), bool)
            if len(act):
                trial = cur[act] + h[act, None] * cur_d[act]
                sp, sf, ok = _snap(pipe, caster, trial, 2.0 * h[act])
                ok &= mesh.face_object[sf] == obj[act]
                a_ok = act[ok]
                nxt[a_ok], nf[a_ok] = sp[ok], sf[ok]
                good[a_ok] = True
                if len(a_ok):
                    nn = _interp_normal(pipe, sf[ok], sp[ok])
                    nd = _direction(pipe, sp[ok], nn)
                    nd *= np.where(np.einsum("ij,ij->i", nd, cur_d[a_ok]) < 0, -1.0, 1.0)[:, None]
                    cur_n[a_ok], cur_d[a_ok] = nn, nd
            alive &= good
            cur = nxt
            pts.append(np.where(good[:, None], nxt, np.nan))
            fcs.append(nf)
        sides.append((np.stack(pts, 1), np.stack(fcs, 1)))
    # centre line: backward side reversed, then forward side without its first point
    (pf, ff), (pb, fb) = sides
    P = np.concatenate([pb[:, ::-1], pf[:, 1:]], axis=1)     # (N, M, 3)
    F = np.concatenate([fb[:, ::-1], ff[:, 1:]], axis=1)
    valid = ~np.isnan(P[..., 0])
    flat = np.flatnonzero(valid.reshape(-1))
    pts = P.reshape(-1, 3)[flat]
    faces = F.reshape(-1)[flat]
    qi = caster.count_occluders(pts, mesh.faces[faces], cam, sheet_radius=np.repeat(h, P.shape[1])[flat],
                                sheet_face=faces)
    vis = np.zeros(valid.shape, bool)
    vis.reshape(-1)[flat] = qi == 0
    xy = np.full(P.shape[:2] + (2,), np.nan)
    xy.reshape(-1, 2)[flat] = cam.project(pts)[0]
    lines = []
    for i in range(len(P)):
        row = vis[i]
        if not row.any():
            continue
        edges = np.diff(np.concatenate([[0], row.astype(np.int8), [0]]))
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
            if b - a >= 2:
                lines.append(xy[i, a:b])
    return lines


def render(fill, ctx) -> FillOutput:
    color = tuple(float(c) for c in rgb(fill.color))
    marks = [Mark(xy, np.full(len(xy), fill.thickness), color, 1.0, False, "round", "hatch", 0)
             for xy in hatch_lines(fill, ctx)]
    ctx.pipe.stats.count("hatch_lines", len(marks))
    return FillOutput(layers=[Layer(0, "hatch", marks, plotter=ctx.plotter)])
