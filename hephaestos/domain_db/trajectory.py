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

:meth:`Trajectory.arc` plans the second kind: frames on a circular arc about
a target point, each looking at it, with the chord between the first and last
centres (the baseline) a chosen multiple of the distance. Seed 002 (3.6)
found the error smallest for a ratio of baseline to distance between 1/3 and
3; a straight sweep that keeps the camera's orientation can only reach the
low end of that range before the part leaves the view, an arc that keeps
looking at the part reaches its middle (1) and beyond.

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

import numpy as np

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

    @classmethod
    def arc(cls, name: str, target, *, distance: float, baseline: float, frames: int, direction=(1.0, 0.0, 0.0),
            up=(0.0, 1.0, 0.0), **fields) -> "Trajectory":
        """Frames on a circular arc about ``target``, each camera looking at it.

        The arc lies in the vertical plane through ``target`` along
        ``direction`` (its horizontal part), centred above the target: frame
        ``i`` is at ``distance`` from the target, tilted from the vertical by
        an angle going evenly from ``-a`` to ``+a``, where the chord from the
        first centre to the last is ``baseline`` (``2 distance sin a``).

        Parameters
        ----------
        name : str
        target : (3,) point
            The world point every frame looks at (mm), e.g. the middle of the seams.
        distance : float
            From each centre of projection to the target (mm).
        baseline : float
            Chord from the first frame's centre to the last's (mm); at most ``2 distance``.
        frames : int
            Number of frames, at least 2.
        direction : (3,) vector, optional
            The direction of the motion seen from above (its z part is ignored).
        up : (3,) vector, optional
            The world direction shown upward in the images (as for ``Pose.up``).
        **fields
            Other fields of the record (``camera``, ``precision_mm``, ``precision_deg``, ``description``).

        Examples
        --------
        >>> t = Trajectory.arc("a", (0, 0, 0), distance=1000, baseline=1000, frames=3)
        >>> [round(p.position[0], 3) for p in t.frame_poses()]
        [-500.0, 0.0, 500.0]
        """
        from hephaestos.domain_db.camera import look_at_rotation
        from hephaestos.domain_db.models import Pose

        if frames < 2 or not 0 < baseline <= 2 * distance:
            raise ValueError(f"trajectory {name!r}: an arc needs at least 2 frames and 0 < baseline <= 2 distance "
                             f"(got {frames} frames, baseline {baseline}, distance {distance})")
        horizontal = np.array([direction[0], direction[1], 0.0], float)
        if not np.linalg.norm(horizontal):
            raise ValueError(f"trajectory {name!r}: the arc's direction needs a horizontal part, got {direction}")
        horizontal /= np.linalg.norm(horizontal)
        tilt = np.linspace(-1.0, 1.0, frames) * np.arcsin(baseline / (2 * distance))
        centre = np.asarray(target, float)
        positions = centre + distance * (np.sin(tilt)[:, None] * horizontal + np.cos(tilt)[:, None] * [0.0, 0.0, 1.0])
        poses = [(tuple(map(float, p)), tuple(map(tuple, look_at_rotation(p, centre, np.asarray(up, float)).tolist())))
                 for p in positions]
        start = Pose(name=f"{name}.start", position=poses[0][0], rotation=poses[0][1])
        return cls(name=name, start=start, frames=[FramePose(position=p, rotation=r) for p, r in poses[1:]], **fields)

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
