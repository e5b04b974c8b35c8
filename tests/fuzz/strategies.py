"""Hypothesis strategies of the fuzz set: texts and bytes near valid inputs, and soups of their tokens.

A parser's bugs live near its valid inputs, so most inputs are a valid seed (a bundled rule
base, a fixture, a D2D file, an image) with a few edits: a token of the format inserted, a
piece deleted, copied or overwritten. Hypothesis shrinks a failing input to few edits.
"""

from __future__ import annotations

from collections.abc import Sequence

from hypothesis import strategies as st


@st.composite
def _edited(draw, seeds: Sequence, tokens: Sequence, max_edits: int):
    text = draw(st.sampled_from(seeds))
    for _ in range(draw(st.integers(0, max_edits))):
        kind = draw(st.sampled_from(("insert", "insert", "delete", "copy", "overwrite")))
        at = draw(st.integers(0, len(text)))
        if kind == "insert":
            text = text[:at] + draw(st.sampled_from(tokens)) + text[at:]
        elif kind == "delete":
            text = text[:at] + text[at + draw(st.integers(1, 40)):]
        elif kind == "copy":
            start = draw(st.integers(0, max(0, len(text) - 1)))
            text = text[:at] + text[start:start + draw(st.integers(1, 60))] + text[at:]
        else:
            token = draw(st.sampled_from(tokens))
            text = text[:at] + token + text[at + len(token):]
    return text


def edited(seeds: Sequence, tokens: Sequence, max_edits: int = 6):
    """A seed (str or bytes) with up to ``max_edits`` edits made of ``tokens`` (of the seeds' type)."""
    return _edited(list(seeds), list(tokens), max_edits)


def soup(tokens: Sequence, max_size: int = 40):
    """Tokens strung together, str or bytes as the tokens are."""
    empty = tokens[0][:0]
    return st.lists(st.sampled_from(list(tokens)), max_size=max_size).map(empty.join)


def near(seeds: Sequence, tokens: Sequence, max_edits: int = 6):
    """Mostly edited seeds, sometimes a token soup or arbitrary text."""
    empty = tokens[0][:0]
    anything = st.binary(max_size=200) if isinstance(empty, bytes) else st.text(max_size=200)
    return st.one_of(edited(seeds, tokens, max_edits), edited(seeds, tokens, max_edits), soup(tokens), anything)


#: Pieces of YAML, the ones that broke the readers among them.
YAML_TOKENS = [
    "&a ", "*a", "!!int ", "!!set ", "!!str ", "!custom ", "! ", "? ", "<<: ", "[", "]", "{", "}", ", ", ": ", "- ",
    "\n", "  ", "\t", "\x00", "\ufeff", "# c\n", "'", '"', "\\", "|\n", ">\n", "---\n", "...\n", "%YAML 1.1\n",
    "1e999", ".inf", ".nan", "-1", "0", "1e-05", "9" * 60, "2001-13-45", "0x_", "1:20", "~", "null", "true", "é",
    "stages:", "rules:", "when: ", "then: ", "id: ", "for: ", "parameters:", "default: ", "kind: ",
]
