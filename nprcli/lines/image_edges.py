"""Image-space edges: Sobel gradients + threshold on a shaded image, a depth buffer, a normal map
or their combination, thinned by non-maximum suppression and traced into sub-pixel polylines.

Every channel is smoothed (Gaussian, ``sigma`` px), differentiated with the Sobel operator
(normalized so that a step of height h gives magnitude h) and divided by its threshold; the
channels' gradients are summed into a 2x2 structure tensor per pixel, whose largest eigenvalue
gives the edge strength (>= 1 is an edge) and whose eigenvector the direction across the edge.
Multi-channel inputs (RGB, normal maps, the combination) need no special case.

Thin edges: a pixel is kept when its strength is a maximum across the edge (compared with the
bilinearly sampled strength one pixel either side). Its position is refined across the edge by
a parabola through those three samples. Edge pixels are linked 8-connected (diagonal links
dropped where a 4-connected path exists, so staircases do not make junctions) and walked from
ends and junctions, then around closed loops.

Coordinates are pixels, origin top left, y down, pixel (row i, col j) centred at (j + .5, i + .5),
like :mod:`nprcli.camera`.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

MODES = ("color", "depth", "normal", "combined")
# thresholds per channel, in the channel's own units per pixel of step:
#   color: shade (0..1); depth: relative disparity zmin/z (background 0); normal: |Δn| (unit
#   normals, 2 sin(θ/2) for a crease of angle θ, 0.3 ≈ 17°)
DEFAULT_THRESHOLDS = {"color": 0.1, "depth": 0.02, "normal": 0.3}
DEFAULT_SIGMA = 1.0
MIN_POINTS = 3          # traced polylines with fewer edge pixels are dropped (speckle)


# --- channels ---------------------------------------------------------------------------
def depth_channel(depth: np.ndarray) -> np.ndarray:
    """Relative disparity zmin / z: 1 at the nearest surface, 0 for the background (inf).
    Disparity is linear across a plane in perspective, so faces give a near-constant gradient
    and only real depth jumps stand out; dividing by the nearest depth makes it scale-free."""
    finite = np.isfinite(depth) & (depth > 0)
    if not finite.any():
        return np.zeros(depth.shape)
    zmin = float(depth[finite].min())
    return np.where(finite, zmin / np.where(finite, depth, 1.0), 0.0)


def gbuffer_channels(gb, mode: str, thresholds: dict | None = None, image: np.ndarray | None = None):
    """[(channels (H, W, C), threshold)] for a mode. ``image`` replaces gb.shade as the colour
    channel (e.g. a textured render)."""
    if mode not in MODES:
        raise ValueError(f"unknown edge mode '{mode}' (known: {', '.join(MODES)})")
    th = dict(DEFAULT_THRESHOLDS)
    th.update(thresholds or {})
    out = []
    if mode in ("color", "combined"):
        img = gb.shade if image is None else _as_float_image(image)
        out.append((img if img.ndim == 3 else img[..., None], th["color"]))
    if mode in ("depth", "combined"):
        out.append((depth_channel(gb.depth)[..., None], th["depth"]))
    if mode in ("normal", "combined"):
        out.append((np.asarray(gb.normal, np.float64), th["normal"]))
    return out


def _as_float_image(img: np.ndarray) -> np.ndarray:
    a = np.asarray(img)
    if a.dtype == np.uint8:
        return a.astype(np.float64) / 255.0
    if a.dtype == np.uint16:
        return a.astype(np.float64) / 65535.0
    return a.astype(np.float64)


# --- gradients ----------------------------------------------------------------------------
def structure_tensor(channels, sigma: float):
    """Sum over channels of (g/threshold)(g/threshold)^T. channels: [((H, W, C), threshold)].
    Returns (jxx, jxy, jyy) (H, W)."""
    jxx = jxy = jyy = 0.0
    for arr, th in channels:
        arr = np.asarray(arr, np.float64)
        for c in range(arr.shape[2]):
            ch = arr[..., c]
            if sigma > 0:
                ch = ndimage.gaussian_filter(ch, sigma, mode="nearest")
            gx = ndimage.sobel(ch, axis=1, mode="nearest") / (4.0 * th)
            gy = ndimage.sobel(ch, axis=0, mode="nearest") / (4.0 * th)
            jxx = jxx + gx * gx
            jxy = jxy + gx * gy
            jyy = jyy + gy * gy
    return jxx, jxy, jyy


def edge_strength(channels, sigma: float):
    """(strength (H, W), direction (H, W, 2) unit (x, y) across the edge)."""
    jxx, jxy, jyy = structure_tensor(channels, sigma)
    tr = jxx + jyy
    disc = np.sqrt(np.maximum(0.25 * (jxx - jyy) ** 2 + jxy ** 2, 0.0))
    lam = 0.5 * tr + disc
    # eigenvector of the largest eigenvalue: (jxy, lam - jxx) or (lam - jyy, jxy)
    a = np.stack([jxy, lam - jxx], -1)
    b = np.stack([lam - jyy, jxy], -1)
    use_b = np.linalg.norm(b, axis=-1) > np.linalg.norm(a, axis=-1)
    v = np.where(use_b[..., None], b, a)
    nv = np.linalg.norm(v, axis=-1, keepdims=True)
    v = np.where(nv > 1e-300, v / np.maximum(nv, 1e-300), np.array([1.0, 0.0]))
    return np.sqrt(np.maximum(lam, 0.0)), v


def _sample(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples at pixel-index coordinates (x = col, y = row), clamped at the border."""
    return ndimage.map_coordinates(img, [y, x], order=1, mode="nearest")


