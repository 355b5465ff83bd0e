"""Reading PLY meshes (ascii, binary little and big endian) straight into vertex and triangle arrays.

Only what a drawing needs is kept: the vertex element's x, y, z and the face element's list of
vertex indices. Every other property and element is skipped by its size (binary) or its values
on the line (ascii). Binary elements are read in chunks of rows through a numpy structured dtype;
a list property is read as a fixed-size field when every row's count equals the first row's
(checked), which is how triangle meshes are stored, and row by row otherwise.

The result is what trimesh makes of the same file (``trimesh.load(..., process=False)``): ascii
values are cast to their declared type, and polygons become triangles as trimesh's
``triangulate_quads`` orders them (all triangles, then the first and then the second halves of
the quads, then a fan per larger polygon). Files with texture coordinates are not read here:
trimesh splits their vertices along UV seams and names a material (``uses_texcoords``).
"""

from __future__ import annotations

import re
from array import array
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np

from nprcli.errors import NprError, excerpt

TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
         "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
         "int64": "i8", "uint64": "u8", "float16": "f2", "float": "f4", "float32": "f4",
         "double": "f8", "float64": "f8"}
FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}
INDEX_NAMES = ("vertex_indices", "vertex_index")
TEXCOORDS = (("texture_u", "texture_v"), ("u", "v"), ("s", "t"))
MAX_HEADER = 1 << 20          # bytes; real headers are a few hundred
CHUNK_ROWS = 1 << 18          # binary rows converted at once (bounds the temporary arrays)


@dataclass(frozen=True)
class Prop:
    """One property: ``kind`` is its numpy type code ("f4"); ``count`` the count type of a list."""

    name: str
    kind: str
    count: str | None = None


@dataclass
class Element:
    name: str
    rows: int
    props: list[Prop]

    @property
    def fixed(self) -> bool:
        return all(p.count is None for p in self.props)


@dataclass
class Header:
    format: str               # a key of FORMATS
    elements: list[Element]
    size: int                 # bytes up to and including the end_header line

    def element(self, name: str) -> Element | None:
        return next((e for e in self.elements if e.name == name), None)


def read_header(path: Path, fh: BinaryIO) -> Header:
    """Parse the header at the start of ``fh``; raises :class:`NprError` on anything malformed."""
    head = fh.read(MAX_HEADER)
    if not head.strip():
        raise NprError(f"{path}: empty file")
    lines = head.split(b"\n")
    if lines[0].strip() != b"ply":
        raise NprError(f"{path}: corrupt PLY file (no 'ply' on the first line)")
    fmt, elements, size = None, [], len(lines[0]) + 1
    for raw in lines[1:]:
        size += len(raw) + 1
        line = raw.decode("utf-8", "replace").strip()
        tok = line.split()
        if not tok or tok[0] in ("comment", "obj_info"):
            continue
        if tok == ["end_header"]:
            break
        if tok[0] == "format" and len(tok) in (2, 3) and fmt is None:
            fmt = tok[1]
            if fmt not in FORMATS:
                raise NprError(f"{path}: corrupt PLY file (unknown format {excerpt(fmt)})")
        elif tok[0] == "element" and len(tok) == 3 and tok[2].isdigit() and tok[2].isascii():
            if any(e.name == tok[1] for e in elements):
                raise NprError(f"{path}: corrupt PLY file (element {excerpt(tok[1])} declared twice)")
            elements.append(Element(tok[1], int(tok[2]), []))
        elif tok[0] == "property" and elements and _prop(tok) is not None:
            prop = _prop(tok)
            if any(p.name == prop.name for p in elements[-1].props):
                raise NprError(f"{path}: corrupt PLY file (property {excerpt(prop.name)} declared twice)")
            elements[-1].props.append(prop)
        else:
            raise NprError(f"{path}: corrupt PLY file (bad header line {excerpt(line)})")
    else:
        raise NprError(f"{path}: corrupt PLY file (no end_header line in the first {len(head)} bytes)")
    if fmt is None:
        raise NprError(f"{path}: corrupt PLY file (no format line)")
    return Header(fmt, elements, min(size, len(head)))


