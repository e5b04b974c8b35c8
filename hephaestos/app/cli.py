"""The ``hephaestos`` command line.

Each command is a thin shell over the Python API: it parses options, calls
the library and turns errors into one clear message and exit code 1 (2 for a
usage error, as click does). Heavy imports happen inside the commands.
"""

from __future__ import annotations

import re

import click

from hephaestos.app.calibrate_cli import calibrate
from hephaestos.app.camera_cli import camera
from hephaestos.app.serve_cli import serve
from hephaestos.app.evaluate_cli import evaluate
from hephaestos.app.options import check_outputs, db_option, handle_termination, open_db
from hephaestos.app.sequence_cli import db_arc, reconstruct, render_sequence_command
from hephaestos.app.rule_tests_cli import rule_tests


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hephaestos")
def main() -> None:
    """Hephaestos: knowledge-based survey of low-contrast line drawings."""
    handle_termination()


@main.command()
@click.argument("rules", nargs=-1, required=True, type=click.Path())
@click.option("--context", is_flag=True, help="Also print each error's source line with a caret.")
def lint(rules: tuple[str, ...], context: bool) -> None:
    """Check rule base files (a directory: its *.yaml); print one error a line.

    Each line is file:line:col: CODE message [rule id]. Exit code 0 when every
    file is clean, 1 otherwise.
    """
    from hephaestos.engine.language import lint as lint_files

    diagnostics = lint_files(list(rules))
    for diagnostic in diagnostics:
        click.echo(diagnostic.format(source=context))
    if diagnostics:
        raise SystemExit(1)


@main.command()
@click.option("--out", "out", type=click.Path(dir_okay=False), help="Write the schema to FILE (default: standard output).")
@click.option("--tests", is_flag=True, help="The schema of a rule test file instead (docs/ruletest.schema.json).")
def schema(out: str | None, tests: bool) -> None:
    """Write the JSON Schema of a rule base file (for editors: docs/rulebase.schema.json)."""
    from hephaestos.engine.language.schema import schema_text, write_schema

    if tests:
        from hephaestos.engine.tester.spec import ruletest_schema_text, write_ruletest_schema

        schema_text, write_schema = ruletest_schema_text, write_ruletest_schema
    if out:
        write_schema(out)
    else:
        click.echo(schema_text(), nl=False)


@main.command("rules")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON list of {name, version, description, path}.")
def rules_command(as_json: bool) -> None:
    """List the bundled rule bases (the names --rules takes): name, version, description, path.

    Exit code 1 when a bundled file cannot be read (it is still listed; hephaestos lint says why).
    """
    import json
    import textwrap

    from hephaestos.engine import bundled_rule_bases, rulebases
    from hephaestos.engine.language.loader import read_rule_base

    bases = bundled_rule_bases()
    if not bases:
        raise click.ClickException(
            f"{rulebases.RULES_DIR}: no bundled rule bases (*.yaml); the package is installed without them")
    rows, unreadable = [], []
    for name, path in bases.items():
        tree, _ = read_rule_base(path)
        if tree is None:
            unreadable.append(path)
        rows.append({"name": name, "version": tree.version if tree else "",
                     "description": tree.description if tree else "", "path": str(path)})
    if as_json:
        click.echo(json.dumps(rows, indent=2))
    else:
        # A description is a folded paragraph: its first line is all of it, so it is cut to fit a line.
        summaries = [textwrap.shorten((r["description"].splitlines() or [""])[0], 60, placeholder=" ...")
                     for r in rows]
        wn = max(len(r["name"]) for r in rows)
        wv = max(len(r["version"]) for r in rows)
        ws = max(map(len, summaries))
        for row, summary in zip(rows, summaries):
            click.echo(f"{row['name']:<{wn}}  {row['version']:<{wv}}  {summary:<{ws}}  {row['path']}")
    for path in unreadable:
        click.echo(f"{path}: cannot be read as a rule base (hephaestos lint {path} says why)", err=True)
    if unreadable:
        raise SystemExit(1)


