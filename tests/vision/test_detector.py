"""Tests of the public line detector (seed 000, 6.5-6.6) on scenes with known ground truth."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hephaestos.simulation.scoring import score_segments
from hephaestos.models import LineAttributes, LineDrawing
from hephaestos.vision.detector import DETECTOR_NAME, detect_lines
from hephaestos.vision.fit import fit_region_pixels
from hephaestos.vision.noise import NoiseLevel
from hephaestos.vision.preprocess import preprocess
from hephaestos.vision.regions import ActivePixels
from hephaestos.simulation.scenes import SceneSpec, make_scene
from tests.vision._edges import edge_segment, matches, step_edge, two_steps, two_steps_truth


def _longest(endpoints: np.ndarray) -> np.ndarray:
    lengths = np.hypot(endpoints[:, 2] - endpoints[:, 0], endpoints[:, 3] - endpoints[:, 1])
    return endpoints[np.argmax(lengths)]


@pytest.mark.parametrize("direction", [0.0, 17.0, 45.0, 90.0, 112.5, 135.0, 160.0])
def test_low_contrast_edge_comes_out_as_one_line(direction):
    # Contrast 8 grey levels under noise sigma 4: one line covers the edge.
    found = detect_lines(step_edge(direction, 8.0), attributes=False)
    assert matches(_longest(found.endpoints), edge_segment(direction)) >= 0.9


@pytest.mark.parametrize("direction", [45.0, 135.0])
def test_line_on_a_sector_border_is_whole_only_with_two_schemes(direction):
    # 4 sectors at rotation 0 have borders at 45, 135, ... degrees.
    image = step_edge(direction, 10.0)
    options = {"n_sectors": 4, "rotation": 0.0, "attributes": False, "ridges": False, "bridge": 0}
    both = detect_lines(image, two_schemes=True, **options)
    single = detect_lines(image, two_schemes=False, **options)
    truth = edge_segment(direction)
    assert matches(_longest(both.endpoints), truth) >= 0.9
    assert matches(_longest(single.endpoints), truth) < 0.5


@pytest.mark.parametrize("direction", [0.0, 30.0])
def test_two_parallel_edges_of_one_polarity_5_px_apart_give_two_lines(direction):
    # Blurred together their ridge wanders from one edge to the other; the
    # region is cut along its line (split_rms) and each half finds its edge.
    truth = two_steps_truth(direction, 5.0)
    weak_uncut = []
    for seed in (0, 1, 2):
        image = two_steps(direction, 5.0, 9.0, 13.0, seed=seed)
        found = score_segments(detect_lines(image, attributes=False).endpoints, truth).truth_matched / 120.0
        uncut = score_segments(detect_lines(image, attributes=False, split_rms=0.0).endpoints, truth).truth_matched
        assert found.min() >= 0.9, (seed, found)
        assert uncut[1] / 120.0 > 0.9  # without cutting: one line, on the stronger edge ...
        weak_uncut.append(uncut[0] / 120.0)
    assert np.mean(weak_uncut) < 0.5, weak_uncut  # ... and mostly none on the weaker one


def test_fit_after_cutting_equals_a_fit_of_all_final_regions():
    # Only the halves of cut regions are fitted again; the merged result must
    # be what fitting every final region gives, to the bit.
    scene = make_scene(SceneSpec(seed=3, rotation=45.0, width=256, height=256))
    image, _ = preprocess(scene.image)
    found = detect_lines(image, attributes=False, ends=False)  # the fit's own ends
    assert len(found) > len(detect_lines(image, attributes=False, split_rms=0.0, ends=False))  # something was cut
    pixels = ActivePixels.of(found.labels)
    labels = np.take(found.labels, pixels.index).astype(np.intp)
    weights = np.square(np.take(found.gradient.magnitude, pixels.index), dtype=np.float64)
    fit = fit_region_pixels(pixels, labels, len(found), found.gradient, weights=weights, extend=1.0)
    np.testing.assert_array_equal(found.endpoints, fit.endpoints)
    for name in ("sigma_slope", "sigma_intercept", "fit_rms", "n_pixels"):
        np.testing.assert_array_equal(found.attributes[name], getattr(fit, name))


def test_labels_endpoints_and_columns_agree():
    found = detect_lines(step_edge(30.0, 12.0), attributes=False)
    n = len(found)
    assert found.endpoints.shape == (n, 4) and found.endpoints.dtype == np.float64
    assert found.labels.dtype == np.int32 and found.labels.max() == n
    counts = np.bincount(found.labels.ravel(), minlength=n + 1)[1:]
    assert counts.tolist() == found.attributes["n_pixels"].tolist()
    assert counts.min() >= 9
    for name in ("sigma_slope", "sigma_intercept", "fit_rms"):
        assert found.attributes[name].shape == (n,)


def test_darker_side_is_on_the_right_of_each_line():
    # Brighter below a horizontal edge: walking with the dark side (up) on
    # the right means walking toward -x (y down).
    found = detect_lines(step_edge(0.0, 15.0), attributes=True)
    x1, _, x2, _ = _longest(found.endpoints)
    assert x1 > x2
    k = int(np.argmax(np.hypot(*(found.endpoints[:, 2:] - found.endpoints[:, :2]).T)))
    assert found.attributes["grey_left"][k] > found.attributes["grey_right"][k]


def test_attributes_cover_every_line_attribute():
    # The noise-relative attributes need the noise level, which is measured before smoothing.
    relative = {"contrast_snr", "steepness_snr"}
    found = detect_lines(step_edge(60.0, 12.0))
    assert set(LineAttributes.model_fields) - relative <= set(found.attributes)
    assert not relative & set(found.attributes)
    assert len(found.attributes["neighbours"]) == len(found)
    given = detect_lines(step_edge(60.0, 12.0), noise=NoiseLevel(sigma=2.0, gradient=0.5))
    assert set(LineAttributes.model_fields) <= set(given.attributes)


def test_floor_is_relative_to_the_image_unless_given():
    image = step_edge(20.0, 12.0)
    auto = detect_lines(image, attributes=False)
    doubled = detect_lines(image * 2.0, attributes=False)
    # Stretching the image scales the automatic floor with it: same lines.
    assert doubled.parameters["min_gradient"] == pytest.approx(2.0 * auto.parameters["min_gradient"], rel=1e-5)
    assert len(doubled) == len(auto)
    fixed = detect_lines(image, min_gradient=0.25, attributes=False)
    assert fixed.parameters["min_gradient"] == 0.25
    assert len(fixed) > len(auto)


@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"n_sectors": 1}, "n_sectors"),
        ({"n_sectors": 4.5}, "n_sectors"),
        ({"min_region_pixels": 0}, "min_region_pixels"),
        ({"min_gradient": -1.0}, "min_gradient"),
        ({"min_gradient": "high"}, "min_gradient"),
        ({"floor_factor": float("nan")}, "floor_factor"),
        ({"bridge": -1}, "bridge"),
        ({"rotation": float("inf")}, "rotation"),
        ({"split_rms": -0.5}, "split_rms"),
    ],
)
def test_bad_parameter_is_named(options, name):
    with pytest.raises(ValueError, match=name):
        detect_lines(np.zeros((16, 16), np.float32), **options)


def test_bad_image_is_refused():
    with pytest.raises(ValueError, match="2-D"):
        detect_lines(np.zeros((8, 8, 3), np.float32))


def test_to_drawing_builds_valid_models_that_round_trip():
    found = detect_lines(step_edge(30.0, 12.0))
    drawing = found.to_drawing(source="edge.png", source_digest="sha256:" + "0" * 64)
    assert (drawing.width, drawing.height) == (128, 128)
    assert [line.id for line in drawing.lines] == list(range(1, len(found) + 1))
    first = drawing.lines[0]
    assert [first.x1, first.y1, first.x2, first.y2] == found.endpoints[0].tolist()
    assert first.attributes.n_pixels == int(found.attributes["n_pixels"][0])
    assert first.attributes.neighbours == [int(v) for v in found.attributes["neighbours"][0]]
    assert drawing.provenance.detector == DETECTOR_NAME
    assert drawing.provenance.parameters["n_sectors"] == found.parameters["n_sectors"]
    assert drawing.provenance.source == "edge.png"
    # Built without validation: validating it now must succeed and keep every value.
    again = LineDrawing.model_validate_json(drawing.model_dump_json())
    assert again.model_dump() == LineDrawing.model_validate(drawing.model_dump()).model_dump()
    assert len(again.lines) == len(found)


def _lsd_segments(image: np.ndarray) -> np.ndarray:
    lines = cv2.createLineSegmentDetector().detect(np.clip(np.rint(image), 0, 255).astype(np.uint8))[0]
    return np.zeros((0, 4)) if lines is None else lines.reshape(-1, 4).astype(np.float64)


@pytest.mark.parametrize("rotation", [0.0, 30.0, 45.0])
def test_recall_on_generated_scenes(synthetic_scene, rotation):
    # Issue 2's scenes: 512x512, contrast 6-25, noise 4, blur 1.2, through the
    # default preprocessing. Measured (16 scenes, seeds 0-3, rotations 0,
    # 22.5, 30, 45; benchmarks/bench_detector.py): median recall 0.913, lowest
    # 0.868 (seed 3 at 45 degrees); these six: 0.879-0.927. The issue's
    # target is a median of 0.90.
    recalls = []
    for seed in (0, 1):
        scene = synthetic_scene(seed=seed, rotation=rotation)
        image, _ = preprocess(scene.image)
        found = detect_lines(image, attributes=False)
        recall = score_segments(found.endpoints, scene.truth_segments).recall
        lsd = score_segments(_lsd_segments(image), scene.truth_segments).recall
        assert recall >= 0.87, (seed, rotation, recall)
        assert recall >= 1.2 * lsd, (seed, rotation, recall, lsd)
        recalls.append(recall)
    assert np.mean(recalls) >= 0.90, (rotation, recalls)