def _prop(tok: list[str]) -> Prop | None:
    if len(tok) == 3 and tok[1] in TYPES:
        return Prop(tok[2], TYPES[tok[1]])
    if len(tok) == 5 and tok[1] == "list" and tok[2] in TYPES and tok[3] in TYPES \
            and TYPES[tok[2]][0] in "iu":
        return Prop(tok[4], TYPES[tok[3]], TYPES[tok[2]])
    return None


def uses_texcoords(header: Header) -> bool:
    """Texture coordinates on the vertices or faces (trimesh, which reads these, splits the
    vertices at UV seams and gives the mesh a material)."""
    vertex, face = header.element("vertex"), header.element("face")
    names = {p.name for p in vertex.props} if vertex else set()
    return any(u in names and v in names for u, v in TEXCOORDS) or \
        bool(face and any(p.name == "texcoord" for p in face.props))


def read_ply(path: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """(vertices (V, 3) float64, triangles (F, 3) int64) of a PLY file, or None for a file with
    texture coordinates (left to trimesh). Raises :class:`NprError` with a one-line message."""
    size = path.stat().st_size
    with open(path, "rb") as fh:
        header = read_header(path, fh)
        if uses_texcoords(header):
            return None
        vertex, face = header.element("vertex"), header.element("face")
        for name in "xyz":
            if vertex and vertex.rows and not any(p.name == name and p.count is None for p in vertex.props):
                raise NprError(f"{path}: corrupt PLY file (the vertex element has no {name} coordinate)")
        index = _index_prop(path, face) if face and face.rows else None
        fh.seek(header.size)
        if header.format == "ascii":
            arrays = _AsciiBody(path, fh.read()).read(header.elements, index)
        else:
            arrays = _BinaryBody(path, fh, header.size, size, FORMATS[header.format]).read(header.elements, index)
    verts = arrays.get("vertex")
    if verts is None or not len(verts):
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    verts += 0.0      # -0.0 to 0.0, as trimesh's path (a transform applied) gives
    if "face" not in arrays:
        return verts, np.zeros((0, 3), np.int64)
    face = arrays["face"]
    if isinstance(face, tuple):                       # (counts, indices back to back)
        return verts, polygon_triangles(*face)
    if face.shape[1] == 3:
        return verts, face
    return verts, polygon_triangles(np.full(len(face), face.shape[1]), face.reshape(-1))


def _index_prop(path: Path, face: Element) -> str:
    lists = [p.name for p in face.props if p.count is not None]
    for name in INDEX_NAMES:
        if name in lists:
            return name
    if len(lists) == 1:
        return lists[0]
    raise NprError(f"{path}: corrupt PLY file (the face element has no vertex_indices list)")


def polygon_triangles(counts: np.ndarray, flat: np.ndarray) -> np.ndarray:
    """(T, 3) int64 triangles of polygons given by their vertex counts (P,) and their indices
    back to back (sum(counts),): triangles as they are, then each quad's (0, 1, 2), then each
    quad's (2, 3, 0), then a fan per larger polygon; polygons of fewer than 3 vertices dropped."""
    if len(counts) and counts.min() == counts.max() == 3:
        return flat.reshape(-1, 3)
    start = np.cumsum(counts) - counts
    tri = flat[start[counts == 3][:, None] + np.arange(3)]
    quad = flat[start[counts == 4][:, None] + np.arange(4)]
    big = counts > 4
    k = counts[big] - 2                                   # triangles of each larger polygon
    first = np.repeat(start[big], k)
    step = np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k)
    fan = np.stack([flat[first], flat[first + step + 1], flat[first + step + 2]], axis=1)
    return np.concatenate([tri, quad[:, [0, 1, 2]], quad[:, [2, 3, 0]], fan]).astype(np.int64)


def _wanted(element: Element, index: str | None) -> tuple[str, list[str]] | None:
    """(key, property names) of what is kept from an element, or None to skip it."""
    if element.name == "vertex":
        return "vertex", ["x", "y", "z"]
    if element.name == "face" and index is not None:
        return "face", [index]
    return None


# ------------------------------------------------------------------------------------ ascii ---

