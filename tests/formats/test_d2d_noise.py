"""D2D's noise header: the drawing's noise level, written when measured and read back with every problem named."""

from __future__ import annotations

import pytest

from hephaestos.formats.d2d import D2DError, read_d2d, write_d2d
from hephaestos.models import Line, LineAttributes, LineDrawing

_BODY = "1 0 0\n2 3 4\nLines:\n1 2.\n"


def test_noise_header_round_trips_and_is_left_out_when_not_measured():
    line = Line(id=1, x1=0, y1=0, x2=3, y2=4, attributes=LineAttributes(log10_nfa=-12.5, nfa_samples=40,
                                                                         nfa_aligned=31, contrast_snr=2.5))
    drawing = LineDrawing(width=8, height=8, lines=[line], noise_sigma=4.25, gradient_noise=0.375)
    text = write_d2d(drawing)
    assert "# noise: sigma=4.25 gradient=0.375" in text.splitlines()
    assert "log10_nfa=-12.5 nfa_samples=40 nfa_aligned=31 contrast_snr=2.5" in text
    assert read_d2d(text) == drawing and write_d2d(read_d2d(text)) == text
    plain = drawing.model_copy(update={"noise_sigma": None, "gradient_noise": None})
    assert "noise" not in write_d2d(plain) and read_d2d(write_d2d(plain)) == plain
    only = read_d2d("# noise: sigma=2.0\n" + _BODY)
    assert (only.noise_sigma, only.gradient_noise) == (2.0, None)


@pytest.mark.parametrize(
    "header, message",
    [
        ("# noise: sigma=abc", "bad noise sigma 'abc'"),
        ("# noise: sigma=-1", "bad noise sigma '-1'"),
        ("# noise: gradient=nan", "bad noise gradient 'nan'"),
        ("# noise: level=3", "bad noise header word 'level=3'"),
    ],
)
def test_bad_noise_headers_are_named_with_their_line(header, message):
    with pytest.raises(D2DError) as caught:
        read_d2d(header + "\n" + _BODY, source="x.d2d")
    assert str(caught.value).startswith("x.d2d:1: " + message)


def test_a_second_noise_header_is_an_error():
    with pytest.raises(D2DError, match=r"x.d2d:2: second '# noise:' header \(the first is on line 1\)"):
        read_d2d("# noise: sigma=1\n# noise: sigma=2\n" + _BODY, source="x.d2d")
