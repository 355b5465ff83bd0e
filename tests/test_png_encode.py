"""The threaded PNG encoder: files any reader decodes to the same pixels, bytes that do not
depend on the thread count, and the Adler-32 combination it relies on."""

import io
import struct
import zlib

import numpy as np
import pytest
from PIL import Image

from nprcli.output import png_encode
from nprcli.output.png_encode import adler32_combine, encode_png

MODES = {1: "L", 2: "LA", 3: "RGB", 4: "RGBA"}


def _pixels(h, w, c, seed=0):
    rng = np.random.default_rng(seed)
    img = np.full((h, w, c), 255, np.uint8)
    img[rng.random((h, w)) < 0.1] = rng.integers(0, 256, c, dtype=np.uint8)  # sparse ink, like a drawing
    noisy = img[h // 3: h // 3 + 3]
    noisy[...] = rng.integers(0, 256, noisy.shape, dtype=np.uint8)  # noisy rows
    return img


@pytest.mark.parametrize("runs", [False, True], ids=["default", "runs"])
@pytest.mark.parametrize("channels", [1, 2, 3, 4])
@pytest.mark.parametrize("shape", [(1, 1), (3, 7), (256, 5), (257, 33), (700, 130)])
def test_pillow_reads_the_same_pixels(channels, shape, runs):
    img = _pixels(*shape, channels)
    data = encode_png(img, runs=runs)
    read = Image.open(io.BytesIO(data))
    read.load()
    assert read.mode == MODES[channels] and read.size == (shape[1], shape[0])
    got = np.asarray(read)
    np.testing.assert_array_equal(got.reshape(img.shape), img)


def test_zlib_stream_and_chunks_are_valid():
    img = _pixels(900, 64, 4)
    data = encode_png(img)
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, raw = 8, b""
    kinds = []
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        (crc,) = struct.unpack(">I", data[pos + 8 + n:pos + 12 + n])
        assert crc == zlib.crc32(kind + body)
        kinds.append(kind)
        if kind == b"IDAT":
            raw += zlib.decompress(body)  # checks the combined Adler-32
        pos += 12 + n
    assert kinds == [b"IHDR", b"IDAT", b"IEND"]
    rows = np.frombuffer(raw, np.uint8).reshape(900, 1 + 64 * 4)
    assert (rows[:, 0] == 0).all()
    np.testing.assert_array_equal(rows[:, 1:].reshape(img.shape), img)


def test_bytes_do_not_depend_on_threads(monkeypatch):
    img = _pixels(1000, 200, 4, seed=3)
    many = encode_png(img)
    monkeypatch.setattr(png_encode, "MAX_THREADS", 1)
    assert encode_png(img) == many
    monkeypatch.setattr(png_encode.os, "cpu_count", lambda: 16)
    monkeypatch.setattr(png_encode, "MAX_THREADS", 16)
    assert encode_png(img) == many


def test_adler32_combine_matches_zlib():
    rng = np.random.default_rng(1)
    for n in (0, 1, 5, 65521, 65522, 200_000):
        data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        for cut in {0, n // 3, n}:
            a, b = data[:cut], data[cut:]
            assert adler32_combine(zlib.adler32(a), zlib.adler32(b), len(b)) == zlib.adler32(data)


def test_bad_pixels_are_refused():
    with pytest.raises(ValueError, match="uint8"):
        encode_png(np.zeros((2, 2, 4), np.float32))
    with pytest.raises(ValueError, match="5 channels"):
        encode_png(np.zeros((2, 2, 5), np.uint8))
    with pytest.raises(ValueError):
        encode_png(np.zeros((0, 2, 4), np.uint8))


@pytest.mark.parametrize("style", ["default", "toon"])
def test_drawing_png_holds_its_pixels(style):
    """Lines alone are deflated for runs, fills with the default strategy: either way the file
    holds exactly the rasterized pixels."""
    import nprcli
    from nprcli.output.png import render_pixels
    from tests.support import MODELS

    d = nprcli.render(MODELS / "spot.obj", style=style, size=(300, 240))
    assert (d.fills.raster is None) == (style == "default")
    read = Image.open(io.BytesIO(d.to_png()))
    read.load()
    np.testing.assert_array_equal(np.asarray(read), render_pixels(d))