class _AsciiBody:
    """The data of an ascii PLY: one row of an element per non-empty line."""

    def __init__(self, path: Path, body: bytes):
        self.path = path
        b = np.frombuffer(body, np.uint8)
        space = (b == 32) | ((b >= 9) & (b <= 13))
        starts = ~space
        starts[1:] &= space[:-1]                          # first character of each value
        breaks = np.flatnonzero((b == 10) | (b == 13)) + 1
        seg = np.concatenate([[0], breaks[breaks < len(b)]]).astype(np.int64)
        per_line = np.add.reduceat(starts.view(np.uint8), seg, dtype=np.int64) if len(b) else seg[:0]
        del b, space, starts
        self.lens = per_line[per_line > 0]                # values on each non-empty line
        self.first = np.cumsum(self.lens) - self.lens     # index of each line's first value
        total = int(self.lens.sum())
        self.values = self._numbers(body, total) if total else np.zeros(0)
        self.row = 0

    def _numbers(self, body: bytes, total: int) -> np.ndarray:
        try:
            values = np.fromstring(body, sep=" ")
        except ValueError:
            values = None
        if values is None or len(values) != total:
            bad = next((m.group() for m in re.finditer(rb"\S+", body) if not _is_number(m.group())), b"?")
            raise NprError(f"{self.path}: corrupt PLY file (the value {excerpt(bad)} is not a number)")
        return values

    def read(self, elements: list[Element], index: str | None) -> dict:
        out = {}
        for el in elements:
            if not el.props:                                  # rows without values take no lines
                continue
            rows = slice(self.row, self.row + el.rows)
            if rows.stop > len(self.lens):
                raise NprError(f"{self.path}: truncated PLY file (element {excerpt(el.name)} has "
                               f"{max(len(self.lens) - self.row, 0)} of its {el.rows} lines)")
            self.row = rows.stop
            keep = _wanted(el, index)
            got = self._element(el, self.first[rows], self.lens[rows], keep[1] if keep else [])
            if keep:
                out[keep[0]] = got[keep[1][0]] if keep[0] == "face" else np.stack([got[n] for n in "xyz"], axis=1)
        if self.row < len(self.lens):
            raise NprError(f"{self.path}: corrupt PLY file ({len(self.lens) - self.row} lines of data "
                           "after the last element the header declares)")
        return out

    def _element(self, el: Element, first: np.ndarray, lens: np.ndarray, keep: list[str]) -> dict:
        """The kept properties of an element's rows starting at values ``first`` (R,), each
        row ``lens`` (R,) values long: scalars as float64 (R,), a list as (counts, items)."""
        at = np.zeros(len(first), np.int64)
        got = {}
        for p in el.props:
            if np.any(at >= lens):
                self._short(el, np.flatnonzero(at >= lens)[0])
            v = self.values[first + at]
            if p.count is None:
                if p.name in keep:
                    got[p.name] = v.astype(p.kind).astype(np.float64)
                at += 1
                continue
            if np.any((v < 0) | (v != np.floor(v))) or np.any(at + 1 + v > lens):
                self._short(el, np.flatnonzero((v < 0) | (v != np.floor(v)) | (at + 1 + v > lens))[0])
            counts = v.astype(np.int64)
            if p.name in keep:
                begin = np.repeat(first + at + 1 - np.cumsum(counts) + counts, counts)
                items = self.values[begin + np.arange(len(begin))]
                got[p.name] = (counts, items.astype(p.kind).astype(np.int64))
            at += 1 + counts
        if np.any(at != lens):
            self._short(el, np.flatnonzero(at != lens)[0])
        return got

    def _short(self, el: Element, row: int) -> None:
        raise NprError(f"{self.path}: corrupt PLY file (row {row} of element {excerpt(el.name)} does "
                       f"not have the values its properties need)")


def _is_number(token: bytes) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return b"_" not in token


# ----------------------------------------------------------------------------------- binary ---

