"""What the runtime and the item targets share: a run's item tables and one pass's items.

A rule ``for: expected``, ``for: blob`` or ``for: hypothesis`` matches *items*
rather than lines. Each such target's entry in the one table of targets
(:data:`hephaestos.engine.language.targets.TARGETS`) names its item table class and
a function ``build(run, names) -> ItemPass`` that makes its items for a stage pass
from an :class:`ItemRun`. These modules import neither the language nor the
runtime, so that the table, which the language reads, can name them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:
    from hephaestos.engine.items.hypotheses import HypothesisStore

__all__ = ["ItemPass", "ItemRun", "LinesView", "geometry_keys"]


class LinesView(Protocol):
    """What item targets read of the run's line table (``hephaestos.engine.runtime.lines.Lines``)."""

    seg: np.ndarray  # (n, 4) segments as they are now
    ids: np.ndarray  # (n,) line ids

    def kept(self) -> np.ndarray:
        """Rows of the lines still kept."""

    def line_env(self, rows: np.ndarray, names: set[str]) -> dict[str, Any]:
        """The values of line ``names`` on ``rows``."""

    def segments_of(self, lids: np.ndarray) -> np.ndarray:
        """The segments of line ids as they are now."""


@dataclass
class ItemRun:
    """One run's items besides lines: the tables the caller gave, the hypotheses so far, the radii.

    Attributes
    ----------
    lines : LinesView
        The run's line table.
    tables : mapping of str to object
        The item tables the caller gave, by target key (``expected``: ExpectedLines, ``blob``: BlobTable).
    store : HypothesisStore
        The hypotheses asserted so far.
    radii : mapping of str to float or None
        The rule base's item radii, by their ``relations`` key (``expected_radius``), in px.
    """

    lines: LinesView
    tables: Mapping[str, Any]
    store: "HypothesisStore"
    radii: Mapping[str, float | None]


@dataclass
class ItemPass:
    """The items of one target in one stage pass.

    Attributes
    ----------
    n : int
        Number of items; item ``k`` is row ``k`` of every column.
    env : dict of str to ndarray
        The columns the target's rules read, keyed as written (``distance``, ``expected.seam``, ...).
    identity : list of tuple
        What makes item ``k`` the same item in a later pass: a rule fires once per stage on it.
    pieces, blobs : (n,) ndarray of int, optional
        The expected rows and blob rows that a hypothesis asserted on item ``k`` is about (-1: none).
    lines : (n,) ndarray of int, optional
        The line id that supports such a hypothesis (None: no supporting line).
    records : list, optional
        The hypotheses themselves (rules for: hypothesis confirm and reject them).
    """

    n: int
    env: dict[str, Any]
    identity: list[tuple]
    pieces: np.ndarray | None = None
    blobs: np.ndarray | None = None
    lines: np.ndarray | None = None
    records: list | None = None

    @classmethod
    def empty(cls) -> "ItemPass":
        """No items (the caller gave no table, or the rule base no radius)."""
        return cls(0, {}, [])


def geometry_keys(seg: np.ndarray) -> list[bytes]:
    """Hashable geometry of each segment: an activation fires once per stage for the same lines *and*
    geometry, so a connect that would move a line back where it was (two lines taking turns at one
    short line) does not fire again and a repeating stage ends."""
    rounded = np.ascontiguousarray(np.round(seg, 9))
    data, size = rounded.tobytes(), rounded.itemsize * rounded.shape[1]
    # Slices of one buffer: the bytes of each row, without a numpy row view per segment.
    return [data[k * size : (k + 1) * size] for k in range(len(rounded))]
