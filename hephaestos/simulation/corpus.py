"""Write a corpus: synthetic scenes with their truth beside them, in the format ``docs/corpus.md`` describes.

A corpus is a folder of items, each an image ``<name>.png`` and its truth
``<name>.truth.json`` (a :class:`~hephaestos.models.LineDrawing` JSON, as
:func:`hephaestos.simulation.scenes.write_scene` writes it), with a manifest
``corpus.json`` listing them. ``hephaestos synth --corpus DIR --count N [--family NAME]``
writes one; ``hephaestos evaluate`` reads it (:mod:`hephaestos.surveys.corpus`).

Examples
--------
>>> import tempfile, json, pathlib
>>> with tempfile.TemporaryDirectory() as d:
...     manifest = write_corpus(d, 2, size=128)
...     sorted(p.name for p in pathlib.Path(d).iterdir())
['corpus.json', 'scene-0000.png', 'scene-0000.truth.json', 'scene-0001.png', 'scene-0001.truth.json']
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

__all__ = ["CORPUS_MANIFEST", "write_corpus"]

#: The manifest's file name in a corpus folder.
CORPUS_MANIFEST = "corpus.json"


def write_corpus(folder: str | os.PathLike[str], count: int, *, family: str | None = None, size: int = 512,
                 first_seed: int = 0) -> dict[str, Any]:
    """Write ``count`` scenes of seeds ``first_seed, first_seed + 1, ...`` and the manifest into ``folder``.

    Parameters
    ----------
    folder : path-like
        Created when missing; items of the same names are replaced.
    count : int
        Number of items (>= 1).
    family : str, optional
        A named scene family (:func:`hephaestos.simulation.families.family_scene`); default: the
        default scene of :func:`hephaestos.simulation.scenes.make_scene`.
    size : int
        Square image side (px).

    Returns
    -------
    dict
        The manifest as written.
    """
    from hephaestos.atomic import write_atomic
    from hephaestos.simulation.scenes import SceneSpec, make_scene, write_scene

    if count < 1:
        raise ValueError(f"--count {count}: a corpus has at least one item")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stem = family or "scene"
    items = []
    for seed in range(first_seed, first_seed + count):
        if family is not None:
            from hephaestos.simulation.families import family_scene

            scene = family_scene(family, seed, size=size)
        else:
            scene = make_scene(SceneSpec(width=size, height=size, seed=seed))
        name = f"{stem}-{seed:04d}"
        truth = write_scene(scene, folder / f"{name}.png", folder / f"{name}.truth.json")
        items.append({"name": name, "image": f"{name}.png", "truth": f"{name}.truth.json", "seed": seed,
                      "truth_lines": len(truth.lines)})
    manifest = {"format": "hephaestos-corpus", "version": 1, "kind": "lines", "family": family or "default",
                "size": size, "items": items}
    write_atomic(folder / CORPUS_MANIFEST, json.dumps(manifest, indent=2) + "\n")
    return manifest
