"""Reading mesh files into plain arrays.

OBJ and OFF are parsed here with numpy (``import trimesh`` alone costs ~0.5 s because it pulls
in scipy, which is more than our whole bunny render budget); PLY, STL, GLB and GLTF go through
trimesh, imported on first use. Every reader returns a list of :class:`RawObject`; scene files
are flattened with their node transforms and each geometry stays a separate object.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import NprError

FAST_FORMATS = {".obj", ".off"}
TRIMESH_FORMATS = {".ply", ".stl", ".glb", ".gltf"}
SUPPORTED = sorted(FAST_FORMATS | TRIMESH_FORMATS)


@dataclass
class RawObject:
    """One object as read from the file.

    vertices: (V, 3) float64; faces: (F, 3) int64 triangles (polygons fan-triangulated).
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray


def load_objects(path: str | os.PathLike) -> list[RawObject]:
    """Read ``path`` and return its objects; raises :class:`NprError` with a one-line message."""
    p = Path(path)
    name = str(path)
    if not p.exists():
        raise NprError(f"{name}: no such file")
    if p.is_dir():
        raise NprError(f"{name}: is a directory, not a mesh file")
    ext = p.suffix.lower()
    if ext not in FAST_FORMATS and ext not in TRIMESH_FORMATS:
        raise NprError(f"{name}: unknown mesh format '{ext or '(none)'}' (supported: {', '.join(SUPPORTED)})")
    try:
        if ext == ".obj":
            objects = _read_obj(p)
        elif ext == ".off":
            objects = _read_off(p)
        else:
            objects = _read_trimesh(p)
    except NprError:
        raise
    except UnicodeDecodeError:
        raise NprError(f"{name}: corrupt {ext[1:].upper()} file (not text)") from None
    except (ValueError, IndexError, KeyError, TypeError, OSError, AttributeError) as exc:
        raise NprError(f"{name}: corrupt {ext[1:].upper()} file ({_short(exc)})") from None
    except Exception as exc:  # third-party readers raise anything
        raise NprError(f"{name}: cannot read {ext[1:].upper()} file ({_short(exc)})") from None
    return _validate(name, objects)


