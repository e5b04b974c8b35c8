"""Camera trajectories of the domain database: where a robot-held camera was for each frame (issue 11).

Seed 002 (2.6, 2.9) measures lines in 3-D from an image sequence taken by a
camera that a robot arm moves over the part with a known translation and no
rotation. A :class:`Trajectory` says where the camera was for every frame,
in one of two ways:

- a start pose and the per-frame ``moves`` (the translation of the centre of
  projection from one frame to the next, world mm; the orientation stays that
  of the start, as in the seed's setup), or
- one pose per frame in ``frames`` (a position and, optionally, a rotation;
  a frame without a rotation keeps the start's orientation).

``precision_mm`` and ``precision_deg`` are the robot's stated precision:
the standard deviation of each coordinate of a frame's position and of its
orientation angles, about the stated values. The seed observes an uneven
arm movement (3.5) as a source of error; these fields say how large it may be.

Examples
--------
>>> from hephaestos.domain_db.models import Pose
>>> t = Trajectory(name="t", camera="thesis-mx", moves=[(10.0, 0.0, 0.0)] * 2,
...                start=Pose(name="t.start", position=(0, 0, 1000), look_at=(0, 0, 0), up=(0, 1, 0)))
>>> [p.position for p in t.frame_poses()]
[(0.0, 0.0, 1000.0), (10.0, 0.0, 1000.0), (20.0, 0.0, 1000.0)]
>>> t.frame_poses()[2].look_at
(20.0, 0.0, 0.0)
"""

from __future__ import annotations

import math
from typing import Annotated

from typing import TYPE_CHECKING

from pydantic import BaseModel, ConfigDict, Field, model_validator

if TYPE_CHECKING:  # models imports this module for its Fixture; the Pose it needs is bound in models
    from hephaestos.domain_db.models import Pose

__all__ = ["FramePose", "Trajectory"]

_Finite = Annotated[float, Field(allow_inf_nan=False)]
_Point3 = tuple[_Finite, _Finite, _Finite]
_Code = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")]


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid")


class FramePose(_Record):
    """Where the camera was for one frame: its centre and, optionally, its rotation.

    ``rotation`` is the 3x3 world-to-camera matrix (rows: the camera's x, y
    and z axes in world coordinates), as in :class:`~.models.Pose`; None
    keeps the start pose's orientation.
    """

    position: _Point3 = Field(..., description="Centre of projection in world mm.")
    rotation: tuple[_Point3, _Point3, _Point3] | None = None


class Trajectory(_Record):
    """A camera trajectory: the pose of every frame of an image sequence.

    Parameters
    ----------
    name : str
    description : str
    camera : str, optional
        Name of the camera record the sequence is taken with (a default for
        commands; any camera can be used with the trajectory).
    start : Pose
        The pose of the first frame (position and orientation).
    moves : list of (3,) points
        Translations from each frame to the next (world mm): ``len(moves) + 1`` frames.
    frames : list of FramePose
        Or one pose per frame after the first (the start is frame 0).
    precision_mm : float
        The robot's stated position precision (standard deviation per axis, mm).
    precision_deg : float
        The robot's stated orientation precision (standard deviation per angle, degrees).
    """

    name: _Code
    description: str = ""
    camera: _Code | None = None
    start: "Pose"
    moves: list[_Point3] = Field(default_factory=list)
    frames: list[FramePose] = Field(default_factory=list)
    precision_mm: float = Field(0.0, ge=0, allow_inf_nan=False)
    precision_deg: float = Field(0.0, ge=0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _one_way(self) -> "Trajectory":
        from hephaestos.domain_db.models import Pose

        if bool(self.moves) == bool(self.frames):
            raise ValueError(f"trajectory {self.name!r}: give exactly one of 'moves' or 'frames' (at least one entry)")
        for i, f in enumerate(self.frames):
            if f.rotation is not None:
                # The Pose validator checks orthonormality and handedness.
                Pose(name=self.start.name, position=f.position, rotation=f.rotation)
            if i == 0 and math.dist(f.position, self.start.position) == 0 and f.rotation is None:
                raise ValueError(f"trajectory {self.name!r}: frames[0] repeats the start pose (frames list the "
                                 "frames after the first)")
        return self

    def __len__(self) -> int:
        return 1 + len(self.moves) + len(self.frames)

    def frame_poses(self) -> list["Pose"]:
        """The pose of every frame, as :class:`~.models.Pose` records named ``<name>.<frame>``.

        With ``moves``, each frame is the start pose translated by the sum of
        the moves so far (its ``look_at`` point moves with it, so the
        orientation stays). With ``frames``, a frame without a rotation takes
        the start's orientation.
        """
        from hephaestos.domain_db.models import Pose

        s = self.start
        out = [s.model_copy(update={"name": f"{self.name}.000"})]
        if self.moves:
            off = [0.0, 0.0, 0.0]
            for i, m in enumerate(self.moves, start=1):
                off = [o + d for o, d in zip(off, m)]
                out.append(_shifted(s, off, f"{self.name}.{i:03d}"))
            return out
        for i, f in enumerate(self.frames, start=1):
            name = f"{self.name}.{i:03d}"
            if f.rotation is not None:
                out.append(Pose(name=name, position=f.position, rotation=f.rotation))
            else:
                off = [a - b for a, b in zip(f.position, s.position)]
                out.append(_shifted(s, off, name))
        return out


def _shifted(pose: "Pose", off: list[float], name: str) -> "Pose":
    def add(p):
        return None if p is None else tuple(float(a + d) for a, d in zip(p, off))

    return type(pose)(name=name, description=pose.description, position=add(pose.position), look_at=add(pose.look_at),
                up=pose.up, rotation=pose.rotation)
