"""JSON line drawings (the contract of the service and of ``.json`` files): valid, or a ValidationError."""

from __future__ import annotations

from hypothesis import example, given
from pydantic import ValidationError

from hephaestos.models import Line, LineAttributes, LineDrawing
from tests.fuzz.conftest import COUNTS, budget
from tests.fuzz.strategies import near

SEEDS = [
    LineDrawing(width=100, height=80, noise_sigma=1.0, lines=[
        Line(id=1, x1=0, y1=0, x2=60, y2=0, attributes=LineAttributes(contrast=6.5, neighbours=[2], straight=True)),
        Line(id=2, x1=5, y1=5, x2=5, y2=70, attributes=LineAttributes(moments=[1, 2, 3, 4, 5, 6], foo="bar")),
    ]).model_dump_json(exclude_none=True),
]
JSON_TOKENS = ['"', ",", ":", "{", "}", "[", "]", "null", "true", "-1", "0", "1e-05", "1e999", "NaN", "Infinity",
               '"x1"', '"id"', '"lines"', '"attributes"', '"contrast"', "\\u0000", " "]


@budget(1500, deadline_ms=2000)
@given(near(SEEDS, JSON_TOKENS, max_edits=8))
# Found by tests/fuzz/run_long.py: an infinite moment validated, was written as null and did not read back.
@example(SEEDS[0].replace("6.0]", "6.1e9990]"))
def test_json_drawings_validate_or_say_why(text):
    COUNTS["JSON drawing"] += 1
    try:
        drawing = LineDrawing.model_validate_json(text)
    except ValidationError:
        return
    # What validates serialises and reads back to the same JSON (the service answers with it; NaN is null).
    text = drawing.model_dump_json()
    assert LineDrawing.model_validate_json(text).model_dump_json() == text
