"""Image sequences of a workpiece along a camera trajectory, with their truth (issue 11).

Seed 002 (2.6) measures lines in 3-D from images taken while a robot arm
moves the camera over the part. :func:`render_sequence` renders a workpiece of
the domain database (:func:`hephaestos.simulation.workpieces.render_workpiece`)
from every frame pose of a :class:`~hephaestos.domain_db.trajectory.Trajectory`,
optionally with arm jitter: the camera is then where the trajectory says plus
a Gaussian error (the seed's "uneven movement of the robot arm", 3.5 and
chapter 4), while the reconstruction is given only the stated poses.

The truth is the 3-D model edges (``workpiece_mesh(...).edges``, with their
parts and seams) and, per frame, the image segments of their visible pieces
with the edge each piece lies on, so that a track of lines through the
sequence can be scored against the edge it follows.

Examples
--------
>>> from hephaestos.domain_db import Camera, Pose, Trajectory, bundled_fixture
>>> wp = next(w for w in bundled_fixture().workpieces if w.code == "WP-STIFF")
>>> cam = Camera(name="small", width=128, height=96, intrinsics={"fx": 240, "fy": 240, "cx": 63.5, "cy": 47.5})
>>> start = Pose(name="s", position=(300, 250, 1000), look_at=(300, 250, 0), up=(0, 1, 0))
>>> seq = render_sequence(wp, cam, Trajectory(name="t", start=start, moves=[(0, 10, 0)] * 2), supersample=2)
>>> len(seq), seq.frames[0].image.shape
(3, (96, 128))
>>> sorted({wp_seam for f in seq.truth for wp_seam in f.seams if wp_seam})
['F1']
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hephaestos.domain_db.camera import PinholeCamera
from hephaestos.domain_db.expected import workpiece_mesh
from hephaestos.domain_db.models import Camera, Lighting, Workpiece
from hephaestos.domain_db.trajectory import Trajectory
from hephaestos.simulation.workpieces import RenderedScene, render_workpiece

__all__ = ["FrameTruth", "RenderedSequence", "render_sequence", "jittered_cameras"]


@dataclass(frozen=True)
class FrameTruth:
    """The visible model edges in one frame.

    Attributes
    ----------
    segments : (M, 2, 2) ndarray
        Image endpoints of each visible piece (px, through the lens).
    world : (M, 2, 3) ndarray
        The same endpoints in world mm.
    edge : (M,) ndarray of int
        Row of :attr:`RenderedSequence.edges` each piece lies on.
    seams : list of str or None
        Seam code of each piece, if it lies along a seam.
    """

    segments: np.ndarray
    world: np.ndarray
    edge: np.ndarray
    seams: list[str | None]


@dataclass(frozen=True)
class RenderedSequence:
    """A rendered image sequence and its truth.

    Attributes
    ----------
    frames : list of RenderedScene
        One rendered image per frame (each with its own single-image truth).
    cameras : list of PinholeCamera
        Where the camera really was for each frame (with the jitter).
    nominal : list of PinholeCamera
        Where the trajectory says it was: what a reconstruction is given.
    truth : list of FrameTruth
        The visible model edges of each frame.
    edges : (E, 2, 3) ndarray
        Every 3-D model edge of the workpiece (world mm).
    edge_parts : list of tuple of str
    edge_seams : list of str or None
    workpiece : Workpiece
    trajectory : Trajectory
    """

    frames: list[RenderedScene]
    cameras: list[PinholeCamera]
    nominal: list[PinholeCamera]
    truth: list[FrameTruth]
    edges: np.ndarray = field(repr=False)
    edge_parts: list[tuple[str, ...]] = field(repr=False)
    edge_seams: list[str | None] = field(repr=False)
    workpiece: Workpiece = field(repr=False)
    trajectory: Trajectory = field(repr=False)

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def images(self) -> list[np.ndarray]:
        """The frames' images, in order."""
        return [f.image for f in self.frames]

    def matrices(self) -> np.ndarray:
        """``(F, 3, 4)`` camera matrices of the stated poses (:attr:`nominal`), without distortion."""
        return np.stack([c.P for c in self.nominal])


