"""Broad phase of the intersection search: the pairs of boxes that overlap, from a multi-level
uniform grid, so that a scene mixing big and small faces costs what its overlaps cost.

Levels: level 0 has cells of ``base``, level L of ``base * 2 ** L``; a box of extent e (its
longest side) sits at the first level with e <= cell, so it touches at most two cells an axis
there. Two boxes of one level meet in a cell both touch; a box of a finer level is hashed at
the coarser one's cells too (only where that level has boxes).

In a cell, entries are sorted by their box's low x (quantized inside the cell, rounding kept
monotone), so each entry pairs only with the later ones that start before its box ends (a
sweep over x, with no sort per cell). A pair is kept in one cell only: the one holding the low
corner of the two boxes' overlap, known from a 3-bit mask per (box, cell) entry (bit c: the
cell is the box's first along axis c): the pair's cell holds it when the masks OR to 7. Pairs
come in chunks of about PAIR_CHUNK, never all at once.

With the intersections kernels (``nprcli.jit``; big meshes) the entries are made and walked
compiled, and the pairs come out tested already: boxes that meet, faces sharing no vertex
(``_kernel_steps``).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

CELL_BITS = 16     # cell coordinates an axis (level 0 has under 2 ** CELL_BITS cells across)
X_BITS = 63 - 3 * CELL_BITS - 1   # the quantized low x inside a cell, below the cell key
_TOP = (1 << X_BITS) - 1
PAIR_CHUNK = 1 << 18    # candidate pairs handed on at a time (two chunks are tested while the next is found)
TESTED_CHUNK = 1 << 16  # the same, tested already by the kernels (small: the search ends when the last is tested)
SWEEP_BLOCK = 1 << 17   # probes walked together (smaller: less memory, as fast: 2.5M faces, -100 MB peak)
BLOCKS = 32             # neighbourhoods an axis for the levels' smoothing
SMOOTH_SHARE = 0.75
MAX_LEVEL = 40

_OFFSETS = np.array([(dx, dy, dz) for dz in (0, 1) for dy in (0, 1) for dx in (0, 1)], np.int64)   # (8, 3)
_OFFSET_KEY = ((_OFFSETS[:, 0] << (2 * CELL_BITS)) | (_OFFSETS[:, 1] << CELL_BITS) | _OFFSETS[:, 2]) << X_BITS
_OFFSET_MASK = ((_OFFSETS == 0) * np.array([1, 2, 4])).sum(axis=1).astype(np.uint8)
# _FITS[s, o]: offset o stays inside a box spanning 1 + bit c of s cells along axis c
_FITS = np.array([[bool(np.all(_OFFSETS[o] <= [(s >> c) & 1 for c in range(3)])) for o in range(8)]
                  for s in range(8)])


def min_base(lo: np.ndarray, hi: np.ndarray) -> float:
    """The smallest level-0 cell for boxes within lo (3,) .. hi (3,): cell coordinates (one
    cell of margin each side) stay under 2 ** CELL_BITS."""
    return 2.0 * float((hi - lo).max()) / (1 << (CELL_BITS - 1))


def box_levels(lo: np.ndarray, hi: np.ndarray, base: float, pad: float = 0.0) -> np.ndarray:
    """(N,) int8 level of each box (lo, hi (3, N)) grown by pad: the smallest L >= 0 with
    extent <= base * 2 ** L (the extent of the grown corners, hi + pad - (lo - pad))."""
    ext, side = np.empty(lo.shape[1]), np.empty(lo.shape[1])
    for c in range(3):
        out = ext if c == 0 else side
        if pad:
            np.add(hi[c], pad, out=out)
            out -= lo[c] - pad
        else:
            np.subtract(hi[c], lo[c], out=out)
        if c:
            np.maximum(ext, side, out=ext)
    np.maximum(ext, 1e-300, out=side)
    side /= base
    with np.errstate(divide="ignore"):
        np.log2(side, out=side)
    np.ceil(side, out=side)
    np.clip(side, 0, MAX_LEVEL, out=side)
    lev = side.astype(np.int8)
    np.exp2(side, out=side)
    side *= base
    lev += ext > side    # log2 rounding: a box must fit its level's cell
    return lev


def _entries(lo: np.ndarray, hi: np.ndarray, ids: np.ndarray, pad: float, origin: np.ndarray, cell: float):
    """Every (sort key, box index into ids, low-corner mask, quantized high x) of the cells
    that each box ids of lo, hi (3, N), grown by pad, touches. Sort key: the cell's packed
    coordinates, then the box's quantized low x inside it (0 past its first cell); the high x
    is quantized the same way (the top value before its last cell)."""
    packed = np.zeros(len(ids), np.int64)
    span = []
    for c in range(3):
        fa = lo[c][ids]
        fa -= pad
        fa -= origin[c]
        fa /= cell
        fb = hi[c][ids]
        fb += pad
        fb -= origin[c]
        fb /= cell
        ac, bc = np.floor(fa), np.floor(fb)
        if c == 0:
            qlo = np.minimum(np.floor((fa - ac) * (1 << X_BITS)), _TOP).astype(np.int32)
            qhi = np.minimum(np.floor((fb - bc) * (1 << X_BITS)), _TOP).astype(np.int32)
        del fa, fb
        packed |= ac.astype(np.int64) << ((2 - c) * CELL_BITS)
        span.append((bc - ac).astype(np.int32))
        del ac, bc
    packed <<= X_BITS
    wide = np.flatnonzero((span[0] > 1) | (span[1] > 1) | (span[2] > 1))
    code = (span[0] | (span[1] << 1) | (span[2] << 2)).astype(np.uint8)
    code[wide] = 8                       # not expanded slot by slot
    count = np.bincount(code, minlength=9)[:8] @ _FITS.sum(axis=1)
    if len(wide):
        wide_count = (span[0][wide] + 1).astype(np.int64) * (span[1][wide] + 1) * (span[2][wide] + 1)
        count += int(wide_count.sum())
    out = (np.empty(count, np.int64), np.empty(count, np.int32), np.empty(count, np.uint8),
           np.empty(count, np.int32))
    at = _small_entries(packed, qlo, qhi, code, out)
    if len(wide):
        for o, w in zip(out, _wide_entries(packed[wide], qlo[wide], qhi[wide], [x[wide] for x in span])):
            o[at:] = w
        out[1][at:] = wide[out[1][at:]]
    return out


def _wide_entries(packed, qlo, qhi, span):
    """_entries for boxes of any span (cells an axis, less one: span (3,) of (N,))."""
    count = (span[0] + 1) * (span[1] + 1) * (span[2] + 1)
    owner = np.repeat(np.arange(len(packed)), count)
    k = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    sx, sy = span[0][owner] + 1, span[1][owner] + 1
    dx, dy, dz = k % sx, (k // sx) % sy, k // (sx * sy)
    key = packed[owner] + (((dx.astype(np.int64) << (2 * CELL_BITS)) | (dy.astype(np.int64) << CELL_BITS) | dz)
                           << X_BITS)
    key += np.where(dx == 0, qlo[owner], 0)
    mask = (dx == 0).astype(np.uint8) | ((dy == 0).astype(np.uint8) << 1) | ((dz == 0).astype(np.uint8) << 2)
    return key, owner, mask, np.where(dx == sx - 1, qhi[owner], _TOP)


def _small_entries(packed, qlo, qhi, code, out) -> int:
    """Fill ``out`` (key, owner, mask, high x) with the entries of the boxes spanning at most 2
    cells an axis (``code`` (N,): bit c set where the box spans two along axis c; 8 for the
    others): boxes of one code are expanded together, slot by slot. Returns the count."""
    key, owner, mask, top = out
    by = np.argsort(code, kind="stable")   # a radix sort on bytes
    cut = np.searchsorted(code[by], np.arange(9))
    at = 0
    for c in range(8):
        g = by[cut[c]:cut[c + 1]]
        if len(g) == 0:
            continue
        p0, qh = packed[g], qhi[g]
        pq = p0 + qlo[g]
        for slot in np.flatnonzero(_FITS[c]):
            dx = _OFFSETS[slot, 0]
            end = at + len(g)
            np.add(pq if dx == 0 else p0, _OFFSET_KEY[slot], out=key[at:end])
            owner[at:end] = g
            mask[at:end] = _OFFSET_MASK[slot]
            top[at:end] = qh if dx == (c & 1) else _TOP
            at = end
    return at


def _sorted(key, owner, mask, qhi):
    """The entries sorted by key; the keys (E + 1,) end with a sentinel above every key."""
    order = np.argsort(key)
    out = np.empty(len(key) + 1, np.int64)
    np.take(key, order, out=out[:-1], mode="clip")   # not "raise", which takes into a buffer first
    out[-1] = np.iinfo(np.int64).max
    del key                   # one array at a time: the unsorted one is freed before the next
    owner = owner[order]
    mask = mask[order]
    return out, owner, mask, qhi[order]


def _pairs(key, owner, mask, qhi, probe_key, probe_owner, probe_mask, probe_qhi, same: bool):
    """Pairs (probe box, box) of entries in one cell whose quantized x ranges meet, each in
    the cell owning it. ``same``: the probes are the entries themselves (each pair once).
    key: sorted, with a sentinel at the end (see _sorted).

    Sorted by (cell, low x), an entry's partners are the run of entries from the first of
    its cell (the next entry when ``same``) up to the last whose key is within its limit
    (its cell, its high x): the runs are walked one step at a time for all probes at once,
    dropping the probes whose run has ended (no binary search, no index arithmetic)."""
    sentinel = key   # (E + 1,): the last is above every key
    parts_i, parts_j, size = [], [], 0
    for s in range(0, len(probe_key), SWEEP_BLOCK):
        pk = probe_key[s:s + SWEEP_BLOCK]
        lim = (pk & ~_TOP) | probe_qhi[s:s + SWEEP_BLOCK]
        p = np.arange(s, s + len(pk))
        j = p + 1 if same else np.searchsorted(key, pk & ~_TOP, side="left")
        while len(p):
            ok = sentinel[j] <= lim
            p, j, lim = p[ok], j[ok], lim[ok]
            own = (probe_mask[p] | mask[j]) == 7
            parts_i.append(probe_owner[p[own]])
            parts_j.append(owner[j[own]])
            size += len(parts_i[-1])
            if size >= PAIR_CHUNK:
                yield np.concatenate(parts_i), np.concatenate(parts_j)
                parts_i, parts_j, size = [], [], 0
            j = j + 1
    if size:
        yield np.concatenate(parts_i), np.concatenate(parts_j)


def _occupied_near(key: np.ndarray, probe_key: np.ndarray) -> np.ndarray:
    """(P,) True where a probe's low-corner cell is a cell of ``key`` or one below it (along any
    axes): the only probes whose cells (a box at most two cells wide an axis) can meet one."""
    cells = np.unique(key >> X_BITS)
    d = np.array([-1, 0])
    near = (d[:, None, None] << (2 * CELL_BITS)) + (d[None, :, None] << CELL_BITS) + d[None, None, :]
    around = np.unique((cells[:, None] + near.reshape(1, -1)).reshape(-1))
    pos = np.clip(np.searchsorted(around, probe_key), 0, len(around) - 1)
    return around[pos] == probe_key


def _smoothed(lo, lev, origin, extent, pad=0.0):
    """Levels raised by one where most boxes of their neighbourhood (one of BLOCKS ** 3 blocks
    over the scene) sit one level up: a surface whose faces straddle a level boundary is then
    hashed at one level, with no probing across levels (a box may sit above its own level,
    never below). extent: the scene's largest side; the boxes' low corners are lo - pad."""
    top = int(lev.max())
    if top == 0:
        return lev
    size = extent / BLOCKS * (1 + 1e-9)
    block = np.zeros(len(lev), np.int32)   # BLOCKS ** 3 blocks
    x = np.empty(len(lev))
    for c in range(3):
        if pad:
            np.subtract(lo[c], pad, out=x)
            x -= origin[c]
        else:
            np.subtract(lo[c], origin[c], out=x)
        x /= size
        a = x.astype(np.int64)
        np.clip(a, 0, BLOCKS - 1, out=a)
        block *= BLOCKS
        block += a
        del a
    del x
    table = np.bincount(block.astype(np.int64) * (top + 1) + lev, minlength=BLOCKS ** 3 * (top + 1))
    cum = np.cumsum(table.reshape(-1, top + 1), axis=1)
    usual = np.argmax(cum >= SMOOTH_SHARE * cum[:, -1:], axis=1).astype(np.int8)   # most boxes of a block: at most here
    up = usual[block]
    del block
    np.minimum(up, lev + 1, out=up)
    np.maximum(lev, up, out=up)
    return up


def _capped(lo, hi, lev, base, origin, pad):
    """The levels with the few biggest boxes hashed at a finer level than their own (in more
    cells): a big thin face is then paired only with what lies near it, not with all of a big
    cell. The cap is the finest level at which those boxes add at most one entry per box."""
    top = int(lev.max())
    counts = np.bincount(lev, minlength=top + 1)
    for cap in range(top):
        if counts[cap + 1:].sum() * 8 > len(lev):
            continue
        big = np.flatnonzero(lev > cap)
        cell = base * 2.0 ** cap
        n = np.ones(len(big))
        for c in range(3):
            n *= np.floor((hi[c][big] + pad - origin[c]) / cell) - np.floor((lo[c][big] - pad - origin[c]) / cell) + 1
        if n.sum() <= len(lev):
            lev = lev.copy()
            lev[big] = cap
            return lev
    return lev


def _numpy_steps(lo, hi, pad, origin):
    """The steps of a search over boxes lo, hi (3, N) grown by pad, done by numpy: ``grid(ids,
    cell)``: the sorted entries (key (E + 1,) with a sentinel, rest) of boxes ids at one cell
    size; ``probes(ids, cell)``: their entries unsorted (key (P,), rest); ``pairs(key, rest,
    probe_key, probe_rest, same)``: the chunks of pairs of :func:`_pairs`. rest: (owner (E,)
    int32 box ids, mask, quantized high x)."""
    def grid(ids, cell):
        key, owner, mask, qhi = _sorted(*_entries(lo, hi, ids, pad, origin, cell))
        return key, (ids.astype(np.int32)[owner], mask, qhi)

    def probes(ids, cell):
        key, owner, mask, qhi = _entries(lo, hi, ids, pad, origin, cell)
        return key, (ids.astype(np.int32)[owner], mask, qhi)

    def pairs(key, rest, probe_key, probe_rest, same):
        return _pairs(key, *rest, probe_key, *probe_rest, same)
    return grid, probes, pairs


def _kernel_steps(kern, lo, hi, pad, origin, corners):
    """:func:`_numpy_steps` done by the intersections kernels ``kern`` (see ``nprcli.jit``):
    rest is one int64 payload an entry, the probes are sorted too, and ``pairs`` yields only
    the pairs whose boxes meet and whose faces (corners (N, 3) vertex ids) share no vertex, in
    another order."""
    lo, hi, origin = np.ascontiguousarray(lo), np.ascontiguousarray(hi), np.ascontiguousarray(origin, np.float64)
    corners = np.ascontiguousarray(corners)
    pad = float(pad)

    def grid(ids, cell):
        """Sorted entries (a merge of the boxes' runs: see the kernels), made with no array of
        the unsorted entries and no sort order of them."""
        key, meta, count = kern.box_keys(lo, hi, ids, pad, origin, float(cell))
        order = np.argsort(key)
        key, meta = key[order], meta[order]   # one at a time: each unsorted one is freed at once
        del order
        wide = np.flatnonzero(((meta >> kern.META_CODE) & 15) == kern.WIDE)
        if len(wide):   # few: their entries are made and sorted apart
            wide_key, wide_pay = kern.entries(lo, hi, meta[wide] >> kern.META_ID, pad, origin, float(cell))
            by = np.argsort(wide_key)
            wide_key, wide_pay = wide_key[by], wide_pay[by]
        else:
            wide_key = wide_pay = np.zeros(0, np.int64)
        return kern.merged_entries(key, meta, count, wide_key, wide_pay)

    def probes(ids, cell):   # sorted too: the walk finds each probe's cell from the last one's
        key, pay = grid(ids, cell)
        return key[:-1], pay

    def step(state, key, pay, probe_key, probe_pay, same):
        """One chunk of the walk of probes state[0] .. state[2] (state[1]: the entry it is at),
        state moved on."""
        out_i, out_j = np.empty(TESTED_CHUNK, np.int32), np.empty(TESTED_CHUNK, np.int32)
        n, state[0], state[1] = kern.walk(key, pay, probe_key, probe_pay, same, lo, hi, pad, corners, *state,
                                          out_i, out_j)
        return out_i[:n], out_j[:n]

    def pairs(key, pay, probe_key, probe_pay, same):
        count = len(probe_key)
        cut = [0, count] if count < 2 * SWEEP_BLOCK else [0, count // 2, count]
        states = [[a, -1, b] for a, b in zip(cut[:-1], cut[1:])]
        if len(states) == 1:   # few probes: no thread
            while states[0][0] < count:
                yield step(states[0], key, pay, probe_key, probe_pay, same)
            return
        # many: the two halves of the probes walked at once (the kernel lets go of the GIL)
        with ThreadPoolExecutor(max_workers=len(states)) as pool:
            while states:
                found = [pool.submit(step, st, key, pay, probe_key, probe_pay, same) for st in states]
                for f in found:
                    i, j = f.result()
                    if len(i):
                        yield i, j
                states = [st for st in states if st[0] < st[2]]
    return grid, probes, pairs


def candidate_pairs(lo: np.ndarray, hi: np.ndarray, base: float, origin: np.ndarray, pad: float = 0.0,
                    corners: np.ndarray | None = None, kern=None):
    """Yield chunks (i, j) of box indices (each unordered pair once, i != j) sharing the grid
    cell that holds the low corner of their overlap: every pair of boxes (lo, hi (3, N), one
    row an axis), grown by ``pad``, that overlap, and some that do not (the caller tests the
    boxes).

    ``base``: level-0 cell size, at least :func:`min_base`; ``origin`` (3,): a cell or more
    below every box. With ``kern`` (the intersections kernels, see ``nprcli.jit``) and
    ``corners`` (N, 3), the vertex ids of each box's face: only the pairs whose boxes overlap
    and whose faces share no vertex, in another order."""
    if lo.shape[1] < 2:
        return
    grid, probes, pairs = _numpy_steps(lo, hi, pad, origin) if kern is None else \
        _kernel_steps(kern, lo, hi, pad, origin, corners)
    lev = box_levels(lo, hi, base, pad)
    extent = float((hi.max(axis=1) + pad - origin).max())
    lev = _capped(lo, hi, _smoothed(lo, lev, origin, extent, pad), base, origin, pad)
    counts = np.bincount(lev)
    for m in np.flatnonzero(counts):
        here = np.flatnonzero(lev == m)   # boxes of one level (in any order: the pairs do not depend on it)
        cell = base * 2.0 ** m
        key, rest = grid(here, cell)
        del here
        yield from pairs(key, rest, key[:-1], rest, True)
        if counts[:m].sum() == 0:
            del key, rest   # before the next level's entries are made
            continue
        finer = np.flatnonzero(lev < m)
        if 8 * counts[m] < len(finer):   # few coarse boxes: only the finer ones near them
            a = [np.floor((lo[c][finer] - pad - origin[c]) / cell).astype(np.int64) for c in range(3)]
            packed = (a[0] << (2 * CELL_BITS)) | (a[1] << CELL_BITS) | a[2]
            finer = finer[_occupied_near(key, packed)]
        probe_key, probe_rest = probes(finer, cell)
        del finer
        yield from pairs(key, rest, probe_key, probe_rest, False)
        del key, rest, probe_key, probe_rest


def cross_candidate_pairs(lo: np.ndarray, hi: np.ndarray, side: np.ndarray, base: float, origin: np.ndarray,
                          corners: np.ndarray | None = None, kern=None):
    """Like :func:`candidate_pairs`, but only pairs (i, j) with i on side 0 and j on side 1
    (``side`` (N,) bool, True for side 1): each side's boxes of a level are probed by the
    other side's boxes of that level or finer, so no pair within a side is ever formed.
    ``corners``, ``kern``: as for candidate_pairs."""
    if lo.shape[1] < 2 or side.all() or not side.any():
        return
    grid, find_probes, pairs = _numpy_steps(lo, hi, 0.0, origin) if kern is None else \
        _kernel_steps(kern, lo, hi, 0.0, origin, corners)
    own = box_levels(lo, hi, base)
    lev = _capped(lo, hi, own, base, origin, 0.0)
    for m in range(int(lev.max()) + 1):
        cell = base * 2.0 ** m
        for s in (False, True):   # entries of side s at level m; probes of the other side
            here = np.flatnonzero((lev == m) & (side == s))
            probes = np.flatnonzero((lev <= m if s else lev < m) & (side != s))
            if len(here) == 0 or len(probes) == 0:
                continue
            key, rest = grid(here, cell)
            if 8 * len(here) < len(probes):   # few boxes: only the probes near them (and the big ones)
                a = [np.floor((lo[c][probes] - origin[c]) / cell).astype(np.int64) for c in range(3)]
                near = _occupied_near(key, (a[0] << (2 * CELL_BITS)) | (a[1] << CELL_BITS) | a[2])
                probes = probes[near | (own[probes] > m)]
            for i, j in pairs(key, rest, *find_probes(probes, cell), False):
                yield (i, j) if s else (j, i)   # side 0 first