class _BinaryBody:
    """The data of a binary PLY, read element by element from an open file."""

    def __init__(self, path: Path, fh: BinaryIO, start: int, size: int, endian: str):
        self.path, self.fh, self.pos, self.size, self.endian = path, fh, start, size, endian

    def read(self, elements: list[Element], index: str | None) -> dict:
        out = {}
        for el in elements:
            keep = _wanted(el, index)
            uniform, got = self._records(el, keep[1] if keep else [])
            if not uniform:
                got = self._ragged(el, keep[1] if keep else [])
            if keep:
                out[keep[0]] = got
        if self.pos != self.size:
            raise NprError(f"{self.path}: corrupt PLY file ({self.size - self.pos} bytes after the "
                           "last element the header declares)")
        return out

    def _truncated(self, el: Element, need: int) -> NprError:
        return NprError(f"{self.path}: truncated PLY file (element {excerpt(el.name)} needs {need} bytes "
                        f"from byte {self.pos}; the file has {self.size})")

    def _layout(self, el: Element) -> tuple[np.dtype | None, list]:
        """The dtype of the element's rows if each list is as long as in its first row, and
        the (count field, length) pairs that says; (None, []) if the first row does not fit."""
        fields, counts, at = [], [], 0
        head = b"" if el.fixed else self.fh.read(min(self.size - self.pos, 1 << 16))
        self.fh.seek(self.pos)
        for j, p in enumerate(el.props):
            if p.count is None:
                fields.append((f"f{j}", self.endian + p.kind))
                at += np.dtype(p.kind).itemsize
                continue
            c = np.dtype(self.endian + p.count)
            if at + c.itemsize > len(head):
                return None, []
            n = int(np.frombuffer(head, c, 1, at)[0])
            if n < 0 or n > 1 << 12:
                return None, []
            fields += [(f"c{j}", c), (f"f{j}", self.endian + p.kind, (n,))]
            counts.append((f"c{j}", n))
            at += c.itemsize + n * np.dtype(p.kind).itemsize
        return np.dtype(fields), counts

    def _records(self, el: Element, keep: list[str]) -> tuple[bool, object]:
        """(True, what is kept: vertices (R, 3) float64 or face lists (R, K) int64) of the
        element read as records of one size, or (False, None), the file position unchanged,
        when its lists are not all as long as the first row's (or the file is too short for
        that)."""
        dtype, counts = self._layout(el)
        if dtype is None:
            return False, None
        need = el.rows * dtype.itemsize
        if self.pos + need > self.size:
            if not counts:
                raise self._truncated(el, need)
            return False, None
        if not keep and not counts:
            self.fh.seek(need, 1)
            self.pos += need
            return True, None
        field = {p.name: f"f{j}" for j, p in enumerate(el.props)}
        if el.name == "face":
            out = np.empty((el.rows, dtype[field[keep[0]]].shape[0]), np.int64) if keep else None
        else:
            out = np.empty((el.rows, len(keep))) if keep else None
        for a, rec in self._chunks(dtype, el.rows):
            if any(np.any(rec[c] != n) for c, n in counts):
                self.fh.seek(self.pos)
                return False, None
            if out is not None:
                _columns(rec, [field[n] for n in keep], out[a:a + len(rec)])
        self.pos += need
        return True, out

    def _chunks(self, dtype: np.dtype, rows: int):
        """Rows of ``dtype`` from the file, CHUNK_ROWS at a time: yields (first row, records)."""
        buf = np.empty(min(rows, CHUNK_ROWS), dtype)
        for a in range(0, rows, CHUNK_ROWS):
            n = min(CHUNK_ROWS, rows - a)
            rec = buf[:n]
            if self.fh.readinto(rec.view(np.uint8)) != n * dtype.itemsize:
                raise NprError(f"{self.path}: truncated PLY file (shorter than its size said)")
            yield a, rec

    def _ragged(self, el: Element, keep: list[str]):
        """The element read row by row (lists of differing lengths)."""
        buf = self.fh.read(self.size - self.pos)
        starts, end = self._row_starts(el, buf)
        self.pos += end
        self.fh.seek(self.pos)
        if not keep:
            return None
        data = np.frombuffer(buf, np.uint8)
        got, at = {}, starts
        for p in el.props:
            kind = np.dtype(self.endian + p.kind)
            if p.count is None:
                if p.name in keep:
                    got[p.name] = _gather(data, at, kind).astype(np.float64)
                at = at + kind.itemsize
                continue
            c = np.dtype(self.endian + p.count)
            counts = _gather(data, at, c).astype(np.int64)
            at = at + c.itemsize
            if p.name in keep:
                begin = np.repeat(at - (np.cumsum(counts) - counts) * kind.itemsize, counts)
                items = _gather(data, begin + np.arange(len(begin)) * kind.itemsize, kind)
                got[p.name] = (counts, items.astype(np.int64))
            at = at + counts * kind.itemsize
        if el.name == "face":
            return got[keep[0]]
        return np.stack([got[n] for n in keep], axis=1)

    def _row_starts(self, el: Element, buf: bytes) -> tuple[np.ndarray, int]:
        """(R,) byte offsets in ``buf`` of the element's rows, and the offset past the last."""
        steps = []                       # (bytes before the count, count format, count size, item size)
        fixed = 0
        for p in el.props:
            if p.count is None:
                fixed += np.dtype(p.kind).itemsize
            else:
                c = np.dtype(self.endian + p.count)
                steps.append((fixed, c, np.dtype(p.kind).itemsize))
                fixed = 0
        tail = fixed
        starts = array("q")
        pos, size = 0, len(buf)
        simple = len(steps) == 1 and steps[0][1].itemsize == 1 and steps[0][1].kind == "u"
        if simple:                       # the usual face layout: one list with a uchar count
            before, _, item = steps[0]
            for _ in range(el.rows):
                starts.append(pos)
                if pos + before >= size:
                    raise self._truncated(el, pos + before + 1)
                pos += before + 1 + buf[pos + before] * item + tail
        else:
            for _ in range(el.rows):
                starts.append(pos)
                for before, c, item in steps:
                    pos += before
                    if pos + c.itemsize > size:
                        raise self._truncated(el, pos + c.itemsize)
                    n = int(np.frombuffer(buf, c, 1, pos)[0])
                    if n < 0:
                        raise NprError(f"{self.path}: corrupt PLY file (a negative list length in "
                                       f"element {excerpt(el.name)})")
                    pos += c.itemsize + n * item
                pos += tail
        if pos > size:
            raise self._truncated(el, pos)
        return np.frombuffer(starts, np.int64) if el.rows else np.zeros(0, np.int64), pos


