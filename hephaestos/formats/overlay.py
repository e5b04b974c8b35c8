"""Overlays: detected or judged lines drawn over the grey image, as PNG.

Colours follow seed 000, figure 7.6, which shows four probability classes
(P = 1.00, 0.75, 0.50, and 0.25 or 0.0 together). On paper the thesis tells
them apart by line pattern and on its screen by grey level (P = 1.0 white,
P = 0.0 black); over a grey photograph white and black lines vanish, so the
overlay uses colours instead, from "keep" to "reject" (BGR order, as OpenCV):

======  =================  ===============  ===========
class   probabilities      colour           BGR
======  =================  ===============  ===========
P100    p >= 0.875         green            (0, 255, 0)
P075    0.625 <= p < 0.875 yellow           (0, 255, 255)
P050    0.5 <= p < 0.625   orange           (0, 140, 255)
P025    0.125 <= p < 0.5   red              (0, 0, 255)
P000    p < 0.125, NaN     red              (0, 0, 255)
======  =================  ===============  ===========

The class bounds lie halfway between the thesis's values, except the bound
of P050, which is 0.5 itself: the thesis filters lines below 0.5, so every
line coloured orange or better survives the filter and every red one does
not. The table is :data:`hephaestos.probability.PROBABILITY_CLASSES`; the DXF
writer uses it for its layers.
"""

from __future__ import annotations

import os

import cv2
import numpy as np

from hephaestos.formats.png import write_png
from hephaestos.probability import PROBABILITY_CLASSES, ProbabilityClass, probability_class, probability_colours

__all__ = [
    "ProbabilityClass",
    "PROBABILITY_CLASSES",
    "DEFAULT_COLOUR",
    "probability_class",
    "probability_colours",
    "draw_overlay",
    "save_overlay",
]


#: Colour of lines drawn without probabilities (BGR): cyan, visible on grey steel.
DEFAULT_COLOUR = (255, 255, 0)
_SHIFT = 4  # fractional bits of the line endpoints: sub-pixel drawing


def _check_lines(lines: np.ndarray) -> np.ndarray:
    array = np.asarray(lines, dtype=np.float64)
    if array.size == 0:
        return array.reshape(0, 4)
    if array.ndim != 2 or array.shape[1] != 4:
        raise ValueError(f"lines must be an (n, 4) array of x1, y1, x2, y2, got shape {array.shape}")
    return array


def draw_overlay(
    grey: np.ndarray,
    lines: np.ndarray,
    colours: np.ndarray | None = None,
    *,
    probabilities: np.ndarray | None = None,
    thickness: int = 1,
    antialias: bool = False,
) -> np.ndarray:
    """Draw line segments over a grey image.

    Parameters
    ----------
    grey : (H, W) ndarray
        Grey image in 8-bit units (clipped to 0..255).
    lines : (n, 4) array_like
        Endpoints x1, y1, x2, y2 in pixels (origin at the top-left pixel's
        centre, as OpenCV draws), drawn with sub-pixel endpoints.
    colours : (n, 3) array_like of uint8, optional
        BGR colour of each line; default :data:`DEFAULT_COLOUR` for all.
    probabilities : (n,) array_like, optional
        Instead of ``colours``: colour by probability class
        (:func:`probability_colours`), the better classes drawn on top.
    thickness : int, optional
        Line thickness in pixels (default 1).
    antialias : bool, optional
        Anti-aliased lines (default False: the exact class colours, which
        blending with the grey would blur).

    Returns
    -------
    (H, W, 3) ndarray of uint8
        The BGR overlay.
    """
    image = np.asarray(grey)
    if image.ndim != 2:
        raise ValueError(f"grey must be an (H, W) image, got shape {image.shape}")
    ends = _check_lines(lines)
    n = len(ends)
    if probabilities is not None:
        if colours is not None:
            raise ValueError("give colours or probabilities, not both")
        rank = probability_class(probabilities)
        # Worst class first, so that the lines the rules keep are drawn on top.
        order = np.argsort(-rank, kind="stable")
        ends, colours = ends[order], probability_colours(np.asarray(probabilities)[order])
    elif colours is None:
        colours = np.tile(np.array(DEFAULT_COLOUR, np.uint8), (n, 1))
    colours = np.asarray(colours)
    if colours.shape != (n, 3):
        raise ValueError(f"colours must be an (n, 3) array for n={n} lines, got shape {colours.shape}")
    canvas = cv2.cvtColor(np.clip(image, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    if n == 0:
        return canvas
    line_type = cv2.LINE_AA if antialias else cv2.LINE_8
    fixed = np.round(ends * (1 << _SHIFT)).astype(np.int32).reshape(n, 2, 2)
    # One polylines call per colour, groups in order of first appearance.
    unique, first, inverse = np.unique(colours, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    for group in np.argsort(first):
        colour = tuple(int(c) for c in unique[group])
        cv2.polylines(canvas, fixed[inverse == group], False, colour, thickness, line_type, _SHIFT)
    return canvas


def save_overlay(
    path: str | os.PathLike[str],
    grey: np.ndarray,
    lines: np.ndarray,
    colours: np.ndarray | None = None,
    **options,
) -> np.ndarray:
    """Draw an overlay (see :func:`draw_overlay`) and write it as PNG, whole or not at all.

    Returns
    -------
    (H, W, 3) ndarray of uint8
        The image written.
    """
    canvas = draw_overlay(grey, lines, colours, **options)
    write_png(path, canvas)
    return canvas
