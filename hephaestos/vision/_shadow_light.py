"""The light inside shadows: where a smooth background is wrong, and by how much (seed 001's obstacle course).

One smooth surface (``_bright_threshold._background``) follows the sun's
light over the ground, not the step a shadow makes. A white crossed by the
shadow of a pole is then bright where it is lit and no brighter than the
ground where it is shaded, and is found cut in two. :func:`shadow_factor`
measures the light of the shadows relative to that surface, as a factor
``F`` (1 in the light, about the shadow's transmittance inside), so that
the background of the ratio image is the surface times ``F``. The notes of
:mod:`hephaestos.vision.blobs` ("Shadows") say how and why.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["DEAD_ZONE", "edge_reach", "shadow_factor"]

_WORK_SIDE = 256  # px: the light is measured at about this size (the image's shorter side)
_PRE_SMOOTH = 1.0  # working px: sensor noise and grain smoothed first
_LOCAL = 2.0  # working px: the ground's light is the Gaussian mean over this sigma ...
_MARGIN = 2  # ... leaving out the lit whites and this many px of blur around them
_KNOWN = 0.2  # where the ground weighs less than this in the mean (inside a white) it says nothing
_SHARP_SMOOTH = 2.0  # working px: the grain smoothed away before a dark region's edge is judged
_REACHES = (0.08, 0.15, 0.25)  # the light is read this far to both sides (fractions of the shorter side:
# the longest beyond half of any whole pothole's image, the shorter ones for a shadow that runs on not far) ...
_DIRECTIONS = 32  # ... in this many directions
_SAME = 0.85  # the two sides agree when the darker is at least this fraction of the lighter
DEAD_ZONE = 0.05  # a level within 5 % of the lit ground's is the ground's own texture, not a shadow ...
_SHARP = 0.02  # ... nor a darker region whose edge is softer than this (light per working px)
_MIN_SHADOW = 0.002  # ... or smaller than this fraction of the image


def _work_size(shape: tuple[int, int]) -> tuple[int, int]:
    h, w = shape
    s = min(1.0, _WORK_SIDE / min(h, w))
    return max(int(round(w * s)), 16), max(int(round(h * s)), 16)


def edge_reach(shape: tuple[int, int]) -> float:
    """How far (px of the image) a shadow's edge in the factor may lie from the true edge.

    The light is measured on the working image after two Gaussians
    (``_PRE_SMOOTH`` and ``_LOCAL``): a step there is spread over about two
    of their combined sigmas on either side, which the resize back to the
    image's size scales by its ratio of sides.
    """
    h, w = shape
    s = min(1.0, _WORK_SIDE / min(h, w))
    return 2.0 * float(np.hypot(_PRE_SMOOTH, _LOCAL)) / s


def _knee(g: np.ndarray, dead: float) -> np.ndarray:
    """``g`` below ``1 - 2 dead``, 1 above ``1 - dead``, linear between: texture's dips are left alone."""
    lo, hi = 1.0 - 2.0 * dead, 1.0 - dead
    return np.where(g <= lo, g, np.minimum(1.0, lo + (g - lo) * (1.0 - lo) / (hi - lo))).astype(np.float32)


def _across(light: np.ndarray, reaches, shadows: np.ndarray) -> np.ndarray:
    """The light a shadow's continuation gives each pixel: the least, over directions, of the two sides' light.

    For each direction and reach the light that far to either side of a
    pixel is read (no farther than the image's edge along that line); the
    lighter of the two counts, and only where the two agree (the same shadow
    on both sides). Inside a white that a shadow crosses, along the shadow's
    edge both sides lie in the shadow's own ground, so the white gets the
    shadow's light; a lit pixel has a lit side in every direction (a
    straight shadow's edge is crossed once).

    Two sides agree when their light is about the same, or when both lie in
    the same shadow (``shadows``: the label of each sharp shadow, 0 outside
    them). A shadow's light read next to a white is not even: a shaded white
    is no brighter than the lit ground and counts in the ground's mean, which
    it lifts on the side it lies on, and a read in a penumbra is part lit.
    """
    h, w = light.shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    best = np.full(light.shape, np.inf, np.float32)
    for angle in np.arange(_DIRECTIONS) * (np.pi / _DIRECTIONS):  # a few dozen directions, whole-image reads
        c, s = np.float32(np.cos(angle)), np.float32(np.sin(angle))
        # Distance from each pixel to the image's edge along +(c, s) and along -(c, s).
        with np.errstate(divide="ignore", invalid="ignore"):
            tx_pos = np.where(c > 0, (w - 1 - xs) / c, np.where(c < 0, -xs / c, np.inf))
            ty_pos = np.where(s > 0, (h - 1 - ys) / s, np.where(s < 0, -ys / s, np.inf))
            tx_neg = np.where(c > 0, xs / c, np.where(c < 0, (xs - (w - 1)) / c, np.inf))
            ty_neg = np.where(s > 0, ys / s, np.where(s < 0, (ys - (h - 1)) / s, np.inf))
        room = (np.minimum(tx_pos, ty_pos), np.minimum(tx_neg, ty_neg))
        # Each side's light is the darkest of its reads at the reaches: the
        # shadow beyond a white may lie near on one side and far on the other.
        sides = [_darkest_read(light, shadows, xs, ys, c, s, [sign * np.minimum(r, limit) for r in reaches])
                 for sign, limit in zip((1.0, -1.0), room)]
        (a, la), (b, lb) = sides
        lighter, darker = np.maximum(a, b), np.minimum(a, b)
        agree = (darker >= _SAME * lighter) | ((la == lb) & (la > 0))
        best = np.minimum(best, np.where(agree, lighter, np.inf))
    return best


