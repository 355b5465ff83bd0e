"""Names on faces beyond the object: materials (OBJ ``usemtl``, glTF materials) and groups
(OBJ ``g``), and selecting by them with glob patterns.

Readers give each raw object per-face label codes; cleaning drops, merges and splits faces, so
after it every cleaned face takes the labels of the raw face it came from, found by its centre
(the same centre, bit for bit, unless cleaning changed the face; then the nearest). Strokes are
split where the material or group under them changes, so each stroke has one of each and a
line set selects it or not as a whole.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

KINDS = ("material", "group")


@dataclass
class FaceLabels:
    """material, group: (F,) int32 codes into material_names, group_names (-1: none)."""

    material: np.ndarray
    material_names: list[str]
    group: np.ndarray
    group_names: list[str]

    def take(self, parent: np.ndarray) -> "FaceLabels":
        return replace(self, material=self.material[parent], group=self.group[parent])

    def name(self, kind: str, face: int) -> str:
        code = int(getattr(self, kind)[face])
        return getattr(self, f"{kind}_names")[code] if code >= 0 else ""


@lru_cache(maxsize=4096)
def matches(patterns: tuple, name: str) -> bool:
    """``name`` matches one of the glob ``patterns`` (case-sensitive; an unnamed part is '')."""
    return any(fnmatch.fnmatchcase(name, p) for p in patterns)


def codes_from_breaks(breaks: list[tuple[int, str]], n_faces: int) -> tuple[np.ndarray, list[str]]:
    """(n_faces,) codes and names from [(first face, name)] statements in file order (faces
    before the first statement get -1)."""
    names: list[str] = []
    code = np.full(n_faces, -1, np.int32)
    index: dict[str, int] = {}
    for k, (start, name) in enumerate(breaks):
        end = breaks[k + 1][0] if k + 1 < len(breaks) else n_faces
        if end <= start:
            continue
        if name not in index:
            index[name] = len(names)
            names.append(name)
        code[start:end] = index[name]
    return code, names


def recover(objects, mesh) -> FaceLabels | None:
    """The labels of the cleaned ``mesh`` from its raw ``objects`` (each with ``labels`` =
    {kind: (codes (F_raw,), names)} or None), matched face by face through the face centres."""
    if not any(getattr(o, "labels", None) for o in objects):
        return None
    out = {k: np.full(len(mesh.faces), -1, np.int32) for k in KINDS}
    names: dict[str, list[str]] = {k: [] for k in KINDS}
    order = np.argsort(mesh.face_object, kind="stable")
    bounds = np.searchsorted(mesh.face_object[order], np.arange(len(objects) + 1))
    for i, o in enumerate(objects):
        labels = getattr(o, "labels", None)
        if not labels:
            continue
        faces = order[bounds[i]:bounds[i + 1]]
        src = _source_faces(o.vertices, o.faces, mesh.vertices, mesh.faces[faces])
        for kind in KINDS:
            if kind not in labels:
                continue
            codes, local = labels[kind]
            table = names[kind]
            remap = np.array([_index(table, n) for n in local] + [-1], np.int32)
            out[kind][faces] = remap[np.where(codes[src] >= 0, codes[src], len(local))]
    return FaceLabels(out["material"], names["material"], out["group"], names["group"])


def _index(table: list[str], name: str) -> int:
    if name not in table:
        table.append(name)
    return table.index(name)


def _source_faces(raw_v, raw_f, v, f) -> np.ndarray:
    """(len(f),) the raw face each cleaned face came from: the one with the same centre when
    the faces are still in order (most meshes), else the raw face with the nearest centre."""
    raw_c = raw_v[raw_f].mean(axis=1)
    c = v[f].mean(axis=1)
    if len(c) == len(raw_c) and np.array_equal(c, raw_c):
        return np.arange(len(c))
    from scipy.spatial import cKDTree
    return cKDTree(raw_c).query(c)[1].astype(np.int64)


def tag_strokes(strokes: list, mesh) -> list:
    """Strokes with their object's name, and (when the mesh has labels) split where the
    material or group under them changes, each piece with its material and group names. A
    piece between points i and i + 1 lies on face[i] (the face a point carries is the one of
    the piece it starts)."""
    names = mesh.object_names
    labels = getattr(mesh, "labels", None)
    out = []
    for s in strokes:
        s.object_name = names[s.obj] if 0 <= s.obj < len(names) else ""
        if labels is None or len(s.face) < 2:
            if labels is not None and len(s.face):
                s.material, s.group = labels.name("material", s.face[0]), labels.name("group", s.face[0])
            out.append(s)
            continue
        f = np.maximum(s.face[:-1], 0)
        key = labels.material[f].astype(np.int64) * (len(labels.group_names) + 2) + labels.group[f]
        cuts = np.flatnonzero(key[1:] != key[:-1]) + 1            # piece indices where a run starts
        if not len(cuts):
            s.material, s.group = labels.name("material", f[0]), labels.name("group", f[0])
            out.append(s)
            continue
        out += _split(s, cuts, labels, f)
    return out


def _split(s, cuts: np.ndarray, labels: FaceLabels, f: np.ndarray) -> list:
    """The pieces of stroke ``s`` starting at piece indices ``cuts`` (and 0)."""
    n_pieces = len(f)
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [n_pieces]])
    if s.closed:                  # the last run continues into the first
        starts, ends = starts[1:], np.concatenate([ends[1:-1], [n_pieces + ends[0]]])
    out = []
    for a, b in zip(starts.tolist(), ends.tolist()):
        idx = np.arange(a, b + 1) % n_pieces if s.closed else np.arange(a, b + 1)   # closed: point n is 0
        piece = replace(s, closed=False, xy=s.xy[idx], depth=s.depth[idx], xyz=s.xyz[idx],
                        normal=s.normal[idx], face=s.face[idx], material=labels.name("material", f[a % n_pieces]),
                        group=labels.name("group", f[a % n_pieces]))
        out.append(piece)
    return out
