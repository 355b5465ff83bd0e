"""Our GLB reader (nprcli/mesh/glb_reader) gives bit for bit the objects trimesh gives for the
same file (names, transformed vertices, faces, material names), for files trimesh writes and for
node trees written here with matrices, translation/rotation/scale, nearly rigid and nearly
identity transforms, interleaved positions and every index type; files it does not read are
left to trimesh and come out as before; rendering such a GLB does not import trimesh."""

from __future__ import annotations

import json
import struct
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from nprcli.mesh.glb_reader import read_glb
from nprcli.mesh.load import _read_trimesh, load_objects
from tests.support import REPO, assert_one_line_error, npr


def assert_same_as_trimesh(path, ours_read_it=True):
    assert (read_glb(path) is not None) == ours_read_it
    ours, theirs = load_objects(path), [o for o in _read_trimesh(path) if len(o.faces)]
    assert [o.name for o in ours] == [o.name for o in theirs]
    for a, b in zip(ours, theirs):
        assert a.vertices.dtype == b.vertices.dtype == np.float64 and a.faces.dtype == b.faces.dtype == np.int64
        assert a.vertices.shape == b.vertices.shape and a.vertices.tobytes() == b.vertices.tobytes(), a.name
        assert np.array_equal(a.faces, b.faces)
        assert (a.labels is None) == (b.labels is None)
        if a.labels:
            assert a.labels["material"][1] == b.labels["material"][1]
            assert np.array_equal(a.labels["material"][0], b.labels["material"][0])
    return ours


def write_glb(path, nodes, meshes, scene_nodes, materials=None, extra=None):
    """A GLB of ``meshes`` [(vertices (V, 3), faces (F, 3), options)], options: "index" (a numpy
    type), "stride" (bytes per vertex, positions interleaved with padding), "material" (index),
    "primitives" (a second copy of the primitive), "mode", "no_indices"."""
    blob, views, accessors, gl_meshes = bytearray(), [], [], []

    def add(data: bytes, **view):
        while len(blob) % 4:
            blob.append(0)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data), **view})
        blob.extend(data)
        return len(views) - 1

    for v, f, opt in meshes:
        v32 = np.asarray(v, "<f4")
        stride = opt.get("stride")
        if stride:
            rows = np.zeros((len(v32), stride), np.uint8)
            rows[:, :12] = v32.view(np.uint8).reshape(-1, 12)
            pos_view = add(rows.tobytes(), byteStride=stride)
        else:
            pos_view = add(v32.tobytes())
        accessors.append({"bufferView": pos_view, "componentType": 5126, "type": "VEC3", "count": len(v32),
                          "min": v32.min(axis=0).tolist(), "max": v32.max(axis=0).tolist()})
        prim = {"attributes": {"POSITION": len(accessors) - 1}, "mode": opt.get("mode", 4)}
        if not opt.get("no_indices"):
            index = np.dtype(opt.get("index", "<u4"))
            accessors.append({"bufferView": add(np.asarray(f, index).tobytes()),
                              "componentType": {1: 5121, 2: 5123, 4: 5125}[index.itemsize],
                              "type": "SCALAR", "count": int(np.size(f))})
            prim["indices"] = len(accessors) - 1
        if "material" in opt:
            prim["material"] = opt["material"]
        gl_meshes.append({"name": opt.get("name", "m"), "primitives": [prim] * opt.get("primitives", 1)})
    header = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": scene_nodes}], "nodes": nodes,
              "meshes": gl_meshes, "accessors": accessors, "bufferViews": views,
              "buffers": [{"byteLength": len(blob)}], **(extra or {})}
    if materials is not None:
        header["materials"] = materials
    text = json.dumps(header).encode()
    text += b" " * (-len(text) % 4)
    while len(blob) % 4:
        blob.append(0)
    body = struct.pack("<2I", len(text), 0x4E4F534A) + text + struct.pack("<2I", len(blob), 0x004E4942) + bytes(blob)
    path.write_bytes(struct.pack("<3I", 0x46546C67, 2, 12 + len(body)) + body)
    return path


def _rotation(axis, angle):
    return trimesh.transformations.rotation_matrix(angle, axis)


# -------------------------------------------------------------------------------- the same

def test_scene_trimesh_writes(tmp_path):
    scene = trimesh.Scene()
    rng = np.random.default_rng(3)
    for k, mesh in enumerate([trimesh.creation.icosphere(2), trimesh.creation.box(), trimesh.creation.torus(1, 0.3)]):
        for copy in range(2):
            t = _rotation(rng.normal(size=3), rng.uniform(0, 6)) @ np.diag([0.3 + k, 1.0, 0.7, 1.0])
            t[:3, 3] = rng.normal(size=3)
            scene.add_geometry(mesh, node_name=f"part{k}-{copy}", geom_name=f"g{k}", transform=t)
    path = tmp_path / "parts.glb"
    path.write_bytes(scene.export(file_type="glb"))
    assert len(assert_same_as_trimesh(path)) == 6


def test_materials_trimesh_writes(tmp_path):
    from trimesh.visual.material import PBRMaterial
    scene = trimesh.Scene()
    for name, mat, x in (("base", "steel", -1.5), ("knob", "rubber", 1.5), ("plain", None, 4.0)):
        m = trimesh.creation.icosphere(subdivisions=1)
        m.apply_translation((x, 0, 0))
        if mat:
            m.visual = trimesh.visual.TextureVisuals(material=PBRMaterial(name=mat, baseColorFactor=[200, 10, 10, 255]))
        scene.add_geometry(m, node_name=name, geom_name=f"g_{name}")
    path = tmp_path / "parts.glb"
    path.write_bytes(scene.export(file_type="glb"))
    ours = assert_same_as_trimesh(path)
    assert [o.labels["material"][1] if o.labels else None for o in ours] == [["steel"], ["rubber"], None]


