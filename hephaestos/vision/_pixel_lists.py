"""Two labelled pixel lists merged into one in raster order: the detector's regions and the regions a pass adds.

The coarse pass (`hephaestos.vision.coarse`) and the bars' other sides
(`hephaestos.vision.bars`) add regions of their own after the detector's;
`merge_regions` lays both lists into one, in raster order, as the fits, the
label image and the attributes expect. Both lists are in raster order
already, so this is a merge, in two compiled passes: one finds where each
merged pixel comes from, one per array copies it there (a stable sort of the
two lists joined, and numpy's compress, concatenate and gather of each array,
cost about twice as much; docs/benchmarks.md, "Line detection").
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hephaestos.vision.regions import ActivePixels

__all__ = ["merge_regions"]

PixelList = tuple[ActivePixels, np.ndarray, tuple[np.ndarray, ...]]


def merge_regions(first: PixelList, second: PixelList) -> PixelList:
    """Two labelled pixel lists, each in raster order (labels already in the final ids), as one, in raster order.

    Each list is ``(pixels, labels, values)``: the pixels, their labels and
    arrays of one value per pixel (the same number of them in both). The
    first list's pixels of no region (label 0) are left out: a pixel of the
    second may be one of them. Of two pixels with the same index, the first
    list's comes first (the order of a stable sort of the two joined).
    """
    (p1, l1, v1), (p2, l2, v2) = first, second
    sources = _merged_sources(np.ascontiguousarray(l1), np.ascontiguousarray(p1.index),
                              np.ascontiguousarray(p2.index))
    firsts, seconds = (p1.index, p1.x, p1.y, l1, *v1), (p2.index, p2.x, p2.y, l2, *v2)
    index, x, y, labels, *values = (_gathered(np.ascontiguousarray(a), np.ascontiguousarray(b), sources,
                                              np.empty(len(sources), np.result_type(a, b)))
                                    for a, b in zip(firsts, seconds))
    return ActivePixels(index=index, x=x, y=y, shape=p1.shape), labels, tuple(values)


@njit(cache=True, nogil=True)
def _merged_sources(labels1, index1, index2):
    """Compiled: per merged pixel, its position in the first list (the labelled ones), or -1 - its position in
    the second; both lists ascending by index, the first's pixel first where the two hold the same index."""
    n1 = 0
    for k in range(labels1.size):
        n1 += labels1[k] > 0
    out = np.empty(n1 + index2.size, np.int64)
    i, j = 0, 0
    for m in range(out.size):
        while i < labels1.size and labels1[i] <= 0:
            i += 1
        if i < labels1.size and (j == index2.size or index1[i] <= index2[j]):
            out[m] = i
            i += 1
        else:
            out[m] = -1 - j
            j += 1
    return out


@njit(cache=True, nogil=True)
def _gathered(a, b, sources, out):
    """Compiled: ``out`` filled from ``a`` (positions >= 0 in ``sources``) and ``b`` (-1 - position)."""
    for m in range(sources.size):
        s = sources[m]
        out[m] = a[s] if s >= 0 else b[-1 - s]
    return out
