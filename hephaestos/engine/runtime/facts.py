"""Columns to durable_rules facts: one dict per row, unmeasured fields left out."""

from __future__ import annotations

import numpy as np

from hephaestos.engine.language.targets import TARGETS

__all__ = ["rows_as_facts"]

# The largest magnitude a fact carries (finite; below the float maximum, so that its text reads back).
_LARGEST = 1.0e308


def rows_as_facts(kind: str, columns: dict[str, np.ndarray], rows: np.ndarray) -> list[dict]:
    """Fact dicts for ``rows``; NaN (unmeasured) fields are left out, so durable tests on them fail.

    Boolean attributes travel as 1.0 / 0.0 (the float columns of the line table); durable_rules
    compares them equal to true / false (tested in ``tests/engine/test_runtime.py``). A derived
    value that overflowed (``contrast / fit_rms`` of a perfect fit) is given as +-1.0e308, because
    durable_rules' JSON reader has no infinity (it fails with error 309); every finite threshold
    compares with it as with the infinity (input attributes are never infinite: the line table
    refuses them).
    """
    keys = list(columns)
    cols = []
    for key in keys:
        values = np.asarray(columns[key])[rows]
        if values.dtype.kind == "f" and np.isinf(values).any():
            values = np.clip(values, -_LARGEST, _LARGEST)
        cols.append(values.tolist())
    # Our own unique "id" is the fact's identity in durable_rules: without one durable hashes the
    # content, and at 30,000 facts two hashes collided and one fact was silently dropped (measured).
    tag = TARGETS[kind].tag
    ident = [f"{tag}{i}" for i in rows.tolist()]
    facts = [dict(zip(keys, vals), t=kind, id=i) for vals, i in zip(zip(*cols), ident)]
    for key, col in zip(keys, cols):
        arr = np.asarray(columns[key])[rows]
        if arr.dtype.kind == "f":
            for i in np.flatnonzero(np.isnan(arr)):
                del facts[i][key]
        elif arr.dtype == object:  # a missing string (a pothole hypothesis has no seam): absent, as NaN
            for i in np.flatnonzero(np.equal(arr, None)):
                del facts[i][key]
    return facts