def thin_edges(strength: np.ndarray, direction: np.ndarray):
    """Non-maximum suppression across the edge. Returns (keep mask (H, W), sub-pixel offset (H, W)
    along ``direction``, in pixels)."""
    h, w = strength.shape
    ii, jj = np.nonzero(strength >= 1.0)
    keep = np.zeros((h, w), bool)
    offset = np.zeros((h, w))
    if len(ii) == 0:
        return keep, offset
    dx, dy = direction[ii, jj, 0], direction[ii, jj, 1]
    m0 = strength[ii, jj]
    mp = _sample(strength, jj + dx, ii + dy)
    mm = _sample(strength, jj - dx, ii - dy)
    # ties (a step between two pixels gives two equal maxima): keep the one on the minus side
    ok = (m0 >= mp) & (m0 > mm)
    den = mm - 2 * m0 + mp
    off = np.where(den < -1e-12, 0.5 * (mm - mp) / np.where(den < -1e-12, den, -1.0), 0.0)
    keep[ii[ok], jj[ok]] = True
    offset[ii[ok], jj[ok]] = np.clip(off[ok], -1.0, 1.0)
    return keep, offset


# --- tracing ----------------------------------------------------------------------------
_N8 = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


def trace_polylines(mask: np.ndarray, points: np.ndarray, min_points: int = MIN_POINTS) -> list[np.ndarray]:
    """Link edge pixels into polylines. mask: (H, W) bool; points: (H, W, 2) position of each
    pixel's edge point. Returns [(N, 2) float]; closed loops repeat their first point."""
    h, w = mask.shape
    ii, jj = np.nonzero(mask)
    n = len(ii)
    if n == 0:
        return []
    index = np.full((h + 2, w + 2), -1, np.int64)   # padded: no bounds checks
    index[ii + 1, jj + 1] = np.arange(n)
    nb = np.full((n, 8), -1, np.int64)
    for k, (di, dj) in enumerate(_N8):
        nb[:, k] = index[ii + 1 + di, jj + 1 + dj]
    # drop a diagonal link when one of the two 4-neighbours it skips is an edge pixel
    for k, (di, dj) in enumerate(_N8):
        if di and dj:
            via = (index[ii + 1 + di, jj + 1] >= 0) | (index[ii + 1, jj + 1 + dj] >= 0)
            nb[via, k] = -1
    adj = [row[row >= 0].tolist() for row in nb]
    deg = np.array([len(a) for a in adj])
    used = set()

    def link(a, b):
        return (a, b) if a < b else (b, a)

    lines = []

    def walk(start, nxt):
        path = [start]
        prev, cur = start, nxt
        used.add(link(prev, cur))
        while True:
            path.append(cur)
            if deg[cur] != 2 or cur == start:
                break
            cand = [q for q in adj[cur] if q != prev and link(cur, q) not in used]
            if not cand:
                break
            prev, cur = cur, cand[0]
            used.add(link(prev, cur))
        return path

    for s in np.flatnonzero(deg != 2).tolist():
        for q in adj[s]:
            if link(s, q) not in used:
                lines.append(walk(s, q))
    for s in np.flatnonzero(deg == 2).tolist():
        for q in adj[s]:
            if link(s, q) not in used:
                lines.append(walk(s, q))       # a loop: ends back at s
    out = []
    for p in lines:
        if len(p) >= min_points or (len(p) > 1 and p[0] == p[-1] and len(p) > 3):
            idx = np.asarray(p)
            out.append(points[ii[idx], jj[idx]].astype(np.float64))
    return out


