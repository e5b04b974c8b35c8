"""A named condition decides as its text written out in each rule does, on a real drawing, in durable_rules."""

from __future__ import annotations

import re

from hephaestos.engine.api import Engine
from hephaestos.engine.rulebases import default_rules_path
from hephaestos.models import SceneContext
from hephaestos.simulation.families import family_scene
from hephaestos.vision.pipeline import detect_image


def _written_out(text: str) -> str:
    """default.yaml with its conditions section removed and each condition's text put where its name stands."""
    section = re.search(r"^conditions:\n(.*?)^(?=\S)", text, flags=re.S | re.M)
    body = {name: " ".join(when.split()) for name, when in
            re.findall(r"^  (\w+):\n    when: >-\n(.*?)\n    doc:", section.group(1), flags=re.S | re.M)}
    assert body, "default.yaml names no condition"
    text = text[:section.start()] + text[section.end():]
    for name, when in body.items():
        text = re.sub(rf"\b{name}\b", f"({when})", text)
    return text


def test_default_rules_decide_the_same_with_their_condition_written_out(tmp_path):
    named = default_rules_path("default")
    text = named.read_text(encoding="utf-8")
    assert "collinear_piece" in text and text.count("collinear_piece") >= 4  # defined once, used thrice
    (tmp_path / "default.yaml").write_text(_written_out(text), encoding="utf-8")
    drawing = detect_image(family_scene("clutter", 1000).image).to_drawing()
    scene = SceneContext(width=drawing.width, height=drawing.height)
    a = Engine.load(named).enhance(drawing, scene=scene)
    b = Engine.load(tmp_path / "default.yaml").enhance(drawing, scene=scene)
    decided = [(ln.id, ln.probability, ln.status, [f.rule for f in ln.fired]) for ln in a.lines]
    assert decided == [(ln.id, ln.probability, ln.status, [f.rule for f in ln.fired]) for ln in b.lines]
    uses = {"textured", "continues-strong", "collinear-pieces"}  # the rules that read collinear_piece
    fired = {f.rule for ln in a.lines for f in ln.fired}
    assert uses <= fired, uses - fired  # each of them decided something on this drawing
