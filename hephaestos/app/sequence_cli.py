"""The ``hephaestos reconstruct`` command: lines and seams in 3-D from an image sequence along a trajectory (issue 11).

A thin shell over :func:`hephaestos.surveys.sequence.survey_sequence`: the
camera, the trajectory and the workpiece are records of the domain database
(``--db``, as for the ``db`` commands); the result is written as JSON, and the
measured seams as a 3-D DXF in millimetres (:func:`hephaestos.surveys.sequence.save_seams3d_dxf`).
"""

from __future__ import annotations

import json

import click

from hephaestos.app.options import check_outputs, db_option, open_db

__all__ = ["reconstruct"]


@click.command("reconstruct")
@click.argument("images", nargs=-1, required=True, type=click.Path(exists=True, dir_okay=False))
@click.option("--camera", required=True, help="Camera record the images were taken with.")
@click.option("--trajectory", required=True, help="Trajectory record: the camera's pose for each image, in order.")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Write the 3-D lines (JSON) to FILE.")
@click.option("--dxf", type=click.Path(dir_okay=False), help="Write the measured seams (3-D DXF, mm) to FILE; "
              "needs --workpiece.")
@click.option("--workpiece", help="Workpiece record whose seams the lines are matched to.")
@click.option("--tracker", type=click.Choice(["motion", "boxes"]), default="motion", show_default=True,
              help="Track predicted from the motion, or by the endpoint boxes of seed 002 (2.7).")
@db_option
@click.pass_context
def reconstruct(ctx, images, camera, trajectory, out, dxf, workpiece, tracker, db_path) -> None:
    """Reconstruct the lines of IMAGES (one per frame of --trajectory) in 3-D, and measure the seams.

    Lines nearly parallel to the camera's motion are reported as not measurable in depth (no endpoints).
    """
    from hephaestos.atomic import write_atomic, write_together
    from hephaestos.formats.dxf import DXFError
    from hephaestos.surveys.sequence import lines3d_document, save_seams3d_dxf, survey_sequence
    from hephaestos.vision.imageio import ImageError
    from hephaestos.vision.preprocess import ImageRefused

    if dxf and not workpiece:
        raise click.UsageError("--dxf writes the measured seams: give --workpiece too")
    if not out.lower().endswith(".json"):
        raise click.BadParameter(f"{out}: the 3-D lines are written as JSON; name it *.json", param_hint="--out")
    if dxf is not None and not dxf.lower().endswith(".dxf"):
        raise click.BadParameter(f"{dxf}: name the DXF file *.dxf", param_hint="--dxf")
    check_outputs(images, {"--out": out, "--dxf": dxf})
    with open_db(ctx, db_path) as ddb:
        try:
            cam, traj = ddb.camera(camera), ddb.trajectory(trajectory)
            wp = ddb.workpiece(workpiece) if workpiece else None
        except KeyError as exc:
            raise click.ClickException(str(exc)) from None
    try:
        result = survey_sequence(list(images), cam, traj, workpiece=wp, tracker=tracker)
    except (ValueError, ImageError, ImageRefused) as exc:
        raise click.ClickException(str(exc)) from None
    doc = lines3d_document(result)
    measured = sum(line["measurable"] for line in doc["lines"])
    summary = f"{out}: {len(doc['lines'])} lines, {measured} measured in depth"
    if wp is not None:
        summary += f"; seams measured {sum(s['measured'] for s in doc['seams'])} of {len(doc['seams'])}"
    try:
        with write_together():  # the JSON and the DXF, both or neither
            write_atomic(out, json.dumps(doc, indent=1) + "\n")
            if dxf:
                summary += f"; {dxf}: {save_seams3d_dxf(dxf, result, wp)} seams"
    except (DXFError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    click.echo(summary)
