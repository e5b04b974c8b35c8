"""The LineDrawing of a detection: built fast, and the same as the validated models."""

from __future__ import annotations

import numpy as np

from hephaestos.formats.d2d import read_d2d, write_d2d
from hephaestos.models import Line, LineAttributes, LineDrawing
from hephaestos.vision.detector import detect_lines
from hephaestos.vision.pipeline import detect_image
from tests.vision._edges import step_edge


def _by_model_construct(detection) -> list[Line]:
    """The lines as model_construct builds them, one call per line and attribute set."""
    columns = {name: (value.tolist() if isinstance(value, np.ndarray) else [v.tolist() for v in value])
               for name, value in detection.attributes.items()}
    rows = zip(*columns.values())
    return [
        Line.model_construct(id=k, x1=x1, y1=y1, x2=x2, y2=y2,
                             attributes=LineAttributes.model_construct(**dict(zip(columns, row))))
        for k, (x1, y1, x2, y2), row in zip(range(1, len(detection) + 1), detection.endpoints.tolist(), rows)
    ]


def test_drawing_equals_the_validated_and_the_model_construct_one(synthetic_scene):
    detected = detect_image(synthetic_scene(seed=3).image)
    drawing = detected.to_drawing()
    assert len(drawing.lines) == len(detected.detection) > 100
    validated = LineDrawing.model_validate(drawing.model_dump())
    assert validated == drawing
    assert LineDrawing.model_validate_json(drawing.model_dump_json()) == drawing
    expected = _by_model_construct(detected.detection)
    assert drawing.lines == expected
    for line, other in zip(drawing.lines[:50], expected):
        # The same fields set, in the same order, with the values of the types the models declare.
        assert line.model_fields_set == other.model_fields_set
        assert line.attributes.model_fields_set == other.attributes.model_fields_set
        assert list(line.attributes.__dict__) == list(LineAttributes.model_fields)
        assert type(line.attributes.nfa_samples) is int and type(line.attributes.log10_nfa) is float
        assert type(line.attributes.neighbours) is list and type(line.id) is int
    assert repr(drawing.lines[0]) == repr(validated.lines[0])


def test_drawing_carries_the_noise_and_the_new_attributes_through_json_and_d2d(synthetic_scene):
    drawing = detect_image(synthetic_scene(seed=3).image).to_drawing()
    assert drawing.noise_sigma > 0 and drawing.gradient_noise > 0
    first = drawing.lines[0].attributes
    assert None not in (first.log10_nfa, first.nfa_samples, first.nfa_aligned, first.contrast_snr, first.steepness_snr)
    text = write_d2d(drawing)
    assert f"# noise: sigma={drawing.noise_sigma!r} gradient={drawing.gradient_noise!r}" in text.splitlines()
    back = read_d2d(text)
    assert back == drawing and write_d2d(back) == text


def test_a_detection_without_a_noise_level_gives_a_drawing_without_one():
    drawing = detect_lines(step_edge(30.0, 12.0)).to_drawing()
    assert drawing.noise_sigma is None and drawing.gradient_noise is None
    attributes = drawing.lines[0].attributes
    assert attributes.contrast_snr is None and attributes.log10_nfa is not None
    assert "# noise:" not in write_d2d(drawing)
    assert LineDrawing.model_validate(drawing.model_dump()) == drawing


def test_a_detection_without_lines_gives_an_empty_drawing():
    drawing = detect_lines(np.full((32, 32), 90.0, np.float32)).to_drawing()
    assert drawing.lines == [] and (drawing.width, drawing.height) == (32, 32)


def test_the_drawing_is_filed_in_the_oldest_generation_of_the_collector(synthetic_scene):
    # Its thousands of containers are not walked by young collections (models.collector_paused).
    import gc

    detected = detect_image(synthetic_scene(seed=3).image)
    enabled = gc.isenabled()
    try:
        gc.enable()
        gc.collect()
        drawing = detected.to_drawing()
        oldest = {id(o) for o in gc.get_objects(generation=2)}
        for line in drawing.lines[:: max(len(drawing.lines) // 50, 1)]:
            assert {id(line), id(line.attributes), id(line.attributes.neighbours), id(line.attributes.moments)} <= oldest
    finally:
        (gc.enable if enabled else gc.disable)()
