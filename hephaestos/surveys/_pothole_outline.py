"""A pothole crossed by a shadow, found whole by its own outline (issue 9).

The light of the shadows (``hephaestos.vision._shadow_light``) is read from
the ground beside a white, and where a shadow ends inside a white or merges
with the ground's dark patches beyond it the shaded part of the white is
read as ground: the white is found as its lit piece only, too small for the
model. The white's outline does not depend on the light: across it the
white is brighter than the ground next to it by the same contrast in the
light and in the shade. So a piece of a white beside a shadow is taken as
part of the model's image when

* the piece's outline in the light (away from any shadow's edge) is an arc
  of the ellipse the model makes there: its centre is fitted with the
  expected shape (axes and angle from the camera) held, and the fitted size
  is within the model's tolerance;
* along that whole ellipse, light or shade, the image just inside is
  brighter than just outside by a good part of the white's own contrast
  (most of the way round: where a shadow's edge crosses the outline the two
  sides lie in different light);
* the part of the ellipse the piece does not cover lies in shadow.

The ellipse then replaces the piece and the pieces inside it, as one blob.
"""

from __future__ import annotations

import cv2
import numpy as np

from hephaestos.domain_db.conics import expected_ellipse, locate_circle
from hephaestos.vision.blobs import Blobs, relabel
from hephaestos.vision._shadow_light import DEAD_ZONE, edge_reach

__all__ = ["complete_in_shadow"]

_ANGLES = 72  # samples round a hypothesised outline
_AROUND = 0.75  # fraction of them that must show the white's contrast
_MIN_COVER = 0.25  # the lit piece covers at least this much of the ellipse ...
_MAX_OUTSIDE = 0.1  # ... and lies inside it but for this fraction of its own area
_MIN_ARC = 12  # lit outline pixels needed to fit a centre


def complete_in_shadow(blobs: Blobs, match, camera, model) -> Blobs:
    """``blobs`` with each rejected piece of a shadowed white that passes the outline test redrawn as the whole ellipse.

    ``match`` is ``match_potholes(blobs, camera, model)``; returns ``blobs``
    itself when nothing changes (no shadow in view, or no piece passes).
    """
    factor = blobs.threshold.shadow
    if factor is None or not len(blobs):
        return blobs
    tol = model.size_tolerance
    with np.errstate(invalid="ignore"):
        candidate = (match.located & ~match.is_pothole & (match.area_ratio < 1.0 - tol)
                     & (match.area_ratio >= _MIN_COVER))
    if not candidate.any():
        return blobs
    image = blobs.threshold.ratio * factor  # the image over the smooth light alone: contrasts of the image's own
    change = _shadow_change(factor)
    threshold = _contrast_bar(blobs.threshold)
    if not np.isfinite(threshold):
        return blobs
    labels = blobs.labels.copy()
    done = np.zeros(len(blobs), bool)
    for i in np.flatnonzero(candidate)[np.argsort(-blobs.area[candidate])]:  # a few pieces per frame, largest first
        if done[i]:
            continue
        piece = labels == blobs.label[i]
        ellipse = _fitted_ellipse(piece, _away_from_edges(piece, change, factor, match.expected_major_px[i]),
                                  camera, model, blobs.centroid[i])
        if ellipse is None or not _holds(ellipse, labels == blobs.label[i], image, factor, threshold):
            continue
        inside = _inside(ellipse, blobs.centroid)
        done |= inside
        labels[np.isin(labels, blobs.label[inside])] = 0
        labels[_filled(ellipse, labels.shape)] = blobs.label[i]
    return relabel(blobs, labels) if done.any() else blobs


def _contrast_bar(chosen) -> float:
    """The contrast across a white's outline that counts: halfway from the ground's to the white's, in log.

    The white's own contrast is ``w / m`` (its level over the ground's); a
    read a few px either side of an outline on textured ground falls short
    of it now and then, so the bar is its geometric mean with 1, and at
    least three sigmas of the contrast of two reads of plain ground.
    """
    m, s = chosen.ground, chosen.spread
    return max(float(np.sqrt(chosen.bright_mode / m)), 1.0 + 3.0 * np.sqrt(2.0) * s / m)


