"""JSON that durable_rules' C parser reads as the numbers we meant.

durable_rules 2.0.28 misreads a JSON number whose mantissa has no decimal point
but which has an exponent (``1e-05``, ``1e+16``, ``5E3``): as a fact value it
compares wrongly or crashes the process, and in a ruleset it fails to build
(error 204). Python's ``json.dumps`` writes exactly that form for floats below
1e-4 or from 1e16 up whose mantissa is a whole number. :func:`dumps` writes the
same JSON with such a mantissa given a decimal point (``1.0e-05``), which
durable reads correctly; strings are left untouched.

Examples
--------
>>> dumps({"v": 1e-05, "w": [1e16, 2.5e-07, 3.0], "name": "1e5 stays"})
'{"v": 1.0e-05, "w": [1.0e+16, 2.5e-07, 3.0], "name": "1e5 stays"}'
"""

from __future__ import annotations

import json
import re
from typing import Any

__all__ = ["dumps", "loads"]

# A JSON string (skipped whole), or a number whose mantissa is an integer followed by an exponent.
_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|(?<![\d.])(-?\d+)([eE][+-]?\d+)')
# Such a number anywhere, in a string too: when there is none (nearly always: it takes a float
# that is exactly a whole number times a power of ten), the text needs no walk over its tokens.
_CANDIDATE = re.compile(r'(?<![\d.])\d+[eE][+-]?\d')


def _fix(match: re.Match) -> str:
    if match.group(1) is None:
        return match.group(0)
    return f"{match.group(1)}.0{match.group(2)}"


def dumps(value: Any, **kwargs: Any) -> str:
    """``json.dumps(value, **kwargs)`` with every exponent number given a decimal point."""
    text = json.dumps(value, **kwargs)
    # Python writes every exponent with its sign: without "e-" or "e+" there is no exponent at all,
    # and a substring test is many times faster than any pattern over a megabyte of facts.
    if ("e-" not in text and "e+" not in text) or _CANDIDATE.search(text) is None:
        return text
    return _TOKEN.sub(_fix, text)


loads = json.loads
