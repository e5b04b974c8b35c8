"""The model's ellipse fitted to a piece's outline: the shape the camera's, the centre voted, then least squares.

A piece of a white (a shadow's lit part, a blob with a lane line's stub) is
bounded partly by the white's own outline and partly by a shadow's edge, a
lane line or a trimmed end. The model's image where the white lies has a
known shape (:func:`_expected`); only its centre is unknown. The outline
points vote for it (:func:`_voted_centre`, a Hough accumulator: only the
white's arcs agree) and Gauss-Newton refines it on the points near the
voted ellipse (:func:`_centre_of`), with the centre's standard error, so
that the caller can tell a short arc that fixes the centre from one that
does not. Used by :mod:`hephaestos.surveys._pothole_outline`.
"""

from __future__ import annotations

import cv2
import numpy as np

from hephaestos.domain_db.conics import expected_ellipse, locate_circle

__all__ = ["fitted_ellipse", "outline_of"]

MIN_ARC = 12  # outline pixels needed to fit a centre


def outline_of(piece: np.ndarray) -> np.ndarray:
    """The pixels of the (bool) mask ``piece`` that have a 3x3 neighbour outside it: its own boundary."""
    return piece & ~(cv2.erode(piece.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)


def fitted_ellipse(outline: np.ndarray, lit: np.ndarray, camera, model, start: np.ndarray, offset=(0, 0),
                   widen: bool = True):
    """The model's ellipse through a piece's outline away from shadows' edges, and its centre's standard error.

    ``outline`` is the piece's (:func:`outline_of`). It and ``lit`` may be a window of the image at ``offset`` (x, y;
    the image's own edge rows and columns are no outline, and a window
    padded past the piece has none there). Returns ``((centre, a, b,
    angle), error)``: ``error`` (px) is the largest standard deviation of
    the fitted centre (:func:`_centre_of`); ``(None, inf)`` when no ellipse
    fits. With ``widen`` (default) the first fit's band grows by the
    change of the expected shape from ``start`` to the voted centre, when
    over a pixel.
    """
    none = (None, float("inf"))
    outline = outline & lit
    outline[[0, -1], :] = False  # the image's edge is no outline
    outline[:, [0, -1]] = False
    ys, xs = np.nonzero(outline)
    if len(xs) < MIN_ARC:
        return none
    points = np.column_stack([xs + offset[0], ys + offset[1]]).astype(float)
    shape = _expected(start, camera, model)
    if shape is None:
        return none
    centre, error = _voted_centre(points, *shape), float("inf")
    # Near the camera the model's image grows fast toward the bottom of the view: a piece's centroid, half a
    # white away from its centre, gives axes several px short (seed 5041, frame 26, 640x480, 6 ft: b 42.7
    # px for 49.9) and the vote falls as far off. The first fit then starts from points within that much
    # more than its 2 px of the ellipse (a second vote would cost as much as the first).
    band = 2.0
    for _ in range(2):  # the expected shape where the centre is, then again where the fit put it
        again = _expected(centre, camera, model)
        if again is None:
            return none
        change = max(abs(again[0] - shape[0]), abs(again[1] - shape[1]))
        band, shape = band + (change if widen and change > 1.0 else 0.0), again  # within half the band: as it was
        centre, error = _centre_of(points, centre, *shape, band=band)
        if centre is None:
            return none
        band = 2.0
    shape = _expected(centre, camera, model)
    return none if shape is None else ((centre, *shape), error)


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
    # The votes' extent from the points' and the ring's (the same differences, without a pass over the votes).
    lo = np.floor(points.min(axis=0) - ring.max(axis=0)).astype(int)
    cells = np.rint(votes - lo).astype(int)
    size = np.rint(points.max(axis=0) - ring.min(axis=0) - lo).astype(int) + 1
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


def _centre_of(points: np.ndarray, start: np.ndarray, a: float, b: float, angle: float, band: float = 2.0):
    """The centre of the ellipse (a, b, angle) through ``points``, Gauss-Newton from ``start``, and its error.

    The residual of a point is its radius in the ellipse's own scale less 1
    (times ``b``: about px). Only the points within 2 px of the ellipse at
    ``start`` count (the white's arcs, not a shadow's edge or a trimmed
    end), then those within 2 px of the fit; it fails, ``(None, inf)``,
    with fewer than ``MIN_ARC`` of them. The error is the largest standard
    deviation of the centre, from the normal equations and the residuals'
    own spread (at least a pixel grid's, 1/sqrt(12) px): a short arc fixes
    the centre along its normal but hardly along its chord.
    """
    t = np.radians(angle)
    rot = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    Q = rot @ np.diag([1.0 / a**2, 1.0 / b**2]) @ rot.T
    c = np.asarray(start, float)
    keep = _near(points, c, Q, b, band)
    for rounds in range(2):
        if keep.sum() < MIN_ARC:
            return None, float("inf")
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
    if keep.sum() < MIN_ARC:
        return None, float("inf")
    d = points[keep] - c
    qd = d @ Q
    rho = np.sqrt(np.maximum(np.einsum("ni,ni->n", d, qd), 1e-12))
    J = b * qd / rho[:, None]  # px of residual per px of centre
    sigma2 = max(float(np.sum((b * (rho - 1.0)) ** 2)) / max(len(rho) - 2, 1), 1.0 / 12.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        cov = sigma2 * np.linalg.pinv(J.T @ J)
    return c, float(np.sqrt(max(np.linalg.eigvalsh(cov).max(), 0.0)))


def _near(points: np.ndarray, centre: np.ndarray, Q: np.ndarray, b: float, band: float = 2.0) -> np.ndarray:
    """The points within ``band`` px of the ellipse ``(x - centre)' Q (x - centre) = 1`` of semi-minor axis ``b``."""
    d = points - centre
    return np.abs(np.sqrt(np.einsum("ni,ij,nj->n", d, Q, d)) - 1.0) * b <= band
