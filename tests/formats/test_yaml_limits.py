"""YAML read within limits: what is refused, where, and how fast; what is not refused."""

from __future__ import annotations

import time

import pytest
from ruamel.yaml.error import MarkedYAMLError, YAMLError

from hephaestos.formats.yaml_limits import check_yaml, error_position, located_yaml, reader_message
from tests.paths import ROOT


def _bomb(levels: int) -> str:
    lines = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    lines += [f"a{k}: &a{k} [" + ",".join([f"*a{k - 1}"] * 9) + "]" for k in range(1, levels)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("text, kind, where", [
    (_bomb(9), "alias", (1, 5)),
    ("? " * 14, "complex-key", (1, 3)),
    ("?\n", "complex-key", (1, 2)),
    ("[" * 2000 + "]" * 2000, "depth", (1, 65)),
    ("- " * 2000 + "x", "depth", (1, 129)),
    ("a: !!int x\n", "tag", (1, 4)),
    ("a: !!set {x}\n", "tag", (1, 4)),
    ("a: !custom x\n", "tag", (1, 4)),
    ("a:\n  <<: {b: 1}\n", "merge-key", (2, 3)),
])
def test_what_the_readers_choked_on_is_refused_at_its_place_at_once(text, kind, where):
    start = time.perf_counter()
    problem = check_yaml(text, max_bytes=1 << 20)
    assert time.perf_counter() - start < 0.5
    assert (problem.kind, (problem.line, problem.column)) == (kind, where)


def test_the_size_is_checked_first_and_in_utf8_bytes():
    assert check_yaml("a: " + "é" * 600, max_bytes=1000).kind == "size"
    assert check_yaml("a: " + "é" * 400, max_bytes=1000) is None


def test_brackets_in_quotes_and_comments_are_no_nesting():
    text = "a: '" + "[" * 100 + "'\nb: \"" + "{" * 100 + "\"\n# " + "[" * 100 + "\nc: [[1], {d: 2}]\n"
    assert check_yaml(text, max_bytes=1 << 20) is None


def test_the_bundled_rule_bases_and_fixtures_pass():
    folders = (ROOT / "hephaestos" / "rules", ROOT / "hephaestos" / "domain_db" / "fixtures")
    for path in (p for folder in folders for p in folder.glob("*.yaml")):
        assert check_yaml(path.read_text(encoding="utf-8"), max_bytes=1 << 20) is None, path


def test_construction_errors_carry_the_place_of_the_value():
    with pytest.raises(MarkedYAMLError) as info:
        located_yaml().load("a: 1\nb: [0x_]\n")
    assert error_position(info.value, "") == (2, 5) and "cannot read the value '0x_'" in reader_message(info.value)


def test_a_character_yaml_does_not_allow_is_located_by_its_index():
    text = "a: 1\nb: x\x00y\n"
    with pytest.raises(YAMLError) as info:
        located_yaml().load(text)
    assert error_position(info.value, text) == (2, 5)
    assert reader_message(info.value).startswith("character #x0000 is not allowed in YAML")
