"""The 3-D seams DXF: measured seams (and lines) in millimetres, for CAD and the robot program generator.

Written by ``hephaestos hypotheses --dxf`` (the confirmed seam hypotheses of
one image, back-projected onto their planes) and ``hephaestos reconstruct
--dxf`` (the seams and the other lines measured in 3-D from an image
sequence). The layout, so that a CAD program shows it and a program reads it:

- Every item is a 3-D ``LINE`` in millimetres of the workpiece frame
  (``$INSUNITS`` 4, z up from the groundplate); ``$EXTMIN``/``$EXTMAX`` and
  the active viewport span the lines, so a CAD program opens on them (ezdxf
  leaves the extents at +-1e20, on which LibreOffice draws nothing).
- **Layers.** A seam is on the layer of its seam type (``SEAM-FILLET``,
  ``SEAM-BUTT``, ``SEAM-CORNER``, ...); a reconstructed line that is no seam
  is on the layer of its line class, :data:`LINE_LAYERS` (``LINES-MEASURED``).
  Lines not measurable in depth (along the camera's motion) have no 3-D
  position and are not drawn; the header property
  ``HEPHAESTOS_NOT_MEASURABLE`` counts them.
- **XDATA** of the registered application ``HEPHAESTOS`` on every line: the
  id (1071), the confidence (1040, only where known), and the strings
  (1000) ``class=seam|measured``, ``type=<seam type>``, ``seam=<code>``,
  ``parts=<code,code>``, ``workpiece=<code>``, ``sigma_mm=<mm>`` (the
  standard deviation of the line's position; empty when not known),
  ``degenerate=0|1`` (1: its depth is not determined by the views) and
  ``depth=views|face`` (where its depth comes from: the views of a sequence,
  or the model's face the seam lies on, onto which its image lines were
  back-projected; empty when not stated).
- The header property ``HEPHAESTOS_CONTENT`` is ``seams3d``: what the file is,
  so that ``hephaestos db import`` (which reads workpiece drawings) can say so.

:func:`load_seams_dxf` reads the lines back (also files written before
``class``, ``type``, ``sigma_mm``, ``degenerate`` and ``depth`` were added).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from hephaestos.formats.dxf import _DXF_VERSION, APPID, DXFError, _read, _write_audited
from hephaestos.models import Hypothesis

__all__ = ["DxfSeam", "SEAM_COLOURS", "LINE_LAYERS", "CONTENT", "save_seams_dxf", "save_lines3d_dxf",
           "load_seams_dxf", "seams_dxf_summary"]

#: AutoCAD colour index of the seam layers by seam type (others: 7, white on black, black on white).
SEAM_COLOURS = {"fillet": 3, "butt": 5, "corner": 6}
#: Layer of each class of reconstructed line that is no seam, and its colour (8: grey).
LINE_LAYERS = {"measured": ("LINES-MEASURED", 8)}
#: Value of the header property ``HEPHAESTOS_CONTENT`` of a seams DXF.
CONTENT = "seams3d"
_CONTENT_VAR = "HEPHAESTOS_CONTENT"
_NOT_MEASURABLE_VAR = "HEPHAESTOS_NOT_MEASURABLE"


@dataclass(frozen=True)
class DxfSeam:
    """One line of a seams DXF (coordinates in mm).

    Attributes
    ----------
    id : int
        Hypothesis id (seams of ``hypotheses``), or the reconstructed line's number.
    kind : str
        Seam type (``fillet``, ...); empty for a line that is no seam.
    seam : str or None
        Seam code in the workpiece model.
    parts : list of str
        Part codes the seam joins.
    workpiece : str or None
    confidence : float
        In [0, 1]; NaN when not known.
    start, end : tuple of 3 floats
    sigma_mm : float
        Standard deviation of the line's position (mm); NaN when not known.
    degenerate : bool
        True when the views do not determine the line's depth.
    depth : str
        Where its depth comes from: ``views`` (a sequence's planes), ``face`` (the model's face it lies on);
        empty when not stated.
    line_class : str
        ``seam``, or a key of :data:`LINE_LAYERS`.
    """

    id: int
    kind: str
    seam: str | None
    parts: list[str]
    workpiece: str | None
    confidence: float
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    sigma_mm: float = math.nan
    degenerate: bool = False
    line_class: str = "seam"
    depth: str = ""

    @property
    def layer(self) -> str:
        """The layer the line is written on."""
        if self.line_class == "seam":
            return f"SEAM-{self.kind.upper()}"
        return LINE_LAYERS[self.line_class][0]


def _from_hypothesis(h: Hypothesis) -> DxfSeam:
    x1, y1, z1, x2, y2, z2 = (float(v) for v in h.world_segment_mm)
    sigma = h.measures.get("sigma_mm")
    # a hypothesis' world segment is back-projected onto the seam's face unless a sequence's views measured it
    on_face = h.measures.get("on_face", 1.0)
    return DxfSeam(id=h.id, kind=h.kind, seam=h.seam, parts=list(h.parts), workpiece=h.workpiece,
                   confidence=float(h.confidence), start=(x1, y1, z1), end=(x2, y2, z2),
                   sigma_mm=math.nan if sigma is None else float(sigma), depth="face" if on_face else "views")


def save_seams_dxf(path: str | os.PathLike[str], hypotheses: list[Hypothesis], lines: Iterable[DxfSeam] = (),
                   *, not_measurable: int = 0) -> int:
    """Write the confirmed seam hypotheses (and ``lines``) as 3-D lines in mm; return how many seams were written.

    Hypotheses that are rejected, or have no world segment (potholes), are
    left out. ``lines`` are further lines (``line_class`` not ``seam``), e.g.
    the reconstructed lines that are no seam; ``not_measurable`` counts the
    lines left out for want of depth. Written whole or not at all, after
    ezdxf's audit.

    Raises
    ------
    DXFError
        For a line with a non-finite coordinate, an unknown line class, or an
        id that does not fit 32 bits (the message names the file and the line).
    """
    seams = [_from_hypothesis(h) for h in hypotheses if h.status == "confirmed" and h.world_segment_mm is not None]
    save_lines3d_dxf(path, seams + list(lines), not_measurable=not_measurable)
    return len(seams)


def save_lines3d_dxf(path: str | os.PathLike[str], items: list[DxfSeam], *, not_measurable: int = 0) -> None:
    """Write ``items`` as a seams DXF (the layout of this module's docstring)."""
    import ezdxf

    name = os.fspath(path)
    ends = _checked_ends(name, items)
    doc = ezdxf.new(_DXF_VERSION, setup=False)
    doc.header["$INSUNITS"] = 4  # millimetres
    doc.header.custom_vars.append(_CONTENT_VAR, CONTENT)
    doc.header.custom_vars.append(_NOT_MEASURABLE_VAR, str(int(not_measurable)))
    doc.appids.add(APPID)
    msp = doc.modelspace()
    for item in items:
        if item.layer not in doc.layers:
            colour = SEAM_COLOURS.get(item.kind, 7) if item.line_class == "seam" else LINE_LAYERS[item.line_class][1]
            doc.layers.add(item.layer, color=colour)
        entity = msp.add_line(item.start, item.end, dxfattribs={"layer": item.layer})
        entity.set_xdata(APPID, _xdata(item))
    _write_audited(doc, name, ends.reshape(-1, 3))


def _checked_ends(name: str, items: list[DxfSeam]) -> np.ndarray:
    """The (n, 2, 3) endpoints; DXFError naming the file and the first bad line."""
    ends = np.array([[item.start, item.end] for item in items], dtype=np.float64).reshape(-1, 2, 3)
    bad = ~np.isfinite(ends).all(axis=(1, 2))
    if bad.any():
        item = items[int(np.argmax(bad))]
        raise DXFError(f"{name}: line {item.id} (seam {item.seam!r}) has a non-finite endpoint")
    for item in items:
        if item.line_class != "seam" and item.line_class not in LINE_LAYERS:
            raise DXFError(f"{name}: line {item.id}: unknown line class {item.line_class!r}; "
                           f"classes: seam, {', '.join(LINE_LAYERS)}")
        if not -(2**31) <= item.id < 2**31:
            raise DXFError(f"{name}: line id {item.id} does not fit in 32 bits (DXF group code 1071)")
    return ends


def _xdata(item: DxfSeam) -> list[tuple[int, object]]:
    tags: list[tuple[int, object]] = [(1071, int(item.id))]
    if math.isfinite(item.confidence):
        tags.append((1040, float(item.confidence)))
    sigma = repr(float(item.sigma_mm)) if math.isfinite(item.sigma_mm) else ""
    return tags + [(1000, f"{key}={value}") for key, value in (
        ("class", item.line_class), ("type", item.kind), ("seam", item.seam or ""), ("parts", ",".join(item.parts)),
        ("workpiece", item.workpiece or ""), ("sigma_mm", sigma), ("degenerate", int(item.degenerate)),
        ("depth", item.depth))]


def load_seams_dxf(path: str | os.PathLike[str], *, other_lines: bool = False) -> list[DxfSeam]:
    """Read back the seams of a file written by :func:`save_seams_dxf`, in the file's order.

    Parameters
    ----------
    path : path-like
    other_lines : bool, optional
        Also the lines that are no seam (``LINES-MEASURED``).

    Raises
    ------
    DXFError
        When the file is missing or not DXF, or a LINE lacks the HEPHAESTOS
        seam data (the message names the file and the entity's handle).
    """
    name = os.fspath(path)
    lines = [_seam_of(name, entity) for entity in _read(name).modelspace().query("LINE")]
    return lines if other_lines else [line for line in lines if line.line_class == "seam"]


def _seam_of(name: str, entity) -> DxfSeam:
    if not entity.has_xdata(APPID):
        raise DXFError(f"{name}: LINE #{entity.dxf.handle} on layer {entity.dxf.layer} has no {APPID} data")
    tags = entity.get_xdata(APPID)
    ints = [v for c, v in tags if c == 1071]
    reals = [v for c, v in tags if c == 1040]
    strings = dict(v.split("=", 1) for c, v in tags if c == 1000 and "=" in v)
    if len(ints) != 1 or len(reals) > 1 or not {"seam", "parts", "workpiece"} <= strings.keys():
        raise DXFError(f"{name}: LINE #{entity.dxf.handle}: incomplete {APPID} seam data")
    line_class = strings.get("class", "seam")
    kind = strings.get("type", entity.dxf.layer.removeprefix("SEAM-").lower() if line_class == "seam" else "")
    try:
        sigma = float(strings["sigma_mm"]) if strings.get("sigma_mm") else math.nan
    except ValueError:
        raise DXFError(f"{name}: LINE #{entity.dxf.handle}: sigma_mm={strings['sigma_mm']!r} is not a number") from None
    return DxfSeam(
        id=int(ints[0]), kind=kind, seam=strings["seam"] or None,
        parts=[p for p in strings["parts"].split(",") if p], workpiece=strings["workpiece"] or None,
        confidence=float(reals[0]) if reals else math.nan, start=tuple(entity.dxf.start), end=tuple(entity.dxf.end),
        sigma_mm=sigma, degenerate=strings.get("degenerate", "0") == "1", line_class=line_class,
        depth=strings.get("depth", ""),
    )


def seams_dxf_summary(doc) -> str | None:
    """What a read seams DXF holds ("3 lines (seams F1, F2) of workpiece 'WP-STIFF'"); None for another DXF.

    A file is a seams DXF by its header property ``HEPHAESTOS_CONTENT``, or
    (files written before it) by LINEs on ``SEAM-`` layers that carry a
    HEPHAESTOS id and ``workpiece=``.
    """
    lines = list(doc.modelspace().query("LINE"))
    marked = dict(doc.header.custom_vars).get(_CONTENT_VAR) == CONTENT
    if not marked and not any(_looks_like_seam(e) for e in lines):
        return None
    seams, workpieces = [], set()
    for entity in lines:
        strings = _strings(entity)
        if strings.get("seam"):
            seams.append(strings["seam"])
        if strings.get("workpiece"):
            workpieces.add(strings["workpiece"])
    of = f" of workpiece {', '.join(repr(w) for w in sorted(workpieces))}" if workpieces else ""
    return f"{len(lines)} line{'s' * (len(lines) != 1)} (seams {', '.join(seams) or 'none'}){of}"


def _strings(entity) -> dict[str, str]:
    if not entity.has_xdata(APPID):
        return {}
    return dict(str(v).split("=", 1) for c, v in entity.get_xdata(APPID) if c == 1000 and "=" in str(v))


def _looks_like_seam(entity) -> bool:
    if not entity.dxf.layer.upper().startswith("SEAM-") or not entity.has_xdata(APPID):
        return False
    tags = entity.get_xdata(APPID)
    return any(c == 1071 for c, _ in tags) and "workpiece" in _strings(entity)
