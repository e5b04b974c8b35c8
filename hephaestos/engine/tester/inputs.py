"""The input of a rule test case: the drawing (lines, a drawing file or an image), the scene, the item tables.

Lines written in the case become a :class:`~hephaestos.models.LineDrawing` whose size is
the scene's (else the lines' extent); a drawing file is read with
``hephaestos.formats.drawing.load_drawing``; an image is detected first
(``hephaestos.vision.pipeline.detect_image``). Expected lines and blobs become the
item tables of rules ``for: expected`` and ``for: blob``; a blob name a case leaves out is
unknown (NaN), as a missing attribute is.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from hephaestos.engine.items import BlobTable, ExpectedLines
from hephaestos.engine.language.targets import BLOB_NAMES
from hephaestos.engine.tester.spec import CaseSpec, ExpectedLineSpec
from hephaestos.models import Line, LineAttributes, LineDrawing, SceneContext

__all__ = ["CaseInput", "case_input"]


class CaseInput:
    """What one case runs on: ``drawing``, ``scene`` and ``items`` (target key -> item table)."""

    def __init__(self, drawing: LineDrawing, scene: SceneContext, items: dict[str, Any]):
        self.drawing, self.scene, self.items = drawing, scene, items


def _drawing(case: CaseSpec, base: Path) -> LineDrawing:
    if case.drawing is not None:
        from hephaestos.formats.drawing import load_drawing

        return load_drawing(base / case.drawing)
    if case.image is not None:
        from hephaestos.vision.pipeline import detect_image

        return detect_image(str(base / case.image)).to_drawing()
    lines = []
    for k, spec in enumerate(case.lines or [], start=1):
        x1, y1, x2, y2 = spec.at
        lines.append(Line(id=spec.id or k, x1=x1, y1=y1, x2=x2, y2=y2, attributes=LineAttributes(**(spec.model_extra or {}))))
    extent = max([max(ln.x1, ln.x2, ln.y1, ln.y2) for ln in lines] + [0.0])
    side = int(math.ceil(extent)) + 1
    width = int(case.scene.get("width") or side)
    height = int(case.scene.get("height") or side)
    return LineDrawing(width=width, height=height, lines=lines)


def _expected(rows: list[ExpectedLineSpec]) -> ExpectedLines:
    segments = np.array([r.at for r in rows], float).reshape(-1, 4)
    length = np.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1])
    seams = [r.seam for r in rows]
    per_seam = {s: float(length[[i for i, x in enumerate(seams) if x == s]].sum()) for s in set(seams) if s}

    def column(name):
        values = [getattr(r, name) for r in rows]
        return None if all(v is None for v in values) else np.array([np.nan if v is None else v for v in values], float)

    return ExpectedLines(
        segments=segments,
        parts=[",".join(r.parts) for r in rows],
        part_kind=[r.part_kind for r in rows],
        seam=seams,
        seam_type=[r.seam_type for r in rows],
        seam_parts=[tuple(r.parts) for r in rows],
        width_px=np.array([np.nan if r.width_px is None else r.width_px for r in rows], float),
        seam_length_px=np.array([per_seam[s] if s else length[i] for i, s in enumerate(seams)], float),
        plane_z_mm=np.zeros(len(rows)),
        part_offset_px=column("part_offset_px"),
        part_found=column("part_found"),
    )


def _blobs(rows: list[dict[str, Any]]) -> BlobTable:
    columns = {name: np.array([float(r.get(name, np.nan)) for r in rows], float) for name in BLOB_NAMES}
    return BlobTable(columns)


def case_input(case: CaseSpec, base: Path) -> CaseInput:
    """The drawing, scene and item tables of ``case``; file names are relative to ``base``.

    Raises
    ------
    OSError, ValueError
        An input file that cannot be read, or a scene field of the wrong type.
    """
    drawing = _drawing(case, base)
    scene = SceneContext(**{"width": drawing.width, "height": drawing.height, **case.scene})
    items: dict[str, Any] = {}
    if case.expected_lines:
        items["expected"] = _expected(case.expected_lines)
    if case.blobs:
        unknown = sorted({k for b in case.blobs for k in b} - set(BLOB_NAMES))
        if unknown:
            raise ValueError(f"unknown blob name(s) {', '.join(unknown)}: expected {', '.join(BLOB_NAMES)}")
        items["blob"] = _blobs(case.blobs)
    return CaseInput(drawing, scene, items)
