"""Upload a triangle mesh into an embreex scene at memcpy speed.

embreex's ``TriangleMesh`` copies the arrays element by element through Python indexing:
1.3 s for 2.5M triangles, more than Embree takes to build the BVH. Here the same geometry is
made through Embree's C API (the library embreex ships), with numpy filling the buffers.

That needs the scene's ``RTCScene`` handle, which embreex keeps in a C field of its
``EmbreeScene``. The field's offset is confirmed through the neighbouring public field
``is_committed`` before it is read, and the upload is checked after it; when either check
fails (another embreex layout) the caller falls back to ``TriangleMesh``.
"""

from __future__ import annotations

import ctypes
import glob
import os
from functools import lru_cache

import numpy as np

RTC_GEOMETRY_TYPE_TRIANGLE = 0
RTC_BUFFER_TYPE_INDEX = 0
RTC_BUFFER_TYPE_VERTEX = 1
RTC_FORMAT_UINT3 = 0x5003
RTC_FORMAT_FLOAT3 = 0x9003
RTC_BUILD_QUALITY_LOW, RTC_BUILD_QUALITY_MEDIUM = 0, 1

_PTR = ctypes.sizeof(ctypes.c_void_p)
_SCENE_OFFSET = 2 * _PTR          # after PyObject_HEAD: RTCScene scene_i, then int is_committed
_COMMITTED_OFFSET = 3 * _PTR
_PROBE = 0x5A5A1234


@lru_cache(maxsize=1)
def _library():
    """The Embree library loaded by embreex, with the few signatures used here; None if absent."""
    import embreex

    root = os.path.dirname(embreex.__file__)
    found = sorted(glob.glob(os.path.join(root, "..", "embreex.libs", "libembree4*"))   # Linux wheels
                   + glob.glob(os.path.join(root, ".dylibs", "libembree4*"))             # macOS wheels
                   + glob.glob(os.path.join(root, "..", "embreex.libs", "embree4*.dll"))  # Windows wheels
                   + glob.glob(os.path.join(root, "*embree4*")))
    if not found:
        return None
    lib = ctypes.CDLL(found[0])
    vp = ctypes.c_void_p
    lib.rtcGetSceneDevice.restype, lib.rtcGetSceneDevice.argtypes = vp, [vp]
    lib.rtcNewGeometry.restype, lib.rtcNewGeometry.argtypes = vp, [vp, ctypes.c_int]
    lib.rtcSetNewGeometryBuffer.restype = vp
    lib.rtcSetNewGeometryBuffer.argtypes = [vp, ctypes.c_int, ctypes.c_uint, ctypes.c_int, ctypes.c_size_t,
                                            ctypes.c_size_t]
    lib.rtcCommitGeometry.argtypes = [vp]
    lib.rtcAttachGeometry.restype, lib.rtcAttachGeometry.argtypes = ctypes.c_uint, [vp, vp]
    lib.rtcReleaseGeometry.argtypes = [vp]
    lib.rtcReleaseDevice.argtypes = [vp]
    lib.rtcCommitScene.argtypes = [vp]
    lib.rtcSetSceneBuildQuality.argtypes = [vp, ctypes.c_int]
    return lib


def _scene_handle(scene) -> int | None:
    """The RTCScene pointer inside an embreex EmbreeScene, or None if the layout is not the
    expected one (checked by writing the public ``is_committed`` and reading it back)."""
    if getattr(scene, "is_committed", None) != 0:
        return None
    scene.is_committed = _PROBE
    try:
        seen = ctypes.c_int.from_address(id(scene) + _COMMITTED_OFFSET).value
    finally:
        scene.is_committed = 0
    if seen != _PROBE:
        return None
    return ctypes.c_void_p.from_address(id(scene) + _SCENE_OFFSET).value or None


def _buffer(pointer: int, ctype, shape: tuple[int, int]) -> np.ndarray:
    """A numpy view of an Embree-owned buffer."""
    return np.ctypeslib.as_array((ctype * (shape[0] * shape[1])).from_address(pointer)).reshape(shape)


def upload_triangles(scene, vertices: np.ndarray, faces: np.ndarray, centre: np.ndarray, scale: float,
                     quality: int = RTC_BUILD_QUALITY_MEDIUM) -> bool:
    """Attach (vertices (V, 3) - centre) * scale as float32 and faces (F, 3) to ``scene`` as one
    triangle geometry (geomID 0) and build the BVH at the given build quality. The arrays are
    converted straight into Embree's buffers, a column at a time. Returns False, having changed
    nothing, when the fast path is not available."""
    try:
        lib = _library()
    except OSError:
        return False
    handle = _scene_handle(scene) if lib is not None else None
    if handle is None:
        return False
    device = lib.rtcGetSceneDevice(handle)
    if not device:
        return False
    geometry = lib.rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE)
    lib.rtcReleaseDevice(device)
    if not geometry:
        return False
    vb = lib.rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 12, len(vertices))
    ib = lib.rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, len(faces))
    if not vb or not ib:
        lib.rtcReleaseGeometry(geometry)
        return False
    v = _buffer(vb, ctypes.c_float, (len(vertices), 3))
    for k in range(3):
        v[:, k] = (vertices[:, k] - centre[k]) * scale
    _buffer(ib, ctypes.c_uint32, (len(faces), 3))[:] = faces
    lib.rtcCommitGeometry(geometry)
    lib.rtcAttachGeometry(handle, geometry)
    lib.rtcReleaseGeometry(geometry)
    lib.rtcSetSceneBuildQuality(handle, quality)
    lib.rtcCommitScene(handle)  # the BVH build; ctypes lets go of the GIL meanwhile
    scene.is_committed = 1
    return True
