"""PLY, STL and GLB/GLTF load through trimesh; scene nodes are flattened with their transforms
and stay separate objects."""

import json

import numpy as np
import pytest
import trimesh

from tests.support import npr


@pytest.mark.parametrize("ext", ["stl", "ply", "glb", "off", "obj"])
def test_single_mesh_formats(tmp_path, ext):
    path = tmp_path / f"s.{ext}"
    trimesh.creation.icosphere(3).export(path)
    info = json.loads(npr("info", path, "--json", check=True).stdout)
    assert info["faces"] == 1280 and info["boundary_edges"] == 0 and info["components"] == 1
    out = tmp_path / "s.json"
    npr("render", path, "-o", out, "--size", "300x300", check=True)
    strokes = json.loads(out.read_text())["strokes"]
    assert [s["type"] for s in strokes if s["qi"] == 0] == ["contour"]


def test_scene_nodes_become_objects_with_transforms(tmp_path):
    scene = trimesh.Scene()
    sphere = trimesh.creation.icosphere(2)
    moved = np.eye(4)
    moved[0, 3] = 3.0
    scene.add_geometry(sphere, node_name="left", transform=np.eye(4))
    scene.add_geometry(sphere, node_name="right", transform=moved)
    path = tmp_path / "two.glb"
    scene.export(path)
    info = json.loads(npr("info", path, "--json", check=True).stdout)
    assert sorted(o["name"] for o in info["objects"]) == ["left", "right"]
    lo, hi = np.array(info["bounding_box"])
    assert hi[0] - lo[0] == pytest.approx(5.0, abs=1e-6)   # the second copy moved by 3


def test_garbage_stl_is_one_line(tmp_path):
    path = tmp_path / "bad.stl"
    path.write_bytes(b"solid x\n facet normal 0 0 nonsense\n")
    r = npr("render", path, "-o", tmp_path / "o.svg")
    assert r.exit_code == 2 and len(r.stderr.strip().splitlines()) == 1 and "bad.stl" in r.stderr
    assert "module" not in r.stderr
