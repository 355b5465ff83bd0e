"""Strokes that continue each other end to end are joined (visibility/stroke_joins), sharp
edges that are not drawn creases split normals and outline as folds (pipeline), and what that
does to a low-poly model's drawing."""

from __future__ import annotations

import numpy as np
import pytest
from support import MODELS, npr_json

from nprcli.mesh.edge_lineage import descends_from
from nprcli.visibility.stroke_joins import JOIN_PX, join_strokes
from nprcli.visibility.strokes import Stroke

needs_models = pytest.mark.skipif(not (MODELS / "truck.obj").exists(), reason="shared models absent")


def stroke(points, kind="contour", qi=0, closed=False, obj=0) -> Stroke:
    xy = np.asarray(points, float)
    n = len(xy)
    xyz = np.column_stack([xy, np.zeros(n)])
    return Stroke(kind, qi, closed, xy, np.ones(n), xyz, np.tile([0.0, 0.0, 1.0], (n, 1)),
                  np.arange(n), obj)


def same_key(_s):
    return ()


def polyline_set(strokes):
    """Order- and direction-free description of the drawn polylines."""
    out = []
    for s in strokes:
        p = np.round(s.xy, 6)
        fwd, back = p.tolist(), p[::-1].tolist()
        out.append((min(fwd, back), s.kind, s.qi, s.closed))
    return sorted(out)


def test_collinear_pieces_of_two_types_join_with_the_longer_type():
    a = stroke([[0, 0], [10, 0]], "contour")
    b = stroke([[10, 0], [13, 0]], "boundary")
    (j,) = join_strokes([a, b], same_key)
    assert j.kind == "contour"
    assert j.xy.tolist() == [[0, 0], [10, 0], [13, 0]]   # the shared point once
    assert j.parts == ((0, "contour"), (1, "boundary"))
    assert len(j.depth) == len(j.xyz) == len(j.normal) == len(j.face) == 3


@pytest.mark.parametrize("flip_a, flip_b", [(False, False), (True, False), (False, True), (True, True)])
def test_joins_whatever_the_directions(flip_a, flip_b):
    pa, pb = [[0, 0], [5, 1], [10, 0]], [[10, 0], [15, -1], [20, 0]]
    a = stroke(pa[::-1] if flip_a else pa, "crease")
    b = stroke(pb[::-1] if flip_b else pb, "crease")
    (j,) = join_strokes([a, b], same_key)
    assert sorted([j.xy[0].tolist(), j.xy[-1].tolist()]) == [[0, 0], [20, 0]]
    assert len(j.xy) == 5 and j.parts == ()


def test_a_gap_under_join_px_is_bridged_and_a_larger_one_is_not():
    a = stroke([[0, 0], [10, 0]])
    near = stroke([[10 + 0.9 * JOIN_PX, 0], [20, 0]])
    far = stroke([[10 + 1.5 * JOIN_PX, 0], [20, 0]])
    assert len(join_strokes([a, near], same_key)) == 1
    assert len(join_strokes([a, far], same_key)) == 2


def test_corners_qi_keys_and_objects_keep_strokes_apart():
    a = stroke([[0, 0], [10, 0]])
    corner = stroke([[10, 0], [10, 10]])                 # a 90-degree turn
    assert len(join_strokes([a, corner], same_key)) == 2
    hidden = stroke([[10, 0], [20, 0]], qi=1)
    assert len(join_strokes([a, hidden], same_key)) == 2
    other_obj = stroke([[10, 0], [20, 0]], obj=1)
    assert len(join_strokes([a, other_obj], same_key)) == 2
    b = stroke([[10, 0], [20, 0]], "crease")
    by_kind = lambda s: s.kind  # noqa: E731 - a style drawing contours and creases differently
    assert len(join_strokes([a, b], by_kind)) == 2
    assert len(join_strokes([a, b], same_key)) == 1


