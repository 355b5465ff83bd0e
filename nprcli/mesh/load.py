"""Reading mesh files into plain arrays.

OBJ and OFF are parsed here with numpy (``import trimesh`` alone costs ~0.5 s because it pulls
in scipy, which is more than our whole bunny render budget), PLY by ``ply_reader`` and GLB of
plain triangle meshes by ``glb_reader`` (each giving what trimesh gives); STL, GLTF and the PLY
and GLB files those two leave alone go through trimesh, imported on first use. Every reader
returns a list of :class:`RawObject`; scene files are flattened with their node transforms and
each geometry stays a separate object.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nprcli import jit
from nprcli.camera import MAX_COORD
from nprcli.errors import NprError, excerpt
from nprcli.mesh.ply_strips import has_strips, read_ply_strips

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
    labels: dict | None = None   # {"material" | "group": (codes (F,) int32, names)} (mesh/labels)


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
        elif ext == ".ply" and has_strips(p):
            objects = [RawObject(p.stem, *read_ply_strips(p))]
        else:
            if ext == ".stl":
                _check_stl(p, name)
            with warnings.catch_warnings(), np.errstate(all="ignore"):   # NaN or overflow: checked below
                warnings.simplefilter("ignore")
                objects = _read_ply(p) if ext == ".ply" else _read_glb(p) if ext == ".glb" else None
                if objects is None:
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


def _check_stl(p: Path, name: str) -> None:
    """A binary STL shorter than its header's triangle count says (84 + 50 bytes per
    triangle), or an ASCII STL without its closing ``endsolid``, is truncated."""
    size = p.stat().st_size
    with p.open("rb") as fh:
        head = fh.read(4096)
        fh.seek(max(size - 1024, 0))
        tail = fh.read()
    count = int.from_bytes(head[80:84], "little") if size >= 84 else None
    if count is not None and size == 84 + 50 * count:
        return   # binary, whatever its header text says ("solid ..." included)
    if head.lstrip()[:5].lower() == b"solid" and b"\0" not in head:
        if b"endsolid" not in tail.lower():
            raise NprError(f"{name}: truncated STL (an ASCII STL without 'endsolid')")
        return
    if size == 0:
        raise NprError(f"{name}: empty file")
    if count is None:
        raise NprError(f"{name}: truncated STL ({size} bytes, less than a binary STL's 84-byte header)")
    if size < 84 + 50 * count:
        raise NprError(f"{name}: truncated STL (the header says {count} triangles, {84 + 50 * count} bytes; "
                       f"the file has {size})")


def _short(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    text = text[0] if text else type(exc).__name__
    return text[:160]


def _validate(name: str, objects: list[RawObject]) -> list[RawObject]:
    objects = [o for o in objects if len(o.faces)]
    if not objects:
        raise NprError(f"{name}: the file has no faces (a point cloud, or empty)")
    for o in objects:
        k = jit.kernels("clean", len(o.faces))
        if k is not None and o.vertices.dtype == np.float64 and o.vertices.ndim == 2 and o.vertices.shape[1] == 3 \
                and o.faces.ndim == 2 and o.faces.shape[1] == 3 and o.faces.dtype.kind == "i":
            finite, in_range, indices = k.check_arrays(o.vertices, o.faces, MAX_COORD)
            if finite and in_range and indices:
                continue   # the tests below name the first problem
        if not np.all(np.isfinite(o.vertices)):
            raise NprError(f"{name}: object {excerpt(o.name)} has NaN or infinite vertex coordinates")
        if len(o.vertices) and np.abs(o.vertices).max() > MAX_COORD:
            raise NprError(f"{name}: object {excerpt(o.name)} has vertex coordinates beyond ±{MAX_COORD:g}")
        if o.faces.min() < 0 or o.faces.max() >= len(o.vertices):
            raise NprError(f"{name}: object {excerpt(o.name)} has face indices outside its {len(o.vertices)} vertices")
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


def _read_obj(p: Path) -> list[RawObject]:
    from nprcli.mesh.labels import codes_from_breaks
    from nprcli.mesh.obj_reader import read_obj
    statements: dict = {}
    vertices, idx, fcount, breaks = read_obj(p, statements)
    polygon_labels = {k: codes_from_breaks(rows, len(fcount)) for k, rows in statements.items() if rows}
    nv = len(vertices)
    negative = idx < 0           # relative indices count back from the last vertex so far
    idx -= 1                     # (read_obj's own array; index 0 it has refused)
    if negative.any():
        idx[negative] += nv + 1
    del negative
    # objects: split the face lines at 'o' statements
    cuts = [(0, p.stem)] + [(k, name or f"object{i + 1}") for i, (k, name) in enumerate(breaks)]
    cuts.append((len(fcount), ""))
    line_start = np.concatenate([[0], np.cumsum(fcount)])
    result = []
    for (a, name), (b, _) in zip(cuts[:-1], cuts[1:]):
        if b <= a:
            continue
        faces = _fan_flat(idx[line_start[a]:line_start[b]], fcount[a:b])
        if len(faces):
            result.append(RawObject(name, vertices, faces, _triangle_labels(polygon_labels, fcount, a, b)))
    return [_compact(o) for o in result] if len(result) > 1 else result


def _triangle_labels(polygon_labels: dict, counts: np.ndarray, a: int, b: int) -> dict | None:
    """Per-triangle label codes of polygons a..b (fan-triangulated as ``_fan_flat`` does)."""
    if not polygon_labels:
        return None
    c = counts[a:b]
    ntri = np.maximum(c - 2, 0)
    return {k: (np.repeat(codes[a:b], ntri), names) for k, (codes, names) in polygon_labels.items()}


def _fan_flat(idx: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Fan-triangulate polygons given as a flat index array and vertices per polygon."""
    if len(counts) and (counts == 3).all():   # triangles only (most files): the indices as they are
        return idx.reshape(-1, 3).astype(np.int64, copy=False)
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
    lo = int(o.faces.min())
    hit = np.bincount((o.faces - lo).reshape(-1)) > 0    # a count, not a sort: objects are big
    used = np.flatnonzero(hit)
    rank = np.cumsum(hit) - 1
    return RawObject(o.name, o.vertices[used + lo], rank[o.faces - lo].astype(np.int64), o.labels)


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


