"""Reading GLB files (binary glTF 2.0) of indexed triangle meshes without trimesh.

What is read here: one JSON and one binary chunk, one buffer; a node tree (every node with at
most one parent) whose nodes have a matrix or translation/rotation/scale and at most a mesh of
one indexed TRIANGLES primitive with float32 positions (interleaved or not) and unsigned
indices, and at most a material, of which only the name is kept. Anything else (cameras,
several primitives to a mesh, sparse or compressed data, external buffers, a node with two
parents, names that would need making unique, or a file that is broken) returns None, and
trimesh reads the file as it always has, with its own errors.

What is returned is what trimesh's loader gives for the same file, bit for bit: node names,
each node's world transform (composed and repaired as trimesh's scene graph composes and
repairs them, in the same floating-point operations), float64 vertices and int64 faces.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

GLB_MAGIC, JSON_CHUNK, BIN_CHUNK = 0x46546C67, 0x4E4F534A, 0x004E4942
TRIANGLES = 4
INDEX_TYPES = {5121: "<u1", 5123: "<u2", 5125: "<u4"}
FLOAT = 5126
BASE_FRAME = "world"              # the frame trimesh's scene graph hangs the root nodes from
EPS = np.finfo(float).eps * 4.0   # a quaternion shorter than this is the identity
IDENTITY_TOLERANCE = 1e-8         # trimesh drops path matrices this close to the identity
RIGID_TOLERANCE = 1e-5            # and repairs world transforms this close to a rotation


class Unsupported(Exception):
    """The file is outside what this reader reads (or broken): trimesh reads it."""


@dataclass
class GlbMesh:
    """One node's mesh: vertices (V, 3) float64 in the mesh's frame, faces (F, 3) int64,
    the node's world transform (4, 4), and its material's name (or None)."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    transform: np.ndarray
    material: str | None


def read_glb(path: Path) -> list[GlbMesh] | None:
    """The meshes of a GLB file in node-name order, or None when trimesh has to read it."""
    data = path.read_bytes()
    try:
        header, binary = _chunks(data)
        return _Scene(header, binary).meshes()
    except (Unsupported, KeyError, IndexError, TypeError, ValueError, AttributeError, OverflowError,
            RecursionError, UnicodeDecodeError):
        return None


def _chunks(data: bytes) -> tuple[dict, memoryview]:
    if len(data) < 28:
        raise Unsupported("short")
    magic, version, length, json_length, json_type = struct.unpack_from("<5I", data, 0)
    if magic != GLB_MAGIC or version != 2 or length != len(data) or json_type != JSON_CHUNK:
        raise Unsupported("not a GLB 2 file")
    at = 20 + json_length
    if at + 8 > len(data):
        raise Unsupported("no binary chunk")
    header = json.loads(data[20:at].decode("utf-8"))
    bin_length, bin_type = struct.unpack_from("<2I", data, at)
    if bin_type != BIN_CHUNK or at + 8 + bin_length != len(data) or not isinstance(header, dict):
        raise Unsupported("not one binary chunk")
    buffers = header.get("buffers")
    if not (isinstance(buffers, list) and len(buffers) == 1 and isinstance(buffers[0], dict)
            and "uri" not in buffers[0]):
        raise Unsupported("not one embedded buffer")
    if header.get("extensionsRequired"):
        raise Unsupported("extensions required")
    return header, memoryview(data)[at + 8:]


