"""Memory for per-pixel work, estimated from the image size and checked before allocating.

A render's memory grows with the image only where it works per pixel: the G-buffer (fills,
image-space edges, z-buffer visibility) and the PNG rasterizer. Their needs are estimated here
and compared with what the process may still use: the address-space limit (``ulimit -v``),
the cgroup's memory limit or physical memory, less what is in use, and no more than
``NPR_MEMORY_LIMIT`` (bytes, or with a K/M/G suffix) when that is set. A refused size is an
:class:`NprError` naming both numbers, raised before anything large is allocated.
"""

from __future__ import annotations

import os

from nprcli.errors import NprError

# Bytes per pixel (or per G-buffer sub-sample), measured peaks rounded up:
GBUFFER_PEAK = 400    # while the G-buffer renders: rays, Embree's hits, corner normals gathered
GBUFFER_KEPT = 100    # the resolved buffers that stay for fills and edges
STIPPLE_DOTS = 140    # stipple's dots at a 4 px spacing, on a fully covered image
HATCH_PARTICLES = 60  # hatch's particles at a 4 px spacing, and its polylines' points:
HATCH_POINTS = 0.52   # x the image's longer side, at length 0.04 and max_piece 4 px
FILL_RASTER = 32      # the fills' (H, W, 4) float RGBA
HEADROOM = 0.85       # of what is left: allocator slack, thread stacks, the estimates' error
PNG_FRAME = 8         # the whole image: its RGBA bytes and the PIL image holding them
PNG_WORK = 220        # each row being rasterized: the 4x4 supersampled canvas (RGB + coverage)
#                       and the float compositing buffers (every row at once: see png_band_rows)
EDGE_DETECT = 240     # npr edges on an image: the decoded pixels, float channels, smoothing,
#                       Sobel gradients, the structure tensor and the thinned edges


def png_band_rows() -> int | None:
    """Rows the PNG rasterizer works on at a time: every row (None) for the whole-image 4x
    supersampled canvas (``png.SUPERSAMPLE``), else its band (``BAND_ROWS``, or ``BASE_ROWS``
    where it composites the fills in bands), whose other work follows the ink."""
    from nprcli.output import png
    if hasattr(png, "SUPERSAMPLE"):
        return None
    return int(getattr(png, "BAND_ROWS", getattr(png, "BASE_ROWS", 256)))


def view_bytes(width: int, height: int, png: bool, gbuffer: bool, fills: tuple = (),
               supersample: int = 1, band_rows: int | None = None) -> int:
    """Peak bytes of one view's per-pixel work: the G-buffer's render, the fills, or what the
    G-buffer keeps plus the fills' raster while the PNG is rasterized (``band_rows`` rows at a
    time). ``fills``: the style's fills (``style.Fill``)."""
    pixels = int(width) * int(height)
    rows = min(int(band_rows), int(height)) if band_rows else int(height)
    png_bytes = pixels * PNG_FRAME + int(width) * rows * PNG_WORK if png else 0
    if not gbuffer and not fills:
        return png_bytes
    render = pixels * supersample * supersample * GBUFFER_PEAK
    fill = max((fill_bytes(f, width, height) for f in fills), default=0)
    return max(render, fill, pixels * (GBUFFER_KEPT + FILL_RASTER) + png_bytes)


def fill_bytes(fill, width: int, height: int) -> int:
    """Peak bytes of a fill whose marks grow with the covered pixels (stipple, hatch: one mark
    per spacing² px, a hatch's points with its length on screen over max_piece); 0 for the
    others, which stay under the G-buffer's peak."""
    density = (4.0 / fill.spacing) ** 2
    if fill.type == "stipple":
        per_pixel = STIPPLE_DOTS * density
    elif fill.type == "hatch":
        points = HATCH_POINTS * max(width, height) * (fill.length / 0.04) * (4.0 / fill.max_piece)
        per_pixel = (HATCH_PARTICLES + points) * density
    else:
        return 0
    return int((GBUFFER_KEPT + per_pixel) * int(width) * int(height))


def edge_bytes(width: int, height: int) -> int:
    """Peak bytes of ``npr edges`` on a width x height image."""
    return int(width) * int(height) * EDGE_DETECT


def _parse_bytes(text: str) -> int | None:
    text = text.strip().upper().rstrip("B")
    scale = {"K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}.get(text[-1:], 1)
    try:
        value = float(text[:-1] if scale > 1 else text) * scale
    except ValueError:
        return None
    return int(value) if value > 0 and value < float("inf") else None


def _proc_status(field: str) -> int:
    """A ``/proc/self/status`` field in bytes (VmSize, VmRSS); 0 where there is none."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def _cgroup_limit() -> int | None:
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path) as fh:
                text = fh.read().strip()
        except OSError:
            continue
        if text.isdigit() and int(text) < 2**60:
            return int(text)
    return None


def memory_limit() -> tuple[int, str]:
    """(bytes this process may still use for per-pixel work, what sets that): the tightest of
    the limits, less what is in use, with HEADROOM; NPR_MEMORY_LIMIT as given."""
    limits = []
    try:
        ram = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        ram = None
    cgroup = _cgroup_limit()
    if cgroup is not None and (ram is None or cgroup < ram):
        limits.append((cgroup - _proc_status("VmRSS"), f"the {_gb(cgroup)} cgroup memory limit"))
    elif ram:
        limits.append((ram - _proc_status("VmRSS"), f"{_gb(ram)} of physical memory"))
    try:
        import resource
        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            limits.append((soft - _proc_status("VmSize"), f"the {_gb(soft)} address-space limit"))
    except (ImportError, ValueError, OSError):
        pass
    limits = [(max(int(left * HEADROOM), 0), f"{HEADROOM:.0%} of what {what} leaves") for left, what in limits]
    forced = _parse_bytes(os.environ.get("NPR_MEMORY_LIMIT", "") or "x")
    if forced is not None:
        limits.append((forced, "NPR_MEMORY_LIMIT"))
    return min(limits) if limits else (2**62, "no limit known")


def _gb(n: float) -> str:
    return f"{n / 2**30:.3g} GiB" if n >= 2**27 else f"{n / 2**20:.3g} MiB"


def check_memory(what: str, description: str, need: int) -> None:
    """Raise ``NprError("WHAT: DESCRIPTION needs ~N GB of memory; the limit is ...")`` when
    ``need`` bytes exceed :func:`memory_limit`."""
    limit, why = memory_limit()
    if need > limit:
        raise NprError(f"{what}: {description} needs ~{_gb(need)} of memory; the limit is "
                       f"{_gb(limit)} ({why})")
