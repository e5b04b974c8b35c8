"""``hephaestos calibrate``: fit a rule base's evidence weights to a corpus (not the camera: ``camera calibrate``).

A thin shell over :mod:`hephaestos.surveys.rule_fitting`: the corpus is read and its lines
detected once, split into training and held-out items (seeded), the weights fitted on the
training items, and precision, recall and F1 printed before and after, on the held-out items
(and on every item of each ``--report-on`` corpus, never fitted on). The result is a
rule-parameter set file that ``enhance --params``, ``db import`` and the service's
``parameter_set`` take; the rule file itself is never rewritten.
"""

from __future__ import annotations

import click

__all__ = ["calibrate"]


@click.command("calibrate")
@click.argument("corpus", type=click.Path(exists=True, file_okay=False))
@click.option("--rules", required=True, help="The rule base to fit: a file, or the name of a bundled one.")
@click.option("--out", required=True, type=click.Path(dir_okay=False),
              help="Parameter-set file to write: .json, else YAML (a fixture with rule_parameter_sets:).")
@click.option("--name", help="Name of the parameter set (default: <rule base>-calibrated).")
@click.option("--start", "start_file", type=click.Path(exists=True, dir_okay=False),
              help="Start from this parameter-set file instead of the rule base's defaults (its values are kept).")
@click.option("--holdout", type=click.FloatRange(0, 1, min_open=True, max_open=True), default=0.3, show_default=True,
              help="Fraction of the items held out of the fit and scored.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the training/held-out split.")
@click.option("--l2", type=click.FloatRange(0), default=0.01, show_default=True,
              help="Pull of the weights towards their starting values.")
@click.option("--report-on", multiple=True, type=click.Path(exists=True, file_okay=False),
              help="Also score before and after on every item of this corpus (repeatable; never fitted on).")
def calibrate(corpus, rules, out, name, start_file, holdout, seed, l2, report_on) -> None:
    """Fit the rule parameters (evidence weights) of a rule base to CORPUS; write them as a parameter set.

    Rule parameters, not the camera (that is `hephaestos camera calibrate`). CORPUS is a folder
    with ground truth (docs/corpus.md). Prints precision, recall and F1 of the held-out items
    before and after the fit; the rule file is never rewritten.
    """
    from hephaestos.app.options import check_outputs
    from hephaestos.domain_db import FixtureError
    from hephaestos.engine import Engine, resolve_rules
    from hephaestos.engine.language import RuleBaseError
    from hephaestos.surveys.corpus import read_corpus
    from hephaestos.surveys.rule_fitting import (calibrate as fit, current_values, load_parameter_set, parameter_set,
                                                 prepare_items, score_parameters, write_parameter_set)

    try:
        path = resolve_rules(rules)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--rules") from None
    check_outputs([path, start_file], {"--out": out})
    try:
        engine = Engine.load(path)
        start = load_parameter_set(start_file, engine.rule_base.name)[1] if start_file else {}
        items = prepare_items(read_corpus(corpus))
        others = [(folder, prepare_items(read_corpus(folder))) for folder in report_on]
        result = fit(path, items, holdout=holdout, seed=seed, l2=l2, start=start, engine=engine)
        fixture = parameter_set(result, name or f"{engine.rule_base.name}-calibrated")
        rows = [("training", len(result.training), result.before["training"], result.after["training"]),
                ("held-out", len(result.held_out), result.before["held_out"], result.after["held_out"])]
        for folder, prepared in others:
            rows.append((folder, len(prepared), score_parameters(engine, prepared, start)[0],
                         score_parameters(engine, prepared, result.parameters)[0]))
        write_parameter_set(fixture, out)
    except RuleBaseError as exc:
        raise click.ClickException("\n".join(d.format() for d in exc.diagnostics)) from None
    except (FixtureError, ValueError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    _print(result, rows, current_values(engine.rule_base, start))
    click.echo(f"{out}: rule-parameter set '{fixture.rule_parameter_sets[0].name}' for rule base "
               f"'{result.rule_base}' ({len(result.parameters)} parameters; {result.chosen})")


MEANINGFUL_GAIN = 0.01  # held-out F1: a gain below this is within a corpus's item-to-item spread


def _print(result, rows, was: dict) -> None:
    click.echo("candidates (training F1): " + ", ".join(f"{label} {f1:.3f}" for label, f1 in result.candidates))
    width = max(len(str(r[0])) for r in rows) + 2
    click.echo(f"{'items':<{width}}{'n':>4}  {'precision':>15}  {'recall':>15}  {'F1':>15}")
    for label, n, before, after in rows:
        cells = [f"{before[k]:.3f} -> {after[k]:.3f}" for k in ("precision", "recall", "f1")]
        click.echo(f"{str(label):<{width}}{n:>4}  " + "  ".join(f"{c:>15}" for c in cells))
    for pname, value in result.parameters.items():
        if was.get(pname) != value:
            click.echo(f"  {pname} = {value} (was {was.get(pname, result.start.get(pname))})")
    click.echo(_verdict(result.before["held_out"]["f1"], result.after["held_out"]["f1"]))


def _verdict(before: float, after: float) -> str:
    """What the fit did to held-out F1, in words: the expert decides whether to use the set."""
    gain = after - before
    if gain >= MEANINGFUL_GAIN:
        return f"held-out F1 {before:.3f} -> {after:.3f} (+{gain:.3f}): the fitted set does better on items it did not see"
    return (f"held-out F1 {before:.3f} -> {after:.3f} ({gain:+.3f}): the fit cannot raise held-out F1 by "
            f"{MEANINGFUL_GAIN} on this corpus; the rule base's own values fit it as well (the set is written anyway)")
