"""DXF output, readable back: 2-D line drawings (issue 3, item 9) and 3-D seams.

**Seams** (:func:`save_seams_dxf`, :func:`load_seams_dxf`): 3-D lines in
millimetres on a layer per seam type and per line class, with HEPHAESTOS
XDATA; the layout is in :mod:`hephaestos.formats.dxf_seams`.

**Line drawings**:

Each line becomes a DXF ``LINE`` entity in pixel units. CAD has y up, images
have y down, so the writer flips y: a pixel point ``(x, y)`` is written as
``(x, image_height - 1 - y)``, which puts the centre of the bottom-left pixel
at the CAD origin and shows the drawing upright; :func:`load_dxf` flips it
back (the image height is kept in the file's header as the custom property
``HEPHAESTOS_IMAGE_HEIGHT``, so the reader needs no argument).

With probabilities, every line goes to the layer of its probability class
(``P100``, ``P075``, ``P050``, ``P025``, ``P000``: the classes of
:data:`hephaestos.probability.PROBABILITY_CLASSES`, seed 000 figure 7.6),
so a CAD user can hide the classes the rules filter out; without, all lines go
to the layer ``LINES``. Each entity carries XDATA of the application
``HEPHAESTOS``: the line id (group code 1071, 32-bit integer) and, when known,
its probability (1040, a real). ezdxf's auditor runs before the file is
written; the file is written whole or not at all. Every file gets the
extents of its lines (``$EXTMIN``, ``$EXTMAX``) and an active viewport on
them: CAD programs open on the lines, and LibreOffice, which scales a DXF by
its extents, draws them (ezdxf's default extents, +-1e20, draw nothing).
"""

from __future__ import annotations

import io
import math
import os
from dataclasses import dataclass

import numpy as np

from hephaestos.atomic import write_atomic
from hephaestos.probability import PROBABILITY_CLASSES, probability_class
from hephaestos.models import LineDrawing

__all__ = [
    "DXFError", "DxfLines", "APPID", "LAYER_COLOURS", "save_dxf", "save_drawing_dxf", "load_dxf",
]  # and, looked up in hephaestos.formats.dxf_seams by __getattr__ below: DxfSeam, save_seams_dxf, load_seams_dxf

#: XDATA application name of the ids and probabilities.
APPID = "HEPHAESTOS"
#: Layer of the lines of a drawing without probabilities.
PLAIN_LAYER = "LINES"
#: AutoCAD colour index of each layer, close to the overlay colours (green,
#: yellow, orange, red, red; cyan for plain lines).
LAYER_COLOURS = {"P100": 3, "P075": 2, "P050": 30, "P025": 1, "P000": 1, PLAIN_LAYER: 4}
_HEIGHT_VAR = "HEPHAESTOS_IMAGE_HEIGHT"
_WIDTH_VAR = "HEPHAESTOS_IMAGE_WIDTH"
_DXF_VERSION = "R2010"


class DXFError(ValueError):
    """A DXF file that cannot be written or read back; the message names the file."""


@dataclass(frozen=True)
class DxfLines:
    """Lines read back from a DXF file written by :func:`save_dxf`.

    Attributes
    ----------
    endpoints : (n, 4) ndarray of float64
        x1, y1, x2, y2 in pixels (y down again).
    ids : (n,) ndarray of int64
    probabilities : (n,) ndarray of float64 or None
        NaN where a line has none; None when no line has one.
    layers : list of str
        Layer of each line.
    image_height : int
        The height used for the y flip.
    image_width : int or None
    """

    endpoints: np.ndarray
    ids: np.ndarray
    probabilities: np.ndarray | None
    layers: list[str]
    image_height: int
    image_width: int | None = None


def _check(path: str, lines: np.ndarray, ids: np.ndarray, probabilities: np.ndarray | None, image_height: int):
    """Validate the writer's arrays; DXFError naming the file and what is wrong."""
    ends = np.asarray(lines, dtype=np.float64)
    if ends.size == 0:
        ends = ends.reshape(0, 4)
    if ends.ndim != 2 or ends.shape[1] != 4:
        raise DXFError(f"{path}: lines must be an (n, 4) array of x1, y1, x2, y2, got shape {ends.shape}")
    if not np.isfinite(ends).all():
        raise DXFError(f"{path}: line {int(np.argmax(~np.isfinite(ends).all(axis=1)))} has a non-finite endpoint")
    id_array = np.asarray(ids)
    if id_array.shape != (len(ends),) or not np.issubdtype(id_array.dtype, np.integer):
        raise DXFError(f"{path}: ids must be {len(ends)} integers, got shape {id_array.shape} of {id_array.dtype}")
    if len(id_array) and (id_array.min() < -(2**31) or id_array.max() >= 2**31):
        raise DXFError(f"{path}: ids must fit in 32 bits (DXF group code 1071)")
    p = None
    if probabilities is not None:
        p = np.asarray(probabilities, dtype=np.float64)
        if p.shape != (len(ends),):
            raise DXFError(f"{path}: probabilities must be {len(ends)} numbers, got shape {p.shape}")
    if int(image_height) != image_height or image_height < 1:
        raise DXFError(f"{path}: image_height must be a positive integer, got {image_height!r}")
    return ends, id_array.astype(np.int64), p


