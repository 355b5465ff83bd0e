"""Vertex and face order change nothing that can be seen.

Each model is written again with its vertices and faces shuffled and every face's corners
rotated (the winding is kept), rendered through the CLI, and its visible lines compared with
the original's by the symmetric Hausdorff distance between densely sampled polylines.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial import cKDTree

from nprcli.cli.app import main
from nprcli.mesh.load import load_objects

MODELS = Path(__file__).resolve().parents[2] / "shared" / "models"
STEP_PX = 0.01


def _shuffled_obj(src: Path, dst: Path, seed: int) -> Path:
    rng = np.random.default_rng(seed)
    out, base = [], 0
    for o in load_objects(src):
        pv = rng.permutation(len(o.vertices))
        inv = np.empty_like(pv)
        inv[pv] = np.arange(len(pv))
        f = inv[o.faces][rng.permutation(len(o.faces))]
        roll = rng.integers(0, 3, len(f))
        f = f[np.arange(len(f))[:, None], (np.arange(3)[None, :] + roll[:, None]) % 3]
        out.append(f"o {o.name}")
        out += [f"v {x!r} {y!r} {z!r}" for x, y, z in o.vertices[pv].tolist()]
        out += [f"f {a + 1 + base} {b + 1 + base} {c + 1 + base}" for a, b, c in f.tolist()]
        base += len(pv)
    dst.write_text("\n".join(out) + "\n")
    return dst


def _visible_samples(path: Path) -> np.ndarray:
    doc = json.loads(path.read_text())
    parts = []
    for s in doc["strokes"]:
        if s["qi"] != 0:
            continue
        p = np.asarray(s["points"], float)
        seg = np.diff(p, axis=0)
        n = np.maximum(np.ceil(np.hypot(*seg.T) / STEP_PX).astype(int), 1)
        t = np.concatenate([np.arange(k) / k for k in n])
        start = np.repeat(p[:-1], n, axis=0)
        parts.append(start + t[:, None] * np.repeat(seg, n, axis=0))
        parts.append(p[-1:])
    return np.concatenate(parts)


def _render(model: Path, out: Path, *args) -> Path:
    res = CliRunner().invoke(main, ["render", str(model), "-o", str(out), *args], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return out


def hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    return float(max(cKDTree(b).query(a)[0].max(), cKDTree(a).query(b)[0].max()))


@pytest.mark.parametrize("name,args", [
    ("stanford-bunny.obj", ()),
    ("suzanne.obj", ()),                     # coarse: refinement, cusps on small loops
    ("truck.obj", ("--size", "900x900")),    # non-manifold edges, inconsistent winding
    ("fandisk.obj", ("--view", "200,-30")),
])
def test_permuted_model_draws_the_same(name, args, tmp_path):
    src = MODELS / name
    if not src.exists():
        pytest.skip(f"shared model missing: {src}")
    a = _render(src, tmp_path / "a.json", *args)
    b = _render(_shuffled_obj(src, tmp_path / "shuffled.obj", 7), tmp_path / "b.json", *args)
    d = hausdorff(_visible_samples(a), _visible_samples(b))
    assert d < 0.05, f"{name}: visible lines moved by {d:.3f} px when vertices and faces were shuffled"
