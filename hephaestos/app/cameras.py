"""What the ``hephaestos camera`` commands print and write: a camera record and its calibration report.

:func:`camera_text` is the record as a person reads it (the YAML of
``hephaestos db show`` has every field, but a report of twenty images reads
better as a table); :func:`write_overlays` draws, for every image a
calibration used, the corners found in it again and where the stored camera
puts them (:mod:`hephaestos.formats.corners`); :func:`write_board_views`
renders chessboard views through a camera record with their truth
(:mod:`hephaestos.simulation.chessboard`), to try a calibration on.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from hephaestos.domain_db.models import Camera, Chessboard

__all__ = ["camera_text", "write_overlays", "write_board_views"]


def _value(value: float, std: float | None, unit: str = "") -> str:
    if std is None:
        return f"{value:.6g}{unit}"
    return f"{value:.6g} +- {std:.2g}{unit}"


def camera_text(camera: Camera) -> str:
    """The record and its calibration report, as lines of text.

    Examples
    --------
    >>> cam = Camera(name="c", width=320, height=240, intrinsics={"fx": 400, "fy": 401, "cx": 160, "cy": 120})
    >>> print(camera_text(cam))
    camera c: 320 x 240 px, pinhole intrinsics
      fx 400 px  fy 401 px  cx 160 px  cy 120 px  skew 0 px
      k1 0  k2 0  p1 0  p2 0
      no calibration report (the record was typed in)
    """
    lines = []
    kind = "pinhole intrinsics" if camera.intrinsics is not None else "the thesis model (seed 000, 2.2)"
    lines.append(f"camera {camera.name}: {camera.width} x {camera.height} px, {kind}")
    if camera.description:
        lines.append(f"  {' '.join(camera.description.split())}")
    if camera.thesis is not None:
        t = camera.thesis
        lines.append(f"  f {t.focal_length_mm:g} mm at {t.object_distance_mm:g} mm, {t.kx_px_per_mm:.6g} x "
                     f"{t.ky_px_per_mm:.6g} px/mm, optical axis at ({t.optical_axis_px[0]:g}, "
                     f"{t.optical_axis_px[1]:g}) px; as a pinhole:")
    i, d, report = camera.pinhole(), camera.distortion, camera.calibration
    std = report.std if report is not None else None
    sd = (lambda name: getattr(std, name)) if std is not None else (lambda name: None)
    lines.append("  " + "  ".join(f"{p} {_value(getattr(i, p), sd(p), ' px')}" for p in ("fx", "fy", "cx", "cy"))
                 + f"  skew {_value(i.skew, sd('skew'), ' px')}" + ("" if std is None or std.skew is not None
                                                                   else " (not fitted)"))
    lines.append("  " + "  ".join(f"{p} {_value(getattr(d, p), sd(p))}" for p in ("k1", "k2", "p1", "p2")))
    if report is None:
        lines.append("  no calibration report (the record was typed in)")
        return "\n".join(lines)
    b = report.board
    lines.append(f"calibrated {report.date.isoformat()} from {report.images_used} image(s) of a {b.cols}x{b.rows} "
                 f"chessboard of {b.square_mm:g} mm squares: RMS reprojection error {report.rms_px:.3f} px "
                 f"(refused above {report.max_rms_px:g} px; boards tilted over {report.max_tilt_deg:g} deg left out)")
    width = max(len("image"), *(len(v.name) for v in report.images))
    lines.append(f"  {'image':<{width}}  {'rms px':>7}  {'max px':>7}  {'tilt deg':>8}  {'distance mm':>11}")
    for v in report.images:
        distance = sum(c * c for c in v.translation_mm) ** 0.5
        lines.append(f"  {v.name:<{width}}  {v.rms_px:>7.3f}  {v.max_px:>7.3f}  {v.tilt_deg:>8.1f}  {distance:>11.0f}")
    if report.rejected:
        lines.append(f"  left out ({len(report.rejected)}):")
        lines += [f"    {r.name}: {r.reason}" for r in report.rejected]
    return "\n".join(lines)


def _find_image(name: str, images_dir: Path | None) -> Path | None:
    candidates = ([images_dir / Path(name).name] if images_dir is not None else []) + [Path(name)]
    return next((c for c in candidates if c.is_file()), None)


def write_overlays(camera: Camera, out_dir: str | os.PathLike[str],
                   images_dir: str | os.PathLike[str] | None = None) -> tuple[list[Path], list[str]]:
    """For each image of the camera's calibration, a PNG of its corners found and reprojected.

    The corners are found again in the image (the detection is
    deterministic, so they are those the calibration used); the reprojected
    ones are the board through the stored record in the view's stored pose.

    Parameters
    ----------
    camera : Camera
        A record with a calibration report.
    out_dir : path-like
        Folder to write ``<image stem>.corners.png`` into (created when missing).
    images_dir : path-like, optional
        Folder to look for the images in (by file name); default: where the names given at calibration point.

    Returns
    -------
    (list of Path, list of str)
        The files written, and a warning for each image that was not found or no longer shows the board.

    Raises
    ------
    ValueError
        When the record has no calibration report.
    """
    from hephaestos.formats.corners import save_corner_overlay
    from hephaestos.surveys.calibration import reproject_view
    from hephaestos.vision.chessboard import find_chessboard
    from hephaestos.vision.imageio import ImageError, load_image

    report = camera.calibration
    if report is None:
        raise ValueError(f"camera {camera.name!r} has no calibration report: nothing to overlay")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    folder = Path(images_dir) if images_dir is not None else None
    written, warnings = [], []
    for view in report.images:
        path = _find_image(view.name, folder)
        if path is None:
            where = f" in {folder} or" if folder is not None else ""
            warnings.append(f"{view.name}: image not found{where} where it was at calibration (give --images DIR)")
            continue
        try:
            grey = load_image(path)
        except ImageError as exc:
            warnings.append(str(exc))
            continue
        corners = find_chessboard(grey, report.board.inner)
        if not corners.found:
            warnings.append(f"{path}: {corners.reason} (the image changed since the calibration?)")
            continue
        target = out / f"{Path(view.name).stem}.corners.png"
        save_corner_overlay(target, grey, corners.corners, reproject_view(camera, view, report.board))
        written.append(target)
    return written, warnings


def write_board_views(camera: Camera, board: Chessboard, out_dir: str | os.PathLike[str], *, views: int,
                      seed: int = 0, **options) -> list[Path]:
    """Render ``views`` chessboard images through ``camera`` into ``out_dir``, with ``truth.json`` beside them.

    The images are ``board-00.png``, ``board-01.png``, ...; ``truth.json``
    holds the camera record they were rendered through, the board, and per
    image its exact corners (px, row by row), rotation (Rodrigues vector)
    and translation (mm). ``options`` go to
    :func:`~hephaestos.simulation.chessboard.render_chessboard_views`.

    Returns
    -------
    list of Path
        The images written.
    """
    import cv2

    from hephaestos.atomic import write_atomic
    from hephaestos.formats.png import write_png
    from hephaestos.simulation.chessboard import render_chessboard_views

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rendered = render_chessboard_views(camera, board, views, seed=seed, **options)
    paths, truth = [], []
    for k, view in enumerate(rendered):
        path = out / f"board-{k:02d}.png"
        write_png(path, view.image)
        paths.append(path)
        rvec, _ = cv2.Rodrigues(view.rotation)
        truth.append({"image": path.name, "corners": view.corners.tolist(), "rotation": rvec.ravel().tolist(),
                      "translation_mm": view.translation.tolist(), "tilt_deg": view.tilt_deg})
    document = {"camera": camera.model_dump(mode="json", exclude_defaults=True),
                "board": board.model_dump(mode="json"), "views": truth}
    write_atomic(out / "truth.json", json.dumps(document, indent=1))
    return paths
