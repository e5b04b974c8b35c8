"""The sequence survey: lines and weld seams in 3-D, in mm, from an image sequence along a trajectory (issue 11).

Seed 002 measures edges in 3-D from images that a robot-held camera takes as
it moves over the part (2.6-2.10). :func:`survey_sequence` does the same with
the records of the domain database: the camera and the trajectory (the pose
of every frame) give the camera matrices; the lines of each frame are
detected (:func:`hephaestos.vision.pipeline.detect_image`, after the lens
distortion is taken out of the image), tracked through the sequence
(:func:`hephaestos.vision.tracking.track_lines`, predicted from the known
motion) and reconstructed (:func:`hephaestos.geometry.lines3d.reconstruct_line`:
the planes of a track's observations intersected, outlier planes removed, a
line along the motion flagged as not measurable in depth). Given the
workpiece, the reconstructed lines are matched to its seams (:mod:`hephaestos.surveys.seams3d`): each seam's
measured position and its deviation from the model in millimetres.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hephaestos.domain_db.camera import PinholeCamera
from hephaestos.domain_db.expected import workpiece_mesh
from hephaestos.domain_db.models import Camera, Workpiece
from hephaestos.domain_db.trajectory import Trajectory
from hephaestos.geometry.frames import CROWD_REACH_PX
from hephaestos.geometry.lines3d import Line3D, reconstruct_line
from hephaestos.models import Hypothesis
from hephaestos.surveys.seams3d import MeasuredSeam, gap_centres, match_seams
from hephaestos.surveys.seams_on_faces import measure_on_faces, prefer_on_face
from hephaestos.vision.pipeline import detect_image
from hephaestos.vision.subpixel import refine_segments
from hephaestos.vision.crowding import crowded_observations
from hephaestos.vision.tracking import Tracks, track_endpoint_boxes, track_lines

__all__ = ["SequenceSurvey", "sequence_cameras", "detect_sequence", "survey_sequence", "seam_hypotheses",
           "save_seams3d_dxf", "lines3d_document"]


@dataclass(frozen=True)
class SequenceSurvey:
    """The result of :func:`survey_sequence`.

    Attributes
    ----------
    lines : list of Line3D
        One per track with at least ``min_frames`` observations.
    line_tracks : (L,) ndarray of int
        The track each line comes from.
    tracks : Tracks
    segments : list of (M_f, 4) ndarray
        The lines tracked in each frame (ideal pixels).
    cameras : list of PinholeCamera
        The camera of each frame (the trajectory's poses).
    seams : list of MeasuredSeam
        The workpiece's seams, when one was given.
    seconds : dict of str to float
        Time spent detecting, tracking and reconstructing.
    crowded : (T, F) ndarray of bool
        The observations left out of the lines because a parallel edge of the
        same frame runs close beside them
        (:func:`~hephaestos.vision.crowding.crowded_observations`); none
        without ``robust``.
    """

    lines: list[Line3D]
    line_tracks: np.ndarray
    tracks: Tracks
    segments: list[np.ndarray] = field(repr=False)
    cameras: list[PinholeCamera] = field(repr=False)
    seams: list[MeasuredSeam]
    seconds: dict[str, float]
    crowded: np.ndarray = field(repr=False)


def sequence_cameras(camera: Camera, trajectory: Trajectory) -> list[PinholeCamera]:
    """The camera in the pose of each frame of ``trajectory``."""
    return [PinholeCamera.from_records(camera, p) for p in trajectory.frame_poses()]


def detect_sequence(images: Sequence, cameras: Sequence[PinholeCamera], *, min_length_px: float = 15.0,
                    max_log10_nfa: float = 0.0, refine: bool = True, **detector_options) -> list[np.ndarray]:
    """The significant lines of each frame, in ideal pixels.

    A frame through a distorting lens is undistorted before its lines are
    detected (its straight edges are straight again). Lines shorter than
    ``min_length_px`` or less significant than ``max_log10_nfa`` (the a
    contrario count of false alarms, :mod:`hephaestos.vision.significance`) are left out: texture lines do
    not make tracks. ``refine``: each moved onto its edge's peak (:func:`~hephaestos.vision.subpixel.refine_segments`).
    """
    from hephaestos.vision.imageio import load_image

    # Held off (docs/benchmarks.md): the thin bars' added sides and moves ("Thin bars": on the sequences'
    # tuning seeds they raised WP-BUTT's seam error, measured from its gap's edges, the nearest candidates
    # to the model first), the lines' ends carried out ("Line ends on faint scenes": on the same seeds
    # thesis-mx's sweep measured 5 / 24 seams instead of 6 / 24), neither traced further; and the pieces of
    # one edge bridged ("Pieces of one edge bridged"), not measured on the sequences.
    for option in ("bars", "ends", "bridges"):
        detector_options.setdefault(option, False)
    out = []
    for image, cam in zip(images, cameras):
        if cam.has_distortion:
            pixels = load_image(image) if isinstance(image, (str, os.PathLike)) else image
            image = cam.undistort_image(np.asarray(pixels, np.float32))
        found = detect_image(image, **detector_options)
        e, nfa = found.detection.endpoints, np.asarray(found.detection.attributes["log10_nfa"])
        e = e[(np.hypot(e[:, 2] - e[:, 0], e[:, 3] - e[:, 1]) >= min_length_px) & (nfa <= max_log10_nfa)]
        out.append(refine_segments(found.image, e)[0] if refine else e)
    return out


def _height_range(vertices: np.ndarray | None) -> tuple[float, float] | None:
    # The model's lowest and highest vertex: its horizontal faces lie between.
    if vertices is None:
        return None
    return float(vertices[:, 2].min()), float(vertices[:, 2].max())


def _depth_range(cameras: list[PinholeCamera], vertices: np.ndarray | None) -> tuple[float, float]:
    # From the model's vertices when there is one; else around where the optical axis meets the groundplate.
    if vertices is not None:
        z = np.concatenate([c.world_to_camera(vertices)[:, 2] for c in cameras])
        z = z[z > 0]
        if len(z):
            return float(z.min() * 0.8), float(z.max() * 1.2)
    ground = np.array([c.world_to_camera(c.principal_ground_point()[None])[0, 2] for c in cameras])
    ground = ground[np.isfinite(ground) & (ground > 0)]
    far = float(ground.max()) if len(ground) else 1000.0
    return 0.4 * far, 1.2 * far


def survey_sequence(images: Sequence, camera: Camera, trajectory: Trajectory, *, workpiece: Workpiece | None = None,
                    tracker: str = "motion", robust: bool = True, min_frames: int = 4, box_px: float = 5.0,
                    seam_match_mm: float = 8.0, seam_angle_deg: float = 5.0, detection: dict | None = None,
                    segments: list[np.ndarray] | None = None, on_faces: bool = True) -> SequenceSurvey:
    """Measure lines, and the workpiece's seams, in 3-D from an image sequence along a trajectory.

    Parameters
    ----------
    images : sequence of (H, W) arrays or paths
        One image per frame of ``trajectory``.
    camera : Camera
    trajectory : Trajectory
    workpiece : Workpiece, optional
        Its seams are matched to the reconstructed lines; its extent bounds the depths tracked over.
    tracker : {"motion", "boxes"}, optional
        :func:`~hephaestos.vision.tracking.track_lines` (predicted from the
        motion) or the seed's endpoint boxes (:func:`~hephaestos.vision.tracking.track_endpoint_boxes`,
        with ``box_px``).
    robust : bool, optional
        Remove outlier planes (False: the seed's plain intersection).
    min_frames : int, optional
        Tracks observed in fewer frames are not reconstructed.
    seam_match_mm, seam_angle_deg : float, optional
        How far (mm) and at what angle from the model seam a line may lie to be that seam.
    detection : dict, optional
        Options of :func:`detect_sequence`.
    segments : list of (M_f, 4) arrays, optional
        The lines of each frame already detected (ideal pixels); then ``images`` is not read.
    on_faces : bool, optional
        Also measure each seam (but a butt seam) on its face (:mod:`hephaestos.surveys.seams_on_faces`), and
        take that where it is surer (False: from the planes' intersection alone).

    Returns
    -------
    SequenceSurvey

    Raises
    ------
    ValueError
        When the number of images is not the trajectory's number of frames, or the tracker is unknown.
    """
    if tracker not in ("motion", "boxes"):
        raise ValueError(f"survey_sequence: tracker must be 'motion' or 'boxes', got {tracker!r}")
    cameras = sequence_cameras(camera, trajectory)
    n = len(segments) if segments is not None else len(images)
    if n != len(cameras):
        raise ValueError(f"survey_sequence: {n} images for the {len(cameras)} frames of trajectory "
                         f"{trajectory.name!r}")
    seconds = {}
    t0 = time.perf_counter()
    if segments is None:
        segments = detect_sequence(images, cameras, **(detection or {}))
    seconds["detect"] = time.perf_counter() - t0
    P = np.stack([c.P for c in cameras])
    t0 = time.perf_counter()
    if tracker == "motion":
        vertices = workpiece_mesh(workpiece).edges.reshape(-1, 3) if workpiece is not None else None
        tracks = track_lines(segments, P, depth_range=_depth_range(cameras, vertices),
                             height_range=_height_range(vertices))
    else:
        tracks = track_endpoint_boxes(segments, box=box_px)
    seconds["track"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    # Observations a parallel edge of the same frame may have pulled, closer than the detector resolves two
    # edges: the lines are measured without them (the seed's plain intersection keeps all).
    crowded = (crowded_observations(tracks, segments, reach_px=CROWD_REACH_PX) if robust
               else np.zeros(tracks.index.shape, bool))
    lines, rows = [], []
    for t in np.flatnonzero(tracks.observed.sum(axis=1) >= min_frames):
        fr = tracks.frames(t)
        if (~crowded[t, fr]).sum() < min_frames:
            # Too few views clear of a neighbour to make a track, and where that neighbour went undetected it
            # may pull those too: all are left out, and the line is not measured.
            crowded[t, fr] = robust
        lines.append(reconstruct_line(P[fr], tracks.segments[t, fr], robust=robust, left_out=crowded[t, fr]))
        rows.append(t)
    seconds["reconstruct"] = time.perf_counter() - t0
    rows = np.asarray(rows, int)
    seams = []
    if workpiece is not None:
        # A butt seam's gap edges crowd each other, each pushed away from the other alike: taken together, as
        # their mean, they are measured from all their views.
        whole = [ln if not crowded[t].any() else reconstruct_line(P[fr := tracks.frames(t)], tracks.segments[t, fr],
                                                                  robust=robust)
                 for ln, t in zip(lines, rows)]
        centres = gap_centres(workpiece, whole, rows, tracks, P, min_frames=min_frames, robust=robust,
                              max_mm=seam_match_mm, max_angle_deg=seam_angle_deg)
        seams = match_seams(workpiece, lines, rows, max_mm=seam_match_mm, max_angle_deg=seam_angle_deg,
                            centres=centres, pair_lines=whole)
        if on_faces:
            faces = measure_on_faces(workpiece, tracks.segments, tracks.observed & ~crowded, P,
                                     min_frames=min_frames, max_mm=seam_match_mm, max_angle_deg=seam_angle_deg)
            seams = prefer_on_face(seams, faces)
    return SequenceSurvey(lines, rows, tracks, segments, cameras, seams, seconds, crowded)


def seam_hypotheses(result: SequenceSurvey, workpiece: Workpiece) -> list[Hypothesis]:
    """The measured seams as confirmed hypotheses with their 3-D segment (mm), for the seams DXF.

    The confidence is 1 for a seam within its own standard deviation of the
    model, falling as ``sigma / deviation`` beyond.
    """
    records = {s.code: s for s in workpiece.seams}
    out = []
    for m in result.seams:
        if not m.measured:
            continue
        rec = records[m.seam]
        conf = 1.0 if m.deviation_mm <= m.sigma_mm else float(m.sigma_mm / m.deviation_mm)
        out.append(Hypothesis(
            id=len(out) + 1, kind=rec.type.value, refers_to="seam", workpiece=workpiece.code, seam=m.seam,
            seam_type=rec.type.value, parts=list(rec.parts), confidence=conf, status="confirmed",
            world_segment_mm=[float(v) for v in m.endpoints.reshape(-1)],
            measures={"deviation_mm": m.deviation_mm, "sigma_mm": m.sigma_mm, "track": float(m.track),
                      "on_face": float(bool(m.face)), **({"height_mm": m.height_mm,
                                                         "sigma_height_mm": m.sigma_height_mm} if m.face else {})},
        ))
    return out


def save_seams3d_dxf(path: str | os.PathLike[str], result: SequenceSurvey, workpiece: Workpiece) -> int:
    """Write the measured seams, and the other lines measured in depth, as a seams DXF; return the seams written.

    The seams are on their seam-type layers with their deviation's
    confidence and sigma (:func:`seam_hypotheses`); every other measurable
    line on ``LINES-MEASURED`` with its sigma and its track as id. Lines not
    measurable in depth have no 3-D position: they are counted in the header
    (:mod:`hephaestos.formats.dxf_seams`), not drawn.
    """
    from hephaestos.formats.dxf_seams import DxfSeam, save_seams_dxf

    seam_tracks = {m.track for m in result.seams if m.measured}
    others = [DxfSeam(id=int(t), kind="", seam=None, parts=[], workpiece=workpiece.code, confidence=np.nan,
                      start=tuple(float(v) for v in ln.endpoints[0]), end=tuple(float(v) for v in ln.endpoints[1]),
                      sigma_mm=float(ln.sigma), line_class="measured", depth="views")
              for ln, t in zip(result.lines, result.line_tracks) if ln.measurable and int(t) not in seam_tracks]
    not_measurable = sum(not ln.measurable for ln in result.lines)
    return save_seams_dxf(path, seam_hypotheses(result, workpiece), others, not_measurable=not_measurable)


def lines3d_document(result: SequenceSurvey) -> dict:
    """The result as plain JSON-able data: every reconstructed line and every seam (mm, degrees, px)."""

    def num(x):
        return None if not np.isfinite(x) else float(x)

    def pts(a):
        return None if not np.isfinite(a).all() else [[float(v) for v in p] for p in a]

    def line_entry(ln: Line3D, t: int) -> dict:
        frames = result.tracks.frames(t)
        crowded = result.crowded[t, frames]
        return {"track": int(t), "frames": frames.tolist(), "measurable": ln.measurable,
                "endpoints_mm": pts(ln.endpoints), "point_mm": (pts(ln.point[None]) or [None])[0],
                "direction": [float(v) for v in ln.direction], "sigma_mm": num(ln.sigma),
                "residual_px": num(ln.residual_px), "outlier_frames": frames[~ln.inliers & ~crowded].tolist(),
                "crowded_frames": frames[crowded].tolist(), "plane_angle_deg": num(ln.plane_angle_deg),
                "motion_angle_deg": num(ln.motion_angle_deg), "plane": [float(v) for v in ln.mean_plane]}

    lines = [line_entry(ln, t) for ln, t in zip(result.lines, result.line_tracks)]
    seams = [{"seam": m.seam, "measured": m.measured, "endpoints_mm": pts(m.endpoints),
              "deviation_mm": num(m.deviation_mm), "sigma_mm": num(m.sigma_mm), "track": m.track,
              "face": m.face or None, "height_mm": num(m.height_mm), "sigma_height_mm": num(m.sigma_height_mm)}
             for m in result.seams]
    seconds = {k: round(v, 4) for k, v in result.seconds.items()}
    return {"lines": lines, "seams": seams, "frames": len(result.cameras), "seconds": seconds}
