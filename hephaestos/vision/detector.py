"""The straight-line detector of seed 000, 6.5-6.6: the public entry.

``detect_lines`` turns a preprocessed grey image into line segments with
their line-support regions and attributes; ``Detection.to_drawing`` turns
that into the data contract's ``LineDrawing``.

The steps (defaults in brackets):

1. Gradient by 3x3 Sobel masks / 8 (`hephaestos.vision.gradient`).
2. Gradient floor [1.3 x the image's median gradient magnitude, so it
   follows the noise and ignores stretching] and gradient-magnitude ridges
   (non-maximum suppression across the edge) [on].
3. Sector images of two partition schemes offset by half a sector [8
   sectors, sector 1 centred on 0 degrees]; line-support regions are
   8-connected pixels of one sector, which may jump gaps of up to [4] px
   along the sector's line direction from pixels stronger than [1.15 x]
   the floor (`hephaestos.vision.regions`).
4. Burns's resolution of the two schemes: each pixel votes for the longer
   of its two regions, regions with more than half of the votes are kept;
   regions of fewer than [9] pixels are dropped.
5. Least squares line through each region, weighted by squared gradient
   magnitude [on], with the uncertainty of eqs. 6.11-6.12 and endpoints at
   the extreme projections of the region's pixels, lengthened by [1] px at
   each end (`hephaestos.vision.fit`). A region whose pixels lie [0.8] px
   or more (RMS) from its line holds two parallel edges: it is cut along
   the line and both halves are fitted again.
5c. On a faint scene (its strong edges near the noise; needs ``noise``) a
   coarse pass on the half-size image adds the edges the fine scale broke
   into noise, as full-size regions of their own
   (`hephaestos.vision.coarse`). Given ``noise``, the other side of each
   thin bar whose one side a line holds (`hephaestos.vision.bars`): on a
   faint scene both sides moved onto their edges, on a clear one for the
   lines of 16 px or more, at less cost, and not moved.
5d. Each line's ends carried out to where its edge's gradient fades and, given ``noise``, as far as it goes
   on significantly (`hephaestos.vision.ends`); on a clear scene for the lines of 16 px or more, at less cost.
5e. Given ``noise``: pieces of one edge joined across gaps (`hephaestos.vision.bridges`).
6. The attributes of 6.7 (`hephaestos.vision.attributes`), the significance
   of each line (`hephaestos.vision.significance`) and, given the image's
   noise level (`hephaestos.vision.noise`), its contrast and steepness
   relative to the noise.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from itertools import repeat
from typing import Any

import numpy as np

from hephaestos.models import Line, LineAttributes, LineDrawing, Provenance, collector_paused, construct_from_columns
from hephaestos.vision._detector_parameters import checked_parameters
from hephaestos.vision.bars import add_bar_sides
from hephaestos.vision.bridges import bridge_gaps
from hephaestos.vision.coarse import add_coarse_regions
from hephaestos.vision.ends import (
    CLEAR_LONG_GAP, CLEAR_LONG_STRIDE, CLEAR_MIN_LENGTH, CLEAR_STRENGTH_SAMPLES, DEFAULT_LONG_GAP, extend_ends,
)
from hephaestos.vision.fit import LineFit, fit_region_pixels, split_two_band_regions
from hephaestos.vision.gradient import Gradient, as_grey, compute_gradient, gradient_at, magnitude_median
from hephaestos.vision.noise import NoiseLevel
from hephaestos.vision.regions import ActivePixels, region_pixels
from hephaestos.vision.significance import DEFAULT_NFA_SPACING

__all__ = [
    "DEFAULT_BRIDGE_FACTOR",
    "DEFAULT_END_EXTENSION",
    "DEFAULT_FLOOR_FACTOR",
    "DEFAULT_SPLIT_RMS",
    "DETECTOR_NAME",
    "Detection",
    "detect_lines",
]

DETECTOR_NAME = "hephaestos.vision.detect_lines"

# Columns of the fit that the detector adds to the attribute columns.
_FIT_COLUMNS = ("sigma_slope", "sigma_intercept", "fit_rms")

# The parameters that go to `region_pixels`.
_REGION_PARAMETERS = (
    "n_sectors",
    "rotation",
    "min_gradient",
    "min_region_pixels",
    "two_schemes",
    "ridges",
    "bridge",
    "bridge_gradient",
)

#: Default factor of the automatic gradient floor: 1.3 times the median
#: gradient magnitude, and of the bridge floor: 1.15 times that (1.5 times
#: the median). The highest floor at which recall is still flat, for the
#: fewest false lines; bridges from weaker pixels would let chains of noise
#: join into regions that span the image and swallow the edges in them
#: (docs/benchmarks.md, "Figures behind choices in the code").
DEFAULT_FLOOR_FACTOR = 1.3
DEFAULT_BRIDGE_FACTOR = 1.15

#: Default lengthening of each line at both ends (px); see `detect_lines`.
DEFAULT_END_EXTENSION = 1.0

#: Default RMS distance (px) of a region's pixels from its line from which
#: the region is cut in two along the line (two parallel edges; see
#: `hephaestos.vision.fit.split_two_band_regions`). One straight edge's ridge
#: pixels scatter by about 0.3-0.5 px, those of two edges d px apart by about
#: d / 2. 0.8 is in the middle of the range that gains the same recall, and
#: a lower threshold would cut more single noisy edges (docs/benchmarks.md,
#: "Figures behind choices in the code").
DEFAULT_SPLIT_RMS = 0.8


@dataclass(frozen=True)
class Detection:
    """The lines found in one image, with their regions.

    Attributes
    ----------
    endpoints : (n, 4) ndarray of float64
        ``x1, y1, x2, y2`` per line; line id k is row k - 1. Walking from
        endpoint 1 to endpoint 2 (image shown with y down), the darker side
        is on the right.
    attributes : dict of str to ndarray
        Per-line columns named as `LineAttributes` fields (``neighbours`` is
        a list of int arrays of line ids).
    labels : (H, W) ndarray of int32
        0 = no region, k = the line-support region of line id k.
    gradient : Gradient
        The gradient images the regions were made from.
    parameters : dict
        Every parameter as used, for `Provenance`.
    noise : NoiseLevel or None
        The image's noise level the SNR columns were measured against, if
        it was given.
    """

    endpoints: np.ndarray
    attributes: dict[str, Any]
    labels: np.ndarray
    gradient: Gradient
    parameters: dict[str, Any] = field(default_factory=dict)
    noise: NoiseLevel | None = None

    def __len__(self) -> int:
        return len(self.endpoints)

    def to_drawing(self, *, source: str | None = None, source_digest: str | None = None) -> LineDrawing:
        """The detection as a `LineDrawing` (ids 1..n in row order).

        The lines and their attributes are built by
        `hephaestos.models.construct_from_columns`, unvalidated: every value
        comes from this detector with the types the models declare, so
        validating them again would only cost time.

        Parameters
        ----------
        source : str, optional
            Name of the source image, for the provenance.
        source_digest : str, optional
            ``'sha256:<hex>'`` of the source image's pixel data.
        """
        height, width = self.labels.shape
        count = len(self)
        # One pause of the collector over every container the drawing makes,
        # the lists of the columns included (see `collector_paused`).
        with collector_paused():
            columns = {name: _python_values(value) for name, value in self.attributes.items()}
            attributes = construct_from_columns(LineAttributes, columns, count)
            x1, y1, x2, y2 = self.endpoints.T.tolist() if count else ([], [], [], [])
            lines = construct_from_columns(
                Line, {"id": range(1, count + 1), "x1": x1, "y1": y1, "x2": x2, "y2": y2, "attributes": attributes},
                count,
            )
        provenance = Provenance(
            detector=DETECTOR_NAME, parameters=dict(self.parameters), source=source, source_digest=source_digest
        )
        noise = {} if self.noise is None else {"noise_sigma": self.noise.sigma, "gradient_noise": self.noise.gradient}
        return LineDrawing.model_construct(width=width, height=height, lines=lines, provenance=provenance, **noise)


def detect_lines(
    grey: np.ndarray,
    *,
    n_sectors: int = 8,
    min_region_pixels: int = 9,
    min_gradient: float | None = None,
    floor_factor: float = DEFAULT_FLOOR_FACTOR,
    rotation: float = 0.0,
    two_schemes: bool = True,
    ridges: bool = True,
    bridge: int = 4,
    bridge_factor: float = DEFAULT_BRIDGE_FACTOR,
    weighted_fit: bool = True,
    end_extension: float = DEFAULT_END_EXTENSION,
    split_rms: float = DEFAULT_SPLIT_RMS,
    attributes: bool = True,
    nfa_spacing: float = DEFAULT_NFA_SPACING,
    noise: NoiseLevel | None = None,
    coarse: bool | None = None,
    bars: bool | None = None,
    ends: bool | None = None,
    bridges: bool | None = None,
) -> Detection:
    """Find straight lines by line-support regions (seed 000, 6.5-6.6).

    Parameters
    ----------
    grey : (H, W) ndarray
        Preprocessed grey image (stretched and filtered; the detector does
        not filter). Converted to float32.
    n_sectors : int
        Number of gradient-orientation sectors per partition scheme (2..63).
        The thesis used 4; 8 separates edges that meet at 30-45 degrees
        (brackets, struts) and, with ridges and bridges, finds more.
    min_region_pixels : int
        Smallest line-support region that gets a line (thesis: 9).
    min_gradient : float, optional
        Gradient-magnitude floor in grey levels per pixel: weaker pixels
        belong to no region. Default: ``floor_factor`` times the image's
        median gradient magnitude (see `magnitude_median`), which follows the
        image's noise and does not change when it is stretched.
    floor_factor : float
        Factor of the automatic floor (default 1.3).
    rotation : float
        Centre of sector 1 of the first scheme, degrees; the second scheme is
        turned by half a sector.
    two_schemes : bool
        Resolve two partition schemes offset by half a sector (default); False
        uses the first alone, which fragments lines on a sector border.
    ridges : bool
        Restrict regions to gradient-magnitude ridges (default True).
    bridge : int
        Gap (px) along its line direction that a region may jump (default 4;
        0 = plain connectivity).
    bridge_factor : float
        Only pixels stronger than ``bridge_factor`` times the floor start a
        bridge (default 1.15), so that bridges join the pieces of an edge
        but rarely chains of noise pixels.
    weighted_fit : bool
        Weight each pixel by its squared gradient magnitude in the least
        squares fit (default True), so strong edge pixels count more than
        noise pixels that joined the region.
    end_extension : float
        Lengthen each line by this much (px) at both ends beyond the extreme
        projections of its pixel centres (default 1.0): half a pixel because
        the end pixels have an extent, and half a pixel for the blurred end
        of an edge, where the gradient falls below the floor or its
        orientation turns toward the edge that meets it.
    split_rms : float
        Cut a region whose pixels lie at least this far (RMS, px) from its
        fitted line in two along the line, and fit both halves (default
        0.8; 0 never cuts): two parallel edges of one polarity a few pixels
        apart, blurred into one wandering ridge, then give two lines instead
        of one between them that matches neither.
    attributes : bool
        Measure the attributes of seed 000, 6.7
        (`hephaestos.vision.attributes.measure_attributes`); False gives only
        ``n_pixels`` and the fit columns.
    nfa_spacing : float
        Spacing (px) of the samples over each line's rectangle from which its
        significance ``log10_nfa`` is counted (default 2, for the default
        preprocessing's Gaussian of sigma 1.4; see
        `hephaestos.vision.significance` and, for other filters,
        `hephaestos.vision.noise.sample_spacing`).
    noise : NoiseLevel, optional
        The noise level of the image before smoothing, in ``grey``'s units
        (`hephaestos.vision.noise.measure_noise`; `hephaestos.vision.pipeline.detect_image`
        measures it). With it, the attributes include ``contrast_snr =
        contrast / noise.sigma`` and ``steepness_snr = steepness /
        noise.gradient``; without, they are not measured. The detector does
        not measure it itself: ``grey`` is smoothed, and the noise is
        measured before that.
    coarse : bool, optional
        Run the coarse pass (`hephaestos.vision.coarse.coarse_regions`):
        detect on the half-size image too and add, after the fine lines, the
        significant coarse lines on pixels no fine region holds. Default
        (None): when ``noise`` is given and the scene's strong edges stand
        near it (`hephaestos.vision.coarse.edge_snr` below
        `~hephaestos.vision.coarse.DEFAULT_COARSE_EDGE_SNR`), so that a clear
        scene pays nothing; the parameters record what was chosen.
    bars : bool, optional
        Look for the other side of every thin bar whose one side a line holds
        (`hephaestos.vision.bars`; needs ``noise``), both sides moved onto
        their edges. Default (None): whenever ``noise`` is given; where the
        coarse pass does not run, the clear scene's test (fewer lines tested,
        at less cost, no move: `hephaestos.vision.bars`).
    ends : bool, optional
        Carry each line's ends out to where its edge's gradient fades
        (`hephaestos.vision.ends`). Default (None): on every scene, with the
        long walk given ``noise``; where the coarse pass does not run, for
        the lines of `~hephaestos.vision.ends.CLEAR_MIN_LENGTH` or more, with
        the clear scene's stride and gap.
    bridges : bool, optional
        Join two pieces of one edge across their gap (`hephaestos.vision.bridges`;
        needs ``noise``). Default (None): whenever ``noise`` is given.

    Returns
    -------
    Detection

    Raises
    ------
    ValueError
        For an image that is not 2-D and numeric, a parameter out of range
        (the message names the parameter), or ``bars`` or ``bridges`` True
        without ``noise``.

    References
    ----------
    seed 000, 6.5-6.7; J. B. Burns, A. R. Hanson, E. M. Riseman,
    "Extracting straight lines", IEEE PAMI 8(4), 1986.

    Examples
    --------
    >>> import numpy as np
    >>> image = np.full((64, 64), 100.0, np.float32)
    >>> image[:, 32:] += 20.0  # a vertical step edge between x = 31 and 32
    >>> found = detect_lines(image, attributes=False)
    >>> longest = np.argmax(np.hypot(*(found.endpoints[:, 2:] - found.endpoints[:, :2]).T))
    >>> [round(float(v), 1) for v in found.endpoints[longest]]
    [31.5, -0.5, 31.5, 63.5]
    """
    parameters = checked_parameters(
        n_sectors=n_sectors,
        min_region_pixels=min_region_pixels,
        min_gradient=min_gradient,
        floor_factor=floor_factor,
        rotation=rotation,
        two_schemes=two_schemes,
        ridges=ridges,
        bridge=bridge,
        bridge_factor=bridge_factor,
        weighted_fit=weighted_fit,
        end_extension=end_extension,
        split_rms=split_rms,
        nfa_spacing=nfa_spacing,
        coarse=coarse,
        bars=bars,
        ends=ends,
        bridges=bridges,
    )
    if noise is not None and not isinstance(noise, NoiseLevel):
        raise ValueError(f"noise must be a NoiseLevel or None, got {type(noise).__name__}")
    for step in ("bars", "bridges"):
        if parameters[step] and noise is None:
            raise ValueError(f"{step}=True needs the image's noise level: pass noise (measure_noise) or leave {step} unset")
    grey = as_grey(grey)
    gradient = compute_gradient(grey)
    if parameters["min_gradient"] is None:
        parameters["min_gradient"] = parameters["floor_factor"] * magnitude_median(gradient)
    parameters["bridge_gradient"] = parameters["bridge_factor"] * parameters["min_gradient"]
    region_options = {key: parameters[key] for key in _REGION_PARAMETERS}
    pixels, pixel_labels, n_regions = region_pixels(gradient, **region_options)
    # Grey and gradient at the region pixels, computed once for the fits and the
    # attributes from grey's 3x3 neighbourhoods (the bits of `gradient`): reading
    # four images at scattered pixels was most of the cost of those steps.
    values = gradient_at(grey, pixels.x, pixels.y)
    weights = np.square(values[3], dtype=np.float64) if parameters["weighted_fit"] else None
    fit = fit_region_pixels(
        pixels, pixel_labels, n_regions, gradient, weights=weights, extend=parameters["end_extension"],
        pixel_gradient=values[1:3],
    )
    if parameters["split_rms"] > 0:
        pixel_labels, n_regions, fit = _split_and_refit(
            pixels, pixel_labels, n_regions, weights, values, fit, gradient, parameters
        )
    if parameters["coarse"] is None:
        parameters["coarse"] = _faint_scene(gradient, noise)
    if parameters["coarse"]:
        pixels, pixel_labels, values, fit = add_coarse_regions(
            grey, gradient, pixels, pixel_labels, values, fit, parameters
        )
    if parameters["bars"] is None:
        parameters["bars"] = noise is not None
    if parameters["bars"]:  # on a clear scene the clear scene's test (bars.py), unless asked for
        pixels, pixel_labels, values, fit = add_bar_sides(
            grey, gradient, pixels, pixel_labels, values, fit, parameters, noise.gradient,
            clear=not (parameters["coarse"] or bars),
        )
    if parameters["ends"] is None:
        parameters["ends"] = True
    if parameters["ends"]:
        faint = bool(parameters["coarse"])  # on clear scenes both walks at less cost (ends.py)
        fit = replace(fit, endpoints=extend_ends(  # step 5d
            gradient, fit.endpoints, gradient_noise=getattr(noise, "gradient", None),
            sigma_slope=fit.sigma_slope, spacing=parameters["nfa_spacing"], n_sectors=parameters["n_sectors"],
            strength_samples=None if faint else CLEAR_STRENGTH_SAMPLES, min_length=0.0 if faint else CLEAR_MIN_LENGTH,
            long_stride=1 if faint else CLEAR_LONG_STRIDE, gap=DEFAULT_LONG_GAP if faint else CLEAR_LONG_GAP))
    if parameters["bridges"] is None:
        parameters["bridges"] = noise is not None
    if parameters["bridges"]:  # step 5e
        fit = replace(fit, endpoints=bridge_gaps(gradient, fit.endpoints, noise.gradient, spacing=parameters["nfa_spacing"],
                                                 n_sectors=parameters["n_sectors"]))
    labels = pixels.image(pixel_labels)
    columns: dict[str, Any] = {"n_pixels": fit.n_pixels}
    if attributes:
        from hephaestos.vision.attributes import measure_region_pixels

        measured = measure_region_pixels(
            grey, gradient, pixels, pixel_labels, labels, fit.endpoints, pixel_values=values,
            n_sectors=parameters["n_sectors"], nfa_spacing=parameters["nfa_spacing"],
        )
        columns.update(measured)
        if noise is not None:
            columns["contrast_snr"] = measured["contrast"] / noise.sigma
            columns["steepness_snr"] = measured["steepness"] / noise.gradient
    columns.update({name: getattr(fit, name) for name in _FIT_COLUMNS})
    return Detection(endpoints=fit.endpoints, attributes=columns, labels=labels, gradient=gradient,
                     parameters=parameters, noise=noise)


def _split_and_refit(pixels: ActivePixels, labels: np.ndarray, n_regions: int, weights: np.ndarray | None,
                     values: tuple[np.ndarray, ...], fit: LineFit, gradient: Gradient,
                     parameters: dict[str, Any]) -> tuple[np.ndarray, int, LineFit]:
    """Step 5b: cut regions that hold two parallel edges and fit again; the new labels, their number, the fit.

    The pixels of dropped halves keep their place in the pixel list with
    region 0, so nothing is copied. Every final region is fitted again (two
    compiled passes over the pixels); the regions that were not cut keep
    their pixels in the same order, so their sums and fits keep their bits.
    """
    labels, n_regions, half = split_two_band_regions(
        pixels, labels, n_regions, fit, min_rms=parameters["split_rms"], min_pixels=parameters["min_region_pixels"]
    )
    if half.any() or n_regions != len(fit.n_pixels):
        fit = fit_region_pixels(
            pixels, labels, n_regions, gradient, weights=weights, extend=parameters["end_extension"],
            pixel_gradient=values[1:3],
        )
    return labels, n_regions, fit


def _faint_scene(gradient: Gradient, noise: NoiseLevel | None) -> bool:
    """Whether the scene's edges stand near its noise, so that the coarse scale should help (needs the noise)."""
    from hephaestos.vision.coarse import DEFAULT_COARSE_EDGE_SNR, edge_snr

    return noise is not None and edge_snr(gradient, noise.gradient) < DEFAULT_COARSE_EDGE_SNR


def _python_values(column: Any) -> list:
    """A column as a list of plain Python values (lists for rows of 2-D arrays)."""
    if isinstance(column, np.ndarray):
        return column.tolist()
    if all(map(isinstance, column, repeat(np.ndarray))):
        return list(map(np.ndarray.tolist, column))  # one mapped C call per row, no bytecode
    return [value.tolist() if isinstance(value, np.ndarray) else value for value in column]