def test_three_pieces_round_a_loop_close_it():
    ring = [[np.cos(t) * 20, np.sin(t) * 20] for t in np.linspace(0, 2 * np.pi, 37)]
    a, b = stroke(ring[:13]), stroke(ring[12:25], "silhouette")
    c = stroke(ring[24:][::-1], "boundary")   # runs against the loop
    (j,) = join_strokes([a, b, c], same_key)
    assert j.closed
    assert np.array_equal(j.xy[0], j.xy[-1])
    assert len(j.xy) == 37
    assert [k for _, k in j.parts] == ["contour", "silhouette", "boundary"]


def test_a_fork_joins_one_branch_only_and_every_point_is_kept():
    trunk = stroke([[0, 0], [10, 0]])
    straight = stroke([[10, 0], [20, 0]])
    bent = stroke([[10, 0], [19, 3]])                    # 18 degrees: also smooth, but farther turn
    out = join_strokes([trunk, straight, bent], same_key)
    assert len(out) == 2
    total = sum(len(s.xy) for s in out)
    assert total == 5   # 2 + 2 + 2 points, one shared junction point dropped


def test_result_does_not_depend_on_stroke_order():
    rng = np.random.default_rng(3)
    pieces = []
    for k in range(30):   # a wavy line cut into pieces, plus reversed ones and decoys
        x = np.linspace(k * 10, (k + 1) * 10, 4)
        p = np.column_stack([x, 5 * np.sin(x / 17)])
        pieces.append(stroke(p[::-1] if k % 3 == 0 else p, ("contour", "crease", "boundary")[k % 3]))
    pieces.append(stroke([[150, 50], [150, 80]]))
    ref = polyline_set(join_strokes(pieces, same_key))
    assert len(ref) == 2
    for _ in range(5):
        order = rng.permutation(len(pieces))
        assert polyline_set(join_strokes([pieces[i] for i in order], same_key)) == ref


def test_edge_lineage_finds_the_halves_of_split_parent_edges():
    # parent: vertices 0..3, edges (0,1) drawn, (1,2) not; refinement added 4 on (0,1), 5 on (1,2)
    refined = np.array([[0, 4], [4, 1], [1, 5], [2, 5], [2, 3]])
    parents = np.array([[1, 0], [3, 2]])
    assert descends_from(refined, 4, parents).tolist() == [True, True, False, False, True]
    assert descends_from(refined, 4, parents[:0]).tolist() == [False] * 5


def render_json(tmp_path, model, *args) -> dict:
    return npr_json(model, *args, tmp_path=tmp_path)


def short_visible(doc, px=10.0) -> int:
    n = 0
    for s in doc["strokes"]:
        p = np.asarray(s["points"], float)
        if s["qi"] == 0 and np.hypot(*np.diff(p, axis=0).T).sum() < px:
            n += 1
    return n


@needs_models
@pytest.mark.parametrize("view", [None, "90,30", "300,45"])
def test_truck_is_drawn_in_long_strokes(tmp_path, view):
    doc = render_json(tmp_path, MODELS / "truck.obj", "--size", "900x900", *(["--view", view] if view else []))
    visible = [s for s in doc["strokes"] if s["qi"] == 0]
    assert short_visible(doc) <= 60, f"{short_visible(doc)} of {len(visible)} visible strokes under 10 px"
    joined = [s for s in doc["strokes"] if "parts" in s]
    assert joined, "outlines made of several line types are one stroke"
    for s in joined:
        assert s["type"] in {p["type"] for p in s["parts"]}
        assert [p["start"] for p in s["parts"]] == sorted(p["start"] for p in s["parts"])


@needs_models
def test_folds_of_a_scan_are_not_drawn_unless_asked(tmp_path):
    base = render_json(tmp_path, MODELS / "nefertiti.obj")
    assert not any(s["type"] == "fold" for s in base["strokes"])
    style = tmp_path / "folds.yaml"
    style.write_text("name: folds\nline_sets:\n  - name: folds\n    select:\n      types: [fold]\n")
    folds = render_json(tmp_path, MODELS / "nefertiti.obj", "--style", str(style))
    assert any(s["type"] == "fold" for s in folds["strokes"])
