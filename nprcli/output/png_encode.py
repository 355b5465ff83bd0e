"""PNG encoding of an 8-bit image: rows deflated in bands on several threads.

Pillow's encoder is single-threaded and tries every row filter; a 4096 x 4096 RGBA line
drawing took it 0.49 s, most of the whole render. A line drawing is mostly runs of one colour,
which deflate finds without any filter ("None" was smaller than "Up" and "Sub" on the bunny),
so rows go in unfiltered, and the image is cut into fixed bands of ``BAND_ROWS`` rows, each
deflated as a raw stream ended by a sync flush (the last by the finish), the parts joined
into one zlib stream as pigz does. zlib releases the GIL while it deflates, so bands run in
parallel: 0.135 s for the same image on two cores, 12 % smaller than Pillow's file.

The bytes depend only on the pixels and zlib: the band size is fixed, never the thread count,
so the same drawing gives the same file on any machine with the same zlib.
"""

from __future__ import annotations

import os
import struct
import zlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np

BAND_ROWS = 256
LEVEL = 6
COLOUR_TYPES = {1: 0, 2: 4, 3: 2, 4: 6}  # channels -> PNG colour type (grey, grey+alpha, RGB, RGBA)
MAX_THREADS = 4


def encode_png(pixels: np.ndarray, level: int = LEVEL, runs: bool = False) -> bytes:
    """The PNG file of ``pixels``: (H, W, C) or (H, W) uint8, C = 1 grey, 2 grey + alpha,
    3 RGB, 4 RGBA (straight alpha, as PIL's RGBA). ``runs``: deflate looks for runs of one
    byte only (zlib's Z_RLE): for line drawings on a plain ground, twice as fast and no bigger
    (the bunny at 4096 x 4096: 0.09 against 0.19 s, 357 against 361 kB); for fills and
    textures, whose repeats are not runs, up to 12 times bigger."""
    if pixels.dtype != np.uint8:
        raise ValueError(f"PNG pixels must be uint8, not {pixels.dtype}")
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    h, w, c = pixels.shape
    if c not in COLOUR_TYPES or h == 0 or w == 0:
        raise ValueError(f"cannot write a {h} x {w} image of {c} channels as PNG")
    flat = pixels.reshape(h, w * c)
    starts = range(0, h, BAND_ROWS)

    def deflate(y0: int) -> tuple[bytes, int, int]:
        """(raw deflate stream, Adler-32, length) of rows y0.. of the band, each led by its filter
        byte; the band's rows are copied one band at a time, never the whole image."""
        band = np.empty((min(BAND_ROWS, h - y0), 1 + w * c), np.uint8)
        band[:, 0] = 0  # filter type None
        band[:, 1:] = flat[y0:y0 + len(band)]
        z = zlib.compressobj(level, zlib.DEFLATED, -15, 8,   # raw deflate: one zlib header for all bands
                             zlib.Z_RLE if runs else zlib.Z_DEFAULT_STRATEGY)
        last = y0 + len(band) >= h
        data = z.compress(band) + z.flush(zlib.Z_FINISH if last else zlib.Z_SYNC_FLUSH)
        return data, zlib.adler32(band), band.size

    threads = min(len(starts), MAX_THREADS, os.cpu_count() or 1)
    if threads > 1:
        with ThreadPoolExecutor(max_workers=threads) as pool:
            parts = list(pool.map(deflate, starts))
    else:
        parts = [deflate(y0) for y0 in starts]
    adler = parts[0][1]
    for _, part_adler, length in parts[1:]:
        adler = adler32_combine(adler, part_adler, length)
    idat = b"".join([b"\x78\x9c", *(p[0] for p in parts), struct.pack(">I", adler)])  # deflate, 32K window
    head = struct.pack(">IIBBBBB", w, h, 8, COLOUR_TYPES[c], 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", head) + _chunk(b"IDAT", idat) + _chunk(b"IEND", b"")


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)))


ADLER_BASE = 65521


def adler32_combine(first: int, second: int, second_length: int) -> int:
    """The Adler-32 of two byte strings joined, from each one's checksum and the second's
    length (zlib's adler32_combine, which Python's zlib does not expose)."""
    rem = second_length % ADLER_BASE
    a = ((first & 0xFFFF) + (second & 0xFFFF) + ADLER_BASE - 1) % ADLER_BASE
    b = (rem * (first & 0xFFFF) + (first >> 16) + (second >> 16) + ADLER_BASE - rem) % ADLER_BASE
    return a | (b << 16)
