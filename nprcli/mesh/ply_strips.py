"""PLY files whose faces are triangle strips: the layout of the original Stanford scans.

Such a file has an element ``tristrips`` with one list property (``vertex_indices``) instead of
``face``: each list holds strips back to back, separated by -1. Strip triangle k is
(s[k], s[k+1], s[k+2]), with the first two swapped for odd k so that every triangle winds the
same way. trimesh reads only ``face`` elements, so these files are read here, ascii and binary.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nprcli.errors import NprError

_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
          "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
          "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
MAX_HEADER = 1 << 16  # bytes: a header is a few hundred


def has_strips(path: Path) -> bool:
    """True for a PLY file with a ``tristrips`` element and no faces."""
    head = _header_bytes(path)
    if head is None:
        return False
    try:
        _, elements = _parse_header(head.decode("ascii", "replace"), path)
    except NprError:
        return False
    names = {e[0]: e[1] for e in elements}
    return "tristrips" in names and not names.get("face")


def _header_bytes(path: Path) -> bytes | None:
    with open(path, "rb") as fh:
        head = fh.read(MAX_HEADER)
    end = head.find(b"end_header")
    if not head.startswith(b"ply") or end < 0:
        return None
    nl = head.find(b"\n", end)
    return head[: nl + 1 if nl >= 0 else len(head)]


def _parse_header(text: str, path) -> tuple[str, list]:
    """(format, [(element name, count, [(property, dtype) or (property, count dtype, item dtype)])])."""
    fmt, elements = None, []
    for line in text.splitlines()[1:]:
        tok = line.split()
        if not tok or tok[0] in ("comment", "obj_info"):
            continue
        if tok[0] == "end_header":
            break
        if tok[0] == "format" and len(tok) >= 2:
            fmt = tok[1]
        elif tok[0] == "element" and len(tok) == 3 and tok[2].isdigit():
            elements.append((tok[1], int(tok[2]), []))
        elif tok[0] == "property" and elements and len(tok) == 3 and tok[1] in _TYPES:
            elements[-1][2].append((tok[2], _TYPES[tok[1]]))
        elif tok[0] == "property" and elements and len(tok) == 5 and tok[1] == "list" \
                and tok[2] in _TYPES and tok[3] in _TYPES:
            elements[-1][2].append((tok[4], _TYPES[tok[2]], _TYPES[tok[3]]))
        else:
            raise NprError(f"{path}: corrupt PLY file (bad header line {line.strip()[:60]!r})")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise NprError(f"{path}: corrupt PLY file (unknown format {str(fmt)[:40]!r})")
    return fmt, elements


def read_ply_strips(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) float64, triangles (F, 3) int64) of a PLY file of triangle strips."""
    head = _header_bytes(path)
    fmt, elements = _parse_header(head.decode("ascii", "replace"), path)
    body = path.read_bytes()[len(head):]
    read = _read_ascii if fmt == "ascii" else _read_binary
    data = read(body, elements, "<" if fmt == "binary_little_endian" else ">", path)
    vertex = data.get("vertex", {})
    if not all(k in vertex for k in "xyz"):
        raise NprError(f"{path}: corrupt PLY file (no vertex x, y, z)")
    vertices = np.stack([np.asarray(vertex[k], np.float64) for k in "xyz"], axis=1)
    lists = [v for v in data["tristrips"].values() if isinstance(v, list)]
    if not lists:
        raise NprError(f"{path}: corrupt PLY file (tristrips has no list of vertex indices)")
    return vertices, strip_triangles(lists[0])


def strip_triangles(strips: list[np.ndarray]) -> np.ndarray:
    """(F, 3) int64 triangles of strips given as index arrays, each holding strips separated
    by -1; odd triangles of a strip swap their first two corners (one winding throughout)."""
    parts = [np.append(np.asarray(s, np.int64), -1) for s in strips]
    a = np.concatenate(parts) if parts else np.zeros(0, np.int64)
    if len(a) < 3:
        return np.zeros((0, 3), np.int64)
    pos = np.arange(len(a))
    start = np.maximum.accumulate(np.where(a < 0, pos + 1, 0))   # first index of each one's strip
    i = pos[:-2]
    ok = (a[:-2] >= 0) & (a[1:-1] >= 0) & (a[2:] >= 0)
    i = i[ok]
    odd = (i - start[i]) % 2 == 1
    first, second = np.where(odd, a[i + 1], a[i]), np.where(odd, a[i], a[i + 1])
    return np.stack([first, second, a[i + 2]], axis=1)


def _read_ascii(body: bytes, elements, _endian, path) -> dict:
    tokens = body.split()
    at = 0
    out = {}
    for name, count, props in elements:
        fixed = all(len(p) == 2 for p in props)
        if fixed:
            n = count * len(props)
            if at + n > len(tokens):
                raise NprError(f"{path}: truncated PLY file (element {name[:40]!r})")
            block = np.array(tokens[at:at + n], np.float64).reshape(count, len(props))
            out[name] = {p[0]: block[:, j] for j, p in enumerate(props)}
            at += n
            continue
        cols: dict = {p[0]: [] for p in props}
        for _ in range(count):
            for p in props:
                if at >= len(tokens):
                    raise NprError(f"{path}: truncated PLY file (element {name[:40]!r})")
                if len(p) == 2:
                    cols[p[0]].append(float(tokens[at]))
                    at += 1
                    continue
                k = int(tokens[at])
                if k < 0 or at + 1 + k > len(tokens):
                    raise NprError(f"{path}: truncated PLY file (element {name[:40]!r})")
                cols[p[0]].append(np.array(tokens[at + 1:at + 1 + k], np.int64))
                at += 1 + k
        out[name] = cols
    return out


def _read_binary(body: bytes, elements, endian: str, path) -> dict:
    at = 0
    out = {}
    for name, count, props in elements:
        if all(len(p) == 2 for p in props):
            dtype = np.dtype([(f"p{j}", endian + p[1]) for j, p in enumerate(props)])
            if at + count * dtype.itemsize > len(body):
                raise NprError(f"{path}: truncated PLY file (element {name[:40]!r})")
            rec = np.frombuffer(body, dtype, count, at)
            out[name] = {p[0]: rec[f"p{j}"] for j, p in enumerate(props)}
            at += count * dtype.itemsize
            continue
        cols: dict = {p[0]: [] for p in props}
        for _ in range(count):
            for p in props:
                size = np.dtype(p[1]).itemsize
                if at + size > len(body):
                    raise NprError(f"{path}: truncated PLY file (element {name[:40]!r})")
                value = np.frombuffer(body, endian + p[1], 1, at)[0]
                at += size
                if len(p) == 2:
                    cols[p[0]].append(float(value))
                    continue
                item = np.dtype(p[2]).itemsize
                if value < 0 or at + int(value) * item > len(body):
                    raise NprError(f"{path}: truncated PLY file (element {name[:40]!r})")
                cols[p[0]].append(np.frombuffer(body, endian + p[2], int(value), at).astype(np.int64))
                at += int(value) * item
        out[name] = cols
    return out
