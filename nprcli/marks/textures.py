"""Stroke textures: procedural ink textures (pencil grain, brush, charcoal, felt pen) and PNG files.

A texture is a small float32 array ``(H, W)`` of ink coverage in 0..1 (1 = full ink).  Rows run
*across* the stroke (row 0 at the stroke's left edge, as seen on screen travelling along it),
columns *along* it; textures repeat along the stroke, so procedural ones are periodic in x.
The default size is 32 x 256 (aspect 8: one tile covers eight stroke widths).

Procedural textures are deterministic functions of ``(type, seed)``.  PNG textures: the image's
width runs along the stroke; ink is the alpha channel when the image has any transparency, else
its darkness (1 - luminance).

Each texture carries a mip chain (2x box reductions) so PNG output samples it with bilinear
filtering at a level matching the stroke width on the supersampled canvas, and a *profile*
(column-average coverage, smoothed, max 1) that SVG output uses to modulate the outline width.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nprcli.errors import NprError

SIZE = (32, 256)  # (across, along)
MAX_IMAGE_SIDE = 2048
PROCEDURAL = ("pencil", "brush", "charcoal", "felt")


@dataclass(frozen=True)
class Texture:
    """Loaded texture: ``levels[0]`` (H, W) coverage, then 2x reductions; ``profile`` (W,)."""

    levels: tuple
    profile: np.ndarray
    name: str

    @property
    def shape(self) -> tuple[int, int]:
        return self.levels[0].shape

    @property
    def aspect(self) -> float:
        """Length along / width across of one tile."""
        h, w = self.levels[0].shape
        return w / h

    def level_for(self, across_px: float) -> int:
        """Mip level whose rows are about one (supersampled) pixel high on a stroke this wide."""
        h = self.levels[0].shape[0]
        k = int(round(math.log2(max(h / max(across_px, 1e-6), 1.0))))
        return min(k, len(self.levels) - 1)


# ------------------------------------------------------------- procedural ---

def _gauss1d(a: np.ndarray, sigma: float, axis: int, wrap: bool) -> np.ndarray:
    """Gaussian blur along one axis by FFT: periodic (``wrap``) or with mirrored ends."""
    if sigma <= 0:
        return a
    a = np.moveaxis(np.asarray(a, np.float64), axis, -1)
    n = a.shape[-1]
    pad = 0
    if not wrap and n > 1:
        pad = min(int(3 * sigma) + 1, n - 1)
        a = np.concatenate([a[..., pad:0:-1], a, a[..., -2:-pad - 2:-1]], axis=-1)
    m = a.shape[-1]
    g = np.exp(-2.0 * (np.pi * np.fft.rfftfreq(m) * sigma) ** 2)
    out = np.fft.irfft(np.fft.rfft(a, axis=-1) * g, m, axis=-1)[..., pad:pad + n]
    return np.moveaxis(out, -1, axis)


def _blur(a: np.ndarray, sy: float, sx: float) -> np.ndarray:
    """Gaussian blur, periodic along x (columns), mirrored across y (rows)."""
    return _gauss1d(_gauss1d(a, sx, 1, True), sy, 0, False)


def _noise(rng, shape, sy, sx) -> np.ndarray:
    n = _blur(rng.standard_normal(shape), sy, sx)
    return (n - n.mean()) / max(n.std(), 1e-12)


def _noise1(rng, n, sigma) -> np.ndarray:
    x = _gauss1d(rng.standard_normal(n), sigma, 0, True)
    return (x - x.mean()) / max(x.std(), 1e-12)


def _smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def _edges(rng, shape, ragged: float, soft: float) -> np.ndarray:
    """Across-the-stroke envelope in 0..1 with ragged (noisy along x) edges."""
    h, w = shape
    v = (np.arange(h) + 0.5) / h
    top = ragged * _smoothstep(-2.0, 2.0, _noise1(rng, w, 5.0))
    bot = ragged * _smoothstep(-2.0, 2.0, _noise1(rng, w, 5.0))
    d_top = v[:, None] - top[None, :]
    d_bot = (1 - v)[:, None] - bot[None, :]
    return _smoothstep(0.0, soft, d_top) * _smoothstep(0.0, soft, d_bot)


def procedural(kind: str, seed: int = 0, shape: tuple[int, int] = SIZE) -> np.ndarray:
    """A (H, W) float32 coverage texture, periodic along W; deterministic from (kind, seed)."""
    if kind not in PROCEDURAL:
        raise ValueError(f"unknown procedural texture {kind!r} (known: {', '.join(PROCEDURAL)})")
    rng = np.random.default_rng([PROCEDURAL.index(kind), int(seed)])
    h, w = shape
    if kind == "pencil":
        # graphite on paper: fine grain streaked along the stroke, soft, slightly light edges
        grain = _noise(rng, shape, 0.6, 2.0)
        paper = _noise(rng, shape, 1.2, 1.2)
        t = 0.7 + 0.2 * grain + 0.12 * paper
        t = _smoothstep(0.1, 0.95, t) * 0.85 + 0.1
        t *= _edges(rng, shape, 0.1, 0.3)
    elif kind == "brush":
        # bristle streaks (per-row density, long along x) with a few dry-brush gaps
        rows = 0.88 + 0.12 * _smoothstep(-1.0, 1.0, _noise1(rng, h, 1.0))
        streak = _noise(rng, shape, 0.5, 24.0)
        dry = _noise(rng, shape, 0.8, 10.0)
        vv = np.abs((np.arange(h) + 0.5) / h - 0.5)[:, None] * 2  # 0 centre .. 1 edge
        gaps = _smoothstep(-2.2 + 1.2 * vv, -1.6 + 1.2 * vv, dry)  # dry gaps mostly near the edges
        t = rows[:, None] * (0.92 + 0.08 * np.clip(streak, -2, 2) / 2) * (0.3 + 0.7 * gaps)
        t *= _edges(rng, shape, 0.12, 0.08)
    elif kind == "charcoal":
        # coarse grain with blotches and broken, very ragged edges
        grain = _noise(rng, shape, 1.0, 1.6)
        blot = _noise(rng, shape, 3.0, 14.0)
        t = _smoothstep(-1.1, 0.4, 0.7 * grain + 0.45 * blot + 0.5)
        t = 0.15 + 0.85 * t
        t *= _edges(rng, shape, 0.18, 0.15)
    else:  # felt
        # nearly uniform ink, slightly darker edges where it pools, faint streaks
        vv = np.abs((np.arange(h) + 0.5) / h - 0.5)[:, None] * 2
        t = 0.86 + 0.1 * vv ** 3 + 0.03 * _noise(rng, shape, 0.5, 16.0)
        t = t * _edges(rng, shape, 0.04, 0.1)
    return np.clip(t, 0.0, 1.0).astype(np.float32)


# ------------------------------------------------------------------ files ---

def load_png(path: Path) -> np.ndarray:
    """A PNG (any mode) -> (H, W) float32 coverage; one-line NprError naming the file."""
    from PIL import Image
    try:
        with Image.open(path) as im:
            im.load()
            img = im
            has_alpha = img.mode in ("RGBA", "LA", "PA") or (img.mode == "P" and "transparency" in img.info)
            rgba = img.convert("RGBA")
    except FileNotFoundError:
        raise NprError(f"{path}: texture file not found") from None
    except Exception as e:  # noqa: BLE001 - any decode problem is the file's
        raise NprError(f"{path}: cannot read texture image: {e}".replace("\n", " ")) from None
    if max(rgba.size) > MAX_IMAGE_SIDE:
        f = MAX_IMAGE_SIDE / max(rgba.size)
        rgba = rgba.resize((max(1, round(rgba.width * f)), max(1, round(rgba.height * f))), Image.BOX)
    a = np.asarray(rgba, np.float32) / 255.0
    if has_alpha and (a[..., 3] < 1).any():
        return np.ascontiguousarray(a[..., 3])
    lum = a[..., 0] * 0.299 + a[..., 1] * 0.587 + a[..., 2] * 0.114
    return np.ascontiguousarray(1.0 - lum)


def _mips(t: np.ndarray) -> tuple:
    levels = [t]
    while min(levels[-1].shape) >= 2:
        a = levels[-1]
        h, w = a.shape
        if h % 2:
            a = np.vstack([a, a[-1:]])
        if w % 2:
            a = np.hstack([a, a[:, :1]])
        levels.append(a.reshape(a.shape[0] // 2, 2, a.shape[1] // 2, 2).mean(axis=(1, 3)).astype(np.float32))
    return tuple(levels)


def _profile(t: np.ndarray) -> np.ndarray:
    """Column-average coverage along the texture, smoothed over 1/32 of its length, max 1."""
    col = _gauss1d(t.mean(axis=0), max(t.shape[1] / 64.0, 0.5), 0, True)
    return col / max(col.max(), 1e-6)


def make_texture(array: np.ndarray, name: str = "array") -> Texture:
    t = np.clip(np.asarray(array, np.float32), 0.0, 1.0)
    if t.ndim != 2 or min(t.shape) < 1:
        raise ValueError("texture must be a non-empty 2D array")
    return Texture(_mips(t), _profile(t), name)


@functools.lru_cache(maxsize=32)
def _cached(kind: str, seed: int, path: str | None, mtime: float) -> Texture:
    if path is not None:
        return make_texture(load_png(Path(path)), Path(path).name)
    return make_texture(procedural(kind, seed), f"{kind}:{seed}")


def get_texture(spec) -> Texture:
    """The texture of a :class:`nprcli.style.StrokeTexture` (cached; files by path and mtime)."""
    path = getattr(spec, "path", None)
    if path is not None:
        try:
            mtime = Path(path).stat().st_mtime
        except OSError:
            raise NprError(f"{path}: texture file not found") from None
        return _cached("image", 0, str(path), mtime)
    return _cached(spec.type, int(spec.seed), None, 0.0)


# --------------------------------------------------------------- sampling ---

def sample(level: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Bilinear sample of one mip level at texture coordinates u (along, in tiles; wraps) and
    v (across, 0..1; clamped). Texel centres are at (i + 0.5) / size."""
    h, w = level.shape
    x = (np.asarray(u, np.float64) % 1.0) * w - 0.5
    y = np.clip(np.asarray(v, np.float64) * h - 0.5, 0.0, h - 1.0)
    x0 = np.floor(x)
    fx = (x - x0).astype(np.float32)
    x0 = x0.astype(np.int64) % w
    x1 = (x0 + 1) % w
    y0 = np.minimum(y.astype(np.int64), h - 1)
    fy = (y - y0).astype(np.float32)
    y1 = np.minimum(y0 + 1, h - 1)
    flat = level.ravel()
    top = flat[y0 * w + x0] * (1 - fx) + flat[y0 * w + x1] * fx
    bot = flat[y1 * w + x0] * (1 - fx) + flat[y1 * w + x1] * fx
    return top * (1 - fy) + bot * fy


def profile_at(tex: Texture, u: np.ndarray) -> np.ndarray:
    """The texture's width profile (0..1) at u (wraps), linearly interpolated."""
    p = tex.profile
    w = len(p)
    x = (np.asarray(u, np.float64) % 1.0) * w - 0.5
    x0 = np.floor(x)
    f = x - x0
    x0 = x0.astype(np.int64) % w
    return p[x0] * (1 - f) + p[(x0 + 1) % w] * f
