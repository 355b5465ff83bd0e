"""Line sets and fills selecting by object and material (mesh/labels): names read from OBJ
``o``/``g``/``usemtl`` and glTF nodes and materials, kept through cleaning and cutting."""

from __future__ import annotations

import json

import numpy as np
import pytest

import nprcli
from nprcli.camera import Camera
from nprcli.mesh.load import load_objects
from nprcli.mesh.mesh import Mesh
from tests.support import icosphere, npr

RED, BLUE = "#ff0000", "#0000ff"


def write_two_material_sphere(path, offset=(0.0, 0.0, 0.0), name="ball", header=""):
    """An icosphere whose upper half (face centre z > 0) is material 'paint_top' and lower half
    'paint_bottom', as OBJ text (usemtl statements between runs of faces)."""
    s = icosphere(3)
    v = np.asarray(s.vertices) + offset
    f = np.asarray(s.faces)
    top = v[f].mean(axis=1)[:, 2] > 0
    lines = [header, f"o {name}"] + [f"v {x!r} {y!r} {z!r}" for x, y, z in v.tolist()]
    for mat, sel in (("paint_top", top), ("paint_bottom", ~top)):
        lines.append(f"usemtl {mat}")
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f[sel]]
    path.write_text("\n".join(lines) + "\n")
    return path


def side_camera(width=400, height=400):
    return Camera(np.array([6.0, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, 1.0]), width, height, 30.0)


def test_materials_are_read_and_kept_through_cleaning(tmp_path):
    path = write_two_material_sphere(tmp_path / "ball.obj")
    mesh = Mesh.from_objects(load_objects(path))
    labels = mesh.labels
    assert labels.material_names == ["paint_top", "paint_bottom"]
    z = mesh.face_centers[:, 2]
    assert (labels.material[z > 0] == 0).all() and (labels.material[z < 0] == 1).all()
    info = json.loads(npr("info", path, "--json", check=True).stdout)
    assert [m["name"] for m in info["materials"]] == ["paint_top", "paint_bottom"]
    assert sum(m["faces"] for m in info["materials"]) == info["faces"]


def test_two_line_sets_by_material_draw_each_material_in_its_colour(tmp_path):
    path = write_two_material_sphere(tmp_path / "ball.obj")
    style = {"line_sets": [{"name": "top", "select": {"materials": ["*top"]}, "color": RED},
                           {"name": "bottom", "select": {"materials": ["paint_b*"]}, "color": BLUE}]}
    d = nprcli.render(path, style, side_camera())
    visible = [(s, row) for s, row in zip(d.strokes, d.styled) if s.qi == 0]
    assert len(visible) >= 2                                  # the outline, split at the equator
    for s, row in visible:
        assert len(row) == 1                                   # one material per stroke
        z = s.xyz[:, 2]
        if row[0].line_set == "top":
            assert row[0].color == RED and s.material == "paint_top" and z.min() > -1e-9
        else:
            assert row[0].color == BLUE and s.material == "paint_bottom" and z.max() < 1e-9
    total = sum(np.hypot(*np.diff(s.xy, axis=0).T).sum() for s, _ in visible)
    whole = nprcli.render(path, None, side_camera())           # the same outline, unsplit
    assert abs(total - sum(np.hypot(*np.diff(s.xy, axis=0).T).sum() for s in whole.strokes if s.qi == 0)) < 1e-6
    svg = d.to_svg().decode()
    assert RED in svg and BLUE in svg


def test_line_sets_by_object_and_group(tmp_path):
    left = write_two_material_sphere(tmp_path / "l.obj", (0.0, -1.5, 0.0), "left_ball").read_text()
    right = write_two_material_sphere(tmp_path / "r.obj", (0.0, 1.5, 0.0), "right_ball").read_text()
    n = sum(1 for ln in left.splitlines() if ln.startswith("v "))   # the second's indices follow
    right = "\n".join("f " + " ".join(str(int(t) + n) for t in ln.split()[1:]) if ln.startswith("f ") else ln
                      for ln in right.splitlines())
    both = tmp_path / "both.obj"
    both.write_text(left + right + "\n")
    cam = Camera(np.array([9.0, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, 1.0]), 400, 400, 30.0)
    d = nprcli.render(both, {"line_sets": [{"select": {"objects": ["left*"]}, "color": RED}]}, cam)
    drawn = [s for s, row in zip(d.strokes, d.styled) if row]
    assert drawn and all(s.object_name == "left_ball" and s.xyz[:, 1].max() < 0 for s in drawn)
    assert any(s.object_name == "right_ball" for s in d.strokes)
    # OBJ groups ('g') select like objects, and so do materials on a fill
    grouped = tmp_path / "grouped.obj"
    grouped.write_text(both.read_text().replace("o left_ball", "o left_ball\ng shell"))
    d = nprcli.render(grouped, {"line_sets": [{"select": {"objects": ["shell"]}}]}, cam)
    assert any(row for row in d.styled)
    assert all(s.group == "shell" for s, row in zip(d.strokes, d.styled) if row)


def test_a_fill_limited_to_a_material(tmp_path):
    path = write_two_material_sphere(tmp_path / "ball.obj")
    style = {"fills": [{"type": "toon", "materials": ["paint_top"]}]}
    d = nprcli.render(path, style, side_camera(200, 200))
    alpha = d.fills.raster[..., 3]
    rows = np.flatnonzero(alpha.max(axis=1) > 0)
    assert len(rows) and rows.max() <= 101                    # only the upper half (image y down)
    with pytest.raises(nprcli.NprError, match="no object"):
        nprcli.render(path, {"fills": [{"type": "toon", "objects": ["nothing*"]}]}, side_camera(50, 50))


def test_gltf_node_and_material_names(tmp_path):
    import trimesh
    from trimesh.visual.material import PBRMaterial

    scene = trimesh.Scene()
    for name, mat, x in (("base", "steel", -1.5), ("knob", "rubber", 1.5)):
        m = trimesh.creation.icosphere(subdivisions=2)
        m.apply_translation((x, 0, 0))
        m.visual = trimesh.visual.TextureVisuals(material=PBRMaterial(name=mat))
        scene.add_geometry(m, node_name=name, geom_name=f"g_{name}")
    path = tmp_path / "parts.glb"
    scene.export(path)
    info = json.loads(npr("info", path, "--json", check=True).stdout)
    assert sorted(o["name"] for o in info["objects"]) == ["base", "knob"]
    assert sorted(m["name"] for m in info["materials"]) == ["rubber", "steel"]
    cam = Camera(np.array([0.0, 0.0, 9.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]), 400, 300, 30.0)
    d = nprcli.render(path, {"line_sets": [{"select": {"materials": ["rubber"]}}]}, cam)
    drawn = [s for s, row in zip(d.strokes, d.styled) if row]
    assert drawn and all(s.xyz[:, 0].min() > 0 for s in drawn)


def test_labels_survive_a_section_cut(tmp_path):
    path = write_two_material_sphere(tmp_path / "ball.obj")
    style = {"line_sets": [{"name": "top", "select": {"types": ["section", "contour"], "materials": ["paint_top"]}}]}
    cam = Camera(np.array([0.0, -6.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, 1.0]), 400, 400, 30.0)
    d = nprcli.render(path, style, cam, sections=[(0, 0, 0, 0, -1, 0)])
    drawn = [s for s, row in zip(d.strokes, d.styled) if row]
    assert any(s.kind == "section" for s in drawn)
    assert all(s.material == "paint_top" for s in drawn)
