"""A corpus written by ``hephaestos synth --corpus``, for the tests of evaluation."""

from __future__ import annotations

from pathlib import Path

from click.testing import CliRunner

from hephaestos.app.cli import main


def synthesised_corpus(folder: Path, count: int, size: int) -> Path:
    """``folder`` holding a corpus of ``count`` generated scenes of ``size`` x ``size`` px."""
    out = CliRunner().invoke(main, ["synth", "--corpus", str(folder), "--count", str(count), "--size", str(size)])
    assert out.exit_code == 0, out.output
    return folder
