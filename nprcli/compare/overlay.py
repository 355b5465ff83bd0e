"""The overlay image of a comparison: lines only in A in one colour, only in B in another, the
lines they share in grey, with a legend."""

from __future__ import annotations

import math

import numpy as np

ONLY_A = (220, 40, 40)    # red
ONLY_B = (30, 90, 230)    # blue
SHARED = (170, 170, 170)  # grey


def _mask(points: np.ndarray, shape: tuple[int, int], scale: float) -> np.ndarray:
    """(H, W) bool: the pixels the points (M, 2) px fall in at ``scale``, thickened to about 2 px."""
    from scipy.ndimage import binary_dilation

    h, w = shape
    ij = np.floor(points * scale).astype(np.int64)
    inside = (ij[:, 0] >= 0) & (ij[:, 0] < w) & (ij[:, 1] >= 0) & (ij[:, 1] < h)
    mask = np.zeros(shape, bool)
    mask[ij[inside, 1], ij[inside, 0]] = True
    return binary_dilation(mask, np.ones((2, 2), bool))


def overlay_image(comparison, scale: float | None = None):
    """A PIL RGB image of the comparison's lines on white, ``scale`` image px per drawing px
    (default: 2 for drawings up to 1000 px, else 1)."""
    from PIL import Image, ImageDraw

    width, height = comparison.size
    scale = scale or (2.0 if max(width, height) <= 1000 else 1.0)
    shape = (max(1, math.ceil(height * scale)), max(1, math.ceil(width * scale)))
    rgb = np.full(shape + (3,), 255, np.uint8)
    shared = np.concatenate([comparison.points_a[~comparison.far_a], comparison.points_b[~comparison.far_b]])
    rgb[_mask(shared, shape, scale)] = SHARED
    rgb[_mask(comparison.points_a[comparison.far_a], shape, scale)] = ONLY_A
    rgb[_mask(comparison.points_b[comparison.far_b], shape, scale)] = ONLY_B
    image = Image.fromarray(rgb, "RGB")
    _legend(ImageDraw.Draw(image), comparison)
    return image


def _legend(draw, comparison) -> None:
    rows = [(ONLY_A, f"only in A: {comparison.a}"), (ONLY_B, f"only in B: {comparison.b}"),
            (SHARED, f"within {comparison.tolerance:g} px")]
    for k, (color, text) in enumerate(rows):
        y = 6 + 14 * k
        draw.rectangle([6, y + 2, 16, y + 10], fill=color)
        draw.text((22, y), text, fill=(0, 0, 0))


def overlay_png(comparison, scale: float | None = None) -> bytes:
    """The overlay as PNG bytes."""
    import io

    buf = io.BytesIO()
    overlay_image(comparison, scale).save(buf, format="PNG")
    return buf.getvalue()
