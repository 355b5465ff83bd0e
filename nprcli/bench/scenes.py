"""Scenes with analytic ground truth and the measures the accuracy sweeps share: a unit
sphere in perspective, a torus in orthographic view, two spheres occluding each other; the
Hausdorff distance of drawn lines to the truth; best-of-N timing."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from nprcli.camera import Camera
from nprcli.mesh.shapes import as_mesh, icosphere, torus

SIZE = 1000


@dataclass
class Row:
    knob: str
    setting: str
    error: float
    error_unit: str
    seconds: float
    scene: str = ""
    length_ratio: float = float("nan")
    rays: int = 0


# --- ground truth ------------------------------------------------------------------------
def sphere_scene(sub: int):
    cam = Camera([0.0, 0.0, 4.0], [0, 0, 0], [0, 1, 0], SIZE, SIZE, 30.0)
    radius_px = 0.5 * SIZE * np.tan(np.arcsin(0.25)) / np.tan(np.radians(15))
    t = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    truth = [np.stack([SIZE / 2 + radius_px * np.cos(t), SIZE / 2 + radius_px * np.sin(t)], 1)]
    return as_mesh(icosphere(sub)), cam, truth


TORUS_VIEW = np.array([0.0, -np.cos(np.radians(35)), -np.sin(np.radians(35))])  # forward direction


def torus_scene(n_major: int, major=1.0, minor=0.4):
    fwd = TORUS_VIEW / np.linalg.norm(TORUS_VIEW)
    cam = Camera(-3 * fwd, [0, 0, 0], [0, 0, 1], SIZE, SIZE, 30.0, ortho=True, ortho_height=3.2)
    u = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    w = -fwd  # toward the viewer; contour where n·w = 0
    truth = []
    base = np.arctan2(-(np.cos(u) * w[0] + np.sin(u) * w[1]), w[2])
    for k in (0, 1):
        v = base + k * np.pi
        p = np.stack([(major + minor * np.cos(v)) * np.cos(u), (major + minor * np.cos(v)) * np.sin(u),
                      minor * np.sin(v)], 1)
        truth.append(cam.project(p)[0])
    return as_mesh(torus(major, minor, n_major, max(6, n_major // 2))), cam, truth


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(P,) distance from each point to the nearest of segments a→b (S, 2), chunked."""
    out = np.full(len(p), np.inf)
    ab = b - a
    ll = np.maximum((ab * ab).sum(1), 1e-300)
    for s in range(0, len(p), 512):
        q = p[s:s + 512, None, :]
        t = np.clip(((q - a) * ab).sum(-1) / ll, 0, 1)
        d = np.linalg.norm(q - (a + t[..., None] * ab), axis=-1)
        out[s:s + 512] = d.min(axis=1)
    return out


def hausdorff(drawn: list[np.ndarray], truth: list[np.ndarray], closed_truth=True) -> float:
    """Symmetric Hausdorff distance (px) between drawn polylines and closed truth polylines."""
    da = np.concatenate([d[:-1] for d in drawn if len(d) > 1])
    db = np.concatenate([d[1:] for d in drawn if len(d) > 1])
    ta = np.concatenate([t for t in truth])
    tb = np.concatenate([np.roll(t, -1, axis=0) for t in truth])
    samples = np.concatenate([da, 0.5 * (da + db)])
    to_truth = _point_segment_distance(samples, ta, tb).max()
    to_drawn = _point_segment_distance(ta, da, db).max()
    return float(max(to_truth, to_drawn))


def _length(lines: list[np.ndarray], closed: bool) -> float:
    total = 0.0
    for line in lines:
        seg = np.diff(np.vstack([line, line[:1]]) if closed else line, axis=0)
        total += float(np.hypot(seg[:, 0], seg[:, 1]).sum())
    return total


def _time(fn, repeat: int):
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


# --- knobs -------------------------------------------------------------------------------
def two_sphere_truth(n: int = 200000) -> float:
    """Hidden fraction of sphere A's contour (unit circle, orthographic along -z) behind sphere B
    (centre (1.2, 0, 1.5), radius 0.8): the arc inside B's image disc."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return float(np.mean(np.hypot(np.cos(t) - 1.2, np.sin(t)) < 0.8))


def two_sphere_scene(sub: int):
    mesh = as_mesh(icosphere(sub), icosphere(sub, 0.8, (1.2, 0.0, 1.5)))
    cam = Camera([0.0, 0.0, 10.0], [0, 0, 0], [0, 1, 0], SIZE, SIZE, 30.0, ortho=True, ortho_height=4.5)
    return mesh, cam
