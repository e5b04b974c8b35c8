"""A plain mutation loop over every parser: 100,000 inputs in CI's time, beside the hypothesis properties.

Hypothesis spends most of each example on drawing and recording it, so the properties of this
folder see about 14,000 inputs in a minute. This loop makes the same kind of inputs (a seed with
a few token edits, or a soup of tokens) with a seeded ``random.Random`` and hands each to the very
check the property makes (its ``hypothesis.inner_test``), about 100,000 inputs in some tens of
seconds. A failure names the parser, the loop's seed and the input's index, and shows the input,
so that it can be replayed with :func:`input_of` and kept in ``tests/fuzz/corpus/``.
"""

from __future__ import annotations

import random
import time

import pytest

from tests.fuzz import test_fuzz_d2d, test_fuzz_drawings, test_fuzz_dxf, test_fuzz_fixtures, test_fuzz_images
from tests.fuzz import test_fuzz_rules
from tests.fuzz.conftest import SCALE
from tests.fuzz.strategies import YAML_TOKENS

SEED = 2026
SLOWEST_S = 5.0  # what "no hang" means here, as the properties' deadlines (2-5 s) do


def _edit(rng: random.Random, text, tokens, max_edits: int):
    """``text`` with up to ``max_edits`` edits, as ``strategies.edited`` makes them."""
    for _ in range(rng.randint(0, max_edits)):
        kind = rng.choice(("insert", "insert", "delete", "copy", "overwrite"))
        at = rng.randint(0, len(text))
        if kind == "insert":
            text = text[:at] + rng.choice(tokens) + text[at:]
        elif kind == "delete":
            text = text[:at] + text[at + rng.randint(1, 40):]
        elif kind == "copy":
            start = rng.randint(0, max(0, len(text) - 1))
            text = text[:at] + text[start:start + rng.randint(1, 60)] + text[at:]
        else:
            token = rng.choice(tokens)
            text = text[:at] + token + text[at + len(token):]
    return text


def _near(rng: random.Random, seeds, tokens, max_edits: int):
    """Three times in four an edited seed, else a soup of up to 40 tokens."""
    if rng.random() < 0.75:
        return _edit(rng, rng.choice(seeds), tokens, max_edits)
    return tokens[0][:0].join(rng.choice(tokens) for _ in range(rng.randint(0, 40)))


def _soup(rng: random.Random, seeds, tokens, max_edits: int):
    return tokens[0][:0].join(rng.choice(tokens) for _ in range(rng.randint(0, 30)))


# parser: (the property whose check runs, seeds, tokens, edits, how inputs are made, inputs in the loop)
PARSERS = {
    "D2D": (test_fuzz_d2d.test_d2d_reads_and_round_trips, test_fuzz_d2d.SEEDS, test_fuzz_d2d.D2D_TOKENS, 8,
            _near, 45_000),
    "JSON drawing": (test_fuzz_drawings.test_json_drawings_validate_or_say_why, test_fuzz_drawings.SEEDS,
                     test_fuzz_drawings.JSON_TOKENS, 8, _near, 30_000),
    "expression": (test_fuzz_rules.test_expressions_parse_or_give_a_syntax_error, None,
                   test_fuzz_rules.EXPRESSION_TOKENS, 0, _soup, 15_000),
    "image": (test_fuzz_images.test_images_load_or_name_the_file, test_fuzz_images.SEEDS,
              test_fuzz_images.IMAGE_TOKENS, 6, _near, 8_000),
    "rule YAML": (test_fuzz_rules.test_rule_yaml_gives_located_diagnostics, test_fuzz_rules.SEEDS, YAML_TOKENS, 6,
                  _near, 1_500),
    "fixture YAML": (test_fuzz_fixtures.test_fixture_yaml_reads_or_names_its_problems, test_fuzz_fixtures.SEEDS,
                     test_fuzz_fixtures.FIXTURE_TOKENS, 6, _near, 500),
    "DXF": (test_fuzz_dxf.test_dxf_import_names_the_file, test_fuzz_dxf.SEEDS, test_fuzz_dxf.DXF_TOKENS, 6,
            _near, 500),
}


def input_of(parser: str, index: int, seed: int = SEED):
    """The ``index``-th input the loop gives ``parser`` (to replay a failure)."""
    _, seeds, tokens, edits, make, _ = PARSERS[parser]
    rng = random.Random(f"{seed}:{parser}")
    for _ in range(index):
        make(rng, seeds, tokens, edits)
    return make(rng, seeds, tokens, edits)


@pytest.mark.parametrize("parser", list(PARSERS))
def test_every_input_of_the_loop_passes_the_propertys_check(parser):
    prop, seeds, tokens, edits, make, count = PARSERS[parser]
    check = prop.hypothesis.inner_test
    rng = random.Random(f"{SEED}:{parser}")
    for index in range(max(1, int(count * SCALE))):
        data = make(rng, seeds, tokens, edits)
        replay = f"{parser}: input {index} of seed {SEED} (replay: input_of({parser!r}, {index}))"
        start = time.perf_counter()
        try:
            check(data)
        except Exception as exc:
            pytest.fail(f"{replay} failed its check: {type(exc).__name__}: {exc}\n{data!r}")
        took = time.perf_counter() - start
        assert took < SLOWEST_S, f"{replay} took {took:.1f} s (a hang)\n{data!r}"

