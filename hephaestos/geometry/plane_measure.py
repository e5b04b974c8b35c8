"""Single-image measurement on a known plane: image lines back-projected onto a face, with first-order uncertainty.

A line the rules attribute to a known face (the groundplate, a stiffener's top, a
wall) is measured from one image by intersecting the rays through its points with
that face's plane (seed 000, 3.6). For ideal (distortion-free) pixels the ray
through pixel ``p = (u, v)`` is ``C + s M [u, v, 1]`` with ``M = R^T K^-1``, and
its point on the plane ``n . X = n . Q`` is

    X(p) = C + d(p) (n . (Q - C)) / (n . d(p)),     d(p) = M [u, v, 1]^T,

whose Jacobian is ``dX/dp = (n . (Q - C)) / (n . d) (I - d n^T / (n . d)) M[:, :2]``
(a plane-to-image homography, differentiated). The uncertainty of a fitted image
line (:func:`line_endpoint_covariance`) is carried through that Jacobian to the
plane, exactly to first order; several lines of one seam are combined by weighted
(generalised) least squares in the plane (:func:`fit_plane_line`).

Everything is plain numpy on arrays; nothing here knows cameras or workpieces
as records.

Examples
--------
A camera 1000 mm above the plane ``z = 0``, looking straight down with ``f = 1000 px``:

>>> import numpy as np
>>> M = np.diag([1.0, -1.0, -1.0]) @ np.linalg.inv(np.diag([1000.0, 1000.0, 1.0]))
>>> X, J = plane_points_and_jacobians(M, [0, 0, 1000], [[100.0, 50.0]], [0, 0, 0], [0, 0, 1])
>>> X.round(6).tolist(), J[0].round(6).tolist()
([[100.0, -50.0, 0.0]], [[1.0, 0.0], [0.0, -1.0], [0.0, 0.0]])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "plane_points_and_jacobians",
    "line_endpoint_covariance",
    "fit_centroid",
    "plane_line_coordinates",
    "fit_plane_line",
    "PlaneLine",
]

_PARALLEL = 1e-12  # |n . d| below this: the ray runs along the plane


def plane_points_and_jacobians(M: np.ndarray, centre, pixels, plane_point,
                               plane_normal) -> tuple[np.ndarray, np.ndarray]:
    """Where the rays through ideal ``pixels`` meet a plane, and how those points move with the pixels.

    Parameters
    ----------
    M : (3, 3) array_like
        ``R^T K^-1``: homogeneous ideal pixel to world ray direction.
    centre : (3,) array_like
        Centre of projection ``C`` (mm).
    pixels : (N, 2) array_like
        Ideal pixels.
    plane_point, plane_normal : (3,) array_like
        A point ``Q`` of the plane and its normal (any length).

    Returns
    -------
    points : (N, 3) ndarray
        The intersections (mm); NaN where the ray is parallel to the plane or meets it behind the camera.
    jacobians : (N, 3, 2) ndarray
        ``dX / d(u, v)`` (mm per px) at each point; NaN with the point.
    """
    M = np.asarray(M, float)
    C = np.asarray(centre, float)
    n = np.asarray(plane_normal, float)
    n = n / np.linalg.norm(n)
    px = np.atleast_2d(np.asarray(pixels, float))
    d = np.concatenate([px, np.ones((len(px), 1))], axis=1) @ M.T
    nd = d @ n
    h = float(n @ (np.asarray(plane_point, float) - C))
    with np.errstate(divide="ignore", invalid="ignore"):
        s = h / nd
    bad = ~(np.abs(nd) > _PARALLEL) | ~(s > 0)
    s = np.where(bad, np.nan, s)
    points = C + s[:, None] * d
    # (I - d n^T / (n . d)) keeps the point on the plane as the ray turns
    with np.errstate(divide="ignore", invalid="ignore"):
        proj = np.eye(3)[None] - d[:, :, None] * n[None, None, :] / nd[:, None, None]
        jacobians = s[:, None, None] * proj @ M[:, :2]
    return points, jacobians


def line_endpoint_covariance(segment, sigma_slope: float, sigma_centre: float, mu: float, steep: bool,
                             ) -> tuple[np.ndarray, np.ndarray]:
    """The covariance of a fitted line's two endpoints across the line (px^2), and its unit normal.

    Parameters
    ----------
    segment : (4,) array_like
        ``x1, y1, x2, y2`` of the fitted line (px).
    sigma_slope : float
        Uncertainty of the slope ``a`` of the fit ``y = a x + b`` (``x = a y + b`` when ``steep``;
        seed 000, eq. 6.11).
    sigma_centre : float
        Uncertainty of the dependent variable at the fit's centroid (px): ``sqrt(chi^2 / ((N - 2) S))``.
    mu : float
        The centroid's independent variable (its x, its y when ``steep``; px).
    steep : bool
        Whether the line was fitted as ``x = a y + b``.

    Returns
    -------
    cov : (2, 2) ndarray
        Covariance of the displacements of endpoints 1 and 2 along ``normal``.
    normal : (2,) ndarray
        Unit normal of the segment, ``(-dy, dx) / L``.

    Notes
    -----
    At the centroid the intercept and the slope of a least squares line are uncorrelated
    (Numerical Recipes, 15.2), so the dependent variable at ``t`` has variance
    ``sigma_centre^2 + (t - mu)^2 sigma_a^2``, and the values at two ``t`` the covariance
    ``sigma_centre^2 + (t1 - mu)(t2 - mu) sigma_a^2``; a displacement of the dependent
    variable is one across the line times ``sqrt(1 + a^2)``.

    Examples
    --------
    A horizontal line at y = 10 fitted from x = 0 to 100, its centroid at x = 50:

    >>> cov, normal = line_endpoint_covariance([0, 10, 100, 10], 0.001, 0.03, 50.0, False)
    >>> cov.round(6).tolist(), (normal + 0.0).tolist()
    ([[0.0034, -0.0016], [-0.0016, 0.0034]], [0.0, 1.0])
    """
    x1, y1, x2, y2 = (float(v) for v in segment)
    dx, dy = x2 - x1, y2 - y1
    length = float(np.hypot(dx, dy))
    if not length > 0:
        raise ValueError(f"line_endpoint_covariance: segment {list(segment)} has no length")
    if (dy if steep else dx) == 0:
        raise ValueError(f"line_endpoint_covariance: segment {list(segment)} cannot be fitted as "
                         f"{'x = a y + b' if steep else 'y = a x + b'}")
    t = np.array([y1, y2] if steep else [x1, x2]) - mu
    slope = dx / dy if steep else dy / dx
    cov = (sigma_centre ** 2 + np.outer(t, t) * sigma_slope ** 2) / (1.0 + slope * slope)
    return cov, np.array([-dy, dx]) / length


def fit_centroid(sigma_slope: float, sigma_intercept: float, sigma_centre: float, near: float) -> float | None:
    """The centroid ``mu`` of a least squares line from its uncertainties: a root of ``sigma_b^2 = sigma_c^2 + mu^2 sigma_a^2``.

    ``sigma_b`` is the intercept's uncertainty at the origin (seed 000, eq. 6.12), ``sigma_c`` the
    dependent variable's at the centroid; of the two roots, the one nearer ``near``. None when
    they do not fit together (``sigma_b < sigma_c``, or no slope uncertainty).

    >>> fit_centroid(0.001, float(np.hypot(0.03, 0.05)), 0.03, 40.0)
    50.0
    """
    if not (sigma_slope > 0) or not (sigma_intercept >= sigma_centre):
        return None
    root = float(np.sqrt(sigma_intercept ** 2 - sigma_centre ** 2) / sigma_slope)
    return root if abs(root - near) <= abs(-root - near) else -root


@dataclass(frozen=True)
class PlaneLine:
    """A line measured on a plane against a reference line on it (mm, degrees).

    Attributes
    ----------
    endpoints : (2, 3) ndarray
        The measured line between the extreme measured points along the reference (mm).
    offset : float
        Signed distance of the measured line from the reference at the middle of ``endpoints``
        (mm), toward ``across``.
    angle_deg : float
        Angle of the measured line to the reference, positive turning from ``along`` toward ``across``.
    sigma_offset, sigma_angle_deg : float
        Their first-order standard deviations.
    sigma_endpoints : (2,) ndarray
        Standard deviation of each endpoint across the reference (mm).
    along, across : (3,) ndarray
        The reference's unit direction, and the unit direction in the plane across it (``normal x along``).
    line : (2,) ndarray
        ``c, theta``: the measured line is ``w = c + theta t`` in that frame (origin the reference's first point).
    """

    endpoints: np.ndarray
    offset: float
    angle_deg: float
    sigma_offset: float
    sigma_angle_deg: float
    sigma_endpoints: np.ndarray
    along: np.ndarray
    across: np.ndarray
    line: np.ndarray

    def offset_at(self, t) -> np.ndarray:
        """The measured line's distance across the reference at ``t`` along it (mm)."""
        return self.line[0] + self.line[1] * np.asarray(t, float)


def plane_line_coordinates(points: np.ndarray, jacobians: np.ndarray, normals: np.ndarray, reference,
                           plane_normal) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Measured plane points in the frame of a reference line: along ``t``, across ``w``, and ``g = dw / d(px)``.

    Parameters are those of :func:`fit_plane_line`. Returns ``t``, ``w``, ``g`` (each (L, 2):
    ``g`` in mm per px of the image line's displacement along its normal), and the unit
    directions ``along`` and ``across`` (``normal x along``) of the frame, whose origin is the
    reference's first point.
    """
    pts = np.asarray(points, float).reshape(-1, 2, 3)
    n = np.asarray(plane_normal, float)
    n = n / np.linalg.norm(n)
    ref = np.asarray(reference, float)
    along = ref[1] - ref[0]
    along = along - (along @ n) * n
    along /= np.linalg.norm(along)
    across = np.cross(n, along)
    rel = pts - ref[0]
    g = np.einsum("k,lekj,lj->le", across, np.asarray(jacobians, float).reshape(-1, 2, 3, 2),
                  np.asarray(normals, float).reshape(-1, 2))
    return rel @ along, rel @ across, g, along, across


def fit_plane_line(points: np.ndarray, jacobians: np.ndarray, normals: np.ndarray, covs: np.ndarray,
                   reference, plane_normal, sides=None) -> PlaneLine:
    """The line through measured plane points of one or more image lines, by weighted least squares.

    Parameters
    ----------
    points : (L, 2, 3) ndarray
        Both endpoints of each image line on the plane (:func:`plane_points_and_jacobians`).
    jacobians : (L, 2, 3, 2) ndarray
        Their ``dX / d(u, v)``.
    normals : (L, 2) ndarray
        Unit image normals of the lines.
    covs : (L, 2, 2) ndarray
        Covariances of the endpoints' displacements along those normals (px^2, :func:`line_endpoint_covariance`).
    reference : (2, 3) array_like
        Two points of the reference line (the model's seam), on the plane.
    plane_normal : (3,) array_like
    sides : (L,) array_like of int, optional
        -1, 0 or +1: the side of the reference each line lies on. When both -1 and +1 occur (the
        two edges of a bead or gap), the result is the mean of the two sides' fits (the lines of
        side 0 left out), not one fit pulled toward the side with the tighter lines.

    Returns
    -------
    PlaneLine

    Notes
    -----
    In the plane, a point is ``A + t along + w across`` with ``A`` the reference's first point.
    The measured line is ``w = c + theta t``, fitted to the endpoints' ``w`` with the inverse
    of their covariance ``g g^T * cov`` (``g = across . J normal``, mm per px across the line),
    so that ``(c, theta)`` and its covariance ``(H^T W H)^-1`` are the generalised least
    squares estimate. Errors along the line move ``t``, which changes ``w`` only to second
    order for small angles, and are left out.
    """
    t, w, g, along, across = plane_line_coordinates(points, jacobians, normals, reference, plane_normal)
    cov_w = g[:, :, None] * np.asarray(covs, float).reshape(-1, 2, 2) * g[:, None, :]
    side = np.zeros(len(t), int) if sides is None else np.asarray(sides, int)
    if (side > 0).any() and (side < 0).any():
        fits = [_gls(t[side == k], w[side == k], cov_w[side == k]) for k in (-1, 1)]
        line, cov = 0.5 * (fits[0][0] + fits[1][0]), 0.25 * (fits[0][1] + fits[1][1])
        used = side != 0
    else:
        line, cov = _gls(t, w, cov_w)
        used = np.ones(len(t), bool)
    c, theta = line
    ref = np.asarray(reference, float)
    t_ends = np.array([t[used].min(), t[used].max()])
    ends = ref[0] + t_ends[:, None] * along + (c + theta * t_ends)[:, None] * across
    rows = np.stack([np.ones(2), t_ends], axis=1)
    sigma_ends = np.sqrt(np.einsum("ai,ij,aj->a", rows, cov, rows))
    middle = np.array([1.0, t_ends.mean()])
    return PlaneLine(
        endpoints=ends, offset=float(c + theta * t_ends.mean()), angle_deg=float(np.degrees(np.arctan(theta))),
        sigma_offset=float(np.sqrt(middle @ cov @ middle)),
        sigma_angle_deg=float(np.degrees(np.sqrt(cov[1, 1]) / (1.0 + theta * theta))),
        sigma_endpoints=sigma_ends, along=along, across=across, line=np.array([c, theta]),
    )


def _gls(t: np.ndarray, w: np.ndarray, cov_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(c, theta)`` of ``w = c + theta t`` and its covariance, each line's two endpoints with their covariance."""
    weights = np.linalg.inv(cov_w)  # (L, 2, 2)
    H = np.stack([np.ones_like(t), t], axis=-1)  # (L, 2, 2): rows [1, t] per endpoint
    cov = np.linalg.inv(np.einsum("lai,lab,lbj->ij", H, weights, H))
    return cov @ np.einsum("lai,lab,lb->i", H, weights, w), cov