def _columns(rec: np.ndarray, names: list[str], out: np.ndarray) -> None:
    """Write the fields ``names`` of records ``rec`` (R,) into ``out`` (R, K): one list field,
    or scalar fields one per column. A field is copied out as raw bytes first (numpy's own
    casts from an unaligned field of a packed record are several times slower); scalars that
    lie side by side with one type are copied as one block."""
    fields = rec.dtype.fields
    subs = [fields[n][0] for n in names]
    offs = [fields[n][1] for n in names]
    size = subs[0].itemsize
    if all(t == subs[0] for t in subs) and offs == list(range(offs[0], offs[0] + size * len(subs), size)):
        out[:] = _raw(rec, offs[0], size * len(subs), subs[0].base).reshape(out.shape)
        return
    for k, (t, off) in enumerate(zip(subs, offs)):
        out[:, k] = _raw(rec, off, t.itemsize, t.base)


def _raw(rec: np.ndarray, offset: int, size: int, kind: np.dtype) -> np.ndarray:
    """The ``size`` bytes at ``offset`` of every record as a flat array of ``kind``."""
    block = np.dtype({"names": ["b"], "formats": [f"V{size}"], "offsets": [offset], "itemsize": rec.dtype.itemsize})
    return rec.view(block)["b"].copy().view(kind)


def _gather(data: np.ndarray, offsets: np.ndarray, kind: np.dtype) -> np.ndarray:
    """(N,) values of type ``kind`` at byte ``offsets`` (N,) of ``data``, aligned or not."""
    raw = np.empty((len(offsets), kind.itemsize), np.uint8)
    for b in range(kind.itemsize):
        raw[:, b] = data[offsets + b]
    return raw.view(kind).reshape(-1)
