"""G-buffers from Embree: one primary ray per pixel (or per sub-pixel with supersampling).

Gives a depth buffer, a normal map, object and face ids and a shaded image (white matte,
lit from a light given in camera space; default a headlight). Fills, image-space edges and
z-buffer visibility all read from it, and it is only rendered when one of them asks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nprcli.camera import Camera


@dataclass
class GBuffer:
    """depth: (H, W) camera depth, inf where no surface; normal: (H, W, 3) unit world normal
    (zero where empty), interpolated from the corner normals; face, obj: (H, W) int, -1 where
    empty; shade: (H, W) diffuse n·l in [0, 1] (0 where empty); point: (H, W, 3) world hit;
    coverage: (H, W) fraction of sub-samples that hit a surface."""

    depth: np.ndarray
    normal: np.ndarray
    face: np.ndarray
    obj: np.ndarray
    shade: np.ndarray
    point: np.ndarray
    coverage: np.ndarray

    @property
    def mask(self) -> np.ndarray:
        return self.face >= 0


def pixel_rays(camera: Camera, ss: int = 1):
    """Origins and unit directions (H*ss, W*ss, 3) through sub-pixel centres."""
    h, w = camera.height * ss, camera.width * ss
    ys = (np.arange(h) + 0.5) / ss
    xs = (np.arange(w) + 0.5) / ss
    px, py = np.meshgrid(xs, ys)
    if camera.ortho:
        scale = camera.ortho_height / camera.height
        off_x = (px - 0.5 * camera.width) * scale
        off_y = (0.5 * camera.height - py) * scale
        origin = camera.eye + off_x[..., None] * camera.right + off_y[..., None] * camera.true_up
        d = np.broadcast_to(camera.forward, origin.shape).copy()
        return origin, d
    x = (px - 0.5 * camera.width) / camera.focal
    y = (0.5 * camera.height - py) / camera.focal
    d = camera.forward + x[..., None] * camera.right + y[..., None] * camera.true_up
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return np.broadcast_to(camera.eye, d.shape).copy(), d


def render_gbuffer(caster, corner_normals: np.ndarray, camera: Camera, ss: int = 1,
                   light_camera=(0.0, 0.0, 1.0)) -> GBuffer:
    """Cast the primary rays and resolve them into buffers at the image size.

    caster: a RayCaster over the mesh; corner_normals: (F, 3, 3). Sub-samples are averaged
    (depth over the hits only, normals renormalized); ids come from the sub-sample nearest the
    pixel centre."""
    mesh = caster.mesh
    origin, d = pixel_rays(camera, ss)
    shape = origin.shape[:2]
    o = caster.to_local(origin.reshape(-1, 3))
    dd = d.reshape(-1, 3)
    far = np.full(len(o), 1e30)
    caster.rays_cast += len(o)
    res = caster.scene.run(o.astype(np.float32), dd.astype(np.float32), dists=far.astype(np.float32), output=1)
    face = res["primID"].astype(np.int64)
    hit = face >= 0
    t = np.where(hit, res["tfar"].astype(np.float64) / caster.scale, np.inf)
    u, v = res["u"].astype(np.float64), res["v"].astype(np.float64)
    f = np.maximum(face, 0)
    cn = corner_normals[f]
    n = (1 - u - v)[:, None] * cn[:, 0] + u[:, None] * cn[:, 1] + v[:, None] * cn[:, 2]
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    # normals face the viewer (two-sided shading of open or flipped surfaces)
    flip = np.einsum("ij,ij->i", n, dd) > 0
    n[flip] *= -1
    n[~hit] = 0
    point = origin.reshape(-1, 3) + dd * np.where(hit, t, 0.0)[:, None]
    depth = np.where(hit, (point - camera.eye) @ camera.forward, np.inf)
    light = camera.camera_to_world_direction(light_camera)  # (0, 0, 1): a headlight
    light /= np.linalg.norm(light)
    shade = np.where(hit, np.clip(n @ light, 0.0, 1.0), 0.0)
    obj = np.where(hit, mesh.face_object[f], -1)

    def down(a, how="mean"):
        a = a.reshape(shape[0] // ss, ss, shape[1] // ss, ss, *a.shape[2:])
        return a.mean(axis=(1, 3)) if how == "mean" else a[:, ss // 2, :, ss // 2]

    hits = hit.reshape(shape)
    cov = down(hits.astype(np.float64))
    face = face.reshape(shape)
    obj = obj.reshape(shape)
    if ss == 1:
        depth_img = depth.reshape(shape)
    else:
        dsum = down(np.where(hits, depth.reshape(shape), 0.0)) * ss * ss
        depth_img = np.where(cov > 0, dsum / np.maximum(cov * ss * ss, 1), np.inf)
    nrm = down(n.reshape(*shape, 3))
    nrm /= np.maximum(np.linalg.norm(nrm, axis=-1, keepdims=True), 1e-300)
    return GBuffer(depth_img, nrm, down(face, "pick"), down(obj, "pick"),
                   down(shade.reshape(shape)), down(point.reshape(*shape, 3)), cov)


def normals_from_six_lights(render_lit, camera: Camera) -> np.ndarray:
    """The lecture's construction: a shaded render under each of six directional lights along
    the ±axes gives max(0, n·l); n_x = I(+x) − I(−x) (the opposite light covers the negative
    part), and likewise for y and z. ``render_lit(light_world)`` returns (H, W) intensities."""
    comps = []
    for axis in range(3):
        e = np.zeros(3)
        e[axis] = 1.0
        comps.append(render_lit(e) - render_lit(-e))
    n = np.stack(comps, axis=-1)
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    return np.where(length > 0, n / np.maximum(length, 1e-300), 0.0)