def _darkest_read(light, labels, xs, ys, c, s, offsets) -> tuple[np.ndarray, np.ndarray]:
    """The darkest of the reads of ``light`` at ``offsets`` along ``(c, s)``, and the shadow label there."""
    dark, where = None, None
    for t in offsets:
        read = cv2.remap(light, xs + t * c, ys + t * s, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        if dark is None:
            dark, where = read, t
        else:
            where = np.where(read < dark, t, where)
            dark = np.minimum(dark, read)
    # One nearest read of the labels, at the darkest read only.
    label = cv2.remap(labels, xs + where * c, ys + where * s, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
    return dark, label


def _sharp_shadows(g: np.ndarray, min_area: int) -> np.ndarray:
    """The dark regions of ``g`` whose edges are sharp (shadows), not soft (the texture's dips); labels, 0 elsewhere."""
    dark = (g < 1.0 - 2.0 * DEAD_ZONE).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(dark, connectivity=8)
    edge = (dark > 0) & (cv2.erode(dark, np.ones((3, 3), np.uint8)) == 0)
    slope = np.hypot(cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)) / 8.0
    lab = labels[edge]
    with np.errstate(invalid="ignore", divide="ignore"):
        sharpness = np.bincount(lab, slope[edge], n) / np.bincount(lab, minlength=n)
    keep = (sharpness >= _SHARP) & (stats[:, cv2.CC_STAT_AREA] >= min_area)
    keep[0] = False
    number = np.cumsum(keep).astype(np.uint16)  # the kept shadows numbered 1..K (a few dozen at most)
    return np.where(keep[labels], number[labels], 0).astype(np.uint16)


def shadow_factor(ratio: np.ndarray, lit_bright: np.ndarray, level,
                  ground: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """The light of the shadows in ``ratio`` relative to its lit ground: ``F`` (1 outside shadows), or None.

    Parameters
    ----------
    ratio : (M, N) ndarray of float32
        The grey image over its smooth background (lit ground near 1).
    lit_bright : (M, N) ndarray of bool
        Pixels bright over the smooth background alone (the whites in the
        light): left out of the ground's light.
    level : callable
        ``level(image) -> surface``: the robust smooth fit of the lit
        majority of an image (``_bright_threshold._background``).
    ground : (M, N) ndarray of bool, optional
        The pixels that see the ground. The sky above the horizon is darker
        than the ground, as flat and sharp-edged as a shadow, and a shadow
        near the horizon agrees with it across the ground between them;
        outside ``ground`` the light is neither read nor measured (1).

    Returns
    -------
    factor : (M, N) ndarray of float32
        The factor.
    shaded : (M, N) ndarray of bool
        The sharp shadows' own ground (dark regions with sharp edges, not
        the whites their light is carried into).
    None when no shadow is in view.
    """
    h, w = ratio.shape
    ws, hs = _work_size((h, w))
    side = min(ws, hs)
    small = cv2.resize(ratio, (ws, hs), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (0, 0), _PRE_SMOOTH, borderType=cv2.BORDER_REFLECT)
    # The ground's light near each pixel: a Gaussian mean over a few px of
    # the ground alone (the lit whites and their blur left out). Over so few
    # px it follows a shadow's edge and penumbra; being a mean, it follows
    # the texture's slow dips too, which only flattens them.
    white = cv2.resize(lit_bright.astype(np.uint8), (ws, hs), interpolation=cv2.INTER_NEAREST)
    seen = np.ones((hs, ws), bool) if ground is None else cv2.resize(
        np.asarray(ground, np.uint8), (ws, hs), interpolation=cv2.INTER_NEAREST) > 0
    ground = ((cv2.dilate(white, np.ones((2 * _MARGIN + 1, 2 * _MARGIN + 1), np.uint8)) == 0) & seen).astype(np.float32)
    num = cv2.GaussianBlur(small * ground, (0, 0), _LOCAL, borderType=cv2.BORDER_REFLECT)
    den = cv2.GaussianBlur(ground, (0, 0), _LOCAL, borderType=cv2.BORDER_REFLECT)
    known = den > _KNOWN
    local = np.where(known, num / np.maximum(den, 1e-6), float(np.median(small[ground > 0])) if ground.any() else 1.0)
    g = np.where(known, local / np.maximum(level(local.astype(np.float32)), 1e-6), 1.0).astype(np.float32)
    g[~seen] = 1.0  # no ground, no shadow: and no side for a shadow's continuation to agree with
    shade = _sharp_shadows(cv2.GaussianBlur(g, (0, 0), _SHARP_SMOOTH), int(_MIN_SHADOW * ws * hs))
    if not shade.any():
        return None
    # A white that a shadow crosses and that is not bright in the light
    # alone has the mean follow it; a shadow's edge runs on straight
    # through it, and the shadow's light is carried in along that edge.
    reaches = [r * side for r in _REACHES]
    g = np.minimum(g, _across(g, reaches, shade))
    near = cv2.dilate((shade > 0).astype(np.uint8), np.ones((3, 3), np.uint8), iterations=int(max(reaches))) > 0
    factor = np.where(near, _knee(g, DEAD_ZONE), 1.0).astype(np.float32)
    shaded = cv2.resize((shade > 0).astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST) > 0
    return cv2.resize(factor, (w, h), interpolation=cv2.INTER_LINEAR), shaded
