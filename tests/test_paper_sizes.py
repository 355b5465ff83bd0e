"""One paper table (nprcli.page.PAPERS) for npr render's --page and npr sheet's --page."""

from __future__ import annotations

import pytest

from nprcli.errors import NprError
from nprcli.page import PAPERS, paper_mm
from nprcli.sheet import paper_size_mm


@pytest.mark.parametrize("name", sorted(PAPERS))
def test_sheet_and_render_agree_on_every_paper(name):
    assert paper_size_mm(name, landscape=True) == paper_mm(name, landscape=True)
    assert paper_size_mm(name, landscape=False) == paper_mm(name)
    w, h = paper_mm(name)
    assert w < h                                   # the table is portrait


def test_sizes_of_papers_only_one_command_knew():
    assert paper_mm("a0") == (841.0, 1189.0) and paper_mm("tabloid") == (279.4, 431.8)
    assert paper_size_mm("legal") == (355.6, 215.9)
    with pytest.raises(NprError, match="known: a5, a4, a3, letter, legal, a2, a1, a0, tabloid"):
        paper_size_mm("b7")
