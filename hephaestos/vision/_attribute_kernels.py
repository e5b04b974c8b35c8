"""Compiled kernels of the line attributes (seed 000, 6.7); `hephaestos.vision.attributes` drives them.

Three walks over the labelled pixels in raster order add into each line's
row every sum its attributes need: two in `_region_columns` (counts, grey,
the gradient's resultant and the coordinate moments; then, in the frame of
the fitted line, the projections onto it) and one in `_profile` (the
orientation profile along the line: the measurement of straightness,
figure 6.14). The samples
beside each line are laid out by `_side_groups` and `_side_points` and
averaged by `_group_means` after ``cv2.remap`` has read them; `_neighbours`
lists the regions that touch. Each kernel writes into arrays its caller
allocates. The conventions (left normal, angles) are those of
`hephaestos.vision.attributes`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# A resultant (sum of weighted unit vectors) shorter than this is no direction.
_TINY = 1e-9
_DEGREES = 180.0 / np.pi


@njit(cache=True, nogil=True, inline="always")
def _u(index):
    """``index`` (never negative) as an unsigned integer: numba then skips its test for negative indices.

    Used in the loops over pixels (a line's row of sums indexed by the
    pixel's label, the label image by the pixel's neighbours), where the
    skipped tests are a measurable share of the time (docs/benchmarks.md,
    "Figures behind choices in the code").
    """
    return np.uint64(index)


# The kernels write into arrays the caller allocates: numba compiles functions
# that return large tuples of arrays several times more slowly.


@njit(cache=True, nogil=True, error_model="numpy")
def _region_columns(grey, gx, gy, magnitude, x, y, labels, endpoints, counts, sums, moments, orientation, frames,
                    extent, spread):
    """Per line: the sums and moments of its region, the orientation, the frame and the projections.

    Fills counts, sums (grey, -gx, -gy, magnitude), moments, orientation
    (NaN where there is no gradient at all), frames, extent and spread
    (the summed squared grey deviations and the summed ``|g . n|``).
    """
    _region_sums(grey, gx, gy, magnitude, x, y, labels, counts, sums, moments)
    for r in range(orientation.size):
        orientation[r] = _circular_mean(sums[r, 1], sums[r, 2])
    _line_frames(endpoints, orientation, frames)
    _projections(grey, gx, gy, x, y, labels, frames, sums[:, 0] / counts, extent, spread)


@njit(cache=True, nogil=True, error_model="numpy")
def _profile(gx, gy, x, y, labels, frames, extent, sums, orientation, left, right, pieces, min_piece, confidence,
             profile):
    """Fill ``profile`` (4, n): MOS, excess deviation, region length and width of every line.

    Fills in the orientation of regions without gradient (in place) first.
    """
    _fill_orientation(orientation, frames, left, right)
    _straightness(gx, gy, x, y, labels, frames, extent, sums, orientation, pieces, min_piece, confidence, profile)
    one = np.float32(1.0)
    for r in range(frames.shape[0]):
        # In float32, as the projections themselves.
        profile[2, r] = np.float32(extent[r, 1] - extent[r, 0]) + one
        profile[3, r] = np.float32(extent[r, 3] - extent[r, 2]) + one


@njit(cache=True, nogil=True, error_model="numpy")
def _region_sums(grey, gx, gy, magnitude, x, y, labels, counts, sums, moments):
    """Per region: pixel count; sums of grey, of ``(-gx, -gy)``, of the magnitude; the moments.

    Gradient's orientation is the direction of (-gx, -gy) and its magnitude
    their length, so magnitude * (cos, sin)(orientation) is (-gx, -gy): their
    sums are the resultant of the magnitude-weighted unit vectors. Moments
    are ``[n, sx, sy, sxx, sxy, syy]`` of the pixel centres, exact in float64.
    """
    for k in range(labels.size):
        line = labels[_u(k)] - 1
        if line < 0:  # a pixel of no line
            continue
        r = _u(line)
        counts[r] += 1
        sums[r, 0] += grey[_u(k)]
        sums[r, 1] += -np.float64(gx[_u(k)])
        sums[r, 2] += -np.float64(gy[_u(k)])
        sums[r, 3] += magnitude[_u(k)]
        u, v = x[_u(k)], y[_u(k)]
        moments[r, 1] += u
        moments[r, 2] += v
        moments[r, 3] += u * u
        moments[r, 4] += u * v
        moments[r, 5] += v * v
    for r in range(counts.size):
        moments[r, 0] = counts[r]


@njit(cache=True, nogil=True, error_model="numpy")
def _circular_mean(sum_c, sum_s):
    """Angle (degrees, [0, 360)) of a resultant; NaN where it vanishes."""
    if np.hypot(sum_c, sum_s) <= _TINY:
        return np.nan
    return (np.arctan2(sum_s, sum_c) * _DEGREES) % 360.0


@njit(cache=True, nogil=True, error_model="numpy")
def _line_frames(endpoints, orientation, frames):
    """Fill ``frames`` per line: ``x1, y1, dx, dy, nx, ny, length`` (unit direction, left normal ``(dy, -dx)``).

    A line of zero length takes the region's mean orientation turned by
    +90 degrees as its direction, so that its left normal is the mean
    orientation; a region without an orientation either takes the +x axis.
    """
    for r in range(endpoints.shape[0]):
        x1, y1, x2, y2 = endpoints[r, 0], endpoints[r, 1], endpoints[r, 2], endpoints[r, 3]
        vx, vy = x2 - x1, y2 - y1
        length = np.hypot(vx, vy)
        if length <= _TINY:
            theta = np.deg2rad(90.0 if np.isnan(orientation[r]) else orientation[r])
            dx, dy = -np.sin(theta), np.cos(theta)
        else:
            dx, dy = vx / length, vy / length
        frames[r, 0], frames[r, 1], frames[r, 2], frames[r, 3] = x1, y1, dx, dy
        frames[r, 4], frames[r, 5], frames[r, 6] = dy, -dx, length


@njit(cache=True, nogil=True, error_model="numpy")
def _projections(grey, gx, gy, x, y, labels, frames, grey_mean, extent, spread):
    """Fill per region: ``extent`` (t_lo, t_hi, s_lo, s_hi) along (t) and across (s, + on the left) its line,
    and ``spread``: the sum of squared grey deviations and the sum of ``|g . n|``.

    The projections are computed in float32, as the pieces of the
    orientation profile are cut from them (so a pixel on a piece's border
    stays in its piece).
    """
    extent[:, 0] = extent[:, 2] = np.inf
    extent[:, 1] = extent[:, 3] = -np.inf
    for k in range(labels.size):
        line = labels[_u(k)] - 1
        if line < 0:
            continue
        r = _u(line)
        dx, dy = np.float32(frames[r, 2]), np.float32(frames[r, 3])
        ox = np.float32(x[_u(k)]) - np.float32(frames[r, 0])
        oy = np.float32(y[_u(k)]) - np.float32(frames[r, 1])
        t = ox * dx + oy * dy
        s = ox * dy - oy * dx  # (ox, oy) . n_left with n_left = (dy, -dx)
        extent[r, 0] = min(extent[r, 0], t)
        extent[r, 1] = max(extent[r, 1], t)
        extent[r, 2] = min(extent[r, 2], s)
        extent[r, 3] = max(extent[r, 3], s)
        d = grey[_u(k)] - grey_mean[r]
        spread[0, r] += d * d
        spread[1, r] += abs(gx[_u(k)] * dy - gy[_u(k)] * dx)


@njit(cache=True, nogil=True, error_model="numpy")
def _side_groups(frames):
    """Where each group of samples starts (2n + 1,): group 2k holds the left samples of line k + 1, 2k + 1 its right."""
    n = frames.shape[0]
    first = np.zeros(2 * n + 1, np.int64)
    for r in range(n):
        m = max(int(np.ceil(frames[r, 6])) + 1, 2)
        first[2 * r + 1] = first[2 * r] + m
        first[2 * r + 2] = first[2 * r + 1] + m
    return first


@njit(cache=True, nogil=True, error_model="numpy")
def _side_points(frames, extent, offset, first, map_x, map_y):
    """Write the sample points of both sides of every line into the flat maps, group g from ``first[g]``."""
    for r in range(frames.shape[0]):
        m = first[2 * r + 1] - first[2 * r]
        step = frames[r, 6] / (m - 1)
        sx, sy = np.float32(step * frames[r, 2]), np.float32(step * frames[r, 3])
        for side in range(2):
            across = extent[r, 3] + offset if side == 0 else extent[r, 2] - offset
            x0 = np.float32(frames[r, 0] + across * frames[r, 4])
            y0 = np.float32(frames[r, 1] + across * frames[r, 5])
            at = first[2 * r + side]
            for j in range(m):
                map_x[at + j] = x0 + np.float32(j) * sx
                map_y[at + j] = y0 + np.float32(j) * sy


@njit(cache=True, nogil=True, error_model="numpy")
def _group_means(values, map_x, map_y, first, h, w, means):
    """Per group g: ``means[g]``, the mean of its samples inside the image, else of all of them.

    A group's points are evenly spaced on a segment (`_side_points`; its
    float32 coordinates too are monotonic in the step), so all of them are
    inside when both ends are: then the mean is the plain one, with the
    same sum, and the coordinates are not read (most lines).
    """
    for g in range(means.size):
        start, end = first[g], first[g + 1]
        if _inside(map_x[start], map_y[start], h, w) & _inside(map_x[end - 1], map_y[end - 1], h, w):
            total = 0.0
            for k in range(start, end):
                total += values[k]
            means[g] = total / (end - start)
            continue
        total, inside, n_in = 0.0, 0.0, 0
        for k in range(start, end):
            value = values[k]
            total += value
            # No branch: whether a sample is inside is data a branch predictor cannot guess.
            ok = _inside(map_x[k], map_y[k], h, w)
            inside += value if ok else 0.0
            n_in += ok
        means[g] = inside / n_in if n_in > 0 else total / (end - start)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _inside(x, y, h, w):
    """Whether the point (x, y) lies in an image h x w (pixel centres 0..w-1, 0..h-1)."""
    return (x >= 0) & (x <= w - 1) & (y >= 0) & (y <= h - 1)


@njit(cache=True, nogil=True, error_model="numpy")
def _fill_orientation(orientation, frames, left, right):
    """Give a region without gradient the line normal toward its darker side (in place)."""
    for r in range(orientation.size):
        if np.isnan(orientation[r]):
            sign = 1.0 if left[r] <= right[r] else -1.0
            orientation[r] = (np.arctan2(sign * frames[r, 5], sign * frames[r, 4]) * _DEGREES) % 360.0


@njit(cache=True, nogil=True, error_model="numpy")
def _straightness(gx, gy, x, y, labels, frames, extent, sums, orientation, pieces, min_piece, confidence, profile):
    """Orientation profile along each line: MOS and excess deviation (seed 000, 6.7, fig. 6.14).

    Region k's extent along its line, ``[t_lo, t_hi]``, is cut into
    ``nb = clip(floor((t_hi - t_lo + 1) / min_piece_length), 1, pieces)``
    equal pieces numbered from the beginning of the line; a pixel at ``t``
    is in piece ``floor((t - t_lo) nb / (t_hi - t_lo + 1))``, which is below
    ``nb`` because of the ``+ 1``. Per piece: the magnitude-weighted circular
    mean orientation, its deviation ``dev`` from the region's mean, and the
    standard error ``se`` of that mean, ``s / sqrt(n_eff)`` with
    ``s = sqrt(-2 ln R)`` the circular standard deviation of the
    orientations *within* the region's pieces (pooled mean resultant length
    R: the summed resultants of the pieces over the summed magnitude) and
    ``n_eff`` the piece's pixel count.

    Fills ``profile[0]`` and ``profile[1]`` with ``max(dev)`` and
    ``max(dev - confidence * se)`` per region, degrees (unused or empty
    pieces count as 0); ``sums[:, 3]`` is each region's summed magnitude.
    """
    n = frames.shape[0]
    scale = np.empty(n, np.float32)
    for r in range(n):
        span = np.float64(extent[r, 1]) - np.float64(extent[r, 0]) + 1.0
        nb = min(max(np.floor(span / min_piece), 1.0), pieces)
        scale[r] = np.float32(nb / span)
    c = np.zeros((n, pieces))
    s = np.zeros((n, pieces))
    count = np.zeros((n, pieces), np.int64)
    for k in range(labels.size):
        line = labels[_u(k)] - 1
        if line < 0:
            continue
        r = _u(line)
        ox = np.float32(x[_u(k)]) - np.float32(frames[r, 0])
        oy = np.float32(y[_u(k)]) - np.float32(frames[r, 1])
        t = ox * np.float32(frames[r, 2]) + oy * np.float32(frames[r, 3])
        piece = _u(min(int((t - extent[r, 0]) * scale[r]), pieces - 1))  # >= 0, so truncation is floor
        c[r, piece] += -np.float64(gx[_u(k)])
        s[r, piece] += -np.float64(gy[_u(k)])
        count[r, piece] += 1
    resultant = np.empty(pieces)
    for r in range(n):
        pooled = 0.0
        for q in range(pieces):
            resultant[q] = np.sqrt(c[r, q] * c[r, q] + s[r, q] * s[r, q])
            pooled += resultant[q]
        pooled /= sums[r, 3]
        spread = np.sqrt(-2.0 * np.log(min(max(pooled, _TINY), 1.0))) * _DEGREES
        worst, worst_excess = 0.0, 0.0
        for q in range(pieces):
            if resultant[q] > _TINY:  # a piece with no direction deviates by 0
                diff = np.arctan2(s[r, q], c[r, q]) * _DEGREES - orientation[r]
                dev = abs((diff + 180.0) % 360.0 - 180.0)
                se = spread / np.sqrt(count[r, q]) if count[r, q] > 0 else 0.0
                worst = max(worst, dev)
                worst_excess = max(worst_excess, dev - confidence * se)
        profile[0, r] = worst
        profile[1, r] = worst_excess


@njit(cache=True, nogil=True, error_model="numpy")
def _neighbours(label_image, index, x, labels, starts):
    """Sorted ids of the regions 8-adjacent to each region, as CSR: fills ``starts`` (n + 1,), returns the ids.

    Every labelled pixel is compared with its right, lower-left, lower and
    lower-right neighbour in the label image (the other four directions are
    the same pairs seen from the other end). The four comparisons are made
    without branches; only a pixel with a neighbour in another region (about
    one in ten) writes its pairs, keeping those that are. The pairs are then
    grouped by their smaller id, repeats dropped, and each pair goes to both
    regions' lists.
    """
    width = label_image.shape[1]
    flat = label_image.ravel()
    size = flat.size
    m = labels.size
    low = np.empty(4 * m + 1, np.int64)
    high = np.empty(4 * m + 1, np.int64)
    pairs = 0
    last = size - 1
    for k in range(m):
        a, p, col = labels[k], index[k], int(x[k])
        below = (p + width < size) & (a != 0)
        right, left = (col + 1 < width) & (a != 0), col > 0
        b1, b2 = flat[_u(min(p + 1, last))], flat[_u(min(p + width - 1, last))]
        b3, b4 = flat[_u(min(p + width, last))], flat[_u(min(p + width + 1, last))]
        o1 = right & (b1 != 0) & (b1 != a)
        o2 = below & left & (b2 != 0) & (b2 != a)
        o3 = below & (b3 != 0) & (b3 != a)
        o4 = below & right & (b4 != 0) & (b4 != a)
        if o1 | o2 | o3 | o4:  # about one pixel in ten
            pairs = _keep_pair(low, high, pairs, a, b1, o1)
            pairs = _keep_pair(low, high, pairs, a, b2, o2)
            pairs = _keep_pair(low, high, pairs, a, b3, o3)
            pairs = _keep_pair(low, high, pairs, a, b4, o4)
    n = starts.size - 1
    unique = _unique_pairs(low[:pairs], high[:pairs], n)
    unique_low, unique_high = unique[:, 0], unique[:, 1]
    # Each region's list: first the smaller ids (pairs where it is the larger
    # one, in pair order), then the larger ones; both runs come out ascending.
    for q in range(unique_low.size):
        starts[unique_low[q]] += 1
        starts[unique_high[q]] += 1
    for r in range(1, n + 1):
        starts[r] += starts[r - 1]
    fill = np.empty(n + 1, np.int64)
    fill[1:] = starts[:-1]
    ids = np.empty(starts[n], np.int64)
    for q in range(unique_low.size):
        ids[fill[unique_high[q]]] = unique_low[q]
        fill[unique_high[q]] += 1
    for q in range(unique_low.size):
        ids[fill[unique_low[q]]] = unique_high[q]
        fill[unique_low[q]] += 1
    return ids


@njit(cache=True, nogil=True, error_model="numpy")
def _keep_pair(low, high, pairs, a, b, keep):
    """Write the pair (a, b) at ``pairs``; the count of pairs, one more when ``keep``."""
    low[pairs], high[pairs] = min(a, b), max(a, b)
    return pairs + keep


@njit(cache=True, nogil=True, error_model="numpy")
def _unique_pairs(low, high, n):
    """The distinct pairs (low < high) as rows of a (k, 2) array, sorted by low, then high.

    A bucket per low id, repeats marked per bucket, each bucket's few
    entries sorted by insertion: no global sort.
    """
    first = np.zeros(n + 2, np.int64)
    for q in range(low.size):
        first[low[q] + 1] += 1
    for r in range(1, n + 2):
        first[r] += first[r - 1]
    bucket = np.empty(low.size, np.int64)
    fill = first.copy()
    for q in range(low.size):
        bucket[fill[low[q]]] = high[q]
        fill[low[q]] += 1
    seen = np.zeros(n + 1, np.int64)  # seen[h] == l: pair (l, h) already kept
    out = np.empty((low.size, 2), np.int64)
    kept = 0
    for lo in range(1, n + 1):
        start = kept
        for q in range(first[lo], first[lo + 1]):
            h = bucket[q]
            if seen[h] != lo:
                seen[h] = lo
                # Insertion into the sorted run of this low id (a few entries).
                j = kept
                while j > start and out[j - 1, 1] > h:
                    out[j, 1] = out[j - 1, 1]
                    j -= 1
                out[j, 1] = h
                out[kept, 0] = lo
                kept += 1
    return out[:kept].copy()
