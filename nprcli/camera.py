"""Pinhole and orthographic cameras. Image coordinates are pixels, origin top left, y down."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_VIEW = (35.0, 20.0)  # azimuth, elevation in degrees: a three-quarter view
MAX_COORD = 1e150  # world coordinates beyond this overflow when squared (distances, normals)


def _unit(v: np.ndarray) -> np.ndarray:
    big = float(np.max(np.abs(v)))   # scaled first: the norm of (1e300, 0, 0) is not inf
    if not np.isfinite(big) or big == 0:
        raise ValueError("zero-length vector")
    v = np.asarray(v, np.float64) / big
    return v / float(np.linalg.norm(v))


@dataclass
class Camera:
    """eye, target, up: (3,) world; fov_deg: vertical field of view (perspective);
    ortho_height: world height of the image (orthographic)."""

    eye: np.ndarray
    target: np.ndarray
    up: np.ndarray
    width: int
    height: int
    fov_deg: float = 30.0
    ortho: bool = False
    ortho_height: float = 1.0

    def __post_init__(self):
        self.eye = np.asarray(self.eye, np.float64)
        self.target = np.asarray(self.target, np.float64)
        if not (np.abs(self.eye).max() <= MAX_COORD and np.abs(self.target).max() <= MAX_COORD):
            raise ValueError(f"the camera position or target is beyond ±{MAX_COORD:g} (or not finite)")
        if not self.ortho and not 0 < self.fov_deg < 180:
            raise ValueError(f"the field of view must be between 0 and 180 degrees, got {self.fov_deg:g}")
        forward = _unit(self.target - self.eye)
        right = np.cross(forward, _unit(np.asarray(self.up, np.float64)))   # a sine: scale-free
        if np.linalg.norm(right) < 1e-12:
            raise ValueError("the up vector is parallel to the view direction")
        right = _unit(right)
        self.forward, self.right = forward, right
        self.true_up = np.cross(right, forward)
        self.rotation = np.stack([right, self.true_up, forward])  # world -> camera rows
        self.focal = 0.5 * self.height / np.tan(np.radians(self.fov_deg) / 2)

    @property
    def pixel_scale(self) -> float:
        """Pixels per world unit at unit depth (perspective) or everywhere (orthographic)."""
        return self.height / self.ortho_height if self.ortho else self.focal

    def pixel_size(self, p: np.ndarray) -> np.ndarray:
        """(N,) world size of one pixel at points p (N, 3)."""
        if self.ortho:
            return np.full(len(p), 1.0 / self.pixel_scale)
        return np.maximum((p - self.eye) @ self.forward, 0.0) / self.pixel_scale

    def to_camera(self, p: np.ndarray) -> np.ndarray:
        """(..., 3) world -> (..., 3) camera frame: x right, y up, z depth along the view."""
        return (p - self.eye) @ self.rotation.T

    def project(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(..., 3) world -> ((..., 2) pixels, (...,) depth). Depth must be > 0 for perspective."""
        c = self.to_camera(p)
        z = c[..., 2]
        if self.ortho:
            s = self.height / self.ortho_height
            x, y = c[..., 0] * s, c[..., 1] * s
        else:
            inv = self.focal / np.where(z > 0, z, np.inf)
            x, y = c[..., 0] * inv, c[..., 1] * inv
        return np.stack([0.5 * self.width + x, 0.5 * self.height - y], axis=-1), z

    def camera_to_world_direction(self, d) -> np.ndarray:
        """A direction given in the style's camera space (x right, y up, z toward the viewer)."""
        d = np.asarray(d, np.float64)
        return d[0] * self.right + d[1] * self.true_up - d[2] * self.forward

    def view_vectors(self, p: np.ndarray) -> np.ndarray:
        """(..., 3) vector from the point toward the viewer (unnormalized for perspective)."""
        if self.ortho:
            return np.broadcast_to(-self.forward, p.shape)
        return self.eye - p

    def view_dot(self, n: np.ndarray, p: np.ndarray) -> np.ndarray:
        """(N,) n · view_vectors(p) for (N, 3) n and p, with the same bits as ``_dot3`` of the
        two, but one component at a time (no (N, 3) temporary)."""
        out = None
        for k in range(3):
            b = -self.forward[k] if self.ortho else self.eye[k] - p[:, k]
            term = n[:, k] * b
            out = term if out is None else np.add(out, term, out=out)
        return out

    def ray_origins(self, p: np.ndarray, back_off: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rays from the eye (or the ortho image plane ``back_off`` behind p) toward points p.

        Returns (origins (N,3), unit directions (N,3), distances (N,) to p).
        """
        if self.ortho:
            d = np.broadcast_to(self.forward, p.shape).copy()
            return p - back_off * d, d, np.full(len(p), back_off)
        v = p - self.eye
        dist = np.linalg.norm(v, axis=1)
        return np.broadcast_to(self.eye, p.shape).copy(), v / np.maximum(dist, 1e-300)[:, None], dist

    def describe(self) -> dict:
        return {"eye": self.eye.tolist(), "target": self.target.tolist(), "up": self.true_up.tolist(),
                "fov": self.fov_deg, "ortho": self.ortho, "width": self.width, "height": self.height}


@np.errstate(over="ignore", invalid="ignore")   # a camera that overflows is refused by Camera itself
def orbit_camera(vertices: np.ndarray, width: int, height: int, view=DEFAULT_VIEW, fov_deg=30.0,
                 ortho=False, margin=0.05, up=(0.0, 1.0, 0.0), target=None, bounds=None) -> Camera:
    """A camera orbiting the bounding-box centre at (azimuth, elevation) degrees, placed so that
    every vertex fits inside the image with ``margin`` (fraction of the image) on each side,
    or ``(margin_x, margin_y)``: fractions of the width and of the height (a margin in mm).
    ``bounds`` (2, 3): the vertices' box, when known."""
    lo, hi = (vertices.min(0), vertices.max(0)) if bounds is None else (bounds[0], bounds[1])
    centre = 0.5 * (lo + hi) if target is None else np.asarray(target, np.float64)
    az, el = np.radians(view[0]), np.radians(view[1])
    up = _unit(np.asarray(up, np.float64))
    # orbit frame: y = up; azimuth about up, measured from +z toward +x
    z_axis = np.array([0.0, 0.0, 1.0]) if abs(up[2]) < 0.9 else np.array([0.0, -1.0, 0.0])
    z_axis = _unit(z_axis - up * (z_axis @ up))
    x_axis = np.cross(up, z_axis)
    direction = np.cos(el) * (np.sin(az) * x_axis + np.cos(az) * z_axis) + np.sin(el) * up
    if abs(np.cos(el)) < 1e-9:  # looking straight down or up: pick another up vector
        up = z_axis
    # fit every vertex (a bounding box's corners are not part of the model's image)
    sample = vertices if len(vertices) <= 400_000 else vertices[:: len(vertices) // 400_000 + 1]
    probe = Camera(centre + direction * (float(np.linalg.norm(hi - lo)) or 1.0), centre, up, width, height,
                   fov_deg, ortho)   # one model size away: a unit step from a far centre may not move
    margin_x, margin_y = margin if isinstance(margin, (tuple, list)) else (margin, margin)
    fill_x, fill_y = max(1e-6, 1.0 - 2.0 * margin_x), max(1e-6, 1.0 - 2.0 * margin_y)
    aspect = width / height
    radius = float(np.linalg.norm(hi - lo)) * 0.5 or 1.0
    if ortho:
        c = (sample - centre) @ probe.rotation.T
        mid_x = 0.5 * (c[:, 0].max() + c[:, 0].min())
        mid_y = 0.5 * (c[:, 1].max() + c[:, 1].min())
        centre = centre + probe.right * mid_x + probe.true_up * mid_y   # centre the image of the model
        half_h = max(0.5 * np.ptp(c[:, 1]) / fill_y, 0.5 * np.ptp(c[:, 0]) / aspect / fill_x)
        half_h = max(half_h, 1e-9 * radius)
        dist = 3.0 * radius + float(np.abs(c[:, 2]).max())
        return Camera(centre + direction * dist, centre, up, width, height, fov_deg, True, 2 * half_h)
    tan_v = np.tan(np.radians(fov_deg) / 2) * fill_y
    tan_h = np.tan(np.radians(fov_deg) / 2) * aspect * fill_x
    dist = radius
    c0 = (sample - centre) @ probe.rotation.T
    start = centre
    for step in range(12):  # fit the distance, then pan so the model's image is centred; repeat
        c = c0 - (centre - start) @ probe.rotation.T   # the pan moves every point alike
        # the point at camera-frame (x, y, z) sits at depth D + z when the eye is at distance D
        need = np.maximum(np.abs(c[:, 0]) / tan_h, np.abs(c[:, 1]) / tan_v) - c[:, 2]
        dist = max(float(need.max()), float(np.max(-c[:, 2])) + 1e-3 * radius, 1e-9 * radius)
        depth = dist + c[:, 2]
        u, v = c[:, 0] / depth, c[:, 1] / depth
        mid_u, mid_v = 0.5 * (u.max() + u.min()), 0.5 * (v.max() + v.min())
        if (abs(mid_u) < 1e-4 * tan_h and abs(mid_v) < 1e-4 * tan_v) or step == 11:
            break
        centre = centre + (probe.right * mid_u + probe.true_up * mid_v) * dist
    return Camera(centre + direction * dist, centre, up, width, height, fov_deg, False)
