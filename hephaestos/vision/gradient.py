"""Image gradient: the input of the sector image (seed 000, 6.5).

The Sobel derivatives, their magnitude and the orientation are computed in
one compiled pass over the image (numba), row by row while the rows are in
the cache. The values have the bits of OpenCV's ``cv2.Sobel`` (3x3,
scale 1/8, reflected border), a correctly rounded ``sqrt(gx^2 + gy^2)`` and
``cv2.phase`` (its polynomial arctangent, whose vectorised loop uses fused
multiply-adds) on this project's AVX2 machines, where the detector's
defaults were tuned; unlike OpenCV's, they are the same on every CPU and
for every image size and address.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = [
    "Gradient", "as_grey", "compute_gradient", "gradient_at", "magnitude_median", "magnitude_rank", "normal_gradient_at",
    "normal_gradient_px",
]

# cv2.Sobel's 3x3 kernel is [1 2 1]^T x [-1 0 1]; scaling its smoothing half
# [1 2 1] by 1/8 turns its response into a central difference in grey
# levels per pixel. Powers of two: the scaling itself never rounds.
_CENTRE = np.float32(0.25)
_SIDE = np.float32(0.125)

# The minimax polynomial for atan(c), 0 <= c <= 1, in degrees, that OpenCV's
# phase evaluates (error below 0.01 degrees), with its coefficients rounded
# to float32 as OpenCV rounds them, so that the orientation, and the sectors
# made from it, have cv2.phase's bits.
_DEG = np.float32(180.0 / np.pi)
_P1 = np.float32(np.float32(0.9997878412794807) * _DEG)
_P3 = np.float32(np.float32(-0.3258083974640975) * _DEG)
_P5 = np.float32(np.float32(0.1555786518463281) * _DEG)
_P7 = np.float32(np.float32(-0.04432655554792128) * _DEG)
_EPS = np.float32(np.finfo(np.float64).eps)  # keeps 0 / 0 out of the ratio
_BELOW_360 = np.float32(np.nextafter(np.float32(360.0), np.float32(0.0)))
_F0, _F90, _F180, _F360 = (np.float32(v) for v in (0.0, 90.0, 180.0, 360.0))

# The median of the magnitude is taken over every _MEDIAN_STEP-th pixel of
# every _MEDIAN_STEP-th row (fast, and plenty for a median).
_MEDIAN_STEP = 4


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
    a little across the derivative. Border pixels use a reflected border
    (``dcb|abcd|cba``). The orientation is a polynomial arctangent good to
    0.01 degrees, far below what the sectors resolve.

    Not ``cv2.magnitude``: OpenCV 5.1's vectorised loop rounds the last bit
    differently from its scalar head and tail, and where the head ends
    depends on the output buffer's address modulo 32 bytes, so two calls on
    the same gradient can give magnitudes differing in the last bit, and
    through the floor, the ridges and the fit weights different lines
    (docs/benchmarks.md, "Figures behind choices in the code"). The
    compiled pass rounds every product, sum and square root once, in the
    same order for every pixel.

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
    gx, gy, magnitude, orientation = (np.empty_like(grey) for _ in range(4))
    _gradient_pass(grey, gx, gy, magnitude, orientation)
    return Gradient(gx=gx, gy=gy, magnitude=magnitude, orientation=orientation)


def magnitude_median(gradient: Gradient) -> float:
    """Median gradient magnitude of the image, over every fourth pixel of every fourth row.

    The same value as ``np.median(gradient.magnitude[::4, ::4])`` (for an
    even count, the float32 mean of the two middle values), found by a radix
    selection on the float32 bit patterns instead of a sort or a partition
    (about twice as fast at 512x512). Magnitudes are non-negative, as
    `compute_gradient` makes them. The detector's automatic floor is a
    factor times this (seed 000, 6.5: the gradient-magnitude floor).
    """
    return float(_subsample_median(np.asarray(gradient.magnitude, np.float32), _MEDIAN_STEP))


def magnitude_rank(gradient: Gradient, fraction: float) -> float:
    """The gradient magnitude of rank ``int(fraction * (n - 1))`` (0-based) among every fourth pixel of every fourth row.

    The same value as ``np.partition(sample, rank)[rank]`` of that sample of
    ``n`` pixels, found by the radix selection of `magnitude_median` (about
    twice as fast as the partition at 512x512). ``fraction`` is clipped to
    [0, 1].

    Examples
    --------
    >>> ramp = np.tile(np.arange(16, dtype=np.float32), (16, 1))
    >>> magnitude_rank(compute_gradient(ramp), 1.0), magnitude_rank(compute_gradient(ramp), 0.0)
    (1.0, 0.0)
    """
    magnitude = np.asarray(gradient.magnitude, np.float32)
    return float(_subsample_rank(magnitude, _MEDIAN_STEP, min(max(float(fraction), 0.0), 1.0)))


def gradient_at(grey: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
    """``grey``, ``gx``, ``gy`` and ``magnitude`` of `compute_gradient` at the pixels ``(x, y)``, bit for bit.

    Each pixel's 3x3 neighbourhood is read from ``grey`` and the Sobel sums
    are formed as the whole-image pass forms them. In raster order
    neighbouring pixels share those rows, so this reads about one image's
    worth of memory where gathering from the four gradient images reads
    four: the detector's fits and attributes take their values from here.

    Parameters
    ----------
    grey : (H, W) ndarray
        The grey image (as `as_grey` makes it).
    x, y : (m,) ndarray
        Column and row of each pixel (whole numbers).

    Returns
    -------
    tuple of four (m,) float32 ndarrays
        Rows of one (4, m) array.
    """
    grey = as_grey(grey)
    out = np.empty((4, np.size(x)), np.float32)
    _gradient_at_pixels(grey, np.asarray(x, np.float64), np.asarray(y, np.float64), out)
    return tuple(out)


@njit(cache=True, nogil=True, error_model="numpy")
def normal_gradient_at(gx, gy, x, y, rx, ry):
    """Compiled, for other kernels: the gradient's component along -(rx, ry), toward the brighter side, at (x, y).

    The mean over the nearest pixels at -1, 0 and +1 px along (rx, ry), a
    unit vector across the edge; coordinates at least -0.5 inside, clamped
    at the border. The ends' walks and the bridges' gap test read an edge's
    strength with it.
    """
    total = 0.0
    for k in range(-1, 2):
        total += normal_gradient_px(gx, gy, x + k * rx, y + k * ry, rx, ry)
    return total / 3.0


@njit(cache=True, nogil=True, error_model="numpy")
def normal_gradient_px(gx, gy, x, y, rx, ry):
    """Compiled, for other kernels: the gradient's component along -(rx, ry) at the pixel nearest (x, y).

    Coordinates at least -0.5 inside; clamped at the border.
    """
    height, width = gx.shape
    col = min(max(int(np.floor(x + 0.5)), 0), width - 1)
    row = min(max(int(np.floor(y + 0.5)), 0), height - 1)
    return -(gx[row, col] * rx + gy[row, col] * ry)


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


# --------------------------------------------------------------------------- compiled kernels


@intrinsic
def _fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (LLVM's fma), as OpenCV's vectorised polynomial computes it."""
    signature = types.float32(types.float32, types.float32, types.float32)

    def codegen(context, builder, sig, args):
        f32 = ir.FloatType()
        function = builder.module.declare_intrinsic("llvm.fma", [f32], ir.FunctionType(f32, [f32, f32, f32]))
        return builder.call(function, args)

    return signature, codegen


