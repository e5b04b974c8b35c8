"""The ``hephaestos camera`` commands: calibrate a camera from chessboard images, show it, render boards (issue 13).

The ``--db`` option and the database opener are the ``db`` commands' own
(:mod:`hephaestos.app.options`), so the file is named and opened the same way. Each command is a
thin shell over the library (:mod:`hephaestos.surveys.calibration`,
:mod:`hephaestos.app.cameras`); heavy imports happen inside the commands.
"""

from __future__ import annotations

import click

from hephaestos.app.options import db_option, open_db

__all__ = ["camera"]


def _board(size: str, square: float):
    """``--board COLSxROWS`` with ``--square MM`` as a Chessboard; a usage error naming ``--board``."""
    from hephaestos.domain_db import Chessboard

    try:
        return Chessboard.parse(size, square)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--board") from None


@click.group()
def camera() -> None:
    """Cameras of the domain database: calibrate one from chessboard images, show its record and report."""

@camera.command("calibrate")
@click.argument("images", nargs=-1, required=True, type=click.Path(exists=True, dir_okay=False))
@click.option("--board", "board_size", required=True, metavar="COLSxROWS",
              help="Squares across and down, e.g. 9x7 (its inner corners: 8 x 6).")
@click.option("--square", required=True, type=float, metavar="MM", help="Side of a square (mm).")
@click.option("--name", required=True, help="Name of the camera record to store.")
@click.option("--description", default="", help="Description of the record (default: what it was calibrated "
              "from).")
@db_option
@click.option("--skew", is_flag=True, help="Fit the skew K[0,1] too (default: held at 0).")
@click.option("--max-rms", type=float, metavar="PX",
              help="Refuse when the RMS reprojection error is above PX (default 0.5).")
@click.option("--max-tilt", type=float, metavar="DEG",
              help="Leave out boards tilted more than DEG from the line of sight (default 60).")
@click.option("--min-images", type=int, metavar="N", help="Refuse when fewer than N boards are usable (default 5).")
@click.option("--replace", is_flag=True, help="Overwrite a camera record of that name.")
@click.pass_context
def calibrate(ctx, images, board_size, square, name, description, db_path, skew, max_rms, max_tilt, min_images,
              replace) -> None:
    """Calibrate a camera from chessboard IMAGES and store it, with its calibration report.

    Boards not found, or seen more obliquely than --max-tilt, are left out and named. A calibration with
    too few usable boards, an RMS error above --max-rms, or undetermined focal lengths is refused and
    nothing is stored (exit code 1).
    """
    from hephaestos.app.cameras import camera_text
    from hephaestos.surveys.calibration import CalibrationRefused, calibrate_camera
    from hephaestos.vision.imageio import ImageError

    board = _board(board_size, square)
    limits = {k: v for k, v in {"max_rms_px": max_rms, "max_tilt_deg": max_tilt,
                                "min_images": min_images}.items() if v is not None}
    with open_db(ctx, db_path) as ddb:
        if not replace and name in {n for n, _ in ddb.names("cameras")}:
            raise click.ClickException(f"{ddb.path}: already holds camera {name!r}; use --replace to overwrite")
        try:
            result = calibrate_camera(list(images), board, name=name, description=description, skew=skew,
                                      **limits)
        except (CalibrationRefused, ImageError, ValueError) as exc:
            raise click.ClickException(str(exc)) from None
        ddb.put(result.camera)
        click.echo(camera_text(result.camera))
        click.echo(f"{ddb.path}: stored camera {name!r}")

@camera.command("show")
@click.argument("name")
@db_option
@click.option("--overlay", type=click.Path(file_okay=False),
              help="Write each calibration image with its detected and reprojected corners into DIR (PNG).")
@click.option("--images", "images_dir", type=click.Path(exists=True, file_okay=False),
              help="Folder holding the calibration images (default: where they were at calibration).")
@click.pass_context
def show(ctx, name, db_path, overlay, images_dir) -> None:
    """Print camera NAME: its intrinsics and distortion, and its calibration report when it has one."""
    from hephaestos.app.cameras import camera_text, write_overlays
    from hephaestos.domain_db import RecordNotFound

    with open_db(ctx, db_path, read_only=True) as ddb:
        try:
            record = ddb.camera(name)
        except RecordNotFound as exc:
            raise click.ClickException(str(exc)) from None
    click.echo(camera_text(record))
    if overlay is None:
        return
    try:
        written, warnings = write_overlays(record, overlay, images_dir)
    except (ValueError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    for warning in warnings:
        click.echo(f"warning: {warning}", err=True)
    click.echo(f"{overlay}: {len(written)} overlay(s) of detected (green) and reprojected (red) corners")
    if not written:
        raise SystemExit(1)

@camera.command("render-board")
@click.option("--camera", "camera_name", required=True, help="Camera record to render through (lens included).")
@click.option("--board", "board_size", required=True, metavar="COLSxROWS",
              help="Squares across and down, e.g. 9x7.")
@click.option("--square", required=True, type=float, metavar="MM", help="Side of a square (mm).")
@click.option("--views", type=click.IntRange(1, 500), default=20, show_default=True, help="Number of images.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the poses and the noise.")
@click.option("--noise", type=click.FloatRange(min=0), default=2.0, show_default=True,
              help="Sensor noise sigma (grey levels).")
@click.option("--blur", type=click.FloatRange(min=0), default=0.8, show_default=True,
              help="Defocus blur sigma (px).")
@click.option("--out", required=True, type=click.Path(file_okay=False),
              help="Folder for board-NN.png and truth.json.")
@db_option
@click.pass_context
def render_board(ctx, camera_name, board_size, square, views, seed, noise, blur, out, db_path) -> None:
    """Render chessboard images through a camera record from random poses, with their exact corners
    (truth.json), to try a calibration on."""
    from hephaestos.app.cameras import write_board_views
    from hephaestos.domain_db import RecordNotFound

    board = _board(board_size, square)
    with open_db(ctx, db_path, read_only=True) as ddb:
        try:
            record = ddb.camera(camera_name)
        except RecordNotFound as exc:
            raise click.ClickException(str(exc)) from None
    try:
        paths = write_board_views(record, board, out, views=views, seed=seed, noise=noise, blur=blur)
    except (ValueError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    click.echo(f"{out}: {len(paths)} views of a {board.cols}x{board.rows} board through {camera_name!r}, "
               f"truth in truth.json")