def jittered_cameras(cameras: list[PinholeCamera], *, jitter_mm: float = 0.0, jitter_deg: float = 0.0,
                     seed: int = 0) -> list[PinholeCamera]:
    """The cameras moved by a Gaussian error: ``jitter_mm`` per axis, ``jitter_deg`` per rotation angle.

    The first camera stays where it is: the sequence's frame is the start pose,
    and the error is in the moves.
    """
    if jitter_mm < 0 or jitter_deg < 0:
        raise ValueError(f"jittered_cameras: jitter must be >= 0, got {jitter_mm} mm, {jitter_deg} deg")
    rng = np.random.default_rng(seed)
    out = [cameras[0]]
    for cam in cameras[1:]:
        dc = rng.normal(0.0, jitter_mm, 3) if jitter_mm else np.zeros(3)
        angles = np.radians(rng.normal(0.0, jitter_deg, 3)) if jitter_deg else np.zeros(3)
        out.append(PinholeCamera(cam.width, cam.height, cam.K, cam.distortion, _rotation(angles) @ cam.R,
                                 cam.C + dc))
    return out


def _rotation(angles: np.ndarray) -> np.ndarray:
    # Rodrigues' formula; small angles, any order is the same to first order.
    theta = float(np.linalg.norm(angles))
    if theta == 0.0:
        return np.eye(3)
    k = angles / theta
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * kx + (1 - np.cos(theta)) * kx @ kx


def render_sequence(workpiece: Workpiece, camera: Camera, trajectory: Trajectory, *,
                    lighting: Lighting | None = None, noise=None, seed: int = 0, jitter_mm: float | None = 0.0,
                    jitter_deg: float | None = 0.0, supersample: int = 4) -> RenderedSequence:
    """Render ``workpiece`` through ``camera`` from every frame of ``trajectory``.

    Parameters
    ----------
    workpiece : Workpiece
    camera : Camera
    trajectory : Trajectory
    lighting : Lighting, optional
    noise : SceneSpec, optional
        As for :func:`~hephaestos.simulation.workpieces.render_workpiece`.
    seed : int, optional
        Frame ``i`` is rendered with seed ``seed * 1000 + i`` (its own texture
        and noise, as a new grab would have); the jitter uses ``seed``.
    jitter_mm, jitter_deg : float or None, optional
        Standard deviation of the arm's position (mm, per axis) and orientation
        (degrees, per angle) error; None takes the trajectory's stated precision.
    supersample : int, optional
        Sub-samples per pixel side.

    Returns
    -------
    RenderedSequence

    References
    ----------
    Seed 002, 2.6 (a sequence from a moving camera), 3.5 (the uneven arm movement).
    """
    jitter_mm = trajectory.precision_mm if jitter_mm is None else jitter_mm
    jitter_deg = trajectory.precision_deg if jitter_deg is None else jitter_deg
    nominal = [PinholeCamera.from_records(camera, p) for p in trajectory.frame_poses()]
    true = jittered_cameras(nominal, jitter_mm=jitter_mm, jitter_deg=jitter_deg, seed=seed)
    mesh = workpiece_mesh(workpiece)
    frames = [render_workpiece(workpiece, cam, lighting=lighting, noise=noise, seed=seed * 1000 + i,
                               supersample=supersample) for i, cam in enumerate(true)]
    truth = [_frame_truth(f, mesh.edges) for f in frames]
    return RenderedSequence(frames, true, nominal, truth, mesh.edges, mesh.edge_parts, mesh.edge_seam, workpiece,
                            trajectory)


def _frame_truth(frame: RenderedScene, edges: np.ndarray) -> FrameTruth:
    """Each visible piece of the frame with the model edge it lies on (both endpoints within 1e-6 mm)."""
    d = frame.expected
    world = np.asarray(d.world, float).reshape(-1, 2, 3)
    if len(world) == 0:
        return FrameTruth(np.zeros((0, 2, 2)), world, np.zeros(0, int), [])
    a, b = edges[:, 0], edges[:, 1]
    ab = b - a
    ab2 = np.einsum("ij,ij->i", ab, ab)
    dist = np.zeros((len(world), len(edges)))
    for k in range(2):
        ap = world[:, k, None, :] - a[None]
        t = np.clip(np.einsum("mej,ej->me", ap, ab) / ab2, 0.0, 1.0)
        dist = np.maximum(dist, np.linalg.norm(ap - t[..., None] * ab[None], axis=2))
    edge = np.argmin(dist, axis=1)
    return FrameTruth(np.asarray(d.segments, float), world, edge, list(d.seams))
