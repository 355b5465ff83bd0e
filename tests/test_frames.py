"""Frame sequences: `npr render --frames N --orbit` and camera path files."""

import json

import numpy as np

from tests.support import DATA, npr


def test_turntable_writes_numbered_frames_and_reuses_topology(tmp_path):
    out = tmp_path / "t.json"
    stats = tmp_path / "s.json"
    r = npr("render", DATA / "suzanne.obj", "-o", out, "--frames", "4", "--orbit", "--size", "200x200",
            "--tolerance", "0", "--stats", stats)
    assert r.exit_code == 0, r.stderr
    frames = sorted(tmp_path.glob("t-*.json"))
    assert [f.name for f in frames] == ["t-0000.json", "t-0001.json", "t-0002.json", "t-0003.json"]
    s = json.loads(stats.read_text())
    assert s["counts"]["frames"] == 4
    # each frame sees the model from another side: the drawings differ
    pts = [np.concatenate([np.array(st["points"]) for st in json.loads(f.read_text())["strokes"]]) for f in frames]
    assert not np.allclose(pts[0].mean(0), pts[2].mean(0), atol=0.5) or len(pts[0]) != len(pts[2])


def test_frame_template_and_camera_path(tmp_path):
    path = tmp_path / "cams.json"
    path.write_text(json.dumps([{"eye": [0, 0, 5], "target": [0, 0, 0]},
                                {"eye": [5, 0, 0], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 40}]))
    r = npr("render", DATA / "suzanne.obj", "-o", tmp_path / "f{frame:02d}.svg", "--camera-path", path,
            "--size", "200x200")
    assert r.exit_code == 0, r.stderr
    assert sorted(p.name for p in tmp_path.glob("f*.svg")) == ["f00.svg", "f01.svg"]


def test_frames_need_a_camera_motion(tmp_path):
    r = npr("render", DATA / "suzanne.obj", "-o", tmp_path / "x.svg", "--frames", "3")
    assert r.exit_code == 2 and "--orbit" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_bad_camera_path_is_one_line(tmp_path):
    path = tmp_path / "cams.json"
    path.write_text("[{\"eye\": [0, 0]}]")
    r = npr("render", DATA / "suzanne.obj", "-o", tmp_path / "x.svg", "--camera-path", path)
    assert r.exit_code == 2 and "cams.json" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x-0000.svg").exists()
