"""The workpiece's seams matched to the 3-D lines a sequence survey measured (issue 11).

:func:`match_seams` gives each seam of the workpiece the measurable line
nearest it (a butt seam's gap, seen as two edges, measured as the line midway
between them, or as the centre line :func:`gap_centres` reconstructs from the
frames both edges were seen in); the result is a :class:`MeasuredSeam` per
seam: its measured position over the part of it that was observed, and its
deviation from the model in millimetres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hephaestos.domain_db.models import Workpiece
from hephaestos.geometry.lines3d import Line3D, reconstruct_line
from hephaestos.vision.tracking import Tracks

__all__ = ["MeasuredSeam", "match_seams", "gap_centres", "midway_segments"]


@dataclass(frozen=True)
class MeasuredSeam:
    """A seam of the workpiece as the sequence measured it.

    Attributes
    ----------
    seam : str
        Seam code.
    measured : bool
        Whether a measurable 3-D line was matched to it.
    endpoints : (2, 3) ndarray
        The measured seam: the matched 3-D line over the part of the model
        seam it was observed along (its points nearest the ends of that part,
        mm); NaN when not measured.
    deviation_mm : float
        Largest distance of the measured seam from the model's (mm).
    sigma_mm : float
        Standard deviation of the matched line's position (mm).
    track : int
        Row of the matched track in :attr:`hephaestos.surveys.sequence.SequenceSurvey.tracks`; -1 when none.
    face : str
        The part on whose face the seam was measured (:mod:`hephaestos.surveys.seams_on_faces`: its depth the
        model's); empty when measured by the planes' intersection alone.
    height_mm, sigma_height_mm : float
        Measured on a face: the line's height above the face that the frames' parallax gives, and its standard
        deviation; NaN otherwise.
    """

    seam: str
    measured: bool
    endpoints: np.ndarray = field(repr=False)
    deviation_mm: float
    sigma_mm: float
    track: int
    face: str = ""
    height_mm: float = np.nan
    sigma_height_mm: float = np.nan



def match_seams(workpiece: Workpiece, lines: list[Line3D], rows: np.ndarray, *, max_mm: float = 8.0,
                max_angle_deg: float = 5.0, centres: list[tuple[int, int, int, Line3D]] | None = None,
                pair_lines: list[Line3D] | None = None) -> list[MeasuredSeam]:
    """Each seam of ``workpiece`` with the measurable line nearest it, each line given to one seam at most.

    A line is a candidate for a seam when it runs within ``max_angle_deg`` of
    it, was observed along part of it, and lies within ``max_mm`` of it over
    the seam's extent; pairs are taken nearest first. A butt seam is a thin
    dark gap between two plates, seen as two edges, one on either side: two
    candidates on opposite sides of it are measured together, as the line
    midway between them, and so is each gap centre of ``centres`` (seam
    index, its two lines, the centre's own line: :func:`gap_centres`).
    Either edge alone is off by half the gap's width or more: a butt seam
    measured from one line has that half-width (the model's ``width_mm``,
    where given) in its sigma. The pairs are of ``pair_lines`` when given
    (one per line of ``lines``: the same tracks from all their views, the
    views one edge's neighbour crowds among them).
    """
    found = []  # (deviation, seam, lines, ends, sigma)
    for k, i, j, centre in centres or []:
        a, u, length = _seam_axis(workpiece.seams[k])
        span = _observed_span(centre, a, u, length, max_angle_deg)
        if span is not None:
            ends = _on_line(centre, span, a, u)
            found.append((_deviation(ends, a, u), k, (i, j), ends, float(centre.sigma)))
    for k, seam in enumerate(workpiece.seams):
        a, u, length = _seam_axis(seam)
        butt = seam.type.value == "butt"
        one_side = (seam.width_mm or 0.0) / 2 if butt else 0.0
        near = {}
        for i, ln in enumerate(lines):
            span = _observed_span(ln, a, u, length, max_angle_deg)
            if span is not None:
                near[i] = _on_line(ln, span, a, u)
                found.append((_deviation(near[i], a, u), k, (i,), near[i], float(np.hypot(ln.sigma, one_side))))
        if butt:
            both = lines if pair_lines is None else pair_lines
            near = {i: _on_line(ln, span, a, u) for i, ln in enumerate(both)
                    if (span := _observed_span(ln, a, u, length, max_angle_deg)) is not None}
            for i, j in _pairs_across(near, a, u):
                ends = _middle(both[i], both[j], near[i], near[j], a, u)
                found.append((_deviation(ends, a, u), k, (i, j), ends, float(np.hypot(both[i].sigma,
                                                                                     both[j].sigma) / 2)))
    found = [f for f in found if f[0] <= max_mm]
    taken_seam, taken_line, best = set(), set(), {}
    for dev, k, members, ends, sigma in sorted(found, key=lambda x: x[0]):
        if k not in taken_seam and taken_line.isdisjoint(members):
            taken_seam.add(k)
            taken_line.update(members)
            best[k] = (members[0], dev, ends, sigma)
    out = []
    for k, seam in enumerate(workpiece.seams):
        if k in best:
            i, dev, ends, sigma = best[k]
            out.append(MeasuredSeam(seam.code, True, ends, float(dev), sigma, int(rows[i])))
        else:
            out.append(MeasuredSeam(seam.code, False, np.full((2, 3), np.nan), np.nan, np.inf, -1))
    return out


def gap_centres(workpiece: Workpiece, lines: list[Line3D], rows: np.ndarray, tracks: Tracks, P: np.ndarray, *,
                min_frames: int = 4, robust: bool = True, max_mm: float = 8.0,
                max_angle_deg: float = 5.0) -> list[tuple[int, int, int, Line3D]]:
    """The centre lines of the butt seams' gaps, each reconstructed from the two tracks of the gap's edges.

    A gap a pixel or two wide images as two edges whose detected positions
    are pushed apart by the blur (each lies farther from the seam than the
    half-gap), symmetrically, so their mean is the centre. In each frame
    both edges were seen in, the image line midway between the two
    observations is an observation of the centre line (the edges lie at one
    depth, a few mm apart), and those are reconstructed as one track, with
    the same uncertainty and limit as any line. The edges' own lines need
    not be measurable: one may be too uncertain alone (seen in too few
    frames) while the centre, from the frames they share, is not; they are
    located for the pairing by their reconstruction without the limit.

    Returns
    -------
    list of (seam index, line i, line j, Line3D)
        For every pair of lines ``i``, ``j`` (indices into ``lines``) near a
        butt seam on opposite sides of it, seen together in at least
        ``min_frames`` frames.
    """
    butts = [k for k, s in enumerate(workpiece.seams) if s.type.value == "butt"]
    if not butts:
        return []
    located = [ln if ln.measurable else _unlimited(ln, tracks, t, P, robust) for ln, t in zip(lines, rows)]
    out = []
    for k in butts:
        a, u, length = _seam_axis(workpiece.seams[k])
        near = {}
        for i, ln in enumerate(located):
            span = _observed_span(ln, a, u, length, max_angle_deg)
            # Within reach of the seam given the line's own uncertainty (the centre must still be within max_mm).
            if span is not None and _deviation(ends := _on_line(ln, span, a, u), a, u) <= max_mm + 2 * ln.sigma:
                near[i] = ends
        for i, j in _pairs_across(near, a, u):
            shared = np.flatnonzero(tracks.observed[rows[i]] & tracks.observed[rows[j]])
            if len(shared) >= min_frames:
                centre = midway_segments(tracks.segments[rows[i], shared], tracks.segments[rows[j], shared])
                out.append((k, i, j, reconstruct_line(P[shared], centre, robust=robust)))
    return out


def _unlimited(ln: Line3D, tracks: Tracks, t: int, P: np.ndarray, robust: bool) -> Line3D:
    # A line reported not measured, again without the uncertainty limit: only to place it near a seam.
    fr = tracks.frames(t)
    return reconstruct_line(P[fr], tracks.segments[t, fr], robust=robust, max_relative_sigma=np.inf)


def midway_segments(sa: np.ndarray, sb: np.ndarray) -> np.ndarray:
    """(k, 4) the image line midway between two nearly parallel segments, row by row, over both's extent.

    The mean of the two lines' equations (unit normals, turned the same
    way): the points at equal distance from both, in the first segment's
    direction, between the extreme feet of the four endpoints on it.
    """
    sa, sb = np.asarray(sa, float).reshape(-1, 4), np.asarray(sb, float).reshape(-1, 4)
    ua = sa[:, 2:] - sa[:, :2]
    ua /= np.linalg.norm(ua, axis=1, keepdims=True)
    ub = sb[:, 2:] - sb[:, :2]
    ub /= np.linalg.norm(ub, axis=1, keepdims=True)
    ub *= np.where(np.einsum("ij,ij->i", ua, ub) < 0, -1.0, 1.0)[:, None]
    na, nb = np.stack([-ua[:, 1], ua[:, 0]], 1), np.stack([-ub[:, 1], ub[:, 0]], 1)
    n = na + nb
    c = (np.einsum("ij,ij->i", na, sa[:, :2]) + np.einsum("ij,ij->i", nb, sb[:, :2])) / np.linalg.norm(n, axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    u = np.stack([n[:, 1], -n[:, 0]], 1)
    u *= np.where(np.einsum("ij,ij->i", u, ua) < 0, -1.0, 1.0)[:, None]
    t = np.einsum("kpi,ki->kp", np.concatenate([sa, sb], axis=1).reshape(-1, 4, 2), u)
    foot = c[:, None] * n
    return np.concatenate([foot + t.min(axis=1)[:, None] * u, foot + t.max(axis=1)[:, None] * u], axis=1)


def _seam_axis(seam) -> tuple[np.ndarray, np.ndarray, float]:
    """A seam's first point, unit direction and length (a straight seam, as the bundled ones are; a polyline is
    taken end to end)."""
    path = np.asarray(seam.path, float)
    a, b = path[0], path[-1]
    length = float(np.linalg.norm(b - a))
    return a, (b - a) / length, length


def _observed_span(ln: Line3D, a: np.ndarray, u: np.ndarray, length: float,
                   max_angle_deg: float) -> tuple[float, float] | None:
    """The part (from, to; mm along ``u`` from ``a``) of a seam of ``length`` that a measurable line near its
    direction was seen along."""
    if not ln.measurable or np.degrees(np.arccos(min(1.0, abs(float(ln.direction @ u))))) > max_angle_deg:
        return None
    lo, hi = sorted(((ln.endpoints - a) @ u).tolist())
    if hi < 0 or lo > length:
        return None
    return max(lo, 0.0), min(hi, length)


def _on_line(ln: Line3D, span: tuple[float, float], a: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(2, 3) the points of ``ln`` nearest the seam's points at ``span``."""
    return np.stack([ln.point + ((a + t * u - ln.point) @ ln.direction) * ln.direction for t in span])


def _deviation(ends: np.ndarray, a: np.ndarray, u: np.ndarray) -> float:
    return max(_dist_to_line(e, a, u) for e in ends)


def _pairs_across(near: dict[int, np.ndarray], a: np.ndarray, u: np.ndarray) -> list[tuple[int, int]]:
    """Pairs of the lines near a seam that lie on opposite sides of it (their offsets from it point apart)."""
    offset = {i: (w := ends.mean(axis=0) - a) - (w @ u) * u for i, ends in near.items()}
    keys = sorted(near)
    return [(i, j) for n, i in enumerate(keys) for j in keys[n + 1:] if offset[i] @ offset[j] < 0]


def _middle(li: Line3D, lj: Line3D, ends_i: np.ndarray, ends_j: np.ndarray, a: np.ndarray,
            u: np.ndarray) -> np.ndarray:
    """(2, 3) the line midway between two lines, over the part of the seam both were seen along."""
    ti, tj = sorted(((ends_i - a) @ u).tolist()), sorted(((ends_j - a) @ u).tolist())
    span = (max(ti[0], tj[0]), min(ti[1], tj[1]))
    if span[0] >= span[1]:
        span = (min(ti[0], tj[0]), max(ti[1], tj[1]))  # seen along different parts: the middle over both
    return (_on_line(li, span, a, u) + _on_line(lj, span, a, u)) / 2


def _dist_to_line(p: np.ndarray, a: np.ndarray, u: np.ndarray) -> float:
    w = p - a
    return float(np.linalg.norm(w - (w @ u) * u))
