"""D2D text: every text reads or gives D2DError with line numbers; what reads is written back as it was read."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from hephaestos.formats.d2d import D2DError, read_d2d, write_d2d
from tests.fuzz.conftest import COUNTS, budget
from tests.fuzz.strategies import near

SEEDS = [
    "1 0 0\n2 60 0\n3 5 5\nLines:\n1 2. contrast=6.5 neighbours=2 foo=bar\n2 3. straight=true moments=1,2,3,4,5,6\n",
    "# image: width=10 height=20\n# noise: sigma=1.5 gradient=0.3\n1 0.5 0.25\n2 3 4\nLines:\n1 2. tag=\"a b\" n=3,\n",
]
D2D_TOKENS = [
    " ", "\n", ".", ",", "=", '"', "\\", "#", "Lines:\n", "1", "-2", "0.5", "1e-05", "1e999", "nan", "inf", "true",
    "x", "foo=a,b", "foo=", "contrast=", "neighbours=", "moments=", "straight=", "n_pixels=", "é", "\t",
    "# image: width=3 height=4\n", "# provenance: {}\n", "# noise: sigma=-1\n",
]


def _same(a, b) -> bool:
    """Equal, NaN equal to NaN (a value read as nan is written as nan)."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return a == b


@budget(4000, deadline_ms=2000)
@given(st.one_of(near(SEEDS, D2D_TOKENS, max_edits=8), st.text(max_size=300)))
def test_d2d_reads_and_round_trips(text):
    COUNTS["D2D"] += 1
    try:
        drawing = read_d2d(text, source="fuzz.d2d")
    except D2DError as err:
        assert err.issues and all(issue.line >= 1 for issue in err.issues)
        return
    again = read_d2d(write_d2d(drawing), source="written.d2d")
    assert _same(again.model_dump(), drawing.model_dump())