@njit(cache=True, nogil=True, error_model="numpy")
def _polar(gx: float, gy: float) -> tuple[float, float]:
    """Magnitude and orientation (toward the darker side, degrees in [0, 360)) of one gradient."""
    magnitude = np.sqrt(gx * gx + gy * gy)
    x, y = -gx, -gy
    ax, ay = abs(x), abs(y)
    c = min(ax, ay) / (max(ax, ay) + _EPS)
    cc = c * c
    a = _fma(_fma(_fma(cc, _P7, _P5), cc, _P3), cc, _P1) * c
    a = a if ax >= ay else _F90 - a
    a = _F180 - a if x < _F0 else a
    a = _F360 - a if y < _F0 else a
    # The polynomial may give exactly 360 for angles a hair below it: make it 0.
    return magnitude, (_F0 if a > _BELOW_360 else a)


@njit(cache=True, nogil=True, error_model="numpy")
def _gradient_pass(grey, gx, gy, magnitude, orientation):
    """Sobel / 8 with a reflected border, then magnitude and orientation, one row at a time.

    ``gx = (d(above) + d(below)) / 8 + d(row) / 4`` with ``d`` the central
    difference along the row, ``gy = s(below) - s(above)`` with ``s`` the
    [1 2 1] / 8 smoothing along the row: the operations, in the order that
    gives cv2.Sobel's bits.
    """
    h, w = grey.shape
    for i in range(h):
        above = grey[i - 1 if i > 0 else 1]
        row = grey[i]
        below = grey[i + 1 if i < h - 1 else h - 2]
        ox, oy = gx[i], gy[i]
        _sobel_at(above, row, below, ox, oy, 0, 0, 1, 1)
        for j in range(1, w - 1):  # no border test inside: the loop is vectorised
            _sobel_at(above, row, below, ox, oy, j, j, j - 1, j + 1)
        _sobel_at(above, row, below, ox, oy, w - 1, w - 1, w - 2, w - 2)
        om, oo = magnitude[i], orientation[i]
        for j in range(w):
            om[j], oo[j] = _polar(ox[j], oy[j])


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _sobel_at(above, row, below, gx, gy, at, j, left, right):
    """``gx[at]`` and ``gy[at]``: the gradient at column ``j`` of the three rows, ``left`` and ``right`` beside it."""
    gx[at] = _CENTRE * (row[right] - row[left]) + _SIDE * ((above[right] - above[left]) + (below[right] - below[left]))
    gy[at] = (_CENTRE * below[j] + _SIDE * (below[left] + below[right])) - (
        _CENTRE * above[j] + _SIDE * (above[left] + above[right])
    )


