"""`make bench` section visibility: where Appel's QI propagation and the z-buffer are cheaper in
time than one ray per elementary segment, against the number of segments, the image size and
the mesh size.

One pipeline per scene and size makes the segments (chains, split, elementary segments); each
visibility method then runs on the very same segments (``--visibility rays | appel | zbuffer``
as the pipeline runs them: rays and Appel with cusp bisection). The z-buffer's G-buffer (one ray
per pixel) is timed apart: a style with fills makes it anyway. Wrong = image-length fraction of
the segments labelled visible/hidden differently from the rays (Appel without bisection, to
compare the same segments). Wall times, best of a few runs; nothing here fails on timing.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from nprcli.bench.scenes import _time as _best  # best of n runs: (seconds, last result)


def measure(mesh, size: int, caster=None, repeat: int = 3, gbuffer_repeat: int = 2, **features) -> dict:
    """Times and counts of the three methods on one view of ``mesh`` at ``size`` px
    (``features``: Features fields beside the visibility method)."""
    from nprcli.camera import orbit_camera
    from nprcli.pipeline import Features, Pipeline
    from nprcli.stats import Stats
    from nprcli.visibility.fast import appel_qi, mislabelled_fraction, zbuffer_qi

    cam = orbit_camera(mesh.vertices, size, size)
    feats = Features(refine_tolerance=None, **features)
    base = Pipeline(mesh, cam, feats, Stats(), caster)
    el = base.elementary
    _ = base.ray_caster
    fields = {f.name for f in dataclasses.fields(Pipeline)}
    made = {k: v for k, v in base.__dict__.items() if k not in fields}

    def pipe(mode: str) -> Pipeline:
        p = Pipeline(mesh, cam, dataclasses.replace(feats, visibility=mode), Stats(), base.caster)
        p.__dict__.update(made)            # the same segments: only visibility runs again
        return p

    def run(mode: str):
        p = pipe(mode)
        return p, p.visibility

    t_rays, (p_rays, v_rays) = _best(lambda: run("rays"), repeat)
    t_appel, (p_appel, _) = _best(lambda: run("appel"), repeat)
    t_gb, _ = _best(lambda: Pipeline(mesh, cam, feats, Stats(), base.caster).gbuffer, gbuffer_repeat)
    pz = pipe("zbuffer")
    _ = pz.gbuffer
    t_z, z = _best(lambda: zbuffer_qi(pz), repeat)
    ref = v_rays.primary
    plain = appel_qi(pipe("appel"))
    return dict(segments=len(el.chain), chains=int(len(np.unique(el.chain))), faces=len(mesh.faces), size=size,
                rays=p_rays.stats.counts.get("rays", 0), t_rays=t_rays,
                appel_rays=p_appel.stats.counts.get("rays", 0), t_appel=t_appel,
                wrong_appel=mislabelled_fraction(base, plain.qi, ref),
                pixels=size * size, t_gbuffer=t_gb, t_lookup=t_z, wrong_z=mislabelled_fraction(base, z.qi, ref),
                caster=base.caster)


MESH_SILHOUETTES = dict(types=("contour", "silhouette", "boundary", "crease"), silhouette=True)
HIDDEN = dict(hidden_needed=True)   # hidden lines drawn: every segment's full QI


def run(models, quick: bool = False) -> None:
    from bench import scenes
    from bench.turntable import mesh_of

    print("## Visibility cost: one ray per segment vs Appel's propagation vs z-buffer (the same segments)")
    print(f"{'scene':24s} {'faces':>8s} {'px':>5s} {'segments':>9s} {'/chain':>6s} | {'rays':>8s} {'s':>6s} | "
          f"{'appel':>7s} {'s':>6s} {'x rays':>6s} {'wrong':>6s} | {'G-buf s':>7s} {'lookup':>6s} {'x rays':>6s} "
          f"{'w/o G':>6s} {'wrong':>6s}")
    bunny = models / "stanford-bunny.obj"
    todo = [("stanford-bunny", bunny, s, {}) for s in ((512, 1024) if quick else (512, 1024, 2048))]
    todo.append(("stanford-bunny hidden", bunny, 1024, HIDDEN))
    if quick:
        todo.append(("fertility", models / "fertility.obj", 1024, {}))
    else:
        paths = scenes.build(models)
        todo += [("fertility x4 (smooth)", paths["fertility4.obj"], 1024, {}),
                 ("fertility x4 hidden", paths["fertility4.obj"], 1024, HIDDEN),
                 ("bunnies36 mesh sil.", paths["bunnies36.ply"], 512, MESH_SILHOUETTES)]
    caster = {}
    for label, path, size, feats in todo:
        mesh = mesh_of(path)
        big = len(mesh.faces) > 1_000_000 or size > 1024
        r = measure(mesh, size, caster.get(path), repeat=1 if "types" in feats else 3,
                    gbuffer_repeat=1 if big or feats else 2, **feats)
        caster[path] = r["caster"]
        z_total = r["t_gbuffer"] + r["t_lookup"]
        print(f"{label:24s} {r['faces']:8d} {size:5d} {r['segments']:9d} {r['segments'] / r['chains']:6.0f} | "
              f"{r['rays']:8d} {r['t_rays']:6.3f} | {r['appel_rays']:7d} {r['t_appel']:6.3f} "
              f"{r['t_appel'] / r['t_rays']:5.2f}x {r['wrong_appel']:6.4f} | {r['t_gbuffer']:7.3f} "
              f"{r['t_lookup']:6.3f} {z_total / r['t_rays']:5.2f}x {r['t_lookup'] / r['t_rays']:5.2f}x "
              f"{r['wrong_z']:6.4f}", flush=True)
    print(EXPLAIN_VISIBILITY)
    print()


EXPLAIN_VISIBILITY = """\
(x rays = the method's time / one ray per segment: below 1 is cheaper. w/o G = the z-buffer when the G-buffer is
made anyway (fills). hidden = hidden lines drawn, so every segment needs its full QI. One ray per segment costs in
proportion to the segments (and with hidden lines a ray is cast again past every surface hit). Appel casts a ray
per chain and at every break the image crossings do not explain, then the same bisection near cusps. On these
dense meshes such breaks are everywhere (every vertex where a contour's carrying faces turn front/back is a cusp
candidate, and a run whose last ray disagrees gets a ray per segment), so it casts nearly as many rays as
segments, and the crossing bookkeeping costs about what the rays it saves would: it is not cheaper on visible
lines, comes level with hidden lines (its rays do not re-cast, their count stays while the per-segment rays
double), and on scans, whose contours are full of cusps, it casts more rays than segments. The z-buffer pays
for the image, not the segments: a ray per pixel for the G-buffer, then one lookup per segment, far cheaper than
a ray. It is cheaper overall only where segments outnumber pixels (the bunnies' mesh silhouettes at 512 px) or
the G-buffer is made anyway, and it is the least accurate: visible/hidden only, wrong within a pixel or so of
every outline, a large share of the length on dense scan silhouettes.)"""
