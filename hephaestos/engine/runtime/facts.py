"""Columns to durable_rules facts: one JSON object per row, unmeasured fields left out.

The facts go to durable_rules as JSON text and nowhere else, so they are written
as text straight from the columns: each column is encoded once (numbers by one
:func:`~hephaestos.engine.durable_json.dumps` of the whole column), and a row's
object is the concatenation of its fields' texts. The text is what
``durable_json.dumps`` writes for the same facts as dicts (the keys in the same
order, then ``t``, ``id`` and ``sid``), without building a dict per row.
"""

from __future__ import annotations

import json

import numpy as np

from hephaestos.engine import durable_json
from hephaestos.engine.language.targets import TARGETS

__all__ = ["rows_as_facts"]

# The largest magnitude a fact carries (finite; below the float maximum, so that its text reads back).
_LARGEST = 1.0e308


def rows_as_facts(kind: str, columns: dict[str, np.ndarray], rows: np.ndarray, sid: str) -> list[str]:
    """The facts of ``rows`` in session ``sid``, as JSON object texts; NaN (unmeasured) fields are left
    out, so durable tests on them fail.

    Boolean attributes travel as 1.0 / 0.0 (the float columns of the line table); durable_rules
    compares them equal to true / false (tested in ``tests/engine/test_runtime.py``). A derived
    value that overflowed (``contrast / fit_rms`` of a perfect fit) is given as +-1.0e308, because
    durable_rules' JSON reader has no infinity (it fails with error 309); every finite threshold
    compares with it as with the infinity (input attributes are never infinite: the line table
    refuses them).
    """
    names = [json.dumps(key) + ": " for key in columns]
    tokens = [_tokens(np.asarray(values)[rows]) for values in columns.values()]
    # Our own unique "id" is the fact's identity in durable_rules: without one durable hashes the
    # content, and at 30,000 facts two hashes collided and one fact was silently dropped (measured).
    head = f'"t": {json.dumps(kind)}, "id": "{TARGETS[kind].tag}'
    tail = f'", "sid": {json.dumps(sid)}}}'
    ids = rows.tolist()
    if not any(None in column for column in tokens):  # every field present: one format for all rows
        form = "{" + "".join(name.replace("%", "%%") + "%s, " for name in names) + head + "%d" + tail
        return [form % values for values in zip(*tokens, ids)] if tokens else []
    fields = [["" if t is None else name + t + ", " for t in column] for name, column in zip(names, tokens)]
    return ["{" + "".join(texts) + head + str(i) + tail for texts, i in zip(zip(*fields), ids)]


def _tokens(values: np.ndarray) -> list[str | None]:
    """The JSON text of each value, None where the row has no value (NaN, or None in an object column)."""
    if values.dtype.kind not in "biuf":
        missing = values.dtype == object  # a missing string (a pothole hypothesis has no seam): absent, as NaN
        return [None if missing and v is None else durable_json.dumps(v) for v in values.tolist()]
    if values.dtype.kind == "f" and np.isinf(values).any():
        values = np.clip(values, -_LARGEST, _LARGEST)
    # One encoding of the whole column: numbers hold no ", ", so the list's text splits into its items.
    out: list[str | None] = durable_json.dumps(values.tolist())[1:-1].split(", ") if len(values) else []
    if values.dtype.kind == "f":
        for i in np.flatnonzero(np.isnan(values)).tolist():
            out[i] = None
    return out