class _Scene:
    def __init__(self, header: dict, binary: memoryview):
        self.h, self.bin = header, binary
        self.nodes = header.get("nodes", [])

    def meshes(self) -> list[GlbMesh]:
        names = self._names()
        parents = self._tree()
        out = []
        for i in sorted(parents, key=lambda i: names[i]):
            node = self.nodes[i]
            if "camera" in node:
                raise Unsupported("camera")
            if "mesh" not in node:
                continue
            vertices, faces, material = self._mesh(node["mesh"])
            out.append(GlbMesh(names[i], vertices, faces, self._world(i, parents), material))
        return out

    def _names(self) -> list[str]:
        """Node names as trimesh gives them, where it would not have to make them unique."""
        names = [n.get("name", str(i)) for i, n in enumerate(self.nodes)]
        if not all(isinstance(n, str) and n for n in names) or len(set(names)) < len(names) \
                or BASE_FRAME in names:
            raise Unsupported("node names")
        return names

    def _tree(self) -> dict[int, int | None]:
        """{node: parent node, None for a root} of the nodes the scene reaches."""
        scene = self.h["scenes"][self.h.get("scene", 0)]
        parents: dict[int, int | None] = {}
        todo = [(None, r) for r in scene.get("nodes", [])]
        while todo:
            parent, i = todo.pop()
            if not isinstance(i, int) or not 0 <= i < len(self.nodes) or i in parents:
                raise Unsupported("not a tree")
            parents[i] = parent
            todo += [(i, c) for c in self.nodes[i].get("children", [])]
        return parents

    def _local(self, node: dict) -> np.ndarray:
        """The node's matrix as trimesh's glTF loader makes it: matrix @ T @ R @ S."""
        m = np.array(node["matrix"], dtype=np.float64).reshape((4, 4)).T if "matrix" in node else np.eye(4)
        if "translation" in node:
            t = np.eye(4)
            t[:3, 3] = _vector(node["translation"], 3)
            m = np.dot(m, t)
        if "rotation" in node:
            m = np.dot(m, _quaternion_matrix(np.reshape(_vector(node["rotation"], 4), 4)[[3, 0, 1, 2]]))
        if "scale" in node:
            m = np.dot(m, np.diag(np.concatenate((_vector(node["scale"], 3), [1.0]))))
        return np.array(m, dtype=np.float64)

    def _world(self, i: int, parents: dict) -> np.ndarray:
        """The world transform of node ``i`` as trimesh's scene graph gives it: a root's own
        matrix, else the product of the path's matrices that are not nearly the identity."""
        path = [i]
        while parents[path[-1]] is not None:
            path.append(parents[path[-1]])
        if len(path) == 1:
            matrix = self._local(self.nodes[i])
        else:
            mats = [self._local(self.nodes[k]) for k in reversed(path)]
            mats = [m for m in mats if np.abs(m - np.eye(4)).max() > IDENTITY_TOLERANCE]
            matrix = np.eye(4) if not mats else mats[0] if len(mats) == 1 else np.linalg.multi_dot(mats)
        return _fix_rigid(matrix)

    def _mesh(self, index: int) -> tuple[np.ndarray, np.ndarray, str | None]:
        if not isinstance(index, int) or index < 0:
            raise Unsupported("mesh index")
        prims = self.h["meshes"][index]["primitives"]
        if len(prims) != 1:
            raise Unsupported("not one primitive")
        p = prims[0]
        if p.get("mode", TRIANGLES) != TRIANGLES or "indices" not in p or "extensions" in p:
            raise Unsupported("not indexed triangles")
        vertices = self._accessor(p["attributes"]["POSITION"], {FLOAT: "<f4"}, "VEC3").astype(np.float64)
        faces = self._accessor(p["indices"], INDEX_TYPES, "SCALAR").reshape((-1, 3)).astype(np.int64)
        material = None
        if "material" in p:
            k = p["material"]
            mats = self.h["materials"]
            if not isinstance(k, int) or not 0 <= k < len(mats) or not isinstance(mats[k], dict):
                raise Unsupported("material")
            name = mats[k].get("name")
            material = str(name) if name else None
        return vertices, faces, material

    def _accessor(self, index: int, types: dict, kind: str) -> np.ndarray:
        """The accessor's values, (count, 3) for VEC3 and (count,) for SCALAR."""
        if not isinstance(index, int) or index < 0:
            raise Unsupported("accessor index")
        a = self.h["accessors"][index]
        if a.get("type") != kind or a.get("componentType") not in types or "sparse" in a \
                or "bufferView" not in a or a.get("normalized"):
            raise Unsupported("accessor")
        dtype = np.dtype(types[a["componentType"]])
        width = 3 if kind == "VEC3" else 1
        count, start = a["count"], a.get("byteOffset", 0)
        v = self.h["bufferViews"][a["bufferView"]]
        v_start, v_length = v.get("byteOffset", 0), v["byteLength"]
        sizes = (count, start, v_start, v_length)
        if v.get("buffer", 0) != 0 or not all(isinstance(x, int) and x >= 0 for x in sizes) \
                or v_start + v_length > len(self.bin) or count == 0:
            raise Unsupported("buffer view")
        view = self.bin[v_start:v_start + v_length]
        row = width * dtype.itemsize
        stride = v.get("byteStride") or row
        if not isinstance(stride, int) or stride < row or start + (count - 1) * stride + row > v_length:
            raise Unsupported("accessor range")
        values = np.ndarray((count, width), dtype, buffer=view, offset=start, strides=(stride, dtype.itemsize))
        return values.reshape(-1) if width == 1 else values


def _vector(value, n: int) -> list:
    if not isinstance(value, list) or len(value) != n or not all(isinstance(x, (int, float)) for x in value):
        raise Unsupported("vector")
    return value


def _quaternion_matrix(quaternion: np.ndarray) -> np.ndarray:
    """trimesh.transformations.quaternion_matrix (w, x, y, z), operation for operation."""
    q = np.array(quaternion, dtype=np.float64).reshape((-1, 4))
    n = np.dot(q * q, [1.0] * q.shape[1])
    identities = n < EPS
    q[~identities, :] *= np.sqrt(2.0 / n[~identities, None])
    q = q[:, None, :] * q[:, :, None]
    ret = np.zeros((len(n), 4, 4))
    ret[:, 0, 0] = 1.0 - q[:, 2, 2] - q[:, 3, 3]
    ret[:, 0, 1] = q[:, 1, 2] - q[:, 3, 0]
    ret[:, 0, 2] = q[:, 1, 3] + q[:, 2, 0]
    ret[:, 1, 0] = q[:, 1, 2] + q[:, 3, 0]
    ret[:, 1, 1] = 1.0 - q[:, 1, 1] - q[:, 3, 3]
    ret[:, 1, 2] = q[:, 2, 3] - q[:, 1, 0]
    ret[:, 2, 0] = q[:, 1, 3] - q[:, 2, 0]
    ret[:, 2, 1] = q[:, 2, 3] + q[:, 1, 0]
    ret[:, 2, 2] = 1.0 - q[:, 1, 1] - q[:, 2, 2]
    ret[:, 3, 3] = 1.0
    ret[identities] = np.eye(4)[None, ...]
    return ret.squeeze()


def _fix_rigid(matrix: np.ndarray) -> np.ndarray:
    """trimesh.transformations.fix_rigid: a matrix within RIGID_TOLERANCE of a rotation (but
    not within float noise of one) has its rotation restored through the SVD."""
    check = np.abs(np.dot(matrix[:3, :3], matrix[:3, :3].T) - np.eye(4)[:3, :3]).max()
    if 1e-13 < check < RIGID_TOLERANCE:
        u, _, v = np.linalg.svd(matrix[:3, :3])
        repaired = np.eye(4)
        repaired[:3, :3] = np.dot(u, v)
        repaired[:3, 3] = matrix[:3, 3]
        if not np.allclose(repaired, matrix, atol=RIGID_TOLERANCE):
            raise Unsupported("a transform trimesh rejects")
        return repaired
    return matrix
