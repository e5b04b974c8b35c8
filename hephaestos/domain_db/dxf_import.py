"""A workpiece from a DXF drawing of its parts, and back (seed 000, 6.1: DXF is the survey's format).

The convention (data, so that a CAD operator can follow it):

- **Parts.** Every entity that belongs to a part is on the layer
  ``HPH-<kind>-<code>``, e.g. ``HPH-groundplate-G1`` or ``HPH-t_strut-T1``,
  where ``<kind>`` is one of ``groundplate plate stiffener t_strut l_strut
  bracket wall``. Instead (or to override the layer) an entity may carry
  XDATA of the application ``HEPHAESTOS`` with the strings ``part=<code>``
  and ``kind=<kind>``; ``description=<text>`` describes the part.
- **Geometry.** ``3DFACE`` entities and polyface ``POLYLINE`` meshes are the
  part's faces (planar, convex); ``LINE``, 3-D ``POLYLINE`` and
  ``LWPOLYLINE`` entities are its edges (lines that hide nothing).
- **Seams.** A ``LINE`` or ``POLYLINE`` on the layer
  ``HPH-seam-<type>-<code>`` (type ``fillet``, ``butt`` or ``corner``) is
  the path of a seam; its XDATA ``joins=<part>,<part>`` names the two parts
  and ``width=<mm>`` its width (XDATA ``seam=<code>`` and ``type=<type>``
  may replace the layer).
- **Units.** Coordinates are scaled to millimetres by the header variable
  ``$INSUNITS`` (0, unitless, is taken as millimetres); ``units=`` overrides it.
- **Blocks.** The entities of a block reference (``INSERT``) are read in
  world coordinates; those that do not name a part themselves belong to the
  part (or seam) that the INSERT names by its layer, its XDATA or its block
  attributes ``PART``, ``KIND`` (``SEAM``, ``TYPE``, ``JOINS``, ``DESCRIPTION``).
- Entities on other layers (dimensions, notes, a title block) are skipped
  and counted in the warnings.
- **Seams DXF.** The 3-D seams that ``hephaestos hypotheses --dxf`` and
  ``hephaestos reconstruct --dxf`` write (:mod:`hephaestos.formats.dxf_seams`)
  are measurements of a workpiece already in the database, not a workpiece:
  they have no parts, and taking them as the model's seams would replace the
  design with one survey's measurement. Such a file is refused, with a
  message that says what it holds and what is read here.

:func:`export_dxf` writes a workpiece in the same convention (a box becomes
its six 3DFACEs, a face of more than 4 vertices a fan of triangles), so a
DXF written by it reads back to parts with the same faces and edges.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import ValidationError

from hephaestos.atomic import write_atomic
from hephaestos.domain_db.fixtures import FixtureError, Problem
from hephaestos.domain_db.models import PartKind, SeamType, Workpiece
from hephaestos.formats.dxf_seams import seams_dxf_summary

__all__ = ["APPID", "DxfImportError", "DxfImport", "import_dxf", "export_dxf", "UNITS_MM", "MAX_BLOCK_ENTITIES"]

APPID = "HEPHAESTOS"
"""XDATA application name of the part and seam tags."""

UNITS_MM = {0: 1.0, 1: 25.4, 2: 304.8, 4: 1.0, 5: 10.0, 6: 1000.0, 14: 100.0}
"""Millimetres per drawing unit for the ``$INSUNITS`` codes we accept."""

MAX_BLOCK_ENTITIES = 10_000
"""Most entities read from the blocks that INSERTs reference, nested ones expanded (a workpiece has hundreds)."""

_UNIT_NAMES = {"mm": 4, "cm": 5, "m": 6, "in": 1, "ft": 2, "dm": 14}
_GEOMETRY_TYPES = frozenset({"LINE", "3DFACE", "LWPOLYLINE", "POLYLINE"})
_PART_LAYER = re.compile(r"^HPH-([a-z_]+)-(.+)$", re.IGNORECASE)
_SEAM_LAYER = re.compile(r"^HPH-seam-([a-z]+)-(.+)$", re.IGNORECASE)


class DxfImportError(FixtureError):
    """A DXF file does not describe a workpiece; ``problems`` names every entity at fault."""


@dataclass
class DxfImport:
    """The result of :func:`import_dxf`: the workpiece and what was skipped."""

    workpiece: Workpiece
    warnings: list[str] = field(default_factory=list)


@dataclass
class _PartAcc:
    kind: str
    description: str = ""
    faces: list = field(default_factory=list)
    edges: list = field(default_factory=list)


def import_dxf(path: str | os.PathLike[str], *, code: str | None = None, description: str = "",
               units: str | None = None) -> DxfImport:
    """Read the workpiece drawn in the DXF file ``path``.

    Parameters
    ----------
    path : path-like
    code : str, optional
        Workpiece code; default the file name without its suffix.
    description : str, optional
    units : {'mm', 'cm', 'm', 'in', 'ft', 'dm'}, optional
        Drawing unit; default from ``$INSUNITS``.

    Returns
    -------
    DxfImport

    Raises
    ------
    DxfImportError
        When the file is not DXF, or entities break the convention (each is
        named by type, handle and layer), or the parts and seams do not make
        a valid workpiece.
    """
    import ezdxf  # heavy; only the DXF commands need it

    path = Path(path)
    src = str(path)
    try:
        doc = ezdxf.readfile(path)
    except (OSError, ezdxf.DXFStructureError, UnicodeDecodeError) as exc:
        raise DxfImportError([Problem(src, 0, 0, "", f"not a readable DXF file: {exc}")]) from None
    except Exception as exc:
        raise _malformed(src, exc) from None
    try:
        _refuse_seams_dxf(doc, src)
        return _read_workpiece(doc, path, code, description, units)
    except DxfImportError:
        raise
    except Exception as exc:
        raise _malformed(src, exc) from None


def _malformed(src: str, exc: Exception) -> DxfImportError:
    """The file named, for whatever ezdxf raised on it.

    On a malformed file ezdxf raises a dozen kinds of exception besides its DXFStructureError
    (StopIteration on ``0\\nSECTION``, ValueError, IndexError, KeyError, OverflowError, its
    DXFValueError and DXFAttributeError, ...), from reading the file and from reading its
    entities lazily, so every one of them means: this is not a DXF file we can read.
    """
    detail = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    return DxfImportError([Problem(src, 0, 0, "", f"not a readable DXF file ({detail})")])


def _refuse_seams_dxf(doc, src: str) -> None:
    """DxfImportError when ``doc`` is a seams DXF (measured seams, no workpiece), saying so."""
    summary = seams_dxf_summary(doc)
    if summary is not None:
        raise DxfImportError([Problem(src, 0, 0, "", (
            f"a seams DXF (seams measured by `hephaestos hypotheses --dxf` or `reconstruct --dxf`: {summary}), "
            "not a workpiece drawing; `db import` reads a workpiece drawn with its parts on layers "
            "HPH-<kind>-<code> and its seams on layers HPH-seam-<type>-<code> (docs/domain_db.md). Measured "
            "seams are not stored as a workpiece; read them with hephaestos.formats.dxf.load_seams_dxf"))])


def _read_workpiece(doc, path: Path, code: str | None, description: str, units: str | None) -> DxfImport:
    """The workpiece of the read document ``doc`` (:func:`import_dxf` after reading the file)."""
    src = str(path)
    scale, problems = _scale(doc, units, src)
    parts: dict[str, _PartAcc] = {}
    seams: dict[str, dict] = {}
    warnings: list[str] = []
    skipped = 0
    for entity, parent in _entities(doc.modelspace(), src=src):
        where = f"{entity.dxftype()} #{entity.dxf.handle} on layer {entity.dxf.layer!r}"
        layer, tags = entity.dxf.layer, _xdata(entity)
        if parent is not None and _names_nothing(layer, tags):
            # An entity of a block takes its part from the INSERT: layer, XDATA or attributes;
            # a block's text or circles are its annotations, not its geometry.
            if entity.dxftype() not in _GEOMETRY_TYPES:
                skipped += 1
                continue
            layer, tags, where = parent[0], parent[1], f"{entity.dxftype()} in {parent[2]}"
        seam_key = _seam_of(layer, tags)
        part_key = None if seam_key else _part_of(layer, tags)
        if seam_key is None and part_key is None:
            skipped += 1
            continue
        try:
            geometry = _geometry(entity, scale)
        except ValueError as exc:
            problems.append(Problem(src, 0, 0, where, str(exc)))
            continue
        if seam_key is not None:
            _add_seam(seams, seam_key, tags, geometry, where, src, problems)
        else:
            _add_part(parts, part_key, tags, geometry, where, src, problems)
    if skipped:
        warnings.append(f"{src}: {skipped} entities that name no part or seam (other layers, annotations) were skipped")
    if not parts and not problems:
        problems.append(Problem(src, 0, 0, "", "no entity names a part (layer HPH-<kind>-<code> or XDATA part=)"))
    if problems:
        raise DxfImportError(problems)
    return DxfImport(_workpiece(parts, seams, code or path.stem, description, src), warnings)


def _entities(entities, parent=None, depth: int = 0, count: list[int] | None = None, src: str = ""):
    """Model-space entities, with the entities of block references expanded (in WCS) and their INSERT.

    At most :data:`MAX_BLOCK_ENTITIES` come from blocks: blocks that insert blocks multiply (ten
    INSERTs of a block of ten INSERTs, six deep, are a million entities), and ezdxf expands a few
    thousand a second.
    """
    count = [0] if count is None else count
    for entity in entities:
        count[0] += depth > 0
        if count[0] > MAX_BLOCK_ENTITIES:
            raise DxfImportError([Problem(src, 0, 0, "", f"block references (INSERT) expand to more than "
                                          f"{MAX_BLOCK_ENTITIES} entities")])
        if entity.dxftype() == "INSERT" and depth < 16:
            tags = {**_xdata(entity), **_attribs(entity)}
            mine = (entity.dxf.layer, tags, f"INSERT #{entity.dxf.handle} of block {entity.dxf.name!r}")
            inherited = parent if parent is not None and _names_nothing(entity.dxf.layer, tags) else mine
            yield from _entities(entity.virtual_entities(), inherited, depth + 1, count, src)
        else:
            yield entity, parent


def _attribs(insert) -> dict[str, str]:
    # Block attributes PART, KIND, SEAM, TYPE, JOINS, DESCRIPTION name what the block is.
    return {a.dxf.tag.strip().lower(): a.dxf.text.strip() for a in insert.attribs}


def _names_nothing(layer: str, tags: dict[str, str]) -> bool:
    return _seam_of(layer, tags) is None and _part_of(layer, tags) is None


def _scale(doc, units: str | None, src: str) -> tuple[float, list[Problem]]:
    if units is not None:
        if units not in _UNIT_NAMES:
            return 1.0, [Problem(src, 0, 0, "units", f"unknown unit {units!r}; use one of {sorted(_UNIT_NAMES)}")]
        return UNITS_MM[_UNIT_NAMES[units]], []
    code = int(doc.header.get("$INSUNITS", 0))
    if code not in UNITS_MM:
        return 1.0, [Problem(src, 0, 0, "$INSUNITS", f"unit code {code} is not supported; give units=")]
    return UNITS_MM[code], []


def _xdata(entity) -> dict[str, str]:
    if not entity.has_xdata(APPID):
        return {}
    out = {}
    for tag in entity.get_xdata(APPID):
        if tag.code == 1000 and "=" in str(tag.value):
            key, value = str(tag.value).split("=", 1)
            out[key.strip().lower()] = value.strip()
    return out


def _seam_of(layer: str, tags: dict[str, str]) -> tuple[str, str] | None:
    m = _SEAM_LAYER.match(layer)
    if "seam" in tags:
        return tags["seam"], tags.get("type", m.group(1).lower() if m else "")
    return (m.group(2), m.group(1).lower()) if m else None


def _part_of(layer: str, tags: dict[str, str]) -> tuple[str, str] | None:
    m = _PART_LAYER.match(layer)
    if "part" in tags:
        return tags["part"], tags.get("kind", m.group(1).lower() if m else "")
    return (m.group(2), m.group(1).lower()) if m else None


def _geometry(entity, scale: float) -> tuple[str, list]:
    """('face' or 'edge', list of polygons or polylines) of one entity, in mm."""
    kind = entity.dxftype()

    def mm(points) -> list:
        return [(float(p[0]) * scale, float(p[1]) * scale, float(p[2]) * scale) for p in points]

    if kind == "LINE":
        return "edge", [mm([entity.dxf.start, entity.dxf.end])]
    if kind == "3DFACE":
        return "face", [mm(entity.wcs_vertices())]
    if kind == "LWPOLYLINE":
        pts = mm(entity.vertices_in_wcs())
        return "edge", [pts + pts[:1] if entity.closed else pts]
    if kind == "POLYLINE":
        if entity.is_poly_face_mesh:
            from ezdxf.render import MeshBuilder

            mesh = MeshBuilder.from_polyface(entity)
            return "face", [mm([mesh.vertices[i] for i in face]) for face in mesh.faces]
        if entity.is_polygon_mesh:
            raise ValueError("polygon meshes are not read; draw the faces as 3DFACEs or a polyface mesh")
        pts = mm(entity.points_in_wcs())
        return "edge", [pts + pts[:1] if entity.is_closed else pts]
    raise ValueError(f"entity type {kind} is not read on part and seam layers (use LINE, POLYLINE, 3DFACE)")


def _add_part(parts, key, tags, geometry, where, src, problems) -> None:
    code, kind = key
    if kind not in PartKind.__members__:
        kinds = ", ".join(PartKind.__members__)
        problems.append(Problem(src, 0, 0, where, f"unknown part kind {kind!r}; kinds: {kinds}"))
        return
    acc = parts.setdefault(code, _PartAcc(kind=kind))
    if acc.kind != kind:
        message = f"part {code!r} was {acc.kind!r} on an earlier entity, here {kind!r}"
        problems.append(Problem(src, 0, 0, where, message))
        return
    acc.description = tags.get("description", acc.description)
    element, items = geometry
    (acc.faces if element == "face" else acc.edges).extend(items)


def _add_seam(seams, key, tags, geometry, where, src, problems) -> None:
    code, kind = key
    if kind not in SeamType.__members__:
        types = ", ".join(SeamType.__members__)
        problems.append(Problem(src, 0, 0, where, f"unknown seam type {kind!r}; types: {types}"))
        return
    joins = [p.strip() for p in tags.get("joins", "").split(",") if p.strip()]
    if len(joins) != 2:
        problems.append(Problem(src, 0, 0, where, f"seam {code!r} needs XDATA joins=<part>,<part> ({APPID})"))
        return
    element, items = geometry
    if element != "edge" or len(items) != 1:
        problems.append(Problem(src, 0, 0, where, f"seam {code!r} must be one LINE or POLYLINE"))
        return
    if code in seams:
        problems.append(Problem(src, 0, 0, where, f"seam {code!r} is drawn twice (first at {seams[code]['where']})"))
        return
    try:
        width = float(tags["width"]) if "width" in tags else None
    except ValueError:
        problems.append(Problem(src, 0, 0, where, f"seam {code!r}: width={tags['width']!r} is not a number (mm)"))
        return
    seams[code] = {"type": kind, "parts": joins, "path": items[0], "where": where, "width_mm": width,
                   "description": tags.get("description", "")}


def _workpiece(parts, seams, code, description, src) -> Workpiece:
    data = {
        "code": code,
        "description": description,
        "parts": [{"code": c, "kind": p.kind, "description": p.description, "faces": p.faces, "edges": p.edges}
                  for c, p in parts.items()],
        "seams": [{"code": c, "type": s["type"], "parts": s["parts"], "path": s["path"], "width_mm": s["width_mm"],
                   "description": s["description"]} for c, s in seams.items()],
    }
    try:
        return Workpiece.model_validate(data)
    except ValidationError as exc:
        raise DxfImportError([
            Problem(src, 0, 0, ".".join(str(x) for x in err["loc"]) or "workpiece", err["msg"]) for err in exc.errors()
        ]) from None


def export_dxf(workpiece: Workpiece, path: str | os.PathLike[str]) -> None:
    """Write ``workpiece`` as a DXF drawing in the convention of this module (mm), atomically."""
    import io

    import ezdxf
    from ezdxf import units

    from hephaestos.domain_db._mesh import _box_faces

    doc = ezdxf.new("R2010")
    doc.units = units.MM
    doc.appids.add(APPID)
    msp = doc.modelspace()
    for part in workpiece.parts:
        layer = f"HPH-{part.kind.value}-{part.code}"
        doc.layers.add(layer)
        tags = [(1000, f"part={part.code}"), (1000, f"kind={part.kind.value}")]
        if part.description:
            tags.append((1000, f"description={part.description}"))
        faces = [f for b in part.boxes for f in _box_faces(b.min, b.max)] + [list(f) for f in part.faces]
        for face in faces:
            _add_face(msp, face, layer, tags)
        for edge in part.edges:
            e = msp.add_line(edge[0], edge[1], dxfattribs={"layer": layer}) if len(edge) == 2 else \
                msp.add_polyline3d(edge, dxfattribs={"layer": layer})
            e.set_xdata(APPID, tags)
    for seam in workpiece.seams:
        layer = f"HPH-seam-{seam.type.value}-{seam.code}"
        doc.layers.add(layer)
        pts = list(seam.path)
        e = msp.add_line(pts[0], pts[1], dxfattribs={"layer": layer}) if len(pts) == 2 else \
            msp.add_polyline3d(pts, dxfattribs={"layer": layer})
        tags = [(1000, f"seam={seam.code}"), (1000, f"type={seam.type.value}"), (1000, f"joins={','.join(seam.parts)}")]
        if seam.width_mm is not None:
            tags.append((1000, f"width={seam.width_mm!r}"))
        if seam.description:
            tags.append((1000, f"description={seam.description}"))
        e.set_xdata(APPID, tags)
    buf = io.StringIO()
    doc.write(buf)
    write_atomic(path, buf.getvalue())


def _add_face(msp, face, layer, tags) -> None:
    # A 3DFACE (and a polyface record) holds at most 4 vertices: larger convex
    # polygons are written as a fan of triangles, which draw the same edges
    # (the fold lines between coplanar triangles of one part are not edges).
    pieces = [face] if len(face) <= 4 else [[face[0], face[i], face[i + 1]] for i in range(1, len(face) - 1)]
    for piece in pieces:
        msp.add_3dface(piece, dxfattribs={"layer": layer}).set_xdata(APPID, tags)
