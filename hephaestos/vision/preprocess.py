"""Preprocessing of grey images before line detection (seed 000, 6.4).

The thesis grabs and averages frames, stretches the histogram when the image
does not use the full grey scale ("equal parameters can be used for images of
different brightness"), and smooths with a 7x7 Gaussian (separable) or a 3x3
median filter. An image too dark or too flat to survey needs a person to
change the light or the camera; :func:`check_surveyable` refuses it with the
numbers and the remedy. :func:`preprocess` runs check -> stretch -> filter and
reports what it did, for the drawing's provenance.

All functions take and return (H, W) float32 images in 8-bit grey units.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np
from numba import njit

__all__ = [
    "ImageRefused",
    "PreprocessReport",
    "grey_range",
    "stretch",
    "gaussian_filter",
    "gaussian_kernel",
    "median_filter",
    "check_surveyable",
    "preprocess",
    "DEFAULT_PERCENTILES",
    "DEFAULT_STRETCH_MIN_RANGE",
    "DEFAULT_SIGMA",
    "DEFAULT_MIN_MEAN",
    "DEFAULT_MAX_MEAN",
    "DEFAULT_MIN_RANGE",
]

#: The grey range an image "uses" runs from this low to this high percentile,
#: so that a few hot or dead pixels do not make a flat image look broad.
DEFAULT_PERCENTILES = (1.0, 99.0)
#: Stretch only when the used range is narrower than this many grey levels
#: (half of the 8-bit scale): a broad enough image is left alone (seed 000, 6.4).
DEFAULT_STRETCH_MIN_RANGE = 128.0
#: Standard deviation of the 7x7 Gaussian (px): OpenCV's rule for a 7-tap
#: kernel, 0.3 * ((7 - 1) / 2 - 1) + 0.8 = 1.4, which uses the width of the
#: kernel (it is cut at +-2.1 sigma, losing ~3 % of the weight, renormalised).
DEFAULT_SIGMA = 1.4
#: Darker than this mean grey the low bits carry the edges: refuse.
DEFAULT_MIN_MEAN = 20.0
#: Brighter than this mean grey much of the image is saturated: refuse.
DEFAULT_MAX_MEAN = 240.0
#: A used range narrower than this many grey levels holds no surveyable edges.
DEFAULT_MIN_RANGE = 8.0

_KERNEL_SIZE = 7  # seed 000, 6.4: "a kernel of size 7x7 pixels"
_STRETCH_METHODS = ("linear", "equalize")
_STRETCH_CHOICES = ("auto", "linear", "equalize", "none")
_FILTER_CHOICES = ("gaussian", "median", "none")
_EQUALIZE_BINS = 1024  # quarter grey levels: averaged frames are not integer


class ImageRefused(ValueError):
    """An image too dark, too bright or too flat to survey without a person's help.

    Attributes
    ----------
    reason : str
        ``"dark"``, ``"bright"`` or ``"flat"``.
    mean : float
        Measured mean grey value.
    grey_range : float
        Measured used grey range (high minus low percentile).
    """

    def __init__(self, message: str, *, reason: str, mean: float, grey_range: float) -> None:
        super().__init__(message)
        self.reason = reason
        self.mean = mean
        self.grey_range = grey_range


@dataclass(frozen=True)
class PreprocessReport:
    """What :func:`preprocess` measured and did (for ``Provenance.parameters``)."""

    mean: float
    grey_low: float
    grey_high: float
    stretch: str
    stretched: str | None
    filter: str
    sigma: float | None

    @property
    def grey_range(self) -> float:
        """Used grey range, ``grey_high - grey_low``."""
        return self.grey_high - self.grey_low

    def as_parameters(self) -> dict[str, object]:
        """The report as a flat JSON-ready dict."""
        return asdict(self)


def _as_grey(grey: np.ndarray, what: str) -> np.ndarray:
    """Check that ``grey`` is a non-empty 2-D image and return it as float32."""
    array = np.asarray(grey)
    if array.ndim != 2 or array.size == 0:
        raise ValueError(f"{what}: expected a non-empty (H, W) grey image, got shape {array.shape}")
    return array.astype(np.float32, copy=False)


def grey_range(grey: np.ndarray, percentiles: tuple[float, float] = DEFAULT_PERCENTILES) -> tuple[float, float]:
    """The low and high grey values an image uses.

    Parameters
    ----------
    grey : (H, W) ndarray
        Grey image.
    percentiles : (float, float), optional
        Low and high percentiles (default 1 and 99).

    Returns
    -------
    (low, high) : tuple of float

    Examples
    --------
    >>> grey_range(np.arange(101, dtype=np.float32).reshape(1, -1))
    (1.0, 99.0)
    """
    array = _as_grey(grey, "grey_range")
    counts, whole = _whole_counts(array.ravel())
    if not whole:
        low, high = np.percentile(array, percentiles)
        return float(low), float(high)
    return _counted_percentiles(counts, array.size, percentiles)


def _counted_percentiles(counts: np.ndarray, n: int, percentiles: tuple[float, float]) -> tuple[float, float]:
    """``np.percentile`` (linear method) of ``n`` whole numbers given as counts per value, the same floats.

    Camera frames are whole grey levels: their order statistics come from a
    cumulative histogram instead of a partition of every pixel (about ten
    times faster at 512x512). The interpolation between the two neighbouring
    order statistics is numpy's own, so the results are identical.
    """
    virtual = (n - 1) * np.true_divide(np.asarray(percentiles, np.float64), 100)
    previous = np.floor(virtual)
    ranks = np.concatenate([previous, np.minimum(previous + 1, n - 1)]).astype(np.int64)
    values = np.searchsorted(np.cumsum(counts), ranks, side="right").astype(np.float32)
    a, b = values[:2], values[2:]
    gamma = virtual - previous
    step = b - a
    low, high = np.where(gamma < 0.5, a + step * gamma, b - step * (1 - gamma))
    return float(low), float(high)


@njit(cache=True, nogil=True)
def _whole_counts(values):
    """Counts of each whole value 0..65535 in ``values`` (float32), and whether every value is one."""
    counts = np.zeros(65536, np.int64)
    for v in values:
        if not (v >= 0.0 and v < 65536.0 and v == np.floor(v)):
            return counts, False
        counts[int(v)] += 1
    return counts, True


def stretch(
    grey: np.ndarray,
    method: str = "linear",
    *,
    min_range: float = DEFAULT_STRETCH_MIN_RANGE,
    percentiles: tuple[float, float] = DEFAULT_PERCENTILES,
) -> np.ndarray:
    """Histogram stretching, applied only when the used grey range is narrow.

    Parameters
    ----------
    grey : (H, W) ndarray
        Grey image in 8-bit units.
    method : {"linear", "equalize"}
        ``"linear"`` maps the low..high percentile range onto 0..255 with
        one gain and offset for the whole image, and does not clip: the ~2 %
        of pixels outside that range land a little below 0 or above 255
        (see Notes); ``"equalize"`` maps each grey value to its cumulative
        frequency, so that the output histogram is nearly flat.
    min_range : float, optional
        Stretch only when ``high - low`` is below this (default 128 grey
        levels); pass ``math.inf`` to stretch always.
    percentiles : (float, float), optional
        Percentiles that define the used range (default 1 and 99).

    Returns
    -------
    (H, W) ndarray of float32
        The stretched image, or the input as float32 when its range is broad
        enough (or when it is constant: nothing to stretch).

    Notes
    -----
    The stretch exists so that "equal parameters can be used for images of
    different brightness" (seed 000, 6.4): it normalises the grey scale by
    the range most pixels use, which the percentiles measure robustly. It
    does not clip, because the images are float32 and nothing downstream
    needs 0..255, while clipping would flatten real structure: in a narrow
    ship-part image the darkest pixels are the shaded stiffener faces and
    seams (docs/benchmarks.md, "The stretch"). Without clipping the detector,
    whose thresholds are relative to the image's own gradient, finds the
    same lines as on the unstretched image, and the attributes in grey
    levels keep the scale the rule base was tuned on.

    References
    ----------
    seed 000, 6.4: "If the range of pixels used is broad enough then the
    program does not perform a stretching."

    Examples
    --------
    >>> img = np.array([[100.0, 110.0], [120.0, 130.0]], np.float32)
    >>> stretch(img, percentiles=(0, 100))
    array([[  0.,  85.],
           [170., 255.]], dtype=float32)
    """
    if method not in _STRETCH_METHODS:
        raise ValueError(f"stretch: unknown method {method!r}; choose one of {', '.join(_STRETCH_METHODS)}")
    array = _as_grey(grey, "stretch")
    low, high = grey_range(array, percentiles)
    if high - low >= min_range or high <= low:
        return array
    if method == "linear":
        return _stretch_linear(array, low, high)
    return _equalize(array)


def _stretch_linear(grey: np.ndarray, low: float, high: float) -> np.ndarray:
    """Map low..high linearly onto 0..255; values outside go beyond it, unclipped (see `stretch`)."""
    gain = np.float32(255.0 / (high - low))
    out = grey - np.float32(low)
    out *= gain
    return out


def _equalize(grey: np.ndarray) -> np.ndarray:
    """Histogram equalisation of a float image onto 0..255.

    The cumulative histogram over fine bins is interpolated linearly within a
    bin, so that non-integer grey values (averaged frames) keep their order.
    """
    low, high = float(grey.min()), float(grey.max())
    if high <= low:
        return grey.astype(np.float32, copy=True)
    # Fractional bin position of every pixel; bincount instead of np.histogram
    # and a hand-made interpolation instead of np.interp: ~8x faster at 2048^2.
    position = (grey - np.float32(low)) * np.float32(_EQUALIZE_BINS / (high - low))
    index = np.minimum(position.astype(np.int32), _EQUALIZE_BINS - 1)
    counts = np.bincount(index.ravel(), minlength=_EQUALIZE_BINS)
    cdf = np.concatenate(([0.0], np.cumsum(counts, dtype=np.float64)))
    # Start at the first bin's share so the darkest pixels map to 0, not above it.
    cdf = np.clip((cdf - counts[0]) / max(cdf[-1] - counts[0], 1.0), 0.0, 1.0) * 255.0
    lut = cdf.astype(np.float32)
    fraction = position - index
    out = lut[index]
    out += fraction * (lut[index + 1] - out)
    return out


def gaussian_kernel(sigma: float = DEFAULT_SIGMA) -> np.ndarray:
    """The normalised 1-D, 7-tap Gaussian kernel (7,) float64 of :func:`gaussian_filter`."""
    if not sigma > 0:
        raise ValueError(f"gaussian_kernel: sigma must be > 0, got {sigma}")
    x = np.arange(_KERNEL_SIZE, dtype=np.float64) - _KERNEL_SIZE // 2
    kernel = np.exp(-0.5 * (x / sigma) ** 2)
    return kernel / kernel.sum()


def gaussian_filter(grey: np.ndarray, *, sigma: float = DEFAULT_SIGMA) -> np.ndarray:
    """7x7 Gaussian smoothing, done as two separable 7-tap passes.

    Parameters
    ----------
    grey : (H, W) ndarray
        Grey image.
    sigma : float, optional
        Standard deviation in pixels (default 1.4, see :data:`DEFAULT_SIGMA`).

    Returns
    -------
    (H, W) ndarray of float32
        Smoothed image; borders are mirrored without repeating the edge pixel
        (``dcb|abcd|cba``), which keeps a step edge at the border a step.

    References
    ----------
    seed 000, 6.4: "a convolution of the image with a kernel of size 7x7
    pixels ... separating the filter into two smaller filters".
    """
    array = _as_grey(grey, "gaussian_filter")
    kernel = gaussian_kernel(sigma)
    return cv2.sepFilter2D(array, cv2.CV_32F, kernel, kernel, borderType=cv2.BORDER_REFLECT_101)


def median_filter(grey: np.ndarray) -> np.ndarray:
    """3x3 median filter: removes spike noise, keeps edges wider than one pixel.

    Parameters
    ----------
    grey : (H, W) ndarray
        Grey image.

    Returns
    -------
    (H, W) ndarray of float32

    References
    ----------
    seed 000, 6.4: "The size of the median filter is 3x3 pixels ... eliminates
    spike noise".
    """
    array = _as_grey(grey, "median_filter")
    return cv2.medianBlur(np.ascontiguousarray(array), 3)


def check_surveyable(
    grey: np.ndarray,
    *,
    min_mean: float = DEFAULT_MIN_MEAN,
    max_mean: float = DEFAULT_MAX_MEAN,
    min_range: float = DEFAULT_MIN_RANGE,
    percentiles: tuple[float, float] = DEFAULT_PERCENTILES,
) -> tuple[float, float, float]:
    """Refuse an image that is too dark, too bright or too flat to survey.

    Parameters
    ----------
    grey : (H, W) ndarray
        Grey image in 8-bit units, before stretching.
    min_mean, max_mean : float, optional
        Allowed mean grey value (defaults 20 and 240).
    min_range : float, optional
        Smallest used grey range (default 8 grey levels).
    percentiles : (float, float), optional
        Percentiles that define the used range (default 1 and 99).

    Returns
    -------
    (mean, low, high) : tuple of float
        The measurements, when the image is accepted.

    Raises
    ------
    ImageRefused
        With the measured mean and range, the limits, and what to change at
        the camera or the light.

    References
    ----------
    seed 000, 6.3-6.4: the operator adjusts light, focus and aperture before
    grabbing; an image the system cannot use is a case for human intervention.
    """
    array = _as_grey(grey, "check_surveyable")
    mean = float(array.mean(dtype=np.float64))
    low, high = grey_range(array, percentiles)
    used = high - low
    measured = (
        f"mean grey {mean:.1f} (allowed {min_mean:g}..{max_mean:g}), used range {used:.1f} grey levels "
        f"(grey {low:.1f}..{high:.1f} between percentiles {percentiles[0]:g} and {percentiles[1]:g}; "
        f"needs >= {min_range:g})"
    )
    if mean < min_mean:
        raise ImageRefused(
            f"image too dark to survey: {measured}; give more light, use a longer exposure time "
            "or open the lens aperture (smaller f-number), then grab again",
            reason="dark", mean=mean, grey_range=used,
        )
    if mean > max_mean:
        raise ImageRefused(
            f"image too bright to survey: {measured}; reduce the light, use a shorter exposure time "
            "or close the lens aperture (larger f-number), then grab again",
            reason="bright", mean=mean, grey_range=used,
        )
    if used < min_range:
        raise ImageRefused(
            f"image too flat to survey: {measured}; light the workpiece from the side so its edges "
            "cast contrast, check the focus, and use a longer exposure or a wider aperture, then grab again",
            reason="flat", mean=mean, grey_range=used,
        )
    return mean, low, high


def preprocess(
    grey: np.ndarray,
    *,
    stretch: str = "auto",
    filter: str = "gaussian",
    sigma: float = DEFAULT_SIGMA,
    stretch_min_range: float = DEFAULT_STRETCH_MIN_RANGE,
    min_mean: float = DEFAULT_MIN_MEAN,
    max_mean: float = DEFAULT_MAX_MEAN,
    min_range: float = DEFAULT_MIN_RANGE,
    percentiles: tuple[float, float] = DEFAULT_PERCENTILES,
    check: bool = True,
) -> tuple[np.ndarray, PreprocessReport]:
    """Check, stretch and filter an image for line detection (seed 000, 6.4).

    Parameters
    ----------
    grey : (H, W) ndarray
        Grey image in 8-bit units (averaged frames).
    stretch : {"auto", "linear", "equalize", "none"}, optional
        ``"auto"`` (default) stretches linearly only when the used range is
        narrower than ``stretch_min_range``, as the thesis does; ``"linear"``
        and ``"equalize"`` always apply that method (the operator asked for
        it); ``"none"`` never stretches.
    filter : {"gaussian", "median", "none"}, optional
        7x7 separable Gaussian (default), 3x3 median, or no filtering.
    sigma : float, optional
        Standard deviation of the Gaussian (default 1.4 px).
    stretch_min_range : float, optional
        Range below which ``"auto"`` stretches (default 128 grey levels).
    min_mean, max_mean, min_range, percentiles
        Limits of :func:`check_surveyable`.
    check : bool, optional
        Refuse dark, bright or flat images (default True).

    Returns
    -------
    image : (H, W) ndarray of float32
        The preprocessed image.
    report : PreprocessReport
        Measurements and what was done.

    Raises
    ------
    ImageRefused
        From :func:`check_surveyable`.
    ValueError
        For an unknown ``stretch`` or ``filter`` choice.
    """
    if stretch not in _STRETCH_CHOICES:
        raise ValueError(f"preprocess: unknown stretch {stretch!r}; choose one of {', '.join(_STRETCH_CHOICES)}")
    if filter not in _FILTER_CHOICES:
        raise ValueError(f"preprocess: unknown filter {filter!r}; choose one of {', '.join(_FILTER_CHOICES)}")
    image = _as_grey(grey, "preprocess")
    if check:
        mean, low, high = check_surveyable(
            image, min_mean=min_mean, max_mean=max_mean, min_range=min_range, percentiles=percentiles
        )
    else:
        mean = float(image.mean(dtype=np.float64))
        low, high = grey_range(image, percentiles)
    stretched: str | None = None
    if stretch != "none" and high > low:
        method = "linear" if stretch == "auto" else stretch
        if stretch != "auto" or high - low < stretch_min_range:
            image = _stretch_linear(image, low, high) if method == "linear" else _equalize(image)
            stretched = method
    if filter == "gaussian":
        image = gaussian_filter(image, sigma=sigma)
    elif filter == "median":
        image = median_filter(image)
    report = PreprocessReport(
        mean=mean, grey_low=low, grey_high=high, stretch=stretch, stretched=stretched,
        filter=filter, sigma=sigma if filter == "gaussian" else None,
    )
    return image, report