def _read_ply(p: Path) -> list[RawObject] | None:
    """A PLY file read by our own reader, named as trimesh names it; None for one with texture
    coordinates, which trimesh reads (see ``ply_reader``)."""
    from nprcli.mesh.ply_reader import read_ply
    arrays = read_ply(p)
    return None if arrays is None else [RawObject(p.name, *arrays)]


def _read_glb(p: Path) -> list[RawObject] | None:
    """A GLB file of indexed triangle meshes read without trimesh, exactly as trimesh reads
    it; None for anything else (see ``glb_reader``)."""
    from nprcli.mesh.glb_reader import read_glb
    meshes = read_glb(p)
    if meshes is None:
        return None
    return [_placed(m.name, m.vertices, m.faces, m.transform, m.material) for m in meshes]


def _placed(name: str, vertices: np.ndarray, faces: np.ndarray, transform: np.ndarray, material) -> RawObject:
    """An object of a scene: its vertices (V, 3) moved by its node's transform (4, 4)."""
    v = np.asarray(vertices, dtype=np.float64)
    v = v @ transform[:3, :3].T + transform[:3, 3]
    labels = {"material": (np.zeros(len(faces), np.int32), [str(material)])} if material else None
    return RawObject(name, v, np.asarray(faces, dtype=np.int64), labels)


def _quiet(logger: str) -> None:
    """Keep a library's log records (trimesh logs tracebacks of the readers it tries) off
    stderr, where the one error line goes, unless the application configures logging."""
    import logging
    log = logging.getLogger(logger)
    if not log.handlers:
        log.addHandler(logging.NullHandler())


def _read_trimesh(p: Path) -> list[RawObject]:
    import trimesh  # deferred: ~0.5 s of imports

    _quiet("trimesh")
    loaded = trimesh.load(str(p), force="scene", process=False)
    result = []
    for node in sorted(loaded.graph.nodes_geometry):
        transform, geom_name = loaded.graph[node]
        geom = loaded.geometry[geom_name]
        faces = getattr(geom, "faces", None)
        if faces is None or len(faces) == 0:
            continue
        material = getattr(getattr(getattr(geom, "visual", None), "material", None), "name", None)
        result.append(_placed(str(node), geom.vertices, faces, transform, material))
    return result
