"""The significance and noise-relative attributes as rule names: units, checking, and joined lines."""

from __future__ import annotations

import math

from hephaestos.engine.language.names import LINE_NAMES
from hephaestos.engine.language.units import DIMENSIONLESS
from hephaestos.engine.runtime.result import merge_value, merged_attributes
from hephaestos.models import LineAttributes


def test_new_attributes_are_line_names_with_their_units():
    for name in ("log10_nfa", "contrast_snr", "steepness_snr"):
        spec = LINE_NAMES[name]
        assert (spec.type, spec.unit, spec.source) == ("number", DIMENSIONLESS, "attribute")
    for name in ("nfa_samples", "nfa_aligned"):
        assert LINE_NAMES[name].type == "number" and LINE_NAMES[name].unit is None
    assert "Negative = significant" in LINE_NAMES["log10_nfa"].description


def test_a_joined_line_adds_the_counts_and_keeps_the_more_significant_nfa():
    a = LineAttributes(log10_nfa=-20.0, nfa_samples=40, nfa_aligned=35, contrast_snr=3.0, n_pixels=50)
    b = LineAttributes(log10_nfa=5.0, nfa_samples=10, nfa_aligned=2, contrast_snr=1.0, n_pixels=20)
    joined = merged_attributes(a, b, 30.0, 10.0, None)
    assert (joined.nfa_samples, joined.nfa_aligned, joined.n_pixels) == (50, 37, 70)
    assert type(joined.nfa_samples) is int
    assert joined.log10_nfa == -20.0
    assert joined.contrast_snr == (3.0 * 30 + 1.0 * 10) / 40
    assert math.isnan(merge_value(math.nan, -3.0, 1.0, 1.0, "log10_nfa"))