# --- public -----------------------------------------------------------------------------
def edges_from_channels(channels, sigma: float = DEFAULT_SIGMA, min_points: int = MIN_POINTS):
    """(edge image (H, W) uint8, 255 on edge pixels; polylines [(N, 2)] in pixels)."""
    strength, direction = edge_strength(channels, sigma)
    keep, offset = thin_edges(strength, direction)
    h, w = strength.shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    pts = np.stack([xx + 0.5, yy + 0.5], -1) + offset[..., None] * direction
    polylines = trace_polylines(keep, pts, min_points)
    return (keep * 255).astype(np.uint8), polylines


def detect_edges(gray: np.ndarray, threshold: float = DEFAULT_THRESHOLDS["color"],
                 sigma: float = DEFAULT_SIGMA, min_points: int = MIN_POINTS):
    """The plain detector on any image: (H, W) or (H, W, C), uint8/uint16 (scaled to 0..1) or
    float. threshold: gradient per step, in those 0..1 units. Returns (edge_img, polylines)."""
    img = _as_float_image(gray)
    if img.ndim == 2:
        img = img[..., None]
    if img.ndim != 3 or img.shape[0] < 2 or img.shape[1] < 2:
        raise ValueError(f"expected an (H, W) or (H, W, C) image, got shape {np.shape(gray)}")
    if img.shape[2] == 4:  # RGBA: composite over white
        a = img[..., 3:4]
        img = img[..., :3] * a + (1 - a)
    if not threshold > 0:
        raise ValueError(f"threshold must be > 0, got {threshold}")
    return edges_from_channels([(img, float(threshold))], sigma, min_points)


def image_edge_polylines(gb, mode: str = "combined", threshold: float | dict | None = None,
                         sigma: float = DEFAULT_SIGMA, image: np.ndarray | None = None,
                         min_points: int = MIN_POINTS):
    """Edges of a :class:`~nprcli.gbuffer.GBuffer`: mode color (gb.shade, or ``image``), depth
    (relative disparity), normal (normal map) or combined (all three). threshold: a float for
    a single mode (that channel's units), or a dict of per-channel thresholds; a float with
    ``combined`` scales all three defaults. Returns (edge_img uint8, polylines)."""
    if isinstance(threshold, dict):
        th = threshold
    elif threshold is None:
        th = None
    elif mode == "combined":
        th = {k: v * float(threshold) for k, v in DEFAULT_THRESHOLDS.items()}
    else:
        th = {mode: float(threshold)}
    return edges_from_channels(gbuffer_channels(gb, mode, th, image), sigma, min_points)


def polylines_to_segments(polylines: list[np.ndarray]):
    """(a (S, 2), b (S, 2)) consecutive point pairs of all polylines (for distance tests)."""
    a = [p[:-1] for p in polylines if len(p) > 1]
    b = [p[1:] for p in polylines if len(p) > 1]
    if not a:
        return np.zeros((0, 2)), np.zeros((0, 2))
    return np.concatenate(a), np.concatenate(b)


def headlight_shade(gb, camera) -> np.ndarray:
    """(H, W) diffuse shade n·v under a light at the eye (0 where empty), from the G-buffer's
    normals and hit points: a shaded image for the colour channel that does not depend on the
    G-buffer's own lighting."""
    if camera.ortho:
        v = np.broadcast_to(-camera.forward, gb.normal.shape)
    else:
        v = camera.eye - np.asarray(gb.point, np.float64)
        v = v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)
    shade = np.clip(np.einsum("ijk,ijk->ij", gb.normal, v), 0.0, 1.0)
    return np.where(gb.face >= 0, shade, 0.0)