def _tree_file(tmp_path, name="tree.glb", **changes):
    """Nested nodes with every kind of transform over meshes with every index layout."""
    ball = trimesh.creation.icosphere(2)
    box = trimesh.creation.box()
    meshes = [(ball.vertices, ball.faces, {"index": "<u2", "material": 0}),
              (box.vertices, box.faces, {"index": "<u1", "stride": 24}),
              (box.vertices * 2, box.faces, {"material": 1})]
    noisy = _rotation([1, 2, 3], 0.7)
    noisy[:3, :3] += 1e-7 * np.arange(9).reshape(3, 3)          # nearly rigid: trimesh repairs it
    near_eye = np.eye(4)
    near_eye[0, 3] = 1e-9                                       # dropped from a path as the identity
    nodes = [
        {"name": "root", "children": [1, 4, 6], "translation": [1, 2, 3], "rotation": [0.1, 0.2, 0.3, 0.9],
         "scale": [2, 1, 0.5]},
        {"name": "arm", "children": [2, 3], "matrix": noisy.T.ravel().tolist()},
        {"name": "hand", "mesh": 0, "rotation": [0, 0, 0, 1]},
        {"mesh": 1, "translation": [0.5, 0, 0]},                 # unnamed: trimesh calls it "3"
        {"name": "eye", "children": [5], "matrix": near_eye.T.ravel().tolist()},
        {"name": "behind eye", "mesh": 2, "scale": [1, 1, -1]},
        {"name": "leaf", "mesh": 1},
        {"name": "alone", "mesh": 0, "matrix": noisy.T.ravel().tolist()},
        {"name": "unreached", "mesh": 2},
    ]
    materials = [{"name": "glass", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.5]}}, {"doubleSided": True}]
    scene_nodes = [0, 7]
    nodes = changes.get("nodes", nodes)
    meshes = changes.get("meshes", meshes)
    return write_glb(tmp_path / name, nodes, meshes, changes.get("scene_nodes", scene_nodes),
                     changes.get("materials", materials), changes.get("extra"))


def test_node_tree_with_every_transform(tmp_path):
    ours = assert_same_as_trimesh(_tree_file(tmp_path))
    assert sorted(o.name for o in ours) == ["3", "alone", "behind eye", "hand", "leaf"]
    assert {o.name: o.labels["material"][1] if o.labels else None for o in ours}["hand"] == ["glass"]


# ----------------------------------------------------------------------- left to trimesh

def test_what_we_do_not_read_is_read_as_before(tmp_path):
    ball = trimesh.creation.icosphere(1)
    two = [(ball.vertices, ball.faces, {"primitives": 2})]
    cases = {
        "two_primitives.glb": {"meshes": two, "nodes": [{"name": "a", "mesh": 0}], "scene_nodes": [0]},
        "same_names.glb": {"nodes": [{"name": "a", "mesh": 0}, {"name": "a", "mesh": 1}], "scene_nodes": [0, 1]},
        "camera.glb": {"nodes": [{"name": "a", "mesh": 0}, {"name": "c", "camera": 0}], "scene_nodes": [0, 1],
                       "extra": {"cameras": [{"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.1}}]}},
        "two_parents.glb": {"nodes": [{"name": "a", "children": [2]}, {"name": "b", "children": [2]},
                                      {"name": "c", "mesh": 0}], "scene_nodes": [0, 1]},
        "no_indices.glb": {"meshes": [(ball.vertices[ball.faces.ravel()], None, {"no_indices": True})],
                           "nodes": [{"name": "a", "mesh": 0}], "scene_nodes": [0]},
    }
    for name, change in cases.items():
        assert_same_as_trimesh(_tree_file(tmp_path, name, **change), ours_read_it=False)


def test_broken_glb_is_the_error_it_was(tmp_path):
    whole = _tree_file(tmp_path).read_bytes()
    for name, data in {"cut.glb": whole[:-100], "cut_json.glb": whole[:60], "long.glb": whole + b"\0" * 8}.items():
        path = tmp_path / name
        path.write_bytes(data)
        assert read_glb(path) is None
        res = npr("info", path)
        try:
            _read_trimesh(path)
        except Exception:
            assert_one_line_error(res, name)
        else:
            assert res.exit_code == 0


@pytest.mark.parametrize("index", ["<u1", "<u2", "<u4"])
def test_indices_of_every_type(tmp_path, index):
    box = trimesh.creation.box()
    meshes = [(box.vertices, box.faces, {"index": index})]
    path = write_glb(tmp_path / "box.glb", [{"name": "b", "mesh": 0}], meshes, [0])
    assert_same_as_trimesh(path)


def test_rendering_our_glb_does_not_import_trimesh(tmp_path):
    path = _tree_file(tmp_path)
    code = ("import sys, json\nfrom nprcli.cli import main\n"
            "try:\n    main(sys.argv[1:], standalone_mode=False)\nfinally:\n"
            "    print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in ('trimesh', 'scipy'))))\n")
    out = tmp_path / "o.svg"
    proc = subprocess.run([sys.executable, "-c", code, "render", str(path), "-o", str(out), "--size", "120x120"],
                          capture_output=True, text=True, cwd=REPO, timeout=300, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []
    assert out.stat().st_size > 0
