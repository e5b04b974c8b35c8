"""The brightness threshold of a grey image, chosen from its histogram (seed 001, 2.2.1).

The first two steps of the blob analysis of `hephaestos.vision.blobs`, whose
notes describe them ("Illumination", "Threshold from the histogram"): the
image is divided by a smooth background (block medians fitted by a
least-median-of-squares plane, then a quadratic surface refitted robustly),
and the threshold lies midway between the ground's histogram peak and the
white level of the bright tail. `bright_threshold` returns it with the
ratio image it applies to.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

from hephaestos.vision._ratio_histogram import ground_mode, otsu
from hephaestos.vision._shadow_light import DEAD_ZONE, edge_reach, shadow_factor

_BLOCKS = 8  # background blocks per image side
_MIN_BLOCK = 8  # px
_ROBUST_ITERATIONS = 6
_LMEDS_TRIALS = 200  # random block triples: P(no all-ground triple) < 1e-9 at 40 % outliers
_MAD_SIGMA = 1.4826  # MAD of a normal distribution to its sigma
_LEVEL_UNITS = 100.0  # `_background` floors its surface at 1 grey level: ratios are scaled up for it


@dataclass(frozen=True)
class BrightThreshold:
    """The threshold :func:`bright_threshold` chose, and the image it applies to.

    Attributes
    ----------
    ratio : (M, N) ndarray of float32
        The image over its smooth background (1 = ground level); the
        input's grey when a fixed threshold was given.
    threshold : float
        Pixels of ``ratio`` above it are bright.
    ground : float
        Ground level ``m`` of ``ratio`` (the histogram's peak).
    spread : float
        Robust sigma ``s`` of the ground mode.
    bright_mode : float
        The white level ``w`` (NaN when there is no bright tail).
    background : (M, N) ndarray of float32 or None
        The fitted illumination (grey levels); None with a fixed threshold.
    shadow : (M, N) ndarray of float32 or None
        The light of the shadows in ``background`` (``_shadow_light``'s
        factor, 1 in the light); None when no shadow was found.
    """

    ratio: np.ndarray
    threshold: float
    ground: float
    spread: float
    bright_mode: float
    background: np.ndarray | None
    shadow: np.ndarray | None = None


def _check_grey(grey: np.ndarray) -> np.ndarray:
    g = np.asarray(grey)
    if g.ndim != 2:
        raise ValueError(f"grey must be a 2-D image, got shape {g.shape}")
    if g.shape[0] < 2 * _MIN_BLOCK or g.shape[1] < 2 * _MIN_BLOCK:
        raise ValueError(f"grey image {g.shape} is too small; at least {2 * _MIN_BLOCK} px a side")
    return g.astype(np.float32, copy=False)


def _block_medians(grey: np.ndarray, exclude: np.ndarray | None = None):
    """Medians of about 8 x 8 blocks (of the pixels not excluded; NaN where under a quarter are left), and their centres."""
    h, w = grey.shape
    b = max(_MIN_BLOCK, min(h, w) // _BLOCKS)
    ny, nx = h // b, w // b
    g = grey if exclude is None else np.where(exclude, np.nan, grey)
    blocks = g[: ny * b, : nx * b].reshape(ny, b, nx, b).transpose(0, 2, 1, 3).reshape(ny, nx, b * b)
    if exclude is None:
        med = np.median(blocks, axis=2).ravel()
    else:
        # A block mostly covered by white tells nothing of the ground's light.
        count = np.isfinite(blocks).sum(axis=2)
        ordered = np.sort(blocks, axis=2)  # NaN sort last; np.nanmedian loops over blocks
        lo = np.take_along_axis(ordered, np.maximum(count - 1, 0)[..., None] // 2, axis=2)[..., 0]
        hi = np.take_along_axis(ordered, (count // 2)[..., None], axis=2)[..., 0]
        med = np.where(count >= b * b // 4, 0.5 * (lo + hi), np.nan).ravel()
    yc, xc = np.meshgrid((np.arange(ny) + 0.5) * b - 0.5, (np.arange(nx) + 0.5) * b - 0.5, indexing="ij")
    return med, yc.ravel(), xc.ravel()


def _background(grey: np.ndarray, exclude: np.ndarray | None = None, blocks=None) -> np.ndarray:
    """Smooth illumination: block medians (of the pixels not excluded) fitted robustly by a quadratic surface.

    ``blocks``: what ``_block_medians(grey, exclude)`` returns, when the caller has it already.
    """
    h, w = grey.shape
    med, yc, xc = _block_medians(grey, exclude) if blocks is None else blocks
    sx, sy = 2.0 / w, 2.0 / h  # coordinates scaled to about [-1, 1] for conditioning
    X, Y = xc * sx - 1, yc * sy - 1
    A = np.column_stack([np.ones_like(X), X, Y, X * X, X * Y, Y * Y])
    keep = np.isfinite(med)
    if keep.sum() < 6:
        return _background(grey) if exclude is not None else np.full(grey.shape, max(float(np.median(grey)), 1.0),
                                                                       np.float32)
    # A least-median plane first: it fits the majority of the blocks (the
    # ground) and ignores the sky above the horizon, a shaded band or white
    # paint, which least squares would bend around; the quadratic refit
    # starts from the blocks it keeps.
    keep = _lmeds_plane_inliers(A[:, :3], med, keep)
    coef, inliers = _robust_fit(A, med, keep)
    x = (np.arange(w, dtype=np.float32) * sx - 1)[None, :]
    y = (np.arange(h, dtype=np.float32) * sy - 1)[:, None]
    c = coef.astype(np.float32)
    surface = c[0] + c[1] * x + c[2] * y + c[3] * x * x + c[4] * x * y + c[5] * y * y
    # Where no inlier block holds it (a large shadow over a corner, the sky)
    # the quadratic extrapolates and may dive toward 0 or soar: the light is
    # held within what the fit gives on the blocks it kept.
    fitted = A[inliers] @ coef
    return np.maximum(np.clip(surface, fitted.min(), fitted.max()), 1.0)


def _lmeds_plane_inliers(A: np.ndarray, values: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Rows within 2.5 robust sigmas of the least-median-of-squares plane (Rousseeuw) through ``values``."""
    rows = np.flatnonzero(keep)
    rng = np.random.default_rng(0)  # fixed: the same image always gets the same background
    # Three distinct rows per trial: the 3 smallest of random keys.
    trip = rows[np.argpartition(rng.random((_LMEDS_TRIALS, len(rows))), 3, axis=1)[:, :3]]
    M = A[trip]  # (T, 3, 3)
    ok = np.abs(np.linalg.det(M)) > 1e-9
    coef = np.linalg.solve(M[ok], values[trip[ok]][..., None])[..., 0]  # (T, 3)
    res = values[rows][None, :] - coef @ A[rows].T
    med2 = np.median(res * res, axis=1)
    best = int(np.argmin(med2))
    # Rousseeuw and Leroy's scale: 1.4826 (1 + 5 / (n - p)) sqrt(median r^2).
    scale = _MAD_SIGMA * (1 + 5.0 / max(len(rows) - 3, 1)) * np.sqrt(med2[best])
    scale = max(scale, 1e-3 * max(float(np.median(values[rows])), 1.0))
    r_all = values - A @ coef[best]
    with np.errstate(invalid="ignore"):
        return keep & (np.abs(r_all) <= 2.5 * scale)


def _robust_fit(A: np.ndarray, values: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least squares of ``values ~ A coef`` refitted without residuals beyond 3 MAD; (coef, kept rows)."""
    coef = np.zeros(A.shape[1])
    floor = 1e-3 * max(float(np.nanmedian(values)), 1.0)
    for _ in range(_ROBUST_ITERATIONS):  # a few rounds of refit, not a loop over data
        coef = np.linalg.lstsq(A[keep], values[keep], rcond=None)[0]
        res = values - A @ coef
        mad = np.median(np.abs(res[keep]))
        with np.errstate(invalid="ignore"):
            new = np.abs(res) <= 3 * _MAD_SIGMA * max(mad, floor)
        if new.sum() < A.shape[1] or np.array_equal(new, keep):
            break
        keep = new
    return coef, keep


def bright_threshold(grey: np.ndarray, *, k: float = 5.0, min_contrast: float = 0.2,
                     flatten: bool = True, smooth: float = 1.0, threshold: float | None = None,
                     light: Literal["shadows", "smooth"] = "shadows",
                     ground: np.ndarray | None = None) -> BrightThreshold:
    """Choose the brightness threshold of an image from its histogram (seed 001, 2.2.1).

    Parameters
    ----------
    grey : (M, N) ndarray
        Grey image (any real dtype; 0-255 for uint8).
    k : float, optional
        The bright tail starts ``k`` robust sigmas above the ground level.
    min_contrast : float, optional
        ... and at least this much above it, relative (0.25: 25 % brighter
        than the ground), so that a flat, noise-free ground makes no tail.
    flatten : bool, optional
        Divide by the fitted illumination first (the notes of
        :mod:`hephaestos.vision.blobs`). Without it
        the ratio is to the image median.
    smooth : float, optional
        Sigma (px) of a Gaussian applied to the ratio image before its
        histogram is taken and it is thresholded; 0: none.
    threshold : float, optional
        A fixed threshold in grey levels instead (no histogram, no
        flattening): seed 001's program thresholded between two fixed
        histogram peaks.
    light : {"shadows", "smooth"}, optional
        With ``flatten``: the background is one smooth surface times the
        light of the shadows found on it (``"shadows"``, the notes'
        "Shadows"), or the smooth surface alone (``"smooth"``, as issue 4
        built it).
    ground : (M, N) ndarray of bool, optional
        The pixels that see the ground (e.g. below the horizon): only there
        is the light of shadows read (default: everywhere).

    Returns
    -------
    BrightThreshold

    Notes
    -----
    See the notes of :mod:`hephaestos.vision.blobs`: ground level =
    histogram peak, spread = its
    narrower half width at half maximum / 1.1774, bright mode = median of
    the upper Otsu class of the tail above the floor, threshold = ``(m + w)
    / 2``, never below the floor.
    """
    g = _check_grey(grey)
    if threshold is not None:
        return BrightThreshold(g, float(threshold), float(np.median(g)), float("nan"), float("nan"), None)
    seen = None if ground is None or np.all(ground) else np.asarray(ground, bool)
    background, chosen = _smooth_passes(g, None, k, min_contrast, smooth, flatten, seen)
    factor = None
    if flatten and light == "shadows":
        found = _shadow_passes(g, background, chosen, k, min_contrast, smooth, ground)
        if found[2] is None and ground is not None and not np.all(ground):
            # The sky is no ground: its blocks, as dark and flat as a shadow, side with a large shadow
            # (the vehicle's, over the far ground) and make it the majority the light is fitted to, so
            # that the lit near ground reads as one big white and no shadow is found (seed 5025, bundled
            # camera, frame 18). Where none was, the light is fitted again without the sky, and kept
            # when a shadow is found over it.
            sky = ~np.asarray(ground, bool)
            again = _shadow_passes(g, *_smooth_passes(g, sky, k, min_contrast, smooth, flatten, seen), k, min_contrast,
                                   smooth, ground)
            if again[2] is not None:
                found = again
        background, chosen, factor = found
    ratio, thr, m, spread, bright = chosen[0], chosen[1], chosen[2], chosen[4], chosen[3]
    return BrightThreshold(ratio, float(thr), float(m), float(spread), float(bright), background, factor)


def _smooth_passes(g: np.ndarray, exclude, k: float, min_contrast: float, smooth: float, flatten: bool,
                   ground: np.ndarray | None = None):
    """The smooth background (without ``exclude``), refitted without the whites it shows, and its threshold."""
    background = _background(g, exclude) if flatten else None
    chosen = _threshold_ratio(g, background, k, min_contrast, smooth, ground)
    if flatten and np.isfinite(chosen[3]):
        # Second pass: fit the light to the ground alone, the white (and a
        # margin of blur around it) left out, and choose again.
        white = _with_blur_margin(chosen[0] > chosen[1])
        if white.any():
            background = _background(g, white if exclude is None else white | exclude)
            chosen = _threshold_ratio(g, background, k, min_contrast, smooth, ground)
    return background, chosen


def _with_blur_margin(white: np.ndarray) -> np.ndarray:
    """The whites with a margin of their blur (3 px), to leave out of a fit of the light."""
    return cv2.dilate(white.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0


def _shadow_passes(g: np.ndarray, surface: np.ndarray, chosen, k: float, min_contrast: float, smooth: float,
                   ground: np.ndarray | None):
    """Background and threshold with the light of the shadows measured (``_shadow_light``).

    The smooth surface was fitted to every block of ground, and a large
    shadow (the vehicle's, over a third of the view) bends it: its blocks
    near the edge pass the robust fit's cut and pull the surface toward the
    shade, so that the shadow reads lighter than it is over it (seed 5002,
    bundled camera, frame 6: 0.76 of the light where it lets through 0.41)
    and the shaded part of a white is found only in part. Once the shadows
    are found, the surface is fitted again to the lit ground alone (the
    sharp shadows with a margin of their edge reach, the whites and the sky
    left out), and the shadows' light is measured again over it when the
    first surface misses the lit ground's blocks (the median of their
    relative misfit) by more than the refit does plus the texture's own
    dips (``DEAD_ZONE``): on textured ground with a narrow band the two fit
    the lit blocks alike, and the refit, on fewer blocks, is only noisier.
    """
    white = chosen[0] > chosen[1]
    found = shadow_factor((g / surface).astype(np.float32), white, _lit_level, ground)
    if found is None:
        return surface, chosen, None
    factor, shaded = found
    margin = 2 * int(np.ceil(edge_reach(g.shape))) + 1
    shade = cv2.dilate(shaded.astype(np.uint8), np.ones((margin, margin), np.uint8)) > 0
    exclude = shade | _with_blur_margin(white)
    if ground is not None:
        exclude |= ~np.asarray(ground, bool)
    med, yc, xc = blocks = _block_medians(g, exclude)
    ok = np.isfinite(med)
    if ok.sum() >= 6:
        lit = _background(g, exclude, blocks)
        rows, cols = yc[ok].astype(int), xc[ok].astype(int)

        def misfit(s):  # how far the lit ground's blocks typically lie from the surface, relative
            return float(np.median(np.abs(np.log(np.maximum(med[ok], 1.0) / s[rows, cols]))))

        if misfit(surface) - misfit(lit) > DEAD_ZONE:
            refit = shadow_factor((g / lit).astype(np.float32), white, _lit_level, ground)
            if refit is not None:
                surface, factor = lit, refit[0]
    background = surface * factor
    seen = None if ground is None or np.all(ground) else np.asarray(ground, bool)
    return background, _threshold_ratio(g, background, k, min_contrast, smooth, seen), factor


def _lit_level(ratio: np.ndarray) -> np.ndarray:
    """The smooth fit of the lit majority of a ratio image (values near 1): `_background` in grey-like units."""
    return _background(ratio * _LEVEL_UNITS) / _LEVEL_UNITS


def _threshold_ratio(g: np.ndarray, background: np.ndarray | None, k: float, min_contrast: float, smooth: float,
                     ground: np.ndarray | None = None):
    """The ratio image and (threshold, ground, bright mode, spread) of one pass (see `bright_threshold`).

    With ``ground`` (the pixels that see it), the ground's level is read there only: the sky, flat, makes a
    taller and narrower peak than the ground, and when the light's fit puts it within the ground's window
    (0.78: seed 5069, frame 19, grass, bundled camera) it was taken for the ground, the threshold fell into
    the grass's texture and a patch of it passed for a pothole.
    """
    ratio = g / (background if background is not None else max(float(np.median(g)), 1.0))
    ratio = ratio.astype(np.float32, copy=False)
    if smooth > 0:
        # Sensor noise and the finest grain are smaller than any blob worth
        # finding; smoothing them narrows the ground mode, lowering the floor.
        ratio = cv2.GaussianBlur(ratio, (0, 0), smooth, borderType=cv2.BORDER_REFLECT)
    m, spread = ground_mode(ratio if ground is None else ratio[ground])
    floor = float(max(m + k * spread, m * (1.0 + min_contrast)))
    tail = ratio[ratio > floor]
    bright = float("nan")
    thr = floor
    if tail.size:
        # The tail holds the ground's own brightest texture and, when one is
        # in view, the white mode; Otsu's split of the tail separates the two,
        # and the median of its upper class is the white level.
        upper = tail[tail > otsu(tail)]
        bright = float(np.median(upper if upper.size else tail))
        thr = max(floor, 0.5 * (m + bright))
    return ratio, thr, m, bright, spread
