"""Compiled kernels for big meshes, loaded only when a mesh is big enough to repay them.

Some loops over a mesh (walking the corners around each vertex, bucketing half-edges by
vertex, parsing an OBJ's numbers) have no numpy expression that is not many full-array passes.
For those, ``nprcli/kernels`` holds numba versions that give exactly the same arrays as the
numpy code. numba costs about 0.25 s to import and 5 ms to load each kernel's cached machine
code, so it is imported only for meshes (or scenes, see ``scene``) of at least ``MIN_FACES``
faces, the first time such a mesh comes; the bunny never pays for it. The machine code is
cached on disk (numba's ``cache=True``: beside the package, else in the user's cache
directory), so only the first big mesh on a machine compiles (about 12 s).

``NPR_JIT=0`` never uses the kernels, ``NPR_JIT=1`` always does (the tests compare both
paths on small meshes); unset: by size. Without a working numba the numpy code runs.
"""

from __future__ import annotations

import importlib
import os
import sys
import threading
from contextlib import contextmanager
from types import ModuleType

MIN_FACES = 200_000
ENV = "NPR_JIT"
_lock = threading.Lock()
_loaded: dict[str, ModuleType | None] = {}
_scene_faces = 0   # see scene()
SKIP_BLAS_CHECK = False  # set by the command line (see _prepare_numba)
calls: dict[str, int] = {}   # kernel module -> times handed out in this process (--stats: compiled_<name>)


def mode() -> str:
    """'off', 'on' or 'auto' from ``NPR_JIT``."""
    value = os.environ.get(ENV, "").strip().lower()
    if value in ("0", "off", "no", "false"):
        return "off"
    if value in ("1", "on", "yes", "true"):
        return "on"
    return "auto"


def kernels(name: str, size: int, minimum: int = MIN_FACES) -> ModuleType | None:
    """The kernel module ``nprcli.kernels.<name>`` for work on ``size`` faces (or other items,
    with their own ``minimum``), or None when the numpy code should run: too small,
    ``NPR_JIT=0``, or no numba."""
    m = mode()
    if m == "off" or (m == "auto" and max(size, _scene_faces) < minimum):
        return None
    module = _module(name)
    if module is not None:
        calls[name] = calls.get(name, 0) + 1
    return module


@contextmanager
def scene(faces: int):
    """Within: every kernel is taken as for a mesh of at least ``faces`` faces. The objects of
    a big scene are cleaned by the kernels however small each is: the import is paid for the
    whole mesh anyway, and a kernel has no per-call overhead to repay."""
    global _scene_faces
    before, _scene_faces = _scene_faces, max(_scene_faces, int(faces))
    try:
        yield
    finally:
        _scene_faces = before


def _module(name: str) -> ModuleType | None:
    with _lock:
        if name not in _loaded:
            try:
                if not _loaded:
                    _prepare_numba()
                _loaded[name] = importlib.import_module(f"nprcli.kernels.{name}")
            except Exception:  # noqa: BLE001  numba missing or not working with this numpy: numpy runs
                _loaded[name] = None
        return _loaded[name]


def _prepare_numba() -> None:
    """Import numba and load the registries every kernel call needs. In the command line
    (``SKIP_BLAS_CHECK``) numba's check for a BLAS, which imports scipy.linalg (0.17 s) for
    np.dot and friends, is answered "none": no kernel here uses them, and the command line
    runs no one else's numba code."""
    import numba.np.linalg as linalg
    from numba.core.registry import cpu_target

    original = linalg.ensure_blas
    if SKIP_BLAS_CHECK and "numba.np.arraymath" not in sys.modules:
        linalg.ensure_blas = _no_blas
    try:
        cpu_target.target_context.refresh()
        cpu_target.typing_context.refresh()
    finally:
        linalg.ensure_blas = original


def _no_blas() -> None:
    raise ImportError("npr's kernels use no BLAS")



def on_threads(args: list, fn) -> list:
    """[fn(*a) for a in args] (one or two), the second on a thread of its own: for kernels,
    which let go of the GIL, on halves of their work. Results in order."""
    if len(args) == 1:
        return [fn(*args[0])]
    out = [None, None]

    def second():
        out[1] = fn(*args[1])
    t = threading.Thread(target=second)
    t.start()
    out[0] = fn(*args[0])
    t.join()
    return out


def halves(n: int, minimum: int) -> list[tuple[int, int]]:
    """[(0, n)], or the two halves of range(n) from ``minimum`` items on."""
    return [(0, n // 2), (n // 2, n)] if n >= minimum else [(0, n)]
