"""The low-level vision pipeline: image files to detected lines (seed 000, 6.4-6.7).

:func:`detect_image` is the one place where the command line, the engine and
the benchmarks turn image frames into a :class:`~hephaestos.vision.detector.Detection`:
load and average the frames, check, stretch and filter them
(:func:`hephaestos.vision.preprocess.preprocess`), measure the noise of the
frames (:func:`hephaestos.vision.noise.measure_noise`), then detect lines with
their attributes (:func:`hephaestos.vision.detector.detect_lines`).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hephaestos.models import LineDrawing, Provenance
from hephaestos.vision.detector import Detection, detect_lines
from hephaestos.vision.imageio import image_digest, read_frames
from hephaestos.vision.noise import measure_noise, sample_spacing
from hephaestos.vision.preprocess import ImageRefused, PreprocessReport, preprocess

__all__ = ["ImageDetection", "detect_image", "survey_image"]

Frames = str | os.PathLike[str] | np.ndarray


@dataclass(frozen=True)
class ImageDetection:
    """The result of :func:`detect_image`.

    Attributes
    ----------
    detection : Detection
        Lines, attributes, regions and gradient.
    report : PreprocessReport
        What preprocessing measured and did.
    image : (H, W) ndarray of float32
        The preprocessed image the detector saw.
    raw : (H, W) ndarray of float32
        The averaged frames before preprocessing (for overlays).
    source : str or None
        Name of the source: the file, or the files joined by ``", "``.
    source_digest : str
        :func:`~hephaestos.vision.imageio.image_digest` of ``raw``.
    frames : int
        Number of frames averaged.
    samples : str or None
        How the samples of a file were scaled, when not by their type (a 12-bit camera's data
        in a 16-bit file); the drawing's provenance gives it as ``samples``.

    Notes
    -----
    It unpacks as the pair ``detection, report`` (the form the callers were
    first promised); :meth:`to_drawing` is the way to a drawing that also
    records the source digest and the preprocessing.
    """

    detection: Detection
    report: PreprocessReport
    image: np.ndarray
    raw: np.ndarray
    source: str | None
    source_digest: str
    frames: int
    samples: str | None = None

    def __iter__(self):
        return iter((self.detection, self.report))

    def to_drawing(self) -> LineDrawing:
        """The lines as a :class:`~hephaestos.models.LineDrawing`.

        The provenance holds the detector's parameters, plus ``frames`` and
        ``preprocess`` (the preprocessing report), so that a drawing says how
        it was made from which pixels.
        """
        drawing = self.detection.to_drawing(source=self.source, source_digest=self.source_digest)
        base = drawing.provenance
        parameters = {**base.parameters, "frames": self.frames, "preprocess": self.report.as_parameters()}
        if self.samples is not None:
            parameters["samples"] = self.samples
        provenance = Provenance(
            detector=base.detector, parameters=parameters, source=base.source, source_digest=base.source_digest
        )
        return drawing.model_copy(update={"provenance": provenance})


def detect_image(
    frames: Frames | Sequence[Frames],
    *,
    stretch: str = "auto",
    filter: str = "gaussian",
    preprocess_options: dict[str, Any] | None = None,
    source: str | None = None,
    **detector_options: Any,
) -> ImageDetection:
    """Detect the lines of one scene from one or several frames.

    Parameters
    ----------
    frames : path-like or (H, W) ndarray, or a sequence of them
        The frames of one scene (several are averaged, seed 000, 6.4).
    stretch, filter : str, optional
        Preprocessing choices of :func:`~hephaestos.vision.preprocess.preprocess`
        (defaults ``"auto"`` and ``"gaussian"``).
    preprocess_options : dict, optional
        Further keyword arguments of ``preprocess`` (``sigma``, ``min_mean``,
        ``check``, ...).
    source : str, optional
        Name of the source for the provenance (default: the file names).
    **detector_options
        Keyword arguments of :func:`~hephaestos.vision.detector.detect_lines`
        (``n_sectors``, ``min_region_pixels``, ``min_gradient``, ...). By
        default ``noise`` is measured on the averaged frames and
        ``nfa_spacing`` follows the preprocessing filter
        (:func:`~hephaestos.vision.noise.sample_spacing`).

    Returns
    -------
    ImageDetection

    Raises
    ------
    ImageError
        When a frame cannot be read or the frames differ in size.
    ImageRefused
        When the scene is too dark, too bright or too flat; the message
        starts with the source's name.
    ValueError
        For a bad preprocessing choice or detector parameter.
    """
    if isinstance(frames, (str, os.PathLike, np.ndarray)):
        frames = [frames]
    frames = list(frames)
    names = [os.fspath(f) if isinstance(f, (str, os.PathLike)) else f"frame {k}" for k, f in enumerate(frames, 1)]
    if source is None and all(isinstance(f, (str, os.PathLike)) for f in frames):
        source = ", ".join(names)
    averaged = read_frames(frames, names=names)
    raw = averaged.grey
    try:
        image, report = preprocess(raw, stretch=stretch, filter=filter, **(preprocess_options or {}))
    except ImageRefused as exc:
        raise ImageRefused(
            f"{source or 'image'}: {exc}", reason=exc.reason, mean=exc.mean, grey_range=exc.grey_range
        ) from None
    options = dict(detector_options)
    if "noise" not in options:
        options["noise"] = measure_noise(raw, report)
    if "nfa_spacing" not in options:
        options["nfa_spacing"] = sample_spacing(report.filter, report.sigma)
    detection = detect_lines(image, **options)
    return ImageDetection(
        detection=detection, report=report, image=image, raw=raw, source=source,
        source_digest=image_digest(raw), frames=len(frames), samples=averaged.note,
    )



def survey_image(*args: Any, **kwargs: Any) -> ImageDetection:
    """Deprecated name of :func:`detect_image` (the README of 0.1 showed it); use ``detect_image``."""
    warnings.warn("hephaestos.vision.pipeline.survey_image is now detect_image", DeprecationWarning, stacklevel=2)
    return detect_image(*args, **kwargs)
