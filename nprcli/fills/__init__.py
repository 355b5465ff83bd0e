"""Surface fills under the lines: toon shading, stippling, particle hatching, ray-traced
(engraving) hatching and pencil sketching.

Each fill a style lists is a pipeline stage of its own, timed as ``fill_<type>`` with its rays
counted as ``rays_fill_<type>``; a style without fills runs none of them (nor the G-buffer).
Every method module has ``render(fill, ctx) -> FillOutput``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nprcli.style.schema import Fill, color_rgb

METHODS = ("toon", "sketch", "stipple", "hatch", "engrave", "section-hatch")
NO_GBUFFER = ("section-hatch",)   # fills that cast their own rays only
_SEED_SALT = {name: i + 101 for i, name in enumerate(METHODS)}


@dataclass
class FillContext:
    """What a fill method gets: the pipeline, the fill's index in the style, the seed, the
    plotter flag."""

    pipe: object
    index: int
    seed: int
    plotter: bool
    pen_px: float | None = None   # plotter pen width in px (plotter mode)
    dpi: float = 96.0             # the page's: lengths given in mm become px

    @property
    def gbuffer(self):
        return self.pipe.gbuffer

    @property
    def camera(self):
        return self.pipe.camera

    def rng(self, fill: Fill) -> np.random.Generator:
        """A random stream of this fill alone (seed, position in the style, method)."""
        return np.random.default_rng([int(self.seed), self.index, _SEED_SALT[fill.type]])


def light_world(camera, light) -> np.ndarray:
    """Unit world direction toward the light, given in camera space (x right, y up, z toward the
    viewer); None = headlight."""
    lx, ly, lz = (0.0, 0.0, 1.0) if light is None else light
    v = lx * camera.right + ly * camera.true_up - lz * camera.forward
    return v / np.linalg.norm(v)


def n_dot_l(gb, camera, light) -> np.ndarray:
    """(H, W) L·n per pixel (unclamped, 0 where empty)."""
    return np.where(gb.mask, gb.normal @ light_world(camera, light), 0.0)


def image_gradient(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(d/dy, d/dx) of an (H, W) image per pixel; 0 along a side one pixel long."""
    return tuple(np.gradient(f, axis=k) if f.shape[k] > 1 else np.zeros_like(f) for k in (0, 1))


def brightness(fill: Fill, gb, camera) -> np.ndarray:
    """(H, W) grey level of a white matte surface in 0..1: a + (1 - a) max(L·n, 0)."""
    a = fill.ambient_tone
    return a + (1.0 - a) * np.clip(n_dot_l(gb, camera, fill.light), 0.0, 1.0)


def darkness(fill: Fill, gb, camera) -> np.ndarray:
    """(H, W) 1 - brightness, through the fill's tone curve."""
    return np.clip(1.0 - brightness(fill, gb, camera), 0.0, 1.0) ** fill.gamma


def object_ids(fill: Fill, mesh) -> np.ndarray | None:
    """Object indices a fill is restricted to (None = all). Entries are glob patterns matched
    against object names (and OBJ group names: see ``face_mask``), or decimal indices for
    objects whose name does not match."""
    if not fill.objects:
        return None
    from nprcli.mesh.labels import matches
    names = list(mesh.object_names)
    groups = list(mesh.labels.group_names) if mesh.labels is not None else []
    ids = set()
    for entry in fill.objects:
        hit = [i for i, n in enumerate(names) if matches((entry,), n)]
        if hit:
            ids.update(hit)
        elif entry.strip().isdigit() and int(entry) < len(names):
            ids.add(int(entry))
        elif not any(matches((entry,), g) for g in groups):
            from nprcli.errors import NprError
            raise NprError(f"fill {fill.type}: no object '{entry}' (objects: {', '.join(names)})")
    return np.array(sorted(ids), np.int64)


def face_mask(fill: Fill, mesh) -> np.ndarray | None:
    """(F,) bool: the faces this fill draws on (its objects, OBJ groups and materials), or
    None for every face."""
    if not fill.objects and not fill.materials:
        return None
    from nprcli.mesh.labels import matches
    ok = np.ones(len(mesh.faces), bool)
    labels = mesh.labels
    if fill.objects:
        ok = np.isin(mesh.face_object, object_ids(fill, mesh))
        if labels is not None and labels.group_names:
            hit = np.array([matches(tuple(fill.objects), g) for g in labels.group_names] + [False])
            ok |= hit[labels.group]
    if fill.materials:
        names = labels.material_names if labels is not None else []
        hit = np.array([matches(tuple(fill.materials), n) for n in names] + [matches(tuple(fill.materials), "")])
        ok &= hit[labels.material] if labels is not None else hit[-1]
    return ok


def pixel_mask(fill: Fill, ctx: FillContext) -> np.ndarray:
    """(H, W) bool: pixels of the faces this fill draws on."""
    gb = ctx.gbuffer
    ok = face_mask(fill, ctx.pipe.surface)
    if ok is None:
        return gb.mask
    return gb.mask & ok[np.maximum(gb.face, 0)]


def coverage(fill: Fill, ctx: FillContext) -> np.ndarray:
    """(H, W) coverage of this fill's faces (the face is the centre sub-sample's)."""
    gb = ctx.gbuffer
    if not fill.objects and not fill.materials:
        return gb.coverage
    return np.where(pixel_mask(fill, ctx), gb.coverage, 0.0)


def rgb(c) -> np.ndarray:
    return np.array(color_rgb(c), np.float64)


def over(dst: np.ndarray | None, src: np.ndarray | None) -> np.ndarray | None:
    """Straight-alpha 'src over dst' of (H, W, 4) float images."""
    if src is None:
        return dst
    if dst is None:
        return src
    sa, da = src[..., 3:4], dst[..., 3:4]
    a = sa + da * (1 - sa)
    c = np.where(a > 0, (src[..., :3] * sa + dst[..., :3] * da * (1 - sa)) / np.maximum(a, 1e-12), 0.0)
    return np.concatenate([c, a], axis=-1)


def run_fills(style, pipe, seed: int, plotter: bool):
    """Run the style's fills in order; later fills draw over earlier ones."""
    import importlib

    from nprcli.fills.geometry import FillOutput
    out = FillOutput()
    stats = pipe.stats
    if any(f.type not in NO_GBUFFER for f in style.fills):
        _ = pipe.gbuffer   # the fills read it (a stage of its own, with its own ray count)
    caster = pipe.ray_caster
    for i, fill in enumerate(style.fills):
        pen_px = style.plotter.pen_width / 25.4 * style.page.dpi if plotter else None
        ctx = FillContext(pipe, i, seed, plotter, pen_px, style.page.dpi)
        before = caster.rays_cast
        with stats.stage(f"fill_{fill.type}"):
            part = importlib.import_module(f"{__name__}.{fill.type.replace('-', '_')}").render(fill, ctx)
        rays = caster.rays_cast - before
        stats.count(f"rays_fill_{fill.type}", rays)
        stats.count("rays", rays)
        out.raster = over(out.raster, part.raster)
        out.underlay += part.underlay
        out.layers += part.layers
    for layer in out.layers:  # numbered with the line layers, once (drawing.compose)
        layer.name = f"fill {layer.name}"
    return out