def save_dxf(
    path: str | os.PathLike[str],
    lines: np.ndarray,
    ids: np.ndarray,
    probabilities: np.ndarray | None = None,
    *,
    image_height: int,
    image_width: int | None = None,
) -> None:
    """Write lines as a 2-D DXF drawing in pixel units.

    Parameters
    ----------
    path : path-like
        Destination ``.dxf`` file.
    lines : (n, 4) array_like
        x1, y1, x2, y2 in pixels (image axes, y down).
    ids : (n,) array_like of int
        Line ids, kept in each entity's XDATA.
    probabilities : (n,) array_like of float, optional
        Probability of each line: selects its layer and goes to its XDATA.
    image_height : int
        Image height in pixels, for the y flip ``Y = image_height - 1 - y``.
    image_width : int, optional
        Image width, kept in the header.

    Raises
    ------
    DXFError
        For bad input arrays or when ezdxf's auditor finds an error it
        cannot fix (the message names the file).
    OSError
        When the file cannot be written.

    References
    ----------
    seed 000, figure 7.6 (probability classes); issue 3, item 9.
    """
    import ezdxf  # heavy: only when DXF is written

    name = os.fspath(path)
    ends, id_array, p = _check(name, lines, ids, probabilities, image_height)
    doc = ezdxf.new(_DXF_VERSION, setup=False)
    doc.header["$INSUNITS"] = 0  # unitless: coordinates are pixels
    doc.header.custom_vars.append(_HEIGHT_VAR, str(int(image_height)))
    if image_width is not None:
        doc.header.custom_vars.append(_WIDTH_VAR, str(int(image_width)))
    doc.appids.add(APPID)
    if p is None:
        names = [PLAIN_LAYER]
        layer_of = np.zeros(len(ends), dtype=np.int64)
    else:
        names = [c.name for c in PROBABILITY_CLASSES]
        layer_of = probability_class(p)
    for layer in names:
        doc.layers.add(layer, color=LAYER_COLOURS[layer])
    flipped = ends.copy()
    flipped[:, [1, 3]] = (image_height - 1) - ends[:, [1, 3]]
    _add_lines(doc.modelspace(), flipped.tolist(), id_array.tolist(), None if p is None else p.tolist(),
               [names[k] for k in layer_of])
    _write_audited(doc, name, flipped.reshape(-1, 2))


def _write_audited(doc, name: str, points: np.ndarray) -> None:
    """Set the extents and view to ``points`` ((n, 3) or (n, 2)), run ezdxf's auditor, write whole or not at all."""
    _set_extents(doc, np.asarray(points, dtype=np.float64))
    auditor = doc.audit()
    if auditor.has_errors:
        problems = "; ".join(str(e.message) for e in auditor.errors[:5])
        raise DXFError(f"{name}: ezdxf's auditor found {len(auditor.errors)} errors: {problems}")
    stream = io.StringIO()
    doc.write(stream)
    write_atomic(name, stream.getvalue(), encoding="utf-8")


def _set_extents(doc, points: np.ndarray) -> None:
    """``$EXTMIN``/``$EXTMAX`` and the active viewport around ``points`` (with a margin); nothing for no points."""
    if len(points) == 0:
        return
    xyz = np.zeros((len(points), 3))
    xyz[:, : points.shape[1]] = points
    # A margin on every axis: LibreOffice refuses a file whose extents have no width or no height
    # (one straight seam), and a CAD program's "zoom extents" recomputes them anyway.
    margin = max(0.05 * float(np.ptp(xyz, axis=0).max()), 1.0)
    low, high = xyz.min(axis=0) - margin, xyz.max(axis=0) + margin
    msp = doc.modelspace()
    # ezdxf copies the model space's extents to the header when it writes, but skips an extent
    # at the origin (a zero vector is false): set both.
    msp.dxf.extmin, msp.dxf.extmax = tuple(low), tuple(high)
    doc.header["$EXTMIN"], doc.header["$EXTMAX"] = tuple(low), tuple(high)
    size = high - low
    doc.set_modelspace_vport(height=float(max(size[1], size[0] / 1.5, 1.0) * 1.1),
                             center=(float(low[0] + size[0] / 2), float(low[1] + size[1] / 2)))


