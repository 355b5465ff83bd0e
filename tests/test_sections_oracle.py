"""Cut flat-faced solids against the hidden-line oracle (tests/oracle, which shares no code with
npr): npr renders the whole solid with ``--section``, the oracle the solid that the cut should
leave, built here directly (a cube cut in half is a half-size box). Every visible line of the
drawing, the cut's outline included, must match the oracle's within 1 px both ways."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.oracle.hidden_lines import Projector, compare, oracle_lines
from tests.oracle.solids import Solid, box_mesh, build_solids, l_profile, prism_mesh, write_obj
from tests.support import npr
from tests.test_hidden_line_oracle import HEIGHT, MARGIN, THRESHOLD, WIDTH, orbit

SOLIDS = build_solids()
C_PROFILE = np.array([[0, 0], [1, 0], [1, 0.4], [0.55, 0.4], [0.55, 1.25], [1, 1.25], [1, 1.6], [0, 1.6]], float)
L_CUT = np.array([[0, 0], [0.8, 0], [0.8, 0.5], [0.55, 0.5], [0.55, 1.3], [0, 1.3]], float)


def _solid(name, v, f):
    return Solid(name, [(name, v, f)], ((0, 0, 0), (0, 0, 1)))


# (what npr cuts, its --section planes, the solid the cut leaves)
CUTS = {
    "cube-half": ("cube", ["0.5,0.5,0.5,1,0,0"], _solid("half", *box_mesh((0, 0, 0), (0.5, 1, 1)))),
    "cube-quarter": ("cube", ["0.5,0.5,0.5,1,0,0", "0.5,0.5,0.5,0,1,0"],
                     _solid("quarter", *box_mesh((0, 0, 0), (0.5, 0.5, 1)))),
    "lblock-thin": ("lblock", ["0,0,0.45,0,0,1"], _solid("thin", *prism_mesh(l_profile(), 0.45, (1, 0, 0), (0, 1, 0)))),
    "lblock-short": ("lblock", ["0.8,0,0,1,0,0"], _solid("short", *prism_mesh(L_CUT, 0.9, (1, 0, 0), (0, 1, 0)))),
    "frame-open": ("frame", ["1,0,0,1,0,0"], _solid("c", *prism_mesh(C_PROFILE, 0.5, (1, 0, 0), (0, 1, 0)))),
}


def views(ref: Solid):
    return [orbit(ref, "above", 35.0, 28.0), orbit(ref, "below", -55.0, -30.0),
            orbit(ref, "cut-side", 80.0, 15.0), orbit(ref, "back", 215.0, 20.0),
            orbit(ref, "ortho", 60.0, 35.0, ortho=True)]


CASES = [(key, view) for key, (_, _, ref) in CUTS.items() for view in views(ref)]


@pytest.mark.parametrize("key,view", CASES, ids=[f"{k}-{v.name}" for k, v in CASES])
def test_cut_solid_matches_oracle(key, view, tmp_path):
    whole, planes, ref = CUTS[key]
    obj = write_obj(tmp_path / f"{whole}.obj", SOLIDS[whole])
    args = [a for p in planes for a in ("--section", p)]
    out = tmp_path / "out.json"
    npr("render", obj, "-o", out, "--size", f"{WIDTH}x{HEIGHT}", "--margin", MARGIN, *view.cli_args(), *args,
        check=True)
    doc = json.loads(out.read_text())
    v, f = ref.merged()
    proj = Projector(view, WIDTH, HEIGHT, v, MARGIN)
    result = compare(doc["strokes"], oracle_lines(v, f, proj), proj)
    summary = f"{key}-{view.name}: {result.report()}"
    print(summary)
    assert result.oracle_length > 100
    assert result.precision >= THRESHOLD and result.recall >= THRESHOLD, summary
    assert any("section" in {s["type"], *(p["type"] for p in s.get("parts", []))} and s["qi"] == 0
               for s in doc["strokes"]) or view.name == "back"   # a joined outline may be one part
