"""``hephaestos test``: run the rule tests (``*.test.yaml``) and report as pytest does.

A thin shell over :mod:`hephaestos.engine.tester`: one character per case while
running (``.`` passed, ``F`` failed), then every failure at its file:line with the
explanation of the line or hypothesis it is about, a summary line, optionally the
coverage of every tested rule base and a JUnit XML file. Exit code 0 when every
case passed and every file loaded, 1 otherwise.
"""

from __future__ import annotations

import click

__all__ = ["rule_tests"]


@click.command("test")
@click.argument("paths", nargs=-1, type=click.Path(exists=True))
@click.option("--junit", "junit", type=click.Path(dir_okay=False), help="Also write the results as JUnit XML to FILE.")
@click.option("--coverage", "with_coverage", is_flag=True,
              help="Report, for every rule and every and/or branch of its condition, whether a case exercised it.")
@click.option("-v", "--verbose", is_flag=True, help="One line per case instead of one character.")
def rule_tests(paths: tuple[str, ...], junit: str | None, with_coverage: bool, verbose: bool) -> None:
    """Run the rule tests of PATH(S) (files, or folders of *.test.yaml; default: the bundled rule bases' tests)."""
    from hephaestos.engine.rulebases import RULES_DIR
    from hephaestos.engine.tester import coverage, run_paths, write_junit

    targets = list(paths) or [str(RULES_DIR / "tests")]

    def progress(outcome) -> None:
        if verbose:
            click.echo(f"{outcome.case.file}:{outcome.case.loc.line}: {outcome.case.spec.name} "
                       f"{'PASSED' if outcome.passed else 'FAILED'}")
        else:
            click.echo("." if outcome.passed else "F", nl=False)

    report = run_paths(targets, progress=progress)
    if report.cases and not verbose:
        click.echo()
    for diagnostic in report.errors:
        click.echo(diagnostic.format(), err=True)
    failed = [c for c in report.cases if not c.passed]
    if failed:
        click.echo("=" * 30 + " FAILURES " + "=" * 30)
    for outcome in failed:
        click.echo(f"--- {outcome.case.spec.name} ({outcome.case.file}:{outcome.case.loc.line})")
        for failure in outcome.failures:
            click.echo(failure.format())
    if with_coverage:
        click.echo("=" * 30 + " COVERAGE " + "=" * 30)
        for cov in coverage(report):
            click.echo(cov.format())
    if junit:
        write_junit(report, junit)
    errors = f", {len(report.errors)} error(s) in test files" if report.errors else ""
    click.echo(f"{report.failed} failed, {report.passed} passed{errors} in {report.seconds:.2f}s")
    if not report.ok:
        raise SystemExit(1)
