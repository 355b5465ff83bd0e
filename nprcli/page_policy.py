"""The process's memory-page policy: numpy's transparent huge pages off unless the user chose.

numpy asks the kernel for huge pages (``madvise(MADV_HUGEPAGE)``) on every array of 4 MB or more.
On virtual machines such as this project's Firecracker hosts, each huge-page fault costs far more
than the 512 small faults it replaces (the kernel zeroes and often compacts 2 MB at once): loading
a 2.5M-face PLY took 4.2 s with huge pages and 1.6 s without, and the whole render 9.8 s against
6.5 s (``make bench``). npr allocates many short-lived arrays of that size, so the command line
turns them off. An explicit ``NUMPY_MADVISE_HUGEPAGE`` in the environment is left as it is.

The library (``import nprcli``) does not touch this process-wide setting: a host program owns it.
"""

from __future__ import annotations

import os
import sys

ENV = "NUMPY_MADVISE_HUGEPAGE"


def prefer_small_pages() -> None:
    """Turn numpy's huge-page advice off for this process and the workers it spawns, unless
    ``NUMPY_MADVISE_HUGEPAGE`` was set by the user."""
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
