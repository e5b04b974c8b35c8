"""What a survey found (:class:`SurveyResult`), and the pose a survey is made from."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

from hephaestos.domain_db.potholes import PotResult
from hephaestos.models import EnhancementResult, Hypothesis, LineDrawing, SceneContext
from hephaestos.surveys.seam_measure import SeamMeasurement

__all__ = ["SurveyResult", "PoseNeeded", "pick_pose"]


class SurveyResult(BaseModel):
    """What a survey found: the hypotheses, and how the rule bases got there."""

    kind: Literal["seams", "potholes"]
    scene: SceneContext = Field(..., description="The scene context the rules read (scene.<field>).")
    hypotheses: list[Hypothesis] = Field(default_factory=list, description="Every hypothesis, confirmed or rejected.")
    pothole: PotResult | None = Field(
        None, description="Pothole surveys: seed 001's PotResult (is_present, distance_ft, distance_m, world_x_mm, ...)."
    )
    result: EnhancementResult = Field(..., description="The hypothesis rule base's result (its lines, explanation, hypotheses).")
    enhancement: EnhancementResult | None = Field(None, description="The line rule base's result, when lines were enhanced first.")
    guided: LineDrawing | None = Field(
        None, description="Seam surveys of an image: the lines measured along the expected lines of the seams the "
        "detected lines left without a confirmed hypothesis (guided verification; provenance hephaestos.guided)."
    )
    guided_result: EnhancementResult | None = Field(
        None, description="The hypothesis rule base's result on the guided lines (its hypotheses are merged into hypotheses)."
    )
    undistorted: bool = Field(
        False, description="Seam surveys: whether the image was undistorted before its lines were detected (a camera "
        "with lens distortion); then every image coordinate of the result is in ideal (undistorted) pixels."
    )
    measured_seams: list[SeamMeasurement] = Field(
        default_factory=list, description="Seam surveys with a workpiece model: each confirmed seam hypothesis's "
        "supporting lines back-projected onto the plane of the seam's face, with its 3-D endpoints (mm), its offset "
        "and angle from the model seam and their first-order uncertainty (seed 000, 3.6; hephaestos.surveys.seam_measure)."
    )

    @property
    def confirmed(self) -> list[Hypothesis]:
        """The confirmed hypotheses."""
        return [h for h in self.hypotheses if h.status == "confirmed"]


class PoseNeeded(ValueError):
    """No pose was given and the database has not exactly one; ``names`` are its poses.

    The message names no option or field: each interface says which of its own to give
    (``--pose`` on the command line, ``pose`` over HTTP).
    """

    def __init__(self, names: list[str]):
        self.names = names
        super().__init__(f"give a pose: the domain database has {len(names)} ({', '.join(names) or 'none'})")


def pick_pose(db, pose: str | None) -> str:
    """``pose``, or the only pose of ``db``; PoseNeeded naming the poses when there is no single one."""
    if pose is not None:
        return pose
    names = [name for name, _ in db.names("poses")]
    if len(names) == 1:
        return names[0]
    raise PoseNeeded(names)

