"""Read a corpus: a folder of images (or drawings) with their truth beside them (``docs/corpus.md``).

An item is ``<name>.truth.json`` (a :class:`~hephaestos.models.LineDrawing` JSON: the true
lines) and, beside it, the input: ``<name>`` with an image suffix (detected first) or a
drawing ``<name>.d2d`` / ``<name>.json``. A manifest ``corpus.json``, when present, lists the
items in its order; without one, every truth file of the folder with an input is an item,
sorted by name. ``hephaestos synth --corpus`` writes corpora in this format.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from hephaestos.formats.suffixes import DRAWING_SUFFIXES, IMAGE_SUFFIXES

__all__ = ["TRUTH_SUFFIX", "CorpusItem", "read_corpus", "naming"]

#: How the name of a truth file ends.
TRUTH_SUFFIX = ".truth.json"


@dataclass(frozen=True)
class CorpusItem:
    """One item: its name, its input file (an image or a drawing) and its truth file."""

    name: str
    source: Path
    truth: Path

    @property
    def is_image(self) -> bool:
        return self.source.suffix.lower() in IMAGE_SUFFIXES


def _source_of(folder: Path, name: str) -> Path | None:
    for suffix in IMAGE_SUFFIXES + DRAWING_SUFFIXES:
        candidate = folder / f"{name}{suffix}"
        if candidate.is_file():
            return candidate
    return None


def read_corpus(folder: str | Path) -> list[CorpusItem]:
    """The items of the corpus ``folder``, in the manifest's order (else by name).

    Raises
    ------
    ValueError
        The folder has no items, the manifest is not JSON or names a file
        that is missing, or a truth file does not read as a drawing (each
        named with its file, before any item is surveyed).
    """
    folder = Path(folder)
    manifest = folder / "corpus.json"
    items = []
    if manifest.is_file():
        try:
            data = json.loads(manifest.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ValueError(f"{manifest}:{exc.lineno}:{exc.colno}: not JSON: {exc.msg}") from None
        for entry in data.get("items", []):
            source, truth = folder / entry["image"], folder / entry["truth"]
            for path in (source, truth):
                if not path.is_file():
                    raise ValueError(f"{manifest}: item {entry.get('name')!r} names {path.name}, which is missing")
            items.append(CorpusItem(entry.get("name") or source.stem, source, truth))
    else:
        for truth in sorted(folder.glob(f"*{TRUTH_SUFFIX}")):
            name = truth.name[: -len(TRUTH_SUFFIX)]
            source = _source_of(folder, name)
            if source is not None:
                items.append(CorpusItem(name, source, truth))
    if not items:
        raise ValueError(f"{folder}: no corpus items (<name>{TRUTH_SUFFIX} beside <name>.png, .d2d or .json)")
    for item in items:
        _check_truth(item.truth)
    return items


def _check_truth(path: Path) -> None:
    """Refuse a truth file that does not read as a drawing, naming it (a worker would fail on it much later)."""
    from hephaestos.formats.drawing import load_drawing

    try:
        load_drawing(path)
    except ValueError as exc:  # DrawingFormatError, and JSON errors, are ValueErrors
        raise naming(path, exc) from None


def naming(path: Path, exc: Exception) -> ValueError:
    """A ValueError of ``exc``'s message that names ``path`` (prefixed, unless the message names it already)."""
    message = str(exc)
    return ValueError(message if str(path) in message else f"{path}: {message}")
