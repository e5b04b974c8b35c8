"""Tests of overlays and probability colours (seed 000, figure 7.6)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hephaestos.formats.overlay import (
    DEFAULT_COLOUR,
    PROBABILITY_CLASSES,
    draw_overlay,
    probability_class,
    probability_colours,
    save_overlay,
)


def test_probability_classes_at_the_thesis_values_and_bounds():
    p = [1.0, 0.9, 0.875, 0.8749, 0.75, 0.625, 0.6249, 0.5, 0.4999, 0.25, 0.125, 0.1249, 0.0, np.nan]
    names = [PROBABILITY_CLASSES[k].name for k in probability_class(p)]
    assert names == [
        "P100", "P100", "P100", "P075", "P075", "P075", "P050", "P050", "P025", "P025", "P025", "P000", "P000",
        "P000",
    ]


def test_probability_colours_are_distinct_for_the_four_classes_of_figure_7_6():
    colours = probability_colours([1.0, 0.75, 0.5, 0.25, 0.0])
    assert colours.dtype == np.uint8 and colours.shape == (5, 3)
    assert len({tuple(c) for c in colours[:4]}) == 4
    assert tuple(colours[3]) == tuple(colours[4])  # 0.25 and 0.0 share a pattern in the thesis


def test_draw_overlay_draws_lines_in_their_colours_on_the_grey_image():
    grey = np.full((40, 60), 100.0, np.float32)
    lines = np.array([[5, 10, 50, 10], [5, 30, 50, 30]], float)
    colours = np.array([[0, 0, 255], [255, 0, 0]], np.uint8)
    out = draw_overlay(grey, lines, colours)
    assert out.shape == (40, 60, 3) and out.dtype == np.uint8
    assert tuple(out[10, 25]) == (0, 0, 255) and tuple(out[30, 25]) == (255, 0, 0)
    assert tuple(out[20, 25]) == (100, 100, 100)  # background untouched
    assert tuple(out[10, 55]) == (100, 100, 100)  # the line ends at x = 50
    default = draw_overlay(grey, lines)
    assert tuple(default[10, 25]) == DEFAULT_COLOUR


def test_draw_overlay_by_probability_puts_kept_lines_on_top():
    grey = np.zeros((20, 20), np.float32)
    lines = np.array([[0, 10, 19, 10], [0, 10, 19, 10]], float)  # the same segment twice
    out = draw_overlay(grey, lines, probabilities=[1.0, 0.0])
    assert tuple(out[10, 10]) == PROBABILITY_CLASSES[0].colour


def test_draw_overlay_bad_input():
    grey = np.zeros((10, 10))
    with pytest.raises(ValueError, match=r"\(n, 4\)"):
        draw_overlay(grey, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="colours must be an"):
        draw_overlay(grey, np.zeros((2, 4)), np.zeros((3, 3), np.uint8))
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        draw_overlay(np.zeros((4, 4, 3)), np.zeros((0, 4)))
    assert draw_overlay(grey, np.zeros((0, 4))).shape == (10, 10, 3)


def test_save_overlay_writes_a_png(tmp_path):
    grey = np.tile(np.arange(64, dtype=np.float32) * 4, (32, 1))
    path = tmp_path / "o.png"
    drawn = save_overlay(path, grey, np.array([[2.0, 2.0, 60.0, 29.0]]), probabilities=[0.5])
    back = cv2.imread(str(path), cv2.IMREAD_COLOR)
    np.testing.assert_array_equal(back, drawn)
    assert [p.name for p in tmp_path.iterdir()] == ["o.png"]
