"""Synthetic ship-part scenes with exact ground truth.

A scene is what the survey camera of seed 000 (chapter 6, figure 7.1) sees
when it looks straight down on a ship section: groundplates joined by thin
butt seams, stiffeners (long T-bars: a top face and a shaded side face),
L-struts (a bright web top and a flange), short knee brackets and walls, all
of rusty raw steel of nearly one colour, so that most edges have only a few
grey levels of contrast (seed 000, 6.2: "the edges are straight and low
contrast", "a lot of spots on the metal"). Over the parts lie rust texture
(smooth noise), dark and bright spots (which are not edges), an illumination
ramp, defocus blur and Gaussian sensor noise; optionally the parts cast sharp
shadows (seed 000, 7.1: the one way a false long line arises).

The scene is a painter's model: convex polygons of constant grey, painted in
order over a plate of the base grey, plus shadow polygons that darken what
lies below their caster. The image is rendered from the polygons at 8x8
sub-samples per pixel and area-averaged, and the truth is computed from the
same polygons exactly: every polygon edge (and shadow edge) is cut where it
crosses any other polygon, each piece is classified by the greys just beside
it, and the pieces where the grey changes by at least
``SceneSpec.truth_min_contrast`` are joined into segments. Truth and image
agree to a fraction of a pixel: the mid-grey crossing of a clean image lies
a median 0.04-0.07 px from the truth edge, 95 % within 0.13 px
(``tests/simulation/test_scenes.py``).

The parts are placed by `hephaestos.simulation._scene_layout`, the image
is rendered by `hephaestos.simulation._scene_render` (whose noise model,
:func:`apply_noise_model`, rendered workpieces share) and the truth is cut
by `hephaestos.simulation._scene_truth`; :class:`SceneSpec`
(`hephaestos.simulation._scene_spec`) holds every parameter.

Greys are drawn so that every designed edge (a face against the plate, the
two faces of one part, a part against the part it abuts) steps by
``contrast_min`` to ``contrast_max``. Where a part crosses a seam, or meets
its own shadow, the step can fall outside that range: on default scenes at
least 95 % of the truth length is within it (with shadows, about 90 %).

Examples
--------
>>> scene = make_scene(SceneSpec(width=128, height=96, seed=3))
>>> scene.image.shape, scene.image.dtype.name
((96, 128), 'uint8')
>>> scene.truth_segments.shape[1]
4
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hephaestos.models import Line, LineAttributes, LineDrawing, Provenance
from hephaestos.simulation._scene_layout import _build_layout
from hephaestos.simulation._scene_render import _render, apply_noise_model
from hephaestos.simulation._scene_spec import Parts, SceneSpec
from hephaestos.simulation._scene_truth import _truth_segments

__all__ = ["GENERATOR_NAME", "Parts", "SceneSpec", "Scene", "apply_noise_model", "make_scene", "write_scene"]

GENERATOR_NAME = "hephaestos.synth"


@dataclass(frozen=True)
class Scene:
    """A rendered scene and its ground truth.

    Attributes
    ----------
    image : (H, W) ndarray of uint8
        The camera image.
    truth : LineDrawing
        Every visible straight edge, clipped to the image (to the outer
        border of its pixels, -0.5 .. W - 0.5), none shorter than 1 px. Each
        line carries the nominal ``grey_left``, ``grey_right``, ``contrast``
        (length-weighted means of the grey steps along it) and
        ``orientation`` (towards the darker side) of the edge, before texture,
        ramp, blur and noise, and an extra attribute ``part``: ``seam``,
        ``wall``, ``stiffener``, ``l_strut``, ``bracket`` or ``shadow``.
    spec : SceneSpec
        What made it.
    truth_segments : (m, 4) ndarray of float64
        The truth lines' ``x1, y1, x2, y2``, row k for line id k + 1,
        unrounded (the drawing rounds to 1e-6 px).
    """

    image: np.ndarray
    truth: LineDrawing
    spec: SceneSpec
    truth_segments: np.ndarray = field(repr=False)


def make_scene(spec: SceneSpec | None = None, **overrides) -> Scene:
    """Generate a synthetic ship-part scene and its exact line drawing.

    Parameters
    ----------
    spec : SceneSpec, optional
        The scene; default ``SceneSpec()`` (512x512, contrast 6-25, noise 4,
        blur 1.2).
    **overrides
        Fields that replace those of ``spec`` (validated), e.g. ``seed=4``.

    Returns
    -------
    Scene

    Notes
    -----
    Deterministic for a spec: the layout, the greys, the texture and the noise
    draw from independent streams of one seed, so changing ``noise`` leaves
    the layout as it was.

    References
    ----------
    seed 000, 6.2 and 7.1 (what the scenes look like).
    """
    spec = spec or SceneSpec()
    if overrides:
        base = spec.model_dump(exclude={"width", "height"} if "size" in overrides else None)
        spec = SceneSpec.model_validate({**base, **overrides})
    layout_rng, texture_rng, noise_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(spec.seed).spawn(3))
    layout = _build_layout(spec, layout_rng)
    image = _render(layout, spec, texture_rng, noise_rng)
    segments, columns = _truth_segments(layout, spec)
    return Scene(image=image, truth=_drawing(segments, columns, spec), spec=spec, truth_segments=segments)


def write_scene(scene: Scene, image_path: str | os.PathLike[str], truth_path: str | os.PathLike[str]) -> LineDrawing:
    """Write the scene's image (PNG) and its truth drawing (``.json`` or ``.d2d``), each whole or not at all.

    The truth's provenance names the image file and carries its digest as
    :func:`hephaestos.vision.imageio.load_image` will read it, so a detected
    drawing of the file and its truth can be paired.

    Parameters
    ----------
    scene : Scene
    image_path : path-like
        Destination of the image; must end in ``.png`` (lossless 8-bit grey).
    truth_path : path-like
        Destination of the truth line drawing.

    Returns
    -------
    LineDrawing
        The truth as written.

    Raises
    ------
    ValueError
        When ``image_path`` does not end in ``.png`` or ``truth_path`` has an
        unknown extension (the message names the path).
    OSError
        When a file cannot be written; the destination is left as it was.
    """
    from hephaestos.atomic import write_atomic
    from hephaestos.formats.png import encode_png
    from hephaestos.formats.drawing import drawing_suffix, write_drawing
    from hephaestos.vision.imageio import image_digest

    image_path, truth_path = Path(image_path), Path(truth_path)
    if image_path.suffix.lower() != ".png":
        raise ValueError(f"{image_path}: a scene image is written as PNG; name it *.png")
    drawing_suffix(truth_path)
    png = encode_png(scene.image, image_path)
    provenance = scene.truth.provenance.model_copy(
        update={"source": image_path.name, "source_digest": image_digest(scene.image.astype(np.float32))}
    )
    truth = scene.truth.model_copy(update={"provenance": provenance})
    write_atomic(image_path, png)
    write_drawing(truth, truth_path)
    return truth


def _drawing(segments: np.ndarray, columns: dict, spec: SceneSpec) -> LineDrawing:
    """The truth as a LineDrawing with nominal attributes and the part each edge belongs to."""
    lines = [
        Line(
            id=k + 1,
            x1=round(float(s[0]), 6),  # 1e-6 px: exact for any use, and readable
            y1=round(float(s[1]), 6),
            x2=round(float(s[2]), 6),
            y2=round(float(s[3]), 6),
            attributes=LineAttributes(
                grey_left=round(float(columns["grey_left"][k]), 3),
                grey_right=round(float(columns["grey_right"][k]), 3),
                contrast=round(float(columns["contrast"][k]), 3),
                orientation=round(float(columns["orientation"][k]), 3),
                part=str(columns["part"][k]),
            ),
        )
        for k, s in enumerate(segments)
    ]
    provenance = Provenance(detector=GENERATOR_NAME, parameters=spec.model_dump(mode="json"))
    return LineDrawing(width=spec.width, height=spec.height, lines=lines, provenance=provenance)