@main.command()
@click.argument("images", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False), help="Drawing to write: .json or .d2d.")
@click.option("--overlay", type=click.Path(dir_okay=False), help="Also write the lines over the image as PNG.")
@click.option("--stretch", type=click.Choice(["auto", "linear", "equalize", "none"]), default="auto",
              show_default=True, help="Histogram stretch; auto: linear, only when the grey range used is narrow.")
@click.option("--filter", "filter_", type=click.Choice(["gaussian", "median", "none"]), default="gaussian",
              show_default=True, help="7x7 separable Gaussian or 3x3 median.")
@click.option("--sigma", type=float, help="Sigma of the Gaussian in px (default 1.4).")
@click.option("--no-check", is_flag=True, help="Survey even an image too dark, bright or flat.")
@click.option("--sectors", "n_sectors", type=int, help="Gradient orientation sectors per scheme.")
@click.option("--min-pixels", "min_region_pixels", type=int, help="Smallest line-support region (px).")
@click.option("--min-gradient", type=float, help="Gradient magnitude floor (grey levels per px).")
@click.option("--rotation", type=float, help="Centre of the first sector (degrees).")
def detect(images, out, overlay, stretch, filter_, sigma, no_check, **detector_options) -> None:
    """Detect the straight lines of IMAGE(S) (several: frames of one scene, averaged)."""
    from hephaestos.atomic import write_together
    from hephaestos.formats.drawing import DrawingFormatError, drawing_suffix, write_drawing
    from hephaestos.formats.overlay import save_overlay
    from hephaestos.vision.imageio import ImageError
    from hephaestos.vision.pipeline import detect_image
    from hephaestos.vision.preprocess import ImageRefused

    try:
        drawing_suffix(out)
    except DrawingFormatError as exc:
        raise click.BadParameter(str(exc), param_hint="--out") from None
    if overlay is not None and not overlay.lower().endswith(".png"):
        raise click.BadParameter(f"{overlay}: the overlay is written as PNG; name it *.png", param_hint="--overlay")
    check_outputs(images, {"--out": out, "--overlay": overlay})
    options = {k: v for k, v in detector_options.items() if v is not None}
    preprocess_options = {"check": not no_check, **({"sigma": sigma} if sigma is not None else {})}
    try:
        survey = detect_image(list(images), stretch=stretch, filter=filter_,
                              preprocess_options=preprocess_options, **options)
        with write_together():
            write_drawing(survey.to_drawing(), out)
            if overlay is not None:
                save_overlay(overlay, survey.image, survey.detection.endpoints)
    except (ImageError, ImageRefused, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    except ValueError as exc:  # a bad parameter's error names it: say which option set it
        option = _DETECT_OPTIONS.get(m.group(1)) if (m := re.search(r"\b(\w+) must be", str(exc))) else None
        raise (click.BadParameter(str(exc), param_hint=option) if option else click.ClickException(str(exc))) from None
    done = survey.report.stretched or "no stretch"
    samples = f"; {survey.samples}" if survey.samples else ""
    click.echo(f"{out}: {len(survey.detection)} lines from {survey.frames} frame(s) ({done}, filter {filter_}{samples})")


# The detector's and the filter's parameters, as their ValueErrors name them, by the option that sets them.
_DETECT_OPTIONS = {"sigma": "--sigma", "n_sectors": "--sectors", "min_region_pixels": "--min-pixels",
                   "min_gradient": "--min-gradient"}


def _size(text: str) -> tuple[int, int]:
    """``N`` or ``WxH`` -> (width, height)."""
    parts = text.lower().split("x")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        values = []
    if len(values) not in (1, 2):
        raise click.BadParameter(f"{text!r}: give N (square) or WIDTHxHEIGHT, e.g. 512 or 640x480", param_hint="--size")
    return (values[0], values[-1])


@main.command()
@click.option("--out", type=click.Path(dir_okay=False), help="Scene image to write (.png); or give --corpus.")
@click.option("--truth", type=click.Path(dir_okay=False), help="Ground truth drawing (.json or .d2d; default OUT with .truth.json).")
@click.option("--corpus", type=click.Path(file_okay=False),
              help="Write a corpus instead: COUNT scenes of seeds SEED, SEED+1, ... and corpus.json into DIR (docs/corpus.md).")
@click.option("--count", type=click.IntRange(1), default=10, show_default=True, help="Scenes of a --corpus.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of layout, greys, texture and noise.")
@click.option("--size", default="512", show_default=True, help="N or WIDTHxHEIGHT in px.")
@click.option("--rotation", type=float, default=0.0, show_default=True, help="Rotation of the layout (degrees).")
@click.option("--contrast-min", type=float, help="Smallest edge contrast (grey levels; default 6).")
@click.option("--contrast-max", type=float, help="Largest edge contrast (grey levels; default 25).")
@click.option("--base-grey", type=float, help="Grey of the groundplates (default 110).")
@click.option("--noise", type=float, help="Sensor noise sigma (grey levels; default 4).")
@click.option("--blur", type=float, help="Defocus blur sigma (px; default 1.2).")
@click.option("--rust", type=float, help="Rust texture standard deviation (grey levels; default 4).")
@click.option("--spots", type=int, help="Number of rust spots (default 12).")
@click.option("--ramp", type=float, help="Illumination ramp across the image (grey levels; default 30).")
@click.option("--shadows/--no-shadows", default=None, help="Sharp shadows of walls, stiffeners, L-struts (default off).")
@click.option("--seams", type=int, help="Butt seams between plates (default 3).")
@click.option("--stiffeners", type=int, help="Stiffeners (default 3).")
@click.option("--l-struts", type=int, help="L-struts (default 2).")
@click.option("--brackets", type=int, help="Brackets (default 3).")
@click.option("--walls", type=int, help="Walls (default 1).")
@click.option("--family", help="A named scene family of the benchmarks (default, clutter, low-contrast, high-noise, "
                               "blur, shadows, real-texture, texture-only): it sets every scene option but --seed and --size.")
def synth(out, truth, corpus, count, seed, size, rotation, seams, stiffeners, l_struts, brackets, walls, family,
          **options) -> None:
    """Write a synthetic ship-part scene and its exact ground truth line drawing (or a corpus of them)."""
    from pydantic import ValidationError

    from hephaestos.simulation.scenes import SceneSpec, make_scene, write_scene

    width, height = _size(size)
    if corpus is not None:
        _synth_corpus(corpus, count, family, seed, width, height, out=out, truth=truth, rotation=rotation,
                      given={**dict(seams=seams, stiffeners=stiffeners, l_struts=l_struts, brackets=brackets, walls=walls),
                             **options})
        return
    if out is None:
        raise click.UsageError("give --out FILE.png (or --corpus DIR)")
    counts = dict(seams=seams, stiffeners=stiffeners, l_struts=l_struts, brackets=brackets, walls=walls)
    fields = {k: v for k, v in options.items() if v is not None}
    if family is not None:
        from hephaestos.simulation.families import family_scene

        given = [k for k, v in {**counts, **fields}.items() if v is not None] + (["rotation"] if rotation else [])
        if given or width != height:
            what = ", ".join("--" + k.replace("_", "-") for k in given) or f"--size {size} (not square)"
            raise click.UsageError(f"--family {family} sets the scene itself; leave out {what}")
        try:
            scene = family_scene(family, seed, size=width)
        except (ValueError, ImportError) as exc:
            raise click.UsageError(f"--family: {exc}") from None
    else:
        try:
            scene = make_scene(SceneSpec(width=width, height=height, seed=seed, rotation=rotation,
                                         parts={k: v for k, v in counts.items() if v is not None}, **fields))
        except ValidationError as exc:
            first = exc.errors()[0]
            where = "--" + "-".join(str(p) for p in first["loc"][-1:]).replace("_", "-") if first["loc"] else "options"
            raise click.UsageError(f"{where}: {first['msg']}") from None
    if truth is None:
        truth = (out[:-4] if out.lower().endswith(".png") else out) + ".truth.json"
    try:
        drawing = write_scene(scene, out, truth)
    except (ValueError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    click.echo(f"{out}: {width}x{height} scene; {truth}: {len(drawing.lines)} truth lines")


def _synth_corpus(corpus, count, family, seed, width, height, *, out, truth, rotation, given) -> None:
    """``synth --corpus``: the scene options of one scene do not apply; a corpus is of a family or the default scene."""
    from hephaestos.simulation.corpus import write_corpus

    extra = [k for k, v in given.items() if v is not None] + [k for k, v in (("out", out), ("truth", truth)) if v]
    if extra or rotation or width != height:
        what = ", ".join("--" + k.replace("_", "-") for k in extra) or f"--size {width}x{height} (not square) or --rotation"
        raise click.UsageError(f"--corpus writes scenes of a --family (or the default scene); leave out {what}")
    try:
        manifest = write_corpus(corpus, count, family=family, size=width, first_seed=seed)
    except (ValueError, ImportError) as exc:
        raise click.UsageError(str(exc)) from None
    except OSError as exc:
        raise click.ClickException(str(exc)) from None
    lines = sum(item["truth_lines"] for item in manifest["items"])
    click.echo(f"{corpus}: {len(manifest['items'])} scenes of {manifest['family']} ({width}x{width}), {lines} truth lines")


# -- the domain database ------------------------------------------------------

@main.group()
@db_option
@click.pass_context
def db(ctx: click.Context, db_path: str | None) -> None:
    """The domain database: workpieces, cameras, poses, trajectories, lighting, pothole models, rule parameters."""
    ctx.obj = {"db_path": db_path}


@db.command("init")
@db_option
@click.option("--empty", is_flag=True, help="Create and migrate only; do not load the bundled fixtures.")
@click.pass_context
def db_init(ctx: click.Context, db_path: str | None, empty: bool) -> None:
    """Create (or migrate) the database and load the bundled fixtures."""
    from hephaestos.domain_db.files import init_db

    with open_db(ctx, db_path) as ddb:
        counts = init_db(ddb, fixtures=not empty)
        click.echo(f"{ddb.path}: ready; " + ", ".join(f"{n} {k}" for k, n in counts.items()))


@db.command("import")
@click.argument("file", type=click.Path(exists=True, dir_okay=False))
@db_option
@click.option("--replace", is_flag=True, help="Overwrite records that exist already.")
@click.option("--code", help="Workpiece code of a DXF file (default: its file name).")
@click.option("--description", default="", help="Workpiece description of a DXF file.")
@click.option("--units", type=click.Choice(["mm", "cm", "dm", "m", "in", "ft"]), help="Drawing unit of a DXF file.")
@click.pass_context
def db_import(ctx, file, db_path, replace, code, description, units) -> None:
    """Import FILE: a YAML fixture, or a DXF drawing of a workpiece. All or nothing."""
    from hephaestos.domain_db import FixtureError, RecordExists
    from hephaestos.domain_db.files import import_file

    with open_db(ctx, db_path) as ddb:
        try:
            counts, warnings = import_file(ddb, file, replace=replace, code=code, description=description,
                                           units=units)
        except (FixtureError, RecordExists, ValueError, OSError) as exc:
            raise click.ClickException(str(exc)) from None
    for warning in warnings:
        click.echo(f"warning: {warning}", err=True)
    click.echo(f"{file}: imported " + ", ".join(f"{n} {k}" for k, n in counts.items() if n))


@db.command("export")
@db_option
@click.option("--out", type=click.Path(dir_okay=False), help="Write the YAML to FILE (default: standard output).")
@click.pass_context
def db_export(ctx, db_path, out) -> None:
    """Write the whole database as one YAML fixture."""
    from hephaestos.app.options import db_path_of
    from hephaestos.domain_db.files import export_text

    check_outputs([db_path_of(ctx, db_path)], {"--out": out})
    with open_db(ctx, db_path, read_only=True) as ddb:
        try:
            text = export_text(ddb, out)
        except OSError as exc:
            raise click.ClickException(str(exc)) from None
    if out is None:
        click.echo(text, nl=False)


@db.command("list")
@db_option
@click.pass_context
def db_list(ctx, db_path) -> None:
    """List every record: kind, code or name, description."""
    from hephaestos.domain_db.files import list_text

    with open_db(ctx, db_path, read_only=True) as ddb:
        click.echo(list_text(ddb))


@db.command("show")
@click.argument("code")
@db_option
@click.pass_context
def db_show(ctx, code, db_path) -> None:
    """Print the record(s) called CODE as YAML."""
    from hephaestos.domain_db.files import show_text

    with open_db(ctx, db_path, read_only=True) as ddb:
        try:
            click.echo(show_text(ddb, code), nl=False)
        except KeyError as exc:
            raise click.ClickException(str(exc.args[0])) from None


@db.command("scene")
@click.argument("workpiece")
@click.argument("camera")
@click.argument("pose")
@db_option
@click.option("--lighting", help="Lighting condition name.")
@click.option("--expected", type=click.Path(dir_okay=False),
              help="Also write the expected line drawing (.json or .d2d), labelled with part and seam ids.")
@click.pass_context
def db_scene(ctx, workpiece, camera, pose, db_path, lighting, expected) -> None:
    """Print the scene context (JSON) of WORKPIECE seen by CAMERA from POSE: what rules read as scene.<field>."""
    from hephaestos.domain_db import RecordNotFound, expected_scene
    from hephaestos.formats.drawing import DrawingFormatError, write_drawing

    with open_db(ctx, db_path, read_only=True) as ddb:
        try:
            context, drawing = expected_scene(ddb, workpiece, camera, pose, lighting)
            if expected is not None:
                write_drawing(drawing.to_line_drawing(), expected)
        except (RecordNotFound, DrawingFormatError, ValueError, OSError) as exc:
            raise click.ClickException(str(exc)) from None
    click.echo(context.model_dump_json(indent=2))


@main.command()
@click.argument("source", metavar="INPUT", type=click.Path(exists=True, dir_okay=False))
@click.option("--out", required=True, type=click.Path(dir_okay=False),
              help="Result to write: .json (drawing and explanation), .d2d or .dxf.")
@click.option("--rules", help="Rule base file, or the name of one in rules/ (default: rules/default.yaml).")
@click.option("--params", "params_file", type=click.Path(exists=True, dir_okay=False),
              help="A rule-parameter set file (as hephaestos calibrate writes it) for the rule base; --set goes on top.")
@click.option("--set", "overrides", multiple=True, metavar="NAME=VALUE", help="Override a rule parameter (repeatable).")
@click.option("--overlay", type=click.Path(dir_okay=False), help="Also draw the lines coloured by probability (PNG).")
def enhance(source, out, rules, params_file, overrides, overlay) -> None:
    """Judge the lines of INPUT (.json/.d2d drawing, or an image: detected first) with a rule base."""
    from hephaestos.app.summaries import summary_line
    from hephaestos.engine import resolve_rules
    from hephaestos.engine.kinds import KindError
    from hephaestos.formats.results import result_suffix
    from hephaestos.surveys import enhance_file
    from hephaestos.engine.language import RuleBaseError, parse_overrides
    from hephaestos.engine.runtime import EngineError

    try:
        result_suffix(out)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--out") from None
    try:
        rules = resolve_rules(rules)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--rules") from None
    check_outputs([source, rules, params_file], {"--out": out, "--overlay": overlay})
    try:
        parameters = {**_parameter_set_file(params_file, rules), **parse_overrides(overrides)}
        result = enhance_file(source, out, rules=rules, parameters=parameters or None, overlay=overlay)
    except KindError as exc:
        raise click.BadParameter(str(exc), param_hint="--rules") from None
    except RuleBaseError as exc:
        raise click.ClickException("\n".join(d.format() for d in exc.diagnostics)) from None
    except (EngineError, ValueError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    click.echo(f"{out}: {summary_line(result)}")


def _parameter_set_file(path: str | None, rules) -> dict:
    """The overrides of the parameter-set file ``path`` (none without one); refused when for another rule base."""
    from hephaestos.domain_db import FixtureError
    from hephaestos.engine.language import load_rule_base
    from hephaestos.surveys.rule_fitting import load_parameter_set

    if path is None:
        return {}
    try:
        return load_parameter_set(path, load_rule_base(rules).name)[1]
    except (FixtureError, ValueError) as exc:
        raise click.BadParameter(str(exc), param_hint="--params") from None


@main.command()
@click.argument("source", metavar="IMAGE", type=click.Path(exists=True, dir_okay=False))
@click.option("--workpiece", help="Workpiece code in the domain database (seam surveys).")
@click.option("--camera", required=True, help="Camera name in the domain database.")
@click.option("--pose", help="Camera pose name (default: the database's only pose).")
@click.option("--lighting", help="Lighting condition name.")
@db_option
@click.option("--rules", help="Hypothesis rule base, a file or a name in rules/ (default: seams, or potholes).")
@click.option("--enhance-rules", default="default", show_default=True,
              help="Line rule base run first on the detected lines (seam surveys); 'none': the lines as detected.")
@click.option("--set", "overrides", multiple=True, metavar="NAME=VALUE", help="Override a rule parameter (repeatable).")
@click.option("--potholes", is_flag=True, help="Look for potholes (seed 001) instead of seams.")
@click.option("--pothole-model", default="pothole-2ft", show_default=True, help="Pothole model name.")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="The hypotheses as JSON (*.json).")
@click.option("--overlay", type=click.Path(dir_okay=False), help="Also draw the hypotheses over the image (PNG).")
@click.option("--dxf", type=click.Path(dir_okay=False),
              help="Also write the confirmed seams as 3-D lines in mm (DXF), for the robot program generator.")
@click.pass_context
def hypotheses(ctx, source, workpiece, camera, pose, lighting, db_path, rules, enhance_rules, overrides, potholes,
               pothole_model, out, overlay, dxf) -> None:
    """Seam hypotheses of IMAGE (or a .json/.d2d drawing) of WORKPIECE, or with --potholes the pothole in view."""
    from hephaestos.app.options import db_path_of
    from hephaestos.atomic import write_together
    from hephaestos.domain_db import RecordNotFound
    from hephaestos.engine.language import RuleBaseError, parse_overrides
    from hephaestos.engine.runtime import EngineError
    from hephaestos.app.summaries import summary
    from hephaestos.surveys import survey_file
    from hephaestos.surveys.result import PoseNeeded
    from hephaestos.formats.dxf import DXFError, save_seams_dxf

    if not potholes and workpiece is None:
        raise click.UsageError("give --workpiece CODE (or --potholes)")
    if dxf is not None and (potholes or not dxf.lower().endswith(".dxf")):
        raise click.BadParameter(f"{dxf}: seams (not potholes) are written as DXF; name it *.dxf", param_hint="--dxf")
    check_outputs([source, db_path_of(ctx, db_path)], {"--out": out, "--overlay": overlay, "--dxf": dxf})
    try:
        parameters = parse_overrides(overrides) or None
        with open_db(ctx, db_path, read_only=True) as ddb, write_together():
            result = survey_file(
                source, out, db=ddb, camera=camera, workpiece=workpiece, pose=pose, lighting=lighting,
                potholes=potholes, pothole_model=pothole_model, rules=rules,
                enhance_rules=None if enhance_rules == "none" else enhance_rules, parameters=parameters,
                overlay=overlay,
            )
            written = save_seams_dxf(dxf, result.hypotheses) if dxf is not None else 0
        if dxf is not None:
            click.echo(f"{dxf}: {written} confirmed seams in 3-D (mm)")
    except PoseNeeded as exc:
        raise click.BadParameter(str(exc), param_hint="--pose") from None
    except RuleBaseError as exc:
        raise click.ClickException("\n".join(d.format() for d in exc.diagnostics)) from None
    except (RecordNotFound, EngineError, DXFError, ValueError, OSError) as exc:
        raise click.ClickException(str(exc.args[0]) if isinstance(exc, KeyError) else str(exc)) from None
    click.echo(f"{out}: {summary(result)}")


main.add_command(calibrate)
main.add_command(camera)
main.add_command(serve)
main.add_command(rule_tests)
main.add_command(evaluate)
main.add_command(reconstruct)
main.add_command(render_sequence_command)
db.add_command(db_arc)
