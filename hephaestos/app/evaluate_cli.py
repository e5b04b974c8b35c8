"""``hephaestos evaluate``: a rule base on a corpus with ground truth, or two compared (the expert's what-if).

A thin shell over :mod:`hephaestos.surveys.evaluation`: a progress bar while the items
run on every local core (or, with ``--ray``, on a Ray cluster), then a terminal summary (precision, recall, F1, the two kinds
of mistakes of seed 000, 7.1, the rules that moved lines across the keep threshold and,
with ``--against``, what changed and which rules did it); ``--json`` and ``--html``
write the whole evaluation and its self-contained report.
"""

from __future__ import annotations

import click

__all__ = ["evaluate"]

_SHOWN = 10  # changed lines listed on the terminal


@click.command()
@click.argument("corpus", type=click.Path(exists=True, file_okay=False))
@click.option("--rules", required=True, help="Rule base A: a file, or the name of a bundled one.")
@click.option("--against", help="Rule base B to compare with A (a file or a bundled name).")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Write the evaluation as JSON to FILE.")
@click.option("--html", "html_out", type=click.Path(dir_okay=False), help="Write the self-contained HTML report to FILE.")
@click.option("--jobs", type=click.IntRange(1), help="Worker processes (default: every local core, or with --ray the cluster's CPUs).")
@click.option("--ray", "ray_address", metavar="ADDRESS",
              help="Run the items on a Ray cluster: 'auto' (the one this machine is in, or RAY_ADDRESS), 'local' "
                   "(start Ray here) or its address; needs pip install 'hephaestos[ray]'.")
def evaluate(corpus, rules, against, json_out, html_out, jobs, ray_address) -> None:
    """Survey every item of CORPUS with rule base A (and B) and score it against its truth (docs/corpus.md)."""
    import json
    import os
    import sys
    import time

    from hephaestos.engine import resolve_rules
    from hephaestos.surveys.corpus import read_corpus
    from hephaestos.surveys.evaluation import connect_ray, diff_items, evaluate_corpus, summarise
    from hephaestos.surveys.evaluation_report import write_report

    try:
        paths = [resolve_rules(rules)] + ([resolve_rules(against)] if against else [])
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--rules/--against") from None
    try:
        items = read_corpus(corpus)
    except (ValueError, OSError) as exc:
        raise click.ClickException(str(exc)) from None
    if ray_address:
        try:
            cpus = connect_ray(ray_address)
        except RuntimeError as exc:
            raise click.ClickException(f"--ray {ray_address}: {exc}") from None
        jobs = min(jobs or cpus, cpus, len(items))  # as evaluate_corpus starts its Ray actors
    else:
        jobs = min(jobs or os.cpu_count() or 1, len(items))  # evaluate_corpus uses no more workers than items
    labels = ["A: " + str(rules)] + (["B: " + str(against)] if against else [])
    start = time.perf_counter()
    label = _count_label(len(items), jobs, ray_address)
    encoded: dict[int, str] = {}  # each finished item's JSON, made while the workers run the others

    def finished(item: dict) -> None:
        if json_out:
            encoded[id(item)] = json.dumps(item)
        bar.update(1)

    with click.progressbar(length=len(items), label=label, file=sys.stderr) as bar:
        try:
            results = evaluate_corpus(items, paths, jobs=jobs, progress=finished, ray_address=ray_address)
        except ValueError as exc:
            raise click.ClickException(str(exc)) from None
    seconds = time.perf_counter() - start
    summaries = [summarise(results, k) for k in range(len(paths))]
    diff = diff_items(results) if against else None
    evaluation = {"corpus": str(corpus), "labels": labels, "rules": [str(p) for p in paths], "jobs": jobs, "ray": ray_address,
                  "seconds": seconds, "item_seconds": sum(r["seconds"] for r in results),
                  "summaries": summaries, "diff": diff, "items": results}
    _print_summary(evaluation)
    if json_out:
        from hephaestos.atomic import write_atomic

        # The object without its items, its closing brace replaced by the items already encoded, in corpus order.
        head = json.dumps({k: v for k, v in evaluation.items() if k != "items"})
        write_atomic(json_out, head[:-1] + ', "items": [' + ", ".join(encoded[id(r)] for r in results) + "]}\n")
        click.echo(f"{json_out}: the evaluation as JSON")
    if html_out:
        write_report(evaluation, html_out)
        click.echo(f"{html_out}: the report")


def _count_label(items: int, jobs: int, ray_address: str | None = None) -> str:
    """``"40 items on 2 processes"``, ``"1 item on 1 process"``, ``"3 items on 2 Ray workers (auto)"``."""
    if ray_address:
        return f"{items} item{'s' * (items != 1)} on {jobs} Ray worker{'s' * (jobs != 1)} ({ray_address})"
    return f"{items} item{'s' * (items != 1)} on {jobs} process{'es' * (jobs != 1)}"


def _print_summary(ev: dict) -> None:
    labels, summaries = ev["labels"], ev["summaries"]
    rows = (("precision", "precision", "{:.3f}"), ("recall", "recall", "{:.3f}"), ("F1", "f1", "{:.3f}"),
            ("true lines lost", "lost_true_lines", "{}"), ("truth length lost px", "lost_truth_length", "{:.0f}"),
            ("false lines kept", "false_lines_kept", "{}"), ("false length kept px", "false_length_kept", "{:.0f}"))
    width = max(len(lb) for lb in labels) + 2
    click.echo(f"{_count_label(len(ev['items']), ev['jobs'], ev['ray'])} in {ev['seconds']:.1f} s")
    click.echo(" " * 22 + "".join(f"{lb:>{width}}" for lb in labels))
    for title, key, fmt in rows:
        click.echo(f"{title:<22}" + "".join(f"{fmt.format(s[key]):>{width}}" for s in summaries))
    for label, s in zip(labels, summaries):
        moved = sorted(s["contribution"].items(), key=lambda kv: -(kv[1][0] + kv[1][1]))
        text = ", ".join(f"{rule} +{up}/-{down}" for rule, (up, down) in moved if up or down) or "none"
        click.echo(f"{label}: lines moved across 0.5 by rule: {text}")
    diff = ev["diff"]
    if diff is None:
        return
    lines = [(d["name"], c) for d in diff for c in d["lines"]]
    edges = [(d["name"], e) for d in diff for e in d["truth_edges"]]
    gained = sum(e["change"] == "gained" for _, e in edges)
    click.echo(f"changed: {len(diff)} items, {len(lines)} lines (status or probability class), "
               f"truth edges {gained} gained, {len(edges) - gained} lost")
    for name, e in [x for x in edges if x[1]["change"] == "lost"][:_SHOWN]:
        click.echo(f"  LOST truth edge {e['truth']} of {name} (lines {e['lines']}): rules {', '.join(e['rules']) or 'none found (the same firings on every line along it)'}")
    for name, c in lines[:_SHOWN]:
        click.echo(f"  {name} line {c['id']} ({'true' if c['true'] else 'false'}): {c['a']['status']} {c['a']['class']}"
                   f" -> {c['b']['status']} {c['b']['class']}; rules {', '.join(c['rules'])}")
