"""``hephaestos reconstruct``: lines and seams in 3-D from an image sequence along a trajectory (issue 11).

``hephaestos render-sequence`` renders such a sequence of a workpiece, with its truth, to try it on;
``hephaestos db arc`` plans a trajectory on an arc about a target.

A thin shell over :func:`hephaestos.surveys.sequence.survey_sequence`: the
camera, the trajectory and the workpiece are records of the domain database
(``--db``, as for the ``db`` commands); the result is written as JSON, and the
measured seams as a 3-D DXF in millimetres (:func:`hephaestos.surveys.sequence.save_seams3d_dxf`).
"""

from __future__ import annotations

import json

import click
import numpy as np

from hephaestos.app.options import check_outputs, db_option, open_db

__all__ = ["db_arc", "reconstruct", "render_sequence_command"]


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
        on_face = sum(bool(s["face"]) for s in doc["seams"] if s["measured"])
        summary += (f"; seams measured {sum(s['measured'] for s in doc['seams'])} of {len(doc['seams'])}"
                    f" ({on_face} on their face)")
    try:
        with write_together():  # the JSON and the DXF, both or neither
            write_atomic(out, json.dumps(doc, indent=1) + "\n")
            if dxf:
                n = save_seams3d_dxf(dxf, result, wp)
                summary += f"; {dxf}: {n} seam{'s' * (n != 1)}"
    except (DXFError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    click.echo(summary)


@click.command("render-sequence")
@click.option("--workpiece", required=True, help="Workpiece record to render.")
@click.option("--camera", required=True, help="Camera record to render through.")
@click.option("--trajectory", required=True, help="Trajectory record: one frame per pose.")
@click.option("--out", "folder", required=True, type=click.Path(file_okay=False),
              help="Folder for frame-NNN.png and truth.json (created; files in it are replaced).")
@click.option("--jitter-mm", type=float, help="Arm position error, sigma per axis (default: the trajectory's precision).")
@click.option("--jitter-deg", type=float, help="Arm orientation error, sigma per angle (default: the trajectory's).")
@click.option("--seed", type=int, default=0, show_default=True, help="Texture, noise and jitter seed.")
@click.option("--supersample", type=click.IntRange(1, 8), default=3, show_default=True, help="Sub-samples per pixel side.")
@db_option
@click.pass_context
def render_sequence_command(ctx, workpiece, camera, trajectory, folder, jitter_mm, jitter_deg, seed, supersample,
                            db_path) -> None:
    """Render WORKPIECE along TRAJECTORY: the frames `reconstruct` takes, with their exact truth.

    truth.json holds every 3-D model edge (mm, with its parts and seam), where the camera really was
    for each frame (the jitter) and each frame's visible edge pieces in pixels.
    """
    from pathlib import Path

    from hephaestos.atomic import write_atomic, write_together
    from hephaestos.formats.png import write_png
    from hephaestos.simulation.sequences import render_sequence

    with open_db(ctx, db_path) as ddb:
        try:
            wp, cam, traj = ddb.workpiece(workpiece), ddb.camera(camera), ddb.trajectory(trajectory)
        except KeyError as exc:
            raise click.ClickException(str(exc)) from None
    seq = render_sequence(wp, cam, traj, seed=seed, jitter_mm=jitter_mm, jitter_deg=jitter_deg, supersample=supersample)
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    names = [f"frame-{i:03d}.png" for i in range(len(seq))]
    try:
        with write_together():  # every frame and the truth, or none
            for name, image in zip(names, seq.images):
                write_png(out / name, image)
            write_atomic(out / "truth.json", json.dumps(_sequence_truth(seq, names), indent=1) + "\n")
    except OSError as exc:
        raise click.ClickException(str(exc)) from None
    click.echo(f"{folder}: {len(names)} frames of {workpiece} along {trajectory}, and truth.json")


def _sequence_truth(seq, names: list[str]) -> dict:
    """The JSON truth of a rendered sequence (``render-sequence``'s truth.json)."""
    return {
        "workpiece": seq.workpiece.code, "trajectory": seq.trajectory.name,
        "edges_mm": seq.edges.round(4).tolist(), "edge_parts": [list(p) for p in seq.edge_parts],
        "edge_seams": seq.edge_seams,
        "frames": [{"image": name, "camera_centre_mm": np.round(cam.C, 4).tolist(),
                    "camera_rotation": np.round(cam.R, 9).tolist(),
                    "segments_px": t.segments.round(4).tolist(), "edge": t.edge.tolist(), "seams": t.seams}
                   for name, cam, t in zip(names, seq.cameras, seq.truth)],
    }


@click.command("arc")
@click.argument("name")
@db_option
@click.option("--target", nargs=3, type=float, required=True, help="World point (mm) every frame looks at: X Y Z.")
@click.option("--distance", type=click.FloatRange(min=0, min_open=True), required=True,
              help="From each frame's centre of projection to the target (mm).")
@click.option("--baseline", type=click.FloatRange(min=0, min_open=True), required=True,
              help="Chord from the first frame's centre to the last's (mm); seed 002 advises 1/3 to 3 distances.")
@click.option("--frames", type=click.IntRange(min=2), default=20, show_default=True, help="Number of frames.")
@click.option("--direction", nargs=2, type=float, default=(1.0, 0.0), show_default=True,
              help="Direction of the motion seen from above: X Y.")
@click.option("--camera", help="Camera record the sequence is taken with (a default for commands).")
@click.option("--precision-mm", type=click.FloatRange(min=0), default=0.0, show_default=True,
              help="The robot's stated position precision (sigma per axis, mm).")
@click.option("--precision-deg", type=click.FloatRange(min=0), default=0.0, show_default=True,
              help="The robot's stated orientation precision (sigma per angle, degrees).")
@click.option("--replace", is_flag=True, help="Overwrite a trajectory of that name.")
@click.pass_context
def db_arc(ctx, name, db_path, target, distance, baseline, frames, direction, camera, precision_mm, precision_deg,
           replace) -> None:
    """Store trajectory NAME: frames on an arc about a target, each looking at it (Trajectory.arc)."""
    from pydantic import ValidationError

    from hephaestos.domain_db import Fixture, RecordExists, Trajectory

    try:
        trajectory = Trajectory.arc(name, target, distance=distance, baseline=baseline, frames=frames,
                                    direction=(*direction, 0.0), camera=camera, precision_mm=precision_mm,
                                    precision_deg=precision_deg)
    except (ValidationError, ValueError) as exc:
        raise click.ClickException(str(exc)) from None
    with open_db(ctx, db_path) as ddb:
        try:
            ddb.import_fixture(Fixture(trajectories=[trajectory]), replace=replace)
        except RecordExists as exc:
            raise click.ClickException(str(exc)) from None
    click.echo(f"{ddb.path}: trajectory {name}: {frames} frames, baseline {baseline:g} mm at {distance:g} mm")
