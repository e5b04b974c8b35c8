"""The pothole survey (seed 001): bright blobs of a frame matched with the pothole model and judged by rules.

A :class:`PotholeSurvey` is a camera and pose and a pothole model: its
:meth:`PotholeSurvey.run` finds the bright blobs of a frame
(``hephaestos.vision.blobs``), matches each with the exact image of the model
circle where it lies (``hephaestos.domain_db.potholes``, seed 001, 3.4.3) and
lets ``rules/potholes.yaml`` decide; the answer is seed 001's PotResult. A
piece of a white beside a shadow that the model rejects is first tried as
part of the model's ellipse by its own outline (``_pothole_outline``), a
blob too large for it is cut to that ellipse, and a blob only the light of
the shadows made bright is left out.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from hephaestos.domain_db import PinholeCamera
from hephaestos.domain_db.potholes import MatchCriteria, ground_mask, match_potholes, pot_result
from hephaestos.engine.items import BlobTable
from hephaestos.models import LineDrawing, SceneContext
from hephaestos.surveys._pothole_outline import complete_in_shadow, drop_shade_lifted, trim_to_outline
from hephaestos.surveys.engines import engine_for
from hephaestos.surveys.result import SurveyResult, pick_pose
from hephaestos.vision.blobs import find_bright_blobs

__all__ = ["PotholeSurvey", "detect_potholes"]


class PotholeSurvey:
    """A camera in a pose looking for the pothole model (seed 001).

    Parameters
    ----------
    camera : hephaestos.domain_db.PinholeCamera
        The camera and its pose.
    model : hephaestos.domain_db.PotholeModel
        The circle on the ground.
    scene : SceneContext
        What the rules read as ``scene.<field>`` (image size, scale, names).
    """

    def __init__(self, camera, model, scene: SceneContext):
        self.camera, self.model, self.scene = camera, model, scene

    @classmethod
    def from_records(cls, camera, pose, model) -> "PotholeSurvey":
        """From ``Camera``, ``Pose`` and ``PotholeModel`` records."""

        cam = PinholeCamera.from_records(camera, pose)
        ground = cam.principal_ground_point(model.plane_z_mm)
        scale = cam.px_per_mm(ground) if np.isfinite(ground).all() else None
        scene = SceneContext(width=cam.width, height=cam.height, camera=camera.name, pose=pose.name,
                             px_per_mm=scale if scale is not None and np.isfinite(scale) and scale > 0 else None)
        return cls(cam, model, scene)

    @classmethod
    def from_db(cls, db, camera: str, pose: str | None = None, model: str = "pothole-2ft") -> "PotholeSurvey":
        """Look the records up in ``db``; ``RecordNotFound`` names a name it lacks."""
        pose = pick_pose(db, pose)
        return cls.from_records(db.camera(camera), db.pose(pose), db.pothole_model(model))

    def run(self, grey: np.ndarray, *, rules: str | Path | None = None, parameters: Mapping[str, Any] | None = None,
            **blob_options: Any) -> SurveyResult:
        """Blobs of ``grey``, matched with the model and judged by ``rules`` (default ``rules/potholes.yaml``).

        The PotResult (seed 001, 4.2) reports the nearest confirmed pothole: present or
        not, its distance in feet and metres and its world position.
        """

        blobs, match = _blobs_and_match(np.asarray(grey), self.camera, self.model, None, blob_options)
        table = BlobTable.from_match(blobs, match, self.model)
        empty = LineDrawing(width=self.scene.width, height=self.scene.height)
        result = engine_for(rules, "potholes").enhance(empty, scene=self.scene, parameters=parameters, blobs=table)
        confirmed = np.zeros(len(blobs), bool)
        for h in result.hypotheses:
            if h.status == "confirmed" and h.kind == "pothole" and h.blob is not None:
                confirmed[h.blob] = True
        decided = pot_result(blobs, dataclasses.replace(match, is_pothole=confirmed))
        return SurveyResult(kind="potholes", scene=self.scene, hypotheses=result.hypotheses, result=result,
                            pothole=decided)


def detect_potholes(grey: np.ndarray, camera: PinholeCamera, model, *,
                    criteria: MatchCriteria | None = None, **blob_options):
    """Seed 001's whole pipeline on one grey frame, without rules: blobs, match, PotResult.

    Parameters
    ----------
    grey : (M, N) ndarray
        The camera's grey image.
    camera, model, criteria
        As for :func:`hephaestos.domain_db.potholes.match_potholes`.
    **blob_options
        Keyword options of :func:`hephaestos.vision.blobs.find_bright_blobs`
        (``ground`` defaults to the camera's view of the model's plane).

    Returns
    -------
    result : PotResult
    match : PotholeMatch
    blobs : Blobs
    """
    blobs, match = _blobs_and_match(grey, camera, model, criteria, blob_options)
    return pot_result(blobs, match), match, blobs


def _blobs_and_match(grey, camera: PinholeCamera, model, criteria, options: Mapping[str, Any]):
    """The frame's blobs, the pieces of shadowed whites found whole by their outline, matched with the model.

    Accepted blobs that only the light of the shadows made bright (no white's outline) are left out.
    """
    blobs = find_bright_blobs(grey, **_with_ground(grey, camera, model, options))
    match = match_potholes(blobs, camera, model, criteria=criteria)
    looked = options.get("light", "shadows") == "shadows" and options.get("threshold") is None
    steps = (lambda b, m: complete_in_shadow(b, m, camera, model, unfound=looked),
             lambda b, m: trim_to_outline(b, m, camera, model),
             drop_shade_lifted)
    for step in steps:  # each returns its input itself when it changes nothing; what it changed is matched again
        changed = step(blobs, match)
        if changed is not blobs:
            blobs, match = changed, match_potholes(changed, camera, model, criteria=criteria)
    return blobs, match


def _with_ground(grey, camera: PinholeCamera, model, options: Mapping[str, Any]) -> dict[str, Any]:
    """``options`` with ``ground``, the pixels below the plane's horizon, when not given and the frame is the camera's."""
    out = dict(options)
    if "ground" not in out and np.shape(grey)[:2] == (camera.height, camera.width):
        # The light of shadows is read on the ground only: the sky is no shadow.
        out["ground"] = ground_mask(camera, model.plane_z_mm)
    return out