def _add_lines(msp, ends: list, ids: list, probabilities: list | None, layers: list[str]) -> None:
    """Add one LINE entity per line (ezdxf has no bulk factory) with its XDATA."""
    for k, (x1, y1, x2, y2) in enumerate(ends):
        entity = msp.add_line((x1, y1), (x2, y2), dxfattribs={"layer": layers[k]})
        xdata = [(1071, ids[k])]
        if probabilities is not None and math.isfinite(probabilities[k]):
            xdata.append((1040, probabilities[k]))
        entity.set_xdata(APPID, xdata)


def save_drawing_dxf(
    path: str | os.PathLike[str], drawing: LineDrawing, probabilities: np.ndarray | None = None
) -> None:
    """Write a :class:`~hephaestos.models.LineDrawing` with :func:`save_dxf`.

    The drawing's ``height`` sets the y flip (a drawing of unknown size,
    height 0, is flipped about the largest y of its lines, rounded up).
    """
    ends = np.array([[ln.x1, ln.y1, ln.x2, ln.y2] for ln in drawing.lines], dtype=np.float64).reshape(-1, 4)
    ids = np.array([ln.id for ln in drawing.lines], dtype=np.int64)
    height = drawing.height or int(math.ceil(max(1.0, ends[:, [1, 3]].max(initial=0.0) + 1)))
    save_dxf(path, ends, ids, probabilities, image_height=height, image_width=drawing.width or None)


def load_dxf(path: str | os.PathLike[str], *, image_height: int | None = None) -> DxfLines:
    """Read back the lines of a DXF file written by :func:`save_dxf`.

    Parameters
    ----------
    path : path-like
        The DXF file.
    image_height : int, optional
        Height for the y flip; default the file's ``HEPHAESTOS_IMAGE_HEIGHT``.

    Returns
    -------
    DxfLines

    Raises
    ------
    DXFError
        When the file is missing, not DXF, has no image height, or holds a
        LINE without a HEPHAESTOS id (the message names the file and the
        entity's handle).
    """
    name = os.fspath(path)
    doc = _read(name)
    custom = dict(doc.header.custom_vars)
    height = image_height if image_height is not None else _int_var(name, custom, _HEIGHT_VAR)
    if height is None:
        raise DXFError(f"{name}: no {_HEIGHT_VAR} in the header; pass image_height to flip y back")
    ends, ids, probabilities, layers = [], [], [], []
    for entity in doc.modelspace().query("LINE"):
        if not entity.has_xdata(APPID):
            raise DXFError(f"{name}: LINE #{entity.dxf.handle} on layer {entity.dxf.layer} has no {APPID} id")
        tags = entity.get_xdata(APPID)
        line_ids = [value for code, value in tags if code == 1071]
        if len(line_ids) != 1:
            raise DXFError(f"{name}: LINE #{entity.dxf.handle}: expected one {APPID} id, found {len(line_ids)}")
        ids.append(line_ids[0])
        probabilities.append(next((value for code, value in tags if code == 1040), math.nan))
        start, end = entity.dxf.start, entity.dxf.end
        ends.append((start.x, start.y, end.x, end.y))
        layers.append(entity.dxf.layer)
    array = np.array(ends, dtype=np.float64).reshape(-1, 4)
    array[:, [1, 3]] = (height - 1) - array[:, [1, 3]]
    p = np.array(probabilities, dtype=np.float64)
    return DxfLines(
        endpoints=array,
        ids=np.array(ids, dtype=np.int64),
        probabilities=None if np.isnan(p).all() else p,
        layers=layers,
        image_height=int(height),
        image_width=_int_var(name, custom, _WIDTH_VAR),
    )


def _read(name: str):
    """The ezdxf document of ``name``; DXFError naming the file when it is missing or not DXF."""
    import ezdxf

    if not os.path.isfile(name):
        raise DXFError(f"{name}: no such DXF file")
    try:
        return ezdxf.readfile(name)
    except (OSError, ezdxf.DXFError) as exc:  # ezdxf raises IOError for a file that is not DXF
        raise DXFError(f"{name}: not a valid DXF file: {exc}") from None


def _int_var(name: str, custom: dict[str, str], var: str) -> int | None:
    if var not in custom:
        return None
    try:
        return int(custom[var])
    except ValueError:
        raise DXFError(f"{name}: header property {var} is {custom[var]!r}, not an integer") from None


_SEAMS_NAMES = ("DxfSeam", "SEAM_COLOURS", "load_seams_dxf", "save_seams_dxf")


def __getattr__(attribute: str):
    """The seams DXF's names, from :mod:`hephaestos.formats.dxf_seams` (which imports this module's writer).

    Looked up lazily, so that either module can be imported first.
    """
    if attribute in _SEAMS_NAMES:
        from hephaestos.formats import dxf_seams

        return getattr(dxf_seams, attribute)
    raise AttributeError(f"module {__name__!r} has no attribute {attribute!r}")
