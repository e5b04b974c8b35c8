"""Domain-database fixture YAML: every text reads or gives FixtureError problems with a place, never another error."""

from __future__ import annotations

from hypothesis import given

from hephaestos.domain_db import FixtureError, loads_fixture
from hephaestos.domain_db.fixtures import BUNDLED_DIR
from tests.fuzz.conftest import COUNTS, budget
from tests.fuzz.strategies import YAML_TOKENS, near

SEEDS = [p.read_text(encoding="utf-8") for p in sorted(BUNDLED_DIR.glob("*.yaml"))]
FIXTURE_TOKENS = YAML_TOKENS + ["version: 1\n", "cameras:\n", "workpieces:\n", "poses:\n", "width: ", "fx: ",
                                "[0, 0, 0]", "{min: [0, 0, 0], max: [1, 1, 1]}", "- code: X\n", "-1e308", "1e309"]


@budget(600, deadline_ms=5000)
@given(near(SEEDS, FIXTURE_TOKENS))
def test_fixture_yaml_reads_or_names_its_problems(text):
    COUNTS["fixture YAML"] += 1
    try:
        loads_fixture(text, source="fuzz.yaml")
    except FixtureError as err:
        assert err.problems and all(p.file == "fuzz.yaml" and p.line >= 0 for p in err.problems)