def _short(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    text = text[0] if text else type(exc).__name__
    return text[:160]


def _validate(name: str, objects: list[RawObject]) -> list[RawObject]:
    objects = [o for o in objects if len(o.faces)]
    if not objects:
        raise NprError(f"{name}: the file has no faces (a point cloud, a PLY of triangle strips, or empty)")
    for o in objects:
        if not np.all(np.isfinite(o.vertices)):
            raise NprError(f"{name}: object '{o.name}' has NaN or infinite vertex coordinates")
        if o.faces.min() < 0 or o.faces.max() >= len(o.vertices):
            raise NprError(f"{name}: object '{o.name}' has face indices outside its {len(o.vertices)} vertices")
    return objects


def _fan(polys: list[list[int]]) -> np.ndarray:
    """Fan-triangulate polygons given as index lists; returns (F, 3) int64."""
    by_len: dict[int, list[list[int]]] = {}
    for poly in polys:
        by_len.setdefault(len(poly), []).append(poly)
    tris = []
    for n, group in sorted(by_len.items()):
        if n < 3:
            continue
        a = np.asarray(group, dtype=np.int64)
        for k in range(1, n - 1):
            tris.append(a[:, [0, k, k + 1]])
    if not tris:
        return np.zeros((0, 3), np.int64)
    return np.concatenate(tris)


def _numbers(lines: list[str], dtype) -> tuple[np.ndarray, np.ndarray]:
    """Parse whitespace-separated numbers of many lines at C speed.

    Returns (values (T,), tokens per line (L,)). Tokens are counted from the bytes, so there is
    no Python loop over lines.
    """
    if not lines:
        return np.zeros(0, dtype), np.zeros(0, np.int64)
    joined = "\n".join(lines)
    b = np.frombuffer(joined.encode("ascii", "replace"), np.uint8)
    space = (b == 32) | (b == 9) | (b == 13)
    newline = b == 10
    sep = space | newline
    starts = ~sep & np.concatenate([[True], sep[:-1]])
    line_of = np.cumsum(newline)
    counts = np.bincount(line_of[starts], minlength=len(lines))
    values = np.fromstring(joined, sep=" ", dtype=np.float64 if dtype is float else np.int64)
    if len(values) != int(counts.sum()):  # fromstring stops silently at a bad token
        bad = next((t for t in joined.split() if not _is_number(t, dtype)), "?")
        raise ValueError(f"bad number '{bad[:40]}'")
    return values, counts


def _is_number(token: str, dtype) -> bool:
    try:
        (float if dtype is float else int)(token)
        return True
    except ValueError:
        return False


def _read_obj(p: Path) -> list[RawObject]:
    text = p.read_bytes().decode("utf-8")
    lines = text.splitlines()
    vert_lines = [ln[2:] for ln in lines if ln.startswith("v ")]
    face_lines, breaks = [], []  # breaks: (number of face lines before an 'o', name)
    for ln in lines:
        if ln.startswith("f "):
            face_lines.append(ln[2:])
        elif ln.startswith("o "):
            breaks.append((len(face_lines), ln[2:].strip()))
    v, vcount = _numbers(vert_lines, float)
    if len(vcount) and vcount.min() < 3:
        raise NprError(f"{p}: corrupt OBJ file (a 'v' line has fewer than 3 coordinates)")
    if len(vcount) and (vcount == vcount[0]).all():
        vertices = v.reshape(len(vcount), -1)[:, :3]
    else:
        ends = np.cumsum(vcount)
        first = ends - vcount
        vertices = np.stack([v[first], v[first + 1], v[first + 2]], axis=1) if len(vcount) else np.zeros((0, 3))
    stripped = [re.sub(r"/\S*", "", ln) for ln in face_lines] if any("/" in ln for ln in face_lines[:1000] + face_lines[-10:]) else face_lines
    if stripped is face_lines and any("/" in ln for ln in face_lines):
        stripped = [re.sub(r"/\S*", "", ln) for ln in face_lines]
    idx, fcount = _numbers(stripped, int)
    nv = len(vertices)
    idx = np.where(idx > 0, idx - 1, nv + idx)
    # objects: split the face lines at 'o' statements
    cuts = [(0, p.stem)] + [(k, name or f"object{i + 1}") for i, (k, name) in enumerate(breaks)]
    cuts.append((len(face_lines), ""))
    line_start = np.concatenate([[0], np.cumsum(fcount)])
    result = []
    for (a, name), (b, _) in zip(cuts[:-1], cuts[1:]):
        if b <= a:
            continue
        faces = _fan_flat(idx[line_start[a]:line_start[b]], fcount[a:b])
        if len(faces):
            result.append(RawObject(name, vertices, faces))
    if len(result) == 1 and len(cuts) > 2:
        result[0].name = result[0].name
    return [_compact(o) for o in result] if len(result) > 1 else result


def _fan_flat(idx: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Fan-triangulate polygons given as a flat index array and vertices per polygon."""
    ok = counts >= 3
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])[ok]
    counts = counts[ok]
    ntri = counts - 2
    poly = np.repeat(np.arange(len(counts)), ntri)
    k = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri)
    base = start[poly]
    return np.stack([idx[base], idx[base + k + 1], idx[base + k + 2]], axis=1).astype(np.int64)


def _compact(o: RawObject) -> RawObject:
    """Keep only the vertices an object references (OBJ objects share one vertex list)."""
    used, inverse = np.unique(o.faces, return_inverse=True)
    return RawObject(o.name, o.vertices[used], inverse.reshape(-1, 3).astype(np.int64))


def _read_off(p: Path) -> list[RawObject]:
    lines = [ln.split("#", 1)[0].strip() for ln in p.read_bytes().decode("utf-8").splitlines()]
    lines = [ln for ln in lines if ln]
    if not lines or not lines[0].upper().endswith("OFF"):
        raise NprError(f"{p}: corrupt OFF file (missing OFF header)")
    head = lines[0][:-3].split() if len(lines[0]) > 3 else []
    rest = lines[1:]
    if not head:
        head, rest = rest[0].split(), rest[1:]
    nv, nf = int(head[0]), int(head[1])
    if len(rest) < nv + nf:
        raise NprError(f"{p}: corrupt OFF file (expected {nv} vertices and {nf} faces, file is truncated)")
    vertices = np.array([ln.split()[:3] for ln in rest[:nv]], dtype=np.float64).reshape(-1, 3)
    polys = []
    for ln in rest[nv:nv + nf]:
        tok = ln.split()
        n = int(tok[0])
        polys.append([int(t) for t in tok[1:1 + n]])
    return [RawObject(p.stem, vertices, _fan(polys))]


def _read_trimesh(p: Path) -> list[RawObject]:
    import trimesh  # deferred: ~0.5 s of imports

    loaded = trimesh.load(str(p), force="scene", process=False)
    result = []
    for node in sorted(loaded.graph.nodes_geometry):
        transform, geom_name = loaded.graph[node]
        geom = loaded.geometry[geom_name]
        faces = getattr(geom, "faces", None)
        if faces is None or len(faces) == 0:
            continue
        v = np.asarray(geom.vertices, dtype=np.float64)
        v = v @ transform[:3, :3].T + transform[:3, 3]
        result.append(RawObject(str(node), v, np.asarray(faces, dtype=np.int64)))
    return result
