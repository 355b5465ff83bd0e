"""The process's memory-page policy: transparent huge pages off for the command line.

numpy asks the kernel for huge pages (``madvise(MADV_HUGEPAGE)``) on every array of 4 MB or
more, and Embree on every block of its BVH. On virtual machines such as this project's
Firecracker hosts each huge-page fault costs far more than the 512 small faults it replaces (the
kernel zeroes and compacts 2 MB at once): touching 1 GB of fresh numpy memory took 6.1 s with
huge pages and 0.34 s without; loading a 2.5M-face PLY 4.2 s against 1.6 s; Embree's build of
its BVH 1.2 to 2.1 s against 0.6 s (``make bench``). npr allocates many short-lived arrays of
that size, so the command line turns huge pages off for its process and the workers it
starts (``prctl(PR_SET_THP_DISABLE)`` is inherited across fork and exec, and numpy's own
switch goes through the environment).

``NPR_HUGE_PAGES=1`` keeps the system's behaviour; an explicit ``NUMPY_MADVISE_HUGEPAGE`` is
left as it is. The library (``import nprcli``) does not touch this process-wide setting: a
host program owns it.
"""

from __future__ import annotations

import os
import sys

ENV = "NUMPY_MADVISE_HUGEPAGE"
KEEP_ENV = "NPR_HUGE_PAGES"
PR_SET_THP_DISABLE = 41  # linux/prctl.h
PR_GET_THP_DISABLE = 42


def prefer_small_pages() -> None:
    """Turn transparent huge pages off for this process and its children, unless
    ``NPR_HUGE_PAGES=1``; numpy's advice off unless ``NUMPY_MADVISE_HUGEPAGE`` is set."""
    if os.environ.get(KEEP_ENV, "") not in ("", "0"):
        return
    _disable_thp()
    if ENV in os.environ:
        return
    os.environ[ENV] = "0"   # read by numpy at import, here and in spawned batch and Dask workers
    numpy = sys.modules.get("numpy")
    if numpy is not None:   # imported already: numpy read the variable before we set it
        try:
            from numpy._core import multiarray
        except ImportError:  # numpy < 2
            from numpy.core import multiarray
        setter = getattr(multiarray, "_set_madvise_hugepage", None)
        if setter is not None:
            setter(False)


def _disable_thp() -> bool:
    """prctl(PR_SET_THP_DISABLE, 1) on Linux; False where there is no such call."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_THP_DISABLE, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def thp_disabled() -> bool | None:
    """Whether this process has transparent huge pages off (None off Linux)."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes
    try:
        return ctypes.CDLL(None).prctl(PR_GET_THP_DISABLE, 0, 0, 0, 0) == 1
    except (OSError, AttributeError):
        return None
