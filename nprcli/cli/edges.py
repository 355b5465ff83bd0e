"""``npr edges IMAGE -o OUT``: the plain image-space edge detector (Sobel + threshold, thinned
and traced to sub-pixel polylines) on any image file. PNG: the edge image (white edge pixels
on black, or black on white with --invert); SVG: the traced polylines; JSON: the polylines as
strokes of type ``image-edge``."""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

import click

from nprcli.cli.options import ReportingCommand, output_formats, quiet_warnings, verbosity, verbosity_options
from nprcli.errors import NprError, shorten

FORMATS = ("png", "svg", "json")


_Command = ReportingCommand


def load_image(path: str):
    """(H, W) or (H, W, C) uint8/uint16 array of an image file; NprError naming the file."""
    import numpy as np
    from PIL import Image, UnidentifiedImageError

    from nprcli.memory import check_memory, edge_bytes

    p = Path(path)
    if not p.exists():
        raise NprError(f"{path}: no such file")
    if p.is_dir():
        raise NprError(f"{path}: is a directory, not an image")
    try:
        with _open_unchecked(Image, p) as im:
            check_memory(path, f"a {im.size[0]}x{im.size[1]} image", edge_bytes(*im.size))
            im.load()
            if im.mode in ("P", "PA", "1", "CMYK", "YCbCr", "LAB", "HSV", "LA"):
                im = im.convert("RGBA" if "A" in im.mode or "transparency" in im.info else "RGB")
            elif im.mode in ("I", "F"):
                a = np.asarray(im, np.float64)
                lo, hi = float(a.min()), float(a.max())
                return (a - lo) / (hi - lo) if hi > lo else np.zeros_like(a)
            elif im.mode == "I;16":
                return np.asarray(im, np.uint16)
            return np.asarray(im)
    except UnidentifiedImageError:
        raise NprError(f"{path}: not an image file Pillow can read") from None
    except (NprError, MemoryError):
        raise
    except Exception as exc:  # Pillow's decoders raise anything on a corrupt file (SyntaxError, EOFError...)
        raise NprError(f"{path}: cannot read image ({shorten(exc) or type(exc).__name__})") from None


@contextlib.contextmanager
def _open_unchecked(Image, path):
    """``Image.open`` without Pillow's decompression-bomb check (an error naming no limit of
    ours, or a warning line): the caller checks the size against memory before decoding."""
    limit = Image.MAX_IMAGE_PIXELS
    Image.MAX_IMAGE_PIXELS = None
    try:
        im = Image.open(path)
    finally:
        Image.MAX_IMAGE_PIXELS = limit
    with im:
        yield im


def edges_svg(lines, width: int, height: int, stroke_width: float = 1.0) -> str:
    from nprcli.marks.outline import fmt_num

    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'viewBox="0 0 {width} {height}">',
           f'<g fill="none" stroke="#000000" stroke-width="{fmt_num(stroke_width)}" '
           'stroke-linecap="round" stroke-linejoin="round">']
    for line in lines:
        pts = " ".join(f"{fmt_num(x)},{fmt_num(y)}" for x, y in line)
        closed = len(line) > 3 and abs(line[0][0] - line[-1][0]) < 1e-9 and abs(line[0][1] - line[-1][1]) < 1e-9
        if closed:
            pts = " ".join(f"{fmt_num(x)},{fmt_num(y)}" for x, y in line[:-1])
            out.append(f'<polygon points="{pts}"/>')
        else:
            out.append(f'<polyline points="{pts}"/>')
    out += ["</g>", "</svg>"]
    return "\n".join(out) + "\n"


def edges_json(lines, width: int, height: int, meta: dict) -> str:
    """The drawing JSON layout (``npr render``): strokes of type image-edge, qi 0."""
    import numpy as np

    strokes = []
    for line in lines:
        closed = bool(len(line) > 3 and np.allclose(line[0], line[-1]))
        pts = np.round(np.asarray(line, np.float64), 4)
        pts[pts == 0] = 0.0
        strokes.append({"type": "image-edge", "qi": 0, "closed": closed, "points": pts.tolist()})
    return json.dumps({"width": width, "height": height, "meta": meta, "strokes": strokes},
                      separators=(",", ":")) + "\n"


def edges_png(edge_img, invert: bool) -> bytes:
    import io

    from PIL import Image

    img = 255 - edge_img if invert else edge_img
    buf = io.BytesIO()
    Image.fromarray(img, "L").save(buf, format="PNG")
    return buf.getvalue()


def run_edges(image: str, outputs: list[tuple[str, str]], threshold: float, sigma: float,
              invert: bool = False, min_points: int = 3) -> dict:
    """Detect, trace and write every output, as one set (an output ``-`` is standard output).
    Returns counts."""
    from nprcli import __version__
    from nprcli.lines.image_edges import detect_edges
    from nprcli.output.piped import PipedOutputSet

    arr = load_image(image)
    if arr.ndim < 2 or arr.shape[0] < 2 or arr.shape[1] < 2:
        raise NprError(f"{image}: image too small ({'x'.join(map(str, arr.shape[:2][::-1]))} pixels)")
    edge_img, lines = detect_edges(arr, threshold, sigma, min_points)
    h, w = edge_img.shape
    meta = {"generator": f"npr {__version__}", "image": Path(image).name, "threshold": threshold,
            "sigma": sigma}
    with PipedOutputSet() as out:
        for path, fmt in outputs:
            if fmt == "png":
                data = edges_png(edge_img, invert)
            elif fmt == "svg":
                data = edges_svg(lines, w, h).encode()
            else:
                data = edges_json(lines, w, h, meta).encode()
            out.add(path, data)
        out.commit()
    return {"edge_pixels": int((edge_img > 0).sum()), "polylines": len(lines)}


@click.command("edges", cls=_Command)
@click.argument("image")
@click.option("-o", "--output", "outputs", multiple=True, required=True,
              help="Output file (.png edge image, .svg or .json polylines), or - for standard output (with "
                   "--format); repeat for several.")
@click.option("--format", "fmt", type=click.Choice(FORMATS),
              help="Output format of -o - and of names without a known extension (default: from the extension).")
@click.option("--threshold", type=click.FloatRange(min=0, min_open=True), default=0.1, show_default=True,
              help="Gradient magnitude (intensity step, 0..1) that makes an edge.")
@click.option("--sigma", type=click.FloatRange(min=0), default=1.0, show_default=True,
              help="Gaussian smoothing before the Sobel filter, pixels (0 = none).")
@click.option("--invert", is_flag=True, help="PNG: black edges on white instead of white on black.")
@click.option("--min-points", type=click.IntRange(min=2), default=3, show_default=True,
              help="Drop traced polylines of fewer edge pixels.")
@verbosity_options
def edges(image, outputs, fmt, threshold, sigma, invert, min_points, verbose, quiet):
    """Detect edges in IMAGE (PNG, JPEG, ...): Sobel gradient + threshold, thinned by
    non-maximum suppression and traced into sub-pixel polylines (y down, pixel centres at +0.5)."""
    import time

    level = verbosity(click.get_current_context())
    outs = output_formats(outputs, fmt, FORMATS)
    t0 = time.perf_counter()
    with quiet_warnings(level):
        counts = run_edges(image, outs, threshold, sigma, invert, min_points)
    if level == "verbose":
        wrote = ", ".join("standard output" if p == "-" else p for p, _ in outs)
        click.echo(f"npr: {counts['edge_pixels']} edge pixels, {counts['polylines']} polylines; wrote {wrote} "
                   f"in {time.perf_counter() - t0:.3f} s", err=True)


if __name__ == "__main__":
    edges()