@njit(cache=True, nogil=True, error_model="numpy")
def _gradient_at_pixels(grey, x, y, out):
    """Fill ``out`` (4, m): grey, gx, gy and magnitude at pixels (x, y), as `_gradient_pass` computes them."""
    h, w = grey.shape
    for k in range(x.size):
        i, j = int(y[k]), int(x[k])
        above = grey[i - 1 if i > 0 else 1]
        row = grey[i]
        below = grey[i + 1 if i < h - 1 else h - 2]
        left = j - 1 if j > 0 else 1
        right = j + 1 if j < w - 1 else w - 2
        _sobel_at(above, row, below, out[1], out[2], k, j, left, right)
        out[0, k] = row[j]
        out[3, k] = np.sqrt(out[1, k] * out[1, k] + out[2, k] * out[2, k])  # as in `_polar`


@njit(cache=True, nogil=True, error_model="numpy")
def _subsample(image, step):
    """``image[::step, ::step]`` as a new contiguous float32 vector (row by row)."""
    h, w = image.shape
    values = np.empty(((h + step - 1) // step) * ((w + step - 1) // step), np.float32)
    k = 0
    for i in range(0, h, step):
        for j in range(0, w, step):
            values[k] = image[i, j]
            k += 1
    return values


@njit(cache=True, nogil=True, error_model="numpy")
def _subsample_median(image, step):
    """``np.median(image[::step, ::step])`` of a non-negative float32 image, by radix selection.

    Non-negative float32 values sort as their bit patterns do (as unsigned
    integers), so the k-th smallest is found digit by digit (11, 11 and 10
    bits from the top), each pass keeping only the values whose leading
    digits match: linear time, no sort. A NaN anywhere gives NaN, as
    np.median does.
    """
    values = _subsample(image, step)
    for v in values:
        if v != v:
            return np.float32(np.nan)
    n = values.size
    half = n // 2
    upper = _select(values.view(np.uint32), half)
    if n % 2 == 1:
        return upper
    # The value of rank half - 1: the largest below `upper`, unless `upper` repeats down there.
    below, lower = 0, _F0
    for v in values:
        if v < upper:
            below += 1
            lower = max(lower, v)
    if below < half:
        lower = upper
    return (lower + upper) / np.float32(2.0)


@njit(cache=True, nogil=True, error_model="numpy")
def _subsample_rank(image, step, fraction):
    """The value of rank ``int(fraction * (n - 1))`` in ``image[::step, ::step]`` (n values, non-negative float32)."""
    values = _subsample(image, step)
    return _select(values.view(np.uint32), int(fraction * (values.size - 1)))


@njit(cache=True, nogil=True, error_model="numpy")
def _select(bits, rank):
    """The float32 whose bit pattern has ``rank`` (0-based) among ``bits`` (uint32, non-negative floats)."""
    candidates = bits
    for shift, width in ((21, 11), (10, 11), (0, 10)):
        mask = (1 << width) - 1
        counts = np.zeros(1 << width, np.int64)
        for b in candidates:
            counts[(b >> shift) & mask] += 1
        digit = 0
        while rank >= counts[digit]:
            rank -= counts[digit]
            digit += 1
        kept = np.empty(counts[digit], np.uint32)
        k = 0
        for b in candidates:
            if (b >> shift) & mask == digit:
                kept[k] = b
                k += 1
        candidates = kept
    return candidates[:1].view(np.float32)[0]
