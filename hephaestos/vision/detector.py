"""The straight-line detector of seed 000, 6.5-6.6: the public entry.

``detect_lines`` turns a preprocessed grey image into line segments with
their line-support regions and attributes; ``Detection.to_drawing`` turns
that into the data contract's ``LineDrawing``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hephaestos.models import Line, LineAttributes, LineDrawing, Provenance
from hephaestos.vision.fit import fit_region_pixels
from hephaestos.vision.gradient import Gradient, as_grey, compute_gradient
from hephaestos.vision.regions import region_pixels

__all__ = ["DETECTOR_NAME", "Detection", "detect_lines"]

DETECTOR_NAME = "hephaestos.vision.detect_lines"

# Columns of the fit that the detector adds to the attribute columns.
_FIT_COLUMNS = ("sigma_slope", "sigma_intercept", "fit_rms")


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
    """

    endpoints: np.ndarray
    attributes: dict[str, Any]
    labels: np.ndarray
    gradient: Gradient
    parameters: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.endpoints)

    def to_drawing(self, *, source: str | None = None, source_digest: str | None = None) -> LineDrawing:
        """The detection as a `LineDrawing` (ids 1..n in row order).

        The models are built with ``model_construct``: every value comes from
        this detector with the types the models declare, so validating them
        again would only cost time.

        Parameters
        ----------
        source : str, optional
            Name of the source image, for the provenance.
        source_digest : str, optional
            ``'sha256:<hex>'`` of the source image's pixel data.
        """
        height, width = self.labels.shape
        columns = {name: _python_values(value) for name, value in self.attributes.items()}
        names = list(columns)
        rows = list(zip(*columns.values())) if names else [()] * len(self)
        lines = [
            Line.model_construct(
                id=k,
                x1=x1,
                y1=y1,
                x2=x2,
                y2=y2,
                attributes=LineAttributes.model_construct(**dict(zip(names, row))),
            )
            for k, (x1, y1, x2, y2), row in zip(range(1, len(self) + 1), self.endpoints.tolist(), rows)
        ]
        provenance = Provenance(
            detector=DETECTOR_NAME, parameters=dict(self.parameters), source=source, source_digest=source_digest
        )
        return LineDrawing.model_construct(width=width, height=height, lines=lines, provenance=provenance)


def detect_lines(
    grey: np.ndarray,
    *,
    n_sectors: int = 4,
    min_region_pixels: int = 9,
    min_gradient: float = 0.5,
    rotation: float = 0.0,
    two_schemes: bool = True,
    attributes: bool = True,
) -> Detection:
    """Find straight lines by line-support regions (seed 000, 6.5-6.6).

    Parameters
    ----------
    grey : (H, W) ndarray
        Preprocessed grey image (stretched and filtered; the detector does
        not filter). Converted to float32.
    n_sectors : int
        Number of gradient-orientation sectors per partition scheme.
    min_region_pixels : int
        Smallest line-support region that gets a line (thesis: 9).
    min_gradient : float
        Gradient-magnitude floor in grey levels per pixel: weaker pixels
        belong to no region.
    rotation : float
        Centre of sector 1 of the first scheme, degrees; the second scheme is
        turned by half a sector.
    two_schemes : bool
        Resolve two partition schemes offset by half a sector (default); False
        uses the first alone, which fragments lines on a sector border.
    attributes : bool
        Measure the attributes of seed 000, 6.7
        (`hephaestos.vision.attributes.measure_attributes`); False gives only
        the fit columns and ``n_pixels``.

    Returns
    -------
    Detection

    Raises
    ------
    ValueError
        For an image that is not 2-D and numeric, or a parameter out of range.

    References
    ----------
    seed 000, 6.5-6.7; J. B. Burns, A. R. Hanson, E. M. Riseman,
    "Extracting straight lines", IEEE PAMI 8(4), 1986.
    """
    parameters = _checked_parameters(
        n_sectors=n_sectors,
        min_region_pixels=min_region_pixels,
        min_gradient=min_gradient,
        rotation=rotation,
        two_schemes=two_schemes,
    )
    grey = as_grey(grey)
    gradient = compute_gradient(grey)
    pixels, pixel_labels, n_regions = region_pixels(gradient, **parameters)
    fit = fit_region_pixels(pixels, pixel_labels, n_regions, gradient)
    labels = pixels.image(pixel_labels)
    columns: dict[str, Any] = {"n_pixels": fit.n_pixels}
    if attributes:
        from hephaestos.vision.attributes import measure_attributes

        columns.update(measure_attributes(grey, gradient, labels, fit.endpoints))
    columns.update({name: getattr(fit, name) for name in _FIT_COLUMNS})
    return Detection(
        endpoints=fit.endpoints, attributes=columns, labels=labels, gradient=gradient, parameters=parameters
    )


def _checked_parameters(**parameters: Any) -> dict[str, Any]:
    """The parameters as plain Python values; ValueError naming a bad one."""
    n_sectors = parameters["n_sectors"]
    if isinstance(n_sectors, bool) or int(n_sectors) != n_sectors or not 2 <= n_sectors <= 63:
        raise ValueError(f"n_sectors must be an integer from 2 to 63, got {n_sectors!r}")
    min_pixels = parameters["min_region_pixels"]
    if isinstance(min_pixels, bool) or int(min_pixels) != min_pixels or min_pixels < 1:
        raise ValueError(f"min_region_pixels must be an integer of at least 1, got {min_pixels!r}")
    min_gradient = float(parameters["min_gradient"])
    if not np.isfinite(min_gradient) or min_gradient < 0:
        raise ValueError(f"min_gradient must be a finite number >= 0, got {parameters['min_gradient']!r}")
    rotation = float(parameters["rotation"])
    if not np.isfinite(rotation):
        raise ValueError(f"rotation must be a finite number of degrees, got {parameters['rotation']!r}")
    return {
        "n_sectors": int(n_sectors),
        "rotation": rotation % 360.0,
        "min_gradient": min_gradient,
        "min_region_pixels": int(min_pixels),
        "two_schemes": bool(parameters["two_schemes"]),
    }


def _python_values(column: Any) -> list:
    """A column as a list of plain Python values (lists for rows of 2-D arrays)."""
    if isinstance(column, np.ndarray):
        return column.tolist()
    return [value.tolist() if isinstance(value, np.ndarray) else value for value in column]
