"""Wavefront OBJ reading on the file's bytes with numpy: no Python loop over lines.

A 96 MB OBJ (36 bunnies, 2.5M faces) has 3.75M lines; splitting them into Python strings costs
seconds and a gigabyte. Here lines are classified by their first two bytes, the bytes of all
``v`` lines (then all ``f`` lines) are cut out in one mask each and parsed by one
``np.fromstring``. Only ``o`` lines (object names) are looked at one by one.
"""

from __future__ import annotations

import re
from functools import cached_property
from pathlib import Path

import numpy as np

from nprcli import jit
from nprcli.errors import NprError

SPACE, TAB, CR, LF, SLASH = 32, 9, 13, 10, 47
_CONTINUATION = re.compile(rb"\\[ \t]*(\r?\n|\Z)")
RUNS_MAX = 20_000  # blocks of consecutive selected lines cut out one by one, up to this many
BYTES_PER_FACE = 35  # about, in an exported OBJ: the size that decides for the compiled reader
PARALLEL_BYTES = 4_000_000  # from here the compiled reader parses the two halves of the file on two threads


class _Lines:
    """Line structure of a text buffer: b (N,) bytes (tabs and CRs made spaces, writable),
    start (L,) first byte of each line, end (L,) one past its newline (or the buffer's end)."""

    def __init__(self, raw: bytes):
        b = np.frombuffer(raw, np.uint8)
        if raw.find(b"\t") >= 0 or raw.find(b"\r") >= 0:  # most files have neither: no copy
            b = b.copy()
            b[(b == TAB) | (b == CR)] = SPACE
        nl = np.flatnonzero(b == LF)
        self.b = b
        start = np.concatenate([[0], nl + 1])
        self.start = start[start < len(b)]
        self.end = np.append(self.start[1:], len(b))

    @cached_property
    def first_bytes(self) -> np.ndarray:
        """(L,) the first byte of each line."""
        return self.b[self.start]

    def some_start_with(self, letter: str) -> bool:
        """Whether any line starts with ``letter``: a quick test before ``kind`` or ``word``."""
        return bool((self.first_bytes == ord(letter)).any())

    def kind(self, letter: str) -> np.ndarray:
        """(L,) True for lines starting with ``letter`` and a space."""
        s = self.start
        ok = s + 1 < len(self.b)
        out = np.zeros(len(s), bool)
        out[ok] = (self.first_bytes[ok] == ord(letter)) & (self.b[s[ok] + 1] == SPACE)
        return out

    def _select(self, lines: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bytes of the selected lines, back to back (writable), and where each line starts
        in them."""
        s, e = self.start[lines], self.end[lines]
        length = e - s
        head = np.cumsum(length) - length
        run = np.flatnonzero(np.concatenate([[True], lines[1:] != lines[:-1] + 1]))  # consecutive lines
        if len(run) <= RUNS_MAX:  # whole blocks of v (or f) lines, as exporters write them
            ends = np.append(run[1:], len(lines)) - 1
            return np.concatenate([self.b[a:z] for a, z in zip(s[run].tolist(), e[ends].tolist())]), head
        edge = np.zeros(len(self.b) + 1, np.int8)   # +1 where a selected run starts, -1 where it ends
        edge[s] += 1   # starts are distinct, and so are ends: no repeated index in either
        edge[e] -= 1   # (an end that is the next selected line's start cancels to 0)
        mask = np.cumsum(edge[:-1], dtype=np.int8).view(bool)
        return self.b[mask], head

    def numbers(self, lines: np.ndarray, dtype, drop_after_slash: bool = False):
        """Parse the selected lines (minus their first letter): (values (T,), tokens per line (K,))."""
        sel = np.flatnonzero(lines)
        if len(sel) == 0:
            return np.zeros(0, dtype), np.zeros(0, np.int64)
        b, head = self._select(sel)
        b[head] = SPACE                                  # the 'v' / 'f' itself
        sep = (b == SPACE) | (b == LF)
        tok = ~sep
        tok[1:] &= sep[:-1]
        if drop_after_slash:  # "7/3/2" -> "7": everything from a token's first slash on
            slash = b == SLASH
            if slash.any():
                cs = np.cumsum(slash, dtype=np.int32)
                start_idx = np.maximum.accumulate(np.where(tok, np.arange(len(b), dtype=np.int32), 0))
                before = cs[start_idx] - slash[start_idx]
                b[((cs - before) > 0) & ~sep] = SPACE
        first_tok = np.searchsorted(np.flatnonzero(tok), np.append(head, len(b)))
        counts = np.diff(first_tok)                      # tokens per line
        text = b.tobytes()
        try:
            values = np.fromstring(text, dtype=np.float64 if dtype is float else np.int64, sep=" ")
        except ValueError:
            values = None
        if values is None or len(values) != int(counts.sum()):
            bad = next((t for t in text.split() if not _is_number(t, dtype)), b"?")
            raise ValueError(f"bad number '{bad[:40].decode('ascii', 'replace')}'")
        return values, counts

    def word(self, word: str) -> np.ndarray:
        """(L,) True for lines starting with ``word`` and a space (``usemtl``)."""
        w = np.frombuffer(word.encode() + b" ", np.uint8)
        s = self.start
        ok = np.flatnonzero(s + len(w) <= len(self.b))
        out = np.zeros(len(s), bool)
        if len(ok):
            out[ok] = (self.b[s[ok][:, None] + np.arange(len(w))] == w).all(axis=1)
        return out

    def text_of(self, line: int) -> str:
        return self.b[self.start[line]:self.end[line]].tobytes().decode("utf-8", "replace").strip()


def _is_number(token: bytes, dtype) -> bool:
    try:
        (float if dtype is float else int)(token)
        return True
    except ValueError:
        return False


def _join_continuations(raw: bytes) -> bytes:
    """Lines ending in a backslash continue on the next: the backslash and the line break
    become spaces (the same length, so byte offsets keep their meaning)."""
    if raw.find(b"\\") < 0:
        return raw
    return _CONTINUATION.sub(lambda m: b" " * len(m.group()), raw)


def read_obj(p: Path, labels: dict | None = None):
    """The objects of an OBJ file (``o`` statements split them), as
    (name, vertices (V, 3), faces as flat indices (T,) and vertices per polygon (P,)).
    ``labels``, when given, is filled with the ``usemtl`` and ``g`` statements:
    {"material": [(polygons before it, name)], "group": [...]}."""
    raw = _join_continuations(p.read_bytes())
    k = jit.kernels("obj", len(raw) // BYTES_PER_FACE)
    fast = _read_compiled(k, raw, labels) if k is not None else None
    if fast is not None:
        return fast
    lines = _Lines(raw)
    if (lines.b >= 128).any():
        raw.decode("utf-8")  # not text: UnicodeDecodeError, reported by the caller
    is_v, is_f = lines.kind("v"), lines.kind("f")
    is_o = lines.kind("o") if lines.some_start_with("o") else np.zeros(len(is_v), bool)
    v, vcount = lines.numbers(is_v, float)
    if len(vcount) and vcount.min() < 3:
        raise NprError(f"{p}: corrupt OBJ file (a 'v' line has fewer than 3 coordinates)")
    if len(vcount) and (vcount == vcount[0]).all():
        vertices = v.reshape(len(vcount), -1)[:, :3]
    else:
        first = np.cumsum(vcount) - vcount
        vertices = np.stack([v[first], v[first + 1], v[first + 2]], axis=1) if len(vcount) else np.zeros((0, 3))
    idx, fcount = lines.numbers(is_f, int, drop_after_slash=True)
    if len(idx) and not idx.all():
        polygon = int(np.searchsorted(np.cumsum(fcount), np.argmin(idx != 0), side="right"))
        line = int(np.flatnonzero(is_f)[polygon]) + 1
        raise NprError(f"{p}: line {line}: a face uses vertex index 0, but OBJ indices start at 1 "
                       "(was the file written counting from 0?)")
    o_lines = np.flatnonzero(is_o)
    faces_before = np.cumsum(is_f, dtype=np.int64) - is_f
    breaks = [(int(faces_before[k]), lines.text_of(int(k))[2:].strip()) for k in o_lines]
    if labels is not None:
        for kind, word, skip in (("material", "usemtl", 7), ("group", "g", 2)):
            if not lines.some_start_with(word[0]):   # most files have no such statement: no pass over the lines
                labels[kind] = []
                continue
            rows = lines.word(word) if len(word) > 1 else lines.kind(word)
            labels[kind] = [(int(faces_before[k]), lines.text_of(int(k))[skip:].strip())
                            for k in np.flatnonzero(rows)]
    return np.ascontiguousarray(vertices), idx, fcount, breaks


def _read_compiled(k, raw: bytes, labels: dict | None):
    """``read_obj``'s result from the compiled parser (``nprcli/kernels/obj``), or None when
    the file has anything it does not handle (the numpy path then reads it and says what is
    wrong): non-ASCII bytes, unusual numbers, a line of fewer than 3 coordinates, index 0."""
    b = np.frombuffer(raw, np.uint8)
    cut = raw.find(b"\n", len(raw) // 2) + 1 if len(raw) >= PARALLEL_BYTES else 0
    parts = [(0, cut), (cut, len(raw))] if cut > 0 else [(0, len(raw))]   # at a line's start
    counts = jit.on_threads(parts, lambda s, e: k.count(b, s, e))
    if not all(c[5] for c in counts):
        return None
    total = np.array([c[:5] for c in counts], np.int64)           # (parts, 5): vl, vt, fl, ft, sp
    start = np.vstack([np.zeros((1, 5), np.int64), np.cumsum(total, axis=0)])
    vl, vt, fl, ft, sp = start[-1].tolist()
    v, vcount, idx, fcount = np.empty(vt), np.empty(vl, np.int64), np.empty(ft, np.int64), np.empty(fl, np.int64)
    special = np.empty((sp, 3), np.int64)
    slows = [np.empty((t[1] // 50 + 16, 3), np.int64) for t in total.tolist()]

    def parse(p):
        (s, e), a, z = parts[p], start[p], start[p + 1]
        return k.parse(b, s, e, v[a[1]:z[1]], vcount[a[0]:z[0]], idx[a[3]:z[3]], fcount[a[2]:z[2]],
                       special[a[4]:z[4]], slows[p])
    done = jit.on_threads([(p,) for p in range(len(parts))], parse)
    if not all(ok for _, ok in done) or (len(vcount) and vcount.min() < 3):
        return None
    for p, (ns, _) in enumerate(done):
        special[start[p][4]:start[p + 1][4], 2] += start[p][2]      # f lines of the parts before
        for at, s, e in slows[p][:ns].tolist():
            v[start[p][1] + at] = float(raw[s:e])
    if len(vcount) and (vcount == vcount[0]).all():
        vertices = v.reshape(len(vcount), -1)[:, :3]
    else:
        first = np.cumsum(vcount) - vcount
        vertices = np.stack([v[first], v[first + 1], v[first + 2]], axis=1) if len(vcount) else np.zeros((0, 3))
    statements = []
    for s, e, before in special.tolist():
        text = raw[s:e].replace(b"\t", b" ").replace(b"\r", b" ")
        statements.append((text, before))
    breaks = [(before, _text(t)[2:].strip()) for t, before in statements if _starts(t, b"o")]
    if labels is not None:
        labels["material"] = [(before, _text(t)[7:].strip()) for t, before in statements if t.startswith(b"usemtl ")]
        labels["group"] = [(before, _text(t)[2:].strip()) for t, before in statements if _starts(t, b"g")]
    return np.ascontiguousarray(vertices), idx, fcount, breaks


def _starts(text: bytes, letter: bytes) -> bool:
    """A statement line of ``letter`` and a space (``_Lines.kind``)."""
    return len(text) >= 2 and text[:1] == letter and text[1:2] == b" "


def _text(text: bytes) -> str:
    return text.decode("utf-8", "replace").strip()