def _shadow_change(factor: np.ndarray) -> np.ndarray:
    """How much the light changes within a shadow's edge reach of each pixel (0 away from shadows' edges)."""
    box = np.ones((2 * int(np.ceil(edge_reach(factor.shape))) + 1,) * 2, np.uint8)
    return cv2.dilate(factor, box) - cv2.erode(factor, box)


def _away_from_edges(piece: np.ndarray, change: np.ndarray, factor: np.ndarray, reach: float) -> np.ndarray:
    """Where the light is not at a shadow's edge near ``piece``: it changes by less than half the shadow's depth.

    Half the depth of the darkest shadow within ``reach`` of the piece: the
    false shade of a textured ground (its dips read as faint shadows) changes
    the light by less than a real shadow's edge does.
    """
    ys, xs = np.nonzero(piece)
    r = int(np.ceil(reach))
    window = factor[max(ys.min() - r, 0):ys.max() + r + 1, max(xs.min() - r, 0):xs.max() + r + 1]
    return change <= max(2.0 * DEAD_ZONE, 0.5 * (1.0 - float(window.min())))


def _fitted_ellipse(piece: np.ndarray, lit: np.ndarray, camera, model, start: np.ndarray):
    """The model's ellipse through the piece's outline away from shadows' edges: (centre, a, b, angle) or None."""
    outline = piece & ~(cv2.erode(piece.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0) & lit
    outline[[0, -1], :] = False  # the image's edge is no outline
    outline[:, [0, -1]] = False
    ys, xs = np.nonzero(outline)
    if len(xs) < _MIN_ARC:
        return None
    points = np.column_stack([xs, ys]).astype(float)
    shape = _expected(start, camera, model)
    if shape is None:
        return None
    centre = _voted_centre(points, *shape)
    for _ in range(2):  # the expected shape where the centre is, then again where the fit put it
        shape = _expected(centre, camera, model)
        if shape is None:
            return None
        centre = _centre_of(points, centre, *shape)
        if centre is None:
            return None
    shape = _expected(centre, camera, model)
    return None if shape is None else (centre, *shape)


def _voted_centre(points: np.ndarray, a: float, b: float, angle: float) -> np.ndarray:
    """The centre most outline points agree on: each votes for every centre that puts it on the ellipse (Hough).

    The piece's outline is partly the white's and partly a shadow's edge or
    a trimmed end; only the white's arcs vote for one centre.
    """
    t = np.radians(angle)
    phi = np.linspace(0, 2 * np.pi, max(int(np.ceil(2 * np.pi * a)), 16), endpoint=False)  # about 1 px apart
    ring = np.column_stack([a * np.cos(phi) * np.cos(t) - b * np.sin(phi) * np.sin(t),
                            a * np.cos(phi) * np.sin(t) + b * np.sin(phi) * np.cos(t)])
    votes = (points[:, None, :] - ring[None, :, :]).reshape(-1, 2)
    lo = np.floor(votes.min(axis=0)).astype(int)
    cells = np.rint(votes - lo).astype(int)
    size = cells.max(axis=0) + 1
    acc = np.bincount(cells[:, 1] * size[0] + cells[:, 0], minlength=size[0] * size[1]).reshape(size[1], size[0])
    acc = cv2.GaussianBlur(acc.astype(np.float32), (0, 0), 1.0)
    y, x = np.unravel_index(int(np.argmax(acc)), acc.shape)
    return np.array([x, y], float) + lo


def _expected(centre, camera, model):
    """Semi-axes and angle of the model's image ellipse centred on ``centre`` (px), or None off the ground."""
    r, z = 0.5 * model.diameter_mm, model.plane_z_mm
    world = locate_circle(camera, np.asarray(centre, float)[None], r, z=z)
    if not np.isfinite(world).all():
        return None
    e = expected_ellipse(camera, world, r, z=z)
    if not e.in_front[0]:
        return None
    return float(e.ellipse.semi_major[0]), float(e.ellipse.semi_minor[0]), float(e.ellipse.angle[0])


def _centre_of(points: np.ndarray, start: np.ndarray, a: float, b: float, angle: float):
    """The centre of the ellipse (a, b, angle) through ``points``: Gauss-Newton from ``start``, or None.

    The residual of a point is its radius in the ellipse's own scale less 1
    (times ``b``: about px). Only the points within 2 px of the ellipse at
    ``start`` count (the white's arcs, not a shadow's edge or a trimmed
    end), then those within 2 px of the fit; it fails with fewer than
    ``_MIN_ARC`` of them.
    """
    t = np.radians(angle)
    rot = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    Q = rot @ np.diag([1.0 / a**2, 1.0 / b**2]) @ rot.T
    c = np.asarray(start, float)
    keep = _near(points, c, Q, b)
    for rounds in range(2):
        if keep.sum() < _MIN_ARC:
            return None
        for _ in range(8):  # Gauss-Newton on two unknowns converges in a few steps
            d = points[keep] - c
            qd = d @ Q
            rho = np.sqrt(np.maximum(np.einsum("ni,ni->n", d, qd), 1e-12))
            J = -qd / rho[:, None]
            step = np.linalg.lstsq(J, -(rho - 1.0), rcond=None)[0]
            c = c + step
            if np.hypot(*step) < 1e-3:
                break
        keep = _near(points, c, Q, b)
    return c if keep.sum() >= _MIN_ARC else None


def _near(points: np.ndarray, centre: np.ndarray, Q: np.ndarray, b: float) -> np.ndarray:
    """The points within 2 px of the ellipse ``(x - centre)' Q (x - centre) = 1`` of semi-minor axis ``b``."""
    d = points - centre
    return np.abs(np.sqrt(np.einsum("ni,ij,nj->n", d, Q, d)) - 1.0) * b <= 2.0


def _holds(ellipse, piece: np.ndarray, image: np.ndarray, factor: np.ndarray, threshold: float) -> bool:
    """The white's contrast most of the way round the ellipse, the piece inside it, the rest of it in shadow."""
    (cx, cy), a, b, angle = ellipse
    t = np.radians(angle)
    e1, e2 = np.array([np.cos(t), np.sin(t)]), np.array([-np.sin(t), np.cos(t)])
    phi = np.linspace(0, 2 * np.pi, _ANGLES, endpoint=False)
    step = max(2.0, 0.15 * b)  # px across the outline, beyond its blur and the fit's error
    ring = np.outer(a * np.cos(phi), e1) + np.outer(b * np.sin(phi), e2)  # (n, 2) offsets on the outline
    radial = ring / np.linalg.norm(ring, axis=1, keepdims=True)

    def read(offsets):
        xy = np.array([cx, cy]) + offsets
        return cv2.remap(image, xy[:, 0].astype(np.float32)[None], xy[:, 1].astype(np.float32)[None],
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)[0]

    with np.errstate(invalid="ignore", divide="ignore"):
        contrast = read(ring - step * radial) / read(ring + step * radial)
    if np.mean(contrast >= threshold) < _AROUND:
        return False
    filled = _filled(ellipse, piece.shape)
    area = piece.sum()
    if (piece & ~filled).sum() > _MAX_OUTSIDE * area:
        return False
    rest = filled & ~piece
    return bool(rest.any()) and float(np.mean(factor[rest])) < 1.0 - DEAD_ZONE


def _filled(ellipse, shape) -> np.ndarray:
    """The ellipse's pixels."""
    (cx, cy), a, b, angle = ellipse
    out = np.zeros(shape, np.uint8)
    k = 16  # cv2.ellipse's sub-pixel shift of 4 bits
    cv2.ellipse(out, (int(round(cx * k)), int(round(cy * k))), (int(round(a * k)), int(round(b * k))), angle,
                0, 360, 1, -1, cv2.LINE_8, 4)
    return out > 0


def _inside(ellipse, points: np.ndarray) -> np.ndarray:
    """Which points lie inside the ellipse."""
    (cx, cy), a, b, angle = ellipse
    t = np.radians(angle)
    d = np.asarray(points, float) - [cx, cy]
    u = d[:, 0] * np.cos(t) + d[:, 1] * np.sin(t)
    v = -d[:, 0] * np.sin(t) + d[:, 1] * np.cos(t)
    return (u / a) ** 2 + (v / b) ** 2 <= 1.0
