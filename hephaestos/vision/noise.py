"""The image's noise level, measured robustly per image, in the detector's units.

:func:`estimate_noise` measures the standard deviation of an image's pixel
noise after Immerkaer (1996): the image is convolved with the difference of
two discrete Laplacians,

    N = [[1, -2, 1], [-2, 4, -2], [1, -2, 1]],

which cancels every locally linear grey-value pattern (and a quadratic one
along each axis), so what is left in flat and smoothly shaded areas is noise,
of standard deviation ``6 sigma`` (the kernel's norm, ``sqrt(36)``). Where
Immerkaer averages the absolute responses, the median of them is taken
here (scaled by 1.4826, the median absolute deviation's factor for a
Gaussian), so that the edges, whose responses are large but cover few
pixels, barely move it.

The noise is measured on the image before smoothing, because the
preprocessing's Gaussian makes the noise of neighbouring pixels correlated
and the kernel assumes it is not. :func:`measure_noise` measures the
averaged frames and converts the figure into the grey units of the image
the detector sees (the stretch's gain), so that ``contrast / sigma`` is the
edge's signal-to-noise ratio as a scene generator states it ("contrast 10
at noise 4"). It also gives the noise of one component of the detector's
gradient: ``sigma`` times the gain of the smoothing and the Sobel masks
(:func:`gradient_noise_gain`).

References
----------
J. Immerkaer, "Fast noise variance estimation", Computer Vision and Image
Understanding 64(2), 1996; P. J. Rousseeuw, C. Croux, "Alternatives to the
median absolute deviation", JASA 88(424), 1993 (the 1.4826 factor).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from hephaestos.vision.gradient import compute_gradient
from hephaestos.vision.preprocess import DEFAULT_SIGMA, PreprocessReport, gaussian_kernel, median_filter, stretch

__all__ = [
    "DEFAULT_NFA_SPACING_SIGMA",
    "NoiseLevel",
    "estimate_noise",
    "gradient_noise_gain",
    "measure_noise",
    "sample_spacing",
]

# 1 / Phi^-1(3/4): the median absolute deviation of a Gaussian is 0.6745 sigma.
_MAD_SCALE = 1.482602218505602
# Norm of Immerkaer's kernel: the standard deviation of its response to white noise of sigma 1.
_KERNEL_NORM = 6.0
# Responses are taken at every _STEP-th pixel of every _STEP-th row: a median
# of about W H / 4 of them is good to about 0.5 % and costs a fraction of a millisecond.
_STEP = 2
# Standard deviation of rounding to whole grey levels: the least noise an 8-bit image holds.
_ROUNDING = 1.0 / math.sqrt(12.0)
# The Sobel masks of `hephaestos.vision.gradient` as separable halves: derivative and smoothing.
_DERIVATIVE = np.array([-0.5, 0.0, 0.5])
_SMOOTHING = np.array([0.25, 0.5, 0.25])

#: The default significance spacing (px) belongs to this smoothing (the preprocessing's default sigma).
DEFAULT_NFA_SPACING_SIGMA = DEFAULT_SIGMA


@dataclass(frozen=True)
class NoiseLevel:
    """The noise of one image, in the units of the image the detector sees.

    Attributes
    ----------
    sigma : float
        Standard deviation of the pixel noise before smoothing (grey levels,
        after any stretch).
    gradient : float
        Standard deviation of one component (``gx`` or ``gy``) of the
        detector's gradient that this noise causes (grey levels per pixel).
    """

    sigma: float
    gradient: float

    def __post_init__(self) -> None:
        for name in ("sigma", "gradient"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
                raise ValueError(f"NoiseLevel.{name} must be a finite number > 0, got {value!r}")

    def as_parameters(self) -> dict[str, float]:
        """The level as a JSON-ready dict, for ``Provenance.parameters``."""
        return {"sigma": self.sigma, "gradient": self.gradient}


def estimate_noise(image: np.ndarray) -> float:
    """Standard deviation of an image's pixel noise (Immerkaer's kernel, median of the absolute responses).

    Parameters
    ----------
    image : (H, W) ndarray
        Grey image, not smoothed (any real dtype), at least 3x3.

    Returns
    -------
    float
        ``1.4826 * median(|N * image|) / 6`` over the interior pixels of
        every second row and column (see the module notes).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> noisy = 100.0 + rng.normal(0.0, 4.0, (256, 256)) + np.linspace(0, 50, 256)  # noise on a ramp
    >>> round(estimate_noise(noisy), 1)
    4.0
    """
    array = np.asarray(image)
    if array.ndim != 2 or array.shape[0] < 3 or array.shape[1] < 3:
        raise ValueError(f"estimate_noise: expected an (H, W) image of at least 3x3, got shape {array.shape}")
    array = np.ascontiguousarray(array, np.float32)
    rows, columns = (array.shape[0] - 2 + _STEP - 1) // _STEP, (array.shape[1] - 2 + _STEP - 1) // _STEP
    responses = np.empty(rows * columns, np.float32)
    whole = _absolute_responses(array, _STEP, responses)
    return float(_MAD_SCALE * _median(responses, whole) / _KERNEL_NORM)


def _median(values: np.ndarray, whole: bool) -> float:
    """The median of non-negative values; of whole numbers, interpolated within the median's unit class.

    The responses of an 8-bit image are whole numbers, so their plain median
    moves in steps of 1, an eighth of it at a noise of 2 grey levels. Read as
    grouped data, each whole number m standing for ``[m - 1/2, m + 1/2)``
    (for 0, ``[0, 1/2)``: the responses are absolute values), the median is
    where the cumulative count crosses half the total; the counts come from
    one ``bincount``.
    """
    if not whole:
        middle = values.size // 2
        return float(np.partition(values, middle)[middle])
    counts = np.bincount(values.astype(np.int64))
    if counts.size == 1:  # every response is 0: no noise at all
        return 0.0
    cumulative = np.cumsum(counts)
    half = 0.5 * values.size
    median = int(np.searchsorted(cumulative, half, side="right"))  # the class holding the middle value
    below = int(cumulative[median - 1]) if median else 0
    low = max(median - 0.5, 0.0)
    return low + (median + 0.5 - low) * (half - below) / int(counts[median])


@njit(cache=True, nogil=True, error_model="numpy")
def _absolute_responses(image, step, out):
    """``|N * image|`` at the interior pixels of every ``step``-th row and column, into ``out``.

    Returns whether every response is a whole number below 2**24 (where
    float32 holds whole numbers exactly), as those of an integer image are.
    """
    h, w = image.shape
    k = 0
    broken = False
    line = np.empty(w, np.float64)  # the responses as computed (float64), checked before the rounding to float32
    for r in range(1, h - 1, step):
        above, row, below = image[r - 1], image[r], image[r + 1]
        # Every interior pixel of the row in one straight loop the compiler turns
        # into vector code, then every step-th of them: cheaper than a strided loop.
        for c in range(1, w - 1):
            corners = above[c - 1] + above[c + 1] + below[c - 1] + below[c + 1]
            sides = above[c] + below[c] + row[c - 1] + row[c + 1]
            line[c] = abs(corners - 2.0 * sides + 4.0 * row[c])
        for c in range(1, w - 1, step):
            value = line[c]
            broken |= (value != np.floor(value)) | (value >= 16777216.0)
            out[k] = value
            k += 1
    return not broken


@functools.lru_cache(maxsize=32)
def gradient_noise_gain(filter: str = "gaussian", sigma: float | None = DEFAULT_SIGMA) -> float:
    """Standard deviation of one component of the detector's gradient per unit of white pixel noise.

    Parameters
    ----------
    filter : {"gaussian", "median", "none"}
        The preprocessing filter (`hephaestos.vision.preprocess.preprocess`).
    sigma : float, optional
        The Gaussian's standard deviation (px); unused by the others.

    Returns
    -------
    float
        For the linear filters, the norm of the combined kernel (the filter
        convolved with the 3x3 Sobel masks / 8): 0.433 without a filter and
        0.0873 for the default Gaussian. The 3x3 median is not linear: its
        gain is measured once on a fixed 512x512 image of white Gaussian
        noise (it is the same for every noise level, as the median commutes
        with scaling).

    Examples
    --------
    >>> round(gradient_noise_gain("none"), 4), round(gradient_noise_gain("gaussian", 1.4), 4)
    (0.433, 0.0873)
    """
    if filter == "none":
        return float(math.sqrt(np.sum(np.square(_DERIVATIVE)) * np.sum(np.square(_SMOOTHING))))
    if filter == "gaussian":
        if sigma is None or not sigma > 0:
            raise ValueError(f"gradient_noise_gain: the Gaussian needs sigma > 0, got {sigma!r}")
        kernel = gaussian_kernel(float(sigma))
        derivative, smoothing = np.convolve(kernel, _DERIVATIVE), np.convolve(kernel, _SMOOTHING)
        return float(math.sqrt(np.sum(np.square(derivative)) * np.sum(np.square(smoothing))))
    if filter == "median":
        noise = np.random.default_rng(0).normal(0.0, 1.0, (512, 512)).astype(np.float32)
        gradient = compute_gradient(median_filter(noise))
        inner = (slice(3, -3), slice(3, -3))
        return float(np.sqrt(0.5 * (np.var(gradient.gx[inner]) + np.var(gradient.gy[inner]))))
    raise ValueError(f"gradient_noise_gain: unknown filter {filter!r}; choose one of gaussian, median, none")


def sample_spacing(filter: str = "gaussian", sigma: float | None = DEFAULT_SIGMA, *, base: float = 2.0) -> float:
    """The spacing (px) of the significance's samples for a preprocessing filter.

    ``base`` px belongs to the default preprocessing (a Gaussian of sigma
    1.4, :data:`DEFAULT_NFA_SPACING_SIGMA`); other filters scale it by the
    width of their smoothing, which goes as the inverse square root of the
    gradient's noise gain (:func:`gradient_noise_gain`; for a Gaussian the
    gain falls as the square of its width), so that samples are as far apart
    in units of the correlation length of the noise. Never below 1 px.

    Examples
    --------
    >>> sample_spacing("gaussian", 1.4), round(sample_spacing("gaussian", 2.0), 2), sample_spacing("none")
    (2.0, 2.46, 1.0)
    """
    reference = gradient_noise_gain("gaussian", DEFAULT_NFA_SPACING_SIGMA)
    return max(1.0, base * math.sqrt(reference / gradient_noise_gain(filter, sigma)))


def measure_noise(raw: np.ndarray, report: PreprocessReport) -> NoiseLevel:
    """The noise of the image ``preprocess`` made from ``raw``, in that image's units.

    Parameters
    ----------
    raw : (H, W) ndarray
        The (averaged) frames before preprocessing.
    report : PreprocessReport
        What preprocessing did to them: the stretch and the filter.

    Returns
    -------
    NoiseLevel
        ``sigma`` is :func:`estimate_noise` of ``raw``, but at least the
        rounding error of 8-bit grey levels (``1 / sqrt(12)``, so that a
        noise-free synthetic image gets a finite signal-to-noise ratio),
        times the linear stretch's gain (``255 / (grey_high - grey_low)``);
        after histogram equalisation, which has no one gain, it is measured
        on the equalised image. ``gradient`` is ``sigma`` times
        :func:`gradient_noise_gain` of the filter.
    """
    if report.stretched == "equalize":
        sigma = max(estimate_noise(stretch(raw, "equalize", min_range=math.inf)), _ROUNDING)
    else:
        gain = 255.0 / (report.grey_high - report.grey_low) if report.stretched == "linear" else 1.0
        sigma = gain * max(estimate_noise(raw), _ROUNDING)
    return NoiseLevel(sigma=sigma, gradient=sigma * gradient_noise_gain(report.filter, report.sigma))

