"""Compiled OBJ parsing (``nprcli.mesh.obj_reader.read_obj``'s fast path): one pass over the
bytes for the ``v`` and ``f`` lines of a well-formed file, with the same numbers.

A float is m * 10^e with m < 2^53 and |e| <= 22 in nearly every exported file ("%.6f"): one
IEEE multiplication or division of two exact doubles then gives the correctly rounded value
(Clinger's fast path), the same bits as the numpy path's parser. Other tokens are handed back
by position to be parsed by Python's ``float``, which rounds the same way. Anything the fast
path does not know (other characters, a face index 0, malformed numbers) makes it give up, and
the numpy path reads the file and reports what is wrong."""

from __future__ import annotations

import numba
import numpy as np

SPACE, TAB, CR, LF, SLASH = 32, 9, 13, 10, 47
MAX_EXACT = 2 ** 53
POW10 = np.array([10.0 ** k for k in range(23)])


@numba.njit(cache=True, nogil=True, inline="always")
def _is_sep(c):
    return c == SPACE or c == TAB or c == CR or c == LF


@numba.njit(cache=True, nogil=True)
def count(b, i, n):
    """(v lines, v tokens, f lines, f tokens, other statement lines ('o', 'g', 'u' first), ok)
    of the lines in b[i:n] (i at a line's start, n at one or the end)."""
    vl = vt = fl = ft = sp = 0
    while i < n:
        c = b[i]
        if c >= 128:
            return 0, 0, 0, 0, 0, False
        kind = 0
        if i + 1 < n and (c == 118 or c == 102) and (b[i + 1] == SPACE or b[i + 1] == TAB or b[i + 1] == CR):
            kind = 1 if c == 118 else 2
        elif c == 111 or c == 103 or c == 117:   # o, g, u(semtl)
            sp += 1
        j = i + 1 if kind else i
        tokens = 0
        prev_sep = True
        while j < n and b[j] != LF:
            if b[j] >= 128:
                return 0, 0, 0, 0, 0, False
            sep = _is_sep(b[j])
            if kind and not sep and prev_sep:
                tokens += 1
            prev_sep = sep
            j += 1
        if kind == 1:
            vl += 1
            vt += tokens
        elif kind == 2:
            fl += 1
            ft += tokens
        i = j + 1
    return vl, vt, fl, ft, sp, True


@numba.njit(cache=True, nogil=True)
def _float(b, s, e):
    """(value, ok) of the token b[s:e] by the fast path; ok = 0: not a number this path
    knows (the caller gives up), 2: a number for Python's float to parse."""
    i = s
    neg = False
    if b[i] == 43 or b[i] == 45:
        neg = b[i] == 45
        i += 1
    m = 0
    digits = 0       # significant digits taken into m
    exp10 = 0
    seen = 0
    long = False
    while i < e and 48 <= b[i] <= 57:
        if m > 0 or b[i] != 48:
            if digits < 19:
                m = m * 10 + (b[i] - 48)
                digits += 1
            else:
                long = True
                exp10 += 1
        seen += 1
        i += 1
    if i < e and b[i] == 46:
        i += 1
        while i < e and 48 <= b[i] <= 57:
            if m > 0 or b[i] != 48:
                if digits < 19:
                    m = m * 10 + (b[i] - 48)
                    digits += 1
                    exp10 -= 1
                else:
                    long = True
            else:
                exp10 -= 1
            seen += 1
            i += 1
    if seen == 0:
        return 0.0, 0
    if i < e and (b[i] == 101 or b[i] == 69):
        i += 1
        eneg = False
        if i < e and (b[i] == 43 or b[i] == 45):
            eneg = b[i] == 45
            i += 1
        if i >= e:
            return 0.0, 0
        x = 0
        while i < e and 48 <= b[i] <= 57:
            if x < 100000:
                x = x * 10 + (b[i] - 48)
            i += 1
        exp10 += -x if eneg else x
    if i != e:
        return 0.0, 0
    if long or m >= MAX_EXACT or exp10 > 22 or exp10 < -22:
        return 0.0, 2
    v = float(m)
    if exp10 > 0:
        v = v * POW10[exp10]
    elif exp10 < 0:
        v = v / POW10[-exp10]
    return (-v if neg else v), 1


@numba.njit(cache=True, nogil=True, inline="always")
def _index(b, s, e):
    """(value, ok) of the face token b[s:e]: a non-zero integer of up to 18 digits, what
    follows a slash dropped ("7/3/2" is 7)."""
    t = s
    neg = False
    if b[t] == 43 or b[t] == 45:
        neg = b[t] == 45
        t += 1
    x = 0
    nd = 0
    while t < e and 48 <= b[t] <= 57:
        x = x * 10 + (b[t] - 48)
        nd += 1
        t += 1
    if nd == 0 or nd > 18 or x == 0 or (t < e and b[t] != SLASH):
        return 0, False
    return (-x if neg else x), True


@numba.njit(cache=True, nogil=True)
def parse(b, i, n, vals, vcount, idx, fcount, special, slow):
    """Fills, for the lines in b[i:n] (as ``count`` counted them), the v values, tokens per v
    line, f indices, tokens per f line, the other statement lines (K, 3) as (start, end, f
    lines before in this part), and the slow tokens (S, 3) as (index in this part's v
    values, start, end). Returns (slow tokens, ok)."""
    ns = 0
    a = li = fi = li_f = si = 0
    while i < n:
        c = b[i]
        end = i
        while end < n and b[end] != LF:
            end += 1
        kind = 0
        if i + 1 < n and (c == 118 or c == 102) and (b[i + 1] == SPACE or b[i + 1] == TAB or b[i + 1] == CR):
            kind = 1 if c == 118 else 2
        elif c == 111 or c == 103 or c == 117:
            special[si, 0] = i
            special[si, 1] = end
            special[si, 2] = li_f
            si += 1
        if kind:
            j = i + 1
            tokens = 0
            while j < end:
                while j < end and _is_sep(b[j]):
                    j += 1
                if j >= end:
                    break
                s = j
                while j < end and not _is_sep(b[j]):
                    j += 1
                tokens += 1
                if kind == 1:
                    v, ok = _float(b, s, j)
                    if ok == 0:
                        return ns, False
                    if ok == 2:
                        if ns == slow.shape[0]:
                            return ns, False
                        slow[ns, 0] = a
                        slow[ns, 1] = s
                        slow[ns, 2] = j
                        ns += 1
                    vals[a] = v
                    a += 1
                else:
                    x, ok = _index(b, s, j)
                    if not ok:
                        return ns, False
                    idx[fi] = x
                    fi += 1
            if kind == 1:
                vcount[li] = tokens
                li += 1
            else:
                fcount[li_f] = tokens
                li_f += 1
        i = end + 1
    return ns, True
