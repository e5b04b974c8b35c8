"""Every number that reaches durable_rules is finite: refused where it comes in, clamped where a rule derives it.

durable_rules' JSON reader has no infinity and no NaN (an infinite fact fails with error 309,
and through the API escaped as an exception, not an error of ours).
"""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from hephaestos.engine import Engine
from hephaestos.engine.language import RuleBaseError, check_diagnostics, resolve_parameters
from hephaestos.engine.language.loader import parse_rule_base
from hephaestos.engine.runtime import EngineError
from hephaestos.models import Line, LineAttributes, LineDrawing, SceneContext


def _engine(condition: str, parameters: str = "") -> Engine:
    text = (f'name: finite\nversion: "1"\n{parameters}stages:\n  - name: s\n    rules:\n      - id: r\n'
            f'        when: "{condition}"\n        then: [reject]\n')
    tree, diags = parse_rule_base(text, "finite.yaml")
    checked, more = check_diagnostics(tree)
    assert diags + more == []
    return Engine(checked)


def _drawing(**attributes) -> LineDrawing:
    return LineDrawing(width=100, height=100, lines=[Line(id=7, x1=0, y1=0, x2=50, y2=0,
                                                          attributes=LineAttributes(**attributes))])


def test_a_derived_infinity_is_given_as_the_largest_float_and_compares_as_infinity():
    # A perfect fit: contrast / fit_rms is infinite, which must still be more than 5.
    result = _engine("contrast / fit_rms > 5").enhance(_drawing(contrast=6.0, fit_rms=0.0))
    assert result.decision(7).status == "rejected"
    kept = _engine("-contrast / fit_rms > -5").enhance(_drawing(contrast=6.0, fit_rms=0.0))
    assert kept.decision(7).status == "kept"


def test_an_infinite_attribute_is_refused_naming_the_line_and_the_attribute():
    with pytest.raises(EngineError, match=r"line 7: attribute contrast is inf, not a finite number"):
        _engine("contrast > 5").enhance(_drawing(contrast=math.inf))


def test_an_unmeasured_attribute_stays_nan_and_is_left_out():
    result = _engine("contrast > 5").enhance(_drawing(contrast=math.nan))
    assert result.decision(7).status == "kept"


def test_a_parameter_that_evaluates_to_infinity_is_refused():
    engine = _engine("length > LONG", "parameters:\n  LONG: {default: 1e300 * 1e300, unit: px, doc: Too long.}\n")
    with pytest.raises(RuleBaseError, match=r"E700 parameter 'LONG' evaluates to inf, not a finite number"):
        resolve_parameters(engine.checked, SceneContext())


@pytest.mark.parametrize("field", ["x1", "y1", "x2", "y2"])
@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_the_contract_refuses_endpoints_that_are_not_finite(field, value):
    ends = {"x1": 0.0, "y1": 0.0, "x2": 1.0, "y2": 1.0, field: value}
    with pytest.raises(ValidationError, match=rf"{field}\n  Input should be a finite number"):
        Line(id=1, **ends)


def test_the_contract_refuses_a_scene_or_noise_that_is_not_finite():
    with pytest.raises(ValidationError, match="px_per_mm"):
        SceneContext(px_per_mm=math.inf)
    with pytest.raises(ValidationError, match="expected_directions"):
        SceneContext(expected_directions=[math.nan])
    with pytest.raises(ValidationError, match="noise_sigma"):
        LineDrawing(width=1, height=1, noise_sigma=math.inf)
