"""Rule base YAML and rule expressions: every text gives diagnostics with a place, never an exception."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st
from ruamel.yaml import YAML

from hephaestos.engine.language import check_diagnostics
from hephaestos.engine.language.errors import CODES
from hephaestos.engine.language.expressions import ExpressionSyntaxError, parse_expression
from hephaestos.engine.language.loader import parse_rule_base
from tests.fuzz.conftest import COUNTS, budget
from tests.fuzz.strategies import YAML_TOKENS, near, soup
from tests.paths import ROOT

_CASES = ROOT / "tests" / "engine" / "language" / "cases"
# Small conformance cases (fast to read), named so that a new case does not change the seeds, and one
# bundled rule base.
_SEED_CASES = ("bad-override", "condition-errors", "duplicate-rule-id", "duplicate-yaml-key", "expression-syntax",
               "expression-too-deep", "flow-mapping-comma", "folded-expression", "hypothesis-errors",
               "hypothesis-rules", "join-in-line-rule", "linesel-example", "list-attribute", "named-conditions")
SEEDS = [YAML(typ="safe").load((_CASES / f"{name}.yaml").read_text(encoding="utf-8"))["rules"] for name in _SEED_CASES]
SEEDS.append((ROOT / "hephaestos" / "rules" / "linesel-1992.yaml").read_text(encoding="utf-8"))

EXPRESSION_TOKENS = [
    "length", "contrast", "a.length", "b.direction", "scene.px_per_mm", "MAXLINELENGTH", "abs(", "min(", "max(",
    "any(", "all(", "count(", "(", ")", ",", " and ", " or ", "not ", "-", "+", "*", "/", "<", "<=", ">", ">=",
    "==", "!=", "&&", "=", "**", "1", "0.5", "1e-05", "1e999", "20 px", "5 deg", "3 mm", "true", "false",
    "'fillet'", '"', ".", " ", "\n", "é",
]


def lint(text: str) -> list:
    tree, diags = parse_rule_base(text, "rules.yaml")
    if tree is not None:
        diags = diags + check_diagnostics(tree)[1]
    return diags


@budget(1200, deadline_ms=5000)
@given(near(SEEDS, YAML_TOKENS))
def test_rule_yaml_gives_located_diagnostics(text):
    COUNTS["rule YAML"] += 1
    for d in lint(text):
        assert d.code in CODES and d.file == "rules.yaml" and d.line >= 1 and d.col >= 1


@budget(3000, deadline_ms=1000)
@given(st.one_of(soup(EXPRESSION_TOKENS, 30), st.text(max_size=80)))
def test_expressions_parse_or_give_a_syntax_error(text):
    COUNTS["expression"] += 1
    try:
        parse_expression(text)
    except ExpressionSyntaxError as err:
        assert err.code in ("E200", "E201") and err.loc.line >= 1


@budget(400, deadline_ms=5000)
@given(soup(EXPRESSION_TOKENS, 200))
def test_expressions_in_a_rule_are_checked_without_error(text):
    COUNTS["expression in a rule"] += 1
    rules = ('name: t\nversion: "1"\nrelations: {radius: 10}\nstages:\n  - name: s\n    rules:\n'
             f"      - id: r\n        when: {YAML_TOKENS[0][:0]}{text!r}\n        then: [reject]\n")
    for d in lint(rules):
        assert d.code in CODES
