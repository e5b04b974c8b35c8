"""Image gradient: the input of the sector image (seed 000, 6.5)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["Gradient", "as_grey", "compute_gradient"]

# cv2.Sobel's 3x3 kernel is [1 2 1]^T x [-1 0 1]; dividing by 8 turns its
# response into a central difference in grey levels per pixel.
_SOBEL_SCALE = 1.0 / 8.0
_BELOW_360 = float(np.nextafter(np.float32(360.0), np.float32(0.0)))


@dataclass(frozen=True)
class Gradient:
    """Gradient images of one grey image, all of shape (H, W), float32.

    ``gx`` and ``gy`` are the derivatives of the grey value along +x and +y
    (grey levels per pixel), so ``(gx, gy)`` points toward the *brighter*
    side. ``orientation`` is in degrees in [0, 360), measured from +x toward
    +y (image axes: x right, y down) and points toward the *darker* side, as
    in seed 000, figure 6.8: it is the direction of ``(-gx, -gy)``.
    Pixels with zero gradient have ``magnitude == 0``.
    """

    gx: np.ndarray
    gy: np.ndarray
    magnitude: np.ndarray
    orientation: np.ndarray


def compute_gradient(grey: np.ndarray) -> Gradient:
    """Gradient of a preprocessed grey image (seed 000, 6.5, eq. 6.2).

    Parameters
    ----------
    grey : (H, W) ndarray
        Grey image, already stretched and filtered; converted to float32.

    Returns
    -------
    Gradient
        ``gx``, ``gy`` from 3x3 Sobel masks scaled by 1/8 (grey levels per
        pixel), ``magnitude = hypot(gx, gy)`` and ``orientation`` toward the
        darker side in degrees.

    Notes
    -----
    The thesis (after Burns, Hanson and Riseman) uses 2x2 difference masks,
    whose result sits between four pixels. The Sobel masks give the gradient
    at the pixel centre, matching the pixel coordinate convention, and smooth
    a little across the derivative. Border pixels use a reflected border.

    References
    ----------
    seed 000, 6.5 (eq. 6.2, figure 6.8); J. B. Burns, A. R. Hanson,
    E. M. Riseman, "Extracting straight lines", IEEE PAMI 8(4), 1986.

    Examples
    --------
    >>> import numpy as np
    >>> ramp = np.tile(np.arange(8, dtype=np.float32), (5, 1))
    >>> g = compute_gradient(ramp)
    >>> float(g.gx[2, 3]), float(g.orientation[2, 3])
    (1.0, 180.0)
    """
    grey = as_grey(grey)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3, scale=_SOBEL_SCALE, borderType=cv2.BORDER_REFLECT_101)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3, scale=_SOBEL_SCALE, borderType=cv2.BORDER_REFLECT_101)
    magnitude = _magnitude(gx, gy)
    orientation = cv2.phase(-gx, -gy, angleInDegrees=True)
    # cv2.phase may return exactly 360.0 for angles a hair below it: make it 0.
    cv2.threshold(orientation, _BELOW_360, 0.0, cv2.THRESH_TOZERO_INV, dst=orientation)
    return Gradient(gx=gx, gy=gy, magnitude=magnitude, orientation=orientation)


def _magnitude(gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """``sqrt(gx^2 + gy^2)`` in float32, the same bits wherever the arrays lie in memory.

    Not ``cv2.magnitude``: OpenCV 5.1's vectorised loop rounds the last bit
    differently from its scalar head and tail, and where the head ends
    depends on the output buffer's address modulo 32 bytes, so two calls on
    the same gradient gave magnitudes differing in the last bit, and through
    the floor, the ridges and the fit weights different lines (measured: 8
    distinct results over 16 output alignments). numpy's multiply, add and
    sqrt are correctly rounded per element in every code path.
    """
    magnitude = np.multiply(gx, gx)
    magnitude += np.multiply(gy, gy)
    return np.sqrt(magnitude, out=magnitude)


def as_grey(grey: np.ndarray) -> np.ndarray:
    """``grey`` as a C-contiguous float32 (H, W) array.

    Raises
    ------
    ValueError
        When ``grey`` is not a numeric 2-D array of at least 3x3 pixels.
    """
    grey = np.asarray(grey)
    if grey.ndim != 2:
        raise ValueError(f"grey image must be 2-D (H, W), got shape {grey.shape}")
    if grey.shape[0] < 3 or grey.shape[1] < 3:
        raise ValueError(f"grey image must be at least 3x3 pixels, got shape {grey.shape}")
    if not (np.issubdtype(grey.dtype, np.floating) or np.issubdtype(grey.dtype, np.integer)):
        raise ValueError(f"grey image must be numeric, got dtype {grey.dtype}")
    return np.ascontiguousarray(grey, dtype=np.float32)
