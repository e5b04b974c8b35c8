"""Overlays of a calibration image: the corners found and where the calibrated camera puts them, as PNG.

Detected corners are green circles, reprojected ones red crosses, and a
yellow line from each detected corner points along its reprojection error
magnified ``magnify`` times (the errors of a good calibration are a tenth of
a pixel: drawn to scale they would not show). Small images are drawn
enlarged by a whole factor so that the markers stay apart; colours are BGR,
as OpenCV's.
"""

from __future__ import annotations

import os

import cv2
import numpy as np

from hephaestos.formats.png import write_png

__all__ = ["DETECTED_COLOUR", "REPROJECTED_COLOUR", "ERROR_COLOUR", "draw_corner_overlay", "save_corner_overlay"]

DETECTED_COLOUR = (0, 255, 0)
REPROJECTED_COLOUR = (0, 0, 255)
ERROR_COLOUR = (0, 255, 255)
_SHIFT = 4  # fractional bits of the drawn positions: sub-pixel markers
_MIN_SIDE = 640  # images with a longer side below this are enlarged


def draw_corner_overlay(grey: np.ndarray, detected: np.ndarray, reprojected: np.ndarray, *,
                        magnify: float = 20.0, scale: int | None = None) -> np.ndarray:
    """The grey image in colour with the detected and reprojected corners drawn over it.

    Parameters
    ----------
    grey : (H, W) ndarray
        Grey values in 8-bit units.
    detected, reprojected : (N, 2) ndarray
        Pixel positions (origin at the centre of the top-left pixel).
    magnify : float, optional
        How many times the error lines are drawn longer than the errors.
    scale : int, optional
        Enlargement of the image; default the smallest whole factor that makes
        its longer side at least 640 px.

    Returns
    -------
    (H scale, W scale, 3) ndarray of uint8
    """
    img = np.clip(np.rint(np.asarray(grey, float)), 0, 255).astype(np.uint8)
    if img.ndim != 2:
        raise ValueError(f"draw_corner_overlay: expected a grey (H, W) image, got shape {img.shape}")
    det = np.asarray(detected, float).reshape(-1, 2)
    rep = np.asarray(reprojected, float).reshape(-1, 2)
    if det.shape != rep.shape:
        raise ValueError(f"draw_corner_overlay: {len(det)} detected but {len(rep)} reprojected corners")
    k = scale or max(1, -(-_MIN_SIDE // max(img.shape)))
    canvas = cv2.cvtColor(cv2.resize(img, None, fx=k, fy=k, interpolation=cv2.INTER_NEAREST), cv2.COLOR_GRAY2BGR)

    def fixed(points: np.ndarray) -> np.ndarray:
        # Pixel centres at integer coordinates: the enlarged pixel (i, j) is centred at k i + (k - 1) / 2.
        return np.rint((points * k + (k - 1) / 2) * (1 << _SHIFT)).astype(np.int32)

    radius = max(3, 2 * k) << _SHIFT
    arm = max(3, 2 * k) << _SHIFT
    d, r = fixed(det), fixed(rep)
    tip = fixed(det + magnify * (rep - det))
    segments = np.stack([d, tip], axis=1)
    cv2.polylines(canvas, list(segments), False, ERROR_COLOUR, 1, cv2.LINE_AA, _SHIFT)
    for x, y in d:  # one marker per corner: a few hundred at most
        cv2.circle(canvas, (int(x), int(y)), radius, DETECTED_COLOUR, 1, cv2.LINE_AA, _SHIFT)
    crosses = np.concatenate([np.stack([r - [arm, 0], r + [arm, 0]], axis=1),
                              np.stack([r - [0, arm], r + [0, arm]], axis=1)])
    cv2.polylines(canvas, list(crosses), False, REPROJECTED_COLOUR, 1, cv2.LINE_AA, _SHIFT)
    return canvas


def save_corner_overlay(path: str | os.PathLike[str], grey: np.ndarray, detected: np.ndarray,
                        reprojected: np.ndarray, **options) -> np.ndarray:
    """Draw :func:`draw_corner_overlay` and write it as PNG, whole or not at all; returns the image written."""
    canvas = draw_corner_overlay(grey, detected, reprojected, **options)
    write_png(path, canvas)
    return canvas
