"""The plane of the face a seam lies on, from the workpiece model (seed 000, 3.6: measuring on a known face).

A seam lies where two parts meet, so on faces of both: a fillet at a stiffener's
foot on the groundplate's top and on the stiffener's side, a butt seam on the top
faces of both plates. An image line of the seam is measured by intersecting its
rays with one of those planes; of the planes of the two parts' faces that hold
the whole seam path, :func:`seam_plane` takes one of the base part (groundplate,
plate or wall: the part the other is welded onto, the one less likely to be off
the model) unless the camera sees it more obliquely than about 75 degrees, and
of those the one the camera sees most face-on at the seam's middle, where a
pixel's error moves the point least (for a camera above a fillet's foot: the
groundplate's top).

Examples
--------
>>> from hephaestos.domain_db import bundled_fixture
>>> wp = next(w for w in bundled_fixture().workpieces if w.code == "WP-STIFF")
>>> plane = seam_plane(wp, "F1", [300.0, 200.0, 1000.0])
>>> plane.point.tolist(), plane.normal.tolist(), plane.part
([0.0, 295.0, 0.0], [0.0, 0.0, 1.0], 'G1')
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hephaestos.domain_db._mesh import _normal, _part_polygons
from hephaestos.domain_db.models import Workpiece

__all__ = ["SeamPlane", "seam_plane"]

_ON_PLANE_MM = 0.01  # a seam path point this close to a face's plane lies on it
_BASE_KINDS = ("groundplate", "plate", "wall")
_MIN_FACING = 0.25  # |cos| of the view ray to the normal: beyond about 75 degrees a base face is not preferred


@dataclass(frozen=True)
class SeamPlane:
    """The plane a seam is measured on.

    Attributes
    ----------
    point : (3,) ndarray
        The seam path's first point (on the plane), mm in the workpiece frame.
    normal : (3,) ndarray
        Unit normal, turned toward the camera.
    part : str
        The part whose face it is.
    path : (2, 3) ndarray
        The seam path's first and last points: the model seam measured against.
    """

    point: np.ndarray
    normal: np.ndarray
    part: str
    path: np.ndarray


def seam_plane(workpiece: Workpiece, seam: str, camera_centre) -> SeamPlane:
    """The plane of the face of ``seam`` that a camera at ``camera_centre`` sees most face-on.

    Parameters
    ----------
    workpiece : Workpiece
    seam : str
        Seam code of the workpiece.
    camera_centre : (3,) array_like
        Centre of projection, mm in the workpiece frame.

    Returns
    -------
    SeamPlane

    Raises
    ------
    KeyError
        ``seam`` is no seam of the workpiece.
    ValueError
        No face of the seam's parts holds its whole path (a path off the model), or the path
        is not straight (its points more than 0.01 mm off the line of its ends).
    """
    record = next((s for s in workpiece.seams if s.code == seam), None)
    if record is None:
        raise KeyError(f"workpiece {workpiece.code!r} has no seam {seam!r}")
    path = np.asarray(record.path, float)
    ends = path[[0, -1]]
    u = (ends[1] - ends[0]) / np.linalg.norm(ends[1] - ends[0])
    rel = path - ends[0]
    if np.abs(rel - np.outer(rel @ u, u)).max() > _ON_PLANE_MM:
        raise ValueError(f"seam {seam!r} of workpiece {workpiece.code!r}: its path is not straight; "
                         "only straight seams are measured on a plane")
    view = path.mean(axis=0) - np.asarray(camera_centre, float)
    view /= np.linalg.norm(view)
    best = None
    for code in record.parts:
        for poly in _part_polygons(workpiece.part(code)):
            n = _normal(poly)
            if np.abs((path - poly[0]) @ n).max() > _ON_PLANE_MM:
                continue
            facing = abs(float(n @ view))
            # a base part's face (groundplate, plate, wall) when it is not seen too obliquely: the part
            # welded onto it is the one more likely off the model; equally face-on (one plane): the face
            # the seam crosses, not one it borders, names the part
            base = workpiece.part(code).kind.value in _BASE_KINDS and facing >= _MIN_FACING
            rank = (base, round(facing, 9), _inside(poly, n, path.mean(axis=0)))
            if best is None or rank > best[0]:
                best = (rank, n if n @ view < 0 else -n, code)
    if best is None:
        raise ValueError(f"seam {seam!r} of workpiece {workpiece.code!r}: no face of parts "
                         f"{list(record.parts)} holds its path")
    return SeamPlane(point=path[0].copy(), normal=best[1], part=best[2], path=ends)


def _inside(poly: np.ndarray, normal: np.ndarray, point: np.ndarray) -> bool:
    """Whether ``point`` (on the plane of the convex ``poly``) lies inside it, off its sides."""
    sides = np.roll(poly, -1, axis=0) - poly
    turn = np.cross(sides, point - poly) @ normal
    lengths = np.linalg.norm(sides, axis=1)
    distance = turn / np.where(lengths > 0, lengths, 1.0)
    return bool((distance > _ON_PLANE_MM).all() or (distance < -_ON_PLANE_MM).all())
