"""The docstring examples of the image-input and format modules run and hold."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "hephaestos.vision.imageio",
    "hephaestos.vision.preprocess",
    "hephaestos.formats.d2d",
    "hephaestos.formats.overlay",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
